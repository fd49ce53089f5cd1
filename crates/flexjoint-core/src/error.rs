use std::borrow::Cow;

use thiserror::Error as ThisError;

/// `text` with its control characters (line breaks, tabs, NUL, escape, …)
/// and the Unicode line and paragraph separators written as Rust escapes
/// (`\n`, `\r`, `\t`, `\u{0}`): names, values and file paths taken from
/// user input stay on the one line of the message that shows them. Text
/// without such characters is returned as it is.
///
/// ```
/// assert_eq!(flexjoint_core::escape_controls("link\narm"), "link\\narm");
/// assert_eq!(flexjoint_core::escape_controls("q1"), "q1");
/// ```
#[must_use]
pub fn escape_controls(text: &str) -> Cow<'_, str> {
    let breaks = |c: char| c.is_control() || c == '\u{2028}' || c == '\u{2029}';
    if !text.chars().any(breaks) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if breaks(c) {
            out.extend(c.escape_default());
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// Errors raised by components built on the core traits.
///
/// Messages are lowercase, without a trailing period, and carry the offending
/// value so that they can be shown to a user as one line (control characters
/// of names and messages are escaped, see [`escape_controls`]).
#[derive(Debug, Clone, PartialEq, ThisError)]
#[non_exhaustive]
pub enum Error {
    /// A vector or matrix had the wrong length.
    #[error("{}: expected {expected} values, got {got}", escape_controls(what))]
    DimensionMismatch {
        /// What was being checked, e.g. `"torque"`.
        what: String,
        /// The required length.
        expected: usize,
        /// The length that was passed.
        got: usize,
    },
    /// A parameter was outside its valid range.
    #[error("{} = {value}: {}", escape_controls(name), escape_controls(reason))]
    InvalidParameter {
        /// Full name of the parameter, e.g. `"joint q1: stiffness"`.
        name: String,
        /// The rejected value.
        value: f64,
        /// Why it was rejected, e.g. `"must be positive"`.
        reason: String,
    },
    /// A simulation or estimate left the finite or configured range.
    #[error(
        "diverged at t = {time} s: {} of joint {} = {value}",
        escape_controls(quantity),
        escape_controls(joint)
    )]
    Diverged {
        /// Simulated time of the failure, s.
        time: f64,
        /// Joint name (or index as text).
        joint: String,
        /// Which quantity, e.g. `"q"` or `"theta_dot"`.
        quantity: String,
        /// The offending value (NaN, ±inf or beyond the bound).
        value: f64,
    },
    /// Any other invalid configuration.
    #[error("{}", escape_controls(.0))]
    Invalid(String),
}

impl Error {
    /// Checks that `got == expected`, naming `what` otherwise.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] when the lengths differ.
    pub fn check_len(what: &str, expected: usize, got: usize) -> Result<(), Error> {
        if expected == got {
            Ok(())
        } else {
            Err(Error::DimensionMismatch {
                what: what.to_owned(),
                expected,
                got,
            })
        }
    }

    /// Checks that `value` is finite and strictly positive.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] otherwise.
    pub fn check_positive(name: &str, value: f64) -> Result<(), Error> {
        if value.is_finite() && value > 0.0 {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name: name.to_owned(),
                value,
                reason: "must be a finite positive number".to_owned(),
            })
        }
    }

    /// Checks that `value` is finite and not negative.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] otherwise.
    pub fn check_non_negative(name: &str, value: f64) -> Result<(), Error> {
        if value.is_finite() && value >= 0.0 {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name: name.to_owned(),
                value,
                reason: "must be a finite number >= 0".to_owned(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_the_value() {
        let e = Error::check_positive("joint q1: stiffness", -3.0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joint q1: stiffness = -3: must be a finite positive number"
        );
        let e = Error::check_len("torque", 3, 2).unwrap_err();
        assert_eq!(e.to_string(), "torque: expected 3 values, got 2");
        assert!(Error::check_positive("x", f64::NAN).is_err());
        assert!(Error::check_non_negative("x", 0.0).is_ok());
        assert!(Error::check_non_negative("x", -1e-300).is_err());
    }

    #[test]
    fn error_is_send_sync() {
        fn assert_send_sync<T: Send + Sync + 'static>() {}
        assert_send_sync::<Error>();
    }
}
