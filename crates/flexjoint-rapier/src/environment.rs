//! The surgical environment: a port (trocar) at the incision and a tissue
//! surface, both fixed, both in contact with the instrument through a
//! compliant (penalty) law.

use flexjoint_model::ValueError;
use rapier3d_f64::parry;
use serde::{Deserialize, Serialize};

use rapier3d_f64::math::{Pose, Rotation, Vector};
use rapier3d_f64::prelude::SharedShape;

use crate::convert;

/// A port (trocar) at the incision: a ring whose hole the instrument shaft
/// passes through. Modelled as `segments` boxes around the axis, so the
/// hole is a regular polygon whose flats are `inner_radius` from the axis.
///
/// Coordinates are in the robot's root (world) frame, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortConfig {
    /// Centre of the ring (the incision; the RCM point for a well-placed
    /// port), m.
    #[serde(default)]
    pub position: [f64; 3],
    /// Direction of the ring's axis (need not be unit length).
    pub axis: [f64; 3],
    /// Displacement of the ring from `position`, m: a misplaced port.
    #[serde(default)]
    pub misalignment: [f64; 3],
    /// Radius of the hole, m.
    pub inner_radius: f64,
    /// Radial width of the ring wall, m (default 5 mm).
    #[serde(default = "default_wall")]
    pub wall: f64,
    /// Axial length of the ring, m.
    pub thickness: f64,
    /// Number of boxes approximating the ring (default 32).
    #[serde(default = "default_segments")]
    pub segments: usize,
    /// Contact stiffness k of the wall, N/m.
    #[serde(default = "default_port_stiffness")]
    pub stiffness: f64,
    /// Contact damping c of the wall, N·s/m.
    #[serde(default = "default_port_damping")]
    pub damping: f64,
}

/// Tissue: a fixed box whose face at `surface` with outward normal `normal`
/// the instrument presses on, with a Kelvin–Voigt penalty law.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TissueConfig {
    /// A point of the tissue surface (the centre of the contact face), m.
    pub surface: [f64; 3],
    /// Outward normal of the surface, pointing out of the tissue (towards
    /// the port); need not be unit length.
    pub normal: [f64; 3],
    /// Half width of the face across the normal, m (default 5 cm).
    #[serde(default = "default_half_width")]
    pub half_width: f64,
    /// Depth of the tissue box along the normal, m (default 5 cm).
    #[serde(default = "default_depth")]
    pub depth: f64,
    /// Contact stiffness k, N/m.
    pub stiffness: f64,
    /// Contact damping c, N·s/m.
    pub damping: f64,
}

/// The `[environment]` of a scenario: optional port and tissue.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentConfig {
    /// The port at the incision.
    pub port: Option<PortConfig>,
    /// The tissue.
    pub tissue: Option<TissueConfig>,
}

fn default_wall() -> f64 {
    5e-3
}
fn default_segments() -> usize {
    32
}
fn default_port_stiffness() -> f64 {
    2.0e3
}
fn default_port_damping() -> f64 {
    5.0
}
fn default_half_width() -> f64 {
    0.05
}
fn default_depth() -> f64 {
    0.05
}

/// Checks one value; the error names the key (under `environment.`) and
/// the value.
fn check(key: &str, v: f64, ok: bool, what: &str) -> Result<(), ValueError> {
    if ok && v.is_finite() {
        Ok(())
    } else {
        Err(ValueError::with_value(
            format!("environment.{key}"),
            v,
            what,
        ))
    }
}

fn check_vec(key: &str, v: &[f64; 3], nonzero: bool) -> Result<(), ValueError> {
    let bad = |what| ValueError::with_value(format!("environment.{key}"), format!("{v:?}"), what);
    if v.iter().any(|x| !x.is_finite()) {
        return Err(bad("must be finite"));
    }
    if nonzero && v.iter().map(|x| x * x).sum::<f64>() < 1e-24 {
        return Err(bad("must not be zero"));
    }
    Ok(())
}

impl EnvironmentConfig {
    /// Checks every value; the message names the key and value.
    ///
    /// # Errors
    /// A [`ValueError`] naming the key and value, displayed as one line
    /// such as `environment.port.inner_radius = -0.001: must be positive (m)`.
    pub fn validate(&self) -> Result<(), ValueError> {
        if let Some(p) = &self.port {
            check_vec("port.position", &p.position, false)?;
            check_vec("port.axis", &p.axis, true)?;
            check_vec("port.misalignment", &p.misalignment, false)?;
            check(
                "port.inner_radius",
                p.inner_radius,
                p.inner_radius > 0.0,
                "must be positive (m)",
            )?;
            check("port.wall", p.wall, p.wall > 0.0, "must be positive (m)")?;
            check(
                "port.thickness",
                p.thickness,
                p.thickness > 0.0,
                "must be positive (m)",
            )?;
            #[allow(clippy::cast_precision_loss)]
            let s = p.segments as f64;
            check(
                "port.segments",
                s,
                (6..=512).contains(&p.segments),
                "must be between 6 and 512",
            )?;
            check(
                "port.stiffness",
                p.stiffness,
                p.stiffness > 0.0,
                "must be positive (N/m)",
            )?;
            check(
                "port.damping",
                p.damping,
                p.damping >= 0.0,
                "must be >= 0 (N·s/m)",
            )?;
        }
        if let Some(t) = &self.tissue {
            check_vec("tissue.surface", &t.surface, false)?;
            check_vec("tissue.normal", &t.normal, true)?;
            check(
                "tissue.half_width",
                t.half_width,
                t.half_width > 0.0,
                "must be positive (m)",
            )?;
            check(
                "tissue.depth",
                t.depth,
                t.depth > 0.0,
                "must be positive (m)",
            )?;
            check(
                "tissue.stiffness",
                t.stiffness,
                t.stiffness > 0.0,
                "must be positive (N/m)",
            )?;
            check(
                "tissue.damping",
                t.damping,
                t.damping >= 0.0,
                "must be >= 0 (N·s/m)",
            )?;
        }
        Ok(())
    }
}

fn v3(a: &[f64; 3]) -> Vector {
    Vector::new(a[0], a[1], a[2])
}

/// A fixed obstacle with its penalty law.
#[derive(Clone)]
pub(crate) struct Obstacle {
    pub pose: Pose,
    pub shape: SharedShape,
    pub stiffness: f64,
    pub damping: f64,
}

impl PortConfig {
    /// The ring as a parry compound in its world pose. Segment `k` is a
    /// box centred at radius `r_i + w/2`, angle `2πk/n`, with half extents
    /// `(w/2, (r_i + w) tan(π/n), h/2)` in the ring frame (z = axis), so the
    /// boxes overlap at the outer corners and their inner faces lie at `r_i`.
    pub(crate) fn obstacle(&self) -> Obstacle {
        let n = self.segments;
        #[allow(clippy::cast_precision_loss)]
        let step = std::f64::consts::TAU / n as f64;
        let w = self.wall;
        let rc = self.inner_radius + 0.5 * w;
        let half_len = (self.inner_radius + w) * (0.5 * step).tan();
        let parts = (0..n)
            .map(|k| {
                #[allow(clippy::cast_precision_loss)]
                let phi = step * k as f64;
                let local = Pose::from_parts(
                    Vector::new(rc * phi.cos(), rc * phi.sin(), 0.0),
                    Rotation::from_rotation_z(phi),
                );
                (
                    local,
                    SharedShape::cuboid(0.5 * w, half_len, 0.5 * self.thickness),
                )
            })
            .collect();
        let centre = v3(&self.position) + v3(&self.misalignment);
        Obstacle {
            pose: Pose::from_parts(centre, convert::z_onto(v3(&self.axis))),
            shape: SharedShape::compound(parts),
            stiffness: self.stiffness,
            damping: self.damping,
        }
    }
}

impl TissueConfig {
    /// The tissue box in its world pose: local z along the outward normal,
    /// the contact face at local `z = +depth/2`.
    pub(crate) fn obstacle(&self) -> Obstacle {
        let n = v3(&self.normal).normalize();
        let centre = v3(&self.surface) - n * (0.5 * self.depth);
        Obstacle {
            pose: Pose::from_parts(centre, convert::z_onto(n)),
            shape: SharedShape::cuboid(self.half_width, self.half_width, 0.5 * self.depth),
            stiffness: self.stiffness,
            damping: self.damping,
        }
    }
}

/// The tissue face as a half-space for the contact query: frame at the
/// surface point, z along the outward normal.
#[derive(Clone)]
pub(crate) struct TissuePlane {
    pub pose: Pose,
    pub inverse: Pose,
    pub half_space: parry::shape::HalfSpace,
    pub half_width: f64,
    pub depth: f64,
}

impl TissuePlane {
    pub(crate) fn new(t: &TissueConfig) -> Self {
        let n = v3(&t.normal).normalize();
        let pose = Pose::from_parts(v3(&t.surface), convert::z_onto(n));
        Self {
            pose,
            inverse: pose.inverse(),
            half_space: parry::shape::HalfSpace::new(Vector::Z),
            half_width: t.half_width,
            depth: t.depth,
        }
    }
}

/// The ideal port for the clearance measurement: a circular hole of radius
/// `r_i` through a slab `|z| ≤ h/2` of the port frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PortGeometry {
    /// World → port frame.
    inverse: Pose,
    pub inner_radius: f64,
    half_thickness: f64,
}

impl PortGeometry {
    pub(crate) fn new(p: &PortConfig) -> Self {
        let o = p.obstacle();
        Self {
            inverse: o.pose.inverse(),
            inner_radius: p.inner_radius,
            half_thickness: 0.5 * p.thickness,
        }
    }

    /// Gap between a round collider (cylinder, capsule or ball at `pose`)
    /// and the wall of the circular hole, m; `None` when the shape is not
    /// round, lies across the port (axis more than 84° from the port
    /// axis) or does not pass through the hole.
    ///
    /// The collider's axis segment is clipped to the slab `|z| ≤ h/2`; the
    /// radial distance `ρ` of its points from the port axis is convex along
    /// the segment, so its largest value `ρ_max` is at a clipped end. The
    /// gap is `r_i − ρ_max − r / cos φ` for a cylinder of radius `r` tilted
    /// by `φ` from the port axis (the half-width of its elliptic section,
    /// conservative by at most `r (1/cos φ − 1)`) and `r_i − ρ_max − r` for
    /// a capsule or ball.
    pub(crate) fn clearance(&self, pose: &Pose, shape: &dyn parry::shape::Shape) -> Option<f64> {
        let (a, b, r, tilted) = if let Some(c) = shape.as_cylinder() {
            let h = Vector::new(0.0, c.half_height, 0.0);
            (*pose * (-h), *pose * h, c.radius, true)
        } else if let Some(c) = shape.as_capsule() {
            (*pose * c.segment.a, *pose * c.segment.b, c.radius, false)
        } else if let Some(c) = shape.as_ball() {
            (pose.translation, pose.translation, c.radius, false)
        } else {
            return None;
        };
        let (a, b) = (self.inverse * a, self.inverse * b);
        let d = b - a;
        let len = d.length();
        let cos_phi = if len > 0.0 { (d.z / len).abs() } else { 1.0 };
        if cos_phi < 0.1 {
            return None;
        }
        let hz = self.half_thickness;
        // clip the segment to |z| <= hz
        let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
        if d.z.abs() > 0.0 {
            let ta = (-hz - a.z) / d.z;
            let tb = (hz - a.z) / d.z;
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        } else if a.z.abs() > hz {
            return None;
        }
        if t0 > t1 {
            return None;
        }
        let rho = |t: f64| {
            let p = a + d * t;
            p.x.hypot(p.y)
        };
        let (r0, r1) = (rho(t0), rho(t1));
        if r0.min(r1) > self.inner_radius {
            return None;
        }
        let section = if tilted { r / cos_phi } else { r };
        Some(self.inner_radius - r0.max(r1) - section)
    }
}

/// What the plant reports about contact at the current state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactReading {
    /// Normal force the tissue exerts on the instrument, N (0 without
    /// contact or without tissue).
    pub tissue_force: f64,
    /// Penetration of the instrument into the tissue, m (0 without contact).
    pub tissue_depth: f64,
    /// Smallest signed gap between a link collider and the port, m:
    /// positive is a gap, negative an overlap. For a round collider
    /// (cylinder, capsule, ball) through the hole it is measured against
    /// the circular hole of radius `inner_radius`; for other shapes it is
    /// parry's signed distance to the ring, within the hole radius. `+∞`
    /// when no collider is in range, or without a port.
    pub port_clearance: f64,
    /// Normal force of the port wall on the instrument, N.
    pub port_force: f64,
}

impl Default for ContactReading {
    fn default() -> Self {
        Self {
            tissue_force: 0.0,
            tissue_depth: 0.0,
            port_clearance: f64::INFINITY,
            port_force: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_invalid_value_names_its_key_and_value() {
        let env = EnvironmentConfig {
            port: None,
            tissue: Some(TissueConfig {
                surface: [0.0, 0.0, 0.0],
                normal: [0.0, 0.0, 0.0],
                half_width: 0.05,
                depth: 0.05,
                stiffness: 1e3,
                damping: 1.0,
            }),
        };
        let e = env.validate().unwrap_err();
        assert_eq!(e.key, "environment.tissue.normal");
        assert_eq!(e.value.as_deref(), Some("[0.0, 0.0, 0.0]"));
        assert_eq!(e.message, "must not be zero");
        assert_eq!(
            e.to_string(),
            "environment.tissue.normal = [0.0, 0.0, 0.0]: must not be zero"
        );
        let mut env = env;
        if let Some(t) = env.tissue.as_mut() {
            t.normal = [0.0, 0.0, 1.0];
            t.stiffness = -1.0;
        }
        let e = env.validate().unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.value.as_deref()),
            ("environment.tissue.stiffness", Some("-1"))
        );
        assert_eq!(
            e.to_string(),
            "environment.tissue.stiffness = -1: must be positive (N/m)"
        );
    }
}
