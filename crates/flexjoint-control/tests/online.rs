//! The online identification recovers the model from consistent data: a
//! smooth trajectory whose measured spring torque is exactly the link-side
//! torque of the true model (`M q̈ + C q̇ + G + F = K (θ/N − q)`), with the
//! estimator started from a model 10 % off, with a 10 Hz filter.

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
    let mut id = OnlineIdentification::new(
        &prior,
        OnlineOptions {
            filter_hz: 10.0,
            ..OnlineOptions::new(n)
        },
    )
    .unwrap();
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
    // measured 0.0998 -> 0.0045: what remains is the error of evaluating
    // the nonlinear regressor at filtered signals (docs/controllers.md)
    assert!(
        after < 0.1 * before && after < 0.01,
        "excited-subspace error {before} -> {after}"
    );
    let (_, rank) = id.excitation();
    assert!(rank >= id.base_len(), "rank {rank} of {}", x_true.len());
}
