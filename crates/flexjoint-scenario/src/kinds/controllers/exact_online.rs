//! `[controller] kind = "exact_online"`: exact tracking on a model
//! identified online (indirect adaptive control).

use flexjoint_control::{
    ExactOnline, ExactOnlineOptions, FrictionCompensation, OnlineIdentification, OnlineOptions,
};
use flexjoint_model::Robot;
use flexjoint_core::Controller;
use serde::{Deserialize, Serialize};

use super::{fd_step, reference, yes, ExactConfig};
use crate::kinds::{BuildContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// `[controller] kind = "exact_online"`: the exact law
/// (`kind = "exact"`, same gain keys) on a model whose base inertial
/// parameters and friction are identified online by least squares from
/// the encoders (docs/controllers.md, "Adaptation under
/// model uncertainty").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExactOnlineConfig {
    /// Pole location ω per joint (rad/s), as for `kind = "exact"`.
    #[serde(default)]
    pub omega: Option<PerJoint>,
    /// Explicit gains instead of `omega`.
    #[serde(default)]
    pub k0: Option<PerJoint>,
    /// Gain on ė.
    #[serde(default)]
    pub k1: Option<PerJoint>,
    /// Gain on ë.
    #[serde(default)]
    pub k2: Option<PerJoint>,
    /// Gain on e⁽³⁾.
    #[serde(default)]
    pub k3: Option<PerJoint>,
    /// Integral gain (with explicit gains).
    #[serde(default)]
    pub ki: Option<PerJoint>,
    /// Integral action with `omega` (default false).
    #[serde(default)]
    pub integral: bool,
    /// Friction compensation (default `"reference"`).
    #[serde(default = "reference")]
    pub friction: FrictionCompensation,
    /// Hold compensation (default true).
    #[serde(default = "yes")]
    pub hold_compensation: bool,
    /// Subtract σ̂ (default true).
    #[serde(default = "yes")]
    pub sigma_correction: bool,
    /// Directional-difference step, s.
    #[serde(default = "fd_step")]
    pub fd_step: f64,
    /// Corner frequency of the identification filter, Hz (default 5).
    #[serde(default = "filter_hz")]
    pub filter_hz: f64,
    /// Memory of the least squares, s: forgetting factor
    /// `λ = 1 − T/memory` per control period T (default 20 s).
    #[serde(default = "memory")]
    pub memory: f64,
    /// Prior standard deviation of each parameter relative to the model's
    /// value (default 0.3).
    #[serde(default = "prior_relative")]
    pub prior_relative: f64,
    /// Standard deviation of the measured spring torque per joint, N·m or N
    /// (default 0.01).
    #[serde(default = "torque_std")]
    pub torque_std: PerJoint,
    /// No commit before this time, s (default 2).
    #[serde(default = "warmup")]
    pub warmup: f64,
    /// Time between commits of the estimate, s (default 0.1).
    #[serde(default = "commit_period")]
    pub commit_period: f64,
}

// the online estimator's defaults, shared with `kind = "adaptive_composite"`
pub(super) fn filter_hz() -> f64 {
    5.0
}
pub(super) fn memory() -> f64 {
    20.0
}
fn prior_relative() -> f64 {
    0.3
}
pub(super) fn torque_std() -> PerJoint {
    PerJoint::All(0.01)
}
fn warmup() -> f64 {
    2.0
}
fn commit_period() -> f64 {
    0.1
}

impl ExactOnlineConfig {
    fn exact(&self) -> ExactConfig {
        ExactConfig {
            omega: self.omega.clone(),
            k0: self.k0.clone(),
            k1: self.k1.clone(),
            k2: self.k2.clone(),
            k3: self.k3.clone(),
            ki: self.ki.clone(),
            integral: self.integral,
            friction: self.friction,
            hold_compensation: self.hold_compensation,
            sigma_correction: self.sigma_correction,
            fd_step: self.fd_step,
        }
    }
}

impl ControllerKind for ExactOnlineConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let exact = self.exact();
        let gains = exact.gains(ctx, "exact_online")?;
        if !(self.memory.is_finite() && self.memory > ctx.period) {
            return Err(ctx.invalid(
                "memory",
                format!(
                    "{} s must be a finite time longer than the control period {} s",
                    self.memory, ctx.period
                ),
            ));
        }
        let online = OnlineOptions {
            filter_hz: self.filter_hz,
            forgetting: 1.0 - ctx.period / self.memory,
            prior_relative: self.prior_relative,
            torque_std: ctx.per_joint(&self.torque_std, "torque_std")?,
            ..OnlineOptions::new(ctx.dof())
        };
        let options = ExactOnlineOptions {
            exact: exact.options(),
            online,
            warmup: self.warmup,
            commit_period: self.commit_period,
        };
        Ok(Box::new(
            ExactOnline::new(ctx.model_robot, gains, options).map_err(ctx.component_error())?,
        ))
    }

    fn adapted_coordinates(
        &self,
        model_robot: &Robot,
        robot: &Robot,
    ) -> Result<Option<crate::kinds::AdaptedCoordinates>, ScenarioError> {
        let n = model_robot.model.dof();
        let id = OnlineIdentification::new(model_robot, OnlineOptions::new(n))
            .map_err(|e| ScenarioError::invalid("<robot>", "controller", e.to_string()))?;
        let x = id
            .coordinates_of(robot)
            .map_err(|e| ScenarioError::invalid("<robot>", "controller", e.to_string()))?;
        Ok(Some((id.names(), x)))
    }
}
