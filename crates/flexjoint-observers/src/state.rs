//! Access to an observer's internal state, and its linearised error map.

use flexjoint_core::{Estimate, Measurement, Observer};
use nalgebra::{DMatrix, DVector};

/// An [`Observer`] whose internal state can be read and set: for initial
/// estimation errors in experiments and tests, and for the linearised
/// error map that `flexjoint check` analyses ([`error_map`]).
pub trait StateObserver: Observer {
    /// Dimension of the internal state (each observer documents its layout).
    fn state_dim(&self) -> usize;

    /// Writes the internal state into `out` (length [`StateObserver::state_dim`]).
    fn state(&self, out: &mut [f64]);

    /// Sets the internal state and the estimate derived from it.
    fn set_state(&mut self, x: &[f64]);

    /// Sets the state from an estimate; components of the estimate that are
    /// not states of this observer are ignored (e.g. σ̂ of an observer
    /// without an extended state, θ̂ of a rigid joint).
    fn set_estimate(&mut self, e: &Estimate);

    /// A boxed copy (configuration and state).
    fn boxed_clone(&self) -> Box<dyn StateObserver>;
}

/// The Jacobian `E = ∂x̂_{k+1}/∂x̂_k` of one update with the measurement
/// `y` and the torque `tau` held fixed, at the observer's current state, by
/// central differences (relative step 10⁻⁶, at least 10⁻⁹ absolute). When
/// the current state is consistent with `y` (the truth at an equilibrium,
/// with an exact model), `E` is the map of the estimation error
/// `x̂ − x` over one period, and its spectral radius below one is the
/// discrete-time stability of the error dynamics at that period. The
/// observer itself is not changed.
#[must_use]
pub fn error_map(
    obs: &dyn StateObserver,
    y: &Measurement,
    tau: &DVector<f64>,
    dt: f64,
) -> DMatrix<f64> {
    let d = obs.state_dim();
    let mut x0 = vec![0.0; d];
    obs.state(&mut x0);
    let mut out = DMatrix::zeros(d, d);
    let mut xp = vec![0.0; d];
    let mut xm = vec![0.0; d];
    for k in 0..d {
        let h = 1e-6 * x0[k].abs().max(1e-3);
        for (x, s) in [(&mut xp, h), (&mut xm, -h)] {
            let mut o = obs.boxed_clone();
            let mut start = x0.clone();
            start[k] += s;
            o.set_state(&start);
            o.update(y, tau, dt);
            o.state(x);
        }
        for i in 0..d {
            out[(i, k)] = (xp[i] - xm[i]) / (2.0 * h);
        }
    }
    out
}
