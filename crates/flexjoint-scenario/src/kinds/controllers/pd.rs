//! `[controller] kind = "pd"`: motor-side PD with gravity compensation
//! (Tomei 1991).

use flexjoint_control::{PdGravity, PdMode};
use flexjoint_core::Controller;
use serde::{Deserialize, Serialize};

use flexjoint_analysis::Finding;
use nalgebra::DVector;

use crate::kinds::{BuildContext, CheckContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// Settings of the motor-side PD with gravity compensation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdConfig {
    /// Motor-side proportional gains, N·m/rad.
    pub kp: PerJoint,
    /// Motor-side derivative gains, N·m·s/rad.
    pub kd: PerJoint,
    /// Set-point (default) or tracking.
    #[serde(default = "default_mode")]
    pub mode: PdMode,
}

fn default_mode() -> PdMode {
    PdMode::SetPoint
}

impl ControllerKind for PdConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let m = ctx.model_robot;
        Ok(Box::new(
            PdGravity::new(
                m,
                ctx.per_joint(&self.kp, "kp")?,
                ctx.per_joint(&self.kd, "kd")?,
                self.mode,
            )
            .map_err(ctx.component_error())?,
        ))
    }

    fn motor_side_kp(&self, dof: usize) -> Option<Vec<f64>> {
        self.kp.expand("controller.kp", dof).ok()
    }

    /// Tomei's set-point condition ([`PdGravity::tomei_condition`]) on the
    /// controller's model against the plant's gravity gradient.
    fn design_conditions(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let n = ctx.model_robot.model.dof();
        let (Ok(kp), Ok(kd)) = (
            self.kp.expand("controller.kp", n),
            self.kd.expand("controller.kd", n),
        ) else {
            return Vec::new();
        };
        let pd = PdGravity::new(
            ctx.model_robot,
            DVector::from_vec(kp),
            DVector::from_vec(kd),
            self.mode,
        );
        match pd {
            Ok(pd) => pd.tomei_condition(&ctx.robot.model, &ctx.initial.q, &ctx.design),
            Err(e) => vec![Finding::error(Finding::TOMEI, e.to_string())],
        }
    }
}
