//! The online identification recovers the model from consistent data: a
//! smooth trajectory whose measured spring torque is exactly the link-side
//! torque of the true model (`M q̈ + C q̇ + G + F = K (θ/N − q)`), with the
//! estimator started from a model 10 % off (default 5 Hz filter).

use std::path::Path;

use flexjoint_control::{OnlineIdentification, OnlineOptions};
use flexjoint_core::Measurement;
use flexjoint_model::{rnea, Data, Robot};
use nalgebra::DVector;

#[test]
fn online_identification_converges_on_consistent_data() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let truth = Robot::from_file(root.join("rcmm/rcmm.toml")).unwrap();
    let mut prior = truth.clone();
    prior.model = truth
        .model
        .with_inertial_parameters(&(truth.model.inertial_parameters() * 1.1))
        .unwrap();
    for j in &mut prior.joints {
        j.friction.coulomb *= 1.1;
        j.friction.stiction *= 0.8;
        j.friction.viscous *= 1.1;
    }
    let n = truth.model.dof();
    let mut id = OnlineIdentification::new(&prior, OnlineOptions::new(n)).unwrap();
    let x_true = id.coordinates_of(&truth).unwrap();
    let x_prior = id.coordinates_of(&prior).unwrap();
    assert_eq!(id.estimate(), &x_prior);

    let mut data = Data::new(&truth.model);
    let mut y = Measurement::zeros(n);
    let (mut q, mut v, mut a) = (DVector::zeros(n), DVector::zeros(n), DVector::zeros(n));
    // three incommensurate sinusoids per joint excite the inertial, gravity
    // and friction columns
    let amp = [[0.8, 0.3], [0.7, 0.25], [0.02, 0.01]];
    let w = [[1.1, 2.9], [1.7, 3.7], [2.3, 4.3]];
    let off = [0.0, 0.0, 0.06];
    let dt = 1e-3;
    for k in 0..20_000 {
        #[allow(clippy::cast_precision_loss)]
        let t = k as f64 * dt;
        for i in 0..n {
            q[i] = off[i];
            v[i] = 0.0;
            a[i] = 0.0;
            for m in 0..2 {
                let (c, om) = (amp[i][m], w[i][m]);
                q[i] += c * (om * t).sin();
                v[i] += c * om * (om * t).cos();
                a[i] -= c * om * om * (om * t).sin();
            }
        }
        let tau = rnea(&truth.model, &mut data, &q, &v, &a).unwrap().clone();
        for (i, j) in truth.joints.iter().enumerate() {
            let tau_i = tau[i] + j.friction.force(v[i]);
            y.q[i] = q[i];
            y.theta[i] = j.motor_angle_for(q[i], tau_i);
        }
        id.update(&y, Some(&v), dt).unwrap();
    }
    let info = id.information().clone();
    let before = id.excited_error(&x_prior, &x_true, &info);
    let after = id.excited_error(id.estimate(), &x_true, &info);
    assert!(
        before > 0.05,
        "the prior is {before} off along the excitation"
    );
    // measured 0.0998 -> 7.9e-6 (rounding and the finite-difference Ṁ q̇)
    assert!(
        after < 1e-3 * before && after < 1e-4,
        "excited-subspace error {before} -> {after}"
    );
    let (_, rank) = id.excitation();
    assert!(rank >= id.base_len(), "rank {rank} of {}", x_true.len());
    // the composite law's prediction-error gradient of the latest rows
    // vanishes at the truth (up to the discretisation) and not at the prior
    let mut g = DVector::zeros(x_true.len());
    assert!(id.prediction_gradient(&x_prior, &mut g).unwrap());
    let at_prior = g.norm();
    id.prediction_gradient(&x_true, &mut g).unwrap();
    let at_truth = g.norm();
    assert!(
        at_prior > 0.0 && at_truth < 1e-3 * at_prior,
        "prediction gradient {at_prior:.3e} at the prior, {at_truth:.3e} at the truth"
    );
}

mod common;

use common::{initial_on_reference, rcmm, rcmm_reference, run, wrong_model, Run};
use flexjoint_control::{ExactGains, ExactOnline, ExactOnlineOptions, ExactOptions, ExactTracking};
use proptest::prelude::*;

proptest! {
    #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

    /// Inside the exact law's gain rule (the shipped poles, integral
    /// action) and for model errors of ±20 % per body and per friction
    /// coefficient, with exact state feedback on the RCMM: the
    /// online-identified law stays bounded and its error over the last 2 s
    /// of 20 s is below the exact law's on the same wrong model. Over 302
    /// random cases (`PROPTEST_CASES=300`, release) the ratio online/exact
    /// was 0.05 (q1) and 0.04 (q2) at the median, 0.21 / 0.48 at the 99th
    /// percentile and 0.33 / 0.89 at worst: the estimate has not converged
    /// in 20 s on every model, so "at most half", claimed first, fails on q2
    /// for about 1 % of the models (the case in online.proptest-regressions).
    #[test]
    fn exact_online_beats_exact_for_model_errors_within_twenty_percent(
        body in proptest::collection::vec(0.8..1.2f64, 3),
        friction in proptest::collection::vec(0.8..1.2f64, 9),
    ) {
        let truth = rcmm(1.0);
        let model = wrong_model(&truth, &body, &friction);
        let gains = || ExactGains::with_integral_from_omega(&DVector::from_vec(vec![40.0, 40.0, 60.0]));
        let traj = rcmm_reference();
        let x0 = initial_on_reference(&truth, &traj);
        let cfg = Run { duration: 20.0, after: 6.0, ..Run::default() };
        let mut exact = ExactTracking::new(&model, gains(), ExactOptions::default()).unwrap();
        let e = run(&truth, &mut exact, &traj, &x0, &cfg)
            .map_err(|e| TestCaseError::fail(format!("exact: {e}")))?;
        let mut online = ExactOnline::new(&model, gains(), ExactOnlineOptions::new(3)).unwrap();
        let o = run(&truth, &mut online, &traj, &x0, &cfg)
            .map_err(|e| TestCaseError::fail(format!("exact_online: {e}")))?;
        for i in 0..2 {
            prop_assert!(o.max[i] < 0.05, "joint {i}: max error {:.3e}", o.max[i]);
            prop_assert!(
                o.late_max[i] < e.late_max[i],
                "joint {i}: last 2 s exact {:.3e}, online {:.3e}", e.late_max[i], o.late_max[i]
            );
        }
    }
}
