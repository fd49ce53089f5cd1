use serde::{Deserialize, Serialize};

use crate::{Error, Stribeck};

/// How a motor is coupled to its link.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Transmission {
    /// A spring of stiffness `K` (N·m/rad, or N/m for a prismatic joint)
    /// between the reducer output `θ/N` and the link `q`: the spring torque on
    /// the link is `K (θ/N − q)` and the motor is loaded by `K (θ/N − q) / N`.
    Elastic {
        /// Joint stiffness K.
        stiffness: f64,
    },
    /// No elasticity: `θ = N q` at all times. A rigid joint is handled by the
    /// rigid model (the motor inertia `N² J` is added to the link inertia), not
    /// by a very large `K`.
    Rigid,
}

/// Transmission and friction data of one joint.
///
/// Conventions (docs/model.md): link side `q`, motor side `θ` (the motor
/// angle, not divided by `N`), spring torque `K (θ/N − q)`, motor equation
/// `J θ̈ + B θ̇ + K (θ/N − q)/N = τ` (paper eq. 1).
///
/// # Example
/// ```
/// use flexjoint_core::{JointParams, Stribeck};
/// // joint 1 of the reference paper
/// let p = JointParams::elastic(160.0, 360.0, 1.42e-5, 3.72e-5, Stribeck::none());
/// p.validate("q1")?;
/// // spring torque for a motor angle of 3.6 rad and a link angle of 0.0095 rad
/// let tau_k = p.spring_torque(0.0095, 3.6).unwrap();
/// assert!((tau_k - 160.0 * (3.6 / 360.0 - 0.0095)).abs() < 1e-12);
/// # Ok::<(), flexjoint_core::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointParams {
    /// Elastic or rigid coupling.
    pub transmission: Transmission,
    /// Gear ratio N = motor angle / link angle (for a prismatic joint, rad/m).
    pub gear_ratio: f64,
    /// Motor (rotor) inertia J, kg·m².
    pub motor_inertia: f64,
    /// Motor viscous damping B, N·m·s/rad.
    pub motor_damping: f64,
    /// Link-side friction F(q̇), paper eq. (2).
    pub friction: Stribeck,
}

impl JointParams {
    /// An elastic joint.
    #[must_use]
    pub fn elastic(
        stiffness: f64,
        gear_ratio: f64,
        motor_inertia: f64,
        motor_damping: f64,
        friction: Stribeck,
    ) -> Self {
        Self {
            transmission: Transmission::Elastic { stiffness },
            gear_ratio,
            motor_inertia,
            motor_damping,
            friction,
        }
    }

    /// A rigid joint driven through a reducer of ratio `gear_ratio`.
    #[must_use]
    pub fn rigid(
        gear_ratio: f64,
        motor_inertia: f64,
        motor_damping: f64,
        friction: Stribeck,
    ) -> Self {
        Self {
            transmission: Transmission::Rigid,
            gear_ratio,
            motor_inertia,
            motor_damping,
            friction,
        }
    }

    /// A rigid, direct-drive joint without motor inertia, damping or friction:
    /// what a joint is when a robot file gives it no transmission data.
    #[must_use]
    pub fn direct_drive() -> Self {
        Self::rigid(1.0, 0.0, 0.0, Stribeck::none())
    }

    /// Stiffness K, or `None` for a rigid joint.
    #[must_use]
    pub fn stiffness(&self) -> Option<f64> {
        match self.transmission {
            Transmission::Elastic { stiffness } => Some(stiffness),
            Transmission::Rigid => None,
        }
    }

    /// True for an elastic joint.
    #[must_use]
    pub fn is_elastic(&self) -> bool {
        matches!(self.transmission, Transmission::Elastic { .. })
    }

    /// Spring torque on the link `K (θ/N − q)`, `None` for a rigid joint.
    #[inline]
    #[must_use]
    pub fn spring_torque(&self, q: f64, theta: f64) -> Option<f64> {
        self.stiffness().map(|k| k * (theta / self.gear_ratio - q))
    }

    /// Joint deflection `θ/N − q`.
    #[inline]
    #[must_use]
    pub fn deflection(&self, q: f64, theta: f64) -> f64 {
        theta / self.gear_ratio - q
    }

    /// Checks K > 0 (elastic joints), N > 0, J > 0 for elastic joints and
    /// J ≥ 0 for rigid ones, B ≥ 0 and the friction coefficients; `joint`
    /// names the joint in the error.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the first offending value.
    pub fn validate(&self, joint: &str) -> Result<(), Error> {
        if let Transmission::Elastic { stiffness } = self.transmission {
            Error::check_positive(&format!("joint {joint}: stiffness"), stiffness)?;
            Error::check_positive(&format!("joint {joint}: motor_inertia"), self.motor_inertia)?;
        } else {
            Error::check_non_negative(
                &format!("joint {joint}: motor_inertia"),
                self.motor_inertia,
            )?;
        }
        Error::check_positive(&format!("joint {joint}: gear_ratio"), self.gear_ratio)?;
        Error::check_non_negative(&format!("joint {joint}: motor_damping"), self.motor_damping)?;
        self.friction.validate(&format!("joint {joint}: friction"))
    }

    /// Motor inertia reflected to the link side, `N² J`.
    #[must_use]
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.motor_inertia
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_joint_and_value() {
        let p = JointParams::elastic(0.0, 360.0, 1e-5, 0.0, Stribeck::none());
        let e = p.validate("q1").unwrap_err().to_string();
        assert!(
            e.contains("joint q1: stiffness") && e.contains("= 0"),
            "{e}"
        );
        let p = JointParams::elastic(10.0, -1.0, 1e-5, 0.0, Stribeck::none());
        assert!(p
            .validate("q2")
            .unwrap_err()
            .to_string()
            .contains("gear_ratio"));
        let p = JointParams::elastic(10.0, 1.0, 0.0, 0.0, Stribeck::none());
        assert!(p
            .validate("q2")
            .unwrap_err()
            .to_string()
            .contains("motor_inertia"));
        assert!(JointParams::direct_drive().validate("x").is_ok());
    }

    #[test]
    fn spring_convention() {
        let p = JointParams::elastic(100.0, 10.0, 1e-4, 0.0, Stribeck::none());
        // motor ahead of the link: positive torque on the link
        assert!(p.spring_torque(0.0, 1.0).unwrap() > 0.0);
        assert!((p.deflection(0.05, 1.0) - 0.05).abs() < 1e-15);
        assert_eq!(JointParams::direct_drive().spring_torque(0.0, 1.0), None);
        assert!((p.reflected_inertia() - 1e-2).abs() < 1e-15);
    }
}
