use flexjoint_core::{ControlInput, Controller, Error};
use flexjoint_model::{gravity, Data, Robot};
use nalgebra::DVector;

/// Gravity and friction feed-forward from a (possibly inexact) model, as
/// the paper applies before its observer and controller (Fig. 4): the motor
/// torque `(Ĝ(q̂) + F̂(q̂̇)) / N` that holds the link against the modelled
/// gravity and friction through the reducer.
#[derive(Debug, Clone)]
pub struct ModelFeedforward {
    robot: Robot,
    data: Data,
    /// Feed gravity forward.
    pub gravity: bool,
    /// Feed friction forward.
    pub friction: bool,
}

impl ModelFeedforward {
    /// Feed-forward from `robot` (the controller's view of the robot,
    /// cloned once).
    #[must_use]
    pub fn new(robot: &Robot, gravity: bool, friction: bool) -> Self {
        Self {
            data: Data::new(&robot.model),
            robot: robot.clone(),
            gravity,
            friction,
        }
    }

    /// The feed-forward's view of the robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Adds `(Ĝ(q) + F̂(q̇)) / N` to `tau`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when `q` has the wrong length.
    pub fn add_to(
        &mut self,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        tau: &mut DVector<f64>,
    ) -> Result<(), Error> {
        if self.gravity {
            let g = gravity(&self.robot.model, &mut self.data, q)?;
            for (i, j) in self.robot.joints.iter().enumerate() {
                tau[i] += j.motor_side_torque(g[i]);
            }
        }
        if self.friction {
            for (i, j) in self.robot.joints.iter().enumerate() {
                tau[i] += j.motor_side_torque(j.friction.force(qd[i]));
            }
        }
        Ok(())
    }
}

/// Open-loop motor torque `τ_i(t) = offset_i + amplitude_i · sin(ω_i t + phase_i)`
/// (N·m), independent of the measurements. The paper's estimation
/// experiment excites joints 1 and 2 this way. An optional
/// [`ModelFeedforward`] adds the modelled gravity and friction torques at
/// the estimated state.
#[derive(Debug, Clone)]
pub struct TorqueProfile {
    /// Amplitude per joint, N·m.
    pub amplitude: DVector<f64>,
    /// Angular frequency per joint, rad/s.
    pub omega: DVector<f64>,
    /// Phase per joint, rad.
    pub phase: DVector<f64>,
    /// Constant part per joint, N·m.
    pub offset: DVector<f64>,
    /// Model-based feed-forward added to the profile.
    pub feedforward: Option<ModelFeedforward>,
}

impl Controller for TorqueProfile {
    fn dof(&self) -> usize {
        self.amplitude.len()
    }

    fn reset(&mut self) {}

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        for i in 0..self.dof() {
            tau[i] = self.offset[i]
                + self.amplitude[i] * (self.omega[i] * input.t + self.phase[i]).sin();
        }
        if let Some(ff) = self.feedforward.as_mut() {
            ff.add_to(&input.estimate.q, &input.estimate.qd, tau)?;
        }
        Ok(())
    }
}
