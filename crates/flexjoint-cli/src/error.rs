//! The error type of the command-line tool and its exit codes.

use std::fmt;

/// Why a subcommand failed. [`Display`](fmt::Display) gives the one-line
/// message printed after `error: `.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CliError {
    /// Bad user input (file, option value): exit code 2, like clap's own
    /// usage errors.
    Input(String),
    /// A failure while computing on valid input: exit code 1.
    Runtime(String),
    /// A run stopped by SIGINT or SIGTERM after writing its partial
    /// outputs: exit code 1, the message printed as it is (no `error: `).
    Interrupted(String),
}

impl CliError {
    /// Exit code for this error: 2 for bad input, 1 for a runtime failure.
    #[must_use]
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Input(_) => 2,
            Self::Runtime(_) | Self::Interrupted(_) => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let msg = match self {
            Self::Input(m) | Self::Runtime(m) | Self::Interrupted(m) => m,
        };
        // Always one line, whatever a library put into the message.
        let mut first = true;
        for word in msg.split_whitespace() {
            if !first {
                f.write_str(" ")?;
            }
            f.write_str(word)?;
            first = false;
        }
        Ok(())
    }
}

impl std::error::Error for CliError {}

impl From<flexjoint_model::ModelError> for CliError {
    /// Errors of the model crate on the dynamics calls: the inputs were
    /// validated before, so what is left is a runtime failure.
    fn from(e: flexjoint_model::ModelError) -> Self {
        Self::Runtime(e.to_string())
    }
}
