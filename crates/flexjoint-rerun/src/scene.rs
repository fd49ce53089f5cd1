//! What a recording shows, computed without Rerun: the run's trace read
//! back from trace.csv, the robot's links with their visual geometry from
//! the URDF, the world pose of every link for a joint vector, and the
//! tissue contact point.

use std::collections::HashMap;
use std::io::BufRead;
use std::path::{Path, PathBuf};

use flexjoint_model::spatial::rpy_matrix;
use flexjoint_rapier::{LinkCollider, MeshOptions};
use nalgebra::{Matrix3, Vector3};

use crate::Error;

/// A run's trace as read from trace.csv: the time column and every other
/// column by its name without the unit (`q.q1`, `contact_force`, ...).
#[derive(Debug, Clone, PartialEq)]
pub struct TraceTable {
    /// Time of each sample, s.
    pub t: Vec<f64>,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl TraceTable {
    /// Reads trace.csv as written by `flexjoint run`: a header
    /// `t [s],q.q1 [rad],...` and one row of numbers per sample (`inf` and
    /// `NaN` accepted).
    ///
    /// # Errors
    /// [`Error::Input`] naming the file (and line) when it cannot be read,
    /// has no `t [s]` first column, or a row has the wrong number of fields
    /// or a field that is not a number.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let shown = path.display().to_string();
        let file = std::fs::File::open(path)
            .map_err(|e| Error::Input(format!("cannot read {shown}: {e}")))?;
        Self::parse(std::io::BufReader::new(file), &shown)
    }

    /// [`TraceTable::read`] from any reader; `source` names it in errors.
    ///
    /// # Errors
    /// As [`TraceTable::read`].
    pub fn parse(reader: impl BufRead, source: &str) -> Result<Self, Error> {
        let mut lines = reader.lines();
        let header = match lines.next() {
            Some(Ok(h)) => h,
            Some(Err(e)) => return Err(Error::Input(format!("cannot read {source}: {e}"))),
            None => return Err(Error::Input(format!("{source}: empty file, no header"))),
        };
        let names: Vec<String> = header
            .split(',')
            .map(|h| h.split(" [").next().unwrap_or(h).trim().to_owned())
            .collect();
        if names.first().map(String::as_str) != Some("t") {
            return Err(Error::Input(format!(
                "{source}: line 1: the first column must be `t [s]` (a trace.csv of flexjoint run)"
            )));
        }
        let mut t = Vec::new();
        let mut columns: Vec<Vec<f64>> = vec![Vec::new(); names.len() - 1];
        for (i, line) in lines.enumerate() {
            let n = i + 2;
            let line = line.map_err(|e| Error::Input(format!("cannot read {source}: {e}")))?;
            if line.is_empty() {
                continue;
            }
            let mut fields = line.split(',');
            let mut row = Vec::with_capacity(names.len());
            for f in fields.by_ref().take(names.len()) {
                let v: f64 = f.trim().parse().map_err(|_| {
                    Error::Input(format!("{source}: line {n}: `{f}` is not a number"))
                })?;
                row.push(v);
            }
            if row.len() != names.len() || fields.next().is_some() {
                return Err(Error::Input(format!(
                    "{source}: line {n}: expected {} fields as in the header",
                    names.len()
                )));
            }
            t.push(row[0]);
            for (c, v) in columns.iter_mut().zip(&row[1..]) {
                c.push(*v);
            }
        }
        Ok(Self {
            t,
            names: names[1..].to_vec(),
            columns,
        })
    }

    /// Number of samples (data rows).
    #[must_use]
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when the trace has no samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// The column called `name` (without unit), e.g. `q.q1`.
    #[must_use]
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| self.columns[i].as_slice())
    }

    /// Column names (without units) in file order, `t` excluded.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }
}

/// A rigid transform: `x_world = rotation · x_local + translation`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Rotation matrix.
    pub rotation: Matrix3<f64>,
    /// Translation, m.
    pub translation: Vector3<f64>,
}

impl Pose {
    /// The identity.
    pub const IDENTITY: Self = Self {
        rotation: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        translation: Vector3::new(0.0, 0.0, 0.0),
    };

    /// `self · other` (other expressed in the frame of self).
    #[must_use]
    pub fn compose(&self, other: &Self) -> Self {
        Self {
            rotation: self.rotation * other.rotation,
            translation: self.translation + self.rotation * other.translation,
        }
    }

    fn of_urdf(p: &urdf_rs::Pose) -> Self {
        Self {
            rotation: rpy_matrix(p.rpy[0], p.rpy[1], p.rpy[2]),
            translation: Vector3::new(p.xyz[0], p.xyz[1], p.xyz[2]),
        }
    }
}

/// The motion a link's parent joint allows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointMotion {
    /// No motion (fixed joint, or the root link).
    Fixed,
    /// Rotation by `q` about the unit axis (joint frame).
    Revolute(Vector3<f64>),
    /// Translation by `q` along the unit axis (joint frame).
    Prismatic(Vector3<f64>),
}

/// The shape of one `<visual>` element, in its own frame (URDF
/// conventions: cylinder and capsule along z, centred).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// Full side lengths, m.
    Box([f64; 3]),
    /// Radius and length, m.
    Cylinder { radius: f64, length: f64 },
    /// Radius and length of the cylindrical part, m.
    Capsule { radius: f64, length: f64 },
    /// Radius, m.
    Sphere(f64),
    /// A triangle mesh, vertices already scaled, m.
    Mesh {
        /// Vertex positions.
        vertices: Vec<[f32; 3]>,
        /// Vertex indices of each triangle.
        triangles: Vec<[u32; 3]>,
    },
}

/// One visual element of a link.
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// Pose of the shape in the link frame.
    pub origin: Pose,
    /// The shape.
    pub shape: Shape,
    /// The URDF material colour (RGBA, 0–1), when it has one.
    pub color: Option<[f32; 4]>,
}

/// One URDF link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Link name.
    pub name: String,
    /// Index of the parent link in [`RobotScene::links`]; `None` for the root.
    pub parent: Option<usize>,
    /// Name of the joint from the parent (`None` for the root).
    pub joint: Option<String>,
    /// Placement of the joint frame in the parent link frame.
    pub origin: Pose,
    /// Motion of the joint.
    pub motion: JointMotion,
    /// Visual elements.
    pub visuals: Vec<Visual>,
}

/// The links of a URDF in tree order (every parent before its children),
/// with their visual geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotScene {
    /// The links.
    pub links: Vec<Link>,
}

impl RobotScene {
    /// The links of `robot` and their visual geometry. Meshes are read
    /// with the places of `mesh` ([`flexjoint_rapier::resolve_uri`]);
    /// `source` names the URDF in errors.
    ///
    /// # Errors
    /// [`Error::Input`] for a URDF without exactly one root link, a
    /// joint of a kind other than fixed, revolute, continuous or
    /// prismatic, or a mesh that cannot be resolved or read.
    pub fn from_urdf(
        robot: &urdf_rs::Robot,
        mesh: &MeshOptions,
        source: &str,
    ) -> Result<Self, Error> {
        let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
        for j in &robot.joints {
            parent_joint.insert(j.child.link.as_str(), j);
        }
        let roots: Vec<&urdf_rs::Link> = robot
            .links
            .iter()
            .filter(|l| !parent_joint.contains_key(l.name.as_str()))
            .collect();
        let [root] = roots.as_slice() else {
            return Err(Error::Input(format!(
                "{source}: expected one root link, found {}",
                roots.len()
            )));
        };
        let by_name: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        let materials: HashMap<&str, [f32; 4]> = robot
            .materials
            .iter()
            .filter_map(|m| m.color.as_ref().map(|c| (m.name.as_str(), rgba(&c.rgba.0))))
            .collect();
        let mut links = Vec::new();
        let mut queue = vec![(root.name.as_str(), None::<usize>)];
        let mut seen = std::collections::HashSet::new();
        while let Some((name, parent)) = queue.pop() {
            if !seen.insert(name) {
                return Err(Error::Input(format!(
                    "{source}: link '{name}' is reached twice: the joints do not form a tree"
                )));
            }
            let Some(link) = by_name.get(name) else {
                continue;
            };
            let (joint, origin, motion) = match parent_joint.get(name) {
                None => (None, Pose::IDENTITY, JointMotion::Fixed),
                Some(j) => {
                    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
                    let axis = a.try_normalize(1e-12).unwrap_or(Vector3::z());
                    let motion = match j.joint_type {
                        urdf_rs::JointType::Fixed => JointMotion::Fixed,
                        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                            JointMotion::Revolute(axis)
                        }
                        urdf_rs::JointType::Prismatic => JointMotion::Prismatic(axis),
                        ref other => {
                            return Err(Error::Input(format!(
                                "{source}: joint '{}': {other:?} joints are not supported",
                                j.name
                            )))
                        }
                    };
                    (Some(j.name.clone()), Pose::of_urdf(&j.origin), motion)
                }
            };
            let mut visuals = Vec::new();
            for v in &link.visual {
                let color = v.material.as_ref().and_then(|m| {
                    m.color
                        .as_ref()
                        .map(|c| rgba(&c.rgba.0))
                        .or_else(|| materials.get(m.name.as_str()).copied())
                });
                let shape = shape_of(&v.geometry, mesh, source, name)?;
                visuals.push(Visual {
                    origin: Pose::of_urdf(&v.origin),
                    shape,
                    color,
                });
            }
            let index = links.len();
            links.push(Link {
                name: name.to_owned(),
                parent,
                joint,
                origin,
                motion,
                visuals,
            });
            // children in reverse so that they come out in file order
            for j in robot.joints.iter().rev() {
                if j.parent.link == name && by_name.contains_key(j.child.link.as_str()) {
                    queue.push((j.child.link.as_str(), Some(index)));
                }
            }
        }
        Ok(Self { links })
    }

    /// World pose of every link (in the order of [`RobotScene::links`]) for
    /// the joint positions `q(joint name)` (rad or m; a moving joint `q`
    /// does not know stays at 0): `T_link = T_parent · T_origin · M(q)`
    /// with `M` the rotation `Rot(axis, q)` or the translation `axis · q`.
    #[must_use]
    pub fn poses(&self, q: &dyn Fn(&str) -> Option<f64>) -> Vec<Pose> {
        let mut out: Vec<Pose> = Vec::with_capacity(self.links.len());
        for l in &self.links {
            let parent = l.parent.map_or(Pose::IDENTITY, |p| out[p]);
            let qi = l.joint.as_deref().and_then(q).unwrap_or(0.0);
            let motion = match l.motion {
                JointMotion::Fixed => Pose::IDENTITY,
                JointMotion::Revolute(a) => Pose {
                    rotation: *nalgebra::Rotation3::from_axis_angle(
                        &nalgebra::Unit::new_unchecked(a),
                        qi,
                    )
                    .matrix(),
                    translation: Vector3::zeros(),
                },
                JointMotion::Prismatic(a) => Pose {
                    rotation: Matrix3::identity(),
                    translation: a * qi,
                },
            };
            out.push(parent.compose(&l.origin).compose(&motion));
        }
        out
    }

    /// Index of the link called `name`.
    #[must_use]
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }
}

#[allow(clippy::cast_possible_truncation)]
fn rgba(c: &[f64; 4]) -> [f32; 4] {
    [c[0] as f32, c[1] as f32, c[2] as f32, c[3] as f32]
}

fn check_dim(v: f64, link: &str, source: &str) -> Result<f64, Error> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(Error::Input(format!(
            "{source}: link '{link}': visual dimension {v} must be positive"
        )))
    }
}

fn shape_of(
    g: &urdf_rs::Geometry,
    mesh: &MeshOptions,
    source: &str,
    link: &str,
) -> Result<Shape, Error> {
    let d = |v| check_dim(v, link, source);
    Ok(match g {
        urdf_rs::Geometry::Box { size } => Shape::Box([d(size[0])?, d(size[1])?, d(size[2])?]),
        urdf_rs::Geometry::Cylinder { radius, length } => Shape::Cylinder {
            radius: d(*radius)?,
            length: d(*length)?,
        },
        urdf_rs::Geometry::Capsule { radius, length } => Shape::Capsule {
            radius: d(*radius)?,
            length: d(*length)?,
        },
        urdf_rs::Geometry::Sphere { radius } => Shape::Sphere(d(*radius)?),
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.as_ref().map_or([1.0; 3], |s| s.0);
            let path = flexjoint_rapier::resolve_uri(filename, mesh).map_err(|e| {
                Error::Input(format!(
                    "{source}: link '{link}': visual mesh '{filename}': {e}"
                ))
            })?;
            read_mesh(&path, scale).map_err(|e| {
                Error::Input(format!(
                    "{source}: link '{link}': visual mesh '{filename}' (resolved to {}): {e}",
                    path.display()
                ))
            })?
        }
    })
}

/// Reads an STL, OBJ or COLLADA file into one triangle mesh, scaled per
/// axis ([`flexjoint_rapier::read_triangle_mesh`], the reader of the
/// collision meshes), in the single precision of the viewer.
fn read_mesh(path: &Path, scale: [f64; 3]) -> Result<Shape, String> {
    let mesh = flexjoint_rapier::read_triangle_mesh(path, scale)?;
    #[allow(clippy::cast_possible_truncation)]
    let vertices = mesh
        .vertices
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    Ok(Shape::Mesh {
        vertices,
        triangles: mesh.triangles,
    })
}

/// Where the instrument meets the tissue: the deepest point of the link
/// colliders below the tissue surface (a support point along the inward
/// normal), projected onto the surface, or `None` when no collider reaches
/// below it. `poses[i]` is the world pose of model body `i`; `surface` and
/// `normal` (outward, unit) define the face.
#[must_use]
pub fn tissue_contact_point(
    colliders: &[LinkCollider],
    poses: &[Pose],
    surface: &Vector3<f64>,
    normal: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    use flexjoint_rapier_math::{na, pose_of};
    let mut best: Option<(f64, Vector3<f64>)> = None;
    let inward = -normal;
    for c in colliders {
        let Some(body) = poses.get(c.body) else {
            continue;
        };
        let shape = c.hull.as_ref().unwrap_or(&c.shape);
        let Some(support) = shape.as_support_map() else {
            continue;
        };
        let world = pose_of(body) * c.local;
        let p = na(support.support_point(&world, flexjoint_rapier_math::vec(&inward)));
        let depth = (surface - p).dot(normal);
        if depth > 0.0 && best.is_none_or(|(d, _)| depth > d) {
            best = Some((depth, p + normal * depth));
        }
    }
    best.map(|(_, p)| p)
}

/// nalgebra ↔ glam (the math types of rapier3d and parry).
mod flexjoint_rapier_math {
    use nalgebra::Vector3;
    use rapier3d_f64::math::{Matrix, Pose as GPose, Rotation, Vector};

    pub(crate) fn vec(v: &Vector3<f64>) -> Vector {
        Vector::new(v.x, v.y, v.z)
    }

    pub(crate) fn na(v: Vector) -> Vector3<f64> {
        Vector3::new(v.x, v.y, v.z)
    }

    pub(crate) fn pose_of(p: &super::Pose) -> GPose {
        let m = &p.rotation;
        let mat = Matrix::from_cols(
            Vector::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]),
            Vector::new(m[(0, 1)], m[(1, 1)], m[(2, 1)]),
            Vector::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]),
        );
        GPose::from_parts(vec(&p.translation), Rotation::from_mat3(&mat).normalize())
    }
}

/// Everything a recording is made of: the scenario, the robot, its links,
/// the colliders (for the contact point) and the trace.
#[derive(Debug)]
pub struct RunData {
    /// The scenario (with the overrides applied).
    pub scenario: flexjoint_scenario::Scenario,
    /// The robot of the scenario.
    pub robot: flexjoint_model::Robot,
    /// Its URDF links and visuals.
    pub scene: RobotScene,
    /// Collision shapes of the moving bodies (empty without an environment).
    pub colliders: Vec<LinkCollider>,
    /// The trace.
    pub trace: TraceTable,
}

impl RunData {
    /// Loads the scenario file `scenario` (with `overrides`, as
    /// `flexjoint run --set`), its robot and URDF, and the trace
    /// `trace_csv`.
    ///
    /// # Errors
    /// [`Error::Input`] naming the file for an unreadable or invalid
    /// scenario, robot, URDF, mesh or trace, or a trace whose columns do
    /// not name the robot's joints.
    pub fn load(scenario: &Path, overrides: &[String], trace_csv: &Path) -> Result<Self, Error> {
        let (scenario, dir) = flexjoint_scenario::Scenario::from_file(scenario, overrides)
            .map_err(|e| Error::Input(e.to_string()))?;
        let robot_file = dir.join(&scenario.robot);
        let robot = flexjoint_model::Robot::from_file(&robot_file)
            .map_err(|e| Error::Input(e.to_string()))?;
        let urdf_path: PathBuf =
            flexjoint_rapier::urdf_path(&robot_file).map_err(|e| Error::Input(e.to_string()))?;
        let shown = urdf_path.display().to_string();
        let text = flexjoint_model::read_input_file(&urdf_path, "URDF")
            .map_err(|e| Error::Input(e.to_string()))?;
        let urdf =
            flexjoint_model::parse_urdf(&text, &shown).map_err(|e| Error::Input(e.to_string()))?;
        let mesh =
            MeshOptions::for_robot_file(&robot_file).map_err(|e| Error::Input(e.to_string()))?;
        let scene = RobotScene::from_urdf(&urdf, &mesh, &shown)?;
        let colliders = if scenario.environment.is_some() {
            flexjoint_rapier::link_colliders_with(&robot.model, &text, &shown, &mesh)
                .map_err(|e| Error::Input(e.to_string()))?
        } else {
            Vec::new()
        };
        let trace = TraceTable::read(trace_csv)?;
        for j in robot.model.joint_names() {
            if trace.column(&format!("q.{j}")).is_none() {
                return Err(Error::Input(format!(
                    "{}: no column q.{j}: not a trace of robot '{}'",
                    trace_csv.display(),
                    robot.name
                )));
            }
        }
        Ok(Self {
            scenario,
            robot,
            scene,
            colliders,
            trace,
        })
    }

    /// Joint positions of sample `k` from the columns `prefix.<joint>`
    /// (`q`, `q_d` or `q_hat`), as a lookup by joint name; `None` when the
    /// trace has no such columns.
    #[must_use]
    pub fn joint_lookup(&self, prefix: &str, k: usize) -> Option<HashMap<String, f64>> {
        let mut m = HashMap::new();
        for j in self.robot.model.joint_names() {
            let c = self.trace.column(&format!("{prefix}.{j}"))?;
            m.insert(j.to_owned(), *c.get(k)?);
        }
        Some(m)
    }
}
