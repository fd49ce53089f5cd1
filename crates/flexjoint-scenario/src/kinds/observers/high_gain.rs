//! `[observer] kind = "ehgo"` (extended high-gain observer, paper eq. 6,
//! with σ̂) and `kind = "hgo"` (without the extended state).

use flexjoint_observers::{HighGain, HighGainGains};
use serde::{Deserialize, Serialize};

use super::EstimateOffset;
use flexjoint_analysis::Finding;

use crate::kinds::{StateObserverResult, BuildContext, CheckContext, Estimation, ObserverKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// Settings of the high-gain observers: with the extended state σ̂
/// (`EXTENDED = true`, the EHGO of paper eq. 6, kind `"ehgo"`) or without
/// it (kind `"hgo"`). The motor channel has three coefficients with the
/// extended state and two without.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HighGainConfig<const EXTENDED: bool> {
    /// High-gain parameter ε, s (one value or one per joint).
    #[serde(default = "default_epsilon")]
    pub epsilon: PerJoint,
    /// Link channel `s² + α₁ s + α₂`.
    #[serde(default = "default_alpha")]
    pub alpha: Vec<f64>,
    /// Motor channel `s³ + β₁ s² + β₂ s + β₃` (EHGO) or `s² + β₁ s + β₂`
    /// (HGO).
    #[serde(default = "default_beta::<EXTENDED>")]
    pub beta: Vec<f64>,
    /// Initial estimation error added after the reset.
    #[serde(default)]
    pub initial_error: EstimateOffset,
}

/// Settings of the extended high-gain observer of paper eq. (6).
pub type EhgoConfig = HighGainConfig<true>;
/// Settings of the high-gain observer without the extended state.
pub type HgoConfig = HighGainConfig<false>;

impl<const EXTENDED: bool> Default for HighGainConfig<EXTENDED> {
    fn default() -> Self {
        Self {
            epsilon: default_epsilon(),
            alpha: default_alpha(),
            beta: default_beta::<EXTENDED>(),
            initial_error: EstimateOffset::default(),
        }
    }
}

fn default_epsilon() -> PerJoint {
    PerJoint::All(0.06)
}

fn default_alpha() -> Vec<f64> {
    vec![3.0, 2.0]
}

fn default_beta<const EXTENDED: bool>() -> Vec<f64> {
    if EXTENDED {
        vec![6.0, 11.0, 6.0]
    } else {
        vec![6.0, 11.0]
    }
}

/// The gains of either variant; ε as one value (every joint) or one per
/// joint.
fn gains(
    epsilon: &PerJoint,
    alpha: &[f64],
    beta: &[f64],
    ctx: &BuildContext<'_>,
) -> Result<HighGainGains, ScenarioError> {
    let epsilon = match epsilon {
        PerJoint::All(v) => vec![*v],
        PerJoint::Each(_) => ctx
            .per_joint_unchecked(epsilon, "epsilon")?
            .iter()
            .copied()
            .collect(),
    };
    Ok(HighGainGains {
        epsilon,
        alpha: alpha.to_vec(),
        beta: beta.to_vec(),
    })
}

impl<const EXTENDED: bool> ObserverKind for HighGainConfig<EXTENDED> {
    fn initial_error(&self) -> Option<&EstimateOffset> {
        Some(&self.initial_error)
    }

    fn state_observer(&self, ctx: &BuildContext<'_>) -> StateObserverResult {
        let g = gains(&self.epsilon, &self.alpha, &self.beta, ctx)?;
        let m = ctx.model_robot;
        let obs = if EXTENDED {
            HighGain::ehgo(m, &g)
        } else {
            HighGain::hgo(m, &g)
        };
        Ok(Some(Box::new(obs.map_err(ctx.component_error())?)))
    }

    fn estimates_disturbance(&self) -> bool {
        EXTENDED
    }

    fn estimation(&self) -> Estimation {
        Estimation::ModelBased
    }

    fn gain_findings(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let kind = if EXTENDED { "ehgo" } else { "hgo" };
        sampled_gain_findings(kind, &self.epsilon, &self.alpha, &self.beta, ctx)
    }
}

/// The sampled gain conditions of either variant
/// ([`HighGain::sampled_gain_conditions`]).
fn sampled_gain_findings(
    kind: &str,
    epsilon: &PerJoint,
    alpha: &[f64],
    beta: &[f64],
    ctx: &CheckContext<'_>,
) -> Vec<Finding> {
    let Ok(eps) = epsilon.expand("observer.epsilon", ctx.model_robot.model.dof()) else {
        return Vec::new();
    };
    HighGain::sampled_gain_conditions(kind, alpha, beta, &eps, &ctx.design)
}
