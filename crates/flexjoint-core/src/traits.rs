use nalgebra::DVector;

use crate::{ControlInput, Error, Estimate, FlexState, Measurement, ReferenceSample};

/// A simulated robot: owns the true state and advances it under a motor
/// torque held constant over the step (zero-order hold).
///
/// Implementations: the native flexible-joint plant (paper eq. 1 on a rigid
/// model from URDF) and the rapier plant with contact; users add their own.
/// A plant never knows which controller or observer drives it; sensors wrap
/// the ideal [`Plant::measure`] to add quantization, noise and delay.
///
/// `step` is on the hot path: after construction it must not allocate.
///
/// # Example
/// A one-joint linear flexible joint without gravity, integrated with
/// semi-implicit Euler:
/// ```
/// use flexjoint_core::prelude::*;
///
/// struct LinearJoint { k: f64, n: f64, m: f64, j: f64, t: f64, x: FlexState }
///
/// impl Plant for LinearJoint {
///     fn dof(&self) -> usize { 1 }
///     fn time(&self) -> f64 { self.t }
///     fn state(&self) -> &FlexState { &self.x }
///     fn reset(&mut self, initial: &FlexState) -> Result<(), Error> {
///         initial.check_dof(1)?;
///         self.x.copy_from(initial);
///         self.t = 0.0;
///         Ok(())
///     }
///     fn step(&mut self, tau: &DVector<f64>, dt: f64) -> Result<(), Error> {
///         Error::check_len("torque", 1, tau.len())?;
///         let spring = self.k * (self.x.theta[0] / self.n - self.x.q[0]);
///         self.x.qd[0] += dt * spring / self.m;
///         self.x.thetad[0] += dt * (tau[0] - spring / self.n) / self.j;
///         self.x.q[0] += dt * self.x.qd[0];
///         self.x.theta[0] += dt * self.x.thetad[0];
///         self.t += dt;
///         Ok(())
///     }
/// }
///
/// let mut p = LinearJoint { k: 100.0, n: 10.0, m: 1.0, j: 1e-3, t: 0.0, x: FlexState::zeros(1) };
/// let tau = DVector::from_element(1, 0.1);
/// for _ in 0..1000 { p.step(&tau, 1e-4)?; }
/// assert!(p.state().q[0] > 0.0);
/// let mut y = Measurement::zeros(1);
/// p.measure(&mut y);
/// assert_eq!(y.q[0], p.state().q[0]);
/// # Ok::<(), Error>(())
/// ```
pub trait Plant {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// Simulated time, s.
    fn time(&self) -> f64;

    /// The true state.
    fn state(&self) -> &FlexState;

    /// Sets the state and resets the time to zero.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when the state has the wrong size, or
    /// [`Error::Invalid`] when the plant cannot take it.
    fn reset(&mut self, initial: &FlexState) -> Result<(), Error>;

    /// Advances the plant by `dt` seconds with the motor torque `tau` held
    /// constant (N·m; N for a directly driven prismatic joint).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a torque of the wrong length and
    /// [`Error::Diverged`] when the state leaves the finite range.
    fn step(&mut self, tau: &DVector<f64>, dt: f64) -> Result<(), Error>;

    /// Ideal encoder readings (exact link and motor positions) at the
    /// current time.
    fn measure(&self, out: &mut Measurement) {
        out.set_from_state(self.time(), self.state());
    }

    /// Sets external disturbance torques, held until changed: `link` acts on
    /// the link side (added to the link equation, N·m or N), `motor` on the
    /// motor side (added to τ in the motor equation, N·m). Called by the
    /// loop once per control sample when a disturbance is configured.
    ///
    /// # Errors
    /// By default [`Error::Invalid`]: the plant does not model disturbances.
    /// Implementations return [`Error::DimensionMismatch`] for wrong lengths.
    fn set_disturbance(&mut self, link: &DVector<f64>, motor: &DVector<f64>) -> Result<(), Error> {
        let _ = (link, motor);
        Err(Error::Invalid(
            "this plant does not model external disturbances".to_owned(),
        ))
    }

    /// The total motor-side disturbance acting at the current state, into
    /// `out` (length `dof`, N·m): the motor disturbance set last plus
    /// whatever motor-side friction the plant models. That is the torque an
    /// extended observer's σ̂ estimates, so the loop records it as the true
    /// disturbance. Zero by default (no disturbance, no motor friction).
    fn applied_disturbance(&self, out: &mut DVector<f64>) {
        out.fill(0.0);
    }
}

/// A state observer: turns encoder readings and the applied torque into an
/// [`Estimate`] of positions, velocities and (for extended observers) the
/// lumped disturbance σ.
///
/// Implementations: EHGO (paper eq. 6), HGO, Luenberger, EKF; users add their
/// own. `update` is called once per control sample, after the measurement at
/// `t_k` and with the torque that was held over the previous period; it must
/// not allocate.
///
/// # Example
/// A position-only "observer" with a backward-difference velocity, the
/// baseline a user would otherwise write:
/// ```
/// use flexjoint_core::prelude::*;
///
/// #[derive(Clone)]
/// struct Differentiator { est: Estimate, prev: Measurement }
///
/// impl Observer for Differentiator {
///     fn dof(&self) -> usize { self.est.dof() }
///     fn reset(&mut self, y: &Measurement) {
///         self.est.q.copy_from(&y.q);
///         self.est.theta.copy_from(&y.theta);
///         self.est.qd.fill(0.0);
///         self.est.thetad.fill(0.0);
///         self.prev.copy_from(y);
///     }
///     fn update(&mut self, y: &Measurement, _tau: &DVector<f64>, dt: f64) {
///         for i in 0..y.q.len() {
///             self.est.qd[i] = (y.q[i] - self.prev.q[i]) / dt;
///             self.est.thetad[i] = (y.theta[i] - self.prev.theta[i]) / dt;
///         }
///         self.est.q.copy_from(&y.q);
///         self.est.theta.copy_from(&y.theta);
///         self.prev.copy_from(y);
///     }
///     fn estimate(&self) -> &Estimate { &self.est }
/// }
///
/// let mut obs = Differentiator { est: Estimate::zeros(1), prev: Measurement::zeros(1) };
/// let mut y = Measurement::zeros(1);
/// obs.reset(&y);
/// y.q[0] = 0.002;
/// obs.update(&y, &DVector::zeros(1), 1e-3);
/// assert!((obs.estimate().qd[0] - 2.0).abs() < 1e-12);
/// ```
pub trait Observer {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// Initialises the estimate from a first measurement (velocities and σ̂
    /// start at zero unless the observer documents otherwise).
    fn reset(&mut self, y: &Measurement);

    /// Advances the estimate by one sample period `dt` given the new
    /// measurement `y` and the motor torque `tau` applied over the period.
    fn update(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64);

    /// The current estimate.
    fn estimate(&self) -> &Estimate;
}

/// A joint-torque controller, evaluated once per control sample; the loop
/// holds its output until the next sample.
///
/// Implementations: the paper's adaptive law (eq. 7–8), PD with gravity
/// compensation, singular-perturbation composite control, exact tracking;
/// users add their own. `compute` must not allocate.
///
/// # Example
/// Motor-side PD towards `N q_d` (the simplest stabilising law for an
/// elastic joint without gravity, Tomei 1991):
/// ```
/// use flexjoint_core::prelude::*;
///
/// #[derive(Clone)]
/// struct MotorPd { kp: f64, kd: f64, n: f64 }
///
/// impl Controller for MotorPd {
///     fn dof(&self) -> usize { 1 }
///     fn reset(&mut self) {}
///     fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
///         let e = input.estimate;
///         let theta_d = self.n * input.reference.q[0];
///         tau[0] = self.kp * (theta_d - e.theta[0]) - self.kd * e.thetad[0];
///         Ok(())
///     }
/// }
///
/// let mut c = MotorPd { kp: 2.0, kd: 0.1, n: 10.0 };
/// let mut r = ReferenceSample::zeros(1);
/// r.q[0] = 0.1;
/// let (est, y) = (Estimate::zeros(1), Measurement::zeros(1));
/// let mut tau = DVector::zeros(1);
/// c.compute(&ControlInput::new(0.0, 1e-3, &r, &est, &y), &mut tau)?;
/// assert!((tau[0] - 2.0).abs() < 1e-12);
/// # Ok::<(), Error>(())
/// ```
pub trait Controller {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// Returns internal state (integrators, adapted parameters) to the
    /// configured initial values.
    fn reset(&mut self);

    /// Computes the motor torque for this sample into `tau` (length `dof`).
    ///
    /// # Errors
    /// An [`Error`] when no torque can be computed (a dynamics algorithm
    /// rejected its input, a matrix to invert is singular). The closed loop
    /// stops with the time and this error; what it recorded before stays.
    /// A finite torque is expected otherwise: the loop reports a non-finite
    /// one as a divergence.
    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error>;

    /// The parameters an adaptive controller has adapted so far (for
    /// reports); `None` for controllers that do not adapt.
    fn adapted_parameters(&self) -> Option<&DVector<f64>> {
        None
    }

    /// The information matrix `Σ φ wφᵀ` accumulated by an estimating
    /// controller, in the coordinates of
    /// [`Controller::adapted_parameters`]: which parameter directions the
    /// run has excited, for excitation reports and the parameter error
    /// along the excited subspace. `None` by default. Allocates; not for
    /// the control step.
    fn adaptation_information(&self) -> Option<nalgebra::DMatrix<f64>> {
        None
    }
}

/// A desired link trajectory `q_d(t)` with its first four derivatives.
///
/// # Example
/// The paper's tracking reference `q_d = sin(π t / 3)` on every joint:
/// ```
/// use flexjoint_core::prelude::*;
/// use std::f64::consts::PI;
///
/// struct Sine { dof: usize, w: f64 }
///
/// impl Trajectory for Sine {
///     fn dof(&self) -> usize { self.dof }
///     fn sample(&self, t: f64, out: &mut ReferenceSample) {
///         let (s, c, w) = ((self.w * t).sin(), (self.w * t).cos(), self.w);
///         out.q.fill(s);
///         out.qd.fill(w * c);
///         out.qdd.fill(-w * w * s);
///         out.q3.fill(-w * w * w * c);
///         out.q4.fill(w * w * w * w * s);
///     }
/// }
///
/// let traj = Sine { dof: 2, w: PI / 3.0 };
/// let mut r = ReferenceSample::zeros(2);
/// traj.sample(1.5, &mut r);
/// assert!((r.q[0] - 1.0).abs() < 1e-12);
/// ```
pub trait Trajectory {
    /// Number of joints.
    fn dof(&self) -> usize;

    /// Writes `q_d(t)` and its derivatives into `out` (length `dof`).
    fn sample(&self, t: f64, out: &mut ReferenceSample);
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Hold(FlexState);
    impl Plant for Hold {
        fn dof(&self) -> usize {
            self.0.dof()
        }
        fn time(&self) -> f64 {
            0.25
        }
        fn state(&self) -> &FlexState {
            &self.0
        }
        fn reset(&mut self, initial: &FlexState) -> Result<(), Error> {
            initial.check_dof(self.dof())?;
            self.0.copy_from(initial);
            Ok(())
        }
        fn step(&mut self, tau: &DVector<f64>, _dt: f64) -> Result<(), Error> {
            Error::check_len("torque", self.dof(), tau.len())
        }
    }

    #[test]
    fn traits_are_object_safe_and_default_measure_is_exact() {
        let mut s = FlexState::zeros(2);
        s.q[0] = 0.3;
        s.theta[1] = 7.0;
        let p: Box<dyn Plant> = Box::new(Hold(s));
        let mut y = Measurement::zeros(2);
        p.measure(&mut y);
        assert_eq!((y.t, y.q[0], y.theta[1]), (0.25, 0.3, 7.0));
        let _: Option<Box<dyn Observer>> = None;
        let _: Option<Box<dyn Controller>> = None;
        let _: Option<Box<dyn Trajectory>> = None;
    }

    #[test]
    fn plant_rejects_wrong_sizes() {
        let mut p = Hold(FlexState::zeros(2));
        assert!(p.step(&DVector::zeros(3), 1e-3).is_err());
        assert!(p.reset(&FlexState::zeros(1)).is_err());
        // disturbances are unsupported unless a plant implements them
        let z = DVector::zeros(2);
        let e = p.set_disturbance(&z, &z);
        assert!(e.unwrap_err().to_string().contains("disturbance"));
    }
}
