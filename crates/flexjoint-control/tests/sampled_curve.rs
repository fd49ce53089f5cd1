//! `SampledTorqueCurve`: the sample-grid differences of the reference
//! torque against closed forms (single link), their order in the control
//! period, the agreement with the local stencil on the RCMM, one RNEA per
//! sample while the reference continues, and the restarts.

mod common;

use flexjoint_control::{
    AdaptiveController, AdaptiveGains, AdaptiveOptions, FrictionCompensation, SampledTorqueCurve,
    TorqueCurve, WindingDerivatives,
};
use flexjoint_core::{Controller, Estimate, Measurement, ReferenceSample, Trajectory};
use flexjoint_model::{Data, Model, ModelError};
use flexjoint_sim::Sinusoid;
use nalgebra::{DMatrix, DVector};

/// `curve.evaluate` for the reference sample `r` at `t`, one every `dt`.
fn sample_into(
    curve: &mut SampledTorqueCurve,
    model: &Model,
    data: &mut Data,
    t: f64,
    dt: f64,
    r: &ReferenceSample,
) -> Result<(), ModelError> {
    curve.evaluate(model, data, t, dt, &r.q, &r.qd, &r.qdd, &r.q3, &r.q4)
}

/// Single link: `τ = I q̈ + m g l sin q`, so `τ̇ = I q⁽³⁾ + m g l cos q q̇`
/// and `τ̈ = I q⁽⁴⁾ + m g l (cos q q̈ − sin q q̇²)` (robots/single-link).
fn single_link_exact(r: &ReferenceSample) -> (f64, f64, f64) {
    let (i, mgl) = (0.26, 4.905);
    let (q, v, a) = (r.q[0], r.qd[0], r.qdd[0]);
    (
        i * a + mgl * q.sin(),
        i * r.q3[0] + mgl * q.cos() * v,
        i * r.q4[0] + mgl * (q.cos() * a - q.sin() * v * v),
    )
}

/// Largest error of `τ̇, τ̈` on the single link over 2 s of samples at the
/// period `dt`, for `q = 0.2 + 0.8 sin(ω t)`, and the number of restarts.
fn single_link_errors(omega: f64, dt: f64) -> (f64, f64, u64) {
    let robot = common::single_link(1.0);
    let mut data = Data::new(&robot.model);
    let reference = Sinusoid {
        amplitude: DVector::from_element(1, 0.8),
        omega: DVector::from_element(1, omega),
        phase: DVector::zeros(1),
        offset: DVector::from_element(1, 0.2),
    };
    let mut curve = SampledTorqueCurve::new(1);
    let mut r = ReferenceSample::zeros(1);
    let (mut e1, mut e2) = (0.0_f64, 0.0_f64);
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let steps = (2.0 / dt).round() as usize;
    for k in 0..=steps {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt;
        reference.sample(t, &mut r);
        sample_into(&mut curve, &robot.model, &mut data, t, dt, &r).unwrap();
        let (tau, d1, d2) = single_link_exact(&r);
        // the value carries the previous sample's Taylor remainder, I T³ q⁽⁵⁾ / 6 at most
        let remainder = 0.26 * dt.powi(3) * 0.8 * omega.powi(5) / 6.0;
        assert!(
            (curve.value()[0] - tau).abs() <= 1.01 * remainder + 1e-14,
            "t={t}: τ {} vs {tau}",
            curve.value()[0]
        );
        if k == 1 {
            // the first sample after the restart mixes the exact τ_0 with
            // predicted values: its τ̈ carries up to the remainder / T²
            assert!((curve.second()[0] - d2).abs() <= 1.01 * remainder / (dt * dt) + 1e-9);
            continue;
        }
        e1 = e1.max((curve.first()[0] - d1).abs());
        e2 = e2.max((curve.second()[0] - d2).abs());
    }
    (e1, e2, curve.counts().1)
}

#[test]
fn single_link_closed_forms_and_second_order_in_the_period() {
    // slow (the paper's ω = π/3) and fast (20 rad/s) references at 1 kHz
    let omega = std::f64::consts::PI / 3.0;
    let (e1, e2, restarts) = single_link_errors(omega, 1e-3);
    // truncation T² τ⁽³⁾/6 and T² τ⁽⁴⁾/12 with |τ⁽³⁾|, |τ⁽⁴⁾| of a few N·m/s³, N·m/s⁴
    assert_eq!(
        restarts, 1,
        "the reference continues: only the first sample restarts"
    );
    assert!(e1 < 2e-6 && e2 < 2e-6, "ω = π/3, 1 kHz: {e1:e} {e2:e}");

    let (a1, a2, ra) = single_link_errors(20.0, 1e-3);
    let (b1, b2, rb) = single_link_errors(20.0, 5e-4);
    assert_eq!((ra, rb), (1, 1), "continuation at ω = 20 rad/s");
    // |τ̇| ≤ I A ω³ + m g l A ω ≈ 1.7e3 N·m/s and |τ̈| ≈ I A ω⁴ ≈ 3.3e4 N·m/s²,
    // relative truncation (ω T)²/6 = 6.7e-5 at 1 kHz
    assert!(a1 < 0.12 && a2 < 2.2, "ω = 20, 1 kHz: {a1:e} {a2:e}");
    for (name, coarse, fine) in [("τ̇", a1, b1), ("τ̈", a2, b2)] {
        let ratio = coarse / fine;
        assert!(
            (3.5..4.5).contains(&ratio),
            "{name}: halving T divides the error by {ratio} (second order: 4)"
        );
    }
}

#[test]
fn rcmm_matches_the_local_stencil_with_one_rnea_per_sample() {
    let robot = common::rcmm(1.0);
    let n = robot.model.dof();
    let mut data = Data::new(&robot.model);
    let reference = common::rcmm_reference();
    let mut sampled = SampledTorqueCurve::new(n);
    let mut local = TorqueCurve::new(n, 1e-4);
    let mut r = ReferenceSample::zeros(n);
    let dt = 1e-3;
    let mut worst = [0.0_f64; 2];
    let mut scale = [0.0_f64; 2];
    for k in 0..6000 {
        #[allow(clippy::cast_precision_loss)]
        let t = f64::from(k) * dt;
        reference.sample(t, &mut r);
        sample_into(&mut sampled, &robot.model, &mut data, t, dt, &r).unwrap();
        local
            .evaluate(&robot.model, &mut data, &r.q, &r.qd, &r.qdd, &r.q3, &r.q4)
            .unwrap();
        // the value is the previous sample's prediction: Taylor remainder O(T⁵)
        assert!((sampled.value() - local.value()).amax() < 1e-9, "t={t}");
        if k == 1 {
            continue; // the mixed stencil after the restart (single-link test)
        }
        worst[0] = worst[0].max((sampled.first() - local.first()).amax());
        worst[1] = worst[1].max((sampled.second() - local.second()).amax());
        scale[0] = scale[0].max(local.first().amax());
        scale[1] = scale[1].max(local.second().amax());
    }
    assert_eq!(sampled.counts(), (6000, 1));
    // truncation (ω T)²/6 = 1.8e-7 relative for ω = π/3 at 1 kHz
    assert!(
        worst[0] < 1e-6 * scale[0] && worst[1] < 1e-6 * scale[1],
        "sample grid vs local: τ̇ {:e} of {:e}, τ̈ {:e} of {:e}",
        worst[0],
        scale[0],
        worst[1],
        scale[1]
    );
}

/// One evaluation of a fresh curve (three RNEAs at the step `dt`).
fn fresh(
    robot: &flexjoint_model::Robot,
    t: f64,
    dt: f64,
    r: &ReferenceSample,
) -> SampledTorqueCurve {
    let mut c = SampledTorqueCurve::new(robot.model.dof());
    let mut data = Data::new(&robot.model);
    sample_into(&mut c, &robot.model, &mut data, t, dt, r).unwrap();
    c
}

#[test]
fn restarts_on_a_jump_a_gap_a_repeat_a_new_period_and_reset() {
    let robot = common::rcmm(1.0);
    let n = robot.model.dof();
    let mut data = Data::new(&robot.model);
    let reference = common::rcmm_reference();
    let mut jumped = common::rcmm_reference();
    jumped.offset[0] += 0.01;
    let mut curve = SampledTorqueCurve::new(n);
    let mut r = ReferenceSample::zeros(n);
    let mut eval = |curve: &mut SampledTorqueCurve, traj: &Sinusoid, t: f64, dt: f64| {
        traj.sample(t, &mut r);
        sample_into(curve, &robot.model, &mut data, t, dt, &r).unwrap();
        r.clone()
    };
    let dt = 1e-3;
    for k in 0..10 {
        eval(&mut curve, &reference, f64::from(k) * dt, dt);
    }
    assert_eq!(curve.counts(), (10, 1));
    // each event restarts, and the result is that of a fresh curve
    let events: [(&str, &Sinusoid, f64, f64); 5] = [
        ("jump of the reference", &jumped, 10.0 * dt, dt),
        ("back to the reference", &reference, 11.0 * dt, dt),
        ("gap of one sample", &reference, 13.0 * dt, dt),
        ("repeated time", &reference, 13.0 * dt, dt),
        ("new period", &reference, 13.0 * dt + 5e-4, 5e-4),
    ];
    for (i, (what, traj, t, h)) in events.iter().enumerate() {
        let sample = eval(&mut curve, traj, *t, *h);
        assert_eq!(curve.counts().1, 2 + i as u64, "{what}: restart");
        let f = fresh(&robot, *t, *h, &sample);
        assert!(
            (curve.first() - f.first()).amax() < 1e-12
                && (curve.second() - f.second()).amax() < 1e-9,
            "{what}: equals a fresh evaluation"
        );
    }
    let before = curve.counts().1;
    eval(&mut curve, &reference, 13.0 * dt + 1e-3, 5e-4);
    assert_eq!(curve.counts().1, before, "continues after the new period");
    curve.reset();
    eval(&mut curve, &reference, 13.0 * dt + 1.5e-3, 5e-4);
    assert_eq!(curve.counts().1, before + 1, "restarts after reset");

    let mut data = Data::new(&robot.model);
    let err = sample_into(&mut curve, &robot.model, &mut data, 0.0, 0.0, &r).unwrap_err();
    assert!(err.to_string().contains("control period 0 s"), "{err}");
    let short = DVector::zeros(n - 1);
    let err = curve
        .evaluate(
            &robot.model,
            &mut data,
            0.0,
            dt,
            &r.q,
            &r.qd,
            &short,
            &r.q3,
            &r.q4,
        )
        .unwrap_err();
    assert!(err.to_string().contains("q_ddot"), "{err}");
}

/// A change to one reference sample.
type Edit = dyn Fn(&mut ReferenceSample);

#[test]
fn small_jumps_and_non_finite_samples_restart() {
    let robot = common::rcmm(1.0);
    let n = robot.model.dof();
    let mut data = Data::new(&robot.model);
    let reference = common::rcmm_reference();
    let mut curve = SampledTorqueCurve::new(n);
    let mut r = ReferenceSample::zeros(n);
    let dt = 1e-3;
    let mut k = 0_u32;
    // one sample at t_k, with `edit` applied to the reference's sample
    let mut step =
        |curve: &mut SampledTorqueCurve, k: &mut u32, edit: &dyn Fn(&mut ReferenceSample)| {
            let t = f64::from(*k) * dt;
            *k += 1;
            reference.sample(t, &mut r);
            edit(&mut r);
            let ok = sample_into(curve, &robot.model, &mut data, t, dt, &r).is_ok();
            assert!(ok);
            curve.counts().1
        };
    let none = |_: &mut ReferenceSample| {};
    for _ in 0..20 {
        step(&mut curve, &mut k, &none);
    }
    assert_eq!(curve.counts().1, 1);
    // jumps far below any fixed tolerance of the values, but far above the
    // prediction's remainder (≈ 1e-15 rad, 1e-12 rad/s, 2e-10 rad/s² here)
    let edits: [(&str, &Edit); 4] = [
        ("q by 1e-9 rad", &|r| r.q[0] += 1e-9),
        ("q̇ by 1e-8 rad/s", &|r| r.qd[1] += 1e-8),
        ("q̈ by 1e-6 rad/s²", &|r| r.qdd[2] += 1e-6),
        ("q⁽³⁾ not finite", &|r| r.q3[0] = f64::NAN),
    ];
    for (what, edit) in edits {
        let before = curve.counts().1;
        assert_eq!(
            step(&mut curve, &mut k, edit),
            before + 1,
            "{what}: restart"
        );
        // the next clean sample does not continue an edited one either
        assert_eq!(
            step(&mut curve, &mut k, &none),
            before + 2,
            "{what}: then restart"
        );
        for _ in 0..5 {
            step(&mut curve, &mut k, &none);
        }
        assert_eq!(curve.counts().1, before + 2, "{what}: then continue");
        assert!(curve
            .first()
            .iter()
            .chain(curve.second().iter())
            .all(|x| x.is_finite()));
    }
    // a NaN time never continues
    let before = curve.counts().1;
    reference.sample(0.1, &mut r);
    sample_into(&mut curve, &robot.model, &mut data, f64::NAN, dt, &r).unwrap();
    assert_eq!(curve.counts().1, before + 1);
}

#[test]
fn adaptive_law_with_either_scheme_gives_the_same_torque() {
    let robot = common::rcmm(1.0);
    let n = robot.model.dof();
    let p = AdaptiveController::base_parameters_for(&robot.model, false)
        .unwrap()
        .len();
    let make = |scheme, wind| {
        AdaptiveController::new(
            &robot,
            AdaptiveGains {
                lambda: DVector::from_element(n, 5.0),
                kd: DVector::from_element(n, 2.0),
                kv: DVector::from_element(n, 1e-3),
                gamma: DMatrix::identity(p, p),
            },
            AdaptiveOptions {
                winding_derivatives: scheme,
                deflection_feedforward: wind,
                // the rigid-body winding terms only: the friction derivatives
                // along the reference are the same in both schemes
                friction: FrictionCompensation::None,
                ..AdaptiveOptions::default()
            },
        )
        .unwrap()
    };
    let mut grid = make(WindingDerivatives::SampleGrid, true);
    let mut local = make(WindingDerivatives::Local, true);
    let mut unwound = make(WindingDerivatives::SampleGrid, false);
    let reference = common::rcmm_reference();
    let mut r = ReferenceSample::zeros(n);
    let mut est = Estimate::zeros(n);
    let y = Measurement::zeros(n);
    let (mut a, mut b, mut c) = (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n));
    let dt = 1e-3;
    let (mut worst, mut mixed, mut winding) = (0.0_f64, 0.0_f64, 0.0_f64);
    for k in 0..3000 {
        let t = f64::from(k) * dt;
        reference.sample(t, &mut r);
        // an estimate off the reference, so that r ≠ 0 and π̂ moves
        for i in 0..n {
            est.q[i] = r.q[i] + 0.01 * (t + i as f64).sin();
            est.qd[i] = r.qd[i] + 0.02 * (2.0 * t).cos();
            est.theta[i] = robot.joints[i].gear_ratio * est.q[i];
            est.thetad[i] = robot.joints[i].gear_ratio * est.qd[i];
        }
        let input = flexjoint_core::ControlInput::new(t, dt, &r, &est, &y);
        grid.compute(&input, &mut a).unwrap();
        local.compute(&input, &mut b).unwrap();
        unwound.compute(&input, &mut c).unwrap();
        winding = winding.max((&b - &c).amax());
        let d = (&a - &b).amax();
        if k == 1 {
            mixed = d;
        } else {
            worst = worst.max(d);
        }
    }
    // the winding terms agree to the truncation of the sample grid: the
    // reference is a sinusoid of ω = π/3, the torque along it (products of
    // sines through M(q) and C) has harmonics up to 3ω, so (3 ω T)²/6 =
    // 1.6e-6; measured 4.2e-7. The mixed stencil of the first sample after
    // the restart carries T q⁽⁵⁾ ‖∂τ/∂q̈‖/6 in τ̈ (≈ 1e-4 of |τ̈_d| here)
    let omega = std::f64::consts::PI / 3.0;
    let bound = (3.0 * omega * dt).powi(2) / 6.0;
    assert!(
        winding > 1e-3 && worst < bound * winding && mixed < 1e-4 * winding,
        "sample-grid and local winding differ by {worst:e}, {mixed:e} on the mixed sample \
         (winding terms up to {winding:e})"
    );
    assert_eq!(
        grid.winding_counts(),
        (3000, 1),
        "one restart, at the first sample"
    );
    assert_eq!(local.winding_counts(), (0, 0));
    // the next sample would continue; after reset it restarts
    grid.reset();
    reference.sample(3.0, &mut r);
    let input = flexjoint_core::ControlInput::new(3.0, dt, &r, &est, &y);
    grid.compute(&input, &mut a).unwrap();
    assert_eq!(grid.winding_counts(), (3001, 2), "reset restarts");
}
