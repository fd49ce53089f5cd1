//! A first robot file for any URDF: documented default flexible-joint data
//! derived from the link-side inertia, each to be replaced by measured
//! data.

use std::fmt::Write as _;
use std::path::Path;

use crate::{crba, Data, JointKind, Model, ModelError};

/// Gear ratio `N` of every joint written by [`init_robot_file`] (rad/rad,
/// or rad/m for a prismatic joint).
pub const INIT_GEAR_RATIO: f64 = 100.0;
/// Reflected motor inertia `N² J` as a fraction of the link-side inertia
/// `M_jj(q₀)` in [`init_robot_file`].
pub const INIT_REFLECTED_FRACTION: f64 = 1.0;
/// Locked-motor elastic-mode frequency `√(K / M_jj(q₀)) / 2π`, Hz, of
/// [`init_robot_file`].
pub const INIT_ELASTIC_FREQUENCY_HZ: f64 = 10.0;

/// What [`init_robot_file`] writes next to the joint data.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct InitOptions {
    /// Rigid joints (`rigid = true`) instead of elastic ones.
    pub rigid: bool,
    /// Write `repair_inertia = true`.
    pub repair_inertia: bool,
    /// `packages` entries (name, directory relative to the robot file).
    pub packages: Vec<(String, String)>,
    /// Packages named by the URDF that were not found (written as a
    /// commented entry to fill in).
    pub missing_packages: Vec<String>,
}

/// The text of a robot TOML file for `model`, whose URDF is at `urdf`
/// relative to the file.
///
/// Every moving joint gets defaults derived from the link-side inertia
/// `M_jj(q₀)` at the neutral configuration `q₀` (each joint at 0, or at
/// the nearer limit when 0 is outside its limits), computed by the
/// composite-rigid-body algorithm:
/// - gear ratio `N =` [`INIT_GEAR_RATIO`];
/// - motor inertia `J = ρ M_jj(q₀) / N²` with `ρ =`
///   [`INIT_REFLECTED_FRACTION`], so that the reflected inertia `N² J` is
///   that fraction of the link-side inertia;
/// - stiffness `K = M_jj(q₀) (2π f)²` with `f =`
///   [`INIT_ELASTIC_FREQUENCY_HZ`], the locked-motor elastic frequency;
///   `rigid = true` instead with [`InitOptions::rigid`];
/// - motor damping `B = 0` and no link friction.
///
/// Each value carries the comment "to be replaced by measured data". The
/// numbers are written so that they read back to the same bits.
///
/// # Errors
/// [`ModelError`] if the mass matrix cannot be computed (it can for every
/// model that loaded).
pub fn init_robot_file(
    model: &Model,
    urdf: &Path,
    options: &InitOptions,
) -> Result<String, ModelError> {
    let q0 = nalgebra::DVector::from_iterator(
        model.dof(),
        model
            .bodies()
            .iter()
            .map(|b| 0.0_f64.clamp(b.limits.lower, b.limits.upper)),
    );
    let mut data = Data::new(model);
    let m = crba(model, &mut data, &q0)?.clone();
    let n = INIT_GEAR_RATIO;
    let omega = 2.0 * std::f64::consts::PI * INIT_ELASTIC_FREQUENCY_HZ;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Robot file of {} written by `flexjoint robot init` (docs/robots.md).",
        model.name()
    );
    let _ = writeln!(
        s,
        "# Every joint value below is a documented default derived from the URDF, to be replaced by"
    );
    let _ = writeln!(
        s,
        "# measured data: N = {n:?}; J = {INIT_REFLECTED_FRACTION:?} M_jj(q0) / N^2 (reflected inertia N^2 J equal to"
    );
    let _ = writeln!(
        s,
        "# {INIT_REFLECTED_FRACTION:?} x the link-side inertia M_jj at q0); K = M_jj(q0) (2 pi {INIT_ELASTIC_FREQUENCY_HZ:?} Hz)^2 (locked-motor elastic mode"
    );
    let _ = writeln!(
        s,
        "# at {INIT_ELASTIC_FREQUENCY_HZ:?} Hz); B = 0; no link friction. q0 = [{}].",
        q0.iter()
            .map(|x| format!("{x:?}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(s, "name = {}", toml_string(model.name()));
    let _ = writeln!(
        s,
        "urdf = {}",
        toml_string(&urdf.to_string_lossy().replace('\\', "/"))
    );
    let g = model.gravity();
    let _ = writeln!(
        s,
        "gravity = [{:?}, {:?}, {:?}]   # m/s^2 in the URDF root frame",
        g.x, g.y, g.z
    );
    if options.repair_inertia {
        let _ = writeln!(
            s,
            "repair_inertia = true   # the URDF's inertials needed the projection (docs/model.md)"
        );
    }
    if !options.packages.is_empty() || !options.missing_packages.is_empty() {
        let entries: Vec<String> = options
            .packages
            .iter()
            .map(|(k, v)| format!("{} = {}", toml_key(k), toml_string(v)))
            .collect();
        if !entries.is_empty() {
            let _ = writeln!(
                s,
                "packages = {{ {} }}   # package:// directories, relative to this file",
                entries.join(", ")
            );
        }
        for p in &options.missing_packages {
            let _ = writeln!(
                s,
                "# package '{p}' of the URDF was not found: add it to packages = {{ {} = \"<dir>\" }}",
                toml_key(p)
            );
        }
    }
    for (j, b) in model.bodies().iter().enumerate() {
        let mjj = m[(j, j)];
        let (unit_m, unit_k, unit_b) = match b.kind {
            JointKind::Revolute => ("kg.m^2", "N.m/rad", "N.m.s/rad"),
            JointKind::Prismatic => ("kg", "N/m", "N.s/m"),
        };
        let _ = writeln!(s);
        let _ = writeln!(
            s,
            "[joints.{}]   # {:?}, M_jj(q0) = {mjj:e} {unit_m}",
            toml_key(&b.joint),
            b.kind
        );
        if options.rigid {
            let _ = writeln!(s, "rigid = true   # to be replaced by measured data");
        } else {
            let k = mjj * omega * omega;
            let _ = writeln!(
                s,
                "stiffness = {k:?}   # K, {unit_k}: to be replaced by measured data"
            );
        }
        let _ = writeln!(
            s,
            "gear_ratio = {n:?}   # N: to be replaced by measured data"
        );
        let j_m = INIT_REFLECTED_FRACTION * mjj / (n * n);
        let _ = writeln!(
            s,
            "motor_inertia = {j_m:?}   # J, kg.m^2 (N^2 J = {:e} {unit_m}): to be replaced by measured data",
            j_m * n * n
        );
        let _ = writeln!(
            s,
            "motor_damping = 0.0   # B, {unit_b}: to be replaced by measured data"
        );
        let _ = writeln!(
            s,
            "# friction = {{ coulomb = 0.0, stiction = 0.0, viscous = 0.0, stribeck = 0.0 }}   # none: to be replaced by measured data"
        );
    }
    Ok(s)
}

/// A TOML basic string.
fn toml_string(v: &str) -> String {
    let mut out = String::from("\"");
    for c in v.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_control() => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A TOML key: bare when it can be, quoted otherwise.
fn toml_key(k: &str) -> String {
    if !k.is_empty()
        && k.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        k.to_owned()
    } else {
        toml_string(k)
    }
}
