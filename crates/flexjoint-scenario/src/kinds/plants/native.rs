//! `plant = "native"`: paper eq. (1) integrated by the scenario's
//! `[integrator]` (docs/simulation.md).

use std::any::Any;

use flexjoint_sim::{IntegratorConfig, NativePlant};
use nalgebra::DVector;
use serde_json::json;

use super::{PlantContext, PlantKind, ScenarioPlant};
use crate::config::Scenario;
use crate::{InFile, ScenarioError};

/// The native flexible-joint plant, [`NativePlant`].
#[derive(Debug, Clone, Copy, Default)]
pub struct NativePlantKind;

impl PlantKind for NativePlantKind {
    fn validate(&self, scenario: &Scenario, source: &str) -> Result<(), ScenarioError> {
        scenario
            .integrator
            .validate_for_period(scenario.control_period())
            .in_file(source)
    }

    fn step(&self, scenario: &Scenario) -> (&'static str, f64) {
        match scenario.integrator {
            IntegratorConfig::Rk4 { step } => ("integrator.step", step),
            IntegratorConfig::DormandPrince { max_step, .. } => (
                "integrator.max_step",
                max_step.unwrap_or_else(|| scenario.control_period()),
            ),
        }
    }

    fn reference_overrides(&self, _: &Scenario) -> Vec<String> {
        vec![
            "integrator={kind=\"dormand_prince\", rtol=1e-11, atol=1e-12, min_step=1e-12}"
                .to_owned(),
        ]
    }

    fn build(&self, ctx: &PlantContext<'_>) -> Result<Box<dyn ScenarioPlant>, ScenarioError> {
        Ok(Box::new(
            NativePlant::new(ctx.robot, ctx.scenario.integrator).in_file(ctx.source)?,
        ))
    }
}

impl ScenarioPlant for NativePlant {
    fn set_motor_friction(
        &mut self,
        coulomb: &DVector<f64>,
        smoothing: &DVector<f64>,
    ) -> Result<(), flexjoint_core::Error> {
        NativePlant::set_motor_friction(self, coulomb, smoothing)
    }

    fn summary_fields(&self, scenario: &Scenario) -> Vec<(&'static str, serde_json::Value)> {
        let stats = self.integrator().stats();
        vec![(
            "integrator",
            json!({
                "config": scenario.integrator,
                "steps": stats.steps,
                "rejected": stats.rejected,
                "evaluations": stats.evaluations,
            }),
        )]
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}
