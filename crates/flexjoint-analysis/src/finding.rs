//! What an analysis reports: a severity, a topic and a one-line message.

use std::fmt;

use serde::Serialize;

/// How serious a [`Finding`] is; ordered `Info < Warning < Error`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Severity {
    /// A number worth knowing.
    Info,
    /// Likely to degrade the run or to violate a design assumption.
    Warning,
    /// The run, as configured, is expected to fail or to be meaningless.
    Error,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.pad(match self {
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        })
    }
}

/// One result of an analysis: a severity, a topic (one of the `Finding::*`
/// constants) and a one-line message with the numbers behind it.
///
/// `Display` prints `severity [topic] message` with the severity padded to
/// seven characters, e.g.
/// `error   [discrete-stability] spectral radius 1.37 > 1 at 1000 Hz: ...`.
///
/// # Example
/// ```
/// use flexjoint_analysis::{has_errors, Finding};
/// let f = Finding::warning(Finding::SATURATION, "j1: near the limit");
/// assert_eq!(f.to_string(), "warning [saturation] j1: near the limit");
/// assert!(!has_errors(&[f]));
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Finding {
    /// How serious it is.
    pub severity: Severity,
    /// What it is about, e.g. [`Finding::DISCRETE_STABILITY`].
    pub topic: &'static str,
    /// One line, with the numbers.
    pub message: String,
}

impl Finding {
    /// Continuous-time closed-loop eigenvalues of `A + B K` at `t = 0`,
    /// `A = ∂f/∂x`, `B = ∂f/∂τ`, `K = ∂κ/∂x`.
    pub const EIGENVALUES: &'static str = "eigenvalues";
    /// Elastic mode `ω_f,i = √(K_i (1/M_ii + 1/(N_i² J_i)))` against the
    /// controller bandwidth.
    pub const TIME_SCALE: &'static str = "time-scale";
    /// The documented design conditions of the adaptive law and of the
    /// composite control, per joint over the workspace: slow
    /// bandwidths against `ω_f/5`, the boundary-layer damping ratio `ζ_f` in
    /// `[0.5, 1]` and the sampling rule `2 ζ_f ω_f T ≤ 0.5`
    /// (docs/controllers.md).
    pub const DESIGN: &'static str = "design-conditions";
    /// Spectral radius of the sampled loop map `Φ + Γ K`, `Φ = e^{A T}`,
    /// `Γ = ∫₀ᵀ e^{A s} ds B`.
    pub const DISCRETE_STABILITY: &'static str = "discrete-stability";
    /// Stability of the integrator step, `|R(λ h)| ≤ 1`.
    pub const INTEGRATOR: &'static str = "integrator";
    /// Observer gains (Routh–Hurwitz, [`hurwitz`](crate::hurwitz), ε > 0),
    /// the sampled correction chains at the control rate and the spectral
    /// radius of the observer's linearised error map.
    pub const OBSERVER: &'static str = "observer";
    /// Motor torque `G_i(q0)/N_i` against `actuators.max_torque`.
    pub const GRAVITY_TORQUE: &'static str = "gravity-torque";
    /// Tomei's set-point condition `min_i K_i N_i² k_p,i/(K_i + N_i² k_p,i) > α`,
    /// `α = max_q ‖∂G/∂q‖₂`.
    pub const TOMEI: &'static str = "tomei";
    /// Encoder resolutions.
    pub const ENCODERS: &'static str = "encoders";
    /// The first command `|τ_i(0)|` against `actuators.max_torque` (the
    /// linear analysis assumes the loop is not saturated).
    pub const SATURATION: &'static str = "saturation";
    /// The linearisation itself failed (non-finite torque, singular mass
    /// matrix); the analyses that need it are skipped.
    pub const LINEARISATION: &'static str = "linearisation";

    /// A finding of `severity` about `topic`.
    pub fn new(severity: Severity, topic: &'static str, message: impl Into<String>) -> Self {
        Self {
            severity,
            topic,
            message: message.into(),
        }
    }

    /// A [`Severity::Info`] finding.
    pub fn info(topic: &'static str, message: impl Into<String>) -> Self {
        Self::new(Severity::Info, topic, message)
    }

    /// A [`Severity::Warning`] finding.
    pub fn warning(topic: &'static str, message: impl Into<String>) -> Self {
        Self::new(Severity::Warning, topic, message)
    }

    /// A [`Severity::Error`] finding.
    pub fn error(topic: &'static str, message: impl Into<String>) -> Self {
        Self::new(Severity::Error, topic, message)
    }
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:<7} [{}] {}", self.severity, self.topic, self.message)
    }
}

/// True when any finding has [`Severity::Error`]:
/// `∃ f ∈ findings : f.severity = Error`.
#[must_use]
pub fn has_errors(findings: &[Finding]) -> bool {
    findings.iter().any(|f| f.severity == Severity::Error)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn severities_order_and_print_padded() {
        assert!(Severity::Info < Severity::Warning && Severity::Warning < Severity::Error);
        let e = Finding::error(Finding::TOMEI, "x");
        assert_eq!(e.to_string(), "error   [tomei] x");
        assert!(has_errors(&[Finding::info(Finding::ENCODERS, "y"), e]));
        assert!(!has_errors(&[]));
    }
}
