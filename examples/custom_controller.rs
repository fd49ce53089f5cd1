//! A controller written outside the framework's crates, plugged into the
//! same sampled-data loop as the built-in ones — what a downstream crate
//! does with `flexjoint` as its only dependency.
//!
//! The controller here is a "motor-side PD on the spring-winding reference":
//! it asks the motor to sit where the spring would hold the link on the
//! reference against the model's gravity,
//! `θ_d = N (q_d + K⁻¹ G(q_d))`, and damps the motor velocity error. It
//! reuses the framework's model and algorithms (`gravity`) but nothing of
//! its controllers.
//!
//! Run: `cargo run --release --example custom_controller` (writes
//! `out/custom_controller/`: trace.csv, summary.json, plots).

use std::path::Path;

use flexjoint::core::{ControlInput, Controller, JointParams};
use flexjoint::model::{gravity, Data, Model};
use flexjoint::nalgebra::DVector;
use flexjoint::scenario::{build, run, write_outputs, Scenario};

/// The user's controller: owns its gains, its view of the robot and a
/// workspace, so `compute` allocates nothing.
struct WindingPd {
    model: Model,
    data: Data,
    joints: Vec<JointParams>,
    kp: DVector<f64>,
    kd: DVector<f64>,
}

impl Controller for WindingPd {
    fn dof(&self) -> usize {
        self.model.dof()
    }

    fn reset(&mut self) {}

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) {
        let r = input.reference;
        let e = input.estimate;
        let Ok(g) = gravity(&self.model, &mut self.data, &r.q) else {
            tau.fill(f64::NAN); // the loop stops with a clear divergence report
            return;
        };
        for (i, j) in self.joints.iter().enumerate() {
            let n = j.gear_ratio;
            let wind = j.stiffness().map_or(0.0, |k| g[i] / k);
            let theta_d = n * (r.q[i] + wind);
            tau[i] = self.kp[i] * (theta_d - e.theta[i])
                + self.kd[i] * (n * r.qd[i] - e.thetad[i])
                + g[i] / n;
        }
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/rcmm/scenarios/closed_loop.toml");
    // Take everything from a shipped scenario (robot, plant, encoders, model
    // mismatch, reference) and swap in our controller.
    let (scenario, dir) = Scenario::from_file(&file, &[])?;
    let mut built = build(scenario, &dir, "closed_loop.toml")?;
    let n = built.robot.model.dof();
    built.controller = Box::new(WindingPd {
        model: built.model_robot.model.clone(),
        data: Data::new(&built.model_robot.model),
        joints: built.model_robot.joints.clone(),
        kp: DVector::from_vec(vec![2.5e-3, 1.95e-3, 5.0e-3]),
        kd: DVector::from_vec(vec![2.3e-4, 5.9e-5, 7.5e-5]),
    });
    assert_eq!(built.controller.dof(), n);
    let out = run(&mut built, &mut |_| {})?;
    let dir_out = Path::new("out/custom_controller");
    let written = write_outputs(
        dir_out,
        &built,
        &out,
        "closed_loop.toml (custom controller)",
    )?;
    println!("custom controller on the RCMM, {} samples", out.trace.len());
    for (j, name) in built.joint_names.iter().enumerate() {
        println!(
            "  {name}: tracking rms {:.3e}, max {:.3e}",
            out.metrics.tracking.rms[j], out.metrics.tracking.max_abs[j]
        );
    }
    println!("wrote {} files to {}", written.len(), dir_out.display());
    if let Some(e) = out.error {
        return Err(e.into());
    }
    Ok(())
}
