//! `[observer] kind = "difference"`: backward differences of the encoder
//! readings.

use flexjoint_core::Observer;
use flexjoint_observers::FiniteDifference;
use serde::{Deserialize, Serialize};

use flexjoint_analysis::Finding;

use crate::kinds::{BuildContext, CheckContext, Estimation, ObserverKind};
use crate::ScenarioError;

/// No settings.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DifferenceConfig {}

impl ObserverKind for DifferenceConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Option<Box<dyn Observer>>, ScenarioError> {
        Ok(Some(Box::new(FiniteDifference::new(ctx.dof()))))
    }

    fn estimation(&self) -> Estimation {
        Estimation::BackwardDifference
    }

    fn gain_findings(&self, _: &CheckContext<'_>) -> Vec<Finding> {
        vec![Finding::info(
            Finding::OBSERVER,
            "kind = difference (backward differences of the encoders): no observer gains to \
             check",
        )]
    }
}
