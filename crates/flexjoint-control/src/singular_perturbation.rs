//! Composite control of flexible-joint robots by singular perturbation
//! (Spong, Khorasani & Kokotovic 1987).

use flexjoint_core::{ControlInput, Controller, Error};
use flexjoint_model::{mass_matrix_and_bias, Data, Robot};
use nalgebra::DVector;

use crate::derivatives::{friction_along, TorqueCurve, DEFAULT_FD_STEP};
use crate::gains::{check_gains, elastic_frequency, time_scale_conditions, SlowLoop};
use crate::linalg::mat_vec;
use crate::FrictionCompensation;
use flexjoint_analysis::format::g;
use flexjoint_analysis::{DesignConditions, DesignContext, Finding};

/// Gains of [`SingularPerturbation`].
#[derive(Debug, Clone, PartialEq)]
pub struct CompositeGains {
    /// Slow-loop position gain `k_p` per joint, 1/s².
    pub kp: DVector<f64>,
    /// Slow-loop velocity gain `k_d` per joint, 1/s.
    pub kd: DVector<f64>,
    /// Fast damping `K_v` per joint: motor torque per unit of link-side
    /// deflection rate `θ̇/N − q̇`, N·m·s/rad (the link sees `N K_v`).
    pub kv: DVector<f64>,
}

impl CompositeGains {
    /// Checks lengths and positivity.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] or [`Error::InvalidParameter`] naming
    /// `controller.kp`, `controller.kd` or `controller.kv` and the joint.
    pub fn validate(&self, n: usize) -> Result<(), Error> {
        check_gains("controller.kp", &self.kp, n, true)?;
        check_gains("controller.kd", &self.kd, n, true)?;
        check_gains("controller.kv", &self.kv, n, true)
    }
}

/// Options of [`SingularPerturbation`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompositeOptions {
    /// First-order integral-manifold correction (default true): wind the
    /// springs along the slow manifold (motor inertia term
    /// `N J K⁻¹ z̈₀`) and damp the deflection rate relative to the
    /// manifold's, `θ̇/N − q̇ − K⁻¹ ż₀`.
    pub manifold_correction: bool,
    /// Step of the directional differences for `ż₀, z̈₀`, s.
    pub fd_step: f64,
    /// Where friction is evaluated (default
    /// [`FrictionCompensation::Reference`]): the slow model is rigid, and the
    /// regularised Coulomb friction near zero velocity (slope
    /// `(f1 + f2)/v_s`) is faster than the elastic mode, so cancelling it at
    /// the state asks the spring for what it cannot deliver in time.
    pub friction: FrictionCompensation,
    /// Subtract the observer's motor-side disturbance estimate σ̂
    /// (default true).
    pub sigma_correction: bool,
}

impl Default for CompositeOptions {
    fn default() -> Self {
        Self {
            manifold_correction: true,
            fd_step: DEFAULT_FD_STEP,
            friction: FrictionCompensation::Reference,
            sigma_correction: true,
        }
    }
}

/// Composite control `τ = τ_s + τ_f` of a flexible-joint robot
/// (M. W. Spong, K. Khorasani, P. V. Kokotovic, "An integral manifold
/// approach to the feedback control of flexible joint robots", IEEE J.
/// Robotics and Automation 3(4), 1987; Spong 1987).
///
/// Write the spring torque `z = K (θ/N − q)`, so that the link equation is
/// `M q̈ + n(q, q̇) = z` (`n = C q̇ + G + F`) and the motor equation times
/// `N` is `N² J (q̈ + K⁻¹ z̈) + N² B θ̇/N + z = N τ`. With `K = k/ε²`, as
/// `ε → 0` the deflection vanishes and the robot becomes rigid with the
/// motor inertia added: `(M + N² J) q̈ + n + N B θ̇ = N τ_s`.
///
/// **Slow control**: computed torque on that rigid model,
///
/// ```text
/// a_s = q̈_d − k_d (q̇ − q̇_d) − k_p (q − q_d)
/// τ_s = N⁻¹ [(M̂(q) + N² J) a_s + n̂(q, q̇)] + B θ̇
/// ```
///
/// **Fast control**: damping of the deflection rate on the motor,
/// `τ_f = −K_v (θ̇/N − q̇ − K⁻¹ ż₀)`, which makes the boundary layer
/// `N² J ẅ + N K_v ẇ + K (1 + N² J M⁻¹) w = 0` of the deflection error `w`
/// asymptotically stable.
///
/// **First-order integral-manifold correction** (option): on the slow
/// manifold the spring torque is `z₀ = M̂ a_s + n̂` (what the links need), so
/// the motor must run ahead of the link by `K⁻¹ z₀` and the correction
/// adds the motor inertia torque of that winding, `N J K⁻¹ z̈₀`, and the
/// `K⁻¹ ż₀` in `τ_f` (without it the fast damping fights the winding rate).
/// `ż₀, z̈₀` are evaluated along the slow closed-loop motion
/// (`q̈ = a_s`, `q⁽³⁾ = q_d⁽³⁾ − k_d (a_s − q̈_d) − k_p ė`,
/// `q⁽⁴⁾ = q_d⁽⁴⁾ − k_d (q⁽³⁾ − q_d⁽³⁾) − k_p (a_s − q̈_d)`) by
/// [`TorqueCurve`]. This is the `O(ε²)` term of the manifold expansion;
/// without it the tracking error is `O(ε²) = O(1/K)`, with it `O(1/K²)`.
///
/// **Time-scale condition** (docs/controllers.md): the slow closed loop
/// (roots of `s² + k_d s + k_p`) must be well below the elastic
/// frequency of every joint, `ω_f,i = √(K_i (1/(N_i² J_i) + 1/M_ii))`
/// ([`elastic_frequency`]): `max(√k_p,i, k_d,i/2) ≲ ω_f,i / 5`; the fast
/// damping ratio `ζ_f,i = K_v,i / (2 N_i J_i ω_f,i)` in `[0.5, 1]` (an
/// overdamped boundary layer has a slow pole near `ω_f/(2ζ_f)`); sampled at
/// the period T, `2 ζ_f ω_f T ≤ 0.5`.
/// [`SingularPerturbation::time_scales`] reports both.
#[derive(Debug, Clone)]
pub struct SingularPerturbation {
    robot: Robot,
    data: Data,
    gains: CompositeGains,
    options: CompositeOptions,
    k_inv: DVector<f64>,
    curve: TorqueCurve,
    a_s: DVector<f64>,
    a_s3: DVector<f64>,
    a_s4: DVector<f64>,
    ma: DVector<f64>,
    bias: DVector<f64>,
}

impl SingularPerturbation {
    /// The composite controller on `robot` (the controller's view of the
    /// robot, cloned once). Rigid joints are allowed (their deflection terms
    /// vanish: `K⁻¹ = 0`).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for joints or gains of the wrong length,
    /// [`Error::InvalidParameter`] for invalid joint data, a gain that is
    /// not positive or a non-positive difference step.
    pub fn new(
        robot: &Robot,
        gains: CompositeGains,
        options: CompositeOptions,
    ) -> Result<Self, Error> {
        let (model, joints) = (&robot.model, &robot.joints);
        let n = model.dof();
        robot.check_joints("controller joints")?;
        gains.validate(n)?;
        Error::check_positive("controller.fd_step", options.fd_step)?;
        let k_inv = DVector::from_iterator(
            n,
            joints
                .iter()
                .map(|j| j.stiffness().map_or(0.0, |k| 1.0 / k)),
        );
        let z = || DVector::zeros(n);
        Ok(Self {
            robot: robot.clone(),
            data: Data::new(model),
            gains,
            options,
            k_inv,
            curve: TorqueCurve::new(n, options.fd_step),
            a_s: z(),
            a_s3: z(),
            a_s4: z(),
            ma: z(),
            bias: z(),
        })
    }

    /// The controller's view of the robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The gains.
    #[must_use]
    pub fn gains(&self) -> &CompositeGains {
        &self.gains
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &CompositeOptions {
        &self.options
    }

    /// The time-scale figures of the condition above at the configuration
    /// `q`, per joint: `(ω_s, ω_f, ζ_f)` with the slow bandwidth
    /// `ω_s = max(√k_p, k_d/2)` (rad/s), the elastic frequency `ω_f` with
    /// `M_ii(q)` (rad/s, infinite for a rigid joint) and the fast damping
    /// ratio `ζ_f`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrongly sized `q`.
    pub fn time_scales(&mut self, q: &DVector<f64>) -> Result<Vec<(f64, f64, f64)>, Error> {
        let n = self.robot.model.dof();
        Error::check_len("q", n, q.len())?;
        let m = flexjoint_model::crba(&self.robot.model, &mut self.data, q)
            .map_err(|e| Error::Invalid(e.to_string()))?
            .clone();
        Ok((0..n)
            .map(|i| {
                let j = &self.robot.joints[i];
                let ws = self.gains.kp[i].sqrt().max(self.gains.kd[i] / 2.0);
                let wf = elastic_frequency(j, m[(i, i)]);
                let zeta = self.gains.kv[i] / (2.0 * j.gear_ratio * j.motor_inertia * wf);
                (ws, wf, zeta)
            })
            .collect())
    }
}

impl Controller for SingularPerturbation {
    fn dof(&self) -> usize {
        self.robot.model.dof()
    }

    fn reset(&mut self) {}

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        let n = self.robot.model.dof();
        let est = input.estimate;
        let r = input.reference;
        let (q, qd) = (&est.q, &est.qd);
        let g = &self.gains;
        for i in 0..n {
            let e = q[i] - r.q[i];
            let ed = qd[i] - r.qd[i];
            self.a_s[i] = r.qdd[i] - g.kd[i] * ed - g.kp[i] * e;
            self.a_s3[i] = r.q3[i] - g.kd[i] * (self.a_s[i] - r.qdd[i]) - g.kp[i] * ed;
            self.a_s4[i] =
                r.q4[i] - g.kd[i] * (self.a_s3[i] - r.q3[i]) - g.kp[i] * (self.a_s[i] - r.qdd[i]);
        }
        mass_matrix_and_bias(&self.robot.model, &mut self.data, q, qd)?;
        self.bias.copy_from(self.data.tau());
        mat_vec(self.data.mass_matrix(), &self.a_s, &mut self.ma);
        if self.options.manifold_correction {
            self.curve.evaluate(
                &self.robot.model,
                &mut self.data,
                q,
                qd,
                &self.a_s,
                &self.a_s3,
                &self.a_s4,
            )?;
        }
        for (i, j) in self.robot.joints.iter().enumerate() {
            let nn = j.gear_ratio;
            let (f, f1, f2) = match self.options.friction {
                FrictionCompensation::Reference => {
                    friction_along(&j.friction, r.qd[i], r.qdd[i], r.q3[i])
                }
                FrictionCompensation::State => {
                    friction_along(&j.friction, qd[i], self.a_s[i], self.a_s3[i])
                }
                FrictionCompensation::None => (0.0, 0.0, 0.0),
            };
            let link = self.ma[i] + j.reflected_inertia() * self.a_s[i] + self.bias[i] + f;
            let (dz0, ddz0) = if self.options.manifold_correction {
                (self.curve.first()[i] + f1, self.curve.second()[i] + f2)
            } else {
                (0.0, 0.0)
            };
            let defl_rate = j.deflection(qd[i], est.thetad[i]) - self.k_inv[i] * dz0;
            let mut u = j.motor_side_torque(link) + j.motor_damping * est.thetad[i]
                - g.kv[i] * defl_rate
                + nn * j.motor_inertia * self.k_inv[i] * ddz0;
            if self.options.sigma_correction {
                u -= est.sigma[i];
            }
            tau[i] = u;
        }
        Ok(())
    }
}

impl SingularPerturbation {
    /// The documented design conditions of the composite control per
    /// elastic joint of `robot` over the workspace
    /// (docs/controllers.md): the slow bandwidth `ω_s = max(√k_p, k_d/2)`
    /// against `ω_f/5`, the boundary-layer damping ratio
    /// `ζ_f = K_v/(2 N J ω_f)` in `[0.5, 1]` and `2 ζ_f ω_f T ≤ 0.5`. One
    /// [`Finding::DESIGN`] per elastic joint, a warning naming the keys to
    /// change when a condition fails.
    #[must_use]
    pub fn design_conditions_of(
        robot: &Robot,
        gains: &CompositeGains,
        ctx: &DesignContext<'_>,
    ) -> Vec<Finding> {
        let slow_keys = format!("{} / {}", ctx.key("kp"), ctx.key("kd"));
        let (kp, kd, kv) = (&gains.kp, &gains.kd, &gains.kv);
        time_scale_conditions(robot, ctx, &slow_keys, true, |i, j, _| SlowLoop {
            ws: kp[i].sqrt().max(kd[i] / 2.0),
            what: format!(
                "ω_s = max(√k_p, k_d/2) = {}",
                g(kp[i].sqrt().max(kd[i] / 2.0))
            ),
            zeta_num: kv[i] / (2.0 * j.gear_ratio * j.motor_inertia),
            kv: kv[i],
        })
    }
}

impl DesignConditions for SingularPerturbation {
    /// [`SingularPerturbation::design_conditions_of`] this controller's
    /// model, joints and gains.
    fn design_conditions(&self, ctx: &DesignContext<'_>) -> Vec<Finding> {
        Self::design_conditions_of(&self.robot, &self.gains, ctx)
    }
}
