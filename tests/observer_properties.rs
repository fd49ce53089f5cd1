//! Property tests of the observers (docs/observers.md, "Property tests").
//!
//! - The EHGO's estimation error converges on the noise-free RCMM and
//!   single-link plants for random Hurwitz gains (roots drawn in [1, 5]),
//!   random ε in the documented high-gain range and random initial errors,
//!   and its velocity peaking stays within the documented bound
//!   `|ẽ_v(t)| ≤ 2 k ‖η(0)‖` (Khalil's scaled error `η = (ẽ_pos/ε, ẽ_vel)`
//!   of each channel, `k = sup ‖exp(A₀ s)‖₂` of its companion matrix).
//!   The high-gain range is `ε ≤ ε_hg = 0.5/ω_max` per joint, with
//!   `ω_max² = max(K/M_ii, K/(N² J))` the stiffest coupling the observer's
//!   model feeds into the error equations, and `ε ≥ 10 T` for the sampled
//!   chains; the observer and the plant run at 10 kHz (RCMM) and 5 kHz
//!   (single link) so that the range is not empty.
//! - σ̂ tracks a constant motor-side disturbance injected in the plant with
//!   zero steady-state error (RCMM at rest, paper ε = 0.06 at 1 kHz).
//! - The Luenberger error converges on the linear model it is designed
//!   for, with the placed eigenvalues.
//! - Non-Hurwitz gains and ε ≤ 0 are rejected with a clear error.

use std::path::Path;

use flexjoint::core::{Estimate, FlexState, Measurement, Observer, Plant};
use flexjoint::model::{crba, gravity, Data, Robot};
use flexjoint::observers::{
    hurwitz, polynomial_roots, HighGain, HighGainGains, Luenberger, LuenbergerPoles, StateObserver,
};
use flexjoint::sim::{IntegratorConfig, NativePlant};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn robot(rel: &str) -> Robot {
    Robot::from_file(Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)).unwrap()
}

/// Monic coefficients of `Π (s + r_i)`.
fn coefficients(roots: &[f64]) -> Vec<f64> {
    let mut c = vec![1.0];
    for r in roots {
        let mut next = vec![0.0; c.len() + 1];
        for (k, v) in c.iter().enumerate() {
            next[k] += v;
            next[k + 1] += v * r;
        }
        c = next;
    }
    c[1..].to_vec()
}

/// `ω_max = max_i √max(K_i/M_ii, K_i/(N_i² J_i))` per joint at `q`.
fn stiffest(r: &Robot, q: &DVector<f64>) -> Vec<f64> {
    let mut data = Data::new(&r.model);
    let m = crba(&r.model, &mut data, q).unwrap().clone();
    r.joints
        .iter()
        .enumerate()
        .map(|(i, j)| match j.stiffness() {
            Some(k) => (k / m[(i, i)]).max(k / j.reflected_inertia()).sqrt(),
            None => 0.0,
        })
        .collect()
}

/// The plant at rest at `q0` (springs holding gravity).
fn plant_at(r: &Robot, q0: &DVector<f64>, step: f64) -> (NativePlant, FlexState) {
    let mut p = NativePlant::new(r, IntegratorConfig::Rk4 { step }).unwrap();
    let mut data = Data::new(&r.model);
    let g = gravity(&r.model, &mut data, q0).unwrap().clone();
    let mut x = FlexState::zeros(q0.len());
    x.q.copy_from(q0);
    for (i, j) in r.joints.iter().enumerate() {
        x.theta[i] = j.gear_ratio * (q0[i] + g[i] / j.stiffness().unwrap());
    }
    p.reset(&x).unwrap();
    (p, x)
}

/// Peak and final errors of one EHGO run.
struct Outcome {
    /// per joint: peak |q̂̇ − q̇|, bound 2 k_link ‖η_link(0)‖
    link_peak: Vec<(f64, f64)>,
    /// largest |error| over the last 10 % of the run: q, q̇, θ, θ̇
    final_err: [f64; 4],
    /// the same at the start
    initial_err: [f64; 4],
}

/// Runs the EHGO against the noise-free plant with the exact model, from
/// the estimate `x(0) + offset`, with `τ = G(q)/N + a sin(ω t)`.
fn run_ehgo(
    r: &Robot,
    q0: &DVector<f64>,
    gains: &HighGainGains,
    offset: &Estimate,
    period: f64,
    duration: f64,
) -> Outcome {
    let n = r.model.dof();
    let (mut plant, _) = plant_at(r, q0, period);
    let mut obs = HighGain::ehgo(r, gains).unwrap();
    let mut y = Measurement::zeros(n);
    plant.measure(&mut y);
    obs.reset(&y);
    let mut e = Estimate::zeros(n);
    e.set_from_state(plant.state());
    e.q += &offset.q;
    e.qd += &offset.qd;
    e.thetad += &offset.thetad;
    e.sigma += &offset.sigma;
    obs.set_estimate(&e);
    let mut link_peak = Vec::new();
    for (i, eps) in obs.epsilon().iter().enumerate() {
        let (k_link, _) = obs.peaking_constants(i);
        let eta = ((offset.q[i] / eps).powi(2) + offset.qd[i].powi(2)).sqrt();
        link_peak.push((0.0_f64, 2.0 * k_link * eta));
    }
    let mut data = Data::new(&r.model);
    let mut tau = DVector::zeros(n);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = (duration / period).round() as usize;
    let mut final_err = [0.0_f64; 4];
    let mut initial_err = [0.0_f64; 4];
    for k in 0..=steps {
        let x = plant.state();
        let est = obs.estimate();
        for (i, peak) in link_peak.iter_mut().enumerate() {
            let errs = [
                (est.q[i] - x.q[i]).abs(),
                (est.qd[i] - x.qd[i]).abs(),
                (est.theta[i] - x.theta[i]).abs(),
                (est.thetad[i] - x.thetad[i]).abs(),
            ];
            peak.0 = peak.0.max(errs[1]);
            if k == 0 {
                for (a, b) in initial_err.iter_mut().zip(errs) {
                    *a = a.max(b);
                }
            }
            if k * 10 >= steps * 9 {
                for (a, b) in final_err.iter_mut().zip(errs) {
                    *a = a.max(b);
                }
            }
        }
        if k == steps {
            break;
        }
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * period;
        let g = gravity(&r.model, &mut data, &plant.state().q).unwrap();
        for i in 0..n {
            tau[i] = g[i] / r.joints[i].gear_ratio + 2e-3 * (3.0 * t).sin();
        }
        plant.step(&tau, period).unwrap();
        plant.measure(&mut y);
        obs.update(&y, &tau, period);
    }
    Outcome {
        link_peak,
        final_err,
        initial_err,
    }
}

fn roots(n: usize) -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(1.0..5.0f64, n)
}

fn check_outcome(o: &Outcome, what: &str) -> Result<(), TestCaseError> {
    for (i, (peak, bound)) in o.link_peak.iter().enumerate() {
        prop_assert!(
            peak <= &(bound + 1e-3),
            "{what}: joint {i} link velocity peak {peak} above the bound {bound}"
        );
    }
    // The motor channel is not bounded this way: through the spring, a link
    // position error drives the motor acceleration estimate by K ẽ_q /(N J)
    // (626 rad/s² per 0.02 rad on joint 1), which the bound of the pure
    // chain ignores; the motor estimates are checked for convergence only.
    // Converged: every error a small fraction of where it started (or tiny).
    let floor = [1e-5, 1e-3, 1e-3, 0.1];
    for (c, fl) in floor.iter().enumerate() {
        prop_assert!(
            o.final_err[c] <= 0.01 * o.initial_err[c] + fl,
            "{what}: component {c} did not converge: {} from {}",
            o.final_err[c],
            o.initial_err[c]
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn ehgo_converges_on_the_single_link(
        a in roots(2),
        b in roots(3),
        eps_frac in 0.0..1.0f64,
        dq in -0.05..0.05f64,
        dqd in -0.5..0.5f64,
        dthd in -20.0..20.0f64,
        dsig in -0.01..0.01f64,
        q0 in -1.0..1.0f64,
    ) {
        let r = robot("robots/single-link/single-link.toml");
        let q0 = DVector::from_element(1, q0);
        let period = 2e-4;
        let w = stiffest(&r, &q0)[0];
        let (lo, hi) = (10.0 * period, 0.5 / w);
        let eps = lo + eps_frac * (hi - lo);
        let gains = HighGainGains { epsilon: vec![eps], alpha: coefficients(&a), beta: coefficients(&b) };
        let mut off = Estimate::zeros(1);
        off.q[0] = dq;
        off.qd[0] = dqd;
        off.thetad[0] = dthd;
        off.sigma[0] = dsig;
        let o = run_ehgo(&r, &q0, &gains, &off, period, 60.0 * eps.max(0.01));
        check_outcome(&o, &format!("single link, ε = {eps}, α roots {a:?}, β roots {b:?}"))?;
    }

    #[test]
    fn ehgo_converges_on_the_rcmm(
        a in roots(2),
        b in roots(3),
        eps_frac in 0.0..1.0f64,
        dq in prop::collection::vec(-0.02..0.02f64, 3),
        dqd in prop::collection::vec(-0.3..0.3f64, 3),
        q0 in prop::collection::vec(-0.5..0.5f64, 2),
    ) {
        let r = robot("robots/rcmm/rcmm.toml");
        let q0 = DVector::from_vec(vec![q0[0], q0[1], 0.1]);
        let period = 1e-4;
        let w = stiffest(&r, &q0);
        let eps: Vec<f64> = w
            .iter()
            .map(|wi| {
                let (lo, hi) = (10.0 * period, 0.5 / wi);
                lo + eps_frac * (hi - lo)
            })
            .collect();
        let gains = HighGainGains { epsilon: eps.clone(), alpha: coefficients(&a), beta: coefficients(&b) };
        let mut off = Estimate::zeros(3);
        for i in 0..3 {
            // the prismatic joint in metres: a tenth of the angular offsets
            let s = if i == 2 { 0.1 } else { 1.0 };
            off.q[i] = s * dq[i];
            off.qd[i] = s * dqd[i];
        }
        let slow = eps.iter().copied().fold(0.0, f64::max);
        let o = run_ehgo(&r, &q0, &gains, &off, period, 60.0 * slow);
        check_outcome(&o, &format!("rcmm, ε = {eps:?}, α roots {a:?}, β roots {b:?}"))?;
    }

    #[test]
    fn sigma_hat_tracks_a_constant_motor_disturbance(
        w in prop::collection::vec(-4e-3..4e-3f64, 3),
        b in roots(3),
        q0 in prop::collection::vec(-0.4..0.4f64, 2),
    ) {
        let r = robot("robots/rcmm/rcmm.toml");
        let n = 3;
        let q0 = DVector::from_vec(vec![q0[0], q0[1], 0.1]);
        let period = 1e-3;
        let (mut plant, _) = plant_at(&r, &q0, period);
        // the instrument's motor disturbance in N·m at the motor: small, so it stays in range
        let w = DVector::from_vec(vec![w[0], w[1], w[2] * 1e-2]);
        plant.set_motor_disturbance(&w).unwrap();
        let gains = HighGainGains { epsilon: vec![0.06], alpha: vec![3.0, 2.0], beta: coefficients(&b) };
        let mut obs = HighGain::ehgo(&r, &gains).unwrap();
        let mut y = Measurement::zeros(n);
        plant.measure(&mut y);
        obs.reset(&y);
        let mut data = Data::new(&r.model);
        let mut tau = DVector::zeros(n);
        // gravity held at the start pose: the disturbance moves the robot to a
        // new rest (friction and damping stop it), where σ̂ must equal w
        let g = gravity(&r.model, &mut data, &q0).unwrap().clone();
        for i in 0..n {
            tau[i] = g[i] / r.joints[i].gear_ratio;
        }
        for _ in 0..8000 {
            plant.step(&tau, period).unwrap();
            plant.measure(&mut y);
            obs.update(&y, &tau, period);
        }
        let s = &obs.estimate().sigma;
        for i in 0..n {
            prop_assert!(
                (s[i] - w[i]).abs() <= 1e-6 * w[i].abs().max(1e-3) + 2e-8,
                "joint {i}: σ̂ = {} vs w = {} (|q̇| = {})",
                s[i], w[i], plant.state().qd[i].abs()
            );
        }
    }

    #[test]
    fn luenberger_error_converges_on_its_linear_model(
        link in prop::collection::vec(5.0..60.0f64, 2),
        motor in prop::collection::vec(5.0..60.0f64, 2),
        q0 in prop::collection::vec(-0.5..0.5f64, 2),
        e0 in prop::collection::vec(-0.05..0.05f64, 12),
    ) {
        let r = robot("robots/rcmm/rcmm.toml");
        let n = 3;
        let period = 1e-3;
        let q0 = DVector::from_vec(vec![q0[0], q0[1], 0.1]);
        let (_, x0) = plant_at(&r, &q0, period);
        let poles = LuenbergerPoles { link: [-link[0], -link[1]], motor: [-motor[0], -motor[1]] };
        let mut obs = Luenberger::new(&r, &x0, &poles, period).unwrap();
        // the placed eigenvalues: det(zI − E) = Π (z − z_i) at a few real z
        // (cheaper and more robust than eigenvalues of a matrix whose
        // eigenvalues repeat once per joint)
        let em = obs.error_matrix();
        let d = em.nrows();
        let zs: Vec<f64> = (0..n)
            .flat_map(|_| [link[0], link[1], motor[0], motor[1]])
            .map(|p| (-p * period).exp())
            .collect();
        for z in [0.0, 0.5, 0.95, 1.05, 2.0] {
            let det = (DMatrix::identity(d, d) * z - &em).determinant();
            let want: f64 = zs.iter().map(|zi| z - zi).product();
            prop_assert!(
                (det - want).abs() <= 1e-7 * want.abs().max(1e-12),
                "det(zI - E) at z = {}: {} vs {}", z, det, want
            );
        }
        // the linear plant, discretised exactly, driven by a sinusoid
        let (a, b, c) = {
            let (a, b, c) = obs.linear_model();
            (a.clone(), b.clone(), c.clone())
        };
        let d = a.nrows();
        let mut aug = DMatrix::zeros(d + n + 1, d + n + 1);
        aug.view_mut((0, 0), (d, d)).copy_from(&(&a * period));
        aug.view_mut((0, d), (d, n)).copy_from(&(&b * period));
        aug.view_mut((0, d + n), (d, 1)).copy_from(&(&c * period));
        let ex = aug.exp();
        let phi = ex.view((0, 0), (d, d)).into_owned();
        let gam = ex.view((0, d), (d, n)).into_owned();
        let gc = ex.view((0, d + n), (d, 1)).column(0).into_owned();
        let xop = obs.operating_point().clone();
        let layout = obs.layout().clone();
        let ratio: Vec<f64> = r.joints.iter().map(|j| j.gear_ratio).collect();
        let mut x = xop.clone();
        let mut est = Estimate::zeros(n);
        let mut y = Measurement::zeros(n);
        let to_meas = |x: &DVector<f64>, y: &mut Measurement, est: &mut Estimate| {
            layout.unpack(x.as_slice(), &ratio, est);
            y.q.copy_from(&est.q);
            y.theta.copy_from(&est.theta);
        };
        to_meas(&x, &mut y, &mut est);
        obs.reset(&y);
        let mut start = x.clone();
        for k in 0..d {
            // positions in rad (motor angles scaled), velocities in rad/s
            start[k] += e0[k % 12] * if k >= 2 * n && k < 3 * n { 10.0 } else { 1.0 };
        }
        obs.set_state(start.as_slice());
        let mut xhat = vec![0.0; d];
        obs.state(&mut xhat);
        let e_init = (DVector::from_vec(xhat.clone()) - &x).norm();
        let mut tau = DVector::zeros(n);
        let slow = link.iter().chain(&motor).copied().fold(f64::INFINITY, f64::min);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let steps = (25.0 / slow / period) as usize;
        for k in 0..steps {
            #[allow(clippy::cast_precision_loss)]
            let t = k as f64 * period;
            for i in 0..n {
                tau[i] = 1e-3 * (2.0 * t + f64::from(u32::try_from(i).unwrap())).sin();
            }
            x = &xop + &phi * (&x - &xop) + &gam * &tau + &gc;
            to_meas(&x, &mut y, &mut est);
            obs.update(&y, &tau, period);
        }
        obs.state(&mut xhat);
        let e_end = (DVector::from_vec(xhat) - &x).norm();
        prop_assert!(e_end <= 1e-6 * e_init.max(1.0), "error {e_end} from {e_init}");
    }

    #[test]
    fn non_hurwitz_gains_and_bad_epsilon_are_rejected(
        c in prop::collection::vec(-5.0..5.0f64, 3),
        a in prop::collection::vec(-3.0..3.0f64, 2),
        eps in -1.0..0.0f64,
    ) {
        let r = robot("robots/single-link/single-link.toml");
        let good_a = vec![3.0, 2.0];
        let good_b = vec![6.0, 11.0, 6.0];
        let make = |e: f64, a: &[f64], b: &[f64]| {
            HighGain::ehgo(&r, &HighGainGains { epsilon: vec![e], alpha: a.to_vec(), beta: b.to_vec() })
        };
        // the test agrees with the roots
        let stable = polynomial_roots(&c).iter().all(|z| z.re < 0.0);
        let marginal = polynomial_roots(&c).iter().any(|z| z.re.abs() < 1e-9);
        if !marginal {
            prop_assert_eq!(hurwitz(&c), stable);
        }
        match make(0.06, &good_a, &c) {
            Ok(_) => prop_assert!(hurwitz(&c)),
            Err(e) => {
                prop_assert!(!hurwitz(&c));
                let m = e.to_string();
                prop_assert!(m.contains("observer.beta") && m.contains("not Hurwitz") && m.contains("roots"), "{}", m);
            }
        }
        match make(0.06, &a, &good_b) {
            Ok(_) => prop_assert!(a[0] > 0.0 && a[1] > 0.0),
            Err(e) => {
                prop_assert!(!(a[0] > 0.0 && a[1] > 0.0));
                prop_assert!(e.to_string().contains("observer.alpha"), "{}", e);
            }
        }
        let e = make(eps, &good_a, &good_b).unwrap_err().to_string();
        prop_assert!(e.contains("observer.epsilon") && e.contains("ε > 0"), "{}", e);
        prop_assert!(make(f64::NAN, &good_a, &good_b).is_err());
        // HGO: a cubic motor polynomial is the wrong degree
        let hgo = HighGain::hgo(&r, &HighGainGains::paper()).unwrap_err();
        prop_assert!(hgo.to_string().contains("expected 2 gains"), "{}", hgo);
        // Luenberger: poles must be negative
        let x0 = FlexState::zeros(1);
        let bad = LuenbergerPoles { link: [-eps, -10.0], motor: [-10.0, -20.0] };
        let lu = Luenberger::new(&r, &x0, &bad, 1e-3).unwrap_err().to_string();
        prop_assert!(lu.contains("observer.link_poles") && lu.contains("negative"), "{}", lu);
    }
}
