//! Linear analysis of flexible-joint loops, the toolkit below the
//! observers, the controllers and `flexjoint check`:
//!
//! - [`jacobian`] and [`linearise`]: central-difference linearisation of
//!   `ẋ = f(x, u)` (a closure or a [`Dynamics`]) into `A = ∂f/∂x`,
//!   `B = ∂f/∂u`;
//! - [`zoh`]: zero-order-hold discretisation `Φ = e^{AT}`,
//!   `Γ = ∫₀ᵀ e^{As} ds B`;
//! - [`balance`], [`balanced_eigenvalues`], [`eigenvalues`],
//!   [`spectral_radius`], [`spectral_radius_by_powers`],
//!   [`polynomial_roots`];
//! - [`hurwitz`]: the one Routh–Hurwitz test (the empty polynomial is
//!   stable);
//! - [`stable_step`], [`limiting_step`]: the largest step of a one-step
//!   method with stability function `R(z)`;
//! - [`Finding`], [`Severity`], [`has_errors`]: what an analysis reports,
//!   and [`DesignConditions`], through which a component states its own
//!   design conditions as findings;
//! - [`format`](mod@format): how findings print numbers.
//!
//! # Example
//! The linearisation of a linear system returns its matrices, and the
//! damped oscillator `ẍ + 2ẋ + 5x = u` is stable:
//! ```
//! use flexjoint_analysis::{balanced_eigenvalues, hurwitz, linearise};
//! use nalgebra::DVector;
//!
//! let f = |x: &DVector<f64>, u: &DVector<f64>| -> Result<DVector<f64>, ()> {
//!     Ok(DVector::from_vec(vec![x[1], -5.0 * x[0] - 2.0 * x[1] + u[0]]))
//! };
//! let (a, b) = linearise(f, &DVector::zeros(2), &DVector::zeros(1), &[1e-3; 2], &[1e-3])?;
//! assert!((a[(1, 0)] + 5.0).abs() < 1e-9 && (b[(1, 0)] - 1.0).abs() < 1e-9);
//! let eig = balanced_eigenvalues(&a).unwrap();
//! assert!(eig.iter().all(|z| (z.re + 1.0).abs() < 1e-9)); // −1 ± 2i
//! assert!(hurwitz(&[2.0, 5.0]));
//! # Ok::<(), ()>(())
//! ```

#![warn(missing_docs)]

mod design;
mod finding;
pub mod format;
mod linalg;
mod linearise;
mod routh;
mod stability;

pub use design::{DesignConditions, DesignContext};

/// The largest number of joints for which the analyses that work on dense
/// joint-space or state-space matrices (eigenvalues, matrix exponentials,
/// scans of `‖∂G/∂q‖₂`) run: they take O(n³) time per evaluation, so that
/// above it `flexjoint check` skips them with a finding that says so.
pub const MAX_DENSE_DOF: usize = 100;
pub use finding::{has_errors, Finding, Severity};
pub use linalg::{
    balance, balanced_eigenvalues, balanced_spectral_radius, eigenvalues, polynomial_roots,
    spectral_radius, spectral_radius_by_powers, zoh,
};
pub use linearise::{central_steps, jacobian, linearise, Dynamics, FD_REL};
pub use routh::hurwitz;
pub use stability::{limiting_step, stable_step, StabilityFunction};
