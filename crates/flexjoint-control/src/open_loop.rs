use flexjoint_core::{ControlInput, Controller};
use nalgebra::DVector;

/// Open-loop motor torque `τ_i(t) = offset_i + amplitude_i · sin(ω_i t + phase_i)`
/// (N·m), independent of the measurements. The paper's estimation
/// experiment excites joints 1 and 2 this way.
#[derive(Debug, Clone, PartialEq)]
pub struct TorqueProfile {
    /// Amplitude per joint, N·m.
    pub amplitude: DVector<f64>,
    /// Angular frequency per joint, rad/s.
    pub omega: DVector<f64>,
    /// Phase per joint, rad.
    pub phase: DVector<f64>,
    /// Constant part per joint, N·m.
    pub offset: DVector<f64>,
}

impl Controller for TorqueProfile {
    fn dof(&self) -> usize {
        self.amplitude.len()
    }

    fn reset(&mut self) {}

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) {
        for i in 0..self.dof() {
            tau[i] = self.offset[i] + self.amplitude[i] * (self.omega[i] * input.t + self.phase[i]).sin();
        }
    }
}
