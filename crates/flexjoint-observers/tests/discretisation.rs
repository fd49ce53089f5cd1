//! The discretisation of the EHGO and of the link-extended EHGO at the
//! control rate: stable where explicit Euler is not (the friction slope at
//! rest), and first-order accurate.

use flexjoint_core::{Estimate, FlexState, Measurement, Observer, Plant};
use flexjoint_model::{crba, gravity, Data, Robot};
use flexjoint_observers::{
    error_map, spectral_radius, HighGain, HighGainGains, LinkExtendedGains, LinkExtendedHighGain,
    StateObserver,
};
use flexjoint_sim::{IntegratorConfig, NativePlant};
use nalgebra::DVector;

fn robot(rel: &str) -> Robot {
    Robot::from_file(format!("{}/../../{rel}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn friction_slope_at_rest_is_stable_only_when_taken_implicitly() {
    let r = robot("robots/rcmm/rcmm.toml");
    let q0 = DVector::from_vec(vec![0.0, 0.0, 0.1]);
    let mut data = Data::new(&r.model);
    let m = crba(&r.model, &mut data, &q0).unwrap().clone();
    let g = gravity(&r.model, &mut data, &q0).unwrap().clone();
    let t = 1e-3;
    // explicit Euler on the link velocity alone: v⁺ = (1 − T F'(0)/M11) v
    let rate = r.joints[0].friction.derivative(0.0) / m[(0, 0)];
    assert!(rate > 2000.0, "{rate}");
    assert!(
        (1.0 - t * rate).abs() > 1.0,
        "explicit Euler would be stable"
    );
    // the scheme of HighGain: the error map at rest is a contraction
    let obs = HighGain::ehgo(&r, &HighGainGains::paper()).unwrap();
    let mut x = FlexState::zeros(3);
    x.q.copy_from(&q0);
    let mut tau = DVector::zeros(3);
    for (i, j) in r.joints.iter().enumerate() {
        x.theta[i] = j.gear_ratio * (q0[i] + g[i] / j.stiffness().unwrap());
        tau[i] = g[i] / j.gear_ratio;
    }
    let mut y = Measurement::zeros(3);
    y.set_from_state(0.0, &x);
    let mut o: Box<dyn StateObserver> = Box::new(obs);
    o.reset(&y);
    let mut e = Estimate::zeros(3);
    e.set_from_state(&x);
    o.set_estimate(&e);
    let rho = spectral_radius(&error_map(o.as_ref(), &y, &tau, t)).unwrap();
    assert!(rho < 1.0, "{rho}");
    // and the exact estimate is a fixed point
    o.update(&y, &tau, t);
    let est = o.estimate();
    assert!(
        (est.qd.norm() + est.thetad.norm() + est.sigma.norm()) < 1e-9,
        "{est:?}"
    );
    // the same for the link-extended observer with the tuned gains, whose
    // δ̂ must stay zero at the exact estimate
    let link = LinkExtendedHighGain::new(&r, &LinkExtendedGains::tuned()).unwrap();
    let mut o: Box<dyn StateObserver> = Box::new(link.clone());
    o.reset(&y);
    o.set_estimate(&e);
    let rho = spectral_radius(&error_map(o.as_ref(), &y, &tau, t)).unwrap();
    assert!(rho < 1.0, "ehgo_link: {rho}");
    let mut link = link;
    link.reset(&y);
    link.set_estimate(&e);
    link.update(&y, &tau, t);
    let est = link.estimate();
    let delta: f64 = link.link_disturbance().iter().map(|d| d.abs()).sum();
    assert!(
        (est.qd.norm() + est.thetad.norm() + est.sigma.norm() + delta) < 1e-9,
        "{est:?} δ̂ {:?}",
        link.link_disturbance()
    );
}

/// RMS link- and motor-velocity errors of the EHGO with an exact model on
/// the noise-free single link swung by a sinusoid, for t in [1, 3] s.
fn velocity_error(period: f64) -> (f64, f64) {
    let r = robot("robots/single-link/single-link.toml");
    let mut obs = HighGain::ehgo(&r, &HighGainGains::paper()).unwrap();
    velocity_error_of(&mut obs, &r, period)
}

/// The same for `obs` on `r` (the single link).
fn velocity_error_of(obs: &mut dyn Observer, r: &Robot, period: f64) -> (f64, f64) {
    let mut plant = NativePlant::new(
        r,
        IntegratorConfig::Rk4 {
            step: period / 10.0,
        },
    )
    .unwrap();
    plant.reset(&FlexState::zeros(1)).unwrap();
    let mut y = Measurement::zeros(1);
    plant.measure(&mut y);
    obs.reset(&y);
    let mut tau = DVector::zeros(1);
    let (mut s_link, mut s_motor, mut count) = (0.0, 0.0, 0.0);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = (3.0 / period).round() as usize;
    for k in 0..steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * period;
        tau[0] = 0.02 * (2.0 * t).sin();
        plant.step(&tau, period).unwrap();
        plant.measure(&mut y);
        obs.update(&y, &tau, period);
        if t >= 1.0 {
            let e = obs.estimate();
            let x = plant.state();
            s_link += (e.qd[0] - x.qd[0]).powi(2);
            s_motor += (e.thetad[0] - x.thetad[0]).powi(2);
            count += 1.0;
        }
    }
    ((s_link / count).sqrt(), (s_motor / count).sqrt())
}

#[test]
fn discretisation_error_is_first_order_in_the_period() {
    let (l1, m1) = velocity_error(1e-3);
    let (l2, m2) = velocity_error(5e-4);
    let (l4, m4) = velocity_error(2.5e-4);
    // measured at 1 kHz: 2.3e-3 rad/s on the link
    // and 0.23 rad/s on the motor (2.3e-3 rad/s at the link through N = 100)
    assert!(l1 < 5e-3 && m1 < 0.5, "{l1} {m1}");
    // halving the period halves the error (order 1, ratio 2 ± 25 %)
    for (a, b) in [(l1, l2), (l2, l4), (m1, m2), (m2, m4)] {
        let ratio = a / b;
        assert!((1.5..2.5).contains(&ratio), "ratio {ratio} ({a} / {b})");
    }
}

#[test]
fn link_extended_discretisation_is_first_order_in_the_period() {
    let r = robot("robots/single-link/single-link.toml");
    let mut errors = Vec::new();
    for period in [1e-3, 5e-4, 2.5e-4] {
        let mut obs = LinkExtendedHighGain::new(&r, &LinkExtendedGains::tuned()).unwrap();
        errors.push(velocity_error_of(&mut obs, &r, period));
    }
    let (l1, m1) = errors[0];
    // measured at 1 kHz: see docs/observers.md ("Accuracy")
    assert!(l1 < 5e-3 && m1 < 0.5, "{l1} {m1}");
    for w in errors.windows(2) {
        for (a, b) in [(w[0].0, w[1].0), (w[0].1, w[1].1)] {
            let ratio = a / b;
            assert!((1.5..2.5).contains(&ratio), "ratio {ratio} ({a} / {b})");
        }
    }
}
