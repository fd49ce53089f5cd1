use flexjoint_core::escape_controls;
use thiserror::Error;

/// Errors of model loading and of the dynamics algorithms.
///
/// Every variant displays as one line that names the file (or `<model>` for
/// a model built in code), the element and the offending value; control
/// characters of names, values and paths are shown escaped
/// ([`flexjoint_core::escape_controls`]).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read.
    #[error(
        "{}: cannot read file: {}",
        escape_controls(path),
        escape_controls(&source.to_string())
    )]
    Io {
        /// The file.
        path: String,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// Malformed XML or TOML.
    #[error("{}: {}", escape_controls(path), escape_controls(message))]
    Parse {
        /// The file.
        path: String,
        /// What the parser reported, with the location when known.
        message: String,
    },
    /// Well-formed input whose content is not a valid model.
    #[error(
        "{}: {}: {}",
        escape_controls(path),
        escape_controls(element),
        escape_controls(message)
    )]
    Invalid {
        /// The file, or `<model>`.
        path: String,
        /// The element at fault, e.g. `link 'arm'` or `joints.q4`.
        element: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// An argument of a dynamics algorithm had the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Given length.
        got: usize,
    },
}

/// An invalid value of a setting: the key, the value when it is shown, and
/// what is wrong. Displays as one line, `<key> = <value>: <message>` or
/// `<key>: <message>` without a value.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error(
    "{}{}: {}",
    escape_controls(key),
    escape_controls(&shown_value(value.as_deref())),
    escape_controls(message)
)]
pub struct ValueError {
    /// The full key, e.g. `environment.port.inner_radius`.
    pub key: String,
    /// The rejected value as written in messages, when the message shows it.
    pub value: Option<String>,
    /// What is wrong, e.g. `must be positive (m)`.
    pub message: String,
}

impl ValueError {
    /// An error about `key` without its value in the message.
    #[must_use]
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: None,
            message: message.into(),
        }
    }

    /// An error about `key = value`.
    #[must_use]
    pub fn with_value(
        key: impl Into<String>,
        value: impl std::fmt::Display,
        message: impl Into<String>,
    ) -> Self {
        Self {
            key: key.into(),
            value: Some(value.to_string()),
            message: message.into(),
        }
    }
}

/// ` = <value>` for a value shown in a message, else nothing.
fn shown_value(value: Option<&str>) -> String {
    value.map(|v| format!(" = {v}")).unwrap_or_default()
}

/// Why a mass and an inertia about the centre of mass are not physically
/// valid ([`check_inertia`](crate::check_inertia),
/// [`check_physical_inertia`](crate::check_physical_inertia)).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[non_exhaustive]
pub enum InertiaError {
    /// The mass is missing, not finite or not positive.
    #[error("missing or non-positive mass {mass} kg")]
    Mass {
        /// The mass, kg.
        mass: f64,
    },
    /// An entry of the inertia is NaN or infinite.
    #[error("inertia has a non-finite entry")]
    NonFinite,
    /// The inertia is not symmetric.
    #[error("inertia is not symmetric (asymmetry {asymmetry:e})")]
    Asymmetric {
        /// Largest absolute difference between the matrix and its transpose.
        asymmetry: f64,
    },
    /// A principal moment is zero or negative.
    #[error(
        "inertia is not positive definite (principal moments {:e}, {:e}, {:e} kg·m²)",
        moments[0], moments[1], moments[2]
    )]
    NotPositiveDefinite {
        /// Principal moments in ascending order, kg·m².
        moments: [f64; 3],
    },
    /// A principal moment is negative beyond the tolerance
    /// ([`check_physical_inertia`](crate::check_physical_inertia)).
    #[error(
        "negative principal moment (principal moments {:e}, {:e}, {:e} kg·m²)",
        moments[0], moments[1], moments[2]
    )]
    NegativeMoment {
        /// Principal moments in ascending order, kg·m².
        moments: [f64; 3],
    },
    /// A massless body with a non-zero rotational inertia.
    #[error(
        "mass 0 kg with a non-zero inertia (principal moments {:e}, {:e}, {:e} kg·m²)",
        moments[0], moments[1], moments[2]
    )]
    MasslessWithInertia {
        /// Principal moments in ascending order, kg·m².
        moments: [f64; 3],
    },
    /// The principal moments violate `I1 + I2 ≥ I3`.
    #[error(
        "principal moments {:e}, {:e}, {:e} kg·m² violate the triangle inequality I1 + I2 >= I3",
        moments[0], moments[1], moments[2]
    )]
    TriangleInequality {
        /// Principal moments in ascending order, kg·m².
        moments: [f64; 3],
    },
}

impl ModelError {
    pub(crate) fn invalid(
        path: &str,
        element: impl Into<String>,
        message: impl std::fmt::Display,
    ) -> Self {
        Self::Invalid {
            path: path.to_owned(),
            element: element.into(),
            message: message.to_string(),
        }
    }
}

/// Checks an argument length.
pub(crate) fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), ModelError> {
    if expected == got {
        Ok(())
    } else {
        Err(ModelError::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

/// A dynamics algorithm's error as seen by a component (controller,
/// observer, plant): a wrong length stays a
/// [`flexjoint_core::Error::DimensionMismatch`], anything else becomes
/// [`flexjoint_core::Error::Invalid`] with the same message.
impl From<ModelError> for flexjoint_core::Error {
    fn from(e: ModelError) -> Self {
        match e {
            ModelError::DimensionMismatch {
                what,
                expected,
                got,
            } => Self::DimensionMismatch {
                what: what.to_owned(),
                expected,
                got,
            },
            other => Self::Invalid(other.to_string()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_error_shows_the_value_only_when_given() {
        let e = ValueError::with_value("environment.port.wall", -1.0, "must be positive (m)");
        assert_eq!(e.value.as_deref(), Some("-1"));
        assert_eq!(
            e.to_string(),
            "environment.port.wall = -1: must be positive (m)"
        );
        let e = ValueError::new("controller.gamma", "expected 3 values");
        assert_eq!(e.to_string(), "controller.gamma: expected 3 values");
    }
}
