//! `[observer] kind = "ehgo_link"`: the extended high-gain observer with a
//! link-side extended state δ̂ beside the motor-side σ̂
//! ([`LinkExtendedHighGain`]).

use flexjoint_analysis::Finding;
use flexjoint_observers::{LinkExtendedGains, LinkExtendedHighGain};
use serde::{Deserialize, Serialize};

use super::EstimateOffset;
use crate::kinds::{BuildContext, CheckContext, Estimation, ObserverKind, StateObserverResult};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// Settings of the link-extended high-gain observer. The defaults are
/// [`LinkExtendedGains::tuned`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EhgoLinkConfig {
    /// High-gain parameter ε, s (one value or one per joint).
    #[serde(default = "default_epsilon")]
    pub epsilon: PerJoint,
    /// Link channel `s³ + α₁ s² + α₂ s + α₃` (with the extended state δ̂).
    #[serde(default = "default_alpha")]
    pub alpha: Vec<f64>,
    /// Motor channel `s³ + β₁ s² + β₂ s + β₃` (with the extended state σ̂).
    #[serde(default = "default_beta")]
    pub beta: Vec<f64>,
    /// Initial estimation error added after the reset.
    #[serde(default)]
    pub initial_error: EstimateOffset,
}

impl Default for EhgoLinkConfig {
    fn default() -> Self {
        Self {
            epsilon: default_epsilon(),
            alpha: default_alpha(),
            beta: default_beta(),
            initial_error: EstimateOffset::default(),
        }
    }
}

fn default_epsilon() -> PerJoint {
    PerJoint::All(LinkExtendedGains::tuned().epsilon[0])
}

fn default_alpha() -> Vec<f64> {
    LinkExtendedGains::tuned().alpha
}

fn default_beta() -> Vec<f64> {
    LinkExtendedGains::tuned().beta
}

impl EhgoLinkConfig {
    /// The gains; ε as one value (every joint) or one per joint (the
    /// observer checks the count and the values).
    fn gains(&self, ctx: &BuildContext<'_>) -> Result<LinkExtendedGains, ScenarioError> {
        let epsilon = match &self.epsilon {
            PerJoint::All(v) => vec![*v],
            PerJoint::Each(_) => ctx
                .per_joint_unchecked(&self.epsilon, "epsilon")?
                .iter()
                .copied()
                .collect(),
        };
        Ok(LinkExtendedGains {
            epsilon,
            alpha: self.alpha.clone(),
            beta: self.beta.clone(),
        })
    }
}

impl ObserverKind for EhgoLinkConfig {
    fn initial_error(&self) -> Option<&EstimateOffset> {
        Some(&self.initial_error)
    }

    fn state_observer(&self, ctx: &BuildContext<'_>) -> StateObserverResult {
        let g = self.gains(ctx)?;
        let obs = LinkExtendedHighGain::new(ctx.model_robot, &g).map_err(ctx.component_error())?;
        Ok(Some(Box::new(obs)))
    }

    fn estimates_disturbance(&self) -> bool {
        true
    }

    fn estimation(&self) -> Estimation {
        Estimation::ModelBased
    }

    fn gain_findings(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let Ok(eps) = self
            .epsilon
            .expand("observer.epsilon", ctx.model_robot.model.dof())
        else {
            return Vec::new();
        };
        LinkExtendedHighGain::sampled_gain_conditions(
            "ehgo_link",
            &self.alpha,
            &self.beta,
            &eps,
            &ctx.design,
        )
    }
}
