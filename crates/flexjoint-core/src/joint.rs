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
    /// An elastic joint of stiffness `k`, gear ratio `n`, motor inertia
    /// `j` and motor damping `b` (the paper's K, N, J, B).
    #[must_use]
    pub fn elastic(k: f64, n: f64, j: f64, b: f64, friction: Stribeck) -> Self {
        Self {
            transmission: Transmission::Elastic { stiffness: k },
            ..Self::rigid(n, j, b, friction)
        }
    }

    /// A rigid joint driven through a reducer of ratio `n`, with motor
    /// inertia `j` and motor damping `b`.
    #[must_use]
    pub fn rigid(n: f64, j: f64, b: f64, friction: Stribeck) -> Self {
        Self {
            transmission: Transmission::Rigid,
            gear_ratio: n,
            motor_inertia: j,
            motor_damping: b,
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

    /// Spring torque on the link, paper eq. (1):
    ///
    /// ```text
    /// τ_K = K (θ/N − q)
    /// ```
    ///
    /// with the link coordinate `q`, the motor angle `θ`, the gear ratio `N`
    /// and the stiffness `K`; 0 for a rigid joint (whose coupling carries no
    /// spring). The law is linear, so `spring(q̇, θ̇)` is the rate `τ̇_K` and
    /// `spring(q̈, θ̈)` its second derivative. For hot paths: no `Option`,
    /// no allocation; evaluated as `K * (θ / N − q)` in that order.
    #[inline]
    #[must_use]
    pub fn spring(&self, q: f64, theta: f64) -> f64 {
        match self.transmission {
            Transmission::Elastic { stiffness } => stiffness * (theta / self.gear_ratio - q),
            Transmission::Rigid => 0.0,
        }
    }

    /// Energy stored in the spring, `½ K (θ/N − q)²` (0 for a rigid joint).
    #[inline]
    #[must_use]
    pub fn spring_energy(&self, q: f64, theta: f64) -> f64 {
        match self.transmission {
            Transmission::Elastic { stiffness } => {
                let d = self.deflection(q, theta);
                0.5 * stiffness * d * d
            }
            Transmission::Rigid => 0.0,
        }
    }

    /// The motor angle that winds the spring to the link torque
    /// `spring_torque` at the link angle `q`, the inverse of
    /// [`JointParams::spring`] in `θ`:
    ///
    /// ```text
    /// θ = N (q + τ_K / K)          (elastic),    θ = N q    (rigid)
    /// ```
    ///
    /// With `τ_K = G(q)` it is the motor angle at which the spring holds the
    /// link against gravity (the spring equilibrium of eq. 1 at rest). Linear
    /// in `(q, τ_K)`, so it also maps their time derivatives.
    #[inline]
    #[must_use]
    pub fn motor_angle_for(&self, q: f64, spring_torque: f64) -> f64 {
        match self.transmission {
            Transmission::Elastic { stiffness } => {
                self.gear_ratio * (q + spring_torque / stiffness)
            }
            Transmission::Rigid => self.gear_ratio * q,
        }
    }

    /// Joint deflection `θ/N − q`.
    #[inline]
    #[must_use]
    pub fn deflection(&self, q: f64, theta: f64) -> f64 {
        theta / self.gear_ratio - q
    }

    /// A motor-side angle (or velocity, acceleration) seen at the link
    /// through the reducer, `θ/N`.
    #[inline]
    #[must_use]
    pub fn link_side(&self, theta: f64) -> f64 {
        theta / self.gear_ratio
    }

    /// A link-side angle (or velocity, acceleration) seen at the motor,
    /// `N q`: the motor coordinate of a rigid joint, `θ = N q`, `θ̇ = N q̇`.
    #[inline]
    #[must_use]
    pub fn motor_side(&self, q: f64) -> f64 {
        self.gear_ratio * q
    }

    /// A link-side torque seen at the motor through the reducer, `τ_L / N`
    /// (the motor torque that balances it).
    #[inline]
    #[must_use]
    pub fn motor_side_torque(&self, link_torque: f64) -> f64 {
        link_torque / self.gear_ratio
    }

    /// A motor-side torque seen at the link through the reducer, `N u`.
    #[inline]
    #[must_use]
    pub fn link_side_torque(&self, motor_torque: f64) -> f64 {
        self.gear_ratio * motor_torque
    }

    /// Motor acceleration of an elastic joint from the motor equation of
    /// paper eq. (1), `J θ̈ + B θ̇ + τ_K/N = u`:
    ///
    /// ```text
    /// θ̈ = (u − B θ̇ − τ_K/N) / J
    /// ```
    ///
    /// with the net motor torque `u` (command plus disturbances minus motor
    /// friction), the motor velocity `θ̇` and the spring torque `τ_K`
    /// ([`JointParams::spring`]).
    #[inline]
    #[must_use]
    pub fn motor_acceleration(&self, u: f64, thetad: f64, spring: f64) -> f64 {
        (u - self.motor_damping * thetad - spring / self.gear_ratio) / self.motor_inertia
    }

    /// The motor velocity after a step `h` of the motor equation of paper
    /// eq. (1) by semi-implicit Euler, the damping taken implicitly and the
    /// torques held:
    ///
    /// ```text
    /// θ̇⁺ = (θ̇ + h (u − τ_K/N) / J) / (1 + h B / J)
    /// ```
    ///
    /// (symbols as in [`JointParams::motor_acceleration`]). Stable for any
    /// `h` with respect to the damping.
    #[inline]
    #[must_use]
    pub fn motor_velocity_step(&self, thetad: f64, u: f64, spring: f64, h: f64) -> f64 {
        let j = self.motor_inertia;
        let acc = (u - spring / self.gear_ratio) / j;
        (thetad + h * acc) / (1.0 + h * self.motor_damping / j)
    }

    /// Generalized link force of the motor of a rigid joint: its equation
    /// `J θ̈ + B θ̇ = u` with `θ = N q` multiplied by `N` and moved to the
    /// link side, less the reflected inertia term `N² J q̈`:
    ///
    /// ```text
    /// N u − N² B q̇
    /// ```
    #[inline]
    #[must_use]
    pub fn rigid_drive(&self, u: f64, qd: f64) -> f64 {
        self.gear_ratio * u - self.reflected_damping() * qd
    }

    /// The first value outside the documented valid range of joint data
    /// (docs/model.md) as `(field, value, range)`: gear ratio |N| in
    /// [[`GEAR_RATIO_RANGE`]], stiffness in (0, [`MAX_STIFFNESS`]], motor
    /// inertia in (0, [`MAX_MOTOR_INERTIA`]] (or [0, …] for a rigid joint),
    /// motor damping finite and ≥ 0. `None` when every value is in range.
    #[must_use]
    pub fn range_violation(&self) -> Option<(&'static str, f64, &'static str)> {
        let n = self.gear_ratio.abs();
        if !(GEAR_RATIO_RANGE.0..=GEAR_RATIO_RANGE.1).contains(&n) {
            return Some(("gear_ratio", self.gear_ratio, "|N| in [1e-3, 1e6]"));
        }
        let j = self.motor_inertia;
        if let Transmission::Elastic { stiffness } = self.transmission {
            if !(stiffness > 0.0 && stiffness <= MAX_STIFFNESS) {
                return Some(("stiffness", stiffness, "(0, 1e9] N·m/rad or N/m"));
            }
            if !(j > 0.0 && j <= MAX_MOTOR_INERTIA) {
                return Some(("motor_inertia", j, "(0, 1e3] kg·m²"));
            }
        } else if !(0.0..=MAX_MOTOR_INERTIA).contains(&j) {
            return Some(("motor_inertia", j, "[0, 1e3] kg·m² for a rigid joint"));
        }
        if !(self.motor_damping.is_finite() && self.motor_damping >= 0.0) {
            return Some(("motor_damping", self.motor_damping, "finite and >= 0"));
        }
        None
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

    /// Motor inertia reflected to the link side, `N² J` (added to the link
    /// inertia of a rigid joint).
    #[inline]
    #[must_use]
    pub fn reflected_inertia(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.motor_inertia
    }

    /// Motor damping reflected to the link side, `N² B`.
    #[inline]
    #[must_use]
    pub fn reflected_damping(&self) -> f64 {
        self.gear_ratio * self.gear_ratio * self.motor_damping
    }
}

/// Smallest and largest gear ratio |N| of a joint read from a robot file.
pub const GEAR_RATIO_RANGE: (f64, f64) = (1e-3, 1e6);

/// Largest joint stiffness K of a robot file, N·m/rad (N/m for a prismatic
/// joint).
pub const MAX_STIFFNESS: f64 = 1e9;

/// Largest motor inertia J of a robot file, kg·m².
pub const MAX_MOTOR_INERTIA: f64 = 1e3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_of_joint_data() {
        let ok = JointParams::elastic(160.0, 360.0, 1.42e-5, 0.0, Stribeck::none());
        assert_eq!(ok.range_violation(), None);
        assert_eq!(JointParams::direct_drive().range_violation(), None);
        let mut p = ok;
        p.gear_ratio = 1e308;
        assert_eq!(p.range_violation().map(|v| v.0), Some("gear_ratio"));
        p.gear_ratio = -360.0;
        assert_eq!(p.range_violation(), None, "|N| counts");
        p.gear_ratio = 1e-4;
        assert_eq!(p.range_violation().map(|v| v.0), Some("gear_ratio"));
        let mut p = ok;
        p.transmission = Transmission::Elastic { stiffness: 2e9 };
        assert_eq!(p.range_violation().map(|v| v.0), Some("stiffness"));
        let mut p = ok;
        p.motor_inertia = 1e4;
        assert_eq!(p.range_violation().map(|v| v.0), Some("motor_inertia"));
        let mut p = ok;
        p.motor_damping = f64::INFINITY;
        assert_eq!(p.range_violation().map(|v| v.0), Some("motor_damping"));
    }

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

    /// Joint 1 of the reference paper with a motor damping, and a rigid
    /// joint with the same reducer.
    fn joints() -> (JointParams, JointParams) {
        let f = Stribeck::none();
        (
            JointParams::elastic(160.0, 360.0, 1.42e-5, 3.72e-5, f),
            JointParams::rigid(360.0, 1.42e-5, 3.72e-5, f),
        )
    }

    #[test]
    fn spring_is_the_elastic_law_and_zero_when_rigid() {
        let (e, r) = joints();
        for &(q, th) in &[(0.0095, 3.6), (-0.3, 12.0), (1.1, -400.0), (0.0, 0.0)] {
            let want: f64 = 160.0 * (th / 360.0 - q);
            assert_eq!(e.spring(q, th).to_bits(), want.to_bits(), "q={q} θ={th}");
            assert_eq!(Some(e.spring(q, th)), e.spring_torque(q, th));
            assert_eq!(r.spring(q, th), 0.0);
            let d: f64 = th / 360.0 - q;
            assert_eq!(e.spring_energy(q, th), 0.5 * 160.0 * d * d);
            assert_eq!(r.spring_energy(q, th), 0.0);
        }
    }

    #[test]
    fn motor_angle_for_inverts_the_spring() {
        let (e, r) = joints();
        let (q, tk) = (0.2, 7.5);
        let th = e.motor_angle_for(q, tk);
        assert_eq!(th, 360.0 * (q + tk / 160.0));
        assert!((e.spring(q, th) - tk).abs() < 1e-12);
        assert_eq!(r.motor_angle_for(q, tk), 360.0 * q);
    }

    #[test]
    fn transmission_maps_angles_and_torques() {
        let (e, r) = joints();
        assert_eq!(e.link_side(3.6), 3.6 / 360.0);
        assert_eq!(e.motor_side(0.01), 360.0 * 0.01);
        assert_eq!(e.motor_side_torque(9.0), 9.0 / 360.0);
        assert_eq!(e.link_side_torque(0.5), 360.0 * 0.5);
        assert_eq!(r.reflected_inertia(), 360.0 * 360.0 * 1.42e-5);
        assert_eq!(r.reflected_damping(), 360.0 * 360.0 * 3.72e-5);
        let (u, qd) = (0.3, -0.7);
        assert_eq!(
            r.rigid_drive(u, qd),
            360.0 * u - 360.0 * 360.0 * 3.72e-5 * qd
        );
    }

    #[test]
    fn motor_equation_explicit_and_semi_implicit() {
        let (e, _) = joints();
        let (u, thd, tk, h) = (0.05, 120.0, 9.0, 1e-3);
        assert_eq!(
            e.motor_acceleration(u, thd, tk),
            (u - 3.72e-5 * thd - tk / 360.0) / 1.42e-5
        );
        let acc = (u - tk / 360.0) / 1.42e-5;
        assert_eq!(
            e.motor_velocity_step(thd, u, tk, h),
            (thd + h * acc) / (1.0 + h * 3.72e-5 / 1.42e-5)
        );
        // the implicit step solves θ̇⁺ = θ̇ + h (u − B θ̇⁺ − τ_K/N)/J
        let next = e.motor_velocity_step(thd, u, tk, h);
        let residual = next - thd - h * (u - 3.72e-5 * next - tk / 360.0) / 1.42e-5;
        assert!(residual.abs() < 1e-9 * thd.abs(), "{residual}");
    }
}
