//! `[controller] kind = "adaptive"`: the paper's adaptive law (7)–(8) with
//! feed-forward and σ̂ correction.

use flexjoint_control::{
    AdaptiveController, AdaptiveForm, AdaptiveGains, AdaptiveOptions, FrictionCompensation,
    Projection, WindingDerivatives,
};
use flexjoint_core::Controller;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::{fd_step, yes};
use flexjoint_analysis::Finding;

use crate::kinds::{BuildContext, CheckContext, ControllerKind};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// Adaptation gain Γ: `γ` (γ I), a diagonal, or a full matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum GammaConfig {
    /// γ I.
    Scalar(f64),
    /// diag(γ_1 … γ_p).
    Diagonal(Vec<f64>),
    /// A full p × p matrix, row by row.
    Full(Vec<Vec<f64>>),
}

/// Projection box of the adapted parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged, deny_unknown_fields)]
pub enum ProjectionConfig {
    /// `π̂_0 ± max(fraction·|π̂_0|, floor)`.
    Relative {
        /// Relative half-width.
        fraction: f64,
        /// Smallest half-width.
        floor: f64,
    },
    /// Explicit bounds per base parameter.
    Bounds {
        /// Lower bounds.
        lower: Vec<f64>,
        /// Upper bounds.
        upper: Vec<f64>,
    },
}

/// `[controller] kind = "adaptive"`: the paper's law (7)–(8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveConfig {
    /// Λ (1/s).
    pub lambda: PerJoint,
    /// K_d, link side.
    pub kd: PerJoint,
    /// K_v, motor side on θ̇ − N q̇.
    pub kv: PerJoint,
    /// Γ.
    pub gamma: GammaConfig,
    /// `"flexible"` (default) or `"rigid"`.
    #[serde(default)]
    pub form: AdaptiveForm,
    /// Spring winding in the motor reference (default true).
    #[serde(default = "yes")]
    pub deflection_feedforward: bool,
    /// Cancel the motor damping (default true).
    #[serde(default = "yes")]
    pub motor_damping_compensation: bool,
    /// Gravity feed-forward (default true).
    #[serde(default = "yes")]
    pub gravity_feedforward: bool,
    /// Friction feed-forward: `"state"` (default, the paper's Fig. 4),
    /// `"reference"` or `"none"`.
    #[serde(default)]
    pub friction: FrictionCompensation,
    /// Adapt the gravity parameters too (default false).
    #[serde(default)]
    pub adapt_gravity: bool,
    /// Subtract σ̂ (default true).
    #[serde(default = "yes")]
    pub sigma_correction: bool,
    /// Parameter projection (default none).
    #[serde(default)]
    pub projection: Option<ProjectionConfig>,
    /// `τ̇_d, τ̈_d` of the winding: `"sample_grid"` (default, one RNEA per
    /// step) or `"local"` (three, with `fd_step`).
    #[serde(default)]
    pub winding_derivatives: WindingDerivatives,
    /// Directional-difference step, s (`winding_derivatives = "local"`).
    #[serde(default = "fd_step")]
    pub fd_step: f64,
}

impl ControllerKind for AdaptiveConfig {
    fn build(&self, ctx: &BuildContext<'_>) -> Result<Box<dyn Controller>, ScenarioError> {
        let p = AdaptiveController::base_parameters_for(&ctx.model_robot.model, self.adapt_gravity)
            .map_err(ctx.component_error())?
            .len();
        let gamma = match &self.gamma {
            GammaConfig::Scalar(g) => DMatrix::identity(p, p) * *g,
            GammaConfig::Diagonal(d) => {
                if d.len() != p {
                    return Err(ctx.invalid(
                        "gamma",
                        format!(
                            "expected {p} values (one per base parameter), got {}",
                            d.len()
                        ),
                    ));
                }
                DMatrix::from_diagonal(&DVector::from_vec(d.clone()))
            }
            GammaConfig::Full(rows) => {
                if rows.len() != p || rows.iter().any(|r| r.len() != p) {
                    return Err(ctx.invalid(
                        "gamma",
                        format!("expected a {p} × {p} matrix (one row per base parameter)"),
                    ));
                }
                DMatrix::from_fn(p, p, |i, j| rows[i][j])
            }
        };
        let projection = match &self.projection {
            None => Projection::None,
            Some(ProjectionConfig::Relative { fraction, floor }) => Projection::Relative {
                fraction: *fraction,
                floor: *floor,
            },
            Some(ProjectionConfig::Bounds { lower, upper }) => Projection::Box {
                lower: DVector::from_vec(lower.clone()),
                upper: DVector::from_vec(upper.clone()),
            },
        };
        let gains = AdaptiveGains {
            lambda: ctx.per_joint_unchecked(&self.lambda, "lambda")?,
            kd: ctx.per_joint_unchecked(&self.kd, "kd")?,
            kv: ctx.per_joint_unchecked(&self.kv, "kv")?,
            gamma,
        };
        let options = AdaptiveOptions {
            form: self.form,
            deflection_feedforward: self.deflection_feedforward,
            motor_damping_compensation: self.motor_damping_compensation,
            gravity_feedforward: self.gravity_feedforward,
            friction: self.friction,
            adapt_gravity: self.adapt_gravity,
            sigma_correction: self.sigma_correction,
            projection,
            winding_derivatives: self.winding_derivatives,
            fd_step: self.fd_step,
        };
        Ok(Box::new(
            AdaptiveController::new(ctx.model_robot, gains, options)
                .map_err(ctx.component_error())?,
        ))
    }

    /// The per-joint design conditions of the law
    /// ([`AdaptiveController::design_conditions_of`]) over the workspace.
    fn design_conditions(&self, ctx: &CheckContext<'_>) -> Vec<Finding> {
        let m = ctx.model_robot;
        let n = m.model.dof();
        let (Ok(lambda), Ok(kd), Ok(kv)) = (
            self.lambda.expand("controller.lambda", n),
            self.kd.expand("controller.kd", n),
            self.kv.expand("controller.kv", n),
        ) else {
            return Vec::new();
        };
        AdaptiveController::design_conditions_of(m, &lambda, &kd, &kv, self.form, &ctx.design)
    }

    /// The base parameters the law adapts (with gravity when
    /// `adapt_gravity`).
    fn adapted_coordinates(
        &self,
        model_robot: &flexjoint_model::Robot,
        robot: &flexjoint_model::Robot,
    ) -> Result<Option<crate::kinds::AdaptedCoordinates>, ScenarioError> {
        let bad = |e: String| ScenarioError::invalid("<robot>", "controller", e);
        let base = AdaptiveController::base_parameters_for(&model_robot.model, self.adapt_gravity)
            .map_err(|e| bad(e.to_string()))?;
        let truth = base
            .from_standard(&robot.model.inertial_parameters())
            .map_err(|e| bad(e.to_string()))?;
        Ok(Some((base.names().to_vec(), truth)))
    }
}
