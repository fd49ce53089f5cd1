//! `[controller] kind = "singular_perturbation"`: Spong's composite
//! (singular-perturbation) control.

use flexjoint_control::{
    CompositeGains, CompositeOptions, FrictionCompensation, SingularPerturbation,
};
use flexjoint_core::Controller;
use serde::{Deserialize, Serialize};

use super::{fd_step, reference, yes};
use flexjoint_analysis::Finding;
use nalgebra::DVector;

use crate::kinds::{BuildContext, CheckContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// `[controller] kind = "singular_perturbation"`: Spong's composite control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeConfig {
    /// Slow-loop position gain (1/s²).
    pub kp: PerJoint,
    /// Slow-loop velocity gain (1/s).
    pub kd: PerJoint,
    /// Fast damping of the deflection rate (N·m·s/rad).
    pub kv: PerJoint,
    /// First-order integral-manifold correction (default true).
    #[serde(default = "yes")]
    pub manifold_correction: bool,
    /// Friction compensation (default `"reference"`).
    #[serde(default = "reference")]
    pub friction: FrictionCompensation,
    /// Subtract σ̂ (default true).
    #[serde(default = "yes")]
    pub sigma_correction: bool,
    /// Directional-difference step, s.
    #[serde(default = "fd_step")]
    pub fd_step: f64,
}

impl ControllerKind for CompositeConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let gains = CompositeGains {
            kp: ctx.per_joint_unchecked(&self.kp, "kp")?,
            kd: ctx.per_joint_unchecked(&self.kd, "kd")?,
            kv: ctx.per_joint_unchecked(&self.kv, "kv")?,
        };
        let options = CompositeOptions {
            manifold_correction: self.manifold_correction,
            fd_step: self.fd_step,
            friction: self.friction,
            sigma_correction: self.sigma_correction,
        };
        Ok(Box::new(
            SingularPerturbation::new(ctx.model_robot, gains, options)
                .map_err(ctx.component_error())?,
        ))
    }

    /// The per-joint design conditions of the composite control
    /// ([`SingularPerturbation::design_conditions_of`]) over the workspace.
    fn design_conditions(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let m = ctx.model_robot;
        let n = m.model.dof();
        let (Ok(kp), Ok(kd), Ok(kv)) = (
            self.kp.expand("controller.kp", n),
            self.kd.expand("controller.kd", n),
            self.kv.expand("controller.kv", n),
        ) else {
            return Vec::new();
        };
        let gains = CompositeGains {
            kp: DVector::from_vec(kp),
            kd: DVector::from_vec(kd),
            kv: DVector::from_vec(kv),
        };
        SingularPerturbation::design_conditions_of(m, &gains, &ctx.design)
    }
}
