//! `[controller] kind = "pd"`: motor-side PD with gravity compensation
//! (Tomei 1991).

use flexjoint_control::{PdGravity, PdMode};
use flexjoint_core::Controller;
use serde::{Deserialize, Serialize};

use crate::kinds::{BuildContext, ControllerKind};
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
}
