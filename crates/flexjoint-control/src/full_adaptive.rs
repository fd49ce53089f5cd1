//! The adaptive law on the full regressor: inertial parameters with
//! gravity, and Coulomb, stiction and viscous friction, projected onto
//! physically consistent values; optionally composite (tracking error and
//! prediction error of the filtered joint torque).

use flexjoint_core::{ControlInput, Controller, Error, ReferenceSample, Stribeck};
use flexjoint_model::{crba, regressor_products, BaseParameters, Data, GravityTerm, Robot};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::derivatives::{friction_along, SampledTorqueCurve};
use crate::gains::check_gains;
use crate::online::{OnlineIdentification, OnlineOptions};
use crate::physical::{self, PseudoInertia, FROBENIUS_WEIGHTS};
use crate::{AdaptiveController, AdaptiveForm, FrictionCompensation};
use flexjoint_analysis::format::g;
use flexjoint_analysis::{DesignConditions, DesignContext, Finding};

/// Gains of [`FullAdaptive`].
#[derive(Debug, Clone, PartialEq)]
pub struct FullAdaptiveGains {
    /// Λ = diag(λ): sliding-surface slope, 1/s (`r = ė + λ e`).
    pub lambda: DVector<f64>,
    /// K_d: link-side gain on `r`, N·m·s/rad (N·s/m).
    pub kd: DVector<f64>,
    /// K_v: motor-side damping of `θ̇ − N q̇ − N K⁻¹ τ̇_d`, N·m·s/rad.
    pub kv: DVector<f64>,
    /// γ: adaptation rate of the normalised inertial parameters, 1/J
    /// (`ż = −γ W⁻¹ ∂(rᵀ Y π)/∂z`, see [`FullAdaptive`]).
    pub gamma: f64,
    /// γ_f: adaptation rate of the normalised friction coefficients per
    /// joint, 1/J.
    pub gamma_friction: DVector<f64>,
}

/// Which prediction error the composite update follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PredictionError {
    /// Every row so far, with the forgetting of
    /// [`OnlineOptions::forgetting`] and the prior's term
    /// ([`OnlineIdentification::accumulated_gradient`]): the update is
    /// drawn toward the running least-squares estimate (the integral form
    /// of composite adaptation, Slotine & Li, *Applied Nonlinear Control*,
    /// 1991, §8.8) (default).
    #[default]
    Accumulated,
    /// The latest rows only ([`OnlineIdentification::prediction_gradient`]),
    /// the instantaneous form of Slotine & Li (1989).
    Instantaneous,
}

/// The composite part of [`FullAdaptive`] (Slotine & Li 1989): the
/// prediction error of the filtered joint torque drives the update too.
#[derive(Debug, Clone, PartialEq)]
pub struct CompositeAdaptation {
    /// Accumulated (default) or instantaneous prediction error.
    pub prediction: PredictionError,
    /// κ: weight of the prediction-error gradient against the tracking
    /// error's, W (the prediction error is weighted by `1/σ_i²` per joint,
    /// [`OnlineOptions::torque_std`], so `κ eᵀ W e` is a power).
    pub gain: f64,
    /// The filter, noise levels and the information accumulated for the
    /// excitation report ([`OnlineIdentification`]).
    pub online: OnlineOptions,
}

/// Options of [`FullAdaptive`].
#[derive(Debug, Clone, PartialEq)]
pub struct FullAdaptiveOptions {
    /// Flexible (default) or rigid-model form, as for
    /// [`AdaptiveController`].
    pub form: AdaptiveForm,
    /// Spring winding in the motor reference (default true; flexible form):
    /// `τ̇_d, τ̈_d` of the nominal model along the reference (on the sample
    /// grid, [`SampledTorqueCurve`]) and of the adapted friction.
    pub deflection_feedforward: bool,
    /// Cancel the motor damping with `B θ̂̇` (default true).
    pub motor_damping_compensation: bool,
    /// Where the adapted friction is evaluated: at the estimated velocity
    /// (`State`, default), along the reference (`Reference`), or not at all
    /// (`None`: friction neither compensated nor adapted).
    pub friction: FrictionCompensation,
    /// Subtract the observer's σ̂ (default false: the law adapts the
    /// link-side model errors σ̂ would otherwise absorb).
    pub sigma_correction: bool,
    /// The adapted pseudo-inertias are kept in `{J̄ ⪰ ε_b 1}` with
    /// `ε_b = min_eigenvalue · λ_min(J̄_b,0)` of each body's prior
    /// (default 0.01, in `[0, 1)`; 0 is the whole physical set, `m ≥ 0`).
    pub min_eigenvalue: f64,
    /// Composite adaptation (default none).
    pub composite: Option<CompositeAdaptation>,
}

impl Default for FullAdaptiveOptions {
    fn default() -> Self {
        Self {
            form: AdaptiveForm::Flexible,
            deflection_feedforward: true,
            motor_damping_compensation: true,
            friction: FrictionCompensation::State,
            sigma_correction: false,
            min_eigenvalue: 0.01,
            composite: None,
        }
    }
}

/// The composite part's state.
#[derive(Debug, Clone)]
struct Composite {
    gain: f64,
    prediction: PredictionError,
    ident: OnlineIdentification,
    /// Prediction-error gradient in the estimate's coordinates `(β, f)`.
    grad: DVector<f64>,
    /// Its inertial part on the standard parameters, `Pᵀ g_β`.
    grad_std: DVector<f64>,
}

/// The adaptive law of Slotine & Li (1987) on the **full** regressor of the
/// link side, inertial parameters with gravity and friction coefficients,
/// written for the elastic joint like [`AdaptiveController`] (spring
/// winding, deflection-rate damping), with a projection onto physically
/// consistent parameters and optionally the composite update of Slotine &
/// Li (1989):
///
/// ```text
/// e = q̂ − q_d,  q̇_r = q̇_d − Λ e,  q̈_r = q̈_d − Λ (q̂̇ − q̇_d),  r = q̂̇ − q̇_r
/// τ = N⁻¹ [Y(q̂, q̂̇, q̇_r, q̈_r) π̂ + Y_f(v) f̂ − K_d r]                  link side, G included in Y
///   + N J (q̈_d + K⁻¹ τ̈_d) + B θ̂̇ − K_v (θ̂̇ − N q̂̇ − N K⁻¹ τ̇_d) [− σ̂]  as AdaptiveController
/// Y_f(v) f = f_1 s(v) + f_2 e^{−f_4 |v|} s(v) + f_3 v                  per joint (eq. 2, f_4 fixed)
/// ż_b = −γ W⁻¹ ∂/∂z_b [rᵀ Y π + κ ½ eᵀ Wₑ e],   z_b ← Π_b(z_b)          per body
/// f̄̇  = −γ_f ∂/∂f̄ [rᵀ Y_f f + κ ½ eᵀ Wₑ e],      f ← max(f, 0)
/// ```
///
/// with `π` the standard parameters (10 per body, all of them: the
/// unidentifiable combinations do not change `Y π`), `z_b` the normalised
/// pseudo-inertia entries of body `b` (`J̄_b`, see the `physical` module
/// docs: Wensing et al. 2017), `W` the weights of the Frobenius norm, `f̄ =
/// D_f⁻¹ f` the friction normalised by its prior scale, `v = q̂̇` or `q̇_d`
/// ([`FullAdaptiveOptions::friction`]) and, with
/// [`FullAdaptiveOptions::composite`], `e_i = φ_iᵀ (β̂, f̂) − H[τ_s]_i` the
/// prediction error of the filtered torque `H[K(θ/N − q)]` by the filtered
/// regressor rows of [`OnlineIdentification`] (`β̂ = P π̂`), weighted by
/// `Wₑ = diag(1/σ_i²)`.
///
/// **Projection.** `Π_b` is the Frobenius projection onto
/// `{J̄_b ⪰ ε_b 1}` (clipping eigenvalues), the friction's the clip to
/// `f ≥ 0`. Both sets are convex and each projection is the nearest point
/// in the metric of the parameter part of
///
/// ```text
/// V = ½ rᵀ M r + (1/2γ) Σ_b ‖J̄_b − J̄_b*‖²_F + (1/2γ_f) ‖f̄ − f̄*‖²
/// ```
///
/// so a projection never increases `V` when the true parameters lie in the
/// set (`J_b* ⪰ ε_b`, physical friction): the projection theorem
/// (e.g. Ioannou & Sun, *Robust Adaptive Control*, 1996, §4.4). On the
/// rigid plant with the [`AdaptiveForm::Rigid`] law, exact state and
/// friction at the state (`v = q̇`), `(M + N²J) ṙ + C r = Y π̃ + Y_f f̃ − K_d r`
/// gives `V̇ = −rᵀ K_d r − κ eᵀ Wₑ e ≤ 0` (with `½ rᵀ (M + N² J) r`).
/// [`FullAdaptive::lyapunov`] evaluates `V`.
///
/// **Scheme.** Explicit Euler over the control period; the projection after
/// each step; no allocation per step (one `O(n)` regressor recursion for
/// `Y π̂` and `Yᵀ r`, one 4 × 4 eigen-decomposition per body, and with the
/// composite part the [`OnlineIdentification`] update).
#[derive(Debug, Clone)]
pub struct FullAdaptive {
    robot: Robot,
    data: Data,
    base: BaseParameters,
    gains: FullAdaptiveGains,
    options: FullAdaptiveOptions,
    names: Vec<String>,
    k_inv: DVector<f64>,
    scales: Vec<PseudoInertia>,
    epsilon: DVector<f64>,
    z: DVector<f64>,
    z0: DVector<f64>,
    pi_std: DVector<f64>,
    friction: DVector<f64>,
    friction0: DVector<f64>,
    friction_scale: DVector<f64>,
    x_hat: DVector<f64>,
    qr_d: DVector<f64>,
    qr_dd: DVector<f64>,
    r: DVector<f64>,
    y_pi: DVector<f64>,
    yt_r_std: DVector<f64>,
    columns: DVector<f64>,
    composite: Option<Composite>,
    sampled: SampledTorqueCurve,
    projections: u64,
}

impl FullAdaptive {
    /// The controller on `robot` (its view of the robot: the prior of every
    /// adapted parameter; its gravity, stiffness, gear ratios, motor
    /// inertia and damping and Stribeck exponents are taken as known).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for gains of the wrong size;
    /// [`Error::InvalidParameter`] for invalid joint data, non-positive λ,
    /// K_d, K_v or γ, a negative γ_f or κ, `min_eigenvalue` outside
    /// `[0, 1)`, invalid online options, or a rigid joint with the
    /// composite part (no spring torque to measure).
    pub fn new(
        robot: &Robot,
        gains: FullAdaptiveGains,
        options: FullAdaptiveOptions,
    ) -> Result<Self, Error> {
        let model = &robot.model;
        let n = model.dof();
        robot.check_joints("controller joints")?;
        check_gains("controller.lambda", &gains.lambda, n, true)?;
        check_gains("controller.kd", &gains.kd, n, true)?;
        check_gains("controller.kv", &gains.kv, n, true)?;
        Error::check_positive("controller.gamma", gains.gamma)?;
        check_gains("controller.gamma_friction", &gains.gamma_friction, n, false)?;
        if !(0.0..1.0).contains(&options.min_eigenvalue) {
            return Err(Error::InvalidParameter {
                name: "controller.min_eigenvalue".to_owned(),
                value: options.min_eigenvalue,
                reason: "must lie in [0, 1) (a fraction of each body's smallest \
                         pseudo-inertia eigenvalue)"
                    .to_owned(),
            });
        }
        let base = BaseParameters::compute(model)
            .map_err(|e| Error::Invalid(format!("base parameters: {e}")))?;
        let pi0 = model.inertial_parameters();
        // normalisation per body; a body without mass takes the largest
        // body's scales
        let mut fallback = PseudoInertia {
            mass: 1.0,
            length: 1.0,
        };
        let valid: Vec<PseudoInertia> = (0..n)
            .map(|b| PseudoInertia::of(&pi0.as_slice()[10 * b..10 * b + 10], fallback))
            .filter(|s| *s != fallback)
            .collect();
        if !valid.is_empty() {
            fallback = PseudoInertia {
                mass: valid.iter().map(|s| s.mass).fold(0.0, f64::max),
                length: valid.iter().map(|s| s.length).fold(0.0, f64::max),
            };
        }
        let scales: Vec<PseudoInertia> = (0..n)
            .map(|b| PseudoInertia::of(&pi0.as_slice()[10 * b..10 * b + 10], fallback))
            .collect();
        let mut z0 = DVector::zeros(10 * n);
        let mut epsilon = DVector::zeros(n);
        for b in 0..n {
            let zb = scales[b].entries(&pi0.as_slice()[10 * b..10 * b + 10]);
            epsilon[b] = options.min_eigenvalue * physical::smallest_eigenvalue(&zb).max(0.0);
            z0.as_mut_slice()[10 * b..10 * b + 10].copy_from_slice(&zb);
        }
        let mut friction0 = DVector::zeros(3 * n);
        let mut friction_scale = DVector::zeros(3 * n);
        for (i, j) in robot.joints.iter().enumerate() {
            let f = [j.friction.coulomb, j.friction.stiction, j.friction.viscous];
            let fmax = f.iter().map(|x| x.abs()).fold(0.0, f64::max);
            for k in 0..3 {
                friction0[3 * i + k] = f[k].max(0.0);
                // the prior scale, at least 1 % of the joint's largest
                // coefficient (a coefficient that is nominally zero can
                // still adapt); 1 when the joint has no friction at all
                friction_scale[3 * i + k] = if fmax > 0.0 {
                    f[k].abs().max(0.01 * fmax)
                } else {
                    1.0
                };
            }
        }
        let composite = match &options.composite {
            None => None,
            Some(c) => {
                if !(c.gain.is_finite() && c.gain >= 0.0) {
                    return Err(Error::InvalidParameter {
                        name: "controller.composite_gain".to_owned(),
                        value: c.gain,
                        reason: "must be finite and non-negative".to_owned(),
                    });
                }
                let ident = OnlineIdentification::new(robot, c.online.clone())?;
                let len = ident.estimate().len();
                Some(Composite {
                    gain: c.gain,
                    prediction: c.prediction,
                    ident,
                    grad: DVector::zeros(len),
                    grad_std: DVector::zeros(10 * n),
                })
            }
        };
        let mut names = base.names().to_vec();
        for j in model.joint_names() {
            for k in ["coulomb", "stiction", "viscous"] {
                names.push(format!("{j}.{k}"));
            }
        }
        let k_inv = DVector::from_iterator(
            n,
            robot
                .joints
                .iter()
                .map(|j| j.stiffness().map_or(0.0, |k| 1.0 / k)),
        );
        let nb = base.len();
        let mut c = Self {
            data: Data::new(model),
            robot: robot.clone(),
            base,
            gains,
            options,
            names,
            k_inv,
            scales,
            epsilon,
            z: z0.clone(),
            z0,
            pi_std: pi0,
            friction: friction0.clone(),
            friction0,
            friction_scale,
            x_hat: DVector::zeros(nb + 3 * n),
            qr_d: DVector::zeros(n),
            qr_dd: DVector::zeros(n),
            r: DVector::zeros(n),
            y_pi: DVector::zeros(n),
            yt_r_std: DVector::zeros(10 * n),
            columns: DVector::zeros(3 * n),
            composite,
            sampled: SampledTorqueCurve::new(n),
            projections: 0,
        };
        c.reset();
        Ok(c)
    }

    /// The estimate `(β̂, f̂)`: the base parameters `β̂ = P π̂` of the
    /// adapted standard parameters (with gravity), then per joint Coulomb,
    /// stiction and viscous friction (names in [`FullAdaptive::names`]; the
    /// layout of [`OnlineIdentification::estimate`]).
    #[must_use]
    pub fn parameters(&self) -> &DVector<f64> {
        &self.x_hat
    }

    /// Names of [`FullAdaptive::parameters`].
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The adapted standard parameters π̂ (10 per body, physically
    /// consistent: every pseudo-inertia `⪰ ε_b`).
    #[must_use]
    pub fn standard_parameters(&self) -> &DVector<f64> {
        &self.pi_std
    }

    /// The coordinates `(β, f)` of another robot with the same structure
    /// (e.g. the plant's), to compare with [`FullAdaptive::parameters`].
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a robot of another size.
    pub fn coordinates_of(&self, robot: &Robot) -> Result<DVector<f64>, Error> {
        let n = self.robot.model.dof();
        Error::check_len("robot joints", n, robot.joints.len())?;
        Error::check_len("robot model joints", n, robot.model.dof())?;
        let beta = self
            .base
            .from_standard(&robot.model.inertial_parameters())
            .map_err(|e| Error::Invalid(e.to_string()))?;
        let nb = beta.len();
        let mut x = DVector::zeros(nb + 3 * n);
        x.rows_mut(0, nb).copy_from(&beta);
        for (i, j) in robot.joints.iter().enumerate() {
            x[nb + 3 * i] = j.friction.coulomb;
            x[nb + 3 * i + 1] = j.friction.stiction;
            x[nb + 3 * i + 2] = j.friction.viscous;
        }
        Ok(x)
    }

    /// How many steps the projection was active on (a body's
    /// pseudo-inertia or a friction coefficient clipped).
    #[must_use]
    pub fn projections(&self) -> u64 {
        self.projections
    }

    /// The gains.
    #[must_use]
    pub fn gains(&self) -> &FullAdaptiveGains {
        &self.gains
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &FullAdaptiveOptions {
        &self.options
    }

    /// The online identification of the composite part, if any.
    #[must_use]
    pub fn identification(&self) -> Option<&OnlineIdentification> {
        self.composite.as_ref().map(|c| &c.ident)
    }

    /// Sets the adapted standard parameters (projected onto the physical
    /// set) and friction coefficients (clipped at 0), e.g. to start from
    /// wrong parameters in a test.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths.
    pub fn set_parameters(
        &mut self,
        pi: &DVector<f64>,
        friction: &DVector<f64>,
    ) -> Result<(), Error> {
        let n = self.robot.model.dof();
        Error::check_len("standard parameters", 10 * n, pi.len())?;
        Error::check_len("friction coefficients", 3 * n, friction.len())?;
        for b in 0..n {
            let zb = self.scales[b].entries(&pi.as_slice()[10 * b..10 * b + 10]);
            self.z.as_mut_slice()[10 * b..10 * b + 10].copy_from_slice(&zb);
            physical::project(
                &mut self.z.as_mut_slice()[10 * b..10 * b + 10],
                self.epsilon[b],
            );
            self.scales[b].parameters(
                &self.z.as_slice()[10 * b..10 * b + 10],
                &mut self.pi_std.as_mut_slice()[10 * b..10 * b + 10],
            );
        }
        for k in 0..3 * n {
            self.friction[k] = friction[k].max(0.0);
        }
        self.update_estimate();
        Ok(())
    }

    /// The Lyapunov function of the law,
    /// `V = ½ rᵀ M(q) r + (1/2γ) Σ_b ‖J̄_b − J̄_b*‖²_F + (1/2γ_f) ‖f̄ − f̄*‖²`
    /// (rigid form: `½ rᵀ (M + N² J) r`), for the state `(q, q̇)`, the
    /// reference sample and the true robot `truth` (same structure; its
    /// friction is used only when friction is adapted). Allocates.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrongly sized arguments.
    pub fn lyapunov(
        &self,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        reference: &ReferenceSample,
        truth: &Robot,
    ) -> Result<f64, Error> {
        let n = self.robot.model.dof();
        Error::check_len("q", n, q.len())?;
        Error::check_len("q_dot", n, qd.len())?;
        Error::check_len("true robot joints", n, truth.model.dof())?;
        let r = DVector::from_fn(n, |i, _| {
            qd[i] - reference.qd[i] + self.gains.lambda[i] * (q[i] - reference.q[i])
        });
        let mut data = Data::new(&truth.model);
        let m = crba(&truth.model, &mut data, q).map_err(|e| Error::Invalid(e.to_string()))?;
        let mut v = 0.5 * r.dot(&(m * &r));
        if self.options.form == AdaptiveForm::Rigid {
            for (i, j) in self.robot.joints.iter().enumerate() {
                v += 0.5 * j.reflected_inertia() * r[i] * r[i];
            }
        }
        let pi = truth.model.inertial_parameters();
        for b in 0..n {
            let zt = self.scales[b].entries(&pi.as_slice()[10 * b..10 * b + 10]);
            let zb = &self.z.as_slice()[10 * b..10 * b + 10];
            let d: f64 = (0..10)
                .map(|k| FROBENIUS_WEIGHTS[k] * (zb[k] - zt[k]).powi(2))
                .sum();
            v += d / (2.0 * self.gains.gamma);
        }
        if self.options.friction != FrictionCompensation::None {
            for (i, j) in truth.joints.iter().enumerate() {
                if self.gains.gamma_friction[i] <= 0.0 {
                    continue;
                }
                let f = [j.friction.coulomb, j.friction.stiction, j.friction.viscous];
                for (k, fk) in f.iter().enumerate() {
                    let d = (self.friction[3 * i + k] - fk) / self.friction_scale[3 * i + k];
                    v += d * d / (2.0 * self.gains.gamma_friction[i]);
                }
            }
        }
        Ok(v)
    }

    /// The adaptation "stiffness" `φ_iᵀ Γ φ_i` of each joint at the state
    /// `(q, v)`: `φ_i` the regressor row of joint `i`, `Y_i(q, v, v, 0)`
    /// (gravity, Coriolis and centrifugal columns) in the normalised
    /// coordinates of the law, and its friction columns at `v`; with
    /// `sliding`, the sign columns take `|s| = 1` (the joint slides in
    /// either direction), so that a state at rest still shows the Coulomb
    /// and stiction terms. Allocates; for design checks.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrongly sized `q`, `v`.
    pub fn adaptation_stiffness(
        &self,
        q: &DVector<f64>,
        v: &DVector<f64>,
        sliding: bool,
    ) -> Result<DVector<f64>, Error> {
        let model = &self.robot.model;
        let n = model.dof();
        Error::check_len("q", n, q.len())?;
        Error::check_len("v", n, v.len())?;
        let mut data = Data::new(model);
        let y = flexjoint_model::regressor(model, &mut data, q, v, v, &DVector::zeros(n))
            .map_err(|e| Error::Invalid(e.to_string()))?;
        let mut out = DVector::zeros(n);
        for i in 0..n {
            let mut s = 0.0;
            for b in 0..n {
                let row: Vec<f64> = (0..10).map(|k| y[(i, 10 * b + k)]).collect();
                let gz = self.scales[b].gradient(&row);
                s += self.gains.gamma
                    * (0..10)
                        .map(|k| gz[k] * gz[k] / FROBENIUS_WEIGHTS[k])
                        .sum::<f64>();
            }
            if self.options.friction != FrictionCompensation::None {
                let f = &self.robot.joints[i].friction;
                let sign = if sliding { 1.0 } else { f.smooth_sign(v[i]) };
                let cols = [sign, (-f.stribeck * v[i].abs()).exp() * sign, v[i]];
                for (k, c) in cols.iter().enumerate() {
                    let sc = self.friction_scale[3 * i + k];
                    s += self.gains.gamma_friction[i] * sc * sc * c * c;
                }
            }
            out[i] = s;
        }
        Ok(out)
    }

    /// The damping ratio of each joint's frozen-regressor adaptation loop,
    /// `ζ_a,i = K_d,i / (2 √(m_i φ_iᵀ Γ φ_i))` with
    /// `m_i = M_ii(q) + N_i² J_i` and `φ_iᵀ Γ φ_i` from
    /// [`FullAdaptive::adaptation_stiffness`]: linearising
    /// `m ṙ = −K_d r + φᵀ x̃`, `x̃̇ = −Γ φ r` with the regressor held gives
    /// `m r̈ + K_d ṙ + φᵀΓφ r = 0` (docs/controllers.md, "Adaptation
    /// rates"). `∞` for a joint without adapted terms. Allocates.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrongly sized `q`, `v`.
    pub fn adaptation_damping(
        &self,
        q: &DVector<f64>,
        v: &DVector<f64>,
        sliding: bool,
    ) -> Result<DVector<f64>, Error> {
        let stiffness = self.adaptation_stiffness(q, v, sliding)?;
        let model = &self.robot.model;
        let mut data = Data::new(model);
        let m = crba(model, &mut data, q).map_err(|e| Error::Invalid(e.to_string()))?;
        Ok(DVector::from_fn(model.dof(), |i, _| {
            let mi = m[(i, i)] + self.robot.joints[i].reflected_inertia();
            if stiffness[i] > 0.0 {
                self.gains.kd[i] / (2.0 * (mi * stiffness[i]).sqrt())
            } else {
                f64::INFINITY
            }
        }))
    }

    /// The smallest damping ratio of each joint's adaptation loop over
    /// seeded configurations of the workspace at rest, sliding
    /// ([`FullAdaptive::adaptation_damping`]; the middle of the limits and
    /// 15 uniform draws within them, ±π for a joint without limits): the
    /// quantity of the documented rule `ζ_a ≥ 1/√2`
    /// ([`FullAdaptive::adaptation_conditions`]). Allocates.
    ///
    /// # Errors
    /// [`Error::Invalid`] if the regressor fails (not expected).
    pub fn workspace_adaptation_damping(&self) -> Result<DVector<f64>, Error> {
        let model = &self.robot.model;
        let n = model.dof();
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut zeta = DVector::from_element(n, f64::INFINITY);
        for sample in 0..16 {
            let q = DVector::from_fn(n, |i, _| {
                let lim = &model.bodies()[i].limits;
                let (lo, hi) = if lim.lower.is_finite() && lim.upper.is_finite() {
                    (lim.lower, lim.upper)
                } else {
                    (-std::f64::consts::PI, std::f64::consts::PI)
                };
                if sample == 0 {
                    return 0.5 * (lo + hi);
                }
                seed = seed
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                #[allow(clippy::cast_precision_loss)]
                let u = (seed >> 11) as f64 / (1u64 << 53) as f64;
                lo + u * (hi - lo)
            });
            let z = self.adaptation_damping(&q, &DVector::zeros(n), true)?;
            for i in 0..n {
                zeta[i] = zeta[i].min(z[i]);
            }
        }
        Ok(zeta)
    }

    /// The documented design condition on the adaptation rates,
    /// `ζ_a ≥ 1/√2` per joint for [`FullAdaptive::workspace_adaptation_damping`].
    /// One [`Finding::DESIGN`] per joint; a warning naming `gamma` and
    /// `gamma_friction` when it fails, with the factor on the rates that
    /// meets it. The viscous column adds `γ_f s_3² v²` at speed `v`, which
    /// this quasi-static check leaves out (docs/controllers.md).
    #[must_use]
    pub fn adaptation_conditions(&self, ctx: &DesignContext<'_>) -> Vec<Finding> {
        let n = self.robot.model.dof();
        let zeta = match self.workspace_adaptation_damping() {
            Ok(z) => z,
            Err(e) => {
                return vec![Finding::error(
                    Finding::DESIGN,
                    format!("adaptation damping: {e}"),
                )]
            }
        };
        let target = std::f64::consts::FRAC_1_SQRT_2;
        (0..n)
            .map(|i| {
                let name = ctx.name(i);
                let z = zeta[i];
                if z >= target {
                    Finding::info(
                        Finding::DESIGN,
                        format!(
                            "{name}: adaptation loop ζ_a ≥ {} at rest, sliding (rule ≥ 0.707)",
                            g(z)
                        ),
                    )
                } else {
                    // φᵀΓφ scales with the rates: ζ ∝ 1/√rate
                    let factor = (z / target) * (z / target);
                    Finding::warning(
                        Finding::DESIGN,
                        format!(
                            "{name}: adaptation loop ζ_a = {} < 0.707 at rest, sliding: the \
                             adaptation rates are too fast for K_d = {}; lower {} and {} (both \
                             × {} meet the rule)",
                            g(z),
                            g(self.gains.kd[i]),
                            ctx.key("gamma"),
                            ctx.key("gamma_friction"),
                            g(factor)
                        ),
                    )
                }
            })
            .collect()
    }

    /// `x̂ = (P π̂, f̂)`.
    fn update_estimate(&mut self) {
        let nb = self.base.len();
        self.x_hat
            .rows_mut(0, nb)
            .gemv(1.0, self.base.projection(), &self.pi_std, 0.0);
        self.x_hat
            .rows_mut(nb, self.friction.len())
            .copy_from(&self.friction);
    }

    /// Joint `i`'s friction law with the adapted coefficients.
    fn adapted_friction(&self, i: usize) -> Stribeck {
        let mut f = self.robot.joints[i].friction;
        f.coulomb = self.friction[3 * i];
        f.stiction = self.friction[3 * i + 1];
        f.viscous = self.friction[3 * i + 2];
        f
    }
}

impl Controller for FullAdaptive {
    fn dof(&self) -> usize {
        self.robot.model.dof()
    }

    fn adapted_parameters(&self) -> Option<&DVector<f64>> {
        Some(&self.x_hat)
    }

    fn adaptation_information(&self) -> Option<nalgebra::DMatrix<f64>> {
        self.composite.as_ref().map(|c| c.ident.information_si())
    }

    fn reset(&mut self) {
        let n = self.robot.model.dof();
        self.z.copy_from(&self.z0);
        for b in 0..n {
            physical::project(
                &mut self.z.as_mut_slice()[10 * b..10 * b + 10],
                self.epsilon[b],
            );
            self.scales[b].parameters(
                &self.z.as_slice()[10 * b..10 * b + 10],
                &mut self.pi_std.as_mut_slice()[10 * b..10 * b + 10],
            );
        }
        self.friction.copy_from(&self.friction0);
        self.sampled.reset();
        if let Some(c) = &mut self.composite {
            c.ident.reset();
        }
        self.projections = 0;
        self.update_estimate();
    }

    #[allow(clippy::too_many_lines)] // one law, written out in order
    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        let n = self.robot.model.dof();
        let est = input.estimate;
        let rf = input.reference;
        let (q, qd) = (&est.q, &est.qd);
        Error::check_len("estimate", n, q.len())?;
        Error::check_len("torque", n, tau.len())?;
        let friction_at = self.options.friction;
        if let Some(c) = &mut self.composite {
            let v = (friction_at == FrictionCompensation::Reference).then_some(&rf.qd);
            c.ident.update(input.measurement, v, input.dt)?;
        }
        for i in 0..n {
            let e = q[i] - rf.q[i];
            let ed = qd[i] - rf.qd[i];
            let l = self.gains.lambda[i];
            self.qr_d[i] = rf.qd[i] - l * e;
            self.qr_dd[i] = rf.qdd[i] - l * ed;
            self.r[i] = ed + l * e;
        }
        // Y π̂ (gravity included) and Yᵀ r over all standard columns
        let y_pi = regressor_products(
            &self.robot.model,
            &mut self.data,
            q,
            qd,
            &self.qr_d,
            &self.qr_dd,
            &self.pi_std,
            &self.r,
            &mut self.yt_r_std,
            GravityTerm::InRegressor,
        )?;
        self.y_pi.copy_from(y_pi);
        let flexible = self.options.form == AdaptiveForm::Flexible;
        let wind = flexible && self.options.deflection_feedforward;
        if wind {
            self.sampled.evaluate(
                &self.robot.model,
                &mut self.data,
                input.t,
                input.dt,
                &rf.q,
                &rf.qd,
                &rf.qdd,
                &rf.q3,
                &rf.q4,
            )?;
        }
        let adapt_friction = friction_at != FrictionCompensation::None;
        for i in 0..n {
            let f = self.adapted_friction(i);
            // the friction columns at the velocity the law compensates at
            let v = match friction_at {
                FrictionCompensation::Reference => rf.qd[i],
                _ => qd[i],
            };
            let s = f.smooth_sign(v);
            self.columns[3 * i] = s;
            self.columns[3 * i + 1] = (-f.stribeck * v.abs()).exp() * s;
            self.columns[3 * i + 2] = v;
            let link_friction = if adapt_friction {
                f.coulomb * self.columns[3 * i]
                    + f.stiction * self.columns[3 * i + 1]
                    + f.viscous * self.columns[3 * i + 2]
            } else {
                0.0
            };
            let (dtau_d, ddtau_d) = if wind {
                let along = if adapt_friction {
                    friction_along(&f, rf.qd[i], rf.qdd[i], rf.q3[i])
                } else {
                    (0.0, 0.0, 0.0)
                };
                (
                    self.sampled.first()[i] + along.1,
                    self.sampled.second()[i] + along.2,
                )
            } else {
                (0.0, 0.0)
            };
            let j = &self.robot.joints[i];
            let nn = j.gear_ratio;
            let link = self.y_pi[i] + link_friction - self.gains.kd[i] * self.r[i];
            let acc = if flexible { rf.qdd[i] } else { self.qr_dd[i] };
            let mut u = j.motor_side_torque(link)
                + nn * j.motor_inertia * (acc + self.k_inv[i] * ddtau_d)
                - self.gains.kv[i] * (est.thetad[i] - nn * qd[i] - nn * self.k_inv[i] * dtau_d);
            if self.options.motor_damping_compensation {
                u += j.motor_damping * est.thetad[i];
            }
            if self.options.sigma_correction {
                u -= est.sigma[i];
            }
            tau[i] = u;
        }

        // the prediction-error gradient at the current estimate
        let nb = self.base.len();
        let mut kappa = 0.0;
        if let Some(c) = &mut self.composite {
            let ready = match c.prediction {
                PredictionError::Instantaneous => {
                    c.ident.prediction_gradient(&self.x_hat, &mut c.grad)?
                }
                PredictionError::Accumulated => {
                    c.ident.accumulated_gradient(&self.x_hat, &mut c.grad)?;
                    c.ident.samples() > 0
                }
            };
            if ready {
                c.grad_std
                    .gemv_tr(1.0, self.base.projection(), &c.grad.rows(0, nb), 0.0);
                kappa = c.gain;
            }
        }
        let mut projected = false;
        let (dt, gamma) = (input.dt, self.gains.gamma);
        for b in 0..n {
            let range = 10 * b..10 * b + 10;
            let mut g = [0.0; 10];
            g.copy_from_slice(&self.yt_r_std.as_slice()[range.clone()]);
            if kappa > 0.0 {
                if let Some(c) = &self.composite {
                    for (k, gk) in g.iter_mut().enumerate() {
                        *gk += kappa * c.grad_std[10 * b + k];
                    }
                }
            }
            let gz = self.scales[b].gradient(&g);
            let zb = &mut self.z.as_mut_slice()[range.clone()];
            for k in 0..10 {
                zb[k] -= dt * gamma * gz[k] / FROBENIUS_WEIGHTS[k];
            }
            projected |= physical::project(zb, self.epsilon[b]);
            self.scales[b].parameters(zb, &mut self.pi_std.as_mut_slice()[range]);
        }
        if adapt_friction {
            for i in 0..n {
                let gf = self.gains.gamma_friction[i];
                for k in 0..3 {
                    let c = 3 * i + k;
                    let mut g = self.columns[c] * self.r[i];
                    if kappa > 0.0 {
                        if let Some(comp) = &self.composite {
                            g += kappa * comp.grad[nb + c];
                        }
                    }
                    let s = self.friction_scale[c];
                    let f = self.friction[c] - dt * gf * s * s * g;
                    if f < 0.0 {
                        projected = true;
                    }
                    self.friction[c] = f.max(0.0);
                }
            }
        }
        if projected {
            self.projections += 1;
        }
        self.update_estimate();
        Ok(())
    }
}

impl DesignConditions for FullAdaptive {
    /// The time-scale conditions of [`AdaptiveController::design_conditions_of`]
    /// (same gains and form) and the adaptation-rate conditions
    /// ([`FullAdaptive::adaptation_conditions`]).
    fn design_conditions(&self, ctx: &DesignContext<'_>) -> Vec<Finding> {
        let mut out = AdaptiveController::design_conditions_of(
            &self.robot,
            self.gains.lambda.as_slice(),
            self.gains.kd.as_slice(),
            self.gains.kv.as_slice(),
            self.options.form,
            ctx,
        );
        out.extend(self.adaptation_conditions(ctx));
        out
    }
}
