//! `[controller] kind = "open_loop"`: a sinusoidal motor-torque profile,
//! optionally with the model's gravity and friction fed forward.

use std::f64::consts::PI;

use flexjoint_control::{ModelFeedforward, TorqueProfile};
use flexjoint_core::Controller;
use serde::{Deserialize, Serialize};

use crate::kinds::{BuildContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// Open-loop motor torque `offset + amplitude · sin(2π f t + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenLoopConfig {
    /// Amplitude per joint, N·m.
    pub amplitude: PerJoint,
    /// Frequency per joint, Hz.
    pub frequency_hz: PerJoint,
    /// Phase per joint, rad.
    #[serde(default)]
    pub phase: PerJoint,
    /// Constant torque per joint, N·m.
    #[serde(default)]
    pub offset: PerJoint,
    /// Add the model's gravity torque at the estimated link position,
    /// `Ĝ(q̂)/N`, as the paper feeds gravity forward.
    #[serde(default)]
    pub gravity_feedforward: bool,
    /// Add the model's friction torque at the estimated link velocity,
    /// `F̂(q̂̇)/N`.
    #[serde(default)]
    pub friction_feedforward: bool,
}

impl ControllerKind for OpenLoopConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let m = ctx.model_robot;
        let (gravity, friction) = (self.gravity_feedforward, self.friction_feedforward);
        Ok(Box::new(TorqueProfile {
            amplitude: ctx.per_joint(&self.amplitude, "amplitude")?,
            omega: ctx.per_joint(&self.frequency_hz, "frequency_hz")? * (2.0 * PI),
            phase: ctx.per_joint(&self.phase, "phase")?,
            offset: ctx.per_joint(&self.offset, "offset")?,
            feedforward: (gravity || friction).then(|| ModelFeedforward::new(m, gravity, friction)),
        }))
    }

    fn is_open_loop(&self) -> bool {
        true
    }
}
