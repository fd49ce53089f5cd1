//! `flexjoint view`: a Rerun recording of an existing run folder, and the
//! `--rerun` / `--rerun-spawn` options of `flexjoint run` (docs/viewing.md).

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::CliError;

/// Arguments of `flexjoint view`.
#[derive(Debug, Args)]
pub struct ViewArgs {
    /// Run folder written by `flexjoint run` (trace.csv, summary.json).
    pub run_dir: PathBuf,
    /// Recording to write (.rrd).
    #[arg(long, value_name = "FILE", required_unless_present = "spawn")]
    pub out: Option<PathBuf>,
    /// Open the recording in a Rerun viewer (`rerun` on PATH).
    #[arg(long)]
    pub spawn: bool,
    /// Scenario file of the run (default: the one named in summary.json,
    /// relative to the current directory).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// The `--set` overrides the run was made with (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Bad input, a missing viewer, an unwritable file or a build without the
/// `rerun` feature: exit 2; an SDK failure: exit 1.
pub(crate) fn cli_error(e: flexjoint_rerun::Error) -> CliError {
    match e {
        flexjoint_rerun::Error::Sdk(_) => CliError::Runtime(e.to_string()),
        _ => CliError::Input(e.to_string()),
    }
}

/// Where the recording goes: the file, a viewer started on it, or both.
pub(crate) fn sinks(file: Option<&Path>, spawn: bool) -> Vec<flexjoint_rerun::Sink> {
    let mut s = Vec::new();
    if let Some(f) = file {
        s.push(flexjoint_rerun::Sink::File(f.to_path_buf()));
    }
    if spawn && file.is_none() {
        s.push(flexjoint_rerun::Sink::Spawn);
    }
    s
}

/// Checks before the work starts that the recording can be written (and
/// the viewer started).
///
/// # Errors
/// [`CliError::Input`] naming what is missing.
pub(crate) fn check(file: Option<&Path>, spawn: bool) -> Result<(), CliError> {
    for s in sinks(file, spawn) {
        flexjoint_rerun::check_sink(&s).map_err(cli_error)?;
    }
    if spawn && file.is_some() {
        flexjoint_rerun::check_sink(&flexjoint_rerun::Sink::Spawn).map_err(cli_error)?;
    }
    Ok(())
}

/// Writes the recording of `data` to the file and/or a viewer; returns the
/// report lines.
///
/// # Errors
/// As [`cli_error`].
pub(crate) fn record(
    data: &flexjoint_rerun::RunData,
    file: Option<&Path>,
    spawn: bool,
) -> Result<String, CliError> {
    let mut report = String::new();
    for s in sinks(file, spawn) {
        let stats = flexjoint_rerun::write_recording(data, &s).map_err(cli_error)?;
        match &s {
            flexjoint_rerun::Sink::File(p) => report.push_str(&format!(
                "wrote {} (Rerun recording: {} samples, {} links)\n",
                p.display(),
                stats.samples,
                stats.links
            )),
            flexjoint_rerun::Sink::Spawn => report.push_str(&format!(
                "sent {} samples to a new Rerun viewer\n",
                stats.samples
            )),
        }
    }
    if let (true, Some(f)) = (spawn, file) {
        let viewer = flexjoint_rerun::find_viewer()
            .ok_or_else(|| cli_error(flexjoint_rerun::Error::ViewerMissing))?;
        std::process::Command::new(&viewer)
            .arg(f)
            .spawn()
            .map_err(|e| CliError::Runtime(format!("cannot start {}: {e}", viewer.display())))?;
        report.push_str(&format!("opened {} in {}\n", f.display(), viewer.display()));
    }
    Ok(report)
}

/// Runs `flexjoint view`; returns the report printed on stdout.
///
/// # Errors
/// [`CliError::Input`] for a missing or invalid run folder or scenario, a
/// missing viewer, an unwritable file or a build without the `rerun`
/// feature.
pub fn run(a: &ViewArgs) -> Result<String, CliError> {
    check(a.out.as_deref(), a.spawn)?;
    let scenario = match &a.scenario {
        Some(s) => s.clone(),
        None => {
            let s = flexjoint_rerun::scenario_of_run(&a.run_dir).map_err(cli_error)?;
            if !s.is_file() {
                return Err(CliError::Input(format!(
                    "{}: the scenario {} named by summary.json is not a file here; pass it with \
                     --scenario",
                    a.run_dir.display(),
                    s.display()
                )));
            }
            s
        }
    };
    let data = flexjoint_rerun::RunData::load(&scenario, &a.set, &a.run_dir.join("trace.csv"))
        .map_err(cli_error)?;
    record(&data, a.out.as_deref(), a.spawn)
}
