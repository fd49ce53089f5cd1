//! `plant = "rapier"`: rapier's multibody with port and tissue contact,
//! from the robot's URDF collision shapes and the scenario's `[rapier]` and
//! `[environment]` tables (docs/rapier.md).

use std::any::Any;

use flexjoint_rapier::{
    link_colliders_with, urdf_path, ContactProbe, MeshOptions, RapierConfig, RapierPlant,
};
use nalgebra::DVector;
use serde_json::json;

use super::{PlantContext, PlantKind, ScenarioPlant};
use crate::config::Scenario;
use crate::{InFile, ScenarioError};

/// The rapier3d multibody plant, [`RapierPlant`].
#[derive(Debug, Clone, Copy, Default)]
pub struct RapierPlantKind;

impl PlantKind for RapierPlantKind {
    fn validate(&self, scenario: &Scenario, source: &str) -> Result<(), ScenarioError> {
        scenario.integrator.validate().in_file(source)
    }

    fn step(&self, scenario: &Scenario) -> (&'static str, f64) {
        ("rapier.dt", scenario.rapier.dt)
    }

    fn simulates_contact(&self) -> bool {
        true
    }

    fn reference_overrides(&self, scenario: &Scenario) -> Vec<String> {
        // the same plant with an eight times smaller step
        vec![format!("rapier.dt={:e}", scenario.rapier.dt / 8.0)]
    }

    fn build(&self, ctx: &PlantContext<'_>) -> Result<Box<dyn ScenarioPlant>, ScenarioError> {
        let source = ctx.source;
        let urdf_file = urdf_path(ctx.robot_path).in_file(source)?;
        let urdf = flexjoint_model::read_input_file(&urdf_file, "URDF")?;
        // mesh URIs through the robot file's `packages`, its `mesh_collision` choice
        let meshes = MeshOptions::for_robot_file(ctx.robot_path).in_file(source)?;
        let colliders = link_colliders_with(
            &ctx.robot.model,
            &urdf,
            &urdf_file.display().to_string(),
            &meshes,
        )
        .in_file(source)?;
        let plant = RapierPlant::new(
            ctx.robot,
            colliders,
            &ctx.scenario.environment.clone().unwrap_or_default(),
            RapierConfig {
                dt: ctx.scenario.rapier.dt,
            },
        )
        .in_file(source)?;
        Ok(Box::new(plant))
    }
}

impl ScenarioPlant for RapierPlant {
    fn set_motor_friction(
        &mut self,
        coulomb: &DVector<f64>,
        smoothing: &DVector<f64>,
    ) -> Result<(), flexjoint_core::Error> {
        RapierPlant::set_motor_friction(self, coulomb, smoothing)
    }

    fn summary_fields(&self, _: &Scenario) -> Vec<(&'static str, serde_json::Value)> {
        vec![(
            "rapier",
            json!({
                "dt": self.config().dt,
                "steps": self.rapier_steps(),
            }),
        )]
    }

    fn contact_probe(&self) -> Option<ContactProbe> {
        Some(self.probe())
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}
