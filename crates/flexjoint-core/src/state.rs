use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::Error;

/// True state of a flexible-joint robot: link positions and velocities
/// `q, q̇` and motor positions and velocities `θ, θ̇` (motor angles, not
/// divided by the gear ratio). For a rigid joint `θ = N q` is kept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlexState {
    /// Link positions q (rad or m).
    pub q: DVector<f64>,
    /// Link velocities q̇.
    pub qd: DVector<f64>,
    /// Motor positions θ (rad).
    pub theta: DVector<f64>,
    /// Motor velocities θ̇ (rad/s).
    pub thetad: DVector<f64>,
}

impl FlexState {
    /// All-zero state of `dof` joints.
    #[must_use]
    pub fn zeros(dof: usize) -> Self {
        Self {
            q: DVector::zeros(dof),
            qd: DVector::zeros(dof),
            theta: DVector::zeros(dof),
            thetad: DVector::zeros(dof),
        }
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.q.len()
    }

    /// Checks that all four vectors have `dof` entries.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] naming the first wrong vector.
    pub fn check_dof(&self, dof: usize) -> Result<(), Error> {
        Error::check_len("state q", dof, self.q.len())?;
        Error::check_len("state q_dot", dof, self.qd.len())?;
        Error::check_len("state theta", dof, self.theta.len())?;
        Error::check_len("state theta_dot", dof, self.thetad.len())
    }

    /// [`FlexState::check_dof`], and that every entry is finite; `names`
    /// name the joints in the message (the index where a name is missing).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] as `check_dof`; [`Error::Invalid`]
    /// naming the first non-finite entry, e.g. `initial q of joint q1 is NaN`.
    pub fn check_finite(&self, dof: usize, names: &[String]) -> Result<(), Error> {
        self.check_dof(dof)?;
        for (name, v) in [
            ("q", &self.q),
            ("q_dot", &self.qd),
            ("theta", &self.theta),
            ("theta_dot", &self.thetad),
        ] {
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                let joint = names.get(i).cloned().unwrap_or_else(|| i.to_string());
                return Err(Error::Invalid(format!(
                    "initial {name} of joint {joint} is {}",
                    v[i]
                )));
            }
        }
        Ok(())
    }

    /// Copies `other` into `self` without allocating (lengths must match).
    pub fn copy_from(&mut self, other: &FlexState) {
        self.q.copy_from(&other.q);
        self.qd.copy_from(&other.qd);
        self.theta.copy_from(&other.theta);
        self.thetad.copy_from(&other.thetad);
    }
}

/// What the sensors report at one sample: link-side and motor-side encoder
/// positions, after quantization, noise and delay when a sensor model is in
/// the loop (paper eq. 5 with the correction of docs/paper-notes.md:
/// `y1 = q + Δ1`, `y2 = θ + Δ2`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Sample time, s.
    pub t: f64,
    /// Link encoder reading y1 (rad or m).
    pub q: DVector<f64>,
    /// Motor encoder reading y2 (rad).
    pub theta: DVector<f64>,
}

impl Measurement {
    /// Zero measurement of `dof` joints at t = 0.
    #[must_use]
    pub fn zeros(dof: usize) -> Self {
        Self {
            t: 0.0,
            q: DVector::zeros(dof),
            theta: DVector::zeros(dof),
        }
    }

    /// Copies `other` into `self` without allocating (lengths must match).
    pub fn copy_from(&mut self, other: &Measurement) {
        self.t = other.t;
        self.q.copy_from(&other.q);
        self.theta.copy_from(&other.theta);
    }

    /// Ideal measurement of a state: the exact positions.
    pub fn set_from_state(&mut self, t: f64, state: &FlexState) {
        self.t = t;
        self.q.copy_from(&state.q);
        self.theta.copy_from(&state.theta);
    }
}

/// An observer's estimate `x̂ = (q̂, q̂̇, θ̂, θ̂̇)` and the lumped motor-side
/// disturbance `σ̂` (paper eq. 6; zero for observers without an extended
/// state).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    /// Estimated link positions.
    pub q: DVector<f64>,
    /// Estimated link velocities.
    pub qd: DVector<f64>,
    /// Estimated motor positions.
    pub theta: DVector<f64>,
    /// Estimated motor velocities.
    pub thetad: DVector<f64>,
    /// Estimated lumped disturbance torque σ̂ on the motor side, N·m.
    pub sigma: DVector<f64>,
}

impl Estimate {
    /// Zero estimate of `dof` joints.
    #[must_use]
    pub fn zeros(dof: usize) -> Self {
        Self {
            q: DVector::zeros(dof),
            qd: DVector::zeros(dof),
            theta: DVector::zeros(dof),
            thetad: DVector::zeros(dof),
            sigma: DVector::zeros(dof),
        }
    }

    /// Copies `other` into `self` without allocating (lengths must match).
    pub fn copy_from(&mut self, other: &Estimate) {
        self.q.copy_from(&other.q);
        self.qd.copy_from(&other.qd);
        self.theta.copy_from(&other.theta);
        self.thetad.copy_from(&other.thetad);
        self.sigma.copy_from(&other.sigma);
    }

    /// Sets the estimate to a state, with σ̂ = 0 (what a perfect observer, or
    /// full state feedback, would report).
    pub fn set_from_state(&mut self, state: &FlexState) {
        self.q.copy_from(&state.q);
        self.qd.copy_from(&state.qd);
        self.theta.copy_from(&state.theta);
        self.thetad.copy_from(&state.thetad);
        self.sigma.fill(0.0);
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.q.len()
    }
}

/// The reference at one instant: `q_d` and its first four time derivatives.
/// Exact tracking of a flexible-joint robot needs all four (the link position
/// is a flat output of relative degree four, Spong 1987).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReferenceSample {
    /// Desired link position q_d.
    pub q: DVector<f64>,
    /// q̇_d.
    pub qd: DVector<f64>,
    /// q̈_d.
    pub qdd: DVector<f64>,
    /// Third derivative (jerk).
    pub q3: DVector<f64>,
    /// Fourth derivative (snap).
    pub q4: DVector<f64>,
}

impl ReferenceSample {
    /// All-zero reference of `dof` joints.
    #[must_use]
    pub fn zeros(dof: usize) -> Self {
        Self {
            q: DVector::zeros(dof),
            qd: DVector::zeros(dof),
            qdd: DVector::zeros(dof),
            q3: DVector::zeros(dof),
            q4: DVector::zeros(dof),
        }
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.q.len()
    }
}

/// Everything a [`Controller`](crate::Controller) sees at one control sample.
///
/// The struct is `#[non_exhaustive]` so that fields can be added without
/// breaking controllers written elsewhere; build it with [`ControlInput::new`].
#[derive(Debug, Clone, Copy)]
#[non_exhaustive]
pub struct ControlInput<'a> {
    /// Sample time t_k, s.
    pub t: f64,
    /// Control period, s (the torque is held for this long).
    pub dt: f64,
    /// Reference at t_k.
    pub reference: &'a ReferenceSample,
    /// Observer estimate after the update with the measurement at t_k.
    pub estimate: &'a Estimate,
    /// Raw measurement at t_k.
    pub measurement: &'a Measurement,
}

impl<'a> ControlInput<'a> {
    /// Bundles the inputs of one control step.
    #[must_use]
    pub fn new(
        t: f64,
        dt: f64,
        reference: &'a ReferenceSample,
        estimate: &'a Estimate,
        measurement: &'a Measurement,
    ) -> Self {
        Self {
            t,
            dt,
            reference,
            estimate,
            measurement,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_copies() {
        let mut s = FlexState::zeros(3);
        assert_eq!(s.dof(), 3);
        assert!(s.check_dof(3).is_ok());
        assert!(s.check_dof(2).is_err());
        s.q[1] = 0.5;
        s.thetad[2] = -2.0;
        let mut e = Estimate::zeros(3);
        e.sigma[0] = 9.0;
        e.set_from_state(&s);
        assert_eq!(e.q[1], 0.5);
        assert_eq!(e.thetad[2], -2.0);
        assert_eq!(e.sigma[0], 0.0);
        let mut m = Measurement::zeros(3);
        m.set_from_state(1.5, &s);
        assert_eq!((m.t, m.q[1]), (1.5, 0.5));
        let mut c = FlexState::zeros(3);
        c.copy_from(&s);
        assert_eq!(c, s);
    }
}
