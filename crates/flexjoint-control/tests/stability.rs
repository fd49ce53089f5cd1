//! Property-based stability tests (proptest) on the noise-free model with
//! the exact state:
//!
//! - random gains inside each controller's documented stability conditions
//!   (docs/controllers.md) and random initial errors: the tracking error
//!   stays bounded and converges (adaptive, singular perturbation, exact);
//! - the adaptive law's Lyapunov function (10) with the parameter error,
//!   `V = ½ rᵀ (M + N² J) r + ½ π̃ᵀ Γ⁻¹ π̃`, does not increase on the rigid
//!   model driven by the law's rigid form, and its decrease matches the
//!   dissipation `∫ rᵀ K_d r dt`;
//! - PD with gravity compensation converges to a set point for random gains
//!   above Tomei's bound.
//!
//! Case counts are small so that the file runs in a few seconds in the dev
//! profile; every case is a full closed-loop simulation.

#![allow(clippy::needless_range_loop)] // per-joint loops index several vectors

mod common;

use std::sync::OnceLock;

use common::{initial_on_reference, perturb, rcmm, rcmm_reference, rigid, run, single_link, Run};
use flexjoint_control::gains::{
    elastic_frequency, gravity_gradient_bound, link_inertia_range, tomei_min_kp,
};
use flexjoint_control::{
    AdaptiveController, AdaptiveForm, AdaptiveGains, AdaptiveOptions, CompositeGains,
    CompositeOptions, ExactGains, ExactOptions, ExactTracking, PdGravity, PdMode, Projection,
    SingularPerturbation,
};
use flexjoint_core::{
    ControlInput, Controller, Estimate, Measurement, Plant, ReferenceSample, Stribeck, Trajectory,
};
use flexjoint_model::Robot;
use flexjoint_sim::{Constant, IntegratorConfig, NativePlant};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

/// Largest link inertia per joint and the lowest elastic frequency of the
/// RCMM at its paper stiffness (computed once).
fn rcmm_scales() -> &'static (Robot, DVector<f64>, DVector<f64>) {
    static S: OnceLock<(Robot, DVector<f64>, DVector<f64>)> = OnceLock::new();
    S.get_or_init(|| {
        let r = rcmm(1.0);
        let (_, m_max) = link_inertia_range(&r.model).unwrap();
        let wf =
            DVector::from_iterator(3, (0..3).map(|i| elastic_frequency(&r.joints[i], m_max[i])));
        (r, m_max, wf)
    })
}

fn initial_errors() -> impl Strategy<Value = ([f64; 3], [f64; 3])> {
    (
        (-0.05..0.05f64, -0.05..0.05f64, -0.005..0.005f64),
        (-0.2..0.2f64, -0.2..0.2f64, -0.01..0.01f64),
    )
        .prop_map(|(a, b)| ([a.0, a.1, a.2], [b.0, b.1, b.2]))
}

/// How [`check_converges`] judges convergence.
#[derive(Clone, Copy)]
enum Converged {
    /// The error over the last 0.8 s is below the tracking floor of the
    /// weakest admissible gains (friction reversals).
    BelowFloor,
    /// Also: it exceeds the error of the same gains started on the
    /// reference by at most 5 % of the initial error (the initial error has
    /// decayed, whatever the tracking floor of this gain set).
    AlsoIncremental,
}

/// Runs from the reference plus the initial errors for six time constants
/// of the slowest design pole (at least 8 s). Asserts bounded — the error
/// never exceeds ten times the initial error plus `floor` — and converged
/// (see [`Converged`]).
fn check_converges(
    name: &str,
    c: &mut dyn Controller,
    dq: &[f64; 3],
    dqd: &[f64; 3],
    floor: &[f64; 3],
    slowest_rate: f64,
    how: Converged,
) -> Result<(), TestCaseError> {
    let (r, _, _) = rcmm_scales();
    let traj = rcmm_reference();
    let x_ref = initial_on_reference(r, &traj);
    let mut x0 = x_ref.clone();
    perturb(r, &mut x0, dq, dqd);
    let cfg = Run {
        after: 0.0,
        duration: (6.0 / slowest_rate).max(8.0),
        step: 5e-4,
        ..Run::default()
    };
    let nominal = match how {
        Converged::BelowFloor => None,
        Converged::AlsoIncremental => {
            c.reset();
            Some(
                run(r, c, &traj, &x_ref, &cfg)
                    .map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?,
            )
        }
    };
    c.reset();
    let m = run(r, c, &traj, &x0, &cfg).map_err(|e| TestCaseError::fail(format!("{name}: {e}")))?;
    // the joints are coupled: every joint's initial error counts
    let initial: f64 = (0..3)
        .map(|j| dq[j].abs() + dqd[j].abs() / slowest_rate)
        .sum();
    for i in 0..3 {
        prop_assert!(
            m.late_max[i] < floor[i],
            "{name}, joint {i}: error {:.3e} over the last 0.8 s (floor {:.1e}); max {:.3e}",
            m.late_max[i],
            floor[i],
            m.max[i]
        );
        if let Some(nom) = &nominal {
            prop_assert!(
                m.late_max[i] <= nom.late_max[i] + 0.05 * initial + 1e-6,
                "{name}, joint {i}: error {:.3e} over the last 0.8 s, from the reference {:.3e}, initial errors {dq:?}, {dqd:?}",
                m.late_max[i],
                nom.late_max[i]
            );
        }
        prop_assert!(
            m.max[i] < 10.0 * (dq[i].abs() + dqd[i].abs()) + floor[i],
            "{name}, joint {i}: max error {:.3e} for an initial error {:.1e}, {:.1e}",
            m.max[i],
            dq[i],
            dqd[i]
        );
    }
    Ok(())
}

/// The characteristic polynomial `Π (s + p_k)` of four negative real roots,
/// as `[k3, k2, k1, k0]`.
fn from_roots(p: [f64; 4]) -> [f64; 4] {
    let [a, b, c, d] = p;
    [
        a + b + c + d,
        a * b + a * c + a * d + b * c + b * d + c * d,
        a * b * c + a * b * d + a * c * d + b * c * d,
        a * b * c * d,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// Exact tracking: any four real poles per joint between the documented
    /// bounds, `0.25 √(K_i/M_ii,min) ≤ ω ≤ 0.1/T` (8–40 rad/s for q1, q2;
    /// 60–100 rad/s for d3), joints between 0.1 and 1 times the paper
    /// stiffness.
    #[test]
    fn exact_converges_for_hurwitz_gains(
        roots12 in proptest::collection::vec((8.0..40.0f64, 8.0..40.0f64, 8.0..40.0f64, 8.0..40.0f64), 2),
        roots3 in (60.0..100.0f64, 60.0..100.0f64, 60.0..100.0f64, 60.0..100.0f64),
        scale in 0.1..1.0f64,
        (dq, dqd) in initial_errors(),
    ) {
        let r = rcmm(scale);
        let k: Vec<[f64; 4]> = roots12.iter().chain(std::iter::once(&roots3))
            .map(|t| from_roots([t.0, t.1, t.2, t.3])).collect();
        let col = |j: usize| DVector::from_iterator(3, k.iter().map(|c| c[j]));
        let gains = ExactGains { k3: col(0), k2: col(1), k1: col(2), k0: col(3), ki: None };
        let mut c = ExactTracking::new(&r, gains, ExactOptions::default()).unwrap();
        let mut x0 = initial_on_reference(&r, &rcmm_reference());
        perturb(&r, &mut x0, &dq, &dqd);
        let cfg = Run { after: 0.0, duration: 6.0, step: 5e-4, ..Run::default() };
        let m = run(&r, &mut c, &rcmm_reference(), &x0, &cfg)
            .map_err(|e| TestCaseError::fail(format!("exact: {e}")))?;
        for i in 0..3 {
            prop_assert!(m.late_max[i] < [2e-3, 2e-3, 1e-4][i], "joint {i}: {:.3e}", m.late_max[i]);
            prop_assert!(m.max[i] < 10.0 * (dq[i].abs() + dqd[i].abs()) + 1e-3, "joint {i}: max {:.3e}", m.max[i]);
        }
    }

    /// Composite control inside the time-scale condition: slow bandwidth
    /// ω_s ∈ [0.7, 1] ω_f/5 with damping ζ_s ∈ [0.7, 1.5], fast damping
    /// ratio ζ_f ∈ [0.5, 1] (an overdamped boundary layer has a slow pole
    /// near ω_f/(2ζ_f) that erodes the separation). Below 0.7 ω_f/5 the
    /// joint-1 error after the friction reversals stays above the 20 mrad
    /// floor for some initial errors (seeds in the regression file); the
    /// composite law does not remove an initial error completely even
    /// inside the band (docs/controllers.md), so only the floor is checked.
    #[test]
    fn composite_converges_inside_the_time_scale_condition(
        u in proptest::collection::vec((0.7..1.0f64, 0.7..1.5f64, 0.5..1.0f64), 3),
        (dq, dqd) in initial_errors(),
    ) {
        let (r, _, wf) = rcmm_scales();
        let mut kp = DVector::zeros(3);
        let mut kd = DVector::zeros(3);
        let mut kv = DVector::zeros(3);
        for i in 0..3 {
            let ws = u[i].0 * wf[i] / 5.0;
            kp[i] = ws * ws;
            kd[i] = 2.0 * u[i].1 * ws;
            kv[i] = 2.0 * u[i].2 * r.joints[i].gear_ratio * r.joints[i].motor_inertia * wf[i];
        }
        // slowest pole of s² + k_d s + k_p: ζ ω_s (underdamped) or
        // ω_s (ζ − √(ζ² − 1)) (overdamped)
        let rate = (0..3)
            .map(|i| {
                let (ws, z) = (u[i].0 * wf[i] / 5.0, u[i].1);
                if z < 1.0 { z * ws } else { ws * (z - (z * z - 1.0).sqrt()) }
            })
            .fold(f64::INFINITY, f64::min);
        let mut c = SingularPerturbation::new(r,
            CompositeGains { kp, kd, kv }, CompositeOptions::default()).unwrap();
        check_converges("composite", &mut c, &dq, &dqd, &[2e-2, 1e-2, 5e-4], rate,
            Converged::BelowFloor)?;
    }

    /// The adaptive law inside the time-scale condition: λ and the r-loop
    /// bandwidth K_d/(M_ii + N² J) in [0.4, 1] ω_f/5, K_v = 2 ζ_f J ω_f with
    /// ζ_f ∈ [0.5, 1], Γ = γ I with γ ∈ [1, 30], ±50 % projection.
    #[test]
    fn adaptive_converges_inside_the_time_scale_condition(
        u in proptest::collection::vec((0.4..1.0f64, 0.4..1.0f64, 0.5..1.0f64), 3),
        gamma in 1.0..30.0f64,
        (dq, dqd) in initial_errors(),
    ) {
        let (r, m_max, wf) = rcmm_scales();
        let mut lambda = DVector::zeros(3);
        let mut kd = DVector::zeros(3);
        let mut kv = DVector::zeros(3);
        for i in 0..3 {
            let j = &r.joints[i];
            lambda[i] = u[i].0 * wf[i] / 5.0;
            kd[i] = (m_max[i] + j.reflected_inertia()) * u[i].1 * wf[i] / 5.0;
            kv[i] = 2.0 * u[i].2 * j.motor_inertia * wf[i];
        }
        let p = AdaptiveController::base_parameters_for(&r.model, false).unwrap().len();
        let mut c = AdaptiveController::new(r,
            AdaptiveGains { lambda, kd, kv, gamma: DMatrix::identity(p, p) * gamma },
            AdaptiveOptions {
                friction: flexjoint_control::FrictionCompensation::Reference,
                projection: Projection::Relative { fraction: 0.5, floor: 0.02 },
                ..AdaptiveOptions::default()
            }).unwrap();
        // slowest of the position loop ė = −λ e + r and the r loop
        // (M + N² J) ṙ = −K_d r (at the largest inertia)
        let rate = (0..3)
            .map(|i| (u[i].0 * wf[i] / 5.0).min(u[i].1 * wf[i] / 5.0))
            .fold(f64::INFINITY, f64::min);
        check_converges("adaptive", &mut c, &dq, &dqd, &[2e-2, 1e-2, 5e-4], rate,
            Converged::AlsoIncremental)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// On the rigid RCMM (θ = N q, friction and motor damping kept), with
    /// the rigid form of the law, exact gravity and friction feed-forward,
    /// the exact state and wrong initial parameters, sampled at 10 kHz, V is
    /// non-increasing at every sample (to 1e−5 V(0) per sample: holding the
    /// friction feed-forward over a period where the regularised friction is
    /// steep, at velocity reversals, and the explicit-Euler adaptation add
    /// O(T²) per step; increases of 1e−6 V(0) were seen at reversals) and
    /// V(0) − V(t) matches the dissipation ∫ rᵀ K_d r dt to 1 %.
    #[test]
    fn adaptive_lyapunov_does_not_increase_on_the_rigid_model(
        lambda in proptest::collection::vec(1.0..10.0f64, 3),
        kd in proptest::collection::vec(1.0..40.0f64, 3),
        gamma in 0.5..20.0f64,
        dpi in proptest::collection::vec(-0.3..0.3f64, 10),
        (dq, dqd) in initial_errors(),
    ) {
        let r = rigid(&rcmm(1.0));
        let traj = rcmm_reference();
        let p = AdaptiveController::base_parameters_for(&r.model, false).unwrap().len();
        prop_assert_eq!(p, dpi.len());
        let lambda = DVector::from_vec(lambda);
        let kd = DVector::from_vec(kd);
        let mut c = AdaptiveController::new(&r,
            AdaptiveGains {
                lambda: lambda.clone(),
                kd: kd.clone(),
                kv: DVector::from_element(3, 1e-4),
                gamma: DMatrix::identity(p, p) * gamma,
            },
            AdaptiveOptions { form: AdaptiveForm::Rigid, ..AdaptiveOptions::default() }).unwrap();
        let beta = c.base_parameters_of(&r.model).unwrap();
        // wrong initial parameters: each base parameter off by up to ±0.3 (SI)
        c.set_parameters(&(&beta + DVector::from_vec(dpi))).unwrap();
        let mut plant = NativePlant::new(&r, IntegratorConfig::Rk4 { step: 1e-4 }).unwrap();
        let mut x0 = initial_on_reference(&r, &traj);
        perturb(&r, &mut x0, &dq, &dqd);
        plant.reset(&x0).unwrap();

        let (dt, steps) = (1e-4, 30_000);
        let mut rs = ReferenceSample::zeros(3);
        let mut est = Estimate::zeros(3);
        let y = Measurement::zeros(3);
        let mut tau = DVector::zeros(3);
        let (mut v0, mut v_prev, mut dissipated, mut last) = (0.0, 0.0, 0.0, 0.0);
        for k in 0..=steps {
            #[allow(clippy::cast_precision_loss)]
            let t = f64::from(k) * dt;
            traj.sample(t, &mut rs);
            let x = plant.state();
            let v = c.lyapunov(&x.q, &x.qd, &rs, &beta).unwrap();
            let rkr: f64 = (0..3).map(|i| {
                let ri = x.qd[i] - rs.qd[i] + lambda[i] * (x.q[i] - rs.q[i]);
                kd[i] * ri * ri
            }).sum();
            if k == 0 {
                v0 = v;
            } else {
                dissipated += 0.5 * (last + rkr) * dt;
                prop_assert!(v <= v_prev + 1e-5 * v0,
                    "V rose at t = {t}: {v_prev:.6e} -> {v:.6e} (V0 = {v0:.3e})");
            }
            last = rkr;
            v_prev = v;
            if k == steps {
                break;
            }
            est.set_from_state(plant.state());
            c.compute(&ControlInput::new(t, dt, &rs, &est, &y), &mut tau).unwrap();
            plant.step(&tau, dt).unwrap();
        }
        let drop = v0 - v_prev;
        prop_assert!(drop > 0.0 && (drop - dissipated).abs() < 0.01 * v0,
            "V0 − V = {drop:.4e} vs ∫ rᵀK_d r dt = {dissipated:.4e} (V0 = {v0:.3e})");
    }
}

/// A robot without friction (Tomei's analysis has none; with the RCMM's
/// regularised Coulomb friction, a viscous slope of ~1400 N·m·s/rad near
/// rest, convergence still holds but takes tens of seconds).
fn frictionless(mut r: Robot) -> Robot {
    for j in &mut r.joints {
        j.friction = Stribeck::none();
    }
    r
}

fn set_point_case(
    r: &Robot,
    alpha: f64,
    c_kp: &[f64],
    zeta: &[f64],
    q_d: &DVector<f64>,
    q0: &DVector<f64>,
    duration: f64,
) -> Result<(), TestCaseError> {
    let n = r.model.dof();
    let min_kp = tomei_min_kp(&r.joints, alpha);
    let (_, m_max) = link_inertia_range(&r.model).unwrap();
    let mut kp = DVector::zeros(n);
    let mut kd = DVector::zeros(n);
    for i in 0..n {
        let j = &r.joints[i];
        kp[i] = c_kp[i] * min_kp[i];
        // damping ratio ζ of the rigid PD loop at the link,
        // N² k_d = 2 ζ √(N² k_p (M_ii + N² J))
        let nn = j.gear_ratio;
        kd[i] = 2.0 * zeta[i] * (kp[i] * (m_max[i] + j.reflected_inertia())).sqrt() / nn;
    }
    let mut c = PdGravity::new(r, kp, kd, PdMode::SetPoint).unwrap();
    prop_assert!(c.chain_stiffness() > alpha);
    let traj = Constant {
        position: q_d.clone(),
    };
    let start = Constant {
        position: q0.clone(),
    };
    let x0 = common::initial_at_rest(r, &start);
    let cfg = Run {
        after: 0.0,
        duration,
        step: 5e-4,
        ..Run::default()
    };
    let m = run(r, &mut c, &traj, &x0, &cfg).map_err(|e| TestCaseError::fail(e.to_string()))?;
    for i in 0..n {
        let e0 = (q0[i] - q_d[i]).abs();
        prop_assert!(
            m.final_error[i] < 0.02 * e0 + 1e-5,
            "joint {i}: |e| = {:.3e} after {duration} s from {e0:.3e}",
            m.final_error[i]
        );
    }
    Ok(())
}

fn rcmm_alpha() -> f64 {
    static A: OnceLock<f64> = OnceLock::new();
    *A.get_or_init(|| gravity_gradient_bound(&rcmm(1.0).model).unwrap().0)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// PD with gravity compensation, set point: k_p between 1.5 and 10 times
    /// Tomei's bound `K α / (N² (K − α))`, k_d from a damping ratio of the
    /// rigid PD loop in [0.5, 2]; the single link from a random start to a
    /// random set point, and the frictionless RCMM.
    #[test]
    fn pd_set_point_converges_above_the_tomei_bound(
        c_kp in proptest::collection::vec(1.5..10.0f64, 3),
        zeta in proptest::collection::vec(0.5..2.0f64, 3),
        ends in proptest::collection::vec((-1.0..1.0f64, -1.0..1.0f64), 3),
    ) {
        let link = single_link(1.0);
        let alpha = gravity_gradient_bound(&link.model).unwrap().0;
        prop_assert!((alpha - 4.905).abs() < 1e-3);
        set_point_case(&link, alpha, &c_kp[..1], &zeta[..1],
            &DVector::from_element(1, 1.2 * ends[0].0), &DVector::from_element(1, 1.2 * ends[0].1), 8.0)?;
        let r = frictionless(rcmm(1.0));
        let lim = [1.2, 0.8, 0.1];
        let q_d = DVector::from_iterator(3, (0..3).map(|i| lim[i] * ends[i].0 * if i == 2 { 0.0 } else { 1.0 } + if i == 2 { 0.1 } else { 0.0 }));
        let q0 = DVector::from_iterator(3, (0..3).map(|i| if i == 2 { 0.1 + 0.05 * ends[i].1 } else { lim[i] * ends[i].1 }));
        set_point_case(&r, rcmm_alpha(), &c_kp, &zeta, &q_d, &q0, 12.0)?;
    }
}
