//! Scenario settings and construction of the model-based controllers:
//! `kind = "adaptive" | "singular_perturbation" | "exact"` (docs/controllers.md
//! has the equations, stability conditions and the RCMM gain sets).

use flexjoint_control::{
    AdaptiveController, AdaptiveForm, AdaptiveGains, AdaptiveOptions, CompositeGains,
    CompositeOptions, ExactGains, ExactOptions, ExactTracking, FrictionCompensation, Projection,
    SingularPerturbation, WindingDerivatives, DEFAULT_FD_STEP,
};
use flexjoint_core::Controller;
use flexjoint_model::Robot;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::per_joint::PerJoint;
use crate::ScenarioError;

fn yes() -> bool {
    true
}

fn fd_step() -> f64 {
    DEFAULT_FD_STEP
}

fn reference() -> FrictionCompensation {
    FrictionCompensation::Reference
}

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

/// `[controller] kind = "singular_perturbation"`: Spong's composite control.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompositeConfig {
    /// Slow-loop position gain (1/s²).
    pub kp: PerJoint,
    /// Slow-loop velocity gain (1/s).
    pub kd: PerJoint,
    /// Fast damping of the deflection rate (N·m·s/rad).
    pub kv: PerJoint,
    /// First-order integral-manifold correction (default true).
    #[serde(default = "yes")]
    pub manifold_correction: bool,
    /// Friction compensation (default `"reference"`).
    #[serde(default = "reference")]
    pub friction: FrictionCompensation,
    /// Subtract σ̂ (default true).
    #[serde(default = "yes")]
    pub sigma_correction: bool,
    /// Directional-difference step, s.
    #[serde(default = "fd_step")]
    pub fd_step: f64,
}

/// `[controller] kind = "exact"`: tracking by feedback linearisation of the
/// flexible model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExactConfig {
    /// Pole location ω per joint (rad/s): `(s + ω)⁴`, or `(s + ω)⁵` with
    /// `integral = true`. Alternative to `k0` … `k3`.
    #[serde(default)]
    pub omega: Option<PerJoint>,
    /// Explicit gains (all four, Routh-checked) instead of `omega`.
    #[serde(default)]
    pub k0: Option<PerJoint>,
    /// Gain on ė.
    #[serde(default)]
    pub k1: Option<PerJoint>,
    /// Gain on ë.
    #[serde(default)]
    pub k2: Option<PerJoint>,
    /// Gain on e⁽³⁾.
    #[serde(default)]
    pub k3: Option<PerJoint>,
    /// Integral gain (with explicit gains).
    #[serde(default)]
    pub ki: Option<PerJoint>,
    /// Integral action with `omega` (default false).
    #[serde(default)]
    pub integral: bool,
    /// Friction compensation (default `"reference"`).
    #[serde(default = "reference")]
    pub friction: FrictionCompensation,
    /// Hold compensation (default true).
    #[serde(default = "yes")]
    pub hold_compensation: bool,
    /// Subtract σ̂ (default true).
    #[serde(default = "yes")]
    pub sigma_correction: bool,
    /// Directional-difference step, s.
    #[serde(default = "fd_step")]
    pub fd_step: f64,
}

fn vector(v: &PerJoint, key: &str, n: usize, source: &str) -> Result<DVector<f64>, ScenarioError> {
    let vals = v
        .expand(key, n)
        .map_err(|m| ScenarioError::Input(format!("{source}: {m}")))?;
    Ok(DVector::from_vec(vals))
}

fn component(source: &str) -> impl Fn(flexjoint_core::Error) -> ScenarioError + '_ {
    move |e| ScenarioError::Input(format!("{source}: {e}"))
}

/// Builds the adaptive controller on the controller's model.
///
/// # Errors
/// [`ScenarioError::Input`] naming the key for wrong lengths or invalid gains.
pub fn adaptive(
    c: &AdaptiveConfig,
    robot: &Robot,
    source: &str,
) -> Result<Box<dyn Controller>, ScenarioError> {
    let n = robot.model.dof();
    let p = AdaptiveController::base_parameters_for(&robot.model, c.adapt_gravity)
        .map_err(component(source))?
        .len();
    let gamma = match &c.gamma {
        GammaConfig::Scalar(g) => DMatrix::identity(p, p) * *g,
        GammaConfig::Diagonal(d) => {
            if d.len() != p {
                return Err(ScenarioError::Input(format!(
                    "{source}: controller.gamma: expected {p} values (one per base parameter), got {}",
                    d.len()
                )));
            }
            DMatrix::from_diagonal(&DVector::from_vec(d.clone()))
        }
        GammaConfig::Full(rows) => {
            if rows.len() != p || rows.iter().any(|r| r.len() != p) {
                return Err(ScenarioError::Input(format!(
                    "{source}: controller.gamma: expected a {p} × {p} matrix (one row per base parameter)"
                )));
            }
            DMatrix::from_fn(p, p, |i, j| rows[i][j])
        }
    };
    let projection = match &c.projection {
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
        lambda: vector(&c.lambda, "controller.lambda", n, source)?,
        kd: vector(&c.kd, "controller.kd", n, source)?,
        kv: vector(&c.kv, "controller.kv", n, source)?,
        gamma,
    };
    let options = AdaptiveOptions {
        form: c.form,
        deflection_feedforward: c.deflection_feedforward,
        motor_damping_compensation: c.motor_damping_compensation,
        gravity_feedforward: c.gravity_feedforward,
        friction: c.friction,
        adapt_gravity: c.adapt_gravity,
        sigma_correction: c.sigma_correction,
        projection,
        winding_derivatives: c.winding_derivatives,
        fd_step: c.fd_step,
    };
    Ok(Box::new(
        AdaptiveController::new(robot, gains, options).map_err(component(source))?,
    ))
}

/// Builds the composite (singular-perturbation) controller.
///
/// # Errors
/// [`ScenarioError::Input`] naming the key for wrong lengths or invalid gains.
pub fn composite(
    c: &CompositeConfig,
    robot: &Robot,
    source: &str,
) -> Result<Box<dyn Controller>, ScenarioError> {
    let n = robot.model.dof();
    let gains = CompositeGains {
        kp: vector(&c.kp, "controller.kp", n, source)?,
        kd: vector(&c.kd, "controller.kd", n, source)?,
        kv: vector(&c.kv, "controller.kv", n, source)?,
    };
    let options = CompositeOptions {
        manifold_correction: c.manifold_correction,
        fd_step: c.fd_step,
        friction: c.friction,
        sigma_correction: c.sigma_correction,
    };
    Ok(Box::new(
        SingularPerturbation::new(robot, gains, options).map_err(component(source))?,
    ))
}

/// Builds the exact-tracking controller.
///
/// # Errors
/// [`ScenarioError::Input`] when neither `omega` nor all of `k0`…`k3` are
/// given, for wrong lengths, or gains that are not Hurwitz.
pub fn exact(
    c: &ExactConfig,
    robot: &Robot,
    source: &str,
) -> Result<Box<dyn Controller>, ScenarioError> {
    let n = robot.model.dof();
    let gains = match (&c.omega, &c.k0, &c.k1, &c.k2, &c.k3) {
        (Some(w), None, None, None, None) => {
            let w = vector(w, "controller.omega", n, source)?;
            if c.integral {
                ExactGains::with_integral_from_omega(&w)
            } else {
                ExactGains::from_omega(&w)
            }
        }
        (None, Some(k0), Some(k1), Some(k2), Some(k3)) => ExactGains {
            k0: vector(k0, "controller.k0", n, source)?,
            k1: vector(k1, "controller.k1", n, source)?,
            k2: vector(k2, "controller.k2", n, source)?,
            k3: vector(k3, "controller.k3", n, source)?,
            ki: c
                .ki
                .as_ref()
                .map(|k| vector(k, "controller.ki", n, source))
                .transpose()?,
        },
        _ => {
            let msg = "controller: give either omega or all of k0, k1, k2, k3 for kind = \"exact\"";
            return Err(ScenarioError::Input(format!("{source}: {msg}")));
        }
    };
    let options = ExactOptions {
        friction: c.friction,
        fd_step: c.fd_step,
        sigma_correction: c.sigma_correction,
        hold_compensation: c.hold_compensation,
    };
    Ok(Box::new(
        ExactTracking::new(robot, gains, options).map_err(component(source))?,
    ))
}
