//! The immutable kinematic-tree model.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

use crate::spatial::RigidInertia;
use flexjoint_core::escape_controls;

use crate::{InertiaError, ModelError};

/// Standard gravity used when a robot file does not set one, m/s², along −z
/// of the URDF root frame.
pub const STANDARD_GRAVITY: f64 = 9.81;

/// The largest number of moving joints a [`Model`] may have. The dynamics
/// algorithms are O(n) in memory and the run is O(n) with the
/// articulated-body algorithm, but the mass and Coriolis matrices, the
/// regressor and the per-joint analyses of `flexjoint check` are O(n²) (a
/// 4 096-joint mass matrix is 134 MB), so larger trees are refused with one
/// line instead of exhausting memory.
pub const MAX_DOF: usize = 4096;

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
    /// Per body: its inertia was degenerate when the model was built (no
    /// mass, or a semidefinite rotational inertia), so replacements of its
    /// parameters are held to [`check_physical_inertia`] rather than the
    /// strict [`check_inertia`].
    degenerate: Vec<bool>,
    /// One line per accepted oddity of the input (massless moving bodies,
    /// repaired inertias), for the caller to show.
    warnings: Vec<String>,
}

/// Parent index of a body attached to the root, in [`BodyCache::parent`].
pub(crate) const ROOT: usize = usize::MAX;

/// A unit vector in a body's frame: a coordinate axis `±e_k` (for which
/// rotations and projections need no general products) or any other.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Axis {
    /// `e_k`, or `−e_k` when `negative`.
    Coordinate {
        /// Index of the coordinate axis, 0, 1 or 2.
        k: usize,
        /// Whether the axis is `−e_k`.
        negative: bool,
    },
    /// Any other unit vector.
    General,
}

impl Axis {
    /// Classifies a unit vector (exact comparisons: `(0, 0, 1)` is a
    /// coordinate axis, `(0, 1e-17, 1)` is not).
    fn of(a: &Vector3<f64>) -> Self {
        (0..3)
            .find(|&k| a[k].abs() == 1.0 && (0..3).all(|l| l == k || a[l] == 0.0))
            .map_or(Axis::General, |k| Axis::Coordinate {
                k,
                negative: a[k] < 0.0,
            })
    }
}

/// How a joint moves its body relative to the joint frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum JointMotion {
    /// Rotation about the axis: `Rot(±e_k, q)` only mixes the two other
    /// columns (12 multiplications instead of a 3×3 product); a general axis
    /// uses `E [a]×` and `E [a]×²`.
    Revolute(Axis),
    /// Translation along the axis.
    Prismatic(Axis),
}

/// The placement rotation `E` of a joint frame, classified so that `R_λ E`
/// costs nothing for the identity and 12 multiplications for a rotation
/// about a coordinate axis (as in D-H tables and URDF origins with a single
/// roll, pitch or yaw angle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Placement {
    /// `E = 1`.
    Identity,
    /// `E = Rot(e_k, α)`, stored as `(sin α, cos α)`.
    AxisRotation {
        /// Index of the coordinate axis.
        k: usize,
        /// `sin α`.
        sin: f64,
        /// `cos α`.
        cos: f64,
    },
    /// Any other rotation.
    General,
}

impl Placement {
    /// Classifies a rotation matrix (exact comparisons).
    fn of(e: &Matrix3<f64>) -> Self {
        if *e == Matrix3::identity() {
            return Placement::Identity;
        }
        for k in 0..3 {
            let (i, j) = ((k + 1) % 3, (k + 2) % 3);
            let fixes_k = (0..3).all(|l| {
                let d = if l == k { 1.0 } else { 0.0 };
                e[(l, k)] == d && e[(k, l)] == d
            });
            if fixes_k && e[(i, i)] == e[(j, j)] && e[(i, j)] == -e[(j, i)] {
                return Placement::AxisRotation {
                    k,
                    sin: e[(j, i)],
                    cos: e[(i, i)],
                };
            }
        }
        Placement::General
    }
}

/// Per-body constants of the dynamics, derived from [`Body`] once.
///
/// A revolute joint about a general axis turns by Rodrigues' formula
/// `Rot(a, q) = 1 + sin q · [a]× + (1 − cos q) · [a]×²`, so the joint frame's
/// contribution `E · Rot(a, q) = E + sin q · E[a]× + (1 − cos q) · E[a]×²`
/// needs two precomputed products and no matrix product at run time; about a
/// coordinate axis it is cheaper still (see [`JointMotion`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct BodyCache {
    /// Parent body index, [`ROOT`] for a body attached to the root.
    pub(crate) parent: usize,
    /// Kind of joint motion.
    pub(crate) joint: JointMotion,
    /// Kind of joint axis (also in `joint`; here for the code that does not
    /// care whether the joint turns or slides).
    pub(crate) axis_kind: Axis,
    /// Kind of placement rotation.
    pub(crate) placement: Placement,
    /// Placement rotation `E`.
    pub(crate) e: Matrix3<f64>,
    /// Placement translation `r`, parent frame.
    pub(crate) r: Vector3<f64>,
    /// Whether `r = 0` (the joint origin is the parent's origin).
    pub(crate) r_zero: bool,
    /// Unit axis in the joint frame, `a`.
    pub(crate) axis: Vector3<f64>,
    /// `E [a]×`.
    pub(crate) ek: Matrix3<f64>,
    /// `E [a]×²`.
    pub(crate) ek2: Matrix3<f64>,
    /// Mass, kg.
    pub(crate) mass: f64,
    /// Centre of mass in the body frame.
    pub(crate) com: Vector3<f64>,
    /// Rotational inertia about the centre of mass, body frame (symmetric).
    pub(crate) i_c: Matrix3<f64>,
}

impl BodyCache {
    fn of(b: &Body) -> Self {
        let k = b.axis.cross_matrix();
        let e = b.placement_rotation;
        let axis = Axis::of(&b.axis);
        let i_c = b.inertia.inertia_com();
        Self {
            parent: b.parent.unwrap_or(ROOT),
            joint: match b.kind {
                JointKind::Revolute => JointMotion::Revolute(axis),
                JointKind::Prismatic => JointMotion::Prismatic(axis),
            },
            axis_kind: axis,
            placement: Placement::of(&e),
            e,
            r: b.placement_translation,
            r_zero: b.placement_translation == Vector3::zeros(),
            axis: b.axis,
            ek: e * k,
            ek2: e * k * k,
            mass: b.inertia.mass,
            com: b.inertia.com(),
            // exactly symmetric, so that either triangle may be read
            i_c: (i_c + i_c.transpose()) * 0.5,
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
    pub fn new(name: impl Into<String>, bodies: Vec<Body>) -> Result<Self, ModelError> {
        Self::new_in(name, bodies, "<model>")
    }

    /// [`Model::new`] with `path` naming the input in errors and warnings.
    ///
    /// Every body must pass [`check_physical_inertia`] (a body without mass
    /// is allowed); when some body is degenerate (no mass, or a rotational
    /// inertia with a zero principal moment), the joint-space mass matrix
    /// is checked as well ([`Model::check_mass_matrix`]), and each massless
    /// body gives a warning ([`Model::warnings`]).
    pub(crate) fn new_in(
        name: impl Into<String>,
        mut bodies: Vec<Body>,
        path: &str,
    ) -> Result<Self, ModelError> {
        if bodies.len() > MAX_DOF {
            return Err(ModelError::invalid(
                path,
                "robot",
                format!(
                    "{} moving joints, more than the limit of {MAX_DOF} (docs/model.md)",
                    bodies.len()
                ),
            ));
        }
        let mut warnings = Vec::new();
        let mut degenerate = Vec::with_capacity(bodies.len());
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
            let i_c = b.inertia.inertia_com();
            check_physical_inertia(b.inertia.mass, &i_c)
                .map_err(|m| ModelError::invalid(path, format!("link '{}'", b.link), m))?;
            degenerate.push(check_inertia(b.inertia.mass, &i_c).is_err());
            if b.inertia.mass == 0.0 {
                warnings.push(format!(
                    "{}: link '{}': no mass (moved by joint '{}'): accepted, the joint moves the inertia of the bodies beyond it",
                    escape_controls(path),
                    escape_controls(&b.link),
                    escape_controls(&b.joint)
                ));
            }
        }
        let cache = bodies.iter().map(BodyCache::of).collect();
        let model = Self {
            name: name.into(),
            bodies,
            gravity: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY),
            cache,
            degenerate,
            warnings,
        };
        if model.degenerate.iter().any(|d| *d) {
            model.check_mass_matrix().map_err(|e| match e {
                ModelError::Invalid {
                    element, message, ..
                } => ModelError::invalid(path, element, message),
                other => other,
            })?;
        }
        Ok(model)
    }

    /// Checks that the joint-space mass matrix `M(q)` is positive definite,
    /// i.e. that every joint moves some inertia that the joints nearer the
    /// root do not already move.
    ///
    /// When every body has a positive mass and a positive definite
    /// rotational inertia, `M(q) = Σᵢ Jᵢᵀ Iᵢ Jᵢ` is positive definite at
    /// every `q` (Featherstone 2008, *Rigid Body Dynamics Algorithms*,
    /// §6.2: the joint motion subspaces of a tree are independent), and the
    /// check is only a confirmation. With massless or semidefinite bodies
    /// (intermediate links of a spherical joint written as three revolute
    /// joints, point masses, thin rods) it is not guaranteed, and this is
    /// the test: first, structurally, every joint's subtree must carry mass
    /// (a prismatic joint then always sees it); then `M(q)` by the
    /// composite-rigid-body algorithm is factorised at the configuration
    /// nearest zero within the limits and at 3 configurations drawn
    /// uniformly within the limits (`[−π, π]` rad or `[−0.5, 0.5]` m where
    /// a limit is infinite; [`RandomStates`](crate::RandomStates) with a
    /// fixed seed). A joint whose diagonal entry `M_kk` is zero, or whose
    /// Cholesky pivot is at most `1e-10 · M_kk` (its motion is, to that
    /// relative precision, a combination of the motions of the joints
    /// before it), is named in the error. A sampled check cannot exclude
    /// isolated singular configurations (a point mass passing through an
    /// axis); the dynamics report those when they occur.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] (path `<model>`) naming the joint:
    /// `joint 'j': has no inertia about its axis: its subtree is massless`,
    /// or the configuration at which its inertia vanishes.
    pub fn check_mass_matrix(&self) -> Result<(), ModelError> {
        let n = self.dof();
        let path = "<model>";
        // subtree masses, children after parents: accumulate backwards
        let mut subtree = vec![0.0; n];
        for i in (0..n).rev() {
            subtree[i] += self.bodies[i].inertia.mass;
            if let Some(p) = self.bodies[i].parent {
                subtree[p] += subtree[i];
            }
        }
        if let Some(i) = (0..n).find(|&i| subtree[i] <= 0.0) {
            return Err(ModelError::invalid(
                path,
                format!("joint '{}'", self.bodies[i].joint),
                "has no inertia about its axis: its subtree is massless (give a link beyond it an <inertial> with mass > 0)",
            ));
        }
        let mut configurations = vec![nalgebra::DVector::from_iterator(
            n,
            self.bodies
                .iter()
                .map(|b| 0.0_f64.clamp(b.limits.lower, b.limits.upper)),
        )];
        configurations.extend(crate::RandomStates::new(self, 3, 0x5EED_F1E2).q);
        let mut data = crate::Data::new(self);
        for q in &configurations {
            let m = crate::crba(self, &mut data, q)?.clone();
            let shown = || {
                let v: Vec<String> = q.iter().map(|x| format!("{x:.3}")).collect();
                v.join(", ")
            };
            if let Some(k) = (0..n).find(|&k| !(m[(k, k)] > 0.0 && m[(k, k)].is_finite())) {
                return Err(ModelError::invalid(
                    path,
                    format!("joint '{}'", self.bodies[k].joint),
                    format!(
                        "has no inertia about its axis at q = [{}]: the mass beyond it lies on the axis and has no rotational inertia about it",
                        shown()
                    ),
                ));
            }
            if let Some(k) = first_dependent_joint(&m) {
                return Err(ModelError::invalid(
                    path,
                    format!("joint '{}'", self.bodies[k].joint),
                    format!(
                        "moves no inertia that the joints before it do not already move, at q = [{}]: the joint-space mass matrix is singular",
                        shown()
                    ),
                ));
            }
        }
        Ok(())
    }

    /// One line per accepted oddity of the input: a moving body without
    /// mass (accepted by [`Model::check_mass_matrix`]) or an inertia
    /// projected onto a physically valid one (loading with
    /// `repair_inertia`), each naming the link.
    #[must_use]
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// Puts warnings before the model's own (the URDF loader's repairs,
    /// which come before the bodies are assembled).
    pub(crate) fn prepend_warnings(&mut self, w: Vec<String>) {
        self.warnings.splice(0..0, w);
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
            self.check_body(i, &b.inertia)
                .map_err(|e| ModelError::invalid("<model>", format!("link '{}'", b.link), e))?;
        }
        m.cache = m.bodies.iter().map(BodyCache::of).collect();
        if m.degenerate.iter().any(|d| *d) {
            m.check_mass_matrix()?;
        }
        Ok(m)
    }

    /// The index of the first body whose 10 parameters in `pi` (same
    /// layout as [`Model::inertial_parameters`]) are not physically valid
    /// ([`check_inertia`]: positive mass, positive definite rotational
    /// inertia about the centre of mass, triangle inequality; for a body
    /// that was degenerate when the model was built, a massless one or a
    /// point mass, [`check_physical_inertia`]), or `None` when every body
    /// is valid. Does not allocate, and so does not repeat the joint-space
    /// check of [`Model::check_mass_matrix`].
    ///
    /// # Panics
    /// Never; a `pi` of the wrong length reports body 0.
    #[must_use]
    pub fn first_invalid_body(&self, pi: &nalgebra::DVector<f64>) -> Option<usize> {
        if pi.len() != 10 * self.dof() {
            return Some(0);
        }
        (0..self.dof()).find(|&i| {
            let r = RigidInertia::from_parameters(pi.rows(10 * i, 10).as_slice());
            self.check_body(i, &r).is_err()
        })
    }

    /// The check of replacement parameters of body `i`: [`check_inertia`],
    /// or [`check_physical_inertia`] for a body that was degenerate when the
    /// model was built.
    fn check_body(&self, i: usize, r: &RigidInertia) -> Result<(), InertiaError> {
        if self.degenerate[i] {
            check_physical_inertia(r.mass, &r.inertia_com())
        } else {
            check_inertia(r.mass, &r.inertia_com())
        }
    }

    /// Replaces the inertial parameters π in place (the allocation-free
    /// counterpart of [`Model::with_inertial_parameters`], for estimators
    /// that update a controller's model while it runs). Either every body
    /// is valid and all are written, or nothing changes.
    ///
    /// # Errors
    /// As [`Model::with_inertial_parameters`].
    pub fn set_inertial_parameters(
        &mut self,
        pi: &nalgebra::DVector<f64>,
    ) -> Result<(), ModelError> {
        crate::error::check_len("inertial parameters", 10 * self.dof(), pi.len())?;
        if let Some(i) = self.first_invalid_body(pi) {
            let b = &self.bodies[i];
            let r = RigidInertia::from_parameters(pi.rows(10 * i, 10).as_slice());
            if let Err(e) = self.check_body(i, &r) {
                return Err(ModelError::invalid(
                    "<model>",
                    format!("link '{}'", b.link),
                    e,
                ));
            }
        }
        for (i, (b, c)) in self
            .bodies
            .iter_mut()
            .zip(self.cache.iter_mut())
            .enumerate()
        {
            b.inertia = RigidInertia::from_parameters(pi.rows(10 * i, 10).as_slice());
            *c = BodyCache::of(b);
        }
        Ok(())
    }

    /// Precomputed kinematic constants of the bodies.
    pub(crate) fn cache(&self) -> &[BodyCache] {
        &self.cache
    }

    /// Iterates over the ancestors of body `i`, starting with `i` itself.
    pub fn ancestors(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        std::iter::successors(Some(i), move |&j| {
            let p = self.cache[j].parent;
            (p != ROOT).then_some(p)
        })
    }
}

/// Relative tolerance of the inertia checks: a principal moment may be as
/// low as `−1e-9 · (|I1| + |I2| + |I3|)` and `I1 + I2` as low as
/// `I3 − 1e-9 · (|I1| + |I2| + |I3|)` (rounding of inertias written in
/// rotated frames, or of thin rods whose smallest moment is zero).
pub const INERTIA_TOLERANCE: f64 = 1e-9;

/// Checks that a mass is positive and an inertia about the centre of mass
/// is symmetric positive definite with principal moments that satisfy the
/// triangle inequality `I1 + I2 ≥ I3` (with a relative tolerance of 1e-9).
///
/// This is the strict check of estimated or replaced parameters (an
/// estimator must not drive a body to zero mass); data read from a file is
/// checked with [`check_physical_inertia`], which also accepts the limit
/// cases of real bodies.
///
/// # Errors
/// The [`InertiaError`] naming the offending value.
pub fn check_inertia(mass: f64, i_c: &Matrix3<f64>) -> Result<(), InertiaError> {
    if !(mass.is_finite() && mass > 0.0) {
        return Err(InertiaError::Mass { mass });
    }
    if i_c.iter().any(|x| !x.is_finite()) {
        return Err(InertiaError::NonFinite);
    }
    let asymmetry = (i_c - i_c.transpose()).amax();
    let scale = i_c.amax().max(f64::MIN_POSITIVE);
    if asymmetry > 1e-12 * scale {
        return Err(InertiaError::Asymmetric { asymmetry });
    }
    let eig = SymmetricEigen::new(*i_c).eigenvalues;
    let mut moments = [eig[0], eig[1], eig[2]];
    moments.sort_by(f64::total_cmp);
    if moments[0] <= 0.0 {
        return Err(InertiaError::NotPositiveDefinite { moments });
    }
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-9) {
        return Err(InertiaError::TriangleInequality { moments });
    }
    Ok(())
}

/// Checks that a mass and an inertia about the centre of mass can belong
/// to a real body, limit cases included: mass `m ≥ 0` (a massless frame
/// must have a zero inertia), a symmetric rotational inertia whose
/// principal moments are non-negative and satisfy the triangle inequality
/// `I1 + I2 ≥ I3`, equality allowed, within the relative tolerance
/// [`INERTIA_TOLERANCE`]. This accepts point masses (all moments zero) and
/// thin rods (moments `0, I, I`).
///
/// The conditions are those of full physical consistency (Traversaro,
/// Brossette, Escande, Nori 2016, *Identification of fully physical
/// consistent inertial parameters using optimization on manifolds*, IROS):
/// a density distribution with these moments exists iff the second moment
/// of mass `Σ = ½ tr(I) 1 − I` is positive semidefinite, whose eigenvalues
/// are `(I2 + I3 − I1) / 2` and its permutations, so the three triangle
/// inequalities hold (and imply `Iₖ ≥ 0`).
///
/// # Errors
/// The [`InertiaError`] naming the offending value.
pub fn check_physical_inertia(mass: f64, i_c: &Matrix3<f64>) -> Result<(), InertiaError> {
    if !(mass.is_finite() && mass >= 0.0) {
        return Err(InertiaError::Mass { mass });
    }
    let moments = principal_moments(i_c)?;
    let scale: f64 = moments.iter().map(|x| x.abs()).sum();
    if mass == 0.0 {
        if scale > 0.0 {
            return Err(InertiaError::MasslessWithInertia { moments });
        }
        return Ok(());
    }
    let tol = INERTIA_TOLERANCE * scale;
    if moments[0] < -tol {
        return Err(InertiaError::NegativeMoment { moments });
    }
    if moments[0] + moments[1] < moments[2] - tol {
        return Err(InertiaError::TriangleInequality { moments });
    }
    Ok(())
}

/// Principal moments in ascending order of a finite symmetric 3×3 matrix.
fn principal_moments(i_c: &Matrix3<f64>) -> Result<[f64; 3], InertiaError> {
    if i_c.iter().any(|x| !x.is_finite()) {
        return Err(InertiaError::NonFinite);
    }
    let asymmetry = (i_c - i_c.transpose()).amax();
    let scale = i_c.amax().max(f64::MIN_POSITIVE);
    if asymmetry > 1e-12 * scale {
        return Err(InertiaError::Asymmetric { asymmetry });
    }
    let eig = SymmetricEigen::new(*i_c).eigenvalues;
    let mut moments = [eig[0], eig[1], eig[2]];
    moments.sort_by(f64::total_cmp);
    Ok(moments)
}

/// The nearest physically valid rotational inertia to `i_c` for a body of
/// mass `mass`, or `None` when `i_c` already passes
/// [`check_physical_inertia`].
///
/// The projection works on the second moment of mass
/// `Σ = ½ tr(I) 1 − I` (Traversaro et al. 2016, see
/// [`check_physical_inertia`]): its negative eigenvalues are set to zero,
/// which is the nearest positive semidefinite matrix in the Frobenius norm
/// (Higham 1988, *Computing a nearest symmetric positive semidefinite
/// matrix*), and the inertia is rebuilt as `I = tr(Σ) 1 − Σ` in the same
/// principal axes. For a triangle violation `I1 + I2 < I3` by `d = I3 − I1
/// − I2` this raises the two smaller moments by `d / 2` each and keeps the
/// largest (`I1 + I2 = I3` after the repair), as a simulator's "balance
/// inertia" option does; a negative moment is raised likewise. A massless
/// body with a non-zero inertia gets the zero inertia.
///
/// # Errors
/// The [`InertiaError`] when the data cannot be repaired: a negative or
/// non-finite mass, a non-finite or asymmetric inertia.
pub fn repair_inertia(mass: f64, i_c: &Matrix3<f64>) -> Result<Option<Matrix3<f64>>, InertiaError> {
    match check_physical_inertia(mass, i_c) {
        Ok(()) => return Ok(None),
        Err(
            e @ (InertiaError::Mass { .. }
            | InertiaError::NonFinite
            | InertiaError::Asymmetric { .. }),
        ) => return Err(e),
        Err(_) => {}
    }
    if mass == 0.0 {
        return Ok(Some(Matrix3::zeros()));
    }
    let sym = (i_c + i_c.transpose()) * 0.5;
    let eig = SymmetricEigen::new(sym);
    let t = eig.eigenvalues.sum();
    let sigma = eig.eigenvalues.map(|i| (0.5 * t - i).max(0.0));
    let st = sigma.sum();
    let moments = sigma.map(|s| st - s);
    let repaired =
        eig.eigenvectors * Matrix3::from_diagonal(&moments) * eig.eigenvectors.transpose();
    Ok(Some((repaired + repaired.transpose()) * 0.5))
}

/// The first `k` at which the Cholesky factorisation of the symmetric
/// positive-diagonal matrix `m` meets a pivot of at most `1e-10 · m_kk`
/// (column `k` is numerically a combination of the columns before it), or
/// `None` when `m` is positive definite to that precision.
fn first_dependent_joint(m: &nalgebra::DMatrix<f64>) -> Option<usize> {
    let n = m.nrows();
    let mut l = m.clone();
    for j in 0..n {
        let mut d = l[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if !(d > 1e-10 * m[(j, j)] && d.is_finite()) {
            return Some(j);
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = l[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn physical_inertia_accepts_limit_cases_and_refuses_the_rest() {
        let d = |a: f64, b: f64, c: f64| Matrix3::from_diagonal(&Vector3::new(a, b, c));
        // point mass, thin rod, triangle equality
        assert!(check_physical_inertia(1e-9, &Matrix3::zeros()).is_ok());
        assert!(check_physical_inertia(0.3, &d(0.0, 1.2e-4, 1.2e-4)).is_ok());
        assert!(check_physical_inertia(1.0, &d(1.0, 1.0, 2.0)).is_ok());
        assert!(check_physical_inertia(0.0, &Matrix3::zeros()).is_ok());
        // a rod along a rotated axis: the smallest moment is rounded below 0
        let r = crate::spatial::rpy_matrix(0.3, -0.7, 1.1);
        let rod = r * d(0.0, 1.2e-4, 1.2e-4) * r.transpose();
        assert!(check_physical_inertia(0.3, &rod).is_ok());
        assert!(check_inertia(0.3, &rod).is_err(), "strict check refuses it");
        // beyond the tolerance
        assert!(matches!(
            check_physical_inertia(1.0, &d(1.0, 1.0, 2.0 + 1e-6)),
            Err(InertiaError::TriangleInequality { .. })
        ));
        assert!(matches!(
            check_physical_inertia(1.0, &d(-1e-6, 1.0, 1.0)),
            Err(InertiaError::NegativeMoment { .. })
        ));
        assert!(matches!(
            check_physical_inertia(-1.0, &d(1.0, 1.0, 1.0)),
            Err(InertiaError::Mass { .. })
        ));
        assert!(matches!(
            check_physical_inertia(0.0, &d(1e-6, 1e-6, 1e-6)),
            Err(InertiaError::MasslessWithInertia { .. })
        ));
        assert!(check_physical_inertia(f64::NAN, &d(1.0, 1.0, 1.0)).is_err());
        assert_eq!(
            check_physical_inertia(1.0, &d(1.0, f64::NAN, 1.0)),
            Err(InertiaError::NonFinite)
        );
    }

    #[test]
    fn repair_projects_onto_the_valid_set() {
        let d = |a: f64, b: f64, c: f64| Matrix3::from_diagonal(&Vector3::new(a, b, c));
        // 20 % triangle violation: the two small moments rise by half the deficit
        let fixed = repair_inertia(1.0, &d(1.0, 1.0, 2.4)).unwrap().unwrap();
        let want = d(1.2, 1.2, 2.4);
        assert!((fixed - want).amax() < 1e-12, "{fixed}");
        // in rotated axes the principal axes are kept
        let r = crate::spatial::rpy_matrix(0.2, 0.4, -0.9);
        let fixed = repair_inertia(1.0, &(r * d(1.0, 1.0, 2.4) * r.transpose()))
            .unwrap()
            .unwrap();
        assert!((r.transpose() * fixed * r - want).amax() < 1e-12);
        assert!(check_physical_inertia(1.0, &fixed).is_ok());
        // a negative moment becomes a rod
        let fixed = repair_inertia(1.0, &d(-0.1, 1.0, 1.0)).unwrap().unwrap();
        assert!((fixed - d(0.0, 1.05, 1.05)).amax() < 1e-12, "{fixed}");
        // valid data is left alone, negative mass is not repairable
        assert_eq!(repair_inertia(1.0, &d(1.0, 1.0, 1.5)), Ok(None));
        assert!(repair_inertia(-1.0, &d(1.0, 1.0, 1.0)).is_err());
        assert_eq!(
            repair_inertia(0.0, &d(1e-6, 1e-6, 1e-6)),
            Ok(Some(Matrix3::zeros()))
        );
    }

    #[test]
    fn inertia_checks() {
        let ok = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.5));
        let msg = |e: InertiaError| e.to_string();
        assert!(check_inertia(1.0, &ok).is_ok());
        assert_eq!(
            check_inertia(0.0, &ok),
            Err(InertiaError::Mass { mass: 0.0 })
        );
        assert!(msg(check_inertia(0.0, &ok).unwrap_err()).contains("mass"));
        assert!(check_inertia(-1.0, &ok).is_err());
        let tri = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 2.5));
        let e = check_inertia(1.0, &tri).unwrap_err();
        assert!(
            matches!(e, InertiaError::TriangleInequality { moments } if moments == [1.0, 1.0, 2.5]),
            "{e:?}"
        );
        assert!(msg(e).contains("triangle"));
        let neg = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
        let e = check_inertia(1.0, &neg).unwrap_err();
        assert!(
            matches!(e, InertiaError::NotPositiveDefinite { moments } if moments[0] == -1.0),
            "{e:?}"
        );
        assert!(msg(e).contains("positive definite"));
        let mut asym = ok;
        asym[(0, 1)] = 0.1;
        let e = check_inertia(1.0, &asym).unwrap_err();
        assert!(matches!(e, InertiaError::Asymmetric { .. }), "{e:?}");
        assert!(msg(e).contains("symmetric"));
        let mut nan = ok;
        nan[(2, 2)] = f64::NAN;
        assert_eq!(check_inertia(1.0, &nan), Err(InertiaError::NonFinite));
    }
}
