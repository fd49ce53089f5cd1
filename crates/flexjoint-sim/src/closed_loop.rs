//! The sampled-data closed loop.

use flexjoint_core::{
    ControlInput, Controller, Estimate, FlexState, Measurement, Observer, Plant, ReferenceSample,
    Trajectory,
};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, Ordering};

use crate::sensors::{Actuators, Sensors};
use crate::SimError;

/// State bounds beyond which a run is declared diverged.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bounds {
    /// Largest |q| (rad or m).
    #[serde(default = "Bounds::default_q")]
    pub max_abs_q: f64,
    /// Largest |q̇| (rad/s or m/s).
    #[serde(default = "Bounds::default_qd")]
    pub max_abs_q_dot: f64,
    /// Largest |θ̇| (rad/s).
    #[serde(default = "Bounds::default_thetad")]
    pub max_abs_theta_dot: f64,
    /// Largest |θ/N − q| (rad or m).
    #[serde(default = "Bounds::default_deflection")]
    pub max_abs_deflection: f64,
}

impl Bounds {
    fn default_q() -> f64 {
        100.0
    }
    fn default_qd() -> f64 {
        1e3
    }
    fn default_thetad() -> f64 {
        1e5
    }
    fn default_deflection() -> f64 {
        10.0
    }
}

impl Default for Bounds {
    fn default() -> Self {
        Self {
            max_abs_q: Self::default_q(),
            max_abs_q_dot: Self::default_qd(),
            max_abs_theta_dot: Self::default_thetad(),
            max_abs_deflection: Self::default_deflection(),
        }
    }
}

/// Timing of a sampled-data run.
///
/// ```
/// use flexjoint_sim::{Bounds, LoopConfig};
///
/// // 1 kHz control for 0.5 s, default divergence bounds
/// let cfg = LoopConfig::new(1000.0, 0.5);
/// assert_eq!(cfg.control_period, 1e-3);
/// assert_eq!(cfg.periods(), 500);
/// let wide = LoopConfig::from_period(2e-3, 1.0).with_bounds(Bounds {
///     max_abs_q: 20.0,
///     ..Bounds::default()
/// });
/// assert_eq!(wide.bounds.max_abs_q, 20.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopConfig {
    /// Control period `T_s`, s.
    pub control_period: f64,
    /// Simulated duration, s.
    pub duration: f64,
    /// Divergence bounds.
    pub bounds: Bounds,
}

impl LoopConfig {
    /// A run at `control_rate_hz` (period `T_s = 1 / control_rate_hz`) for
    /// `duration` seconds, with the default [`Bounds`].
    ///
    /// The values are checked when the loop runs ([`ClosedLoop::run`]
    /// rejects a period or duration that is not finite and positive).
    #[must_use]
    pub fn new(control_rate_hz: f64, duration: f64) -> Self {
        Self::from_period(1.0 / control_rate_hz, duration)
    }

    /// A run with control period `control_period` (s) for `duration`
    /// seconds, with the default [`Bounds`].
    #[must_use]
    pub fn from_period(control_period: f64, duration: f64) -> Self {
        Self {
            control_period,
            duration,
            bounds: Bounds::default(),
        }
    }

    /// The same timing with divergence bounds `bounds`.
    #[must_use]
    pub fn with_bounds(self, bounds: Bounds) -> Self {
        Self { bounds, ..self }
    }

    /// Number of control periods, `round(duration / T_s)`.
    #[must_use]
    pub fn periods(&self) -> usize {
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (self.duration / self.control_period).round() as usize;
        n
    }
}

impl Default for LoopConfig {
    /// 1 kHz control (`T_s` = 1 ms) for 1 s, with the default [`Bounds`]
    /// (|q| ≤ 100, |q̇| ≤ 10³, |θ̇| ≤ 10⁵, |θ/N − q| ≤ 10).
    fn default() -> Self {
        Self::new(1000.0, 1.0)
    }
}

/// What the loop reports at each control sample `t_k = k T_s`.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Sample index k.
    pub k: usize,
    /// Time t_k, s.
    pub t: f64,
    /// True plant state at t_k.
    pub state: &'a FlexState,
    /// Reference at t_k.
    pub reference: &'a ReferenceSample,
    /// Sensor readings at t_k.
    pub measurement: &'a Measurement,
    /// Estimate used by the controller at t_k.
    pub estimate: &'a Estimate,
    /// Torque applied over `[t_k, t_k+1)`, after actuator limits.
    pub tau: &'a DVector<f64>,
    /// True when an actuator limit changed the command.
    pub limited: bool,
    /// The total motor-side disturbance torque the plant applied at `t_k`
    /// (N·m per joint: the external motor torque plus the plant's
    /// motor-side friction, see [`Plant::set_disturbance`]), when the run
    /// has a [`Disturbance`]; the true value of an extended observer's σ̂.
    pub disturbance: Option<&'a DVector<f64>>,
}

/// External disturbance torques applied by the loop, updated at every
/// control sample and held over the period (zero-order hold):
///
/// ```text
/// link side   d_i(t) = link_constant_i
/// motor side  w_i(t) = motor_constant_i + motor_sine_amplitude_i · sin(motor_sine_omega_i · t)
/// ```
///
/// Motor-side friction, which depends on the state, is a plant property
/// ([`NativePlant::set_motor_friction`](crate::NativePlant::set_motor_friction)).
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbance {
    /// Constant link-side torque per joint (N·m, or N).
    pub link_constant: DVector<f64>,
    /// Constant motor-side torque per joint, N·m.
    pub motor_constant: DVector<f64>,
    /// Amplitude of the sinusoidal motor-side torque per joint, N·m.
    pub motor_sine_amplitude: DVector<f64>,
    /// Angular frequency of the sinusoidal motor-side torque, rad/s.
    pub motor_sine_omega: DVector<f64>,
}

impl Disturbance {
    /// No disturbance on `dof` joints.
    #[must_use]
    pub fn zeros(dof: usize) -> Self {
        Self {
            link_constant: DVector::zeros(dof),
            motor_constant: DVector::zeros(dof),
            motor_sine_amplitude: DVector::zeros(dof),
            motor_sine_omega: DVector::zeros(dof),
        }
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.link_constant.len()
    }

    /// The torques at time `t` into `link` and `motor`.
    pub fn sample(&self, t: f64, link: &mut DVector<f64>, motor: &mut DVector<f64>) {
        for i in 0..self.dof() {
            link[i] = self.link_constant[i];
            motor[i] = self.motor_constant[i]
                + self.motor_sine_amplitude[i] * (self.motor_sine_omega[i] * t).sin();
        }
    }
}

/// Receives every sample of a run (a trace writer, a metrics accumulator).
pub trait Recorder {
    /// Called once per control sample, before the plant is advanced.
    fn record(&mut self, sample: &Sample<'_>);

    /// Asked by the loop once per sample, right after [`Recorder::record`]:
    /// `true` stops the run there with [`SimError::Interrupted`] (a trace
    /// writer whose file can no longer be written, for instance). The
    /// default never stops.
    fn stop_requested(&self) -> bool {
        false
    }
}

impl<F: FnMut(&Sample<'_>)> Recorder for F {
    fn record(&mut self, sample: &Sample<'_>) {
        self(sample);
    }
}

/// The components of one closed loop.
pub struct ClosedLoop<'a> {
    /// The simulated robot.
    pub plant: &'a mut dyn Plant,
    /// Encoders.
    pub sensors: &'a mut Sensors,
    /// State observer; `None` feeds the controller the exact plant state
    /// (an idealisation for tests and baselines).
    pub observer: Option<&'a mut dyn Observer>,
    /// Controller.
    pub controller: &'a mut dyn Controller,
    /// Reference.
    pub trajectory: &'a dyn Trajectory,
    /// Torque and velocity limits.
    pub actuators: &'a Actuators,
    /// Joint names, for error messages.
    pub joint_names: &'a [String],
}

impl ClosedLoop<'_> {
    /// Runs the loop from the plant's current state for `cfg.duration`.
    ///
    /// At each sample `k`: the sensors read the plant at `t_k`; the observer
    /// is reset with the first reading and afterwards updated with the
    /// reading and the torque held over the previous period; the trajectory
    /// is sampled; the controller computes the command, which the actuator
    /// limits clip; the sample is recorded; then the plant integrates over
    /// `[t_k, t_k + T_s]` with that torque held (zero-order hold). The last
    /// sample, at `t_N = N T_s`, is recorded without a further step.
    ///
    /// A run is deterministic: the same components, seed and settings give
    /// bit-identical samples. The loop itself does not allocate after its
    /// buffers are sized at the start of the run.
    ///
    /// Returns the number of samples recorded: `N + 1`, where
    /// `N = round(duration / T_s)` is [`LoopConfig::periods`] (samples at
    /// `t_0, …, t_N`); the plant is left at `t_N = t_start + N T_s`, so a
    /// further call continues the run.
    ///
    /// # Errors
    /// [`SimError::Config`] when the control period is not finite and
    /// positive, the duration is not finite and non-negative, or the
    /// actuator limits do not have one entry per joint (nothing recorded);
    /// [`SimError::Diverged`] when the state is not finite or leaves
    /// `cfg.bounds`, or the controller's torque is not finite (naming time,
    /// joint, quantity and value); [`SimError::Controller`] when the
    /// controller cannot compute a torque (naming time and cause);
    /// [`SimError::Component`] for errors of the plant. Every sample before
    /// the failure has been recorded.
    pub fn run(
        &mut self,
        cfg: &LoopConfig,
        recorder: &mut dyn Recorder,
    ) -> Result<usize, SimError> {
        self.run_with_disturbance(cfg, None, recorder)
    }

    /// [`ClosedLoop::run`] with external disturbances: at every sample,
    /// before the sensors read the plant, `disturbance` is sampled at `t_k`
    /// and handed to [`Plant::set_disturbance`], which holds it over the
    /// period; the total motor-side disturbance the plant reports is
    /// recorded as [`Sample::disturbance`]. Returns the number of samples
    /// recorded, as [`ClosedLoop::run`].
    ///
    /// # Errors
    /// As [`ClosedLoop::run`], and [`SimError::Component`] when the plant
    /// does not support disturbances or their length is wrong.
    pub fn run_with_disturbance(
        &mut self,
        cfg: &LoopConfig,
        disturbance: Option<&Disturbance>,
        recorder: &mut dyn Recorder,
    ) -> Result<usize, SimError> {
        self.run_until(cfg, disturbance, recorder, None)
    }

    /// [`ClosedLoop::run_with_disturbance`] that can be stopped from outside:
    /// after each recorded sample `t_k` (before the plant is advanced) the
    /// loop reads `stop` (one relaxed atomic load; a signal handler or
    /// another thread sets it) and asks [`Recorder::stop_requested`]; when
    /// either says stop, the run ends with [`SimError::Interrupted`] at
    /// `t_k`, every sample up to `t_k` recorded. The last sample `t_N`
    /// always completes the run.
    ///
    /// # Errors
    /// As [`ClosedLoop::run_with_disturbance`], and
    /// [`SimError::Interrupted`] when stopped.
    pub fn run_until(
        &mut self,
        cfg: &LoopConfig,
        disturbance: Option<&Disturbance>,
        recorder: &mut dyn Recorder,
        stop: Option<&AtomicBool>,
    ) -> Result<usize, SimError> {
        let n = self.plant.dof();
        if !(cfg.control_period.is_finite() && cfg.control_period > 0.0) {
            return Err(SimError::Config(format!(
                "control period {} s must be a finite positive number",
                cfg.control_period
            )));
        }
        if !(cfg.duration.is_finite() && cfg.duration >= 0.0) {
            return Err(SimError::Config(format!(
                "duration {} s must be finite and >= 0",
                cfg.duration
            )));
        }
        self.actuators.check_dof(n)?;
        let dt = cfg.control_period;
        let periods = cfg.periods();
        let mut y = Measurement::zeros(n);
        let mut own_estimate = Estimate::zeros(n);
        let mut r = ReferenceSample::zeros(n);
        let mut tau = DVector::zeros(n);
        let mut tau_prev = DVector::zeros(n);
        let mut d_link = DVector::zeros(n);
        let mut d_motor = DVector::zeros(n);
        let mut applied = DVector::zeros(n);
        self.sensors.reset();
        let t_start = self.plant.time();
        for k in 0..=periods {
            #[allow(clippy::cast_precision_loss)]
            let t = t_start + k as f64 * dt;
            check_bounds(self.plant.state(), t, cfg, self.joint_names)?;
            if let Some(d) = disturbance {
                d.sample(t, &mut d_link, &mut d_motor);
                self.plant
                    .set_disturbance(&d_link, &d_motor)
                    .map_err(SimError::Component)?;
                self.plant.applied_disturbance(&mut applied);
            }
            self.sensors.measure(t, self.plant.state(), &mut y);
            let estimate: &Estimate = match self.observer.as_deref_mut() {
                Some(obs) => {
                    if k == 0 {
                        obs.reset(&y);
                    } else {
                        obs.update(&y, &tau_prev, dt);
                    }
                    obs.estimate()
                }
                None => {
                    own_estimate.set_from_state(self.plant.state());
                    &own_estimate
                }
            };
            self.trajectory.sample(t, &mut r);
            self.controller
                .compute(&ControlInput::new(t, dt, &r, estimate, &y), &mut tau)
                .map_err(|source| SimError::Controller { time: t, source })?;
            for i in 0..n {
                if !tau[i].is_finite() {
                    return Err(SimError::Diverged {
                        time: t,
                        joint: name(self.joint_names, i),
                        quantity: "tau".to_owned(),
                        value: tau[i],
                        bound: " (controller output)".to_owned(),
                    });
                }
            }
            let limited = self.actuators.apply(&self.plant.state().thetad, &mut tau);
            recorder.record(&Sample {
                k,
                t,
                state: self.plant.state(),
                reference: &r,
                measurement: &y,
                estimate,
                tau: &tau,
                limited,
                disturbance: disturbance.map(|_| &applied),
            });
            if k == periods {
                break;
            }
            if stop.is_some_and(|s| s.load(Ordering::Relaxed)) || recorder.stop_requested() {
                return Err(SimError::Interrupted { time: t });
            }
            self.plant.step(&tau, dt).map_err(|e| match e {
                flexjoint_core::Error::Diverged {
                    time,
                    joint,
                    quantity,
                    value,
                } => SimError::Diverged {
                    time,
                    joint,
                    quantity,
                    value,
                    bound: String::new(),
                },
                other => SimError::Component(other),
            })?;
            tau_prev.copy_from(&tau);
        }
        Ok(periods + 1)
    }
}

fn name(names: &[String], i: usize) -> String {
    names.get(i).cloned().unwrap_or_else(|| i.to_string())
}

fn check_bounds(s: &FlexState, t: f64, cfg: &LoopConfig, names: &[String]) -> Result<(), SimError> {
    let b = &cfg.bounds;
    for i in 0..s.dof() {
        let checks = [
            ("q", s.q[i], b.max_abs_q, "max_abs_q"),
            ("q_dot", s.qd[i], b.max_abs_q_dot, "max_abs_q_dot"),
            ("theta", s.theta[i], f64::INFINITY, ""),
            (
                "theta_dot",
                s.thetad[i],
                b.max_abs_theta_dot,
                "max_abs_theta_dot",
            ),
        ];
        for (quantity, v, lim, key) in checks {
            if !v.is_finite() || v.abs() > lim {
                return Err(SimError::Diverged {
                    time: t,
                    joint: name(names, i),
                    quantity: quantity.to_owned(),
                    value: v,
                    bound: if v.is_finite() {
                        format!(" (beyond bounds.{key} = {lim})")
                    } else {
                        String::new()
                    },
                });
            }
        }
    }
    Ok(())
}
