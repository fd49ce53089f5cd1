//! Identification tests: exact recovery from noise-free inverse-dynamics
//! data and unidentifiable excitation (the whole procedure on simulated
//! encoders is tested with `flexjoint_scenario::identify`).

use std::path::{Path, PathBuf};

use flexjoint_core::{ReferenceSample, Trajectory};
use flexjoint_ident::{
    design, fit, DesignOptions, ExcitationBounds, FitMethod, IdentError, Samples, Stacked,
    Structure,
};
use flexjoint_model::{rnea, Data, Robot};
use nalgebra::DVector;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn rcmm() -> Robot {
    Robot::from_file(root().join("robots/rcmm/rcmm.toml")).unwrap()
}

fn bounds(n: usize) -> ExcitationBounds {
    ExcitationBounds {
        centre: DVector::from_vec(vec![0.0, 0.0, 0.1]),
        amplitude: DVector::from_vec(vec![1.2, 0.8, 0.08]),
        max_velocity: DVector::from_vec(vec![1.6, 2.0, 0.16]),
        hold: vec![false; n],
    }
}

/// Inverse-dynamics torques `M q̈ + C q̇ + G + F(q̇)` of the true robot along
/// `traj`, sampled every `h` over `duration` (no filtering, no noise).
fn exact_samples(robot: &Robot, traj: &dyn Trajectory, h: f64, duration: f64) -> Samples {
    let n = robot.model.dof();
    let mut data = Data::new(&robot.model);
    let mut r = ReferenceSample::zeros(n);
    let mut s = Samples {
        t: Vec::new(),
        q: Vec::new(),
        qd: Vec::new(),
        qdd: Vec::new(),
        tau: Vec::new(),
    };
    let steps = (duration / h).round() as usize;
    for k in 0..steps {
        let t = k as f64 * h;
        traj.sample(t, &mut r);
        let tau = rnea(&robot.model, &mut data, &r.q, &r.qd, &r.qdd)
            .unwrap()
            .clone();
        let f = DVector::from_fn(n, |i, _| robot.joints[i].friction.force(r.qd[i]));
        s.t.push(t);
        s.q.push(r.q.clone());
        s.qd.push(r.qd.clone());
        s.qdd.push(r.qdd.clone());
        s.tau.push(tau + f);
    }
    s
}

#[test]
fn noise_free_data_recover_the_true_parameters() {
    let robot = rcmm();
    let n = robot.model.dof();
    // a prior 20 % off in inertia (the design model); the Stribeck
    // exponents start 2x off
    let mut prior = robot.clone();
    prior.model = robot
        .model
        .with_inertial_parameters(&(robot.model.inertial_parameters() * 1.2))
        .unwrap();
    let s = Structure::new(&prior.model, &prior.joints, true).unwrap();
    let (x_true, f4_true) = s.parameters_of(&robot.model, &robot.joints).unwrap();
    let exc = design(
        &prior.model,
        &s,
        &(f4_true.clone() * 2.0),
        &bounds(n),
        &DesignOptions {
            harmonics: 5,
            omega: 2.0 * std::f64::consts::PI * 0.1,
            iterations: 300,
            seed: 3,
        },
    )
    .unwrap();
    assert!(exc.condition_number.is_finite());
    let samples = exact_samples(&robot, &exc.trajectory, 0.01, exc.trajectory.period());
    let st = Stacked::new(&robot.model, &s, &samples, None, None).unwrap();
    for method in [FitMethod::Ols, FitMethod::Wls] {
        let f = fit(&st, &s, method, &(f4_true.clone() * 2.0)).unwrap();
        let scale = x_true.amax();
        let names = s.names();
        for (k, name) in names.iter().enumerate().take(s.linear_len()) {
            if name.starts_with("d3.") {
                continue; // see below
            }
            let (e, t) = (f.linear[k], x_true[k]);
            assert!(
                (e - t).abs() <= 1e-6 * t.abs().max(1e-3 * scale),
                "{method:?} {name}: estimate {e}, true {t}"
            );
        }
        // d3: with f34 = 0.202 s/m and |v| ≤ 0.16 m/s, e^(-f34 |v|) stays
        // within 3 % of 1, so stiction and Coulomb are nearly the same
        // column: only their sum is determined to 1e-6 (the split and the
        // exponent are not; docs/identification.md)
        let k3 = names.iter().position(|x| x == "d3.coulomb").unwrap();
        let (sum_e, sum_t) = (f.linear[k3] + f.linear[k3 + 1], x_true[k3] + x_true[k3 + 1]);
        assert!(
            (sum_e - sum_t).abs() <= 1e-3 * sum_t,
            "{method:?} d3 static friction: {sum_e} vs {sum_t}"
        );
        for i in 0..2 {
            let (e, t) = (f.stribeck[i], f4_true[i]);
            assert!(
                (e - t).abs() <= 1e-6 * t,
                "{method:?} Stribeck exponent of joint {i}: estimate {e}, true {t}"
            );
        }
        // torques are 3 to 30 N·m RMS: the residual is at the round-off level
        assert!(
            f.residual_rms.iter().all(|r| *r < 1e-7),
            "{:?}",
            f.residual_rms
        );
    }
}

#[test]
fn a_joint_that_never_moves_is_unidentifiable() {
    let robot = rcmm();
    let n = robot.model.dof();
    let s = Structure::new(&robot.model, &robot.joints, true).unwrap();
    let (_, f4) = s.parameters_of(&robot.model, &robot.joints).unwrap();
    let mut b = bounds(n);
    b.hold[2] = true;
    let exc = design(
        &robot.model,
        &s,
        &f4,
        &b,
        &DesignOptions {
            harmonics: 4,
            omega: 2.0 * std::f64::consts::PI * 0.1,
            iterations: 50,
            seed: 1,
        },
    )
    .unwrap();
    let samples = exact_samples(&robot, &exc.trajectory, 0.02, exc.trajectory.period());
    let st = Stacked::new(&robot.model, &s, &samples, None, None).unwrap();
    match fit(&st, &s, FitMethod::Wls, &f4) {
        Err(IdentError::Unidentifiable { parameters, .. }) => {
            for p in ["d3.coulomb", "d3.stiction", "d3.viscous", "d3.stribeck"] {
                assert!(
                    parameters.iter().any(|x| x == p),
                    "{p} not in {parameters:?}"
                );
            }
            // the joints that move keep their friction identifiable
            assert!(
                !parameters.iter().any(|x| x.starts_with("q1.")),
                "{parameters:?}"
            );
        }
        other => panic!("expected an unidentifiable report, got {other:?}"),
    }
}
