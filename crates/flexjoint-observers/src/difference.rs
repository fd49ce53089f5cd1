use flexjoint_core::{Estimate, Measurement, Observer};
use nalgebra::DVector;

/// Positions from the encoders and velocities by backward differences,
/// `v_k = (y_k − y_{k−1}) / T_s`; σ̂ = 0. With quantized encoders the
/// velocity error is up to one count per period (`r / T_s`), which is why
/// model-based observers exist.
///
/// # Example
/// ```
/// use flexjoint_core::{Measurement, Observer};
/// use flexjoint_observers::FiniteDifference;
/// let mut obs = FiniteDifference::new(1);
/// let mut y = Measurement::zeros(1);
/// obs.reset(&y);
/// y.q[0] = 1e-3;
/// obs.update(&y, &nalgebra::DVector::zeros(1), 1e-3);
/// assert!((obs.estimate().qd[0] - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone)]
pub struct FiniteDifference {
    est: Estimate,
    prev: Measurement,
}

impl FiniteDifference {
    /// An observer for `dof` joints.
    #[must_use]
    pub fn new(dof: usize) -> Self {
        Self {
            est: Estimate::zeros(dof),
            prev: Measurement::zeros(dof),
        }
    }
}

impl Observer for FiniteDifference {
    fn dof(&self) -> usize {
        self.est.dof()
    }

    fn reset(&mut self, y: &Measurement) {
        self.est.q.copy_from(&y.q);
        self.est.theta.copy_from(&y.theta);
        self.est.qd.fill(0.0);
        self.est.thetad.fill(0.0);
        self.est.sigma.fill(0.0);
        self.prev.copy_from(y);
    }

    fn update(&mut self, y: &Measurement, _tau: &DVector<f64>, dt: f64) {
        for i in 0..self.dof() {
            self.est.qd[i] = (y.q[i] - self.prev.q[i]) / dt;
            self.est.thetad[i] = (y.theta[i] - self.prev.theta[i]) / dt;
        }
        self.est.q.copy_from(&y.q);
        self.est.theta.copy_from(&y.theta);
        self.prev.copy_from(y);
    }

    fn estimate(&self) -> &Estimate {
        &self.est
    }
}
