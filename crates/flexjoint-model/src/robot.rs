//! Robot files: a URDF plus the flexible-joint data of each joint.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use flexjoint_core::{JointParams, Stribeck, Transmission};
use nalgebra::Vector3;
use serde::Deserialize;

use crate::urdf::one_line;
use crate::{Model, ModelError};

/// A robot: its rigid-body [`Model`] and one [`JointParams`] per generalized
/// coordinate.
///
/// Read from a robot TOML file:
///
/// ```toml
/// name = "rcmm"                   # optional, defaults to the URDF robot name
/// urdf = "rcmm.urdf"              # relative to this file
/// gravity = [0.0, 0.0, -9.81]     # optional, m/s² in the URDF root frame
///
/// [joints.q1]                     # a URDF joint name
/// stiffness = 160.0               # K (N·m/rad or N/m); or rigid = true
/// gear_ratio = 360.0              # N
/// motor_inertia = 1.42e-5         # J, kg·m²
/// motor_damping = 3.72e-5         # B, N·m·s/rad (default 0)
/// friction = { coulomb = 13.04, stiction = 1.05, viscous = 12.79, stribeck = 24.6 }
///
/// [links.link1]                   # optional: replaces a moving body's inertial
/// mass = 5.92                     # kg
/// com = [0.0, 0.30, 0.16]         # centre of mass in the link frame, m
/// inertia = [0.107, 0.0, 0.0, 0.0507, 0.0473, 0.0612]  # ixx ixy ixz iyy iyz izz about the com, kg·m²
/// ```
///
/// A `[links.<name>]` table names a link that moves with a joint (the
/// child link of a moving joint) and gives the inertial of the whole body,
/// links fixed to it included, in that link's frame; identified models
/// (`flexjoint identify`) are written this way.
///
/// or from a bare URDF, in which case every joint is rigid and directly
/// driven ([`JointParams::direct_drive`]). A URDF joint without a
/// `[joints.<name>]` table is also direct drive.
///
/// # Example
/// ```no_run
/// let robot = flexjoint_model::Robot::from_file("robots/rcmm/rcmm.toml")?;
/// assert_eq!(robot.model.dof(), 3);
/// # Ok::<(), flexjoint_model::ModelError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Robot name.
    pub name: String,
    /// Rigid-body model, with the file's gravity.
    pub model: Model,
    /// Transmission data per joint, in generalized-coordinate order.
    pub joints: Vec<JointParams>,
    /// The file it was read from.
    pub source: PathBuf,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotToml {
    name: Option<String>,
    urdf: PathBuf,
    gravity: Option<[f64; 3]>,
    #[serde(default)]
    joints: BTreeMap<String, JointToml>,
    #[serde(default)]
    links: BTreeMap<String, LinkToml>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LinkToml {
    mass: f64,
    com: [f64; 3],
    inertia: [f64; 6],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct JointToml {
    stiffness: Option<f64>,
    #[serde(default)]
    rigid: bool,
    gear_ratio: f64,
    motor_inertia: f64,
    #[serde(default)]
    motor_damping: f64,
    #[serde(default)]
    friction: Stribeck,
}

impl Robot {
    /// A robot from a rigid-body model and one [`JointParams`] per
    /// generalized coordinate, named after the model and read from no file
    /// (`source` empty): for robots built in code, or variants of a robot
    /// read from a file (e.g. with other friction data). The joint data are
    /// not checked here; the plants, observers and controllers built on the
    /// robot check them.
    #[must_use]
    pub fn from_parts(model: Model, joints: Vec<JointParams>) -> Self {
        Self {
            name: model.name().to_owned(),
            model,
            joints,
            source: PathBuf::new(),
        }
    }
}

/// Renders a TOML parse or schema error as one line: line, column, the
/// text of that line (which names the key or table) and the message.
#[must_use]
pub fn describe_toml_error(text: &str, e: &toml::de::Error) -> String {
    let msg = one_line(e.message());
    match e.span() {
        Some(span) => format!("{}: {msg}", describe_location(text, span.start)),
        None => msg,
    }
}

/// Names a byte offset of a TOML text as `line L, column C (`<text of the
/// line>`)`, the location part of [`describe_toml_error`].
#[must_use]
pub fn describe_location(text: &str, offset: usize) -> String {
    let mut start = offset.min(text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let before = &text[..start];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    let col = start - line_start + 1;
    let src: String = text[line_start..]
        .lines()
        .next()
        .unwrap_or("")
        .trim()
        .chars()
        .take(60)
        .collect();
    format!("line {line}, column {col} (`{src}`)")
}

impl Robot {
    /// Reads a robot TOML file, or a URDF file (by the `.urdf` extension,
    /// or content starting with `<`).
    ///
    /// # Errors
    /// [`ModelError`] naming the file and element: unreadable file,
    /// malformed TOML or URDF, unknown keys, flexible parameters for a joint
    /// the URDF does not have (or a fixed one), non-positive K, N or J.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ModelError::Io {
            path: shown.clone(),
            source,
        })?;
        let is_urdf = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
            || text.trim_start().starts_with('<');
        if is_urdf {
            let model = Model::from_urdf_str(&text, &shown)?;
            return Ok(Self {
                name: model.name().to_owned(),
                joints: vec![JointParams::direct_drive(); model.dof()],
                model,
                source: path.to_path_buf(),
            });
        }
        Self::from_toml_str(&text, path)
    }

    /// Parses robot TOML text; `path` is where it came from (relative URDF
    /// paths are resolved against its directory).
    ///
    /// # Errors
    /// As [`Robot::from_file`].
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self, ModelError> {
        let shown = path.display().to_string();
        let file: RobotToml = toml::from_str(text).map_err(|e| ModelError::Parse {
            path: shown.clone(),
            message: describe_toml_error(text, &e),
        })?;
        let urdf_path = path.parent().unwrap_or(Path::new("")).join(&file.urdf);
        let mut model = Model::from_urdf_file(&urdf_path)?;
        if let Some(g) = file.gravity {
            if g.iter().any(|x| !x.is_finite()) {
                return Err(ModelError::invalid(
                    &shown,
                    "gravity",
                    format!("{g:?} is not finite"),
                ));
            }
            model.set_gravity(Vector3::new(g[0], g[1], g[2]));
        }
        if !file.links.is_empty() {
            model = override_inertials(model, &file.links, &shown)?;
        }
        let mut joints = vec![JointParams::direct_drive(); model.dof()];
        for (name, j) in &file.joints {
            let el = format!("joints.{name}");
            let Some(i) = model.joint_index(name) else {
                let known: Vec<&str> = model.joint_names().collect();
                return Err(ModelError::invalid(
                    &shown,
                    el,
                    format!(
                        "no moving joint '{name}' in {} (moving joints: {})",
                        urdf_path.display(),
                        known.join(", ")
                    ),
                ));
            };
            let transmission = match (j.rigid, j.stiffness) {
                (true, None) => Transmission::Rigid,
                (false, Some(k)) => Transmission::Elastic { stiffness: k },
                (true, Some(_)) => {
                    return Err(ModelError::invalid(
                        &shown,
                        el,
                        "give either stiffness or rigid = true, not both",
                    ))
                }
                (false, None) => {
                    return Err(ModelError::invalid(
                        &shown,
                        el,
                        "stiffness is missing (or set rigid = true)",
                    ))
                }
            };
            let p = JointParams {
                transmission,
                gear_ratio: j.gear_ratio,
                motor_inertia: j.motor_inertia,
                motor_damping: j.motor_damping,
                friction: j.friction,
            };
            p.validate(name).map_err(|e| {
                // core messages start with "joint <name>: "; keep the rest
                let msg = e.to_string();
                let msg = msg
                    .strip_prefix(&format!("joint {name}: "))
                    .unwrap_or(&msg)
                    .to_owned();
                ModelError::invalid(&shown, el.clone(), msg)
            })?;
            joints[i] = p;
        }
        Ok(Self {
            name: file.name.unwrap_or_else(|| model.name().to_owned()),
            model,
            joints,
            source: path.to_path_buf(),
        })
    }
}

/// Replaces the inertials of the bodies named in `links` (mass, centre of
/// mass, inertia about the centre of mass in link axes).
fn override_inertials(
    model: Model,
    links: &BTreeMap<String, LinkToml>,
    shown: &str,
) -> Result<Model, ModelError> {
    let mut pi = model.inertial_parameters();
    for (name, l) in links {
        let el = format!("links.{name}");
        let Some(i) = model.bodies().iter().position(|b| &b.link == name) else {
            let known: Vec<&str> = model.bodies().iter().map(|b| b.link.as_str()).collect();
            return Err(ModelError::invalid(
                shown,
                el,
                format!(
                    "no moving link '{name}' (links moved by a joint: {})",
                    known.join(", ")
                ),
            ));
        };
        let values = std::iter::once(l.mass).chain(l.com).chain(l.inertia);
        if let Some(x) = values.clone().find(|x| !x.is_finite()) {
            return Err(ModelError::invalid(shown, el, format!("{x} is not finite")));
        }
        let [ixx, ixy, ixz, iyy, iyz, izz] = l.inertia;
        let i_c = nalgebra::Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
        crate::check_inertia(l.mass, &i_c).map_err(|e| ModelError::invalid(shown, &el, e))?;
        let c = Vector3::from(l.com);
        let body = crate::spatial::RigidInertia::from_com(l.mass, &c, &i_c);
        pi.rows_mut(10 * i, 10)
            .copy_from_slice(&body.to_parameters());
    }
    model.with_inertial_parameters(&pi)
}
