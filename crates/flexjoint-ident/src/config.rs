//! The settings of an identification: excitation design, data treatment
//! and fit, as the `[identification]` table of a scenario file.

use std::path::PathBuf;

use flexjoint_model::{JointKind, Model, PerJoint, ValueError};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::excitation::ExcitationBounds;
use crate::IdentError;

/// How `flexjoint identify` excites the robot, treats the data and fits
/// the parameters (defaults in brackets). The excitation is a finite
/// Fourier series (the `fourier` trajectory of a scenario) whose coefficients are
/// chosen to minimise the condition number of the stacked regressor; the
/// scenario's own `[trajectory]` is the validation trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationConfig {
    /// Harmonics per joint `L` \[5\].
    #[serde(default = "default_harmonics")]
    pub harmonics: usize,
    /// Base frequency `ω_f / 2π` of the excitation, Hz \[0.1\].
    #[serde(default = "default_base_frequency")]
    pub base_frequency_hz: f64,
    /// Excitation periods simulated; the first is discarded as transient \[3\].
    #[serde(default = "default_periods")]
    pub periods: usize,
    /// Centre of the excitation per joint (default: the middle of the URDF
    /// position limits, 0 for unlimited joints).
    #[serde(default)]
    pub centre: Option<PerJoint>,
    /// Half-range of the excitation per joint, rad or m (default: 0.8 of
    /// the half-range of the URDF limits; 1 rad for unlimited joints).
    #[serde(default)]
    pub amplitude: Option<PerJoint>,
    /// Velocity bound of the excitation per joint (default: 0.8 of the URDF
    /// velocity limit; 2 rad/s or 0.2 m/s when absent).
    #[serde(default)]
    pub max_velocity: Option<PerJoint>,
    /// Joints to hold still at their centre (for tests of unidentifiable
    /// excitation) \[none\].
    #[serde(default)]
    pub hold: Vec<String>,
    /// Iterations of the coefficient search \[3000\].
    #[serde(default = "default_design_iterations")]
    pub design_iterations: usize,
    /// Seed of the coefficient search \[1\].
    #[serde(default = "default_design_seed")]
    pub design_seed: u64,
    /// Cut-off of the zero-phase low-pass filter applied to the positions
    /// before differentiation and to the regressor columns and torques
    /// before decimation, Hz; below the Nyquist frequency after decimation
    /// \[30\].
    #[serde(default = "default_cutoff")]
    pub cutoff_hz: f64,
    /// Keep every `decimation`-th filtered sample in the regression \[10\].
    #[serde(default = "default_decimation")]
    pub decimation: usize,
    /// Least squares `"ols"` or weighted `"wls"` (per-joint weights from
    /// the residual variance of a first OLS fit) \["wls"\].
    #[serde(default)]
    pub method: FitMethod,
    /// Fit the Stribeck (stiction) term `f_i2 e^(−f_i4 |q̇|)`; without it
    /// the friction model is Coulomb + viscous \[true\].
    #[serde(default = "yes")]
    pub stribeck: bool,
    /// Excitation samples before this time are discarded as transient, s
    /// (default: one excitation period for simulated data, 0 for measured
    /// data).
    #[serde(default)]
    pub skip_s: Option<f64>,
    /// Measured excitation data (a trace.csv: columns t, q, theta, tau per
    /// joint) instead of simulating the excitation.
    #[serde(default)]
    pub data: Option<PathBuf>,
    /// Measured validation data (same format) instead of simulating the
    /// scenario's trajectory; samples before `metrics.after_s` are skipped
    /// in either case.
    #[serde(default)]
    pub validation_data: Option<PathBuf>,
}

/// Least-squares variants of the identification.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FitMethod {
    /// Ordinary least squares.
    Ols,
    /// Weighted least squares, weights `1/σ_i²` per joint (Gautier 1997).
    #[default]
    Wls,
}

fn default_harmonics() -> usize {
    5
}
fn default_base_frequency() -> f64 {
    0.1
}
fn default_periods() -> usize {
    3
}
fn default_design_iterations() -> usize {
    3000
}
fn default_design_seed() -> u64 {
    1
}
fn default_cutoff() -> f64 {
    30.0
}
fn default_decimation() -> usize {
    10
}
fn yes() -> bool {
    true
}

impl Default for IdentificationConfig {
    fn default() -> Self {
        Self {
            harmonics: default_harmonics(),
            base_frequency_hz: default_base_frequency(),
            periods: default_periods(),
            centre: None,
            amplitude: None,
            max_velocity: None,
            hold: Vec::new(),
            design_iterations: default_design_iterations(),
            design_seed: default_design_seed(),
            cutoff_hz: default_cutoff(),
            decimation: default_decimation(),
            method: FitMethod::default(),
            stribeck: true,
            skip_s: None,
            data: None,
            validation_data: None,
        }
    }
}

impl IdentificationConfig {
    /// Checks ranges the schema cannot express.
    ///
    /// # Errors
    /// A [`ValueError`] naming the key (`identification.<name>`) and value.
    pub fn validate(&self) -> Result<(), ValueError> {
        let bad = |k: &str, v: &dyn std::fmt::Display, what: &str| {
            Err(ValueError::with_value(
                format!("identification.{k}"),
                v,
                what,
            ))
        };
        let pos = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                bad(k, &v, "must be positive")
            }
        };
        pos("base_frequency_hz", self.base_frequency_hz)?;
        if let Some(v) = self.skip_s {
            if !(v.is_finite() && v >= 0.0) {
                return bad("skip_s", &v, "must be >= 0");
            }
        }
        pos("cutoff_hz", self.cutoff_hz)?;
        for (k, v) in [
            ("harmonics", self.harmonics),
            ("periods", self.periods),
            ("decimation", self.decimation),
            ("design_iterations", self.design_iterations),
        ] {
            if v == 0 {
                return bad(k, &0, "must be at least 1");
            }
        }
        if self.periods < 2 && self.data.is_none() {
            return bad(
                "periods",
                &self.periods,
                "must be at least 2 (the first is discarded)",
            );
        }
        Ok(())
    }
}

impl IdentificationConfig {
    /// The bounds of the excitation of `model` (joints named `joints`): the
    /// configured centre, amplitude and velocity bound, else from the URDF
    /// limits (see the fields), and the held joints. `source` names the file
    /// in errors.
    ///
    /// # Errors
    /// [`IdentError::Invalid`] naming `source` for a per-joint list of the
    /// wrong length, a range that leaves the URDF limits or an unknown held
    /// joint.
    pub fn excitation_bounds(
        &self,
        model: &Model,
        joints: &[String],
        source: &str,
    ) -> Result<ExcitationBounds, IdentError> {
        let cfg = self;
        let n = joints.len();
        let invalid = |key: &str, message: String| {
            IdentError::value(Some(source), ValueError::new(key, message))
        };
        let expand = |v: &Option<PerJoint>, key: &str| -> Result<Option<Vec<f64>>, IdentError> {
            v.as_ref()
                .map(|p| {
                    p.expand(&format!("identification.{key}"), n)
                        .map_err(|e| IdentError::value(Some(source), e))
                })
                .transpose()
        };
        let centre = expand(&cfg.centre, "centre")?;
        let amplitude = expand(&cfg.amplitude, "amplitude")?;
        let max_velocity = expand(&cfg.max_velocity, "max_velocity")?;
        let mut b = ExcitationBounds {
            centre: DVector::zeros(n),
            amplitude: DVector::zeros(n),
            max_velocity: DVector::zeros(n),
            hold: vec![false; n],
        };
        for (i, body) in model.bodies().iter().enumerate() {
            let l = &body.limits;
            let prismatic = body.kind == JointKind::Prismatic;
            let bounded = l.lower.is_finite() && l.upper.is_finite();
            b.centre[i] = centre.as_ref().map_or_else(
                || {
                    if bounded {
                        0.5 * (l.lower + l.upper)
                    } else {
                        0.0
                    }
                },
                |c| c[i],
            );
            b.amplitude[i] = amplitude.as_ref().map_or_else(
                || {
                    if bounded {
                        0.8 * 0.5 * (l.upper - l.lower)
                    } else if prismatic {
                        0.1
                    } else {
                        1.0
                    }
                },
                |a| a[i],
            );
            b.max_velocity[i] = max_velocity.as_ref().map_or_else(
                || {
                    if l.velocity.is_finite() && l.velocity > 0.0 {
                        0.8 * l.velocity
                    } else if prismatic {
                        0.2
                    } else {
                        2.0
                    }
                },
                |v| v[i],
            );
            if bounded {
                let lo = b.centre[i] - b.amplitude[i];
                let hi = b.centre[i] + b.amplitude[i];
                if lo < l.lower - 1e-12 || hi > l.upper + 1e-12 {
                    return Err(invalid(
                        "identification",
                        format!(
                            "joint {}: centre {} ± amplitude {} leaves the URDF limits [{}, {}]",
                            joints[i], b.centre[i], b.amplitude[i], l.lower, l.upper
                        ),
                    ));
                }
            }
        }
        for h in &cfg.hold {
            let Some(i) = joints.iter().position(|j| j == h) else {
                return Err(invalid(
                    "identification.hold",
                    format!("no joint '{h}' (joints: {})", joints.join(", ")),
                ));
            };
            b.hold[i] = true;
        }
        Ok(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validate_names_the_key_and_the_value() {
        assert!(IdentificationConfig::default().validate().is_ok());
        let e = IdentificationConfig {
            cutoff_hz: -2.0,
            ..IdentificationConfig::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(e.key, "identification.cutoff_hz");
        assert_eq!(e.value.as_deref(), Some("-2"));
        assert_eq!(
            e.to_string(),
            "identification.cutoff_hz = -2: must be positive"
        );
        let e = IdentificationConfig {
            periods: 1,
            ..IdentificationConfig::default()
        }
        .validate()
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "identification.periods = 1: must be at least 2 (the first is discarded)"
        );
    }
}
