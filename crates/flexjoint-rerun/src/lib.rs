//! Rerun recordings of flexjoint runs (docs/viewing.md).
//!
//! A recording holds, on a `sim_time` timeline (one row per trace sample):
//! the world pose of every URDF link from forward kinematics of the trace's
//! `q` with its visual geometry and joint axes, the reference pose (`q_d`)
//! and the estimated pose (`q_hat`) as ghosts, the port ring and the tissue
//! with the contact point and force arrow, and scalar plots of q, q_d,
//! q_hat, deflection, tau, sigma_hat and the contact quantities.
//!
//! The scene (links, visuals, poses, trace, contact point: [`scene`]) is
//! computed without Rerun; writing the recording needs the `rerun` feature
//! of this crate. Without it [`write_recording`] returns
//! [`Error::FeatureMissing`].

use std::path::{Path, PathBuf};

pub mod scene;

#[cfg(feature = "rerun")]
mod log;

pub use scene::{Pose, RobotScene, RunData, TraceTable};

/// The Rerun version this crate writes (viewers of the same minor version
/// read it).
pub const RERUN_VERSION: &str = "0.36.3";

/// How to build a flexjoint that writes recordings.
pub const FEATURE_HINT: &str = "rebuild with the `rerun` feature: cargo install --path \
     crates/flexjoint-cli --features rerun (or cargo build --release -p flexjoint-cli \
     --features rerun)";

/// True when this build can write recordings (the `rerun` feature).
pub const AVAILABLE: bool = cfg!(feature = "rerun");

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Built without the `rerun` feature.
    #[error("this flexjoint was built without Rerun support; {FEATURE_HINT}")]
    FeatureMissing,
    /// No `rerun` viewer executable on `PATH`.
    #[error(
        "the Rerun viewer is not installed (no `rerun` executable on PATH); install it with \
         `pip install rerun-sdk=={RERUN_VERSION}` or `cargo install rerun-cli --version \
         {RERUN_VERSION} --locked`, or write a file with --rerun FILE and open it later"
    )]
    ViewerMissing,
    /// The recording file cannot be created or written.
    #[error("cannot write the recording {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Unreadable or invalid input (scenario, robot, URDF, mesh, trace,
    /// run folder); the message names the file.
    #[error("{0}")]
    Input(String),
    /// The Rerun SDK failed while logging.
    #[error("rerun: {0}")]
    Sdk(String),
}

/// Where a recording goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Sink {
    /// An .rrd file.
    File(PathBuf),
    /// A newly started viewer (`rerun` on `PATH`).
    Spawn,
}

/// What was written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RecordingStats {
    /// Samples on the `sim_time` timeline (rows of trace.csv).
    pub samples: usize,
    /// Links logged per pose (true, reference, estimate).
    pub links: usize,
}

/// The `rerun` executable on `PATH`, if any.
#[must_use]
pub fn find_viewer() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|d| d.join("rerun"))
        .find(|p| p.is_file())
}

/// Checks, before a run, that `sink` can be written: the feature is built
/// in, the viewer exists for [`Sink::Spawn`], and the file can be created
/// for [`Sink::File`] (it is created empty and removed again when it did
/// not exist).
///
/// # Errors
/// [`Error::FeatureMissing`], [`Error::ViewerMissing`] or [`Error::Write`].
pub fn check_sink(sink: &Sink) -> Result<(), Error> {
    if !AVAILABLE {
        return Err(Error::FeatureMissing);
    }
    match sink {
        Sink::Spawn => find_viewer().map(|_| ()).ok_or(Error::ViewerMissing),
        Sink::File(path) => {
            let existed = path.exists();
            std::fs::OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(false)
                .open(path)
                .map_err(|e| Error::Write {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
            if !existed {
                let _ = std::fs::remove_file(path);
            }
            Ok(())
        }
    }
}

/// Writes the recording of `data` (docs/viewing.md lists the entities) to
/// `sink`.
///
/// # Errors
/// [`Error::FeatureMissing`] without the `rerun` feature;
/// [`Error::ViewerMissing`] for [`Sink::Spawn`] without a viewer;
/// [`Error::Write`] when the file cannot be written; [`Error::Sdk`] when
/// the SDK refuses data.
pub fn write_recording(data: &RunData, sink: &Sink) -> Result<RecordingStats, Error> {
    #[cfg(feature = "rerun")]
    {
        log::write(data, sink)
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = (data, sink);
        Err(Error::FeatureMissing)
    }
}

/// Every data chunk of the recording at `path`, decoded (to read a
/// recording back; the `rerun` feature).
///
/// # Errors
/// [`Error::Input`] when the file cannot be read or is not a recording.
#[cfg(feature = "rerun")]
pub fn read_chunks(path: &Path) -> Result<Vec<rerun::log::Chunk>, Error> {
    log::read_chunks(path)
}

/// The scenario file a run folder was written from: the `scenario` entry
/// of its summary.json (the path as given to `flexjoint run`, relative to
/// the directory it ran in).
///
/// # Errors
/// [`Error::Input`] when summary.json cannot be read or has no `scenario`.
pub fn scenario_of_run(run_dir: &Path) -> Result<PathBuf, Error> {
    let path = run_dir.join("summary.json");
    let text = std::fs::read_to_string(&path).map_err(|e| {
        Error::Input(format!(
            "cannot read {}: {e} (not a run folder of flexjoint run?)",
            path.display()
        ))
    })?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::Input(format!("{}: not valid JSON: {e}", path.display())))?;
    v["scenario"]
        .as_str()
        .map(PathBuf::from)
        .ok_or_else(|| Error::Input(format!("{}: no \"scenario\" entry", path.display())))
}

/// Writes the recording of the run folder `run_dir` (its trace.csv) with
/// the scenario `scenario` (default: [`scenario_of_run`]) and its
/// `overrides` to `sink`.
///
/// # Errors
/// As [`RunData::load`] and [`write_recording`]; [`Error::Input`] when the
/// scenario file named by summary.json no longer exists (pass it
/// explicitly).
pub fn write_run_folder(
    run_dir: &Path,
    scenario: Option<&Path>,
    overrides: &[String],
    sink: &Sink,
) -> Result<RecordingStats, Error> {
    check_sink(sink)?;
    let scenario = match scenario {
        Some(s) => s.to_path_buf(),
        None => {
            let s = scenario_of_run(run_dir)?;
            if !s.is_file() {
                return Err(Error::Input(format!(
                    "{}: the scenario {} named by summary.json is not a file here; pass it \
                     with --scenario",
                    run_dir.display(),
                    s.display()
                )));
            }
            s
        }
    };
    let data = RunData::load(&scenario, overrides, &run_dir.join("trace.csv"))?;
    write_recording(&data, sink)
}
