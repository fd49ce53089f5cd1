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

use std::path::PathBuf;

use flexjoint_model::ValueError;

pub mod config;
pub mod data;
pub mod excitation;
pub mod filter;
pub mod fit;
pub mod identified;
pub mod regression;

pub use config::{FitMethod, IdentificationConfig};
pub use data::{process, Processed, Processing, Record, SamplingError};
pub use excitation::{design, DesignOptions, Excitation, ExcitationBounds};
pub use filter::Butterworth2;
pub use fit::{fit, Fit};
pub use identified::{identified_robot, standard_parameters, IdentifiedRobot, StandardMapping};
pub use regression::{Samples, Stacked, Structure};

/// Errors of identification. Every variant displays as one line naming
/// the file, key or value at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IdentError {
    /// An invalid identification setting or bound (exit code 2 in the CLI),
    /// displayed as `[<file>: ]<key>[ = <value>]: <message>`.
    #[error("{}{key}{}: {message}", file_prefix(file.as_deref()), shown_value(value.as_deref()))]
    Invalid {
        /// The scenario file, when known.
        file: Option<String>,
        /// The key, e.g. `identification.cutoff_hz`.
        key: String,
        /// The rejected value as shown in the message, if it is shown.
        value: Option<String>,
        /// What is wrong.
        message: String,
    },
    /// A data file could not be read (exit code 2).
    #[error("{}: cannot read file: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A data file has no header line (exit code 2).
    #[error("{}: empty file", path.display())]
    EmptyFile {
        /// The file.
        path: PathBuf,
    },
    /// A data file lacks a column (exit code 2).
    #[error("{}: no column '{column}' in the header", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column's name, e.g. `q.q1`.
        column: String,
    },
    /// A cell of a data file is not a finite number (exit code 2).
    #[error("{}: line {line}, column '{column}': '{cell}' is not a finite number", path.display())]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// Line number in the file (the header is line 1).
        line: usize,
        /// The column's name.
        column: String,
        /// The cell as written.
        cell: String,
    },
    /// The samples of a record are too few or not uniformly spaced in time
    /// (exit code 2).
    #[error("{}{source}", file_prefix(path.as_ref().map(|p| p.display().to_string()).as_deref()))]
    Sampling {
        /// The data file, when the record was read from one.
        path: Option<PathBuf>,
        /// What is wrong with the sample times.
        #[source]
        source: SamplingError,
    },
    /// Nothing is left of a record after the transient and the filter's
    /// settling time at both ends are discarded (exit code 2).
    #[error("no samples left after discarding the first {first_s} s and the last {last_s} s")]
    NoSamplesLeft {
        /// Time discarded at the start, s.
        first_s: f64,
        /// Time discarded at the end, s.
        last_s: f64,
    },
    /// Fewer regression rows than parameters (exit code 2).
    #[error("{rows} regression rows for {parameters} parameters: record more samples")]
    TooFewRows {
        /// Rows of the stacked regression.
        rows: usize,
        /// Parameters to estimate.
        parameters: usize,
    },
    /// The model or robot file was not usable (exit code 2).
    #[error(transparent)]
    Model(#[from] flexjoint_model::ModelError),
    /// The data do not determine some parameters (exit code 1).
    #[error("unidentifiable from this excitation: {} (scaled condition number {condition:.3e}); excite the joints involved or fix these parameters", parameters.join(", "))]
    Unidentifiable {
        /// The parameters involved.
        parameters: Vec<String>,
        /// Condition number of the column-scaled regressor.
        condition: f64,
    },
    /// The estimated base parameters admit no physically valid link
    /// inertials, not even the scaled prior's (exit code 1).
    #[error("the identified base parameters give no physically valid link inertials")]
    NoValidInertials,
    /// The simulated excitation run stopped (exit code 1).
    #[error(
        "excitation run: {source} (record so far in {}); the scenario's [controller] must \
         track the designed excitation: tune it, or make the excitation gentler with \
         identification.amplitude and identification.max_velocity",
        record.display()
    )]
    ExcitationDiverged {
        /// The record written up to the failure.
        record: PathBuf,
        /// Why the run stopped.
        #[source]
        source: flexjoint_sim::SimError,
    },
    /// The simulated validation run stopped (exit code 1).
    #[error("validation run: {source}")]
    ValidationDiverged {
        /// Why the run stopped.
        #[source]
        source: flexjoint_sim::SimError,
    },
    /// No identified model file was written because the estimates give no
    /// valid robot; the report was written (exit code 1).
    #[error("{source}; identified.json is written, identified-model.toml is not")]
    ModelNotWritten {
        /// Why the identified robot is not valid.
        #[source]
        source: Box<IdentError>,
    },
    /// An output file could not be written (exit code 1).
    #[error("{}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
}

impl IdentError {
    /// An invalid setting `key` (no file, no value shown).
    #[must_use]
    pub fn invalid(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self::Invalid {
            file: None,
            key: key.into(),
            value: None,
            message: message.into(),
        }
    }

    /// An invalid value, with the file that holds it when known.
    #[must_use]
    pub fn value(file: Option<&str>, e: ValueError) -> Self {
        Self::Invalid {
            file: file.map(str::to_owned),
            key: e.key,
            value: e.value,
            message: e.message,
        }
    }

    /// True for bad input (a setting, a data or model file): exit code 2
    /// in the CLI; false for a failure on valid input or an output that
    /// could not be written (exit code 1).
    #[must_use]
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            Self::Invalid { .. }
                | Self::Io { .. }
                | Self::EmptyFile { .. }
                | Self::MissingColumn { .. }
                | Self::NotANumber { .. }
                | Self::Sampling { .. }
                | Self::NoSamplesLeft { .. }
                | Self::TooFewRows { .. }
                | Self::Model(_)
        )
    }
}

impl From<ValueError> for IdentError {
    fn from(e: ValueError) -> Self {
        Self::value(None, e)
    }
}

/// `<file>: ` for a known file, else nothing.
fn file_prefix(file: Option<&str>) -> String {
    file.map(|f| format!("{f}: ")).unwrap_or_default()
}

/// ` = <value>` for a value shown in a message, else nothing.
fn shown_value(value: Option<&str>) -> String {
    value.map(|v| format!(" = {v}")).unwrap_or_default()
}
