//! Identification tests: exact recovery from noise-free inverse-dynamics
//! data, the whole procedure on simulated noise-free encoders, and
//! unidentifiable excitation.

use std::path::{Path, PathBuf};

use flexjoint_core::{ReferenceSample, Trajectory};
use flexjoint_ident::{
    design, fit, identify, DesignOptions, ExcitationBounds, IdentError, Samples, Stacked, Structure,
};
use flexjoint_model::{rnea, Data, Robot};
use flexjoint_scenario::FitMethod;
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

/// The whole procedure on noise-free, finely quantized encoders: the plant
/// is simulated, the data filtered (150 Hz) and differentiated. What is
/// left is the differentiation error at the friction reversals, which falls
/// with the filter bandwidth (docs/identification.md has the table).
/// Documented tolerances: base parameters within 0.1 % (of the larger of the
/// value and 1 % of the largest parameter), Coulomb and viscous within
/// 0.1 %, stiction and Stribeck exponents of joints 1 and 2 within 3 %.
#[test]
fn simulated_noise_free_identification_recovers_friction() {
    let out = std::env::temp_dir().join(format!("flexjoint-ident-{}", std::process::id()));
    let file = root().join("robots/rcmm/scenarios/identification.toml");
    let sets: Vec<String> = [
        "sensors.link.noise_std=0.0",
        "sensors.motor.noise_std=0.0",
        "sensors.link.counts_per_rev=1073741824",
        "sensors.link.counts_per_m=1000000000000",
        "sensors.motor.counts_per_rev=1073741824",
        "identification.design_iterations=200",
        "identification.cutoff_hz=150.0",
        "identification.decimation=3",
        "duration=6.0",
    ]
    .iter()
    .map(|s| (*s).to_owned())
    .collect();
    let id = identify(&file, &sets, &out, &mut |_| {}).unwrap();
    let truth = id.truth.as_ref().unwrap();
    let est = flexjoint_ident::Fit::clone(&id.fit);
    let all: Vec<f64> = est
        .linear
        .iter()
        .chain(est.stribeck.iter())
        .copied()
        .collect();
    let scale = truth.amax();
    for (k, name) in id.names.iter().enumerate() {
        let (e, t) = (all[k], truth[k]);
        let tol = if name.starts_with("d3.") {
            continue; // 1 mN friction of the insertion: below what the data resolve
        } else if name.ends_with(".stiction") || name.ends_with(".stribeck") {
            0.03 * t.abs()
        } else if name.ends_with(".coulomb") || name.ends_with(".viscous") {
            1e-3 * t.abs()
        } else {
            1e-3 * t.abs().max(0.01 * scale)
        };
        assert!(
            (e - t).abs() <= tol,
            "{name}: estimate {e}, true {t}, tolerance {tol}"
        );
    }
    // the identified model file reads back and feeds a scenario
    let r = Robot::from_file(out.join("identified-model.toml")).unwrap();
    assert_eq!(r.model.dof(), 3);
    assert!(out.join("torque_validation.png").exists());
    let rms = id.report["validation_torque_rms"].as_array().unwrap();
    let prior = id.report["validation_torque_rms_prior"].as_array().unwrap();
    for (a, b) in rms.iter().zip(prior) {
        assert!(
            a.as_f64().unwrap() < 0.2 * b.as_f64().unwrap(),
            "{a} vs prior {b}"
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Measured data in the trace format give the same fit as the run that
/// recorded them: the excitation and validation records written by a
/// simulated identification are fed back as `identification.data` and
/// `validation_data`.
#[test]
fn recorded_csv_data_reproduce_the_simulated_fit() {
    let base = std::env::temp_dir().join(format!("flexjoint-ident-csv-{}", std::process::id()));
    let (first, second) = (base.join("sim"), base.join("csv"));
    let file = root().join("robots/rcmm/scenarios/identification.toml");
    let common = [
        "identification.design_iterations=100",
        "identification.periods=2",
        "identification.base_frequency_hz=0.25",
        "identification.skip_s=4.0",
        "duration=6.0",
    ];
    let sets: Vec<String> = common.iter().map(|s| (*s).to_owned()).collect();
    let sim = identify(&file, &sets, &first, &mut |_| {}).unwrap();
    let mut sets2 = sets.clone();
    sets2.push(format!(
        "identification.data={:?}",
        first.join("excitation.csv").display().to_string()
    ));
    sets2.push(format!(
        "identification.validation_data={:?}",
        first.join("validation.csv").display().to_string()
    ));
    let csv = identify(&file, &sets2, &second, &mut |_| {}).unwrap();
    assert!(csv.truth.is_none(), "measured data have no true values");
    assert_eq!(csv.report["data"], "measured");
    assert!(csv.report["parameters"][0]["true"].is_null());
    // same samples, same fit (the CSV holds every value to the last bit; the
    // times are printed to 1 ns)
    let (x, y) = (&sim.fit.linear, &csv.fit.linear);
    for k in 0..x.len() {
        assert!(
            (x[k] - y[k]).abs() <= 1e-6 * x[k].abs().max(1e-6),
            "{}: {} vs {}",
            sim.names[k],
            x[k],
            y[k]
        );
    }
    let a = sim.report["validation_torque_rms"].as_array().unwrap();
    let b = csv.report["validation_torque_rms"].as_array().unwrap();
    for (p, q) in a.iter().zip(b) {
        let (p, q) = (p.as_f64().unwrap(), q.as_f64().unwrap());
        assert!((p - q).abs() <= 1e-6 * p, "validation RMS {p} vs {q}");
    }
    let _ = std::fs::remove_dir_all(&base);
}
