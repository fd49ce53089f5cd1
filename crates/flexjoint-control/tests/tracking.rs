//! Every controller tracks a smooth reference on the RCMM and on the
//! single link with bounded, converging error (documented gain sets of
//! docs/controllers.md, exact model, exact state); the exact controller
//! tracks the RCMM to better than 1 mrad RMS per joint after the transient,
//! also with the joints ten times softer and with a ±10 % inertia error in
//! its model.

#![allow(clippy::needless_range_loop)] // per-joint loops index several vectors

mod common;

use common::gains::{
    adaptive_rcmm, adaptive_single_link, exact, pd_rcmm, pd_single_link, sp_rcmm, sp_single_link,
};
use common::{
    initial_on_reference, perturb, rcmm, rcmm_reference, run, single_link, single_link_reference,
    Metrics, Run,
};
use flexjoint_control::PdMode;
use flexjoint_core::Controller;

/// Runs from the reference with an initial link error and checks that the
/// run stays bounded, that the error over the last tenth is below `late`
/// (per joint) and below half the initial error.
fn converges(
    name: &str,
    robot: &flexjoint_model::Robot,
    traj: &dyn flexjoint_core::Trajectory,
    c: &mut dyn Controller,
    dq: &[f64],
    late: &[f64],
) -> Metrics {
    let mut x0 = initial_on_reference(robot, traj);
    perturb(robot, &mut x0, dq, &vec![0.0; dq.len()]);
    let cfg = Run {
        after: 0.0,
        duration: 12.0,
        step: 5e-4,
        ..Run::default()
    };
    let m = run(robot, c, traj, &x0, &cfg).unwrap_or_else(|e| panic!("{name}: {e}"));
    for i in 0..dq.len() {
        assert!(
            m.late_max[i] < late[i] && m.late_max[i] < 0.5 * dq[i].abs(),
            "{name}, joint {i}: error over the last 1.2 s {:.3e} (bound {:.1e}, initial {:.1e}); \
             rms {:?}",
            m.late_max[i],
            late[i],
            dq[i],
            m.rms
        );
        assert!(
            m.max[i] <= 1.5 * dq[i].abs(),
            "{name}, joint {i}: overshoot {:.3e}",
            m.max[i]
        );
    }
    m
}

#[test]
fn every_controller_tracks_the_rcmm() {
    let r = rcmm(1.0);
    let traj = rcmm_reference();
    let dq = [0.02, -0.02, 0.002];
    converges(
        "adaptive",
        &r,
        &traj,
        &mut adaptive_rcmm(&r),
        &dq,
        &[3e-3, 2e-3, 1e-4],
    );
    // the PD's tracking floor on joint 1 is ~2e-2 rad (friction): start further away
    let dq_pd = [0.1, -0.05, 0.005];
    converges(
        "pd",
        &r,
        &traj,
        &mut pd_rcmm(&r, PdMode::Tracking),
        &dq_pd,
        &[0.03, 8e-3, 1e-4],
    );
    converges("sp", &r, &traj, &mut sp_rcmm(&r), &dq, &[4e-3, 2e-3, 1e-4]);
    converges("exact", &r, &traj, &mut exact(&r), &dq, &[4e-4, 4e-4, 1e-5]);
}

#[test]
fn every_controller_tracks_the_single_link() {
    let r = single_link(1.0);
    let traj = single_link_reference();
    let dq = [0.05];
    converges(
        "adaptive",
        &r,
        &traj,
        &mut adaptive_single_link(&r),
        &dq,
        &[5e-4],
    );
    converges(
        "pd",
        &r,
        &traj,
        &mut pd_single_link(&r, PdMode::Tracking),
        &dq,
        &[8e-3],
    );
    converges("sp", &r, &traj, &mut sp_single_link(&r), &dq, &[1e-3]);
    converges("exact", &r, &traj, &mut exact(&r), &dq, &[1e-5]);
}

#[test]
fn exact_tracking_stays_below_one_milliradian_as_the_joints_soften() {
    let traj = rcmm_reference();
    let mut rms_at = Vec::new();
    for (scale, inertia) in [(1.0, 1.0), (0.1, 1.0), (1.0, 1.1), (0.1, 1.1), (1.0, 0.9)] {
        let r = rcmm(scale);
        // the controller's model: link inertial parameters scaled by `inertia`,
        // gravity rescaled so that G stays exact
        let mut model = r.clone();
        model.model = r
            .model
            .with_inertial_parameters(&(r.model.inertial_parameters() * inertia))
            .unwrap();
        model.model.set_gravity(r.model.gravity() / inertia);
        let mut x0 = initial_on_reference(&r, &traj);
        perturb(&r, &mut x0, &[0.01, -0.01, 0.001], &[0.0; 3]);
        let cfg = Run {
            after: 3.0,
            duration: 15.0,
            step: 5e-4,
            ..Run::default()
        };
        let m = run(&r, &mut exact(&model), &traj, &x0, &cfg).unwrap();
        for i in 0..3 {
            // joints 1, 2 in rad; the instrument d3 in m (1 mm is generous: it tracks to µm)
            assert!(
                m.rms[i] < 1e-3,
                "K × {scale}, inertia × {inertia}: joint {i} tracks to {:.3e} RMS after 3 s",
                m.rms[i]
            );
        }
        if (inertia - 1.0).abs() < 1e-12 {
            rms_at.push(m.rms);
        }
    }
    for i in 0..2 {
        assert!(
            rms_at[1][i] < 2.0 * rms_at[0][i],
            "joint {i}: RMS {:.3e} at K/10 vs {:.3e} at K",
            rms_at[1][i],
            rms_at[0][i]
        );
    }
    let r = single_link(0.1);
    let traj = single_link_reference();
    let x0 = initial_on_reference(&r, &traj);
    let m = run(&r, &mut exact(&r), &traj, &x0, &Run::default()).unwrap();
    assert!(m.rms[0] < 1e-5, "single link at K/10: {:.3e}", m.rms[0]);
}
