//! `[controller] kind = "exact"`: tracking by feedback linearisation of the
//! flexible model.

use flexjoint_control::{ExactGains, ExactOptions, ExactTracking, FrictionCompensation};
use flexjoint_core::Controller;
use serde::{Deserialize, Serialize};

use super::{fd_step, reference, yes};
use crate::kinds::{BuildContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// `[controller] kind = "exact"`: tracking by feedback linearisation of the
/// flexible model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExactConfig {
    /// Pole location ω per joint (rad/s): `(s + ω)⁴`, or `(s + ω)⁵` with
    /// `integral = true`. Alternative to `k0` … `k3`.
    #[serde(default)]
    pub omega: Option<PerJoint>,
    /// Explicit gains (all four, Routh-checked) instead of `omega`.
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
}

impl ExactConfig {
    /// The gains: from `omega` (with `integral`) or explicit `k0` … `k3`
    /// (and `ki`); `kind` names the table's kind in the message.
    pub(super) fn gains(
        &self,
        ctx: &BuildContext<'_>,
        kind: &str,
    ) -> Result<ExactGains, ScenarioError> {
        Ok(match (&self.omega, &self.k0, &self.k1, &self.k2, &self.k3) {
            (Some(w), None, None, None, None) => {
                let w = ctx.per_joint_unchecked(w, "omega")?;
                if self.integral {
                    ExactGains::with_integral_from_omega(&w)
                } else {
                    ExactGains::from_omega(&w)
                }
            }
            (None, Some(k0), Some(k1), Some(k2), Some(k3)) => ExactGains {
                k0: ctx.per_joint_unchecked(k0, "k0")?,
                k1: ctx.per_joint_unchecked(k1, "k1")?,
                k2: ctx.per_joint_unchecked(k2, "k2")?,
                k3: ctx.per_joint_unchecked(k3, "k3")?,
                ki: self
                    .ki
                    .as_ref()
                    .map(|k| ctx.per_joint_unchecked(k, "ki"))
                    .transpose()?,
            },
            _ => {
                return Err(ScenarioError::invalid(
                    ctx.source,
                    ctx.table,
                    format!("give either omega or all of k0, k1, k2, k3 for kind = \"{kind}\""),
                ));
            }
        })
    }

    /// The options of [`ExactTracking`].
    pub(super) fn options(&self) -> ExactOptions {
        ExactOptions {
            friction: self.friction,
            fd_step: self.fd_step,
            sigma_correction: self.sigma_correction,
            hold_compensation: self.hold_compensation,
        }
    }
}

impl ControllerKind for ExactConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let gains = self.gains(ctx, "exact")?;
        Ok(Box::new(
            ExactTracking::new(ctx.model_robot, gains, self.options())
                .map_err(ctx.component_error())?,
        ))
    }
}
