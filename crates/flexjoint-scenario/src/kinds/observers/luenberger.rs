//! `[observer] kind = "luenberger"`: a Luenberger observer on the model
//! linearised at the initial state.

use flexjoint_observers::{Luenberger, LuenbergerPoles};
use serde::{Deserialize, Serialize};

use super::EstimateOffset;
use flexjoint_analysis::format::{g, vec_str};
use flexjoint_analysis::Finding;

use crate::kinds::{StateObserverResult, BuildContext, CheckContext, Estimation, ObserverKind};
use crate::ScenarioError;

/// Settings of the Luenberger observer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LuenbergerConfig {
    /// Continuous-time poles of every link channel, 1/s (two, negative).
    #[serde(default = "default_poles")]
    pub link_poles: Vec<f64>,
    /// Continuous-time poles of every motor channel, 1/s (two, negative).
    #[serde(default = "default_poles")]
    pub motor_poles: Vec<f64>,
    /// Initial estimation error added after the reset.
    #[serde(default)]
    pub initial_error: EstimateOffset,
}

fn default_poles() -> Vec<f64> {
    vec![-1.0 / 0.06, -2.0 / 0.06]
}

impl ObserverKind for LuenbergerConfig {
    fn initial_error(&self) -> Option<&EstimateOffset> {
        Some(&self.initial_error)
    }

    /// Linearised at `ctx.initial` (velocities taken as zero) and designed
    /// for the control period.
    fn state_observer(&self, ctx: &BuildContext<'_>) -> StateObserverResult {
        let pair = |v: &Vec<f64>, name: &str| -> Result<[f64; 2], ScenarioError> {
            <[f64; 2]>::try_from(v.as_slice())
                .map_err(|_| ctx.invalid(name, format!("expected 2 poles (1/s), got {}", v.len())))
        };
        let poles = LuenbergerPoles {
            link: pair(&self.link_poles, "link_poles")?,
            motor: pair(&self.motor_poles, "motor_poles")?,
        };
        let m = ctx.model_robot;
        let obs =
            Luenberger::new(m, ctx.initial, &poles, ctx.period).map_err(ctx.component_error())?;
        Ok(Some(Box::new(obs)))
    }

    fn estimation(&self) -> Estimation {
        Estimation::ModelBased
    }

    /// The poles and where the sampled design places them, `z = e^(pT)`.
    fn gain_findings(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let t = ctx.design.period;
        let z = |p: &[f64]| -> Vec<f64> { p.iter().map(|s| (s * t).exp()).collect() };
        vec![Finding::info(
            Finding::OBSERVER,
            format!(
                "kind = luenberger: linearised at the initial state (friction reduced to \
                 its viscous part); poles {} 1/s (link), {} 1/s (motor), placed as z = e^(pT) \
                 = {} and {} at {} Hz",
                vec_str(&self.link_poles),
                vec_str(&self.motor_poles),
                vec_str(&z(&self.link_poles)),
                vec_str(&z(&self.motor_poles)),
                g(ctx.design.rate_hz)
            ),
        )]
    }
}
