//! A controller kind written outside the framework's crates, registered
//! with the scenario layer and run from a scenario file — what a downstream
//! crate does with `flexjoint` as its only dependency, without editing it.
//!
//! The controller here is a "motor-side PD on the spring-winding reference":
//! it asks the motor to sit where the spring would hold the link on the
//! reference against the model's gravity,
//! `θ_d = N (q_d + K⁻¹ G(q_d))`, and damps the motor velocity error. It
//! reuses the framework's model and algorithms (`gravity`) but nothing of
//! its controllers.
//!
//! Three pieces: the settings (a serde struct: the keys of `[controller]`),
//! the controller (implements `Controller`), and `ControllerKind` joining
//! them; one line registers the kind, and `examples/custom_controller.toml`
//! names it with `kind = "winding_pd"`.
//!
//! Run: `cargo run --release --example custom_controller` (writes
//! `out/custom_controller/`: trace.csv, summary.json, plots).

use std::path::Path;

use flexjoint::core::{ControlInput, Controller, Error};
use flexjoint::model::{gravity, Data, Robot};
use flexjoint::nalgebra::DVector;
use flexjoint::scenario::{
    run, write_outputs, BuildContext, ControllerKind, PerJoint, Registry, Scenario, ScenarioError,
};
use serde::{Deserialize, Serialize};

/// `[controller] kind = "winding_pd"`: its keys.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WindingPdSettings {
    /// Motor-side proportional gains, N·m/rad.
    kp: PerJoint,
    /// Motor-side derivative gains, N·m·s/rad.
    kd: PerJoint,
}

/// The user's controller: owns its gains, its view of the robot and a
/// workspace, so `compute` allocates nothing.
struct WindingPd {
    robot: Robot,
    data: Data,
    kp: DVector<f64>,
    kd: DVector<f64>,
}

impl ControllerKind for WindingPdSettings {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let m = ctx.model_robot;
        Ok(Box::new(WindingPd {
            robot: m.clone(),
            data: Data::new(&m.model),
            kp: ctx.per_joint(&self.kp, "kp")?,
            kd: ctx.per_joint(&self.kd, "kd")?,
        }))
    }
}

impl Controller for WindingPd {
    fn dof(&self) -> usize {
        self.kp.len()
    }

    fn reset(&mut self) {}

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        let (r, e) = (input.reference, input.estimate);
        // a failure stops the loop with the time and this error
        let g = gravity(&self.robot.model, &mut self.data, &r.q)?;
        for (i, j) in self.robot.joints.iter().enumerate() {
            let n = j.gear_ratio;
            // θ_d = N (q_d + K⁻¹ G(q_d)), N q_d for a rigid joint
            let theta_d = j.motor_angle_for(r.q[i], g[i]);
            tau[i] = self.kp[i] * (theta_d - e.theta[i])
                + self.kd[i] * (n * r.qd[i] - e.thetad[i])
                + g[i] / n;
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut registry = Registry::builtin();
    registry.register_controller::<WindingPdSettings>("winding_pd");

    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/custom_controller.toml");
    let (scenario, dir) = Scenario::from_file(&file, &[])?;
    let mut built = registry.build(scenario, &dir, "custom_controller.toml")?;
    let out = run(&mut built, &mut |_| {})?;
    let dir_out = Path::new("out/custom_controller");
    let written = write_outputs(dir_out, &built, &out, "custom_controller.toml")?;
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
