use thiserror::Error;

/// Errors of model loading and of the dynamics algorithms.
///
/// Every variant displays as one line that names the file (or `<model>` for
/// a model built in code), the element and the offending value.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ModelError {
    /// The file could not be read.
    #[error("{path}: cannot read file: {source}")]
    Io {
        /// The file.
        path: String,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// Malformed XML or TOML.
    #[error("{path}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// What the parser reported, with the location when known.
        message: String,
    },
    /// Well-formed input whose content is not a valid model.
    #[error("{path}: {element}: {message}")]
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

impl ModelError {
    pub(crate) fn invalid(
        path: &str,
        element: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Self::Invalid {
            path: path.to_owned(),
            element: element.into(),
            message: message.into(),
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
