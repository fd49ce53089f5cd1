//! The scenario file schema.

use std::path::{Path, PathBuf};

use flexjoint_sim::{Bounds, IntegratorConfig, SensorConfig};
use serde::{Deserialize, Serialize};

use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// A scenario: which robot, which components, how long, how measured.
/// Every table rejects unknown keys. Paths are relative to the scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short description shown in plots and the summary.
    #[serde(default)]
    pub name: String,
    /// Robot file (robot TOML or URDF), relative to the scenario file.
    pub robot: PathBuf,
    /// Which plant simulates the robot.
    #[serde(default)]
    pub plant: PlantKind,
    /// Simulated duration, s.
    pub duration: f64,
    /// Control (and sampling) rate, Hz.
    pub control_rate_hz: f64,
    /// Seed of the sensor noise.
    #[serde(default)]
    pub seed: u64,
    /// Integrator of the plant.
    #[serde(default)]
    pub integrator: IntegratorConfig,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialState,
    /// Reference trajectory.
    #[serde(default)]
    pub trajectory: TrajectoryConfig,
    /// Controller.
    pub controller: ControllerConfig,
    /// Observer.
    #[serde(default)]
    pub observer: ObserverConfig,
    /// Encoders.
    #[serde(default)]
    pub sensors: SensorConfig,
    /// Torque and velocity limits.
    #[serde(default)]
    pub actuators: ActuatorConfig,
    /// Errors of the model the controller and observer use.
    #[serde(default)]
    pub mismatch: Mismatch,
    /// Metrics window.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// Divergence bounds.
    #[serde(default)]
    pub bounds: Bounds,
}

/// Plant implementations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    /// The native flexible-joint plant of paper eq. (1).
    #[default]
    Native,
}

/// Initial state: link positions and velocities; the motors start where
/// the springs hold the link against gravity (`θ = N (q + K⁻¹ G(q))`) at
/// rest unless `theta` is given.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// Link positions; defaults to the reference at t = 0.
    pub q: Option<PerJoint>,
    /// Link velocities (default 0).
    pub q_dot: Option<PerJoint>,
    /// Motor positions (default: static equilibrium of the springs).
    pub theta: Option<PerJoint>,
    /// Motor velocities (default `N q̇`).
    pub theta_dot: Option<PerJoint>,
}

/// Reference trajectory kinds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum TrajectoryConfig {
    /// `offset + amplitude · sin(2π f t + phase)`.
    Sinusoid {
        /// Amplitude per joint (rad or m).
        amplitude: PerJoint,
        /// Frequency per joint, Hz.
        frequency_hz: PerJoint,
        /// Phase per joint, rad.
        #[serde(default)]
        phase: PerJoint,
        /// Offset per joint.
        #[serde(default)]
        offset: PerJoint,
    },
    /// Quintic point-to-point motion.
    Quintic {
        /// Start positions (default: zero).
        #[serde(default)]
        start: PerJoint,
        /// Goal positions.
        goal: PerJoint,
        /// Start time, s.
        #[serde(default)]
        t0: f64,
        /// Duration of the motion, s.
        move_duration: f64,
    },
    /// A constant reference.
    Constant {
        /// Positions.
        position: PerJoint,
    },
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        TrajectoryConfig::Constant {
            position: PerJoint::All(0.0),
        }
    }
}

/// Controller kinds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ControllerConfig {
    /// Motor-side PD with gravity compensation (Tomei 1991).
    Pd {
        /// Motor-side proportional gains, N·m/rad.
        kp: PerJoint,
        /// Motor-side derivative gains, N·m·s/rad.
        kd: PerJoint,
        /// Set-point (default) or tracking.
        #[serde(default = "default_pd_mode")]
        mode: flexjoint_control::PdMode,
    },
    /// Open-loop motor torque `offset + amplitude · sin(2π f t + phase)`.
    OpenLoop {
        /// Amplitude per joint, N·m.
        amplitude: PerJoint,
        /// Frequency per joint, Hz.
        frequency_hz: PerJoint,
        /// Phase per joint, rad.
        #[serde(default)]
        phase: PerJoint,
        /// Constant torque per joint, N·m.
        #[serde(default)]
        offset: PerJoint,
        /// Add the model's gravity torque at the measured link position,
        /// `G(y1)/N`, as the paper feeds gravity forward.
        #[serde(default)]
        gravity_feedforward: bool,
    },
}

fn default_pd_mode() -> flexjoint_control::PdMode {
    flexjoint_control::PdMode::SetPoint
}

/// Observer kinds.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ObserverConfig {
    /// No observer: the controller sees the exact plant state (an
    /// idealisation for baselines).
    #[default]
    None,
    /// Backward differences of the encoder readings.
    Difference,
}

/// Actuator limits (∞ when absent).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Motor torque limit, N·m.
    pub max_torque: Option<PerJoint>,
    /// Motor velocity limit, rad/s.
    pub max_motor_velocity: Option<PerJoint>,
}

/// Relative errors, in percent, of the model the controller and observer
/// use: `inertia_percent` scales every link's mass, first moment and
/// rotational inertia (so M and the inertial parameters), `gravity_percent`
/// scales the gravity vector of the controller's model (so G alone),
/// `friction_percent` scales every friction coefficient. The plant keeps
/// the true values.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mismatch {
    /// Inertial error, %.
    #[serde(default)]
    pub inertia_percent: f64,
    /// Gravity error, %.
    #[serde(default)]
    pub gravity_percent: f64,
    /// Friction error, %.
    #[serde(default)]
    pub friction_percent: f64,
}

/// Metrics settings.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsConfig {
    /// Metrics use samples with t ≥ after_s (skips the transient), s.
    #[serde(default)]
    pub after_s: f64,
}

impl Scenario {
    /// Reads a scenario file and applies `--set key=value` overrides
    /// (dotted keys into the TOML tables; values are TOML literals, or
    /// strings when they do not parse as one).
    ///
    /// # Errors
    /// [`ScenarioError::Input`] naming the file and the key or line.
    pub fn from_file(path: &Path, overrides: &[String]) -> Result<(Self, PathBuf), ScenarioError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ScenarioError::Input(format!("{shown}: cannot read file: {e}")))?;
        let s = Self::from_toml_str(&text, &shown, overrides)?;
        Ok((s, path.parent().unwrap_or(Path::new("")).to_path_buf()))
    }

    /// Parses scenario text; `source` names it in errors.
    ///
    /// # Errors
    /// [`ScenarioError::Input`] naming the source and the key or line.
    pub fn from_toml_str(
        text: &str,
        source: &str,
        overrides: &[String],
    ) -> Result<Self, ScenarioError> {
        let mut value: toml::Table = toml::from_str(text).map_err(|e| {
            ScenarioError::Input(format!("{source}: {}", crate::toml_error_line(text, &e)))
        })?;
        for o in overrides {
            apply_override(&mut value, o)
                .map_err(|m| ScenarioError::Input(format!("--set {o}: {m}")))?;
        }
        let s: Scenario = if overrides.is_empty() {
            toml::from_str(text).map_err(|e| {
                ScenarioError::Input(format!("{source}: {}", crate::toml_error_line(text, &e)))
            })?
        } else {
            let merged = toml::to_string(&value)
                .map_err(|e| ScenarioError::Input(format!("{source}: {e}")))?;
            toml::from_str(&merged).map_err(|e| {
                ScenarioError::Input(format!(
                    "{source} (after --set overrides): {}",
                    crate::toml_error_line(&merged, &e)
                ))
            })?
        };
        s.validate(source)?;
        Ok(s)
    }

    /// Checks ranges that the schema cannot express.
    ///
    /// # Errors
    /// [`ScenarioError::Input`] naming the key and value.
    pub fn validate(&self, source: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, v: f64, what: &str| {
            Err(ScenarioError::Input(format!(
                "{source}: {key} = {v}: {what}"
            )))
        };
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return bad(
                "duration",
                self.duration,
                "must be a positive number of seconds",
            );
        }
        if !(self.control_rate_hz.is_finite() && self.control_rate_hz > 0.0) {
            return bad(
                "control_rate_hz",
                self.control_rate_hz,
                "must be a positive rate in Hz",
            );
        }
        if !(self.metrics.after_s.is_finite() && self.metrics.after_s >= 0.0) {
            return bad("metrics.after_s", self.metrics.after_s, "must be >= 0");
        }
        if self.metrics.after_s >= self.duration {
            return bad(
                "metrics.after_s",
                self.metrics.after_s,
                "must be below the duration",
            );
        }
        for (k, v) in [
            ("mismatch.inertia_percent", self.mismatch.inertia_percent),
            ("mismatch.gravity_percent", self.mismatch.gravity_percent),
            ("mismatch.friction_percent", self.mismatch.friction_percent),
        ] {
            if !(v.is_finite() && v > -100.0) {
                return bad(k, v, "must be a finite percentage above -100");
            }
        }
        self.integrator
            .validate()
            .map_err(|e| ScenarioError::Input(format!("{source}: {e}")))?;
        self.sensors
            .validate()
            .map_err(|e| ScenarioError::Input(format!("{source}: {e}")))?;
        if let TrajectoryConfig::Quintic { move_duration, .. } = self.trajectory {
            if !(move_duration.is_finite() && move_duration > 0.0) {
                return bad(
                    "trajectory.move_duration",
                    move_duration,
                    "must be a positive number of seconds",
                );
            }
        }
        Ok(())
    }

    /// Control period `1 / control_rate_hz`, s.
    #[must_use]
    pub fn control_period(&self) -> f64 {
        1.0 / self.control_rate_hz
    }
}

/// Sets `key = value` (dotted key) in a TOML table, creating tables as
/// needed.
fn apply_override(root: &mut toml::Table, assignment: &str) -> Result<(), String> {
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected key=value".to_owned())?;
    let key = key.trim();
    if key.is_empty() {
        return Err("empty key".to_owned());
    }
    let raw = raw.trim();
    let value: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.to_owned())),
        Err(_) => toml::Value::String(raw.to_owned()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut table = root;
    for p in &parts[..parts.len() - 1] {
        let entry = table
            .entry((*p).to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        table = entry
            .as_table_mut()
            .ok_or_else(|| format!("'{p}' is not a table"))?;
    }
    table.insert(parts[parts.len() - 1].to_owned(), value);
    Ok(())
}
