//! `[observer] kind = "ekf"`: an extended Kalman filter on the full
//! flexible model.

use flexjoint_observers::{Ekf, EkfNoise};
use serde::{Deserialize, Serialize};

use super::EstimateOffset;
use flexjoint_analysis::format::vec_str;
use flexjoint_analysis::Finding;

use crate::kinds::{StateObserverResult, BuildContext, CheckContext, Estimation, ObserverKind};

/// Settings of the extended Kalman filter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EkfConfig {
    /// Process-noise densities `[link acceleration (rad²/s³), motor
    /// acceleration (rad²/s³), σ random walk (N²·m²/s)]`; default
    /// `[10, 1e4, 1e-4]`.
    #[serde(default)]
    pub q: Option<Vec<f64>>,
    /// Measurement standard deviations `[link, motor]` (rad); default
    /// from the encoders, `√(noise_std² + resolution²/12)`.
    #[serde(default)]
    pub r: Option<Vec<f64>>,
    /// Initial standard deviations `[link position (rad), link velocity
    /// (rad/s), motor velocity at the link (rad/s), σ (N·m)]`; default
    /// `[r_link, 0.5, 0.5, 0.01]`.
    #[serde(default)]
    pub p0: Option<Vec<f64>>,
    /// Estimate a motor-side disturbance σ per joint (random walk).
    #[serde(default = "yes")]
    pub disturbance: bool,
    /// Initial estimation error added after the reset.
    #[serde(default)]
    pub initial_error: EstimateOffset,
}

fn yes() -> bool {
    true
}

impl ObserverKind for EkfConfig {
    fn initial_error(&self) -> Option<&EstimateOffset> {
        Some(&self.initial_error)
    }

    /// The default measurement noise comes from the encoders.
    fn state_observer(&self, ctx: &BuildContext<'_>) -> StateObserverResult {
        let sensors = ctx.sensors;
        let cfg_s = sensors.config();
        let link_res = sensors
            .link_resolution()
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let mut noise = EkfNoise::with_encoders(
            EkfNoise::encoder_std(link_res, cfg_s.link.noise_std),
            EkfNoise::encoder_std(sensors.motor_resolution(), cfg_s.motor.noise_std),
        );
        let fixed = |v: &Option<Vec<f64>>, name: &str, len: usize| match v {
            Some(v) if v.len() != len => {
                Err(ctx.invalid(name, format!("expected {len} values, got {}", v.len())))
            }
            other => Ok(other.clone()),
        };
        if let Some(v) = fixed(&self.q, "q", 3)? {
            noise.q = [v[0], v[1], v[2]];
        }
        if let Some(v) = fixed(&self.r, "r", 2)? {
            noise.r = [v[0], v[1]];
        }
        if let Some(v) = fixed(&self.p0, "p0", 4)? {
            noise.p0 = [v[0], v[1], v[2], v[3]];
        }
        let m = ctx.model_robot;
        let obs = Ekf::new(m, &noise, self.disturbance, &ctx.initial.q, ctx.period)
            .map_err(ctx.component_error())?;
        Ok(Some(Box::new(obs)))
    }

    fn estimation(&self) -> Estimation {
        Estimation::ModelBased
    }

    /// The state count and the noise settings.
    fn gain_findings(&self, _: &CheckContext<'_>) -> Vec<Finding> {
        vec![Finding::info(
            Finding::OBSERVER,
            format!(
                "kind = ekf: {} states per elastic joint; process noise q = {}, measurement \
                 noise r = {}",
                if self.disturbance { 5 } else { 4 },
                self.q.as_deref().map_or("default".to_owned(), vec_str),
                self.r
                    .as_deref()
                    .map_or("from the encoders".to_owned(), vec_str)
            ),
        )]
    }

    fn settles_covariance(&self) -> bool {
        true
    }
}
