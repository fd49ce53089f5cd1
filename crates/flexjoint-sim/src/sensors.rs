//! Encoders and actuator limits.

use flexjoint_core::{Error, FlexState, Measurement};
use flexjoint_model::{JointKind, Model};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use crate::rng::NoiseRng;
use crate::SimError;

/// One encoder's settings.
///
/// A reading is `round((x + n) / r) · r` with `n` Gaussian noise of standard
/// deviation `noise_std` and resolution `r = 2π / counts_per_rev` for
/// angles (`1 / counts_per_m` for a prismatic link). Rounding to the nearest
/// count keeps the quantization error in `[−r/2, r/2]` without bias.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    /// Counts per revolution (0 = no quantization).
    #[serde(default)]
    pub counts_per_rev: u64,
    /// Counts per metre for prismatic links (0 = no quantization).
    #[serde(default)]
    pub counts_per_m: u64,
    /// Standard deviation of additive Gaussian noise (rad, or m).
    #[serde(default)]
    pub noise_std: f64,
}

impl Default for EncoderConfig {
    fn default() -> Self {
        Self {
            counts_per_rev: 0,
            counts_per_m: 0,
            noise_std: 0.0,
        }
    }
}

/// Sensor settings of a run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorConfig {
    /// Link-side encoders (y1).
    #[serde(default)]
    pub link: EncoderConfig,
    /// Motor-side encoders (y2).
    #[serde(default)]
    pub motor: EncoderConfig,
    /// Deliver each reading one control sample late.
    #[serde(default)]
    pub delay_one_sample: bool,
}

impl SensorConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for negative or non-finite noise.
    pub fn validate(&self) -> Result<(), Error> {
        Error::check_non_negative("sensors.link.noise_std", self.link.noise_std)?;
        Error::check_non_negative("sensors.motor.noise_std", self.motor.noise_std)
    }
}

/// Link and motor encoders of every joint, with a seeded noise source.
#[derive(Debug, Clone)]
pub struct Sensors {
    config: SensorConfig,
    link_res: Vec<f64>,
    motor_res: f64,
    rng: NoiseRng,
    seed: u64,
    held: Measurement,
    fresh: Measurement,
    has_held: bool,
}

fn resolution(counts: u64) -> f64 {
    if counts == 0 {
        0.0
    } else {
        #[allow(clippy::cast_precision_loss)]
        let c = counts as f64;
        2.0 * std::f64::consts::PI / c
    }
}

fn quantize(x: f64, res: f64) -> f64 {
    if res > 0.0 {
        (x / res).round() * res
    } else {
        x
    }
}

impl Sensors {
    /// Sensors for `model`'s joints.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for invalid settings.
    pub fn new(model: &Model, config: SensorConfig, seed: u64) -> Result<Self, Error> {
        config.validate()?;
        let link_res = model
            .bodies()
            .iter()
            .map(|b| match b.kind {
                JointKind::Revolute => resolution(config.link.counts_per_rev),
                JointKind::Prismatic => {
                    if config.link.counts_per_m == 0 {
                        0.0
                    } else {
                        #[allow(clippy::cast_precision_loss)]
                        let c = config.link.counts_per_m as f64;
                        1.0 / c
                    }
                }
            })
            .collect();
        let n = model.dof();
        Ok(Self {
            config,
            link_res,
            motor_res: resolution(config.motor.counts_per_rev),
            rng: NoiseRng::new(seed),
            seed,
            held: Measurement::zeros(n),
            fresh: Measurement::zeros(n),
            has_held: false,
        })
    }

    /// Ideal sensors (exact positions, no delay).
    #[must_use]
    pub fn ideal(model: &Model) -> Self {
        Self {
            config: SensorConfig::default(),
            link_res: vec![0.0; model.dof()],
            motor_res: 0.0,
            rng: NoiseRng::new(0),
            seed: 0,
            held: Measurement::zeros(model.dof()),
            fresh: Measurement::zeros(model.dof()),
            has_held: false,
        }
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &SensorConfig {
        &self.config
    }

    /// Link encoder resolution per joint (0 = continuous).
    #[must_use]
    pub fn link_resolution(&self) -> &[f64] {
        &self.link_res
    }

    /// Motor encoder resolution, rad (0 = continuous).
    #[must_use]
    pub fn motor_resolution(&self) -> f64 {
        self.motor_res
    }

    /// Restarts the noise sequence and forgets a delayed reading.
    pub fn reset(&mut self) {
        self.rng = NoiseRng::new(self.seed);
        self.has_held = false;
    }

    /// Reads the encoders at time `t` for the true `state` into `out`.
    pub fn measure(&mut self, t: f64, state: &FlexState, out: &mut Measurement) {
        let n = state.dof();
        self.fresh.t = t;
        for i in 0..n {
            let nl = if self.config.link.noise_std > 0.0 {
                self.config.link.noise_std * self.rng.normal()
            } else {
                0.0
            };
            let nm = if self.config.motor.noise_std > 0.0 {
                self.config.motor.noise_std * self.rng.normal()
            } else {
                0.0
            };
            self.fresh.q[i] = quantize(state.q[i] + nl, self.link_res[i]);
            self.fresh.theta[i] = quantize(state.theta[i] + nm, self.motor_res);
        }
        if self.config.delay_one_sample {
            if !self.has_held {
                self.held.copy_from(&self.fresh);
                self.has_held = true;
            }
            out.copy_from(&self.held);
            out.t = t;
            self.held.copy_from(&self.fresh);
        } else {
            out.copy_from(&self.fresh);
        }
    }
}

/// Motor torque and velocity limits, applied to the controller's command.
///
/// Torque saturation clamps `τ_i` to `[−τ_max,i, τ_max,i]`. The velocity
/// limit acts like a drive's speed limiter: when `|θ̇_i| ≥ θ̇_max,i` a torque
/// that would accelerate the motor further is set to zero.
#[derive(Debug, Clone, PartialEq)]
pub struct Actuators {
    /// Torque limits per joint, N·m (∞ = none).
    pub max_torque: DVector<f64>,
    /// Motor velocity limits per joint, rad/s (∞ = none).
    pub max_motor_velocity: DVector<f64>,
}

impl Actuators {
    /// No limits on `dof` joints.
    #[must_use]
    pub fn unlimited(dof: usize) -> Self {
        Self {
            max_torque: DVector::from_element(dof, f64::INFINITY),
            max_motor_velocity: DVector::from_element(dof, f64::INFINITY),
        }
    }

    /// Torque limits `max_torque` (N·m per joint), no velocity limits.
    ///
    /// # Errors
    /// [`SimError::Config`] when a limit is NaN or not positive (use ∞ for
    /// none).
    pub fn with_torque_limits(max_torque: DVector<f64>) -> Result<Self, SimError> {
        let n = max_torque.len();
        Self::new(max_torque, DVector::from_element(n, f64::INFINITY))
    }

    /// Motor velocity limits `max_motor_velocity` (rad/s per joint), no
    /// torque limits.
    ///
    /// # Errors
    /// As [`Actuators::with_torque_limits`].
    pub fn with_velocity_limits(max_motor_velocity: DVector<f64>) -> Result<Self, SimError> {
        let n = max_motor_velocity.len();
        Self::new(DVector::from_element(n, f64::INFINITY), max_motor_velocity)
    }

    /// Torque limits `max_torque` (N·m) and motor velocity limits
    /// `max_motor_velocity` (rad/s), one entry per joint each.
    ///
    /// ```
    /// use flexjoint_sim::Actuators;
    /// use nalgebra::dvector;
    ///
    /// let act = Actuators::new(dvector![2.0, 0.5], dvector![300.0, f64::INFINITY])?;
    /// let mut tau = dvector![3.0, -0.1];
    /// assert!(act.apply(&dvector![0.0, 0.0], &mut tau));
    /// assert_eq!(tau, dvector![2.0, -0.1]);
    /// # Ok::<(), flexjoint_sim::SimError>(())
    /// ```
    ///
    /// # Errors
    /// [`SimError::Config`] when the two lengths differ or a limit is NaN
    /// or not positive (use ∞ for none).
    pub fn new(
        max_torque: DVector<f64>,
        max_motor_velocity: DVector<f64>,
    ) -> Result<Self, SimError> {
        let act = Self {
            max_torque,
            max_motor_velocity,
        };
        act.validate()?;
        Ok(act)
    }

    /// Number of joints.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.max_torque.len()
    }

    /// Checks that both limits have the same length and every limit is
    /// positive (∞ = none).
    ///
    /// # Errors
    /// [`SimError::Config`] naming the limit, the joint index and the value.
    pub fn validate(&self) -> Result<(), SimError> {
        if self.max_torque.len() != self.max_motor_velocity.len() {
            return Err(SimError::Config(format!(
                "actuators: max_torque has {} entries, max_motor_velocity {}",
                self.max_torque.len(),
                self.max_motor_velocity.len()
            )));
        }
        for (key, v) in [
            ("max_torque", &self.max_torque),
            ("max_motor_velocity", &self.max_motor_velocity),
        ] {
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| x.is_nan() || **x <= 0.0) {
                return Err(SimError::Config(format!(
                    "actuators: {key}[{i}] = {x} must be positive (inf for no limit)"
                )));
            }
        }
        Ok(())
    }

    /// [`SimError::Config`] unless both limits have `dof` entries.
    pub(crate) fn check_dof(&self, dof: usize) -> Result<(), SimError> {
        if self.max_torque.len() == dof && self.max_motor_velocity.len() == dof {
            Ok(())
        } else {
            Err(SimError::Config(format!(
                "actuators: limits for {} and {} joints, the plant has {dof}",
                self.max_torque.len(),
                self.max_motor_velocity.len()
            )))
        }
    }

    /// Applies the limits to `tau` in place; returns true when any limit acted.
    pub fn apply(&self, thetad: &DVector<f64>, tau: &mut DVector<f64>) -> bool {
        let mut acted = false;
        for i in 0..tau.len() {
            let lim = self.max_torque[i];
            if tau[i] > lim {
                tau[i] = lim;
                acted = true;
            } else if tau[i] < -lim {
                tau[i] = -lim;
                acted = true;
            }
            let vl = self.max_motor_velocity[i];
            if thetad[i].abs() >= vl && tau[i] * thetad[i] > 0.0 {
                tau[i] = 0.0;
                acted = true;
            }
        }
        acted
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Model {
        let urdf = r#"<robot name="r"><link name="b"/>
          <link name="l"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>
          <joint name="j" type="continuous"><parent link="b"/><child link="l"/><axis xyz="0 0 1"/></joint></robot>"#;
        Model::from_urdf_str(urdf, "r.urdf").unwrap()
    }

    #[test]
    fn quantization_error_is_within_half_a_count() {
        let cfg = SensorConfig {
            link: EncoderConfig {
                counts_per_rev: 4096,
                ..EncoderConfig::default()
            },
            motor: EncoderConfig {
                counts_per_rev: 2000,
                ..EncoderConfig::default()
            },
            delay_one_sample: false,
        };
        let mut s = Sensors::new(&model(), cfg, 1).unwrap();
        let mut st = FlexState::zeros(1);
        let mut y = Measurement::zeros(1);
        let r = 2.0 * std::f64::consts::PI / 4096.0;
        for k in 0..1000 {
            st.q[0] = f64::from(k) * 0.001_234;
            st.theta[0] = -f64::from(k) * 0.01;
            s.measure(0.0, &st, &mut y);
            assert!((y.q[0] - st.q[0]).abs() <= 0.5 * r + 1e-15);
            assert!(((y.q[0] / r).round() * r - y.q[0]).abs() < 1e-12);
            assert!((y.theta[0] - st.theta[0]).abs() <= 0.5 * s.motor_resolution() + 1e-15);
        }
    }

    #[test]
    fn noise_is_seeded_and_delay_shifts_by_one_sample() {
        let cfg = SensorConfig {
            link: EncoderConfig {
                noise_std: 1e-3,
                ..EncoderConfig::default()
            },
            delay_one_sample: true,
            ..SensorConfig::default()
        };
        let mut a = Sensors::new(&model(), cfg, 42).unwrap();
        let mut b = Sensors::new(&model(), cfg, 42).unwrap();
        let mut st = FlexState::zeros(1);
        let (mut ya, mut yb) = (Measurement::zeros(1), Measurement::zeros(1));
        let mut prev = f64::NAN;
        for k in 0..20 {
            st.q[0] = f64::from(k);
            a.measure(f64::from(k), &st, &mut ya);
            b.measure(f64::from(k), &st, &mut yb);
            assert_eq!(ya.q[0].to_bits(), yb.q[0].to_bits());
            if k > 0 {
                // the delayed reading is the previous sample's (plus its noise)
                assert!((ya.q[0] - (f64::from(k) - 1.0)).abs() < 0.01);
            }
            if k > 1 {
                assert!((ya.q[0] - prev).abs() > 0.5);
            }
            prev = ya.q[0];
        }
        a.reset();
        st.q[0] = 0.0;
        a.measure(0.0, &st, &mut ya);
        assert!(ya.q[0].abs() < 0.01);
    }

    #[test]
    fn actuator_limits() {
        let mut act = Actuators::unlimited(2);
        act.max_torque[0] = 1.0;
        act.max_motor_velocity[1] = 10.0;
        let mut tau = DVector::from_vec(vec![3.0, 2.0]);
        let thd = DVector::from_vec(vec![0.0, 11.0]);
        assert!(act.apply(&thd, &mut tau));
        assert_eq!(tau[0], 1.0);
        assert_eq!(tau[1], 0.0);
        let mut tau = DVector::from_vec(vec![-0.5, -2.0]);
        assert!(!act.apply(&thd, &mut tau));
        assert_eq!(tau[1], -2.0);
    }

    #[test]
    fn actuator_constructors_match_field_writes() {
        let torque = DVector::from_vec(vec![1.0, f64::INFINITY]);
        let velocity = DVector::from_vec(vec![f64::INFINITY, 10.0]);
        let mut by_hand = Actuators::unlimited(2);
        by_hand.max_torque.copy_from(&torque);
        by_hand.max_motor_velocity.copy_from(&velocity);
        assert_eq!(
            Actuators::new(torque.clone(), velocity.clone()).unwrap(),
            by_hand
        );
        let t = Actuators::with_torque_limits(torque.clone()).unwrap();
        assert_eq!(t.max_torque, torque);
        assert!(t.max_motor_velocity.iter().all(|v| v.is_infinite()));
        let v = Actuators::with_velocity_limits(velocity.clone()).unwrap();
        assert_eq!(v.max_motor_velocity, velocity);
        assert!(v.max_torque.iter().all(|v| v.is_infinite()));
        assert_eq!(v.dof(), 2);
    }

    #[test]
    fn actuator_constructors_reject_bad_limits() {
        let e = Actuators::with_torque_limits(DVector::from_vec(vec![1.0, -2.0])).unwrap_err();
        assert!(e.to_string().contains("max_torque[1] = -2"), "{e}");
        let e = Actuators::with_velocity_limits(DVector::from_vec(vec![f64::NAN])).unwrap_err();
        assert!(e.to_string().contains("max_motor_velocity[0] = NaN"), "{e}");
        let e = Actuators::new(DVector::from_element(2, 1.0), DVector::from_element(3, 1.0))
            .unwrap_err();
        assert!(e.to_string().contains("2 entries"), "{e}");
    }
}
