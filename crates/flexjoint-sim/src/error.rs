use thiserror::Error;

/// Errors of the simulation crate.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SimError {
    /// A configuration value is invalid.
    #[error("{0}")]
    Config(String),
    /// A model error while building a plant.
    #[error("{0}")]
    Model(String),
    /// The state left the finite or configured range.
    #[error("diverged at t = {time:.6} s: {quantity} of joint {joint} = {value:e}{bound}")]
    Diverged {
        /// Simulated time, s.
        time: f64,
        /// Joint name.
        joint: String,
        /// Quantity, e.g. `q` or `theta_dot`.
        quantity: String,
        /// Offending value.
        value: f64,
        /// Text naming the violated bound, or empty for NaN/inf.
        bound: String,
    },
    /// The mass matrix was not positive definite during integration.
    #[error("mass matrix not positive definite at t = {time:.6} s")]
    Singular {
        /// Simulated time, s.
        time: f64,
    },
    /// The adaptive integrator could not meet its tolerance.
    #[error(
        "integration stalled at t = {time:.6} s: step size {step:e} s below the minimum {min_step:e} s; \
         the system is stiff here ({advice})"
    )]
    Stiff {
        /// Simulated time, s.
        time: f64,
        /// Step size reached, s.
        step: f64,
        /// Configured minimum, s.
        min_step: f64,
        /// What to change.
        advice: String,
    },
    /// The controller could not compute a torque.
    #[error("controller failed at t = {time:.6} s: {source}")]
    Controller {
        /// Simulated time, s.
        time: f64,
        /// What the controller reported.
        #[source]
        source: flexjoint_core::Error,
    },
    /// The run was stopped from outside (a stop flag, e.g. set on SIGINT,
    /// or a recorder that cannot go on) after the sample at `time`.
    #[error("interrupted at t = {time:.6} s")]
    Interrupted {
        /// Time of the last recorded sample, s.
        time: f64,
    },
    /// An error reported by a component (plant, observer, controller).
    #[error("{0}")]
    Component(#[from] flexjoint_core::Error),
}

impl From<flexjoint_model::ModelError> for SimError {
    fn from(e: flexjoint_model::ModelError) -> Self {
        SimError::Model(e.to_string())
    }
}

impl From<SimError> for flexjoint_core::Error {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Component(c) => c,
            SimError::Diverged {
                time,
                joint,
                quantity,
                value,
                ..
            } => flexjoint_core::Error::Diverged {
                time,
                joint,
                quantity,
                value,
            },
            other => flexjoint_core::Error::Invalid(other.to_string()),
        }
    }
}
