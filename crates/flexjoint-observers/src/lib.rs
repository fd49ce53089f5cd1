//! State observers for flexible-joint robots, each implementing
//! [`flexjoint_core::Observer`] (docs/observers.md has the equations, the
//! discretisations and a measured comparison):
//!
//! - [`HighGain`]: the extended high-gain observer of paper eq. (6) (EHGO,
//!   with the lumped motor-side disturbance σ̂) and the plain high-gain
//!   observer (HGO), on the observer's nonlinear model;
//! - [`Luenberger`]: a linear observer on the flexible model linearised at
//!   an operating point, discretised exactly, gains by pole placement;
//! - [`Ekf`]: an extended Kalman filter on the full flexible model, with an
//!   optional random-walk disturbance state;
//! - [`FiniteDifference`]: encoder positions with backward-difference
//!   velocities, the baseline a user would otherwise write.
//!
//! Gains are validated when an observer is built ([`hurwitz`]); updates
//! never fail and, except for the EKF, never allocate. [`StateObserver`]
//! exposes an observer's internal state, and [`error_map`] its linearised
//! error dynamics over one period.

#![warn(missing_docs)]

mod difference;
mod ekf;
mod flex;
mod gains;
mod high_gain;
mod linalg;
mod luenberger;
mod state;

pub use difference::FiniteDifference;
pub use ekf::{Ekf, EkfNoise};
pub use flex::{FlexModel, Layout};
/// The linear-analysis toolkit the observers use, from its home
/// [`flexjoint_analysis`].
pub use flexjoint_analysis::{
    eigenvalues, hurwitz, polynomial_roots, spectral_radius, spectral_radius_by_powers,
};
pub use high_gain::{chain_spectral_radius, HighGain, HighGainGains};
pub use luenberger::{Luenberger, LuenbergerPoles};
pub use state::{error_map, StateObserver};
