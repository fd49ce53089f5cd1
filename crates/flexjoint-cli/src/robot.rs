//! `flexjoint robot init`: a first robot file for a URDF.

use std::path::{Component, Path, PathBuf};

use flexjoint_model::{init_robot_file, InitOptions, Robot};

use crate::args::{report_warnings, LoadFlags};
use crate::error::CliError;

/// Arguments of `flexjoint robot`.
#[derive(Debug, clap::Args)]
pub struct RobotArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: RobotCommand,
}

/// The subcommands of `flexjoint robot`.
#[derive(Debug, clap::Subcommand)]
pub enum RobotCommand {
    /// Write a robot file for a URDF with documented default joint data (docs/robots.md).
    Init(InitArgs),
}

/// Arguments of `flexjoint robot init`.
#[derive(Debug, clap::Args)]
pub struct InitArgs {
    /// The URDF.
    #[arg(value_name = "URDF")]
    pub urdf: PathBuf,
    /// The robot file to write (refused if it exists, unless --force).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Rigid joints (rigid = true) instead of elastic ones.
    #[arg(long)]
    pub rigid: bool,
    /// Overwrite an existing --out file.
    #[arg(long)]
    pub force: bool,
    /// Inertia repair and strictness of the loader.
    #[command(flatten)]
    pub load: LoadFlags,
}

/// Runs `flexjoint robot ...`; returns what goes to stdout.
///
/// # Errors
/// [`CliError::Input`] for an unusable URDF or output path.
pub fn run(args: &RobotArgs) -> Result<String, CliError> {
    match &args.command {
        RobotCommand::Init(a) => init(a),
    }
}

fn init(a: &InitArgs) -> Result<String, CliError> {
    let options = flexjoint_model::LoadOptions {
        repair_inertia: a.load.repair_inertia,
    };
    if !a
        .urdf
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("urdf"))
    {
        return Err(CliError::Input(format!(
            "{}: expected a URDF (.urdf)",
            a.urdf.display()
        )));
    }
    let robot =
        Robot::from_file_with(&a.urdf, options).map_err(|e| CliError::Input(e.to_string()))?;
    report_warnings(robot.model.warnings(), a.load.strict)?;
    let out = &a.out;
    if out.exists() && !a.force {
        return Err(CliError::Input(format!(
            "--out {}: exists (pass --force to overwrite it)",
            out.display()
        )));
    }
    let out_dir = absolute(out.parent().unwrap_or(Path::new("")));
    let urdf_abs = absolute(&a.urdf);
    let urdf_dir = urdf_abs.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut init = InitOptions {
        rigid: a.rigid,
        repair_inertia: a.load.repair_inertia,
        ..InitOptions::default()
    };
    for name in package_names(&a.urdf) {
        match find_package(&name, &urdf_dir) {
            Some(dir) => init.packages.push((
                name,
                relative(&out_dir, &dir)
                    .to_string_lossy()
                    .replace('\\', "/"),
            )),
            None => init.missing_packages.push(name),
        }
    }
    let urdf_rel = relative(&out_dir, &urdf_abs);
    let text = init_robot_file(&robot.model, &urdf_rel, &init)?;
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(|e| {
            CliError::Input(format!(
                "--out {}: cannot create the directory: {e}",
                out.display()
            ))
        })?;
    }
    std::fs::write(out, &text)
        .map_err(|e| CliError::Input(format!("--out {}: cannot write: {e}", out.display())))?;
    Ok(format!(
        "wrote {} ({} joints, {}): every value is a default to be replaced by measured data (docs/robots.md)\n",
        out.display(),
        robot.model.dof(),
        if a.rigid { "rigid" } else { "elastic" }
    ))
}

/// The package names of the URDF's `package://` mesh URIs, sorted, each
/// once.
fn package_names(urdf: &Path) -> Vec<String> {
    let Ok(text) = flexjoint_model::read_input_file(urdf, "URDF") else {
        return Vec::new();
    };
    let mut names: Vec<String> = text
        .split("package://")
        .skip(1)
        .filter_map(|rest| rest.split('/').next())
        .filter(|n| !n.is_empty() && !n.contains(['"', '\'', '<', '>']))
        .map(str::to_owned)
        .collect();
    names.sort();
    names.dedup();
    names
}

/// A package's directory: an ancestor of the URDF's directory with its
/// name, else a `ROS_PACKAGE_PATH` root's entry.
fn find_package(name: &str, urdf_dir: &Path) -> Option<PathBuf> {
    let mut a = Some(urdf_dir);
    while let Some(d) = a {
        if d.file_name().is_some_and(|f| f == name) {
            return Some(d.to_path_buf());
        }
        a = d.parent();
    }
    let roots = std::env::var_os("ROS_PACKAGE_PATH")?;
    std::env::split_paths(&roots)
        .map(|r| r.join(name))
        .find(|d| d.is_dir())
        .map(|d| absolute(&d))
}

/// `p` as an absolute path without `.` and `..` (through the file system
/// when it exists).
fn absolute(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let base = std::env::current_dir().unwrap_or_default();
    let mut out = PathBuf::new();
    for c in base.join(p).components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// `to` relative to the directory `from` (both absolute).
fn relative(from: &Path, to: &Path) -> PathBuf {
    let f: Vec<Component> = from.components().collect();
    let t: Vec<Component> = to.components().collect();
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut out = PathBuf::new();
    for _ in common..f.len() {
        out.push("..");
    }
    for c in &t[common..] {
        out.push(c);
    }
    if out.as_os_str().is_empty() {
        out.push(".");
    }
    out
}
