//! The immutable kinematic-tree model.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use crate::spatial::RigidInertia;
use crate::ModelError;

/// Standard gravity used when a robot file does not set one, m/s², along −z
/// of the URDF root frame.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// Kind of a moving joint. URDF `continuous` joints are revolute joints
/// without position limits.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation about the joint axis; coordinate in rad.
    Revolute,
    /// Translation along the joint axis; coordinate in m.
    Prismatic,
}

/// Joint limits from the URDF `<limit>` element (infinite when absent).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    /// Lower position limit (rad or m).
    pub lower: f64,
    /// Upper position limit.
    pub upper: f64,
    /// Velocity limit (rad/s or m/s).
    pub velocity: f64,
    /// Effort limit (N·m or N).
    pub effort: f64,
}

impl Default for JointLimits {
    fn default() -> Self {
        Self {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            velocity: f64::INFINITY,
            effort: f64::INFINITY,
        }
    }
}

/// One moving joint together with the rigid body it carries (its child link
/// and every link fixed to it).
///
/// The joint frame is placed in the parent body's frame by
/// `(placement_rotation, placement_translation)` (the URDF joint origin,
/// composed with any fixed joints in between). The body frame is the joint
/// frame moved by the joint: `Rot(axis, q)` for a revolute joint, a
/// translation `axis · q` for a prismatic one. `inertia` is expressed in the
/// body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Joint name (the generalized coordinate's name).
    pub joint: String,
    /// Name of the child link of the joint.
    pub link: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Index of the parent body, `None` for a body attached to the root.
    pub parent: Option<usize>,
    /// Orientation of the joint frame in the parent body frame.
    pub placement_rotation: Matrix3<f64>,
    /// Origin of the joint frame in the parent body frame, m.
    pub placement_translation: Vector3<f64>,
    /// Unit joint axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Inertia of the body in the body frame.
    pub inertia: RigidInertia,
    /// Position, velocity and effort limits.
    pub limits: JointLimits,
}

/// An immutable fixed-base kinematic tree: one [`Body`] per generalized
/// coordinate, ordered so that every parent comes before its children
/// (depth-first from the root, children in the order their joints appear in
/// the URDF).
///
/// Algorithms take the model by reference and a [`Data`](crate::Data)
/// workspace by mutable reference, as in Pinocchio's `Model` / `Data` split.
///
/// # Example
/// ```
/// use flexjoint_model::{Model, Data, rnea};
/// use nalgebra::DVector;
/// let urdf = r#"<robot name="pendulum">
///   <link name="base"/>
///   <link name="arm">
///     <inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
///       <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
///   </link>
///   <joint name="hinge" type="continuous">
///     <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
///   </joint>
/// </robot>"#;
/// let model = Model::from_urdf_str(urdf, "pendulum.urdf")?;
/// let mut data = Data::new(&model);
/// let q = DVector::from_element(1, 0.3);
/// let zero = DVector::zeros(1);
/// let tau = rnea(&model, &mut data, &q, &zero, &zero)?;
/// // gravity torque of a point mass on a 0.5 m arm: m g l sin q
/// assert!((tau[0] - 1.0 * 9.81 * 0.5 * 0.3f64.sin()).abs() < 1e-12);
/// # Ok::<(), flexjoint_model::ModelError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    name: String,
    bodies: Vec<Body>,
    gravity: Vector3<f64>,
    cache: Vec<BodyCache>,
}

/// Per-body constants of the kinematics, derived from [`Body`] once.
///
/// A revolute joint's rotation by Rodrigues' formula is
/// `Rot(a, q) = 1 + sin q · [a]× + (1 − cos q) · [a]×²`, so the joint frame's
/// contribution `E · Rot(a, q) = E + sin q · E[a]× + (1 − cos q) · E[a]×²`
/// needs two precomputed products and no matrix product at run time.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BodyCache {
    /// `E [a]×`.
    pub(crate) ek: Matrix3<f64>,
    /// `E [a]×²`.
    pub(crate) ek2: Matrix3<f64>,
    /// Axis in the parent frame, `E a`.
    pub(crate) axis_parent: Vector3<f64>,
    /// Centre of mass in the body frame.
    pub(crate) com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body frame.
    pub(crate) i_c: Matrix3<f64>,
}

impl BodyCache {
    fn of(b: &Body) -> Self {
        let k = b.axis.cross_matrix();
        let e = b.placement_rotation;
        Self {
            ek: e * k,
            ek2: e * k * k,
            axis_parent: e * b.axis,
            com: b.inertia.com(),
            i_c: b.inertia.inertia_com(),
        }
    }
}

impl Model {
    /// Builds a model from bodies listed parents-first, with gravity
    /// `(0, 0, −9.81)` m/s².
    ///
    /// # Errors
    /// [`ModelError::Invalid`] when a parent index does not precede its
    /// child, an axis is zero or not finite, or a body's mass or inertia is
    /// not physically valid (see [`check_inertia`]).
    pub fn new(name: impl Into<String>, mut bodies: Vec<Body>) -> Result<Self, ModelError> {
        let path = "<model>";
        for (i, b) in bodies.iter_mut().enumerate() {
            if let Some(p) = b.parent {
                if p >= i {
                    return Err(ModelError::invalid(
                        path,
                        format!("joint '{}'", b.joint),
                        format!("parent body {p} does not precede body {i}"),
                    ));
                }
            }
            let n = b.axis.norm();
            if !(n.is_finite() && n > 1e-12) {
                return Err(ModelError::invalid(
                    path,
                    format!("joint '{}'", b.joint),
                    format!(
                        "axis ({}, {}, {}) is zero or not finite",
                        b.axis.x, b.axis.y, b.axis.z
                    ),
                ));
            }
            b.axis /= n;
            check_inertia(b.inertia.mass, &b.inertia.inertia_com())
                .map_err(|m| ModelError::invalid(path, format!("link '{}'", b.link), m))?;
        }
        let cache = bodies.iter().map(BodyCache::of).collect();
        Ok(Self {
            name: name.into(),
            bodies,
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            cache,
        })
    }

    /// The robot's name.
    #[must_use]
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of generalized coordinates (moving joints).
    #[must_use]
    pub fn dof(&self) -> usize {
        self.bodies.len()
    }

    /// The bodies, parents first.
    #[must_use]
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Joint names in generalized-coordinate order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.bodies.iter().map(|b| b.joint.as_str())
    }

    /// Index of the joint called `name`.
    #[must_use]
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.joint == name)
    }

    /// Gravity in the root frame, m/s².
    #[must_use]
    pub fn gravity(&self) -> &Vector3<f64> {
        &self.gravity
    }

    /// Sets gravity in the root frame, m/s².
    pub fn set_gravity(&mut self, g: Vector3<f64>) {
        self.gravity = g;
    }

    /// The standard inertial parameters π, 10 per body in the order of
    /// [`RigidInertia::to_parameters`], each body's about its own frame.
    #[must_use]
    pub fn inertial_parameters(&self) -> nalgebra::DVector<f64> {
        let mut p = nalgebra::DVector::zeros(10 * self.dof());
        for (i, b) in self.bodies.iter().enumerate() {
            p.rows_mut(10 * i, 10)
                .copy_from_slice(&b.inertia.to_parameters());
        }
        p
    }

    /// A copy of the model with other inertial parameters π (for example a
    /// deliberately mismatched model for a controller).
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] when `pi` does not have `10·dof`
    /// entries; [`ModelError::Invalid`] when a body's parameters are not
    /// physically valid.
    pub fn with_inertial_parameters(
        &self,
        pi: &nalgebra::DVector<f64>,
    ) -> Result<Self, ModelError> {
        crate::error::check_len("inertial parameters", 10 * self.dof(), pi.len())?;
        let mut m = self.clone();
        for (i, b) in m.bodies.iter_mut().enumerate() {
            b.inertia = RigidInertia::from_parameters(pi.rows(10 * i, 10).as_slice());
            check_inertia(b.inertia.mass, &b.inertia.inertia_com())
                .map_err(|e| ModelError::invalid("<model>", format!("link '{}'", b.link), e))?;
        }
        m.cache = m.bodies.iter().map(BodyCache::of).collect();
        Ok(m)
    }

    /// Precomputed kinematic constants of the bodies.
    pub(crate) fn cache(&self) -> &[BodyCache] {
        &self.cache
    }

    /// Iterates over the ancestors of body `i`, starting with `i` itself.
    pub fn ancestors(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        std::iter::successors(Some(i), move |&j| self.bodies[j].parent)
    }
}

/// Checks that a mass is positive and an inertia about the centre of mass
/// is symmetric positive definite with principal moments that satisfy the
/// triangle inequality `I1 + I2 ≥ I3` (with a relative tolerance of 1e-9).
///
/// # Errors
/// A message naming the offending value.
pub fn check_inertia(mass: f64, i_c: &Matrix3<f64>) -> Result<(), String> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err(format!("missing or non-positive mass {mass} kg"));
    }
    if i_c.iter().any(|x| !x.is_finite()) {
        return Err("inertia has a non-finite entry".to_owned());
    }
    let asym = (i_c - i_c.transpose()).amax();
    let scale = i_c.amax().max(f64::MIN_POSITIVE);
    if asym > 1e-12 * scale {
        return Err(format!("inertia is not symmetric (asymmetry {asym:e})"));
    }
    let eig = SymmetricEigen::new(*i_c).eigenvalues;
    let mut e = [eig[0], eig[1], eig[2]];
    e.sort_by(f64::total_cmp);
    if e[0] <= 0.0 {
        return Err(format!(
            "inertia is not positive definite (principal moments {:e}, {:e}, {:e} kg·m²)",
            e[0], e[1], e[2]
        ));
    }
    if e[0] + e[1] < e[2] * (1.0 - 1e-9) {
        return Err(format!(
            "principal moments {:e}, {:e}, {:e} kg·m² violate the triangle inequality I1 + I2 >= I3",
            e[0], e[1], e[2]
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inertia_checks() {
        let ok = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.5));
        assert!(check_inertia(1.0, &ok).is_ok());
        assert!(check_inertia(0.0, &ok).unwrap_err().contains("mass"));
        assert!(check_inertia(-1.0, &ok).is_err());
        let tri = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 2.5));
        assert!(check_inertia(1.0, &tri).unwrap_err().contains("triangle"));
        let neg = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        assert!(check_inertia(1.0, &neg)
            .unwrap_err()
            .contains("positive definite"));
        let mut asym = ok;
        asym[(0, 1)] = 0.1;
        assert!(check_inertia(1.0, &asym).unwrap_err().contains("symmetric"));
    }
}
