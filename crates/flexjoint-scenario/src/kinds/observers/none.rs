//! `[observer] kind = "none"` (the default): no observer, the controller
//! sees the exact plant state (an idealisation for baselines).

use flexjoint_core::Observer;
use serde::{Deserialize, Serialize};

use flexjoint_analysis::Finding;

use crate::kinds::{BuildContext, CheckContext, Estimation, ObserverKind};
use crate::ScenarioError;

/// No settings.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoObserverConfig {}

impl ObserverKind for NoObserverConfig {
    fn build(&self, _: &BuildContext<'_>) -> Result<Option<Box<dyn Observer>>, ScenarioError> {
        Ok(None)
    }

    fn estimation(&self) -> Estimation {
        Estimation::Exact
    }

    fn gain_findings(&self, _: &CheckContext<'_>) -> Vec<Finding> {
        vec![Finding::info(
            Finding::OBSERVER,
            "kind = none (the controller sees the exact state): no observer gains to check",
        )]
    }
}
