use serde::{Deserialize, Serialize};

use crate::Error;

/// Stribeck friction of one joint, paper eq. (2):
///
/// ```text
/// F(v) = (f1 + f2 · exp(−f4 |v|)) · sgn_s(v) + f3 · v
/// ```
///
/// with `v` the link velocity (rad/s or m/s), `f1` the Coulomb level, `f2` the
/// additional break-away (stiction) level, `f3` the viscous coefficient and
/// `f4` the Stribeck decay coefficient (s/rad). The symbols follow the
/// equation, not the paper's prose, which names f3 and f4 the other way round
/// (see docs/paper-notes.md).
///
/// The sign function is regularised, `sgn_s(v) = tanh(v / v_s)` with the
/// smoothing velocity `v_s > 0`, so that `F` is smooth and an ODE integrator
/// keeps its order through velocity reversals. As `v_s → 0` it tends to the
/// discontinuous model. `v_s = 0` selects the exact sign (with `sgn(0) = 0`),
/// for algebraic use such as identification.
///
/// # Example
/// ```
/// use flexjoint_core::Stribeck;
/// // Joint 1 of the paper: F1 = (13.04 + 1.05 e^(−24.6|v|)) sgn(v) + 12.79 v
/// let f = Stribeck::new(13.04, 1.05, 12.79, 24.6, 1e-3)?;
/// let v = 0.5;
/// let exact = (13.04 + 1.05 * (-24.6f64 * v).exp()) + 12.79 * v;
/// assert!((f.force(v) - exact).abs() < 1e-9);
/// assert_eq!(f.force(-v), -f.force(v));
/// # Ok::<(), flexjoint_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Stribeck {
    /// Coulomb level f1 (N·m or N).
    #[serde(default)]
    pub coulomb: f64,
    /// Additional stiction level f2 (N·m or N).
    #[serde(default)]
    pub stiction: f64,
    /// Viscous coefficient f3 (N·m·s/rad or N·s/m).
    #[serde(default)]
    pub viscous: f64,
    /// Stribeck decay coefficient f4 (s/rad or s/m).
    #[serde(default)]
    pub stribeck: f64,
    /// Smoothing velocity v_s of the regularised sign (rad/s or m/s).
    #[serde(default = "Stribeck::default_smoothing")]
    pub smoothing_velocity: f64,
}

impl Default for Stribeck {
    fn default() -> Self {
        Self::none()
    }
}

impl Stribeck {
    /// The smoothing velocity used when a file does not give one: 1e-3.
    pub const DEFAULT_SMOOTHING: f64 = 1e-3;

    fn default_smoothing() -> f64 {
        Self::DEFAULT_SMOOTHING
    }

    /// No friction at all.
    #[must_use]
    pub const fn none() -> Self {
        Self {
            coulomb: 0.0,
            stiction: 0.0,
            viscous: 0.0,
            stribeck: 0.0,
            smoothing_velocity: Self::DEFAULT_SMOOTHING,
        }
    }

    /// Builds and validates a friction model (arguments in the order of the
    /// struct fields: f1, f2, f3, f4, v_s).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if any coefficient is negative or not finite.
    pub fn new(
        coulomb: f64,
        stiction: f64,
        viscous: f64,
        stribeck: f64,
        smoothing_velocity: f64,
    ) -> Result<Self, Error> {
        let f = Self {
            coulomb,
            stiction,
            viscous,
            stribeck,
            smoothing_velocity,
        };
        f.validate("friction")?;
        Ok(f)
    }

    /// Checks that every coefficient is finite and non-negative; `context`
    /// prefixes the parameter names in the error.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending coefficient.
    pub fn validate(&self, context: &str) -> Result<(), Error> {
        for (name, v) in [
            ("coulomb", self.coulomb),
            ("stiction", self.stiction),
            ("viscous", self.viscous),
            ("stribeck", self.stribeck),
            ("smoothing_velocity", self.smoothing_velocity),
        ] {
            Error::check_non_negative(&format!("{context}.{name}"), v)?;
        }
        Ok(())
    }

    /// True when every coefficient that produces a force is zero.
    #[must_use]
    pub fn is_zero(&self) -> bool {
        self.coulomb == 0.0 && self.stiction == 0.0 && self.viscous == 0.0
    }

    /// The regularised sign `tanh(v / v_s)`, or the exact sign when `v_s = 0`.
    #[inline]
    #[must_use]
    pub fn smooth_sign(&self, v: f64) -> f64 {
        if self.smoothing_velocity > 0.0 {
            (v / self.smoothing_velocity).tanh()
        } else if v > 0.0 {
            1.0
        } else if v < 0.0 {
            -1.0
        } else {
            0.0
        }
    }

    /// Friction force or torque `F(v)` of eq. (2) with the regularised sign.
    #[inline]
    #[must_use]
    pub fn force(&self, v: f64) -> f64 {
        (self.coulomb + self.stiction * (-self.stribeck * v.abs()).exp()) * self.smooth_sign(v)
            + self.viscous * v
    }

    /// Derivative `dF/dv`, for linearisation (Luenberger, EKF) and implicit
    /// integration. With `v_s = 0` the sign is treated as locally constant.
    #[must_use]
    pub fn derivative(&self, v: f64) -> f64 {
        let level = self.coulomb + self.stiction * (-self.stribeck * v.abs()).exp();
        let dlevel = -self.stribeck * self.stiction * (-self.stribeck * v.abs()).exp() * v.signum();
        let s = self.smooth_sign(v);
        let ds = if self.smoothing_velocity > 0.0 {
            (1.0 - s * s) / self.smoothing_velocity
        } else {
            0.0
        };
        level * ds + dlevel * s + self.viscous
    }
}

/// Motor-side Coulomb friction torque of one joint,
///
/// ```text
/// τ_fm = f_c tanh(θ̇ / v_m)
/// ```
///
/// with the level `f_c ≥ 0` (N·m), the motor velocity `θ̇` (rad/s) and the
/// smoothing velocity `v_m > 0` (rad/s): the wave-generator and bearing
/// friction that paper eq. (1) leaves out, subtracted from the motor torque
/// by the plants that model it. Exactly 0 when `f_c = 0` (whatever `v_m`).
/// Settings are checked by [`check_motor_friction`].
#[inline]
#[must_use]
pub fn motor_coulomb_friction(level: f64, smoothing: f64, thetad: f64) -> f64 {
    if level == 0.0 {
        0.0
    } else {
        level * (thetad / smoothing).tanh()
    }
}

/// Checks the settings of a motor-side Coulomb friction
/// `f_c,i tanh(θ̇_i / v_m,i)` for the joints `names`: one level `f_c ≥ 0`
/// (N·m) and one smoothing velocity `v_m > 0` (rad/s) per joint. Shared by
/// the plants that model it.
///
/// # Errors
/// [`Error::DimensionMismatch`] for wrong lengths,
/// [`Error::InvalidParameter`] for a negative level or a smoothing velocity
/// that is not positive, naming the joint.
pub fn check_motor_friction(
    names: &[String],
    coulomb: &nalgebra::DVector<f64>,
    smoothing: &nalgebra::DVector<f64>,
) -> Result<(), Error> {
    let n = names.len();
    Error::check_len("motor coulomb friction", n, coulomb.len())?;
    Error::check_len("motor smoothing velocity", n, smoothing.len())?;
    for (i, joint) in names.iter().enumerate() {
        Error::check_non_negative(&format!("joint {joint}: motor coulomb"), coulomb[i])?;
        Error::check_positive(
            &format!("joint {joint}: motor smoothing velocity"),
            smoothing[i],
        )?;
    }
    Ok(())
}

/// The motor-side Coulomb friction of every joint of a plant,
/// `f_c,i tanh(θ̇_i / v_m,i)` ([`motor_coulomb_friction`]): levels `f_c`
/// (N·m) and smoothing velocities `v_m` (rad/s). Zero by default.
#[derive(Debug, Clone, PartialEq)]
pub struct MotorFriction {
    /// Levels `f_c,i ≥ 0`, N·m.
    pub coulomb: nalgebra::DVector<f64>,
    /// Smoothing velocities `v_m,i > 0`, rad/s.
    pub smoothing: nalgebra::DVector<f64>,
}

impl MotorFriction {
    /// No motor friction on `n` joints (`f_c = 0`, `v_m = 1`).
    #[must_use]
    pub fn none(n: usize) -> Self {
        Self {
            coulomb: nalgebra::DVector::zeros(n),
            smoothing: nalgebra::DVector::from_element(n, 1.0),
        }
    }

    /// Sets the levels and smoothing velocities of the joints `names`.
    ///
    /// # Errors
    /// As [`check_motor_friction`]; nothing is changed then.
    pub fn set(
        &mut self,
        names: &[String],
        coulomb: &nalgebra::DVector<f64>,
        smoothing: &nalgebra::DVector<f64>,
    ) -> Result<(), Error> {
        check_motor_friction(names, coulomb, smoothing)?;
        self.coulomb.copy_from(coulomb);
        self.smoothing.copy_from(smoothing);
        Ok(())
    }

    /// The friction torque of joint `i` at motor velocity `thetad`.
    #[inline]
    #[must_use]
    pub fn torque(&self, i: usize, thetad: f64) -> f64 {
        motor_coulomb_friction(self.coulomb[i], self.smoothing[i], thetad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint1() -> Stribeck {
        Stribeck::new(13.04, 1.05, 12.79, 24.6, 1e-3).unwrap()
    }

    #[test]
    fn matches_equation_two_away_from_zero() {
        let f = joint1();
        for &v in &[0.05_f64, 0.3, 1.0, 4.0] {
            let exact = 13.04 + 1.05 * (-24.6 * v).exp() + 12.79 * v;
            assert!((f.force(v) - exact).abs() < 1e-9 * exact, "v = {v}");
            assert!((f.force(-v) + exact).abs() < 1e-9 * exact);
        }
        assert_eq!(f.force(0.0), 0.0);
    }

    #[test]
    fn break_away_level_is_coulomb_plus_stiction() {
        // with a narrow smoothing band, the force just above it is f1 + f2
        let f = Stribeck::new(13.04, 1.05, 12.79, 24.6, 1e-6).unwrap();
        let v = 20.0 * f.smoothing_velocity;
        assert!((f.force(v) - (13.04 + 1.05)).abs() < 2e-3, "{}", f.force(v));
        // and far above the Stribeck decay it is the Coulomb level plus viscous
        let v = 1.0;
        assert!((f.force(v) - (13.04 + 12.79)).abs() < 1e-9);
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let f = joint1();
        for &v in &[-1.3, -0.2, -2e-3, 5e-4, 0.01, 0.7] {
            let h = 1e-7;
            let fd = (f.force(v + h) - f.force(v - h)) / (2.0 * h);
            let d = f.derivative(v);
            assert!(
                (fd - d).abs() < 1e-5 * d.abs().max(1.0),
                "v={v}: {fd} vs {d}"
            );
        }
    }

    #[test]
    fn dissipates_power() {
        let f = joint1();
        for i in -50..=50 {
            let v = f64::from(i) * 0.03;
            assert!(f.force(v) * v >= 0.0);
        }
    }

    #[test]
    fn rejects_negative_coefficients() {
        assert!(Stribeck::new(-1.0, 0.0, 0.0, 0.0, 1e-3).is_err());
        assert!(Stribeck::new(1.0, 0.0, f64::INFINITY, 0.0, 1e-3).is_err());
        assert!(Stribeck::new(1.0, 0.0, 0.0, 0.0, -1e-3).is_err());
    }

    #[test]
    fn motor_coulomb_friction_is_the_smoothed_level() {
        for &thd in &[-300.0, -1.0, -1e-3, 0.0, 2e-3, 4.0, 250.0] {
            let want = 0.02 * (thd / 5.0_f64).tanh();
            assert_eq!(motor_coulomb_friction(0.02, 5.0, thd), want, "θ̇ = {thd}");
        }
        // no level: exactly zero, even for a smoothing velocity of zero
        assert_eq!(motor_coulomb_friction(0.0, 0.0, 3.0), 0.0);
        assert_eq!(motor_coulomb_friction(0.0, 5.0, -3.0), 0.0);
    }

    #[test]
    fn exact_sign_when_smoothing_is_zero() {
        let f = Stribeck::new(2.0, 0.0, 0.0, 0.0, 0.0).unwrap();
        assert_eq!(f.force(1e-12), 2.0);
        assert_eq!(f.force(-1e-12), -2.0);
        assert_eq!(f.force(0.0), 0.0);
    }
}
