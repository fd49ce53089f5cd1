//! Energy, convergence-order and rigid-joint tests of the native plant.

use std::path::{Path, PathBuf};

use flexjoint_core::{FlexState, JointParams, Plant, Stribeck};
use flexjoint_model::{gravity, Data, Model, Robot};
use flexjoint_sim::{IntegratorConfig, NativePlant};
use nalgebra::{DVector, Vector3};

fn robot_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots")
        .join(rel)
}

fn without_dissipation(robot: &mut Robot) {
    for j in &mut robot.joints {
        j.friction = Stribeck::none();
        j.motor_damping = 0.0;
    }
}

/// Integrates with τ = 0 and returns the largest |E(t) − E(0)| over the run,
/// sampled every `dt`, and the energy scale used to judge it.
fn energy_drift(plant: &mut NativePlant, x0: &FlexState, dt: f64, t_end: f64) -> (f64, f64) {
    plant.reset(x0).unwrap();
    let e0 = plant.energy().unwrap();
    let scale = e0.link_kinetic + e0.motor_kinetic + e0.spring + e0.gravity.abs();
    let tau = DVector::zeros(plant.dof());
    let mut worst: f64 = 0.0;
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    let n = (t_end / dt).round() as usize;
    for _ in 0..n {
        plant.step(&tau, dt).unwrap();
        let e = plant.energy().unwrap();
        worst = worst.max((e.total() - e0.total()).abs());
    }
    (worst, scale)
}

#[test]
fn single_link_conserves_energy_for_60_s() {
    let mut robot = Robot::from_file(robot_path("single-link/single-link.toml")).unwrap();
    without_dissipation(&mut robot);
    let mut x0 = FlexState::zeros(1);
    x0.q[0] = 1.0; // released from 57° with the motor lagging by 0.5 rad
    x0.theta[0] = 0.5 * robot.joints[0].gear_ratio;
    let drift_at = |h: f64| {
        let mut plant = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: h }).unwrap();
        energy_drift(&mut plant, &x0, 1e-3, 60.0)
    };
    // The drift is integration error, not a modelling inconsistency: it
    // falls like h⁵ ...
    let (d1, scale) = drift_at(1e-3);
    let (d2, _) = drift_at(5e-4);
    let order = (d1 / d2).log2();
    // RK4's amplification factor on an undamped mode is
    // |R(iωh)|² = 1 − (ωh)⁶/72 + O((ωh)⁸), so its energy error per unit time
    // is O(h⁵), one order above the solution error
    assert!(
        (order - 5.0).abs() < 0.3,
        "drift {d1:e} -> {d2:e}: order {order}"
    );
    // ... and at h = 2.5e-4 it is about 1.4e-9 of the energy scale after 60 s
    // (3.5e-7 at 1e-3, divided by 4⁵); we require 1e-8.
    let (d3, _) = drift_at(2.5e-4);
    assert!(d3 < 1e-8 * scale, "drift {d3:e} J of {scale} J");
}

#[test]
fn rcmm_conserves_energy_for_60_s_in_zero_gravity() {
    // with gravity the free instrument joint d3 would slide out without
    // bound; in zero gravity every mode is a bounded oscillation
    let mut robot = Robot::from_file(robot_path("rcmm/rcmm.toml")).unwrap();
    without_dissipation(&mut robot);
    robot.model.set_gravity(Vector3::zeros());
    let mut x0 = FlexState::zeros(3);
    x0.q = DVector::from_vec(vec![0.2, -0.3, 0.05]);
    x0.qd = DVector::from_vec(vec![0.5, -1.0, 0.02]);
    for i in 0..3 {
        let n = robot.joints[i].gear_ratio;
        x0.theta[i] = n * (x0.q[i] + 0.01);
        x0.thetad[i] = n * 0.2;
    }
    let drift_at = |h: f64, t_end: f64| {
        let mut plant = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: h }).unwrap();
        energy_drift(&mut plant, &x0, 1e-3, t_end)
    };
    // h⁵ scaling over 10 s ...
    let (d1, _) = drift_at(2e-4, 10.0);
    let (d2, _) = drift_at(1e-4, 10.0);
    let order = (d1 / d2).log2();
    // RK4's amplification factor on an undamped mode is
    // |R(iωh)|² = 1 − (ωh)⁶/72 + O((ωh)⁸), so its energy error per unit time
    // is O(h⁵), one order above the solution error
    assert!(
        (order - 5.0).abs() < 0.3,
        "drift {d1:e} -> {d2:e}: order {order}"
    );
    // ... and 60 s at h = 5e-5 (ωh ≈ 0.013 for the fastest mode, the
    // instrument axis at ≈ 260 rad/s): from the 10 s runs and the h⁵ law the
    // expected drift is ≈ 6 · 4e-7 J / 32 ≈ 8e-8 J, below 1e-7 of the
    // energy scale; we require 1e-6.
    let (drift, scale) = drift_at(5e-5, 60.0);
    assert!(drift < 1e-6 * scale, "drift {drift:e} J of {scale} J");
}

#[test]
fn energy_change_equals_work_in_minus_dissipation() {
    let robot = Robot::from_file(robot_path("rcmm/rcmm.toml")).unwrap();
    let cfg = IntegratorConfig::DormandPrince {
        rtol: 1e-10,
        atol: 1e-12,
        min_step: 1e-12,
        max_step: None,
    };
    let mut plant = NativePlant::new(&robot, cfg).unwrap();
    let mut x0 = FlexState::zeros(3);
    x0.q = DVector::from_vec(vec![0.1, 0.2, 0.05]);
    for i in 0..3 {
        x0.theta[i] = robot.joints[i].gear_ratio * x0.q[i];
    }
    plant.reset(&x0).unwrap();
    let e0 = plant.energy().unwrap().total();
    let mut tau = DVector::zeros(3);
    let dt = 1e-3;
    // trapezoidal estimate of the dissipated power from the samples, as an
    // independent check of the integrated account
    let mut diss_trap = 0.0;
    let diss_power = |p: &NativePlant| -> f64 {
        let s = p.state();
        p.robot()
            .joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                j.friction.force(s.qd[i]) * s.qd[i] + j.motor_damping * s.thetad[i] * s.thetad[i]
            })
            .sum()
    };
    let mut p_prev = diss_power(&plant);
    for k in 0..2000 {
        let t = f64::from(k) * dt;
        tau[0] = 0.06 * (2.0 * t).sin() + 0.04;
        tau[1] = 0.02 * (3.0 * t).cos();
        tau[2] = 0.002 * (1.5 * t).sin();
        plant.step(&tau, dt).unwrap();
        let p = diss_power(&plant);
        diss_trap += 0.5 * dt * (p + p_prev);
        p_prev = p;
    }
    let e1 = plant.energy().unwrap().total();
    let (w, d) = (plant.work_in(), plant.dissipated());
    assert!(
        w.abs() > 1e-3 && d > 1e-3,
        "the test must move energy: W = {w}, D = {d}"
    );
    let balance = (e1 - e0) - (w - d);
    assert!(
        balance.abs() < 1e-7 * (w.abs() + d),
        "ΔE = {}, W − D = {}",
        e1 - e0,
        w - d
    );
    // the trapezoid rule on 1 ms samples is only approximately right
    assert!(
        (diss_trap - d).abs() < 0.05 * d,
        "trapezoid {diss_trap} vs integrated {d}"
    );
}

/// Final state after 1 s of a sinusoidally driven RCMM with friction.
fn rcmm_final_state(cfg: IntegratorConfig) -> DVector<f64> {
    let robot = Robot::from_file(robot_path("rcmm/rcmm.toml")).unwrap();
    let mut plant = NativePlant::new(&robot, cfg).unwrap();
    let mut x0 = FlexState::zeros(3);
    x0.qd = DVector::from_vec(vec![0.3, -0.2, 0.01]); // start moving: away from the friction kink
    for i in 0..3 {
        x0.thetad[i] = robot.joints[i].gear_ratio * x0.qd[i];
        x0.theta[i] = robot.joints[i].gear_ratio * x0.q[i];
    }
    plant.reset(&x0).unwrap();
    let mut tau = DVector::zeros(3);
    for k in 0..250 {
        let t = f64::from(k) * 1e-3;
        tau[0] = 0.05 * (2.0 * t).sin();
        tau[1] = 0.01 * (3.0 * t).sin();
        plant.step(&tau, 1e-3).unwrap();
    }
    let s = plant.state();
    let mut v = DVector::zeros(12);
    v.rows_mut(0, 3).copy_from(&s.q);
    v.rows_mut(3, 3).copy_from(&s.qd);
    for i in 0..3 {
        let n = robot.joints[i].gear_ratio;
        v[6 + i] = s.theta[i] / n;
        v[9 + i] = s.thetad[i] / n;
    }
    v
}

#[test]
fn rk4_converges_with_order_four_on_the_rcmm() {
    let reference = rcmm_final_state(IntegratorConfig::DormandPrince {
        rtol: 1e-13,
        atol: 1e-14,
        min_step: 1e-14,
        max_step: None,
    });
    // The friction's regularised sign makes the link equation stiff near
    // zero velocity, ∂F/∂q̇ ≈ (f1 + f2) / v_s; the asymptotic order shows
    // once the step is well inside RK4's stability limit |λ h| < 2.785
    // (docs/paper-notes.md §6.2, docs/simulation.md).
    let errs: Vec<f64> = [1e-4, 5e-5, 2.5e-5]
        .iter()
        .map(|&h| (rcmm_final_state(IntegratorConfig::Rk4 { step: h }) - &reference).amax())
        .collect();
    // the ratio approaches 2⁴ from above as h shrinks: every ratio shows at
    // least order 3.7 and the one at the smallest steps is 4 ± 0.3
    let orders: Vec<f64> = errs.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    assert!(
        orders.iter().all(|&p| p > 3.7),
        "errors {errs:?}: orders {orders:?}"
    );
    let last = orders[orders.len() - 1];
    assert!(
        (last - 4.0).abs() < 0.3,
        "errors {errs:?}: orders {orders:?}"
    );
}

#[test]
fn dormand_prince_error_follows_tolerance() {
    let reference = rcmm_final_state(IntegratorConfig::DormandPrince {
        rtol: 1e-13,
        atol: 1e-14,
        min_step: 1e-14,
        max_step: None,
    });
    let mut prev = f64::INFINITY;
    for tol in [1e-6, 1e-8, 1e-10] {
        let x = rcmm_final_state(IntegratorConfig::DormandPrince {
            rtol: tol,
            atol: tol,
            min_step: 1e-14,
            max_step: None,
        });
        let e = (x - &reference).amax();
        assert!(e < 1e3 * tol, "tol {tol}: error {e}");
        assert!(e < prev, "error must fall with the tolerance");
        prev = e;
    }
}

#[test]
fn rigid_joint_adds_reflected_inertia_and_gear_torque() {
    // single link, rigid transmission: (I + N²J) q̈ = N τ − N² B q̇ − G(q)
    let mut robot = Robot::from_file(robot_path("single-link/single-link.toml")).unwrap();
    let (n, j, b) = (50.0, 2e-5, 1e-4);
    robot.joints[0] = JointParams::rigid(n, j, b, Stribeck::none());
    let mut plant = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: 1e-6 }).unwrap();
    let mut x0 = FlexState::zeros(1);
    x0.q[0] = 0.4;
    x0.qd[0] = 0.3;
    plant.reset(&x0).unwrap();
    let tau = DVector::from_element(1, 0.02);
    let h = 1e-5;
    plant.step(&tau, h).unwrap();
    let mut data = Data::new(&robot.model);
    let g = gravity(&robot.model, &mut data, &x0.q).unwrap()[0];
    let inertia = link_inertia(&robot.model);
    let qdd = (n * 0.02 - n * n * b * 0.3 - g) / (inertia + n * n * j);
    let measured = (plant.state().qd[0] - 0.3) / h;
    assert!(
        (measured - qdd).abs() < 1e-3 * qdd.abs(),
        "{measured} vs {qdd}"
    );
    // the motor follows the link exactly
    assert!((plant.state().theta[0] - n * plant.state().q[0]).abs() < 1e-12);
}

fn link_inertia(model: &Model) -> f64 {
    let mut data = Data::new(model);
    flexjoint_model::crba(model, &mut data, &DVector::zeros(1)).unwrap()[(0, 0)]
}

#[test]
fn step_rejects_bad_input_and_reports_divergence() {
    let robot = Robot::from_file(robot_path("single-link/single-link.toml")).unwrap();
    let mut plant = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: 1e-3 }).unwrap();
    assert!(plant.step(&DVector::zeros(2), 1e-3).is_err());
    assert!(plant.step(&DVector::zeros(1), -1.0).is_err());
    let e = plant
        .step(&DVector::from_element(1, f64::NAN), 1e-3)
        .unwrap_err();
    assert!(e.to_string().contains("joint"), "{e}");
}

/// URDF of a serial chain of `n` links, axes alternating y / x, 0.1 m and
/// 0.1 kg each.
fn chain_urdf(n: usize) -> String {
    let mut s = String::from("<robot name=\"chain\"><link name=\"l0\"/>\n");
    for i in 1..=n {
        let axis = if i % 2 == 1 { "0 1 0" } else { "1 0 0" };
        s += &format!(
            "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{p}\"/><child link=\"l{i}\"/>\
             <origin xyz=\"0 0 0.1\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-3\" upper=\"3\" effort=\"100\" velocity=\"10\"/></joint>\n\
             <link name=\"l{i}\"><inertial><origin xyz=\"0 0.002 0.05\"/><mass value=\"0.1\"/>\
             <inertia ixx=\"1e-4\" ixy=\"0\" ixz=\"0\" iyy=\"1.1e-4\" iyz=\"0\" izz=\"1e-5\"/>\
             </inertial></link>\n",
            p = i - 1
        );
    }
    s + "</robot>"
}

#[test]
fn articulated_body_and_mass_matrix_forward_dynamics_agree() {
    use flexjoint_sim::{ForwardDynamics, ABA_MIN_DOF};
    // a chain above the switch, elastic and rigid joints mixed, with friction
    let n = ABA_MIN_DOF + 3;
    let model = Model::from_urdf_str(&chain_urdf(n), "chain.urdf").unwrap();
    let joints = (0..n)
        .map(|i| {
            let f = Stribeck {
                coulomb: 0.01,
                stiction: 0.005,
                viscous: 0.02,
                stribeck: 20.0,
                smoothing_velocity: 0.01,
            };
            if i % 3 == 2 {
                JointParams::rigid(50.0, 2e-6, 1e-5, f)
            } else {
                JointParams::elastic(200.0 + 10.0 * i as f64, 50.0, 2e-6, 1e-5, f)
            }
        })
        .collect();
    let robot = Robot::from_parts(model, joints);
    let cfg = IntegratorConfig::Rk4 { step: 1e-4 };
    let mut auto = NativePlant::new(&robot, cfg).unwrap();
    let mut crba =
        NativePlant::with_forward_dynamics(&robot, cfg, ForwardDynamics::MassMatrix).unwrap();
    let mut x = FlexState::zeros(n);
    for i in 0..n {
        let s = i as f64;
        x.q[i] = 0.3 * (1.3 * s).sin();
        x.qd[i] = 0.5 * (0.7 * s).cos();
        x.theta[i] = 50.0 * (x.q[i] + 0.01 * (s - 5.0));
        x.thetad[i] = 50.0 * x.qd[i] + (0.9 * s).sin();
    }
    let tau = DVector::from_fn(n, |i, _| 0.01 * (i as f64 - 7.0));
    let (mut da, mut dc) = (FlexState::zeros(n), FlexState::zeros(n));
    auto.derivative(&x, &tau, &mut da).unwrap();
    crba.derivative(&x, &tau, &mut dc).unwrap();
    let scale = dc.qd.amax().max(1.0);
    for i in 0..n {
        assert!(
            (da.qd[i] - dc.qd[i]).abs() < 1e-10 * scale,
            "q̈_{i}: {} vs {}",
            da.qd[i],
            dc.qd[i]
        );
        assert!((da.thetad[i] - dc.thetad[i]).abs() < 1e-10 * dc.thetad.amax().max(1.0));
    }
    // and one second of simulation stays together
    auto.reset(&x).unwrap();
    crba.reset(&x).unwrap();
    for _ in 0..1000 {
        auto.step(&tau, 1e-3).unwrap();
        crba.step(&tau, 1e-3).unwrap();
    }
    let d = (&auto.state().q - &crba.state().q).amax();
    assert!(d < 1e-9, "{d}");
}
