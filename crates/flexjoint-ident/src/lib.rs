//! Parameter identification of flexible-joint robots, the first step of
//! the reference paper: the gravity and friction feed-forward come from a
//! fit of `τ = Y(Θ, Θ̇, Θ̈) π` (paper eq. 3) to measured data.
//!
//! - [`excitation`]: finite Fourier series per joint whose coefficients
//!   minimise the condition number of the stacked regressor within the
//!   joints' position and velocity limits;
//! - [`data`]: the measured record (link and motor encoders, motor torque;
//!   simulated, or read from a CSV in the trace format), zero-phase
//!   filtering and differentiation, the joint torque `K(θ/N − q)`;
//! - [`regression`] and [`mod@fit`]: the link-side model linear in the base
//!   inertial parameters and the Coulomb, stiction and viscous
//!   coefficients, with the Stribeck exponents by variable projection;
//!   ordinary and weighted least squares with standard errors; rank
//!   deficiency reported by parameter name;
//! - [`identified`]: the identified robot, link inertials consistent with
//!   the estimated base parameters and the estimated friction;
//! - [`config`]: the settings of an identification ([`IdentificationConfig`],
//!   the `[identification]` table of a scenario file, and [`FitMethod`]).
//!
//! The crate holds the algorithms only, on arrays, models and records; it
//! runs no simulation. The whole procedure of `flexjoint identify`
//! (simulating the excitation and validation runs, the report and the
//! plots) is `flexjoint_scenario::identify`.

#![warn(missing_docs)]

pub mod config;
pub mod data;
pub mod excitation;
pub mod filter;
pub mod fit;
pub mod identified;
pub mod regression;

pub use config::{FitMethod, IdentificationConfig};
pub use data::{process, Processed, Processing, Record};
pub use excitation::{design, DesignOptions, Excitation, ExcitationBounds};
pub use filter::Butterworth2;
pub use fit::{fit, Fit};
pub use identified::{identified_robot, standard_parameters, IdentifiedRobot, StandardMapping};
pub use regression::{Samples, Stacked, Structure};

/// Errors of identification.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IdentError {
    /// Invalid input: a file, key or value (exit code 2 in the CLI).
    #[error("{0}")]
    Input(String),
    /// The data do not determine some parameters (exit code 1).
    #[error("unidentifiable from this excitation: {} (scaled condition number {condition:.3e}); excite the joints involved or fix these parameters", parameters.join(", "))]
    Unidentifiable {
        /// The parameters involved.
        parameters: Vec<String>,
        /// Condition number of the column-scaled regressor.
        condition: f64,
    },
    /// The run stopped or the result is unusable (exit code 1).
    #[error("{0}")]
    Runtime(String),
    /// An output could not be written.
    #[error("{0}")]
    Output(String),
}

impl From<flexjoint_model::ModelError> for IdentError {
    fn from(e: flexjoint_model::ModelError) -> Self {
        Self::Input(e.to_string())
    }
}
