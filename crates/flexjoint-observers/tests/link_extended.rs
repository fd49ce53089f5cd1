//! The link-extended high-gain observer (`LinkExtendedHighGain`):
//!
//! - on an analytic motion with a constant link-side disturbance δ and an
//!   exact model, δ̂ converges to δ and q̂̇ to q̇, where the EHGO keeps the
//!   velocity bias `ε (α₁/α₂) δ` of docs/observers.md;
//! - property: for random Hurwitz gains and ε within the documented
//!   conditions (the sampled chains stable at T, `ε ≤ 0.5/ω` per joint)
//!   the linearised error map on the RCMM is a contraction, and the
//!   estimation error converges on a linear plant with a random constant δ;
//! - bad gains are rejected with one-line messages naming the key.

use std::path::Path;

use flexjoint_core::{Estimate, FlexState, Measurement, Observer};
use flexjoint_model::{crba, gravity, Data, Robot};
use flexjoint_observers::{
    chain_spectral_radius, error_map, spectral_radius, HighGain, HighGainGains, LinkExtendedGains,
    LinkExtendedHighGain, StateObserver,
};
use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../"))
}

fn robot(rel: &str) -> Robot {
    Robot::from_file(root().join(rel)).unwrap()
}

/// Spong's single link with gravity switched off: a linear plant,
/// `I q̈ = K(θ/N − q) + I δ`, `J θ̈ + B θ̇ + K(θ/N − q)/N = τ`.
fn weightless_link() -> Robot {
    let path = root().join("robots/single-link/single-link.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let text = text.replace("gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, 0.0, 0.0]");
    assert!(text.contains("gravity = [0.0, 0.0, 0.0]"));
    Robot::from_toml_str(&text, &path).unwrap()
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

/// The analytic motion of the weightless link under a constant link-side
/// disturbance δ: uniform acceleration `a` from the velocity `v0`, the
/// spring deflection `d = I (a − δ)/K` and the motor torque
/// `τ = J N a + K d/N` constant (B = 0). Returns `(q, q̇, θ, τ)` at `t`.
fn uniform(r: &Robot, delta: f64, a: f64, v0: f64, t: f64) -> (f64, f64, f64, f64) {
    let j = &r.joints[0];
    let k = j.stiffness().unwrap();
    let n = j.gear_ratio;
    let inertia = 0.26; // robots/single-link/README.md
    assert_eq!(j.motor_damping, 0.0);
    let d = inertia * (a - delta) / k;
    let tau = j.motor_inertia * n * a + k * d / n;
    let q = v0 * t + 0.5 * a * t * t;
    (q, v0 + a * t, n * (q + d), tau)
}

/// Runs `obs` for `duration` at period `t` on the analytic motion; returns
/// the largest |q̂̇ − q̇| and |σ̂| over the last 10 %.
fn run_uniform(
    obs: &mut dyn Observer,
    r: &Robot,
    delta: f64,
    period: f64,
    duration: f64,
) -> (f64, f64) {
    let (a, v0) = (0.3, 0.1);
    let mut y = Measurement::zeros(1);
    let (q, _, th, tau) = uniform(r, delta, a, v0, 0.0);
    y.q[0] = q;
    y.theta[0] = th;
    obs.reset(&y);
    let tau = DVector::from_element(1, tau);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = (duration / period).round() as usize;
    let (mut vel, mut sig) = (0.0_f64, 0.0_f64);
    for k in 1..=steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * period;
        let (q, qd, th, _) = uniform(r, delta, a, v0, t);
        y.t = t;
        y.q[0] = q;
        y.theta[0] = th;
        obs.update(&y, &tau, period);
        if k * 10 > steps * 9 {
            let e = obs.estimate();
            vel = vel.max((e.qd[0] - qd).abs());
            sig = sig.max(e.sigma[0].abs());
        }
    }
    (vel, sig)
}

#[test]
fn constant_link_disturbance_is_estimated_and_leaves_no_velocity_bias() {
    let r = weightless_link();
    let (delta, eps, period) = (0.8, 0.02, 1e-3);
    let gains = LinkExtendedGains {
        epsilon: vec![eps],
        ..LinkExtendedGains::tuned()
    };
    let mut obs = LinkExtendedHighGain::new(&r, &gains).unwrap();
    let (vel, sig) = run_uniform(&mut obs, &r, delta, period, 3.0);
    let d_hat = obs.link_disturbance()[0];
    // δ̂ is exact at the fixed point; the velocity lags by T a/2 = 1.5e-4
    // rad/s, the semi-implicit Euler prediction's error for a uniform
    // acceleration a (the position is predicted with the new velocity)
    assert!((d_hat - delta).abs() < 1e-6, "δ̂ = {d_hat}, δ = {delta}");
    assert!(vel < 0.6 * period * 0.3, "velocity error {vel}");
    assert!(sig < 1e-6, "σ̂ = {sig} (the motor side is exact)");
    let mut torque = [0.0];
    obs.link_disturbance_torque(&mut torque);
    assert!((torque[0] - 0.26 * d_hat).abs() < 1e-9, "{torque:?}");
    // the EHGO with the same ε keeps the bias ε (α₁/α₂) δ of
    // docs/observers.md, reduced by the spring term of the model, which
    // adds K/I to the link gain α₂/ε² at the equilibrium of the error:
    // (α₁/ε) δ / (α₂/ε² + K/I) = 0.0223 rad/s (measured 0.0219)
    let ehgo_gains = HighGainGains {
        epsilon: vec![eps],
        ..HighGainGains::paper()
    };
    let mut ehgo = HighGain::ehgo(&r, &ehgo_gains).unwrap();
    let (vel_ehgo, _) = run_uniform(&mut ehgo, &r, delta, period, 3.0);
    let bias = (3.0 / eps) * delta / (2.0 / (eps * eps) + 100.0 / 0.26);
    assert!(
        (vel_ehgo - bias).abs() < 0.05 * bias,
        "EHGO velocity error {vel_ehgo}, predicted bias {bias}"
    );
}

#[test]
fn bad_gains_are_rejected_with_one_line_naming_the_key() {
    let r = robot("robots/rcmm/rcmm.toml");
    let cases: [(LinkExtendedGains, &str); 6] = [
        (
            LinkExtendedGains {
                alpha: vec![1.0, 1.0, 2.0],
                ..LinkExtendedGains::tuned()
            },
            "observer.alpha = [1.0, 1.0, 2.0]",
        ),
        (
            LinkExtendedGains {
                alpha: vec![3.0, 2.0],
                ..LinkExtendedGains::tuned()
            },
            "observer.alpha: expected 3 gains",
        ),
        (
            LinkExtendedGains {
                beta: vec![6.0, f64::NAN, 6.0],
                ..LinkExtendedGains::tuned()
            },
            "observer.beta = [6.0, NaN, 6.0]",
        ),
        (
            LinkExtendedGains {
                epsilon: vec![0.0],
                ..LinkExtendedGains::tuned()
            },
            "observer.epsilon = 0",
        ),
        (
            LinkExtendedGains {
                epsilon: vec![0.01, f64::NAN, 0.01],
                ..LinkExtendedGains::tuned()
            },
            "observer.epsilon = NaN",
        ),
        (
            LinkExtendedGains {
                epsilon: vec![0.01, 0.01],
                ..LinkExtendedGains::tuned()
            },
            "observer.epsilon: expected 1 value or 3",
        ),
    ];
    for (g, expected) in cases {
        let e = LinkExtendedHighGain::new(&r, &g).unwrap_err();
        let m = flexjoint_testkit::one_line(&e);
        assert!(m.contains(expected), "{m:?} should contain {expected:?}");
    }
}

/// `ω_i = √max(K_i/M_ii, K_i/(N_i² J_i))` per joint at `q`.
fn stiffest(r: &Robot, q: &DVector<f64>) -> Vec<f64> {
    let mut data = Data::new(&r.model);
    let m = crba(&r.model, &mut data, q).unwrap().clone();
    r.joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let k = j.stiffness().unwrap();
            (k / m[(i, i)]).max(k / j.reflected_inertia()).sqrt()
        })
        .collect()
}

/// Spectral radius of the observer's error map at rest at `q0` (the
/// springs holding gravity, the exact estimate) and moving at `qd`.
fn error_map_radius(obs: &LinkExtendedHighGain, q0: &DVector<f64>, qd: &[f64], t: f64) -> f64 {
    let r = obs.robot();
    let n = q0.len();
    let mut data = Data::new(&r.model);
    let g = gravity(&r.model, &mut data, q0).unwrap().clone();
    let mut x = FlexState::zeros(n);
    x.q.copy_from(q0);
    let mut tau = DVector::zeros(n);
    for (i, j) in r.joints.iter().enumerate() {
        x.theta[i] = j.gear_ratio * (q0[i] + g[i] / j.stiffness().unwrap());
        tau[i] = g[i] / j.gear_ratio;
        x.qd[i] = qd[i];
        x.thetad[i] = j.gear_ratio * qd[i];
    }
    let mut y = Measurement::zeros(n);
    y.set_from_state(0.0, &x);
    let mut o: Box<dyn StateObserver> = Box::new(obs.clone());
    o.reset(&y);
    let mut e = Estimate::zeros(n);
    e.set_from_state(&x);
    o.set_estimate(&e);
    spectral_radius(&error_map(o.as_ref(), &y, &tau, t)).unwrap()
}

/// Exact zero-order-hold map of the weightless link,
/// `x = (q, q̇, θ, θ̇)`, inputs `(τ, δ)`: `(Φ, Γ)`.
fn link_zoh(r: &Robot, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let j = &r.joints[0];
    let (k, n, jm, b) = (
        j.stiffness().unwrap(),
        j.gear_ratio,
        j.motor_inertia,
        j.motor_damping,
    );
    let inertia = 0.26;
    let mut m = DMatrix::zeros(6, 6);
    m[(0, 1)] = 1.0;
    m[(1, 0)] = -k / inertia;
    m[(1, 2)] = k / (n * inertia);
    m[(1, 5)] = 1.0; // δ
    m[(2, 3)] = 1.0;
    m[(3, 0)] = k / (n * jm);
    m[(3, 2)] = -k / (n * n * jm);
    m[(3, 3)] = -b / jm;
    m[(3, 4)] = 1.0 / jm; // τ
    let e = (m * t).exp();
    (
        e.view((0, 0), (4, 4)).into_owned(),
        e.view((0, 4), (4, 2)).into_owned(),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn error_map_is_a_contraction_for_gains_within_the_conditions(
        a_roots in prop::collection::vec(1.0..5.0_f64, 3),
        b_roots in prop::collection::vec(1.0..5.0_f64, 3),
        frac in prop::collection::vec(0.0..1.0_f64, 3),
        q in (-0.7..0.7_f64, -0.5..0.8_f64, 0.05..0.15_f64),
        moving in prop::bool::ANY,
    ) {
        // the RCMM at 10 kHz: the instrument joint's ω = 259 rad/s needs
        // ε ≤ 1.9 ms, and the sampled chains need ε above a few T
        let r = robot("robots/rcmm/rcmm.toml");
        let t = 1e-4;
        let q0 = DVector::from_vec(vec![q.0, q.1, q.2]);
        let alpha = coefficients(&a_roots);
        let beta = coefficients(&b_roots);
        let omega = stiffest(&r, &q0);
        let mut epsilon = Vec::new();
        for (i, w) in omega.iter().enumerate() {
            // the smallest ε with both sampled chains stable, with a margin
            let mut lo = 10.0 * t;
            while chain_spectral_radius(&alpha, lo, t) >= 0.999
                || chain_spectral_radius(&beta, lo, t) >= 0.999
            {
                lo *= 1.05;
            }
            let hi = 0.5 / w;
            prop_assume!(lo < hi);
            epsilon.push(lo + frac[i] * (hi - lo));
        }
        let gains = LinkExtendedGains { epsilon, alpha, beta };
        let obs = LinkExtendedHighGain::new(&r, &gains).unwrap();
        let qd: Vec<f64> = if moving {
            r.joints.iter().map(|j| 10.0 * j.friction.smoothing_velocity).collect()
        } else {
            vec![0.0; 3]
        };
        let rho = error_map_radius(&obs, &q0, &qd, t);
        prop_assert!(rho < 1.0, "spectral radius {rho} for {gains:?}");
    }

    #[test]
    fn error_converges_on_the_linear_link_with_a_constant_disturbance(
        a_roots in prop::collection::vec(1.0..5.0_f64, 3),
        b_roots in prop::collection::vec(1.0..5.0_f64, 3),
        frac in 0.0..1.0_f64,
        delta in -3.0..3.0_f64,
        tau in -0.01..0.01_f64,
        dq in -0.02..0.02_f64,
        dqd in -0.2..0.2_f64,
    ) {
        // the weightless single link at 1 kHz: ω = 19.6 rad/s, ε ≤ 25 ms
        let r = weightless_link();
        let t = 1e-3;
        let alpha = coefficients(&a_roots);
        let beta = coefficients(&b_roots);
        let mut lo = 10.0 * t;
        while chain_spectral_radius(&alpha, lo, t) >= 0.999
            || chain_spectral_radius(&beta, lo, t) >= 0.999
        {
            lo *= 1.05;
        }
        let hi = 0.5 / 19.6;
        prop_assume!(lo < hi);
        let eps = lo + frac * (hi - lo);
        let gains = LinkExtendedGains { epsilon: vec![eps], alpha, beta };
        let mut obs = LinkExtendedHighGain::new(&r, &gains).unwrap();
        let (phi, gamma) = link_zoh(&r, t);
        let u = DVector::from_vec(vec![tau, delta]);
        let tau_v = DVector::from_element(1, tau);
        let mut x = DVector::from_vec(vec![0.1, 0.0, 10.0, 0.0]);
        let mut y = Measurement::zeros(1);
        y.q[0] = x[0];
        y.theta[0] = x[2];
        obs.reset(&y);
        let mut e = obs.estimate().clone();
        e.q[0] += dq;
        e.qd[0] += dqd;
        obs.set_estimate(&e);
        let initial = dq.abs() / eps + dqd.abs() + delta.abs() * eps;
        let (k, n_gear, inertia) = (100.0, 100.0, 0.26);
        let mut acc_max = 0.0_f64;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let steps = (80.0 * eps / t).round() as usize;
        for _ in 0..steps {
            x = &phi * &x + &gamma * &u;
            y.q[0] = x[0];
            y.theta[0] = x[2];
            obs.update(&y, &tau_v, t);
            acc_max = acc_max.max((k / inertia * (x[2] / n_gear - x[0]) + delta).abs());
        }
        let est = obs.estimate();
        let err_v = (est.qd[0] - x[1]).abs();
        let err_d = (obs.link_disturbance()[0] - delta).abs();
        // the residual of the first-order scheme is of order T |q̈| / 2
        prop_assert!(
            err_v < 0.01 * initial + t * acc_max,
            "velocity error {err_v} (scale {initial}, T |q̈| {})", t * acc_max
        );
        prop_assert!(err_d < 0.01 * initial / eps + 0.05, "δ̂ error {err_d}");
    }
}
