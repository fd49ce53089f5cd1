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
//! `(q, q̇)` are states. The plant is `ẋ = f(x, τ)` of
//! [`NativePlant::derivative`], the controller `τ = κ(x̂, y, r(0))` of
//! [`Controller::compute`], both differentiated by central differences.

use std::f64::consts::PI;
use std::fmt;

use flexjoint_control::PdGravity;
use flexjoint_core::{
    ControlInput, Controller, Estimate, FlexState, JointParams, Measurement, ReferenceSample,
    Stribeck, Transmission,
};
use flexjoint_model::{crba, gravity, Data, JointKind, Model};
use flexjoint_sim::{IntegratorConfig, NativePlant};
use nalgebra::linalg::Schur;
use nalgebra::{Complex, DMatrix, DVector, SymmetricEigen};
use serde::Serialize;

use crate::build::{model_observer, Built};
use crate::kinds::{
    AdaptiveConfig, CompositeConfig, DifferenceConfig, EhgoConfig, EkfConfig, HgoConfig,
    LuenbergerConfig, PdConfig, ResolvedObserver,
};
use flexjoint_observers::{chain_spectral_radius, error_map, polynomial_roots};

/// How serious a [`Finding`] is; ordered `Info < Warning < Error`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// A number worth knowing.
    Info,
    /// Likely to degrade the run or to violate a design assumption.
    Warning,
    /// The run, as configured, is expected to fail or to be meaningless.
    Error,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        })
    }
}

/// One result of [`check`]: a severity, a topic (one of the `Finding::*`
/// constants) and a one-line message with the numbers behind it.
///
/// `Display` prints `severity [topic] message` with the severity padded to
/// seven characters, e.g.
/// `error   [discrete-stability] spectral radius 1.37 > 1 at 1000 Hz: ...`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// How serious it is.
    pub severity: Severity,
    /// What it is about, e.g. [`Finding::DISCRETE_STABILITY`].
    pub topic: &'static str,
    /// One line, with the numbers.
    pub message: String,
}

impl Finding {
    /// Continuous-time closed-loop eigenvalues of `A + B K` at `t = 0`,
    /// `A = ∂f/∂x`, `B = ∂f/∂τ`, `K = ∂κ/∂x`.
    pub const EIGENVALUES: &'static str = "eigenvalues";
    /// Elastic mode `ω_f,i = √(K_i (1/M_ii + 1/(N_i² J_i)))` against the
    /// controller bandwidth.
    pub const TIME_SCALE: &'static str = "time-scale";
    /// The documented design conditions of the adaptive law and of the
    /// composite control, per joint over the workspace: slow
    /// bandwidths against `ω_f/5`, the boundary-layer damping ratio `ζ_f` in
    /// `[0.5, 1]` and the sampling rule `2 ζ_f ω_f T ≤ 0.5`
    /// (docs/controllers.md).
    pub const DESIGN: &'static str = "design-conditions";
    /// Spectral radius of the sampled loop map `Φ + Γ K`, `Φ = e^{A T}`,
    /// `Γ = ∫₀ᵀ e^{A s} ds B`.
    pub const DISCRETE_STABILITY: &'static str = "discrete-stability";
    /// Stability of the integrator step, `|R(λ h)| ≤ 1`.
    pub const INTEGRATOR: &'static str = "integrator";
    /// Observer gains (Routh–Hurwitz, [`hurwitz`], ε > 0), the sampled
    /// correction chains at the control rate and the spectral radius of the
    /// observer's linearised error map.
    pub const OBSERVER: &'static str = "observer";
    /// Motor torque `G_i(q0)/N_i` against `actuators.max_torque`.
    pub const GRAVITY_TORQUE: &'static str = "gravity-torque";
    /// Tomei's set-point condition `min_i K_i N_i² k_p,i/(K_i + N_i² k_p,i) > α`,
    /// `α = max_q ‖∂G/∂q‖₂`.
    pub const TOMEI: &'static str = "tomei";
    /// Encoder resolutions.
    pub const ENCODERS: &'static str = "encoders";
    /// The first command `|τ_i(0)|` against `actuators.max_torque` (the
    /// linear analysis assumes the loop is not saturated).
    pub const SATURATION: &'static str = "saturation";
    /// The linearisation itself failed (non-finite torque, singular mass
    /// matrix); the analyses that need it are skipped.
    pub const LINEARISATION: &'static str = "linearisation";

    fn new(severity: Severity, topic: &'static str, message: impl Into<String>) -> Self {
        Self {
            severity,
            topic,
            message: message.into(),
        }
    }

    fn info(topic: &'static str, message: impl Into<String>) -> Self {
        Self::new(Severity::Info, topic, message)
    }

    fn warning(topic: &'static str, message: impl Into<String>) -> Self {
        Self::new(Severity::Warning, topic, message)
    }

    fn error(topic: &'static str, message: impl Into<String>) -> Self {
        Self::new(Severity::Error, topic, message)
    }
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:<7} [{}] {}", self.severity, self.topic, self.message)
    }
}

/// True when any finding has [`Severity::Error`]:
/// `∃ f ∈ findings : f.severity = Error`.
#[must_use]
pub fn has_errors(findings: &[Finding]) -> bool {
    findings.iter().any(|f| f.severity == Severity::Error)
}

/// Routh–Hurwitz test of the monic polynomial
/// `p(s) = sⁿ + c₁ sⁿ⁻¹ + … + cₙ` given `coeffs = [c₁, …, cₙ]`: true when
/// every root has a negative real part, i.e. when every entry of the first
/// column of the Routh array is positive (a zero entry counts as not
/// stable). The empty polynomial `p(s) = 1` has no roots and is stable.
///
/// For the EHGO of paper eq. (6) the link-side gains `[α₁, α₂]` and the
/// extended motor-side gains `[β₁, β₂, β₃]` must both pass; the paper's
/// `α = (3, 2)` and `β = (6, 11, 6)` do (roots −1, −2 and −1, −2, −3).
///
/// # Example
/// ```
/// use flexjoint_scenario::hurwitz;
/// assert!(hurwitz(&[3.0, 2.0])); // (s + 1)(s + 2)
/// assert!(!hurwitz(&[1.0, 1.0, 2.0])); // s³ + s² + s + 2 has roots with Re > 0
/// ```
#[must_use]
pub fn hurwitz(coeffs: &[f64]) -> bool {
    flexjoint_observers::hurwitz(coeffs)
}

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
/// 4. RK4 stability `|R(λ h)| ≤ 1`, `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`, for
///    every eigenvalue of `A` with the friction slope at zero velocity;
///    Dormand–Prince: the largest step with `|R₅(λh)| ≤ 1`,
///    `R₅(z) = Σ_{k≤5} z^k/k! + z⁶/600`, and the steps it forces;
/// 5. observer: Hurwitz gains and ε (built with the controller's model, as
///    the run does; invalid gains are an error), the spectral radius of
///    the sampled correction chains (`chain_spectral_radius`, Error above
///    one, with the smallest stable ε), and the spectral radius of the
///    observer's linearised error map `∂x̂_(k+1)/∂x̂_k` over one period at
///    the observer model's rest point at `q₀` (at rest and moving at
///    `q̇ = 10 v_s`; Error above one);
/// 6. `|G_i(q₀)|/N_i` against the torque limit (Error above, Warning above
///    80 %), the first command `|τ_i(0)|` (Warning above 80 %), Tomei's `chain_stiffness() > α = max_q ‖∂G/∂q‖₂` for PD, the
///    design conditions of the adaptive law and of the
///    composite control per elastic joint over the workspace ([`Finding::DESIGN`]:
///    slow bandwidth `≲ ω_f/5`, `ζ_f ∈ [0.5, 1]`, `2 ζ_f ω_f T ≤ 0.5`;
///    Warning outside), and the encoder resolutions.
pub fn check(built: &mut Built) -> Vec<Finding> {
    let mut out = Vec::new();
    let ctx = Context::new(built);
    match linearise(
        built.plant.model(),
        built.plant.joints(),
        built.controller.as_mut(),
        &ctx,
    ) {
        Ok(lin) => {
            let tol = eigen_findings(&lin, &ctx, &mut out);
            saturation_findings(&lin, &ctx, &mut out);
            time_scale_findings(built, &ctx, &mut out);
            discrete_findings(&lin, &ctx, tol, &mut out);
            integrator_findings(&lin, &ctx, &mut out);
        }
        Err(e) => out.push(Finding::error(
            Finding::LINEARISATION,
            format!(
                "cannot linearise the loop at t = 0: {e}; eigenvalue, time-scale, \
                 discrete-time and integrator checks skipped"
            ),
        )),
    }
    observer_findings(built, &ctx, &mut out);
    gravity_torque_findings(built, &ctx, &mut out);
    tomei_findings(built, &mut out);
    design_findings(built, &ctx, &mut out);
    encoder_findings(built, &ctx, &mut out);
    built.controller.reset();
    out
}

// ---------------------------------------------------------------------------
// context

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
    observer: ResolvedObserver,
    delay: bool,
    friction: Vec<Stribeck>,
    /// Motor-side Coulomb friction `(f_c, v_m)` per joint (plant).
    motor_friction: Vec<(f64, f64)>,
    max_torque: DVector<f64>,
}

impl Context {
    fn new(built: &Built) -> Self {
        let n = built.plant.model().dof();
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
            open_loop: built.controller_kind.kind().is_open_loop(),
            integrator: *built.plant.integrator().config(),
            observer: built.observer_kind.clone(),
            delay: built.sensors.config().delay_one_sample,
            friction: built.plant.joints().iter().map(|j| j.friction).collect(),
            motor_friction: {
                let (fc, vm) = built.plant.motor_friction();
                fc.iter().zip(vm.iter()).map(|(a, b)| (*a, *b)).collect()
            },
            max_torque: built.actuators.max_torque.clone(),
        }
    }

    fn name(&self, i: usize) -> &str {
        self.names.get(i).map_or("?", String::as_str)
    }
}

// ---------------------------------------------------------------------------
// reduced coordinates

/// Reduced state layout `[q (n), q̇ (n), θ_e (m), θ̇_e (m)]` with `e` the
/// elastic joints; rigid joints have `θ = N q`, `θ̇ = N q̇`.
#[derive(Debug, Clone)]
struct Coords {
    n: usize,
    /// Index among the elastic joints, per joint.
    slot: Vec<Option<usize>>,
    /// Joint of each elastic slot.
    elastic: Vec<usize>,
    ratio: Vec<f64>,
}

impl Coords {
    fn new(joints: &[JointParams]) -> Self {
        let mut slot = Vec::with_capacity(joints.len());
        let mut elastic = Vec::new();
        for (i, j) in joints.iter().enumerate() {
            if j.is_elastic() {
                slot.push(Some(elastic.len()));
                elastic.push(i);
            } else {
                slot.push(None);
            }
        }
        Self {
            n: joints.len(),
            slot,
            elastic,
            ratio: joints.iter().map(|j| j.gear_ratio).collect(),
        }
    }

    fn m(&self) -> usize {
        self.elastic.len()
    }

    fn dim(&self) -> usize {
        2 * self.n + 2 * self.m()
    }

    /// Number of measured positions `(q, θ_e)`.
    fn npos(&self) -> usize {
        self.n + self.m()
    }

    /// Reduced index of measured position `p`.
    fn pos_index(&self, p: usize) -> usize {
        if p < self.n {
            p
        } else {
            2 * self.n + (p - self.n)
        }
    }

    /// Reduced index of the velocity of measured position `p`.
    fn vel_index(&self, p: usize) -> usize {
        if p < self.n {
            self.n + p
        } else {
            2 * self.n + self.m() + (p - self.n)
        }
    }

    fn pack(&self, s: &FlexState) -> DVector<f64> {
        let (n, m) = (self.n, self.m());
        let mut x = DVector::zeros(self.dim());
        for i in 0..n {
            x[i] = s.q[i];
            x[n + i] = s.qd[i];
        }
        for (e, &i) in self.elastic.iter().enumerate() {
            x[2 * n + e] = s.theta[i];
            x[2 * n + m + e] = s.thetad[i];
        }
        x
    }

    fn to_state(&self, x: &DVector<f64>, s: &mut FlexState) {
        let (n, m) = (self.n, self.m());
        for i in 0..n {
            s.q[i] = x[i];
            s.qd[i] = x[n + i];
            match self.slot[i] {
                Some(e) => {
                    s.theta[i] = x[2 * n + e];
                    s.thetad[i] = x[2 * n + m + e];
                }
                None => {
                    s.theta[i] = self.ratio[i] * x[i];
                    s.thetad[i] = self.ratio[i] * x[n + i];
                }
            }
        }
    }

    /// Measurement of the reduced positions `(q, θ_e)` (rigid: `θ = N q`).
    fn to_measurement(&self, p: &DVector<f64>, y: &mut Measurement) {
        let n = self.n;
        y.t = 0.0;
        for i in 0..n {
            y.q[i] = p[i];
            y.theta[i] = match self.slot[i] {
                Some(e) => p[n + e],
                None => self.ratio[i] * p[i],
            };
        }
    }

    fn positions(&self, x: &DVector<f64>) -> DVector<f64> {
        DVector::from_fn(self.npos(), |p, _| x[self.pos_index(p)])
    }

    fn pack_derivative(&self, d: &FlexState) -> DVector<f64> {
        self.pack(d)
    }

    /// Floor of the finite-difference scale of reduced component `k`.
    fn scale_floor(&self, k: usize) -> f64 {
        let (n, m) = (self.n, self.m());
        if k < 2 * n {
            0.1
        } else {
            let e = if k < 2 * n + m {
                k - 2 * n
            } else {
                k - 2 * n - m
            };
            0.1 * self.ratio[self.elastic[e]].abs().max(1.0)
        }
    }

    /// Position selector `P` (npos × dim): `P x = (q, θ_e)`.
    fn pos_selector(&self) -> DMatrix<f64> {
        let mut p = DMatrix::zeros(self.npos(), self.dim());
        for i in 0..self.npos() {
            p[(i, self.pos_index(i))] = 1.0;
        }
        p
    }

    /// Velocity selector `V` (npos × dim): `V x = (q̇, θ̇_e)`.
    fn vel_selector(&self) -> DMatrix<f64> {
        let mut v = DMatrix::zeros(self.npos(), self.dim());
        for i in 0..self.npos() {
            v[(i, self.vel_index(i))] = 1.0;
        }
        v
    }
}

// ---------------------------------------------------------------------------
// linearisation

/// The loop linearised at the initial state.
struct Linear {
    coords: Coords,
    /// `∂f/∂x` without friction (its value at v₀ is held as a disturbance).
    a_nf: DMatrix<f64>,
    /// `∂f/∂τ`.
    b: DMatrix<f64>,
    /// `∂f/∂d` for a link-side torque `d`: friction adds `−(∂f/∂d) diag(F') `
    /// to the velocity columns.
    d_cols: DMatrix<f64>,
    /// `∂κ/∂x̂` (estimate).
    k_est: DMatrix<f64>,
    /// `∂κ/∂y` (measured positions).
    k_meas: DMatrix<f64>,
    /// Friction slope with the sign held, at the initial velocity.
    slope_held: Vec<f64>,
    /// Friction slope at zero velocity, regularised (for a rigid joint it
    /// includes the reflected motor-side friction slope `N² f_c / v_m`).
    slope_zero: Vec<f64>,
    /// Rate `f_c / (v_m J)` of the plant's motor-side friction at zero motor
    /// velocity, per elastic slot (1/s).
    motor_zero: Vec<f64>,
    /// Torque at the operating point.
    tau0: DVector<f64>,
}

impl Linear {
    /// `A` with the friction slopes `slope` on the link velocities.
    fn a_with(&self, slope: &[f64]) -> DMatrix<f64> {
        let mut a = self.a_nf.clone();
        let n = self.coords.n;
        for (j, s) in slope.iter().enumerate() {
            let col = self.d_cols.column(j) * (-s);
            let mut target = a.column_mut(n + j);
            target += col;
        }
        a
    }

    /// `A` with every friction slope at zero velocity, link and motor side.
    fn a_zero(&self) -> DMatrix<f64> {
        let mut a = self.a_with(&self.slope_zero);
        let (n, m) = (self.coords.n, self.coords.m());
        for (e, r) in self.motor_zero.iter().enumerate() {
            a[(2 * n + m + e, 2 * n + m + e)] -= r;
        }
        a
    }

    /// `K = ∂κ/∂x̂ + ∂κ/∂y P`.
    fn k(&self) -> DMatrix<f64> {
        &self.k_est + &self.k_meas * self.coords.pos_selector()
    }
}

/// Evaluates `f` and `κ` on reduced states.
struct Evaluator<'a> {
    coords: Coords,
    plant: NativePlant,
    controller: &'a mut dyn Controller,
    reference: &'a ReferenceSample,
    dt: f64,
    state: FlexState,
    deriv: FlexState,
    est_state: FlexState,
    est: Estimate,
    meas: Measurement,
    tau: DVector<f64>,
}

impl Evaluator<'_> {
    fn f(&mut self, x: &DVector<f64>, tau: &DVector<f64>) -> Result<DVector<f64>, String> {
        self.coords.to_state(x, &mut self.state);
        self.plant
            .derivative(&self.state, tau, &mut self.deriv)
            .map_err(|e| e.to_string())?;
        let d = self.coords.pack_derivative(&self.deriv);
        if d.iter().all(|v| v.is_finite()) {
            Ok(d)
        } else {
            Err("the plant's derivative is not finite".to_owned())
        }
    }

    fn f_with_disturbance(
        &mut self,
        x: &DVector<f64>,
        tau: &DVector<f64>,
        d: &DVector<f64>,
    ) -> Result<DVector<f64>, String> {
        self.plant
            .set_link_disturbance(d)
            .map_err(|e| e.to_string())?;
        self.f(x, tau)
    }

    /// `κ(x̂, y)`, the controller reset first.
    fn kappa(
        &mut self,
        x_est: &DVector<f64>,
        y_pos: &DVector<f64>,
    ) -> Result<DVector<f64>, String> {
        self.coords.to_state(x_est, &mut self.est_state);
        self.est.set_from_state(&self.est_state);
        self.coords.to_measurement(y_pos, &mut self.meas);
        self.controller.reset();
        self.tau.fill(0.0);
        let input = ControlInput::new(0.0, self.dt, self.reference, &self.est, &self.meas);
        self.controller.compute(&input, &mut self.tau);
        if self.tau.iter().all(|v| v.is_finite()) {
            Ok(self.tau.clone())
        } else {
            Err(format!(
                "the controller returned a non-finite torque {}",
                vec_str(self.tau.as_slice())
            ))
        }
    }
}

/// Relative finite-difference step, about `ε^{1/3}` for central differences.
const FD_REL: f64 = 1e-5;

/// Central-difference Jacobian of `g` at `x0` with steps `h_k`.
fn jacobian(
    x0: &DVector<f64>,
    steps: &[f64],
    rows: usize,
    mut g: impl FnMut(&DVector<f64>) -> Result<DVector<f64>, String>,
) -> Result<DMatrix<f64>, String> {
    let mut jac = DMatrix::zeros(rows, x0.len());
    let mut x = x0.clone();
    for (k, &h) in steps.iter().enumerate() {
        x[k] = x0[k] + h;
        let fp = g(&x)?;
        x[k] = x0[k] - h;
        let fm = g(&x)?;
        x[k] = x0[k];
        jac.set_column(k, &((fp - fm) / (2.0 * h)));
    }
    Ok(jac)
}

/// Friction slope with the sign held: `dF/dv` of the `v_s → 0` model,
/// `f₃ − f₂ f₄ e^{−f₄|v|}` for `v ≠ 0` and `f₃` at `v = 0`.
fn slope_sign_held(f: &Stribeck, v: f64) -> f64 {
    Stribeck {
        smoothing_velocity: 0.0,
        ..*f
    }
    .derivative(v)
}

/// Linearises plant and controller at the initial state.
fn linearise(
    model: &Model,
    joints: &[JointParams],
    controller: &mut dyn Controller,
    ctx: &Context,
) -> Result<Linear, String> {
    let n = model.dof();
    let coords = Coords::new(joints);
    let frictionless: Vec<JointParams> = joints
        .iter()
        .map(|j| JointParams {
            friction: Stribeck::none(),
            ..*j
        })
        .collect();
    let plant = NativePlant::new(
        &flexjoint_model::Robot::from_parts(model.clone(), frictionless),
        IntegratorConfig::default(),
    )
    .map_err(|e| e.to_string())?;
    let v0 = &ctx.initial.qd;
    let d0 = DVector::from_fn(n, |i, _| -joints[i].friction.force(v0[i]));
    let mut ev = Evaluator {
        coords: coords.clone(),
        plant,
        controller,
        reference: &ctx.reference,
        dt: ctx.period,
        state: FlexState::zeros(n),
        deriv: FlexState::zeros(n),
        est_state: FlexState::zeros(n),
        est: Estimate::zeros(n),
        meas: Measurement::zeros(n),
        tau: DVector::zeros(n),
    };
    let x0 = coords.pack(&ctx.initial);
    let dim = coords.dim();
    let steps: Vec<f64> = (0..dim)
        .map(|k| FD_REL * x0[k].abs().max(coords.scale_floor(k)))
        .collect();
    let p0 = coords.positions(&x0);
    let tau0 = ev.kappa(&x0, &p0)?;
    ev.plant
        .set_link_disturbance(&d0)
        .map_err(|e| e.to_string())?;
    let a_nf = jacobian(&x0, &steps, dim, |x| ev.f(x, &tau0))?;
    let tau_steps: Vec<f64> = tau0.iter().map(|t| 1e-4 * t.abs().max(1e-3)).collect();
    let b = jacobian(&tau0, &tau_steps, dim, |t| ev.f(&x0, t))?;
    let d_steps: Vec<f64> = d0.iter().map(|d| 1e-4 * d.abs().max(1.0)).collect();
    let d_cols = jacobian(&d0, &d_steps, dim, |d| ev.f_with_disturbance(&x0, &tau0, d))?;
    let k_est = jacobian(&x0, &steps, n, |x| ev.kappa(x, &p0))?;
    let p_steps: Vec<f64> = (0..coords.npos())
        .map(|p| steps[coords.pos_index(p)])
        .collect();
    let k_meas = jacobian(&p0, &p_steps, n, |p| ev.kappa(&x0, p))?;
    ev.controller.reset();
    let slope_held = joints
        .iter()
        .enumerate()
        .map(|(i, j)| slope_sign_held(&j.friction, v0[i]))
        .collect();
    let motor = |i: usize| ctx.motor_friction.get(i).copied().unwrap_or((0.0, 1.0));
    let slope_zero = joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let (fc, vm) = motor(i);
            let reflected = if j.is_elastic() {
                0.0
            } else {
                j.gear_ratio * j.gear_ratio * fc / vm
            };
            j.friction.derivative(0.0) + reflected
        })
        .collect();
    let motor_zero = coords
        .elastic
        .iter()
        .map(|&i| {
            let (fc, vm) = motor(i);
            fc / (vm * joints[i].motor_inertia)
        })
        .collect();
    for (what, m) in [
        ("A", &a_nf),
        ("B", &b),
        ("dF/dd", &d_cols),
        ("K", &k_est),
        ("K_y", &k_meas),
    ] {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(format!("the Jacobian {what} is not finite"));
        }
    }
    Ok(Linear {
        coords,
        a_nf,
        b,
        d_cols,
        k_est,
        k_meas,
        slope_held,
        slope_zero,
        motor_zero,
        tau0,
    })
}

// ---------------------------------------------------------------------------
// linear algebra

/// Diagonal similarity `D⁻¹ A D` with powers of two that equalises row and
/// column norms (Parlett & Reinsch 1969, LAPACK `gebal` without
/// permutations); eigenvalues are unchanged, their accuracy improves for
/// badly scaled matrices such as this one (rows in 1/s, 1/s², 1/J).
fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut a = a.clone();
    let n = a.nrows();
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / 2.0;
            while c < g {
                f *= 2.0;
                c *= 4.0;
                g /= 2.0;
            }
            g = r * 2.0;
            while c >= g {
                f /= 2.0;
                c /= 4.0;
                g *= 2.0;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 0..n {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    a
}

/// Eigenvalues of a real square matrix (balanced, then real Schur form),
/// sorted by decreasing real part.
fn eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if a.nrows() == 0 {
        return Some(Vec::new());
    }
    if a.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = Schur::try_new(balance(a), f64::EPSILON, 100_000)?;
    let mut v: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    v.sort_by(|x, y| {
        y.re.total_cmp(&x.re)
            .then_with(|| y.im.abs().total_cmp(&x.im.abs()))
            .then_with(|| y.im.total_cmp(&x.im))
    });
    Some(v)
}

fn spectral_radius(a: &DMatrix<f64>) -> Option<f64> {
    eigenvalues(a).map(|v| v.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// Zero-order-hold discretisation: `exp([[A, B], [0, 0]] T) = [[Φ, Γ], [0, I]]`,
/// so `Φ = e^{A T}` and `Γ = ∫₀ᵀ e^{A s} ds B`.
fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (d, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(d + m, d + m);
    aug.view_mut((0, 0), (d, d)).copy_from(&(a * t));
    aug.view_mut((0, d), (d, m)).copy_from(&(b * t));
    let e = aug.exp();
    (
        e.view((0, 0), (d, d)).into_owned(),
        e.view((0, d), (d, m)).into_owned(),
    )
}

// ---------------------------------------------------------------------------
// 1. eigenvalues

/// Tolerance on "positive" real parts: `10⁻⁶ max(1, max |λ|)`, above the
/// finite-difference and rounding noise of structurally zero eigenvalues.
fn re_tolerance(eigs: &[Complex<f64>]) -> f64 {
    1e-6 * eigs.iter().map(|z| z.norm()).fold(1.0, f64::max)
}

/// Reports the closed-loop eigenvalues; returns the tolerance on positive
/// real parts used (1/s).
fn eigen_findings(lin: &Linear, ctx: &Context, out: &mut Vec<Finding>) -> f64 {
    let k = lin.k();
    let a_held = lin.a_with(&lin.slope_held) + &lin.b * &k;
    let a_zero = lin.a_zero() + &lin.b * &k;
    let (Some(e_held), Some(e_zero)) = (eigenvalues(&a_held), eigenvalues(&a_zero)) else {
        out.push(Finding::error(
            Finding::EIGENVALUES,
            "the eigenvalue iteration did not converge on the closed-loop Jacobian",
        ));
        return 1e-6;
    };
    let tol = re_tolerance(&e_held);
    let v0 = vec_str(ctx.initial.qd.as_slice());
    let (slow, fast) = extreme_real_parts(&e_held);
    out.push(Finding::info(
        Finding::EIGENVALUES,
        format!(
            "closed loop A + BK at t = 0 (q_dot = {v0}, tau = {} N·m, friction sign held, \
             F'(v0) = {}): {} eigenvalues {}; slowest |Re| = {} 1/s, fastest Re = {} 1/s",
            vec_str(lin.tau0.as_slice()),
            vec_str(&lin.slope_held),
            e_held.len(),
            eig_str(&e_held),
            g(chop(slow, tol)),
            g(fast)
        ),
    ));
    let (_, fast_zero) = extreme_real_parts(&e_zero);
    out.push(Finding::info(
        Finding::EIGENVALUES,
        format!(
            "with the friction slope at zero velocity F'(0) = (f1 + f2)/v_s + f3 = {}: {}; \
             fastest Re = {} 1/s",
            vec_str(&lin.slope_zero),
            eig_str(&e_zero),
            g(fast_zero)
        ),
    ));
    let unstable: Vec<Complex<f64>> = e_held.iter().copied().filter(|z| z.re > tol).collect();
    if !unstable.is_empty() {
        let worst = unstable[0].re;
        let zero_note = if e_zero.iter().any(|z| z.re > re_tolerance(&e_zero)) {
            "also with the friction slope at zero velocity"
        } else {
            "stiction at zero velocity hides it only until the link slides"
        };
        let msg = format!(
            "{} eigenvalue(s) with positive real part {} (tolerance {} 1/s): the loop is unstable \
             at the start of the reference, errors grow by e every {} s; {zero_note}",
            unstable.len(),
            eig_str(&unstable),
            g(tol),
            g(1.0 / worst)
        );
        out.push(if ctx.open_loop {
            Finding::warning(
                Finding::EIGENVALUES,
                format!(
                    "{msg} (open-loop controller: nothing corrects the plant's own instability \
                     or the residual of an inexact gravity feed-forward)"
                ),
            )
        } else {
            Finding::error(Finding::EIGENVALUES, msg)
        });
    }
    tol
}

/// Warns when the first command `|τ_i(0)|` exceeds 80 % of the torque limit.
fn saturation_findings(lin: &Linear, ctx: &Context, out: &mut Vec<Finding>) {
    for i in 0..ctx.n {
        let (tau, lim) = (lin.tau0[i].abs(), ctx.max_torque[i]);
        if lim.is_finite() && tau > 0.8 * lim {
            let what = if tau > lim {
                "the loop starts saturated, outside the linear analysis"
            } else {
                "the loop starts near saturation"
            };
            out.push(Finding::warning(
                Finding::SATURATION,
                format!(
                    "{}: the first command |τ(0)| = {} N·m is {} % of actuators.max_torque = {}: \
                     {what}",
                    ctx.name(i),
                    g(tau),
                    g(100.0 * tau / lim),
                    g(lim)
                ),
            ));
        }
    }
}

/// Smallest `|Re λ|` and the most negative (or largest-magnitude) real part.
fn extreme_real_parts(e: &[Complex<f64>]) -> (f64, f64) {
    let slow = e.iter().map(|z| z.re.abs()).fold(f64::INFINITY, f64::min);
    let fast = e
        .iter()
        .map(|z| z.re)
        .fold(0.0, |acc: f64, r| if r.abs() > acc.abs() { r } else { acc });
    (if slow.is_finite() { slow } else { 0.0 }, fast)
}

// ---------------------------------------------------------------------------
// 2. time-scale separation

fn time_scale_findings(built: &mut Built, ctx: &Context, out: &mut Vec<Finding>) {
    let model = built.plant.model().clone();
    let joints = built.plant.joints().to_vec();
    let mut data = Data::new(&model);
    let m = match crba(&model, &mut data, &ctx.initial.q) {
        Ok(m) => m.clone(),
        Err(e) => {
            out.push(Finding::error(Finding::TIME_SCALE, format!("M(q0): {e}")));
            return;
        }
    };
    // controller bandwidth: per joint for PD, one number otherwise
    let pd_kp = if let Some(PdConfig { kp, .. }) = built.controller_kind.downcast_ref() {
        kp.expand("controller.kp", ctx.n).ok()
    } else {
        None
    };
    let generic_bandwidth = if pd_kp.is_none() && !ctx.open_loop {
        rigid_bandwidth(&model, &joints, built.controller.as_mut(), ctx)
    } else {
        None
    };
    let mut any = false;
    for (i, j) in joints.iter().enumerate() {
        let Some(k) = j.stiffness() else { continue };
        any = true;
        let mii = m[(i, i)];
        let refl = j.reflected_inertia();
        let wf = (k * (1.0 / mii + 1.0 / refl)).sqrt();
        let base = format!(
            "{}: elastic mode ω_f = √(K (1/M_ii + 1/(N²J))) = {} rad/s ({} Hz) with K = {}, \
             M_ii(q0) = {}, N²J = {} ({}× M_ii)",
            ctx.name(i),
            g(wf),
            g(wf / (2.0 * PI)),
            g(k),
            g(mii),
            g(refl),
            g(refl / mii)
        );
        let (bw, how) = if let Some(kp) = &pd_kp {
            let nn = j.gear_ratio;
            (
                (nn * nn * kp[i] / mii).sqrt(),
                format!(
                    "PD bandwidth √(N² kp / M_ii) = √({} / {})",
                    g(nn * nn * kp[i]),
                    g(mii)
                ),
            )
        } else if let Some(bw) = generic_bandwidth {
            (
                bw,
                "largest |λ| of the rigid-joint (K → ∞) closed loop".to_owned(),
            )
        } else {
            out.push(Finding::info(
                Finding::TIME_SCALE,
                format!("{base}; open-loop controller: no bandwidth to compare"),
            ));
            continue;
        };
        let ratio = wf / bw;
        let msg = format!(
            "{base}; {how} = {} rad/s; ω_f / bandwidth = {}",
            g(bw),
            g(ratio)
        );
        // descriptive: the laws that rely on the separation are checked per
        // joint against their own conditions under [design-conditions];
        // Tomei's PD and exact tracking do not need it
        out.push(Finding::info(
            Finding::TIME_SCALE,
            if ratio < 3.0 {
                format!("{msg} < 3: no time-scale separation at this bandwidth")
            } else {
                format!("{msg} ≥ 3")
            },
        ));
    }
    if !any {
        out.push(Finding::info(
            Finding::TIME_SCALE,
            "no elastic joints: no elastic modes to separate",
        ));
    }
}

/// Largest `|λ|` of the closed loop on the rigid-joint approximation
/// (`θ = N q`, inertia `M + N² J`), the slow subsystem of the singular
/// perturbation.
fn rigid_bandwidth(
    model: &Model,
    joints: &[JointParams],
    controller: &mut dyn Controller,
    ctx: &Context,
) -> Option<f64> {
    let rigid: Vec<JointParams> = joints
        .iter()
        .map(|j| JointParams {
            transmission: Transmission::Rigid,
            ..*j
        })
        .collect();
    let lin = linearise(model, &rigid, controller, ctx).ok()?;
    let a = lin.a_with(&lin.slope_held) + &lin.b * lin.k();
    eigenvalues(&a).map(|e| e.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

// ---------------------------------------------------------------------------
// 3. discrete-time stability

/// What the controller sees in the sampled loop.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seen {
    /// The exact state at `t_k`.
    State,
    /// Encoder positions and backward-difference velocities.
    Difference,
}

/// The linear sampled loop at period `t`. The augmented state is
/// `z_k = (x_k, p_{k−1}, …, p_{k−H})` (`p` the measured positions), the
/// measurement `y_k = p_{k−δ}` (`δ = 1` with a one-sample sensor delay),
/// the estimate `x̂ = x_k` (exact) or `(y_k, (y_k − y_{k−1})/T)` (backward
/// differences), `τ_k = K_x̂ x̂ + K_y y_k` and `x_{k+1} = Φ x_k + Γ τ_k`.
fn loop_map(lin: &Linear, a: &DMatrix<f64>, seen: Seen, delay: bool, t: f64) -> DMatrix<f64> {
    let (phi, gamma) = zoh(a, &lin.b, t);
    let c = &lin.coords;
    let (d, p) = (c.dim(), c.npos());
    let delta = usize::from(delay);
    let hist = match seen {
        Seen::State => delta,
        Seen::Difference => delta + 1,
    };
    let zd = d + hist * p;
    let psel = c.pos_selector();
    let sel = |lag: usize| -> DMatrix<f64> {
        let mut s = DMatrix::zeros(p, zd);
        if lag == 0 {
            s.view_mut((0, 0), (p, d)).copy_from(&psel);
        } else {
            s.view_mut((0, d + (lag - 1) * p), (p, p))
                .fill_with_identity();
        }
        s
    };
    let y = sel(delta);
    let xhat = match seen {
        Seen::State => {
            let mut s = DMatrix::zeros(d, zd);
            s.view_mut((0, 0), (d, d)).fill_with_identity();
            s
        }
        Seen::Difference => {
            psel.transpose() * &y + c.vel_selector().transpose() * ((&y - sel(delta + 1)) / t)
        }
    };
    let l = &lin.k_est * xhat + &lin.k_meas * &y;
    let mut mz = DMatrix::zeros(zd, zd);
    let mut top = &gamma * l;
    {
        let mut v = top.view_mut((0, 0), (d, d));
        v += &phi;
    }
    mz.view_mut((0, 0), (d, zd)).copy_from(&top);
    for lag in 1..=hist {
        mz.view_mut((d + (lag - 1) * p, 0), (p, zd))
            .copy_from(&sel(lag - 1));
    }
    mz
}

/// Result of the search for the largest stable control period.
enum PeriodSearch {
    /// Unstable already at the smallest period tried.
    None(f64),
    /// Radius below one for every period up to this one.
    Up(f64),
    /// Stable up to the largest period tried.
    Beyond(f64),
}

/// Scans `T` geometrically from `t_min` (factor 1.15) for the first period
/// with `ρ(T) > 1 + tol(T)`, then bisects the boundary (40 halvings in
/// `log T`).
fn largest_stable_period(t_min: f64, t_max: f64, unstable: impl Fn(f64) -> bool) -> PeriodSearch {
    if unstable(t_min) {
        return PeriodSearch::None(t_min);
    }
    let mut lo = t_min;
    let mut hi = None;
    while lo < t_max {
        let next = (lo * 1.15).min(t_max);
        if unstable(next) {
            hi = Some(next);
            break;
        }
        lo = next;
    }
    let Some(mut hi) = hi else {
        return PeriodSearch::Beyond(t_max);
    };
    for _ in 0..40 {
        let mid = (lo * hi).sqrt();
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    PeriodSearch::Up(lo)
}

fn period_str(s: &PeriodSearch) -> String {
    match s {
        PeriodSearch::None(t) => format!(
            "no control period ≥ {} is stable (the continuous-time loop is not stable)",
            time_str(*t)
        ),
        PeriodSearch::Up(t) => format!(
            "largest stable control period {} ({} Hz)",
            time_str(*t),
            g(1.0 / t)
        ),
        PeriodSearch::Beyond(t) => {
            format!("stable for every control period up to {}", time_str(*t))
        }
    }
}

fn discrete_findings(lin: &Linear, ctx: &Context, tol_ct: f64, out: &mut Vec<Finding>) {
    let t = ctx.period;
    let a_held = lin.a_with(&lin.slope_held);
    let a_zero = lin.a_zero();
    let tol = |tt: f64| 1e-9 + tt * tol_ct;
    let radius = |a: &DMatrix<f64>, seen: Seen, delay: bool, tt: f64| {
        spectral_radius(&loop_map(lin, a, seen, delay, tt)).unwrap_or(f64::INFINITY)
    };
    let t_min = (t * 1e-4).max(1e-9);
    let t_max = (t * 1e3).max(1.0);
    let mut cases = vec![(
        Seen::State,
        false,
        "state feedback (the controller sees x at t_k)".to_owned(),
    )];
    let delay_note = if ctx.delay {
        ", readings one sample late"
    } else {
        ""
    };
    match observer_view(&ctx.observer) {
        ObsView::Difference => cases.push((
            Seen::Difference,
            ctx.delay,
            format!(
                "the configured finite-difference observer (velocities (y_k - y_(k-1))/T{delay_note})"
            ),
        )),
        ObsView::Ehgo(_) | ObsView::Hgo(_) | ObsView::Luenberger(_) | ObsView::Ekf(_) => {}
        ObsView::None => {
            if ctx.delay && lin.k_meas.iter().any(|v| *v != 0.0) {
                cases.push((
                    Seen::State,
                    true,
                    "the configured loop (exact state, measurement one sample late)".to_owned(),
                ));
            }
        }
    }
    for (seen, delay, label) in cases {
        let r_held = radius(&a_held, seen, delay, t);
        let r_zero = radius(&a_zero, seen, delay, t);
        let r = r_held.max(r_zero);
        let search = largest_stable_period(t_min, t_max, |tt| {
            radius(&a_held, seen, delay, tt) > 1.0 + tol(tt)
                || radius(&a_zero, seen, delay, tt) > 1.0 + tol(tt)
        });
        let nums = format!(
            "spectral radius of the loop map Φ + ΓK at {} Hz (T = {}): {} with the friction \
             sign held, {} with the friction slope at zero velocity; {}",
            g(ctx.rate_hz),
            time_str(t),
            g6(r_held),
            g6(r_zero),
            period_str(&search)
        );
        if r > 1.0 + tol(t) {
            let msg = format!(
                "spectral radius {} > 1 at {} Hz with {label}: the sampled loop diverges; {nums}",
                g6(r),
                g(ctx.rate_hz)
            );
            out.push(if ctx.open_loop {
                Finding::warning(
                    Finding::DISCRETE_STABILITY,
                    format!(
                        "{msg} (open-loop controller: the plant's own instability, not the gains)"
                    ),
                )
            } else {
                Finding::error(Finding::DISCRETE_STABILITY, msg)
            });
        } else {
            out.push(Finding::info(
                Finding::DISCRETE_STABILITY,
                format!("{label}: {nums}"),
            ));
        }
    }
}

// ---------------------------------------------------------------------------
// 4. integrator

/// `R(z)` of classical RK4: `1 + z + z²/2 + z³/6 + z⁴/24`.
fn rk4_r(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))
}

/// `R(z)` of Dormand–Prince 5(4) (5th-order solution, 7 stages):
/// `1 + z + z²/2 + z³/6 + z⁴/24 + z⁵/120 + z⁶/600`.
fn dp5_r(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z / 600.0)))))
}

/// Largest `h` with `|R(λ h')| ≤ 1` for all `0 < h' ≤ h`, along the ray of
/// `λ` (real parts within `tol` of zero are taken as zero). `None` for an
/// eigenvalue with `Re λ > tol` (a physical instability, which no step
/// makes stable), `∞` for `λ = 0`.
fn stable_step(lambda: Complex<f64>, tol: f64, r: fn(Complex<f64>) -> Complex<f64>) -> Option<f64> {
    if lambda.re > tol {
        return None;
    }
    let lam = Complex::new(lambda.re.min(0.0), lambda.im);
    let mag = lam.norm();
    if mag == 0.0 {
        return Some(f64::INFINITY);
    }
    let dir = lam / mag;
    let bad = |rho: f64| r(dir * rho).norm() > 1.0 + 1e-12;
    let mut lo = 0.0;
    let mut hi = None;
    let mut rho = 0.0;
    while rho < 8.0 {
        rho += 1e-3;
        if bad(rho) {
            hi = Some(rho);
            break;
        }
        lo = rho;
    }
    let mut hi = hi?;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if bad(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(lo / mag)
}

/// The smallest stable step over `eigs` and the eigenvalue that sets it.
fn limiting_step(
    eigs: &[Complex<f64>],
    tol: f64,
    r: fn(Complex<f64>) -> Complex<f64>,
) -> (f64, Option<Complex<f64>>) {
    let mut best = (f64::INFINITY, None);
    for z in eigs {
        if let Some(h) = stable_step(*z, tol, r) {
            if h < best.0 {
                best = (h, Some(*z));
            }
        }
    }
    best
}

fn integrator_findings(lin: &Linear, ctx: &Context, out: &mut Vec<Finding>) {
    let a_zero = lin.a_zero();
    let a_held = lin.a_with(&lin.slope_held);
    let (Some(e_zero), Some(e_held)) = (eigenvalues(&a_zero), eigenvalues(&a_held)) else {
        out.push(Finding::error(
            Finding::INTEGRATOR,
            "the eigenvalue iteration did not converge on the open-loop Jacobian",
        ));
        return;
    };
    let tol = re_tolerance(&e_zero);
    let lam_max = e_zero.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let n = lin.coords.n;
    // friction rate of each joint at zero velocity, F'(0) (M_eff⁻¹)_ii
    let rates: Vec<f64> = (0..n)
        .map(|i| lin.slope_zero[i] * lin.d_cols[(n + i, i)])
        .collect();
    let head = format!(
        "open-loop Jacobian with the friction slope at zero velocity: max |λ| = {} 1/s \
         (friction rates F'(0) (M⁻¹)_ii = {} 1/s)",
        g(lam_max),
        vec_str(&rates)
    ) + &if lin.motor_zero.iter().any(|r| *r != 0.0) {
        format!(
            "; motor-side friction rates f_c/(v_m J) = {} 1/s",
            vec_str(&lin.motor_zero)
        )
    } else {
        String::new()
    };
    match ctx.integrator {
        IntegratorConfig::Rk4 { step } => {
            let t = ctx.period;
            // the plant's sub-step: the period split into equal steps ≤ step
            let h = {
                let k = ((t / step) * (1.0 - 1e-12)).ceil().max(1.0);
                t / k
            };
            let (h_max, lim) = limiting_step(&e_zero, tol, rk4_r);
            let (h_held, _) = limiting_step(&e_held, re_tolerance(&e_held), rk4_r);
            let lim_str = lim.map_or_else(String::new, |z| {
                format!(
                    " set by λ = {} (|λ h| = {} at the configured step)",
                    z_str(z),
                    g(z.norm() * h)
                )
            });
            if h > h_max * (1.0 + 1e-9) {
                let mut advice = vec![format!("integrator.step ≤ {} (s)", g(h_max * 0.95))];
                advice.push("integrator.kind = \"dormand_prince\"".to_owned());
                let mut vs = Vec::new();
                for (i, rate) in rates.iter().enumerate() {
                    if rate * h > 2.785 {
                        let f = &ctx.friction[i];
                        let x = 2.785 / (h * lin.d_cols[(n + i, i)]);
                        if x > f.viscous {
                            vs.push(format!(
                                "{} smoothing_velocity ≥ {}",
                                ctx.name(i),
                                g((f.coulomb + f.stiction) / (x - f.viscous))
                            ));
                        }
                    }
                }
                if !vs.is_empty() {
                    advice.push(format!(
                        "a larger friction smoothing_velocity in the robot file ({}, at this step)",
                        vs.join(", ")
                    ));
                }
                out.push(Finding::error(
                    Finding::INTEGRATOR,
                    format!(
                        "rk4 sub-step {} is outside the RK4 stability region (|R(λh)| ≤ 1, \
                         |λh| ≤ 2.785 on the real axis): largest stable step {}{lim_str}; {head}; \
                         without the friction band (sign held) the limit is {}; use {}",
                        time_str(h),
                        time_str(h_max),
                        time_str(h_held),
                        advice.join(", or ")
                    ),
                ));
            } else {
                out.push(Finding::info(
                    Finding::INTEGRATOR,
                    format!(
                        "rk4 sub-step {} within the stability limit {}{lim_str}; {head}",
                        time_str(h),
                        time_str(h_max)
                    ),
                ));
            }
        }
        IntegratorConfig::DormandPrince {
            min_step, max_step, ..
        } => {
            let (h_dp, lim) = limiting_step(&e_zero, tol, dp5_r);
            let lim_str = lim.map_or_else(String::new, |z| format!(" (λ = {})", z_str(z)));
            let steps = ctx.duration / h_dp;
            let msg = format!(
                "dormand_prince: its stability region (|R5(λh)| ≤ 1) limits the step to {}{lim_str} \
                 while the Jacobian is this stiff (link velocities near zero), about {} steps ({} \
                 evaluations) over {} s if it lasts; {head}",
                time_str(h_dp),
                g(steps.ceil()),
                g((6.0 * steps).ceil()),
                g(ctx.duration)
            );
            let max_step = max_step.unwrap_or(ctx.period);
            out.push(if h_dp < min_step {
                Finding::warning(
                    Finding::INTEGRATOR,
                    format!(
                        "{msg}; below integrator.min_step = {}: the run will stop as stiff",
                        time_str(min_step)
                    ),
                )
            } else {
                Finding::info(
                    Finding::INTEGRATOR,
                    format!("{msg}; max_step = {}", time_str(max_step)),
                )
            });
        }
    }
}

// ---------------------------------------------------------------------------
// 5. observer

fn observer_findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    let cfg = observer_view(&built.observer_kind);
    let kind = match cfg {
        ObsView::None => {
            out.push(Finding::info(
                Finding::OBSERVER,
                "kind = none (the controller sees the exact state): no observer gains to check",
            ));
            return;
        }
        ObsView::Difference => {
            out.push(Finding::info(
                Finding::OBSERVER,
                "kind = difference (backward differences of the encoders): no observer gains to \
                 check",
            ));
            return;
        }
        ObsView::Ehgo(_) => "ehgo",
        ObsView::Hgo(_) => "hgo",
        ObsView::Luenberger(_) => "luenberger",
        ObsView::Ekf(_) => "ekf",
    };
    let obs = match model_observer(
        &built.observer_kind,
        &built.model_robot,
        &built.initial,
        ctx.period,
        &built.sensors,
        "observer",
    ) {
        Ok(Some(o)) => o,
        Ok(None) => return,
        Err(e) => {
            out.push(Finding::error(
                Finding::OBSERVER,
                format!("kind = {kind}: invalid gains: {e}"),
            ));
            return;
        }
    };
    gain_findings(cfg, kind, ctx, out);
    error_map_findings(obs.as_ref(), kind, built, ctx, out);
}

/// Hurwitz polynomials, poles and the pure-chain discrete stability of a
/// high-gain observer; the poles of a Luenberger observer.
fn gain_findings(cfg: ObsView<'_>, kind: &str, ctx: &Context, out: &mut Vec<Finding>) {
    let t = ctx.period;
    let roots_str = |c: &[f64], scale: f64| -> String {
        let r: Vec<Complex<f64>> = polynomial_roots(c).iter().map(|z| z * scale).collect();
        eig_str(&r)
    };
    match cfg {
        ObsView::Ehgo(EhgoConfig {
            epsilon,
            alpha,
            beta,
            ..
        })
        | ObsView::Hgo(HgoConfig {
            epsilon,
            alpha,
            beta,
            ..
        }) => {
            let Ok(eps) = epsilon.expand("observer.epsilon", ctx.n) else {
                return;
            };
            let e_min = eps.iter().copied().fold(f64::INFINITY, f64::min);
            let rho_link = eps
                .iter()
                .map(|e| chain_spectral_radius(alpha, *e, t))
                .fold(0.0, f64::max);
            let rho_motor = eps
                .iter()
                .map(|e| chain_spectral_radius(beta, *e, t))
                .fold(0.0, f64::max);
            let smallest = |c: &[f64]| -> f64 {
                // the chain is stable for ε above a threshold: bisect in log ε
                let (mut lo, mut hi) = (1e-9_f64, 10.0_f64);
                if chain_spectral_radius(c, hi, t) >= 1.0 {
                    return f64::INFINITY;
                }
                for _ in 0..80 {
                    let mid = (lo * hi).sqrt();
                    if chain_spectral_radius(c, mid, t) < 1.0 {
                        hi = mid;
                    } else {
                        lo = mid;
                    }
                }
                hi
            };
            let eps_min = smallest(alpha).max(smallest(beta));
            let msg = format!(
                "kind = {kind}: s² + α1 s + α2 with α = {} and the motor polynomial with β = {} \
                 are Hurwitz; ε = {} s puts the link poles at {} 1/s and the motor poles at {} \
                 1/s (smallest ε); the correction chains sampled at {} Hz have spectral radii {} \
                 (link) and {} (motor), stable for ε > {} s",
                vec_str(alpha),
                vec_str(beta),
                vec_str(&eps),
                roots_str(alpha, 1.0 / e_min),
                roots_str(beta, 1.0 / e_min),
                g(ctx.rate_hz),
                g6(rho_link),
                g6(rho_motor),
                g(eps_min)
            );
            if rho_link >= 1.0 || rho_motor >= 1.0 {
                out.push(Finding::error(
                    Finding::OBSERVER,
                    format!(
                        "{msg}: ε is too small for the control rate, the sampled observer \
                         diverges (raise observer.epsilon or control_rate_hz)"
                    ),
                ));
            } else {
                out.push(Finding::info(Finding::OBSERVER, msg));
            }
        }
        ObsView::Luenberger(LuenbergerConfig {
            link_poles,
            motor_poles,
            ..
        }) => {
            let z = |p: &[f64]| -> Vec<f64> { p.iter().map(|s| (s * t).exp()).collect() };
            out.push(Finding::info(
                Finding::OBSERVER,
                format!(
                    "kind = luenberger: linearised at the initial state (friction reduced to \
                     its viscous part); poles {} 1/s (link), {} 1/s (motor), placed as z = e^(pT) \
                     = {} and {} at {} Hz",
                    vec_str(link_poles),
                    vec_str(motor_poles),
                    vec_str(&z(link_poles)),
                    vec_str(&z(motor_poles)),
                    g(ctx.rate_hz)
                ),
            ));
        }
        ObsView::Ekf(EkfConfig {
            q, r, disturbance, ..
        }) => {
            out.push(Finding::info(
                Finding::OBSERVER,
                format!(
                    "kind = ekf: {} states per elastic joint; process noise q = {}, measurement \
                     noise r = {}",
                    if *disturbance { 5 } else { 4 },
                    q.as_deref().map_or("default".to_owned(), vec_str),
                    r.as_deref().map_or("from the encoders".to_owned(), vec_str)
                ),
            ));
        }
        ObsView::None | ObsView::Difference => {}
    }
}

/// Spectral radius of the observer's error map over one control period,
/// linearised at the initial state at rest (friction slope at zero
/// velocity) and moving outside the friction band (`q̇ = 10 v_s`).
fn error_map_findings(
    obs: &dyn flexjoint_observers::StateObserver,
    kind: &str,
    built: &Built,
    ctx: &Context,
    out: &mut Vec<Finding>,
) {
    let n = ctx.n;
    let t = ctx.period;
    // the operating point of the observer's own model: at rest at q0, the
    // springs holding its gravity Ĝ(q0), the motors holding them with
    // τ0 = Ĝ(q0)/N, so that the exact estimate is a fixed point of the update
    let model = &built.model_robot;
    let mut data = Data::new(&model.model);
    let g_hat = match gravity(&model.model, &mut data, &ctx.initial.q) {
        Ok(g) => g.clone(),
        Err(e) => {
            out.push(Finding::error(Finding::OBSERVER, format!("Ĝ(q0): {e}")));
            return;
        }
    };
    let mut op = ctx.initial.clone();
    let mut tau = DVector::zeros(n);
    for (i, j) in model.joints.iter().enumerate() {
        op.qd[i] = 0.0;
        op.thetad[i] = 0.0;
        op.theta[i] = match j.stiffness() {
            Some(k) => j.gear_ratio * (op.q[i] + g_hat[i] / k),
            None => j.gear_ratio * op.q[i],
        };
        tau[i] = g_hat[i] / j.gear_ratio;
    }
    let mut y = Measurement::zeros(n);
    y.q.copy_from(&op.q);
    y.theta.copy_from(&op.theta);
    let moving: Vec<f64> = built
        .model_robot
        .joints
        .iter()
        .map(|j| {
            if j.friction.is_zero() {
                0.0
            } else {
                10.0 * j.friction.smoothing_velocity
            }
        })
        .collect();
    let mut cases = vec![("at rest (friction slope at zero velocity)", vec![0.0; n])];
    if moving.iter().any(|v| *v != 0.0) {
        cases.push(("moving at q_dot = 10 v_s", moving));
    }
    let mut parts = Vec::new();
    let mut worst = 0.0_f64;
    for (label, qd) in cases {
        let mut state = op.clone();
        for (i, v) in qd.iter().enumerate().take(n) {
            state.qd[i] = *v;
            state.thetad[i] = built.model_robot.joints[i].gear_ratio * v;
        }
        let mut e = Estimate::zeros(n);
        e.set_from_state(&state);
        let mut o = obs.boxed_clone();
        o.reset(&y);
        o.set_estimate(&e);
        if kind == "ekf" {
            // let the covariance settle at the operating point
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let warm = ((2.0 / t) as usize).clamp(10, 4000);
            for _ in 0..warm {
                o.update(&y, &tau, t);
                o.set_estimate(&e);
            }
        }
        let em = error_map(o.as_ref(), &y, &tau, t);
        let Some(rho) =
            spectral_radius(&em).or_else(|| flexjoint_observers::spectral_radius_by_powers(&em))
        else {
            out.push(Finding::error(
                Finding::OBSERVER,
                format!("kind = {kind}: the error map is not finite"),
            ));
            return;
        };
        worst = worst.max(rho);
        let decay = if rho > 0.0 {
            -rho.ln() / t
        } else {
            f64::INFINITY
        };
        parts.push(format!(
            "{} {label} (slowest error decay {} 1/s)",
            g6(rho),
            g(decay)
        ));
    }
    let msg = format!(
        "kind = {kind}: spectral radius of the linearised error map x̂_(k+1)/x̂_k over one period \
         T = {} at the initial position (the observer's model at rest there): {}",
        time_str(t),
        parts.join("; ")
    );
    if worst > 1.0 + 1e-9 {
        out.push(Finding::error(
            Finding::OBSERVER,
            format!("{msg}: the sampled observer's error grows, the estimate diverges"),
        ));
    } else {
        out.push(Finding::info(Finding::OBSERVER, msg));
    }
}

// ---------------------------------------------------------------------------
// 6. sanity

fn gravity_torque_findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    let model = &built.robot.model;
    let joints = &built.robot.joints;
    let mut data = Data::new(model);
    let g0 = match gravity(model, &mut data, &ctx.initial.q) {
        Ok(v) => v.clone(),
        Err(e) => {
            out.push(Finding::error(
                Finding::GRAVITY_TORQUE,
                format!("G(q0): {e}"),
            ));
            return;
        }
    };
    // peak over the reference, sampled
    let mut r = ReferenceSample::zeros(ctx.n);
    let mut peak = vec![0.0_f64; ctx.n];
    let samples = 400;
    for k in 0..=samples {
        #[allow(clippy::cast_precision_loss)]
        let t = ctx.duration * k as f64 / samples as f64;
        built.trajectory.sample(t, &mut r);
        if let Ok(gv) = gravity(model, &mut data, &r.q) {
            for i in 0..ctx.n {
                peak[i] = peak[i].max(gv[i].abs() / joints[i].gear_ratio);
            }
        }
    }
    for (i, j) in joints.iter().enumerate() {
        let gi = chop(g0[i].abs(), 1e-12);
        let need = gi / j.gear_ratio;
        let lim = built.actuators.max_torque[i];
        let head = format!(
            "{}: holding gravity at q0 needs |G(q0)|/N = {} / {} = {} N·m at the motor",
            ctx.name(i),
            g(gi),
            g(j.gear_ratio),
            g(need)
        );
        let along = format!(
            "(up to {} N·m along the reference)",
            g(chop(peak[i], 1e-15))
        );
        if !lim.is_finite() {
            out.push(Finding::info(
                Finding::GRAVITY_TORQUE,
                format!("{head} {along}; no torque limit"),
            ));
        } else if need > lim {
            out.push(Finding::error(
                Finding::GRAVITY_TORQUE,
                format!(
                    "{head} > actuators.max_torque = {} ({} %): the motor cannot hold the link",
                    g(lim),
                    g(100.0 * need / lim)
                ),
            ));
        } else if need > 0.8 * lim {
            out.push(Finding::warning(
                Finding::GRAVITY_TORQUE,
                format!(
                    "{head}, {} % of actuators.max_torque = {}: little margin for control",
                    g(100.0 * need / lim),
                    g(lim)
                ),
            ));
        } else if peak[i] > lim {
            out.push(Finding::warning(
                Finding::GRAVITY_TORQUE,
                format!(
                    "{head}, but {} exceeds actuators.max_torque = {} along the reference",
                    g(peak[i]),
                    g(lim)
                ),
            ));
        } else {
            out.push(Finding::info(
                Finding::GRAVITY_TORQUE,
                format!(
                    "{head} {along}, {} % of actuators.max_torque = {}",
                    g(100.0 * need / lim),
                    g(lim)
                ),
            ));
        }
    }
}

/// `α ≈ max_q ‖∂G/∂q‖₂` over the joint limits (revolute joints without
/// limits: ±π; prismatic: q₀ ± 1 m), `∂G/∂q` by central differences and
/// symmetrised (it is the Hessian of the potential energy); a grid for up
/// to four joints, pseudo-random samples beyond. Returns `α` and where.
fn gravity_gradient_bound(model: &Model, q0: &DVector<f64>) -> Result<(f64, DVector<f64>), String> {
    let n = model.dof();
    let ranges: Vec<(f64, f64)> = model
        .bodies()
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let (lo, hi) = (b.limits.lower, b.limits.upper);
            if lo.is_finite() && hi.is_finite() && hi >= lo {
                (lo, hi)
            } else {
                match b.kind {
                    JointKind::Revolute => (-PI, PI),
                    JointKind::Prismatic => (q0[i] - 1.0, q0[i] + 1.0),
                }
            }
        })
        .collect();
    let mut data = Data::new(model);
    let mut best = (0.0, q0.clone());
    let mut eval = |q: &DVector<f64>, best: &mut (f64, DVector<f64>)| -> Result<(), String> {
        let mut jac = DMatrix::zeros(n, n);
        let mut x = q.clone();
        for k in 0..n {
            let h = 1e-6 * q[k].abs().max(1.0);
            x[k] = q[k] + h;
            let gp = gravity(model, &mut data, &x)
                .map_err(|e| e.to_string())?
                .clone();
            x[k] = q[k] - h;
            let gm = gravity(model, &mut data, &x)
                .map_err(|e| e.to_string())?
                .clone();
            x[k] = q[k];
            jac.set_column(k, &((gp - gm) / (2.0 * h)));
        }
        let sym = (&jac + jac.transpose()) * 0.5;
        let norm = SymmetricEigen::new(sym)
            .eigenvalues
            .iter()
            .map(|v| v.abs())
            .fold(0.0, f64::max);
        if norm > best.0 {
            *best = (norm, q.clone());
        }
        Ok(())
    };
    if n == 0 {
        return Ok(best);
    }
    if n <= 4 {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss,
            clippy::cast_possible_wrap
        )]
        let pts = (5000f64.powf(1.0 / n as f64).floor() as usize).max(3);
        let total = pts.pow(u32::try_from(n).unwrap_or(4));
        let mut q = DVector::zeros(n);
        for idx in 0..total {
            let mut rest = idx;
            for k in 0..n {
                let c = rest % pts;
                rest /= pts;
                #[allow(clippy::cast_precision_loss)]
                let s = c as f64 / (pts - 1) as f64;
                q[k] = ranges[k].0 + s * (ranges[k].1 - ranges[k].0);
            }
            eval(&q, &mut best)?;
        }
    } else {
        let mut state: u64 = 0x005E_ED0F_A1FA;
        let mut q = DVector::zeros(n);
        for _ in 0..5000 {
            for k in 0..n {
                state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
                let mut z = state;
                z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
                z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
                z ^= z >> 31;
                #[allow(clippy::cast_precision_loss)]
                let u = (z >> 11) as f64 / (1u64 << 53) as f64;
                q[k] = ranges[k].0 + u * (ranges[k].1 - ranges[k].0);
            }
            eval(&q, &mut best)?;
        }
    }
    Ok(best)
}

/// Per elastic joint of the controller's model: the elastic mode
/// `ω_f(M_ii)` over the workspace range of `M_ii`
/// ([`link_inertia_range`](flexjoint_control::gains::link_inertia_range)),
/// the law's slow bandwidth against `ω_f/5` (Warning below
/// `ω_f/ω_s = 4.5`, a tenth of slack on the documented `≲`), the
/// boundary-layer damping ratio `ζ_f` against `[0.5, 1]` and
/// `2 ζ_f ω_f T ≤ 0.5` (Warning outside). Adaptive:
/// `ω_s = max(λ, K_d/(M_ii + N² J))`, `ζ_f = K_v/(2 J ω_f)` (the rigid form
/// has no boundary layer: only its slow loop is checked); composite:
/// `ω_s = max(√k_p, k_d/2)`, `ζ_f = K_v/(2 N J ω_f)`.
fn design_findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    enum Law {
        Adaptive {
            lambda: Vec<f64>,
            kd: Vec<f64>,
            kv: Vec<f64>,
            rigid: bool,
        },
        Composite {
            kp: Vec<f64>,
            kd: Vec<f64>,
            kv: Vec<f64>,
        },
    }
    let n = ctx.n;
    let law = if let Some(c) = built.controller_kind.downcast_ref::<AdaptiveConfig>() {
        {
            let (Ok(lambda), Ok(kd), Ok(kv)) = (
                c.lambda.expand("controller.lambda", n),
                c.kd.expand("controller.kd", n),
                c.kv.expand("controller.kv", n),
            ) else {
                return;
            };
            let rigid = c.form == flexjoint_control::AdaptiveForm::Rigid;
            Law::Adaptive {
                lambda,
                kd,
                kv,
                rigid,
            }
        }
    } else if let Some(c) = built.controller_kind.downcast_ref::<CompositeConfig>() {
        {
            let (Ok(kp), Ok(kd), Ok(kv)) = (
                c.kp.expand("controller.kp", n),
                c.kd.expand("controller.kd", n),
                c.kv.expand("controller.kv", n),
            ) else {
                return;
            };
            Law::Composite { kp, kd, kv }
        }
    } else {
        return;
    };
    let model = &built.model_robot.model;
    let (lo, hi) = match flexjoint_control::gains::link_inertia_range(model) {
        Ok(r) => r,
        Err(e) => {
            out.push(Finding::error(Finding::DESIGN, format!("M_ii range: {e}")));
            return;
        }
    };
    let t = ctx.period;
    for (i, j) in built.model_robot.joints.iter().enumerate() {
        if !j.is_elastic() {
            continue;
        }
        let name = ctx.name(i);
        // ω_f is lowest at the largest link inertia, highest at the smallest
        let (wf_lo, wf_hi) = (
            flexjoint_control::gains::elastic_frequency(j, hi[i]),
            flexjoint_control::gains::elastic_frequency(j, lo[i]),
        );
        let nn = j.gear_ratio;
        let (ws, ws_what, zeta_num, kv_i) = match &law {
            Law::Adaptive { lambda, kd, kv, .. } => {
                let kd_bw = kd[i] / (lo[i] + j.reflected_inertia());
                (
                    lambda[i].max(kd_bw),
                    format!(
                        "λ = {}, K_d/(M_ii + N²J) ≤ {} rad/s",
                        g(lambda[i]),
                        g(kd_bw)
                    ),
                    kv[i] / (2.0 * j.motor_inertia),
                    kv[i],
                )
            }
            Law::Composite { kp, kd, kv } => (
                kp[i].sqrt().max(kd[i] / 2.0),
                format!(
                    "ω_s = max(√k_p, k_d/2) = {}",
                    g(kp[i].sqrt().max(kd[i] / 2.0))
                ),
                kv[i] / (2.0 * nn * j.motor_inertia),
                kv[i],
            ),
        };
        let ratio = wf_lo / ws;
        let (zeta_lo, zeta_hi) = (zeta_num / wf_hi, zeta_num / wf_lo);
        let sampling = 2.0 * zeta_lo * wf_hi * t;
        let msg = format!(
            "{name}: ω_f = {}–{} rad/s over the workspace; slow loop {ws_what}: \
             ω_f/ω_s ≥ {}; ζ_f = {}–{}; 2 ζ_f ω_f T = {}",
            g(wf_lo),
            g(wf_hi),
            g(ratio),
            g(zeta_lo),
            g(zeta_hi),
            g(sampling)
        );
        let mut broken = Vec::new();
        if ratio < 4.5 {
            broken.push(format!(
                "the slow loop is within ω_f/{} of the elastic mode (the rule is ≲ ω_f/5): \
                 lower {}",
                g(ratio),
                match law {
                    Law::Adaptive { .. } => "controller.lambda / controller.kd",
                    Law::Composite { .. } => "controller.kp / controller.kd",
                }
            ));
        }
        // the rigid form has no boundary-layer damping: only the slow loop
        let layer = !matches!(law, Law::Adaptive { rigid: true, .. });
        let msg = if layer {
            msg
        } else {
            format!(
                "{name}: ω_f = {}–{} rad/s over the workspace; slow loop {ws_what}: \
                 ω_f/ω_s ≥ {} (rigid form: no boundary-layer terms)",
                g(wf_lo),
                g(wf_hi),
                g(ratio)
            )
        };
        if layer && (zeta_lo < 0.5 || zeta_hi > 1.0) {
            // ζ_f = K_v / (per_kv ω_f): the K_v of ζ_f = 0.7 at the middle ω_f
            let per_kv = kv_i / zeta_num;
            broken.push(format!(
                "ζ_f outside [0.5, 1]: controller.kv near {} gives ζ_f = 0.7",
                g(0.7 * per_kv * (wf_lo * wf_hi).sqrt())
            ));
        }
        if layer && sampling > 0.5 {
            broken.push(format!(
                "2 ζ_f ω_f T = {} > 0.5: the boundary layer is too fast for {} Hz",
                g(sampling),
                g(ctx.rate_hz)
            ));
        }
        out.push(if broken.is_empty() {
            Finding::info(Finding::DESIGN, msg)
        } else {
            Finding::warning(Finding::DESIGN, format!("{msg}: {}", broken.join("; ")))
        });
    }
}

fn tomei_findings(built: &Built, out: &mut Vec<Finding>) {
    let Some(PdConfig { kp, kd, mode }) = built.controller_kind.downcast_ref() else {
        return;
    };
    let n = built.model_robot.model.dof();
    let (Ok(kp), Ok(kd)) = (kp.expand("controller.kp", n), kd.expand("controller.kd", n)) else {
        return;
    };
    let pd = match PdGravity::new(
        &built.model_robot,
        DVector::from_vec(kp),
        DVector::from_vec(kd),
        *mode,
    ) {
        Ok(pd) => pd,
        Err(e) => {
            out.push(Finding::error(Finding::TOMEI, e.to_string()));
            return;
        }
    };
    let chain = pd.chain_stiffness();
    let (alpha, at) = match gravity_gradient_bound(&built.robot.model, &built.initial.q) {
        Ok(v) => v,
        Err(e) => {
            out.push(Finding::error(Finding::TOMEI, format!("∂G/∂q: {e}")));
            return;
        }
    };
    let weakest = pd
        .joints()
        .iter()
        .zip(pd.kp().iter())
        .enumerate()
        .map(|(i, (j, kp))| {
            let kpl = j.gear_ratio * j.gear_ratio * kp;
            let s = j.stiffness().map_or(kpl, |k| k * kpl / (k + kpl));
            (i, s)
        })
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
        .0;
    let msg = format!(
        "chain stiffness min_i K N² kp/(K + N² kp) = {} (joint {}) vs α = max ‖∂G/∂q‖₂ ≈ {} \
         over the joint limits (at q = {})",
        g(chain),
        built.joint_names.get(weakest).map_or("?", String::as_str),
        g(alpha),
        vec_str(at.as_slice())
    );
    if chain > alpha {
        out.push(Finding::info(
            Finding::TOMEI,
            format!(
                "{msg}: Tomei's set-point condition holds (margin {}×)",
                g(chain / alpha)
            ),
        ));
    } else {
        out.push(Finding::error(
            Finding::TOMEI,
            format!(
                "{msg}: Tomei's condition chain stiffness > α is violated, the PD with gravity \
                 compensation at q_d can have other equilibria than q_d (raise controller.kp)"
            ),
        ));
    }
}

fn encoder_findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    let link = built.sensors.link_resolution();
    let motor = built.sensors.motor_resolution();
    let kinds: Vec<JointKind> = built.robot.model.bodies().iter().map(|b| b.kind).collect();
    let res = |r: f64, kind: JointKind| -> String {
        if r == 0.0 {
            "continuous".to_owned()
        } else {
            match kind {
                JointKind::Revolute => format!("{} µrad", g(r * 1e6)),
                JointKind::Prismatic => format!("{} µm", g(r * 1e6)),
            }
        }
    };
    let mut parts = Vec::new();
    for i in 0..ctx.n {
        let nn = built.robot.joints[i].gear_ratio;
        let motor_at_link = if motor == 0.0 {
            "continuous".to_owned()
        } else {
            res(motor / nn, kinds[i])
        };
        parts.push(format!(
            "{}: link {}, motor {} = {} at the link",
            ctx.name(i),
            res(link[i], kinds[i]),
            res(motor, JointKind::Revolute),
            motor_at_link
        ));
    }
    let mut msg = format!("encoder resolution {}", parts.join("; "));
    if matches!(observer_view(&built.observer_kind), ObsView::Difference) {
        let lv: Vec<f64> = link.iter().map(|r| r / ctx.period).collect();
        msg.push_str(&format!(
            "; backward differences at {} Hz resolve velocities in steps of r/T = {} (link), {} \
             rad/s (motor)",
            g(ctx.rate_hz),
            vec_str(&lv),
            g(motor / ctx.period)
        ));
    }
    if built.sensors.config().delay_one_sample {
        msg.push_str("; readings arrive one sample late");
    }
    out.push(Finding::info(Finding::ENCODERS, msg));
}

// ---------------------------------------------------------------------------
// formatting

/// `x` with four significant digits, exponent form outside [1e-3, 1e5).
fn g(x: f64) -> String {
    fmt_sig(x, 4)
}

/// `x`, or zero when `|x| < tol` (rounding noise of structurally zero values).
fn chop(x: f64, tol: f64) -> f64 {
    if x.abs() < tol {
        0.0
    } else {
        x
    }
}

/// Six significant digits (spectral radii near one).
fn g6(x: f64) -> String {
    fmt_sig(x, 6)
}

fn fmt_sig(x: f64, sig: i32) -> String {
    if x == 0.0 {
        return "0".to_owned();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        #[allow(clippy::cast_possible_truncation)]
        let mag = a.log10().floor() as i32;
        let decimals = usize::try_from((sig - 1 - mag).max(0)).unwrap_or(0);
        let s = format!("{x:.decimals$}");
        trim_zeros(&s)
    } else {
        let decimals = usize::try_from(sig - 1).unwrap_or(0);
        let s = format!("{x:.decimals$e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
            None => s,
        }
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

fn vec_str(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
    )
}

fn z_str(z: Complex<f64>) -> String {
    if z.im == 0.0 {
        g(z.re)
    } else if z.im > 0.0 {
        format!("{}+{}i", g(z.re), g(z.im))
    } else {
        format!("{}-{}i", g(z.re), g(-z.im))
    }
}

/// Eigenvalues compactly: conjugate pairs once as `a±bi`.
fn eig_str(e: &[Complex<f64>]) -> String {
    let thr = 1e-9 * e.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let mut parts = Vec::new();
    for z in e {
        // the real Schur form gives conjugate pairs exactly
        if z.im < 0.0 && e.iter().any(|w| w.re == z.re && w.im == -z.im) {
            continue;
        }
        let c = Complex::new(chop(z.re, thr), chop(z.im, thr));
        if z.im > 0.0 && e.iter().any(|w| w.re == z.re && w.im == -z.im) {
            parts.push(format!("{}±{}i", g(c.re), g(c.im)));
        } else {
            parts.push(z_str(c));
        }
    }
    format!("[{}]", parts.join(", "))
}

fn time_str(t: f64) -> String {
    if !t.is_finite() {
        "∞".to_owned()
    } else if t < 1e-3 {
        format!("{} µs", g(t * 1e6))
    } else if t < 1.0 {
        format!("{} ms", g(t * 1e3))
    } else {
        format!("{} s", g(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_real_axis_limit() {
        let h = stable_step(Complex::new(-1.0, 0.0), 0.0, rk4_r).unwrap();
        assert!((h - 2.785).abs() < 1e-3, "{h}");
        let h = stable_step(Complex::new(0.0, 1.0), 0.0, rk4_r).unwrap();
        assert!((h - 2.0 * 2f64.sqrt()).abs() < 1e-3, "{h}");
        assert!(stable_step(Complex::new(1.0, 0.0), 0.0, rk4_r).is_none());
        let h = stable_step(Complex::new(-1.0, 0.0), 0.0, dp5_r).unwrap();
        assert!((h - 3.307).abs() < 1e-2, "{h}");
    }

    #[test]
    fn dp5_stability_polynomial_matches_the_tableau() {
        // R(z) = 1 + Σ_k z^{k+1} bᵀ A^k 1 for the 5th-order weights b
        let a: [[f64; 6]; 6] = [
            [0.0; 6],
            [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
            [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
            [
                19372.0 / 6561.0,
                -25360.0 / 2187.0,
                64448.0 / 6561.0,
                -212.0 / 729.0,
                0.0,
                0.0,
            ],
            [
                9017.0 / 3168.0,
                -355.0 / 33.0,
                46732.0 / 5247.0,
                49.0 / 176.0,
                -5103.0 / 18656.0,
                0.0,
            ],
        ];
        let b = [
            35.0 / 384.0,
            0.0,
            500.0 / 1113.0,
            125.0 / 192.0,
            -2187.0 / 6784.0,
            11.0 / 84.0,
        ];
        let am = DMatrix::from_fn(6, 6, |i, j| a[i][j]);
        let bv = DVector::from_row_slice(&b);
        let mut v = DVector::from_element(6, 1.0);
        let expect: [f64; 6] = [1.0, 0.5, 1.0 / 6.0, 1.0 / 24.0, 1.0 / 120.0, 1.0 / 600.0];
        for (k, e) in expect.iter().enumerate() {
            let c = bv.dot(&v);
            assert!((c - e).abs() < 1e-12, "z^{}: {c} vs {e}", k + 1);
            v = &am * v;
        }
    }

    #[test]
    fn zoh_of_a_double_integrator() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (phi, gamma) = zoh(&a, &b, 0.1);
        assert!((phi[(0, 1)] - 0.1).abs() < 1e-14);
        assert!((gamma[(0, 0)] - 0.005).abs() < 1e-14);
        assert!((gamma[(1, 0)] - 0.1).abs() < 1e-14);
    }

    #[test]
    fn eigenvalues_of_a_badly_scaled_matrix() {
        // companion of (s + 1)(s + 1e3)(s + 1e6) with a diagonal similarity
        let c = DMatrix::from_row_slice(
            3,
            3,
            &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1e9, -1.001001e9, -1.001001e6],
        );
        let d = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0, 1e-4, 1e5]));
        let m = d.clone() * c * d.try_inverse().unwrap();
        let e = eigenvalues(&m).unwrap();
        let re: Vec<f64> = e.iter().map(|z| z.re).collect();
        for (got, want) in re.iter().zip([-1.0, -1e3, -1e6]) {
            assert!((got - want).abs() < 1e-6 * want.abs(), "{re:?}");
        }
    }

    struct Zero(usize);

    impl Controller for Zero {
        fn dof(&self) -> usize {
            self.0
        }
        fn reset(&mut self) {}
        fn compute(&mut self, _: &ControlInput<'_>, tau: &mut DVector<f64>) {
            tau.fill(0.0);
        }
    }

    fn rcmm() -> flexjoint_model::Robot {
        flexjoint_model::Robot::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../robots/rcmm/rcmm.toml"
        ))
        .unwrap()
    }

    fn context(n: usize, initial: FlexState, open_loop: bool) -> Context {
        Context {
            n,
            names: (0..n).map(|i| format!("j{i}")).collect(),
            initial,
            reference: ReferenceSample::zeros(n),
            period: 1e-3,
            rate_hz: 1e3,
            duration: 1.0,
            open_loop,
            integrator: IntegratorConfig::default(),
            observer: crate::Registry::builtin()
                .observer(&crate::ComponentConfig::no_observer(), "test")
                .expect("the built-in registry has kind none"),
            delay: false,
            friction: vec![Stribeck::none(); n],
            motor_friction: vec![(0.0, 1.0); n],
            max_torque: DVector::from_element(n, f64::INFINITY),
        }
    }

    #[test]
    fn undamped_rcmm_modes_match_the_paper_notes() {
        // docs/paper-notes.md §6.1: at q = 0, without friction and motor
        // damping, ω² = −11.35, 0 (d3), 8.50 and the elastic modes 17.83,
        // 39.16, 259.12 rad/s
        let robot = rcmm();
        let joints: Vec<JointParams> = robot
            .joints
            .iter()
            .map(|j| JointParams {
                friction: Stribeck::none(),
                motor_damping: 0.0,
                ..*j
            })
            .collect();
        let ctx = context(3, FlexState::zeros(3), true);
        let lin = linearise(&robot.model, &joints, &mut Zero(3), &ctx).unwrap();
        let e = eigenvalues(&lin.a_with(&lin.slope_held)).unwrap();
        let mut mags: Vec<f64> = e.iter().map(|z| z.norm()).collect();
        mags.sort_by(f64::total_cmp);
        let want = [
            0.0,
            0.0,
            8.50f64.sqrt(),
            8.50f64.sqrt(),
            11.35f64.sqrt(),
            11.35f64.sqrt(),
            17.83,
            17.83,
            39.16,
            39.16,
            259.12,
            259.12,
        ];
        for (got, w) in mags.iter().zip(want) {
            assert!((got - w).abs() <= 2e-3 * w.max(1.0), "{mags:?}");
        }
        // the upright joint-1 mode is real and positive
        assert!(
            (e[0].re - 11.35f64.sqrt()).abs() < 5e-3 && e[0].im == 0.0,
            "{e:?}"
        );
    }

    #[test]
    fn rigid_bandwidth_of_a_pd_on_the_instrument() {
        // with θ = N q the d3 loop is (m3 + N²J) q̈ + (N² kd + N² B + f3) q̇ + N² kp q = 0,
        // |λ| = √(N² kp / (m3 + N² J)) for its complex pair: √(2e4 / 2.35) = 92.25 rad/s
        let robot = rcmm();
        let n = 3;
        let mut pd = PdGravity::new(
            &robot,
            DVector::from_row_slice(&[1e-5, 1e-5, 5e-3]),
            DVector::from_row_slice(&[1e-5, 1e-5, 7.5e-5]),
            flexjoint_control::PdMode::SetPoint,
        )
        .unwrap();
        let mut x0 = FlexState::zeros(n);
        x0.q[2] = 0.05;
        x0.theta[2] = 2000.0 * 0.05;
        let mut ctx = context(n, x0, false);
        ctx.reference.q[2] = 0.05;
        let bw = rigid_bandwidth(&robot.model, &robot.joints, &mut pd, &ctx).unwrap();
        assert!((bw - (2e4f64 / 2.35).sqrt()).abs() < 1e-2 * bw, "{bw}");
    }

    #[test]
    fn difference_observer_loop_of_a_rotor() {
        // J θ̈ = τ under a zero-order hold, a = kd T / J. Exact velocity:
        // θ̇_(k+1) = (1 − a) θ̇_k, stable for a < 2. Backward difference
        // Δ_k = θ_k − θ_(k−1), u_k = T θ̇_k: u_(k+1) = u_k − a Δ_k,
        // Δ_(k+1) = u_k − (a/2) Δ_k, characteristic z² − (1 − a/2) z + a/2,
        // stable (Jury) for a < 2 as well, with complex roots of modulus √(a/2).
        let (j, kd) = (1.0, 1.0);
        let coords = Coords {
            n: 1,
            slot: vec![None],
            elastic: vec![],
            ratio: vec![1.0],
        };
        let lin = Linear {
            coords,
            a_nf: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
            b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / j]),
            d_cols: DMatrix::zeros(2, 1),
            k_est: DMatrix::from_row_slice(1, 2, &[0.0, -kd]),
            k_meas: DMatrix::zeros(1, 1),
            slope_held: vec![0.0],
            slope_zero: vec![0.0],
            motor_zero: vec![],
            tau0: DVector::zeros(1),
        };
        let a = lin.a_with(&[0.0]);
        let rho = |seen, t| spectral_radius(&loop_map(&lin, &a, seen, false, t)).unwrap();
        // exact velocity: θ̇_(k+1) = (1 − kd T / J) θ̇_k, limit T = 2 J / kd
        assert!(rho(Seen::State, 1.9) < 1.0 + 1e-9 && rho(Seen::State, 2.1) > 1.0);
        let r: Vec<f64> = [0.5, 1.5, 1.9, 2.1]
            .iter()
            .map(|t| rho(Seen::Difference, *t))
            .collect();
        assert!(r[2] < 1.0 + 1e-9 && r[3] > 1.0, "{r:?}");
        assert!((r[3] - 1.05f64.sqrt()).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn formatting() {
        assert_eq!(g(1.3700), "1.37");
        assert_eq!(g(22_200.0), "22200");
        assert_eq!(g(222_000.0), "2.22e5");
        assert_eq!(g(-0.000_126), "-1.26e-4");
        assert_eq!(g(1000.0), "1000");
        assert_eq!(time_str(1.26e-4), "126 µs");
        let e = [
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
            Complex::new(-3.0, 0.0),
        ];
        assert_eq!(eig_str(&e), "[-1±2i, -3]");
    }
}

/// The configured observer's settings, by kind.
#[derive(Clone, Copy)]
enum ObsView<'a> {
    None,
    Difference,
    Ehgo(&'a EhgoConfig),
    Hgo(&'a HgoConfig),
    Luenberger(&'a LuenbergerConfig),
    Ekf(&'a EkfConfig),
}

fn observer_view(o: &ResolvedObserver) -> ObsView<'_> {
    if o.downcast_ref::<DifferenceConfig>().is_some() {
        ObsView::Difference
    } else if let Some(c) = o.downcast_ref() {
        ObsView::Ehgo(c)
    } else if let Some(c) = o.downcast_ref() {
        ObsView::Hgo(c)
    } else if let Some(c) = o.downcast_ref() {
        ObsView::Luenberger(c)
    } else if let Some(c) = o.downcast_ref() {
        ObsView::Ekf(c)
    } else {
        ObsView::None
    }
}
