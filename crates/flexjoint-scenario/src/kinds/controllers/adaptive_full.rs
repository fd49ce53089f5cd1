//! `[controller] kind = "adaptive_full"` and `kind = "adaptive_composite"`:
//! the adaptive law on the full regressor (inertia with gravity, friction)
//! with the physically consistent projection, and its composite variant.

use flexjoint_control::{
    AdaptiveController, AdaptiveForm, CompositeAdaptation, FrictionCompensation, FullAdaptive,
    FullAdaptiveGains, FullAdaptiveOptions, OnlineOptions, PredictionError,
};
use flexjoint_core::Controller;
use flexjoint_model::Robot;
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::exact_online::{filter_hz, memory, torque_std};
use super::{reference, yes};
use crate::kinds::{AdaptedCoordinates, BuildContext, CheckContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;
use flexjoint_analysis::Finding;

/// `[controller] kind = "adaptive_full"`: [`FullAdaptive`], the adaptive
/// law on the full regressor with the projection onto physically
/// consistent pseudo-inertias (docs/controllers.md, "Adaptation under
/// model uncertainty"). With `composite_gain` the update also follows the
/// prediction error of the filtered joint torque (as
/// `kind = "adaptive_composite"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FullAdaptiveConfig {
    /// Λ (1/s).
    pub lambda: PerJoint,
    /// K_d, link side.
    pub kd: PerJoint,
    /// K_v, motor side.
    pub kv: PerJoint,
    /// γ: adaptation rate of the normalised inertial parameters, 1/J.
    pub gamma: f64,
    /// γ_f: adaptation rate of the normalised friction per joint, 1/J
    /// (default: γ).
    #[serde(default)]
    pub gamma_friction: Option<PerJoint>,
    /// `"flexible"` (default) or `"rigid"`.
    #[serde(default)]
    pub form: AdaptiveForm,
    /// Spring winding (default true).
    #[serde(default = "yes")]
    pub deflection_feedforward: bool,
    /// Cancel the motor damping (default true).
    #[serde(default = "yes")]
    pub motor_damping_compensation: bool,
    /// Where the adapted friction is evaluated: `"reference"` (default),
    /// `"state"`, or `"none"` (friction not adapted).
    #[serde(default = "reference")]
    pub friction: FrictionCompensation,
    /// Subtract σ̂ (default false).
    #[serde(default)]
    pub sigma_correction: bool,
    /// Smallest pseudo-inertia eigenvalue kept, as a fraction of each
    /// body's prior one (default 0.01).
    #[serde(default = "min_eigenvalue")]
    pub min_eigenvalue: f64,
    /// κ, W: weight of the prediction-error term (composite adaptation;
    /// absent: none).
    #[serde(default)]
    pub composite_gain: Option<f64>,
    /// `"accumulated"` (default: every row so far, with the forgetting of
    /// `memory`) or `"instantaneous"` (the latest rows) prediction error.
    #[serde(default)]
    pub prediction: PredictionError,
    /// Corner frequency of the torque and regressor filter, Hz (default 5).
    #[serde(default = "filter_hz")]
    pub filter_hz: f64,
    /// Memory of the accumulated information (excitation report), s
    /// (default 20).
    #[serde(default = "memory")]
    pub memory: f64,
    /// Standard deviation of the measured spring torque per joint, N·m or
    /// N (default 0.01): the prediction error's weight `1/σ²`.
    #[serde(default = "torque_std")]
    pub torque_std: PerJoint,
}

fn min_eigenvalue() -> f64 {
    0.01
}

/// `[controller] kind = "adaptive_composite"`: the keys of
/// `kind = "adaptive_full"` with `composite_gain` required.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct CompositeAdaptiveConfig(pub FullAdaptiveConfig);

impl FullAdaptiveConfig {
    fn controller(
        &self,
        ctx: &BuildContext<'_>,
        composite_required: bool,
    ) -> Result<FullAdaptive, ScenarioError> {
        let composite = match self.composite_gain {
            None if composite_required => {
                return Err(ctx.invalid(
                    "composite_gain",
                    "is required for kind \"adaptive_composite\" (the weight κ of the \
                     prediction-error term, W)",
                ))
            }
            None => None,
            Some(gain) => {
                if !(self.memory.is_finite() && self.memory > ctx.period) {
                    return Err(ctx.invalid(
                        "memory",
                        format!(
                            "{} s must be a finite time longer than the control period {} s",
                            self.memory, ctx.period
                        ),
                    ));
                }
                Some(CompositeAdaptation {
                    gain,
                    prediction: self.prediction,
                    online: OnlineOptions {
                        filter_hz: self.filter_hz,
                        forgetting: 1.0 - ctx.period / self.memory,
                        torque_std: ctx.per_joint(&self.torque_std, "torque_std")?,
                        ..OnlineOptions::new(ctx.dof())
                    },
                })
            }
        };
        let gains = FullAdaptiveGains {
            lambda: ctx.per_joint_unchecked(&self.lambda, "lambda")?,
            kd: ctx.per_joint_unchecked(&self.kd, "kd")?,
            kv: ctx.per_joint_unchecked(&self.kv, "kv")?,
            gamma: self.gamma,
            gamma_friction: match &self.gamma_friction {
                Some(v) => ctx.per_joint_unchecked(v, "gamma_friction")?,
                None => DVector::from_element(ctx.dof(), self.gamma),
            },
        };
        let options = FullAdaptiveOptions {
            form: self.form,
            deflection_feedforward: self.deflection_feedforward,
            motor_damping_compensation: self.motor_damping_compensation,
            friction: self.friction,
            sigma_correction: self.sigma_correction,
            min_eigenvalue: self.min_eigenvalue,
            composite,
        };
        FullAdaptive::new(ctx.model_robot, gains, options).map_err(ctx.component_error())
    }

    /// The adaptive law's time-scale conditions and the adaptation-rate
    /// condition of [`FullAdaptive::adaptation_conditions`].
    fn conditions(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let m = ctx.model_robot;
        let n = m.model.dof();
        let (Ok(lambda), Ok(kd), Ok(kv)) = (
            self.lambda.expand("controller.lambda", n),
            self.kd.expand("controller.kd", n),
            self.kv.expand("controller.kv", n),
        ) else {
            return Vec::new();
        };
        let mut out =
            AdaptiveController::design_conditions_of(m, &lambda, &kd, &kv, self.form, &ctx.design);
        let gains = FullAdaptiveGains {
            lambda: DVector::from_vec(lambda),
            kd: DVector::from_vec(kd),
            kv: DVector::from_vec(kv),
            gamma: self.gamma,
            gamma_friction: match &self.gamma_friction {
                Some(v) => match v.expand("controller.gamma_friction", n) {
                    Ok(v) => DVector::from_vec(v),
                    Err(_) => return out,
                },
                None => DVector::from_element(n, self.gamma),
            },
        };
        let options = FullAdaptiveOptions {
            form: self.form,
            friction: self.friction,
            min_eigenvalue: self.min_eigenvalue,
            ..FullAdaptiveOptions::default()
        };
        // invalid settings are reported by the build; only valid ones are checked
        if let Ok(c) = FullAdaptive::new(m, gains, options) {
            out.extend(c.adaptation_conditions(&ctx.design));
        }
        out
    }

    fn coordinates(
        model_robot: &Robot,
        robot: &Robot,
    ) -> Result<Option<AdaptedCoordinates>, ScenarioError> {
        let bad = |e: flexjoint_core::Error| {
            ScenarioError::invalid("<robot>", "controller", e.to_string())
        };
        let n = model_robot.model.dof();
        let probe = FullAdaptive::new(
            model_robot,
            FullAdaptiveGains {
                lambda: DVector::from_element(n, 1.0),
                kd: DVector::from_element(n, 1.0),
                kv: DVector::from_element(n, 1.0),
                gamma: 1.0,
                gamma_friction: DVector::from_element(n, 1.0),
            },
            FullAdaptiveOptions::default(),
        )
        .map_err(bad)?;
        let x = probe.coordinates_of(robot).map_err(bad)?;
        Ok(Some((probe.names().to_vec(), x)))
    }
}

impl ControllerKind for FullAdaptiveConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        Ok(Box::new(self.controller(ctx, false)?))
    }

    /// The time-scale conditions of the adaptive law (same gains).
    fn design_conditions(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        self.conditions(ctx)
    }

    /// The base parameters with gravity and the friction coefficients.
    fn adapted_coordinates(
        &self,
        model_robot: &Robot,
        robot: &Robot,
    ) -> Result<Option<AdaptedCoordinates>, ScenarioError> {
        Self::coordinates(model_robot, robot)
    }
}

impl ControllerKind for CompositeAdaptiveConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        Ok(Box::new(self.0.controller(ctx, true)?))
    }

    /// The time-scale conditions of the adaptive law (same gains).
    fn design_conditions(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        self.0.conditions(ctx)
    }

    /// The base parameters with gravity and the friction coefficients.
    fn adapted_coordinates(
        &self,
        model_robot: &Robot,
        robot: &Robot,
    ) -> Result<Option<AdaptedCoordinates>, ScenarioError> {
        FullAdaptiveConfig::coordinates(model_robot, robot)
    }
}
