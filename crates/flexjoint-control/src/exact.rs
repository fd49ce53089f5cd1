//! Exact tracking on the flexible-joint model by static feedback
//! linearisation (Spong 1987).

use flexjoint_core::{ControlInput, Controller, Error};
use flexjoint_model::{mass_matrix_and_bias, Data, Robot};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::derivatives::{
    friction_along, friction_second_derivative, TorqueCurve, DEFAULT_FD_STEP,
};
use crate::gains::{binomial_gains, check_gains};
use crate::linalg::{cholesky_in_place, cholesky_solve, mat_vec};
use flexjoint_analysis::hurwitz;

/// Where a controller evaluates the friction law of eq. (2) it compensates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionCompensation {
    /// At the estimated link velocity `q̂̇` (with its time derivatives along
    /// the estimated motion where a law needs them).
    #[default]
    State,
    /// Along the reference, `F(q̇_d)` and its time derivatives: a smooth
    /// feed-forward that does not react to velocity errors or noise.
    Reference,
    /// Not compensated (left to the feedback, or to σ̂).
    None,
}

/// Gains of [`ExactTracking`]: the error `e = q − q_d` obeys
/// `e⁽⁴⁾ + k3 e⁽³⁾ + k2 ë + k1 ė + k0 e (+ ki ∫e) = 0` per joint.
#[derive(Debug, Clone, PartialEq)]
pub struct ExactGains {
    /// Gain on `e`, 1/s⁴.
    pub k0: DVector<f64>,
    /// Gain on `ė`, 1/s³.
    pub k1: DVector<f64>,
    /// Gain on `ë`, 1/s².
    pub k2: DVector<f64>,
    /// Gain on `e⁽³⁾`, 1/s.
    pub k3: DVector<f64>,
    /// Gain on `∫e`, 1/s⁵ (integral action), or `None`.
    pub ki: Option<DVector<f64>>,
}

impl ExactGains {
    /// All four poles of every joint at `−ω_i`: `(s + ω)⁴`, i.e.
    /// `k3 = 4ω, k2 = 6ω², k1 = 4ω³, k0 = ω⁴`.
    #[must_use]
    pub fn from_omega(omega: &DVector<f64>) -> Self {
        Self::binomial(omega, 4)
    }

    /// With integral action, all five poles at `−ω_i`: `(s + ω)⁵`, i.e.
    /// `k3 = 5ω, k2 = 10ω², k1 = 10ω³, k0 = 5ω⁴, ki = ω⁵`.
    #[must_use]
    pub fn with_integral_from_omega(omega: &DVector<f64>) -> Self {
        Self::binomial(omega, 5)
    }

    /// The coefficients of `(s + ω_i)^order` per joint, `order` 4 or 5
    /// (the fifth is the integral gain).
    fn binomial(omega: &DVector<f64>, order: usize) -> Self {
        let g: Vec<Vec<f64>> = omega.iter().map(|w| binomial_gains(*w, order)).collect();
        let col = |k: usize| DVector::from_iterator(g.len(), g.iter().map(|c| c[k]));
        Self {
            k3: col(0),
            k2: col(1),
            k1: col(2),
            k0: col(3),
            ki: (order == 5).then(|| col(4)),
        }
    }

    /// Checks lengths, finiteness and that every joint's characteristic
    /// polynomial is Hurwitz (Routh).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] or [`Error::InvalidParameter`] naming
    /// the key (`controller.k0` … `controller.ki`) and joint.
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        check_gains("controller.k0", &self.k0, n, true)?;
        check_gains("controller.k1", &self.k1, n, true)?;
        check_gains("controller.k2", &self.k2, n, true)?;
        check_gains("controller.k3", &self.k3, n, true)?;
        if let Some(ki) = &self.ki {
            check_gains("controller.ki", ki, n, true)?;
        }
        for i in 0..n {
            let mut c = vec![self.k3[i], self.k2[i], self.k1[i], self.k0[i]];
            if let Some(ki) = &self.ki {
                c.push(ki[i]);
            }
            if !hurwitz(&c) {
                return Err(Error::InvalidParameter {
                    name: format!("controller gains of joint {i} (k3, k2, k1, k0[, ki])"),
                    value: c[0],
                    reason: format!(
                        "s^{} + {} is not Hurwitz (Routh test): the linearised error \
                         dynamics would be unstable",
                        c.len(),
                        c.iter()
                            .enumerate()
                            .map(|(k, x)| format!("{x} s^{}", c.len() - 1 - k))
                            .collect::<Vec<_>>()
                            .join(" + ")
                    ),
                });
            }
        }
        Ok(())
    }
}

/// Options of [`ExactTracking`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactOptions {
    /// Where friction is evaluated (see [`ExactTracking`], "Friction"):
    /// [`FrictionCompensation::Reference`] (default), `State` or `None`.
    pub friction: FrictionCompensation,
    /// Step of the directional differences, s (default
    /// [`DEFAULT_FD_STEP`], see [`TorqueCurve`]).
    pub fd_step: f64,
    /// Subtract the observer's motor-side disturbance estimate σ̂
    /// (default true; σ̂ = 0 without an extended observer).
    pub sigma_correction: bool,
    /// Hold compensation (default true): evaluate the fast-varying terms of
    /// the torque at the middle of the hold interval,
    /// `τ += (T/2)(N J q⁽³⁾ + τ̇_K/N + B θ̈*)`, see [`ExactTracking`].
    pub hold_compensation: bool,
}

impl Default for ExactOptions {
    fn default() -> Self {
        Self {
            friction: FrictionCompensation::Reference,
            fd_step: DEFAULT_FD_STEP,
            sigma_correction: true,
            hold_compensation: true,
        }
    }
}

/// Exact tracking of the link positions on the flexible-joint model by
/// static state-feedback linearisation (Spong 1987; De Luca & Book,
/// "Robots with flexible elements", Springer Handbook of Robotics).
///
/// With the spring torque `τ_K = K (θ/N − q)`, the link equation
/// `M(q) q̈ + n(q, q̇) = τ_K` (`n = C q̇ + G + F`) and the motor equation
/// `J θ̈ + B θ̇ + τ_K/N = τ`, the link position has relative degree four:
/// differentiating the link equation twice,
///
/// ```text
/// q̈    = M⁻¹ (τ_K − n)
/// q⁽³⁾ = M⁻¹ (τ̇_K − Ṁ q̈ − ṅ),                 τ̇_K = K (θ̇/N − q̇)
/// q⁽⁴⁾ = M⁻¹ (τ̈_K − 2 Ṁ q⁽³⁾ − M̈ q̈ − n̈),      τ̈_K = K (θ̈/N − q̈)
/// ```
///
/// and `θ̈` is the motor torque's: `q⁽⁴⁾ = a(x) + b(x) τ` with
/// `b = M⁻¹ K N⁻¹ J⁻¹`, invertible. The controller imposes
///
/// ```text
/// v = q_d⁽⁴⁾ − k3 (q⁽³⁾ − q_d⁽³⁾) − k2 (q̈ − q̈_d) − k1 (q̇ − q̇_d) − k0 (q − q_d) [− ki ∫(q − q_d)]
/// τ̈_K* = M v + (2 Ṁ q⁽³⁾ + M̈ q̈ + n̈)
/// θ̈*  = N (q̈ + K⁻¹ τ̈_K*)
/// τ    = J θ̈* + B θ̇ + τ_K / N [− σ̂]
/// ```
///
/// so that every joint's error obeys `e⁽⁴⁾ + k3 e⁽³⁾ + k2 ë + k1 ė + k0 e = 0`
/// whatever K is: the tracking does not degrade as the joints soften. `q̈`
/// and `q⁽³⁾` are not measured but computed from the estimate
/// `(q̂, q̂̇, θ̂, θ̂̇)` through the model. `Ṁ q̈ + ṅ` and
/// `2 Ṁ q⁽³⁾ + M̈ q̈ + n̈` (the rigid-body part) are directional finite
/// differences of the RNEA along the motion ([`TorqueCurve`] with
/// `q⁽³⁾ = 0`, then with `q⁽⁴⁾ = 0`); the friction part is analytic
/// ([`friction_along`]). Cost per step: one `mass_matrix_and_bias`, five
/// RNEA calls, one Cholesky factorisation and two solves; no allocation.
///
/// **Hold compensation** (option, default on): the torque is held over the
/// control period `T` while `τ_K/N` and `N J q̈` change at the rates
/// `τ̇_K/N` and `N J q⁽³⁾`; evaluating them at the middle of the hold,
/// `τ += (T/2)(N J q⁽³⁾ + τ̇_K/N + B θ̈*)`, removes the half-period lag that
/// otherwise acts as a disturbance `ω_e² (T/2) q⁽³⁾` in the chain (`ω_e` the
/// elastic frequency). Measured on the single link: the tracking error fell
/// by a factor 100–1000 at 1 kHz.
///
/// **Friction** ([`FrictionCompensation`]): `Reference` (default) feeds
/// `F(q̇_d)` and its time derivatives forward; the difference
/// `F(q̇) − F(q̇_d)` is left to the feedback. `State` puts `F(q̂̇)`,
/// `F'(q̂̇) q̈` and `F''(q̂̇) q̈² + F'(q̂̇) q⁽³⁾` into the linearisation: exact
/// with an exact model and state, but near velocity reversals the
/// regularised sign makes these terms huge (slope `(f1 + f2)/v_s`), and
/// with a 10 % inertia error in the model it diverged on the RCMM at
/// 1 kHz; it is for exact models only.
///
/// **Gains and robustness** (docs/controllers.md): any model error `δf` in
/// the link equation enters `q⁽⁴⁾` multiplied by `ω_L² = K/M_ii`, so the
/// feedback must dominate it: with a relative inertia error δ,
/// `6 ω² ≫ δ ω_L²`; the documented rule is `ω_i ≥ 0.25 √(K_i/M_ii,min)`
/// (for δ ≤ 10 %) and `ω_i T ≤ 0.1`. Stiff joints therefore need fast poles:
/// on the RCMM ω = (30, 30, 60) rad/s.
///
/// Requirements: every joint elastic (a rigid joint has relative degree
/// two, which static linearisation of the whole chain cannot mix in), the
/// reference four times differentiable (`ControlInput::reference` carries
/// `q_d … q_d⁽⁴⁾`), and gains whose polynomial is Hurwitz.
#[derive(Debug, Clone)]
pub struct ExactTracking {
    robot: Robot,
    data: Data,
    gains: ExactGains,
    options: ExactOptions,
    curve: TorqueCurve,
    chol: DMatrix<f64>,
    mass: DMatrix<f64>,
    tau_k: DVector<f64>,
    qdd: DVector<f64>,
    q3: DVector<f64>,
    zero: DVector<f64>,
    v: DVector<f64>,
    mv: DVector<f64>,
    integral: DVector<f64>,
    fric1: DVector<f64>,
    fric2: DVector<f64>,
}

impl ExactTracking {
    /// The controller on `robot` (the controller's view of the robot,
    /// cloned once) with `gains` and `options`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for joints or gains of the wrong length;
    /// [`Error::InvalidParameter`] for a rigid joint, invalid joint data,
    /// non-positive gains, gains whose polynomial is not Hurwitz, or a
    /// non-positive difference step.
    pub fn new(robot: &Robot, gains: ExactGains, options: ExactOptions) -> Result<Self, Error> {
        let (model, joints) = (&robot.model, &robot.joints);
        let n = model.dof();
        Error::check_len("controller joints", n, joints.len())?;
        let names: Vec<String> = model.joint_names().map(str::to_owned).collect();
        for (i, j) in joints.iter().enumerate() {
            j.validate(&names[i])?;
            if !j.is_elastic() {
                return Err(Error::InvalidParameter {
                    name: format!("joint {}: stiffness", names[i]),
                    value: f64::INFINITY,
                    reason: "the exact controller needs elastic joints (a rigid joint \
                             has relative degree two, not four)"
                        .to_owned(),
                });
            }
        }
        gains.validate(n)?;
        Error::check_positive("controller.fd_step", options.fd_step)?;
        let data = Data::new(model);
        let z = || DVector::zeros(n);
        Ok(Self {
            robot: robot.clone(),
            data,
            gains,
            options,
            curve: TorqueCurve::new(n, options.fd_step),
            chol: DMatrix::zeros(n, n),
            mass: DMatrix::zeros(n, n),
            tau_k: z(),
            qdd: z(),
            q3: z(),
            zero: z(),
            v: z(),
            mv: z(),
            integral: z(),
            fric1: z(),
            fric2: z(),
        })
    }

    /// The controller's view of the robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The controller's view of the robot, to update its model in place
    /// (the online-identified controller commits estimates through it).
    pub(crate) fn robot_mut(&mut self) -> &mut Robot {
        &mut self.robot
    }

    /// The gains.
    #[must_use]
    pub fn gains(&self) -> &ExactGains {
        &self.gains
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &ExactOptions {
        &self.options
    }

    /// The link acceleration `q̈` and jerk `q⁽³⁾` computed from the estimate
    /// at the last [`Controller::compute`].
    #[must_use]
    pub fn link_derivatives(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.qdd, &self.q3)
    }
}

impl Controller for ExactTracking {
    fn dof(&self) -> usize {
        self.robot.model.dof()
    }

    fn reset(&mut self) {
        self.integral.fill(0.0);
    }

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        let n = self.robot.model.dof();
        let est = input.estimate;
        let r = input.reference;
        let (q, qd) = (&est.q, &est.qd);

        mass_matrix_and_bias(&self.robot.model, &mut self.data, q, qd)?;
        self.mass.copy_from(self.data.mass_matrix());
        self.chol.copy_from(&self.mass);
        if !cholesky_in_place(&mut self.chol) {
            return Err(Error::Invalid(format!(
                "mass matrix not positive definite at t = {} s",
                input.t
            )));
        }
        let bias = self.data.tau();
        for (i, j) in self.robot.joints.iter().enumerate() {
            self.tau_k[i] = j.spring(q[i], est.theta[i]);
            let f = match self.options.friction {
                FrictionCompensation::State => j.friction.force(qd[i]),
                FrictionCompensation::Reference => {
                    let (f0, f1, f2) = friction_along(&j.friction, r.qd[i], r.qdd[i], r.q3[i]);
                    self.fric1[i] = f1;
                    self.fric2[i] = f2;
                    f0
                }
                FrictionCompensation::None => 0.0,
            };
            self.qdd[i] = self.tau_k[i] - bias[i] - f;
        }
        cholesky_solve(&self.chol, &mut self.qdd);

        // q⁽³⁾ = M⁻¹ (τ̇_K − (Ṁ q̈ + ṅ)), the bracket from the curve with q⁽³⁾ = 0
        self.curve.first_derivative(
            &self.robot.model,
            &mut self.data,
            q,
            qd,
            &self.qdd,
            &self.zero,
            &self.zero,
        )?;
        for (i, j) in self.robot.joints.iter().enumerate() {
            self.fric1[i] = match self.options.friction {
                FrictionCompensation::State => j.friction.derivative(qd[i]) * self.qdd[i],
                FrictionCompensation::Reference => self.fric1[i],
                FrictionCompensation::None => 0.0,
            };
            let dtau_k = j.spring(qd[i], est.thetad[i]);
            self.q3[i] = dtau_k - self.curve.first()[i] - self.fric1[i];
        }
        cholesky_solve(&self.chol, &mut self.q3);

        // 2 Ṁ q⁽³⁾ + M̈ q̈ + n̈ from the curve with q⁽⁴⁾ = 0
        self.curve.evaluate(
            &self.robot.model,
            &mut self.data,
            q,
            qd,
            &self.qdd,
            &self.q3,
            &self.zero,
        )?;
        let g = &self.gains;
        for i in 0..n {
            let e0 = q[i] - r.q[i];
            let e1 = qd[i] - r.qd[i];
            let e2 = self.qdd[i] - r.qdd[i];
            let e3 = self.q3[i] - r.q3[i];
            let mut v = r.q4[i] - g.k3[i] * e3 - g.k2[i] * e2 - g.k1[i] * e1 - g.k0[i] * e0;
            if let Some(ki) = &g.ki {
                v -= ki[i] * self.integral[i];
                self.integral[i] += input.dt * e0;
            }
            self.v[i] = v;
        }
        mat_vec(&self.mass, &self.v, &mut self.mv);
        for (i, j) in self.robot.joints.iter().enumerate() {
            self.fric2[i] = match self.options.friction {
                FrictionCompensation::State => {
                    friction_second_derivative(&j.friction, qd[i]) * self.qdd[i] * self.qdd[i]
                        + j.friction.derivative(qd[i]) * self.q3[i]
                }
                FrictionCompensation::Reference => self.fric2[i],
                FrictionCompensation::None => 0.0,
            };
            let ddtau_k = self.mv[i] + self.curve.second()[i] + self.fric2[i];
            let nn = j.gear_ratio;
            let thetadd = j.motor_angle_for(self.qdd[i], ddtau_k);
            let mut u = j.motor_inertia * thetadd
                + j.motor_damping * est.thetad[i]
                + j.motor_side_torque(self.tau_k[i]);
            if self.options.hold_compensation {
                let dtau_k = j.spring(qd[i], est.thetad[i]);
                u += 0.5
                    * input.dt
                    * (nn * j.motor_inertia * self.q3[i]
                        + j.motor_side_torque(dtau_k)
                        + j.motor_damping * thetadd);
            }
            if self.options.sigma_correction {
                u -= est.sigma[i];
            }
            tau[i] = u;
        }
        Ok(())
    }
}
