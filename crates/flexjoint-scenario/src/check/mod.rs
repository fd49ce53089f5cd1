//! Analysis of a scenario before it runs (`flexjoint check`).
//!
//! [`check`] linearises the sampled-data loop at the start of the reference
//! and reports, as [`Finding`]s:
//!
//! 1. the continuous-time closed-loop eigenvalues (friction sign held, and
//!    with the friction's slope at zero velocity);
//! 2. the time-scale separation between the elastic modes and the
//!    controller bandwidth;
//! 3. the spectral radius of the zero-order-hold loop map at the control
//!    rate, and the largest control period that keeps it below one;
//! 4. the stability of the configured integrator step;
//! 5. the observer: its gains ([`hurwitz`], ε > 0), the discrete-time
//!    stability of its correction chains at the control rate, and the
//!    spectral radius of its linearised error map over one period;
//! 6. gravity torque and the first command against the actuator limits,
//!    Tomei's gain condition, the design conditions of the adaptive law and
//!    of the composite control, and the encoder resolutions.
//!
//! The state is `x = (q, q̇, θ, θ̇)`; for a rigid joint `θ = N q`, so only its
//! `(q, q̇)` are states. The plant is `ẋ = f(x, τ)` of equation (1) for the
//! scenario's robot ([`NativePlant::derivative`](flexjoint_sim::NativePlant::derivative)
//! of a model built here, with the link friction held at its value at the
//! operating point), whichever plant the scenario runs: the rapier plant
//! integrates the same equations, plus contact, which the check leaves out; the
//! controller `τ = κ(x̂, y, r(0))` of
//! [`Controller::compute`](flexjoint_core::Controller::compute), both
//! differentiated by central differences ([`flexjoint_analysis`]).
//!
//! One file per analysis, each a function from the shared [`Context`] (and
//! the linearisation) to findings; everything that depends on the
//! configured component kinds goes through `components`.

use flexjoint_core::{FlexState, ReferenceSample, Stribeck};
use flexjoint_sim::IntegratorConfig;
use nalgebra::DVector;

use crate::build::Built;

mod components;
mod coords;
mod design;
mod discrete;
mod eigen;
mod encoders;
mod gravity;
mod integrator;
mod linear;
mod observer;
mod saturation;
mod time_scale;

pub use flexjoint_analysis::{has_errors, hurwitz, Finding, Severity};

use crate::kinds::Estimation;

/// Analyses `built` before it runs and returns the findings, most basic
/// first. The controller is reset before every evaluation and once at the
/// end; the plant is not touched (its model and joints are copied).
///
/// With the state `x = (q, q̇, θ, θ̇)` (`θ = N q` for rigid joints), the plant
/// `ẋ = f(x, τ)` and the controller `τ = κ(x, r(0))` seeing the exact state:
///
/// 1. eigenvalues of `A + B K`, `A = ∂f/∂x`, `B = ∂f/∂τ`, `K = ∂κ/∂x`, by
///    central differences at the initial state. Friction is linearised with
///    its sign held (`F'(v₀) = f₃ − f₂ f₄ e^{−f₄|v₀|}`, `f₃` at `v₀ = 0`)
///    and again with the regularised slope at zero velocity,
///    `F'(0) = (f₁ + f₂)/v_s + f₃`. Error (Warning for open-loop
///    controllers) when `max Re λ > tol`;
/// 2. per elastic joint `ω_f,i = √(K_i (1/M_ii(q₀) + 1/(N_i² J_i)))` against
///    the bandwidth `√(N_i² k_p,i / M_ii)` (PD) or the largest `|λ|` of the
///    rigid-joint (`K → ∞`) closed loop, as information (the laws that
///    need the separation are checked per joint in 6);
/// 3. the zero-order-hold map `Φ + Γ K` with `Φ = e^{A T}`,
///    `Γ = ∫₀ᵀ e^{A s} ds B` from `exp([[A, B], [0, 0]] T)`; Error when its
///    spectral radius exceeds one, with the largest stable period; the same
///    for the loop through the finite-difference observer
///    `x̂̇_k = (y_k − y_{k−1})/T` (and the sensor delay) when configured;
/// 4. integrator stability `|R(λ h)| ≤ 1` with the stability function of
///    the configured kind
///    ([`IntegratorConfig::stability_function`]): RK4,
///    `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`, for every eigenvalue of `A`
///    with the friction slope at zero velocity; Dormand–Prince: the largest
///    step with `|R₅(λh)| ≤ 1`, `R₅(z) = Σ_{k≤5} z^k/k! + z⁶/600`, and the
///    steps it forces;
/// 5. observer: Hurwitz gains and ε (built with the controller's model, as
///    the run does; invalid gains are an error), the spectral radius of
///    the sampled correction chains
///    ([`chain_spectral_radius`](flexjoint_observers::chain_spectral_radius),
///    Error above one, with the smallest stable ε), and the spectral radius
///    of the observer's linearised error map `∂x̂_(k+1)/∂x̂_k` over one
///    period at the observer model's rest point at `q₀` (at rest and moving
///    at `q̇ = 10 v_s`; Error above one);
/// 6. `|G_i(q₀)|/N_i` against the torque limit (Error above, Warning above
///    80 %), the first command `|τ_i(0)|` (Warning above 80 %), Tomei's
///    `chain_stiffness() > α = max_q ‖∂G/∂q‖₂` for PD, the design
///    conditions the configured controller states
///    ([`flexjoint_analysis::DesignConditions`]; the adaptive law and the
///    composite control per elastic joint over the workspace,
///    [`Finding::DESIGN`]: slow bandwidth `≲ ω_f/5`, `ζ_f ∈ [0.5, 1]`,
///    `2 ζ_f ω_f T ≤ 0.5`; Warning outside), and the encoder resolutions.
pub fn check(built: &mut Built) -> Vec<Finding> {
    let mut out = Vec::new();
    let ctx = Context::new(built);
    if ctx.n > MAX_LINEAR_DOF {
        out.push(Finding::warning(
            Finding::LINEARISATION,
            format!(
                "{} joints: the linear analyses of the loop (eigenvalues, time scales, \
                 discrete-time and integrator stability, the observer's error map) are \
                 skipped above {MAX_LINEAR_DOF} joints, where their {}-state matrices \
                 would take O(n³) time; the remaining checks follow",
                ctx.n,
                4 * ctx.n
            ),
        ));
        observer::gain_findings(built, &ctx, &mut out);
        gravity::findings(built, &ctx, &mut out);
        design::findings(built, &ctx, &mut out);
        encoders::findings(built, &ctx, &mut out);
        built.controller.reset();
        return out;
    }
    match linear::linearise(
        &built.robot.model,
        &built.robot.joints,
        built.controller.as_mut(),
        &ctx,
    ) {
        Ok(lin) => {
            let tol = eigen::findings(&lin, &ctx, &mut out);
            saturation::findings(&lin, &ctx, &mut out);
            time_scale::findings(built, &ctx, &mut out);
            discrete::findings(&lin, &ctx, tol, &mut out);
            integrator::findings(&lin, &ctx, &mut out);
        }
        Err(e) => out.push(Finding::error(
            Finding::LINEARISATION,
            format!(
                "cannot linearise the loop at t = 0: {e}; eigenvalue, time-scale, \
                 discrete-time and integrator checks skipped"
            ),
        )),
    }
    observer::findings(built, &ctx, &mut out);
    gravity::findings(built, &ctx, &mut out);
    design::findings(built, &ctx, &mut out);
    encoders::findings(built, &ctx, &mut out);
    built.controller.reset();
    out
}

/// The largest number of joints for which [`check`] linearises the loop
/// ([`flexjoint_analysis::MAX_DENSE_DOF`]): its analyses work on
/// `4n`-state matrices (eigenvalues, matrix exponentials) in O(n³) time and
/// O(n²) memory; above it they are skipped with a warning and the per-joint
/// checks still run.
pub const MAX_LINEAR_DOF: usize = flexjoint_analysis::MAX_DENSE_DOF;

/// What every analysis needs about the scenario.
struct Context {
    n: usize,
    names: Vec<String>,
    initial: FlexState,
    reference: ReferenceSample,
    period: f64,
    rate_hz: f64,
    duration: f64,
    open_loop: bool,
    integrator: IntegratorConfig,
    /// How the configured observer enters the sampled loop map.
    estimation: Estimation,
    delay: bool,
    friction: Vec<Stribeck>,
    /// Motor-side Coulomb friction `(f_c, v_m)` per joint (plant).
    motor_friction: Vec<(f64, f64)>,
    max_torque: DVector<f64>,
}

impl Context {
    fn new(built: &Built) -> Self {
        let n = built.robot.model.dof();
        let mut reference = ReferenceSample::zeros(n);
        built.trajectory.sample(0.0, &mut reference);
        Self {
            n,
            names: built.joint_names.clone(),
            initial: built.initial.clone(),
            reference,
            period: built.loop_config.control_period,
            rate_hz: 1.0 / built.loop_config.control_period,
            duration: built.loop_config.duration,
            open_loop: components::is_open_loop(built),
            integrator: built.scenario.integrator,
            estimation: components::estimation(built),
            delay: built.sensors.config().delay_one_sample,
            friction: built.robot.joints.iter().map(|j| j.friction).collect(),
            motor_friction: (built.motor_coulomb.iter().copied())
                .zip(built.motor_smoothing.iter().copied())
                .collect(),
            max_torque: built.actuators.max_torque.clone(),
        }
    }

    fn name(&self, i: usize) -> &str {
        self.names.get(i).map_or("?", String::as_str)
    }

    /// The context component design conditions see, naming keys under
    /// `key` (`"controller"`, `"observer"`).
    fn design<'a>(&'a self, key: &'a str) -> flexjoint_analysis::DesignContext<'a> {
        flexjoint_analysis::DesignContext {
            period: self.period,
            rate_hz: self.rate_hz,
            names: &self.names,
            key,
        }
    }
}

#[cfg(test)]
impl Context {
    /// A context for unit tests: `n` joints `j0…`, 1 kHz, no limits.
    fn for_test(n: usize, initial: FlexState, open_loop: bool) -> Self {
        Self {
            n,
            names: (0..n).map(|i| format!("j{i}")).collect(),
            initial,
            reference: ReferenceSample::zeros(n),
            period: 1e-3,
            rate_hz: 1e3,
            duration: 1.0,
            open_loop,
            integrator: IntegratorConfig::default(),
            estimation: Estimation::Exact,
            delay: false,
            friction: vec![Stribeck::none(); n],
            motor_friction: vec![(0.0, 1.0); n],
            max_torque: DVector::from_element(n, f64::INFINITY),
        }
    }
}

#[cfg(test)]
fn rcmm() -> flexjoint_model::Robot {
    flexjoint_model::Robot::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/rcmm/rcmm.toml"
    ))
    .unwrap()
}
