//! The native flexible-joint plant, paper eq. (1).

use flexjoint_core::{Error, FlexState, MotorFriction, Plant, Transmission};
use flexjoint_model::{aba, kinetic_energy, mass_matrix_and_bias, potential_energy, Data, Robot};
use nalgebra::{DMatrix, DVector};

use crate::integrator::{Integrator, IntegratorConfig, OdeSystem};
use crate::linalg::cholesky_solve_in_place;
use crate::SimError;

/// The right-hand side of the flexible-joint model, with its workspace.
///
/// For an elastic joint `i` (paper eq. 1, Spong 1987):
///
/// ```text
/// link:   [M(q) q̈]_i = K_i (θ_i/N_i − q_i) − F_i(q̇_i) − [C(q,q̇) q̇ + G(q)]_i + d_i
/// motor:  J_i θ̈_i    = τ_i + w_i − B_i θ̇_i − K_i (θ_i/N_i − q_i) / N_i
/// ```
///
/// and for a rigid joint (`θ_i = N_i q_i`), the motor equation multiplied by
/// `N_i` is added to the link equation:
///
/// ```text
/// [M(q) q̈]_i + N_i² J_i q̈_i = N_i (τ_i + w_i) − N_i² B_i q̇_i − F_i(q̇_i) − [C q̇ + G]_i + d_i
/// ```
///
/// `d` is an external link-side torque and `w` a motor-side disturbance
/// torque (both zero unless set, for observer tests); `w` includes an
/// optional motor-side Coulomb friction `−f_c,i tanh(θ̇_i / v_m,i)`
/// ([`NativePlant::set_motor_friction`]), the wave-generator and bearing
/// friction that eq. (1) leaves out. Two more states
/// integrate the input power `Σ (τ_i + w_i) θ̇_i + d_i q̇_i` and the
/// dissipated power `Σ F_i(q̇_i) q̇_i + B_i θ̇_i²`, so that the energy balance
/// can be checked to integrator accuracy.
///
/// The link accelerations solve `(M(q) + diag(N_i² J_i over the rigid
/// joints)) q̈ = r` (`r` the right-hand sides above less the inertia
/// terms): with the mass matrix of the composite-rigid-body algorithm and
/// a Cholesky factorisation (O(n³)) for robots of fewer than
/// [`ABA_MIN_DOF`] joints, and with the articulated-body algorithm (O(n),
/// [`aba`]) from there on (docs/simulation.md).
#[derive(Debug, Clone)]
pub struct FlexibleDynamics {
    robot: Robot,
    data: Data,
    tau: DVector<f64>,
    link_disturbance: DVector<f64>,
    motor_disturbance: DVector<f64>,
    motor_friction: MotorFriction,
    q: DVector<f64>,
    qd: DVector<f64>,
    m: DMatrix<f64>,
    rhs: DVector<f64>,
    /// The armature `N_i² J_i` of the rigid joints (zero for elastic ones)
    /// when the articulated-body algorithm solves for `q̈`.
    armature: Option<DVector<f64>>,
}

/// Number of joints from which [`ForwardDynamics::Auto`] solves for the
/// link accelerations with the articulated-body algorithm instead of the
/// mass matrix and a Cholesky factorisation (the crossover measured by the
/// `chain_forward_*` benchmarks, docs/benchmarks.md).
pub const ABA_MIN_DOF: usize = 12;

/// How the native plant solves `(M + diag(N² J)) q̈ = r` for the link
/// accelerations. Both give the same accelerations to rounding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum ForwardDynamics {
    /// [`ForwardDynamics::MassMatrix`] below [`ABA_MIN_DOF`] joints,
    /// [`ForwardDynamics::ArticulatedBody`] from there on.
    #[default]
    Auto,
    /// The mass matrix of the composite-rigid-body algorithm and a
    /// Cholesky factorisation: O(n³) time, O(n²) memory.
    MassMatrix,
    /// The articulated-body algorithm: O(n) time and memory.
    ArticulatedBody,
}

impl ForwardDynamics {
    /// True when the articulated-body algorithm is used for `n` joints.
    #[must_use]
    pub fn is_articulated(self, n: usize) -> bool {
        match self {
            Self::Auto => n >= ABA_MIN_DOF,
            Self::MassMatrix => false,
            Self::ArticulatedBody => true,
        }
    }
}

impl FlexibleDynamics {
    fn n(&self) -> usize {
        self.robot.model.dof()
    }

    /// Motor-side Coulomb friction torque of joint `i` at motor velocity
    /// `thd`, `f_c tanh(θ̇ / v_m)` (opposes the motion when subtracted).
    #[inline]
    fn motor_friction(&self, i: usize, thd: f64) -> f64 {
        self.motor_friction.torque(i, thd)
    }
}

impl OdeSystem for FlexibleDynamics {
    fn derivative(
        &mut self,
        t: f64,
        x: &DVector<f64>,
        dx: &mut DVector<f64>,
    ) -> Result<(), SimError> {
        let n = self.n();
        self.q.copy_from(&x.rows(0, n));
        self.qd.copy_from(&x.rows(n, n));
        let articulated = self.armature.is_some();
        if articulated {
            // the bias C q̇ + G is part of the articulated-body algorithm
            self.rhs.fill(0.0);
        } else {
            mass_matrix_and_bias(&self.robot.model, &mut self.data, &self.q, &self.qd)?;
            let bias = self.data.tau();
            for i in 0..n {
                self.rhs[i] = -bias[i];
            }
            self.m.copy_from(self.data.mass_matrix());
        }
        let mut p_in = 0.0;
        let mut p_diss = 0.0;
        for (i, jp) in self.robot.joints.iter().enumerate() {
            let (q, qd) = (x[i], x[n + i]);
            let (th, thd) = (x[2 * n + i], x[3 * n + i]);
            let f = jp.friction.force(qd);
            let motor_velocity = match jp.transmission {
                Transmission::Elastic { .. } => thd,
                Transmission::Rigid => jp.motor_side(qd),
            };
            let fm = self.motor_friction(i, motor_velocity);
            p_diss += fm * motor_velocity;
            let u = self.tau[i] + self.motor_disturbance[i] - fm;
            let d = self.link_disturbance[i];
            self.rhs[i] += d - f;
            p_diss += f * qd;
            p_in += d * qd;
            if jp.is_elastic() {
                let tk = jp.spring(q, th);
                self.rhs[i] += tk;
                dx[3 * n + i] = jp.motor_acceleration(u, thd, tk);
                p_in += (u + fm) * thd;
                p_diss += jp.motor_damping * thd * thd;
            } else {
                let nn = jp.gear_ratio;
                if !articulated {
                    self.m[(i, i)] += jp.reflected_inertia();
                }
                self.rhs[i] += jp.rigid_drive(u, qd);
                p_in += (u + fm) * nn * qd;
                p_diss += jp.motor_damping * nn * nn * qd * qd;
            }
        }
        if let Some(armature) = &self.armature {
            let ddq = aba(
                &self.robot.model,
                &mut self.data,
                &self.q,
                &self.qd,
                &self.rhs,
                armature,
            )
            .map_err(|_| SimError::Singular { time: t })?;
            self.rhs.copy_from(ddq);
        } else if !cholesky_solve_in_place(&mut self.m, &mut self.rhs) {
            return Err(SimError::Singular { time: t });
        }
        for (i, jp) in self.robot.joints.iter().enumerate() {
            dx[i] = x[n + i];
            dx[n + i] = self.rhs[i];
            dx[2 * n + i] = x[3 * n + i];
            if !jp.is_elastic() {
                dx[3 * n + i] = jp.motor_side(self.rhs[i]);
            }
        }
        dx[4 * n] = p_in;
        dx[4 * n + 1] = p_diss;
        Ok(())
    }
}

/// Energy of the flexible-joint robot, J.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Energy {
    /// Link kinetic energy ½ q̇ᵀ M q̇.
    pub link_kinetic: f64,
    /// Motor kinetic energy ½ Σ J θ̇².
    pub motor_kinetic: f64,
    /// Spring energy ½ Σ K (θ/N − q)².
    pub spring: f64,
    /// Gravitational potential energy U(q).
    pub gravity: f64,
}

impl Energy {
    /// Sum of all parts.
    #[must_use]
    pub fn total(&self) -> f64 {
        self.link_kinetic + self.motor_kinetic + self.spring + self.gravity
    }
}

/// The native plant: paper eq. (1) on a rigid model from URDF, integrated
/// by an [`Integrator`] between control samples (zero-order hold on τ).
///
/// # Example
/// ```no_run
/// use flexjoint_core::{FlexState, Plant};
/// use flexjoint_model::Robot;
/// use flexjoint_sim::{IntegratorConfig, NativePlant};
/// let robot = Robot::from_file("robots/rcmm/rcmm.toml")?;
/// let mut plant = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: 1e-4 })?;
/// let tau = nalgebra::DVector::zeros(plant.dof());
/// plant.step(&tau, 1e-3)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct NativePlant {
    sys: FlexibleDynamics,
    integrator: Integrator,
    x: DVector<f64>,
    state: FlexState,
    t: f64,
    names: Vec<String>,
}

impl NativePlant {
    /// A plant for `robot`, at rest at `q = 0`, `θ = 0`, solving for the link
    /// accelerations by [`ForwardDynamics::Auto`].
    ///
    /// # Errors
    /// [`SimError::Config`] for invalid integrator settings or joint data,
    /// or a wrong number of joint entries in `robot`.
    pub fn new(robot: &Robot, integrator: IntegratorConfig) -> Result<Self, SimError> {
        Self::with_forward_dynamics(robot, integrator, ForwardDynamics::Auto)
    }

    /// A plant as [`NativePlant::new`] that solves for the link
    /// accelerations as `forward` says.
    ///
    /// # Errors
    /// As [`NativePlant::new`].
    pub fn with_forward_dynamics(
        robot: &Robot,
        integrator: IntegratorConfig,
        forward: ForwardDynamics,
    ) -> Result<Self, SimError> {
        let n = robot.model.dof();
        if robot.joints.len() != n {
            return Err(SimError::Config(format!(
                "joint parameters: expected {n} entries, got {}",
                robot.joints.len()
            )));
        }
        let names: Vec<String> = robot.model.joint_names().map(str::to_owned).collect();
        for (p, name) in robot.joints.iter().zip(&names) {
            p.validate(name)
                .map_err(|e| SimError::Config(e.to_string()))?;
        }
        let data = Data::new(&robot.model);
        let articulated = forward.is_articulated(n);
        let armature = articulated.then(|| {
            DVector::from_iterator(
                n,
                robot.joints.iter().map(|j| {
                    if j.is_elastic() {
                        0.0
                    } else {
                        j.reflected_inertia()
                    }
                }),
            )
        });
        let sys = FlexibleDynamics {
            robot: robot.clone(),
            data,
            tau: DVector::zeros(n),
            link_disturbance: DVector::zeros(n),
            motor_disturbance: DVector::zeros(n),
            motor_friction: MotorFriction::none(n),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            m: if articulated {
                DMatrix::zeros(0, 0)
            } else {
                DMatrix::zeros(n, n)
            },
            rhs: DVector::zeros(n),
            armature,
        };
        Ok(Self {
            sys,
            integrator: Integrator::new(integrator, 4 * n + 2)?,
            x: DVector::zeros(4 * n + 2),
            state: FlexState::zeros(n),
            t: 0.0,
            names,
        })
    }

    /// The robot the plant simulates.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.sys.robot
    }

    /// Joint names.
    #[must_use]
    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// The integrator and its statistics.
    #[must_use]
    pub fn integrator(&self) -> &Integrator {
        &self.integrator
    }

    /// Sets a constant external link-side torque `d` (N·m; N for a
    /// prismatic joint), held until changed.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong length.
    pub fn set_link_disturbance(&mut self, d: &DVector<f64>) -> Result<(), Error> {
        Error::check_len("link disturbance", self.dof(), d.len())?;
        self.sys.link_disturbance.copy_from(d);
        Ok(())
    }

    /// Sets a constant motor-side disturbance torque `w` (N·m).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong length.
    pub fn set_motor_disturbance(&mut self, w: &DVector<f64>) -> Result<(), Error> {
        Error::check_len("motor disturbance", self.dof(), w.len())?;
        self.sys.motor_disturbance.copy_from(w);
        Ok(())
    }

    /// Sets a motor-side Coulomb friction per joint, `f_c,i tanh(θ̇_i / v_m,i)`
    /// (N·m, opposing the motor velocity), applied inside the motor
    /// equation: levels `fc` (N·m) and smoothing velocities `vm`
    /// (rad/s). Zero by default. The slope at rest, `f_c / (v_m J)`, adds to
    /// the stiffness of the motor equation (`flexjoint check` reports it).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for wrong lengths,
    /// [`Error::InvalidParameter`] for a negative level or a smoothing
    /// velocity that is not positive.
    pub fn set_motor_friction(
        &mut self,
        fc: &DVector<f64>,
        vm: &DVector<f64>,
    ) -> Result<(), Error> {
        self.sys.motor_friction.set(&self.names, fc, vm)
    }

    /// Motor-side Coulomb friction levels `f_c` (N·m) and smoothing
    /// velocities `v_m` (rad/s).
    #[must_use]
    pub fn motor_friction(&self) -> &MotorFriction {
        &self.sys.motor_friction
    }

    /// Evaluates the right-hand side of the model at `state` with the motor
    /// torque `tau` (the current disturbances included), without changing
    /// the plant: `out` receives `(q̇, q̈, θ̇, θ̈)`. For linearisation and
    /// analysis.
    ///
    /// # Errors
    /// [`SimError::Component`] for wrong sizes, or [`SimError::Singular`].
    pub fn derivative(
        &mut self,
        state: &FlexState,
        tau: &DVector<f64>,
        out: &mut FlexState,
    ) -> Result<(), SimError> {
        let n = self.dof();
        state.check_dof(n).map_err(SimError::Component)?;
        out.check_dof(n).map_err(SimError::Component)?;
        flexjoint_core::Error::check_len("torque", n, tau.len()).map_err(SimError::Component)?;
        let mut x = DVector::zeros(4 * n + 2);
        x.rows_mut(0, n).copy_from(&state.q);
        x.rows_mut(n, n).copy_from(&state.qd);
        x.rows_mut(2 * n, n).copy_from(&state.theta);
        x.rows_mut(3 * n, n).copy_from(&state.thetad);
        let saved = self.sys.tau.clone();
        self.sys.tau.copy_from(tau);
        let mut dx = DVector::zeros(4 * n + 2);
        let r = self.sys.derivative(self.t, &x, &mut dx);
        self.sys.tau.copy_from(&saved);
        r?;
        out.q.copy_from(&dx.rows(0, n));
        out.qd.copy_from(&dx.rows(n, n));
        out.theta.copy_from(&dx.rows(2 * n, n));
        out.thetad.copy_from(&dx.rows(3 * n, n));
        Ok(())
    }

    /// Energy of the current state.
    ///
    /// # Errors
    /// Model errors (not expected).
    pub fn energy(&mut self) -> Result<Energy, SimError> {
        let s = &self.state;
        let sys = &mut self.sys;
        let link_kinetic = kinetic_energy(&sys.robot.model, &mut sys.data, &s.q, &s.qd)?;
        let gravity = potential_energy(&sys.robot.model, &mut sys.data, &s.q)?;
        let mut motor_kinetic = 0.0;
        let mut spring = 0.0;
        for (i, jp) in sys.robot.joints.iter().enumerate() {
            motor_kinetic += 0.5 * jp.motor_inertia * s.thetad[i] * s.thetad[i];
            spring += jp.spring_energy(s.q[i], s.theta[i]);
        }
        Ok(Energy {
            link_kinetic,
            motor_kinetic,
            spring,
            gravity,
        })
    }

    /// Work done on the robot since the last reset by the motor torques and
    /// disturbances, J.
    #[must_use]
    pub fn work_in(&self) -> f64 {
        self.x[4 * self.dof()]
    }

    /// Energy dissipated since the last reset by friction and motor damping, J.
    #[must_use]
    pub fn dissipated(&self) -> f64 {
        self.x[4 * self.dof() + 1]
    }

    /// Copies the packed integrator state into the public state.
    fn unpack(&mut self) {
        let n = self.dof();
        self.state.q.copy_from(&self.x.rows(0, n));
        self.state.qd.copy_from(&self.x.rows(n, n));
        self.state.theta.copy_from(&self.x.rows(2 * n, n));
        self.state.thetad.copy_from(&self.x.rows(3 * n, n));
    }

    /// Checks that every state component is finite.
    fn check_finite(&self) -> Result<(), SimError> {
        let n = self.dof();
        for (block, quantity) in ["q", "q_dot", "theta", "theta_dot"].iter().enumerate() {
            for i in 0..n {
                let v = self.x[block * n + i];
                if !v.is_finite() {
                    return Err(SimError::Diverged {
                        time: self.t,
                        joint: self.names[i].clone(),
                        quantity: (*quantity).to_owned(),
                        value: v,
                        bound: String::new(),
                    });
                }
            }
        }
        Ok(())
    }
}

impl Plant for NativePlant {
    fn dof(&self) -> usize {
        self.sys.robot.model.dof()
    }

    fn time(&self) -> f64 {
        self.t
    }

    fn state(&self) -> &FlexState {
        &self.state
    }

    /// Sets the state (for rigid joints `θ = N q`, `θ̇ = N q̇` is enforced),
    /// zeroes the energy accounts and the time.
    fn reset(&mut self, initial: &FlexState) -> Result<(), Error> {
        initial.check_finite(self.dof(), &self.names)?;
        let n = self.dof();
        for i in 0..n {
            let jp = &self.sys.robot.joints[i];
            self.x[i] = initial.q[i];
            self.x[n + i] = initial.qd[i];
            if jp.is_elastic() {
                self.x[2 * n + i] = initial.theta[i];
                self.x[3 * n + i] = initial.thetad[i];
            } else {
                self.x[2 * n + i] = jp.motor_side(initial.q[i]);
                self.x[3 * n + i] = jp.motor_side(initial.qd[i]);
            }
        }
        self.x[4 * n] = 0.0;
        self.x[4 * n + 1] = 0.0;
        self.t = 0.0;
        self.integrator.reset();
        self.unpack();
        if let Err(e) = self.check_finite() {
            return Err(e.into());
        }
        Ok(())
    }

    /// Sets the link-side torque `d` and the external motor torque `w`,
    /// held until changed, and reports `w − f_c tanh(θ̇/v_m)` at the
    /// current state (see [`NativePlant::set_motor_friction`]).
    fn set_disturbance(&mut self, link: &DVector<f64>, motor: &DVector<f64>) -> Result<(), Error> {
        self.set_link_disturbance(link)?;
        self.set_motor_disturbance(motor)
    }

    /// `w_i − f_c,i tanh(θ̇_i / v_m,i)` (N·m).
    fn applied_disturbance(&self, out: &mut DVector<f64>) {
        for i in 0..self.dof() {
            out[i] =
                self.sys.motor_disturbance[i] - self.sys.motor_friction(i, self.state.thetad[i]);
        }
    }

    fn step(&mut self, tau: &DVector<f64>, dt: f64) -> Result<(), Error> {
        Error::check_len("torque", self.dof(), tau.len())?;
        Error::check_positive("dt", dt)?;
        self.sys.tau.copy_from(tau);
        self.integrator
            .advance(&mut self.sys, self.t, &mut self.x, dt)
            .map_err(Error::from)?;
        self.t += dt;
        let n = self.dof();
        for i in 0..n {
            let jp = &self.sys.robot.joints[i];
            if !jp.is_elastic() {
                self.x[2 * n + i] = jp.motor_side(self.x[i]);
                self.x[3 * n + i] = jp.motor_side(self.x[n + i]);
            }
        }
        self.unpack();
        self.check_finite().map_err(Error::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn single_link() -> Robot {
        Robot::from_file(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../robots/single-link/single-link.toml"
        ))
        .unwrap()
    }

    #[test]
    fn motor_friction_dissipates_and_closes_the_energy_balance() {
        let robot = single_link();
        let mut p = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: 1e-4 }).unwrap();
        let one = |v: f64| DVector::from_element(1, v);
        p.set_motor_friction(&one(2e-3), &one(5.0)).unwrap();
        let mut x = FlexState::zeros(1);
        x.thetad[0] = 200.0;
        x.qd[0] = 2.0;
        p.reset(&x).unwrap();
        let e0 = p.energy().unwrap().total();
        let tau = one(0.0);
        for _ in 0..2000 {
            p.step(&tau, 1e-3).unwrap();
        }
        let e1 = p.energy().unwrap().total();
        // no other loss in this robot (B = 0, no link friction)
        assert!(p.dissipated() > 1e-3, "{}", p.dissipated());
        let balance = e1 - e0 - (p.work_in() - p.dissipated());
        assert!(
            balance.abs() < 1e-8 * e0.abs().max(1.0),
            "balance {balance:e}"
        );
        // applied motor disturbance: w − f_c tanh(θ̇ / v_m)
        let w = one(1e-3);
        let mut applied = one(0.0);
        p.set_disturbance(&one(0.0), &w).unwrap();
        p.applied_disturbance(&mut applied);
        let thd = p.state().thetad[0];
        let want = 1e-3 - 2e-3 * (thd / 5.0).tanh();
        assert!(
            (applied[0] - want).abs() < 1e-15,
            "{} vs {want}",
            applied[0]
        );
        // invalid settings are rejected with the joint named
        let e = p.set_motor_friction(&one(-1.0), &one(5.0)).unwrap_err();
        assert!(e.to_string().contains("motor coulomb"), "{e}");
        assert!(p.set_motor_friction(&one(1.0), &one(0.0)).is_err());
        assert!(p.set_disturbance(&one(0.0), &one(0.0).push(1.0)).is_err());
    }

    #[test]
    fn a_constant_motor_torque_moves_the_static_equilibrium() {
        // J θ̈ = τ + w − K(θ/N − q)/N: at rest the spring carries N (τ + w)
        let robot = single_link();
        let mut p = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: 1e-4 }).unwrap();
        p.reset(&FlexState::zeros(1)).unwrap();
        let w = DVector::from_element(1, 0.01);
        let mut applied = DVector::zeros(1);
        p.set_disturbance(&DVector::zeros(1), &w).unwrap();
        p.applied_disturbance(&mut applied);
        assert_eq!(applied[0], 0.01);
        let mut x = FlexState::zeros(1);
        p.derivative(&FlexState::zeros(1), &DVector::zeros(1), &mut x)
            .unwrap();
        // θ̈ = w / J at rest
        assert!((x.thetad[0] - 0.01 / 2.6e-5).abs() < 1e-9);
    }
}
