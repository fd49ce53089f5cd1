//! Running a built scenario and writing its outputs.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use flexjoint_rapier::ContactProbe;
use flexjoint_sim::{ClosedLoop, Recorder, Sample, SimError};
use serde_json::json;

use std::io::Write;

use crate::adaptation::{Adaptation, Logging, ParameterLog};
use crate::atomic::write_atomically;
use crate::build::{reset, Built};
use crate::folder::{RunStatus, Staging, MANIFEST};
use crate::plots::{write_figure, write_plots, Panel, Series};
use crate::summary::{ContactMetrics, Metrics};
use crate::trace::Trace;
use crate::ScenarioError;

/// The result of a run: the trace (complete, or up to a failure), the
/// metrics and the error that stopped it, if any.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// Every recorded sample ([`run`]), or the plotting copy of a streamed
    /// run (every [`RunOutput::trace_stride`]-th sample and the last one,
    /// [`run_streaming`](crate::run_streaming)).
    pub trace: Trace,
    /// Number of samples recorded (data rows of trace.csv).
    pub samples: usize,
    /// Simulated time from the first to the last recorded sample, s.
    pub span_s: f64,
    /// 1 when [`RunOutput::trace`] holds every sample; else it holds every
    /// `trace_stride`-th one (and the last).
    pub trace_stride: usize,
    /// Metrics over the scenario's window.
    pub metrics: Metrics,
    /// Why the run stopped early.
    pub error: Option<SimError>,
    /// Wall-clock time of the loop, s.
    pub wall_time_s: f64,
}

impl RunOutput {
    /// Simulated time covered by the trace, s.
    #[must_use]
    pub fn simulated_s(&self) -> f64 {
        self.span_s
    }

    /// How the run ended: completed, diverged ([`SimError::Diverged`]),
    /// interrupted ([`SimError::Interrupted`]) or failed (any other error).
    #[must_use]
    pub fn status(&self) -> RunStatus {
        match &self.error {
            None => RunStatus::Completed,
            Some(SimError::Diverged { .. }) => RunStatus::Diverged,
            Some(SimError::Interrupted { .. }) => RunStatus::Interrupted,
            Some(_) => RunStatus::Failed,
        }
    }
}

struct WithProgress<'a> {
    trace: &'a mut Trace,
    probe: Option<ContactProbe>,
    every: usize,
    total: usize,
    progress: &'a mut dyn FnMut(f64),
}

impl Recorder for WithProgress<'_> {
    fn record(&mut self, s: &Sample<'_>) {
        self.trace.record(s);
        if let (Some(p), Some(c)) = (&self.probe, self.trace.contact.as_mut()) {
            c.push(&p.get());
        }
        if s.k % self.every == 0 {
            #[allow(clippy::cast_precision_loss)]
            (self.progress)(s.k as f64 / self.total as f64);
        }
    }
}

/// Runs `built` from its initial state. `progress` is called with the
/// completed fraction about a hundred times.
///
/// # Errors
/// [`ScenarioError::InitialState`] if the initial state is rejected; simulation
/// failures are returned inside [`RunOutput::error`] with the trace so far.
pub fn run(built: &mut Built, progress: &mut dyn FnMut(f64)) -> Result<RunOutput, ScenarioError> {
    run_until(built, progress, None)
}

/// [`run`] that stops at the next sample once `stop` is set (the run then
/// ends with [`SimError::Interrupted`] and its trace up to that sample);
/// `progress` may set it, which lets a caller poll for an interrupt
/// (the Python package checks for Ctrl-C there).
///
/// # Errors
/// As [`run`].
pub fn run_until(
    built: &mut Built,
    progress: &mut dyn FnMut(f64),
    stop: Option<&AtomicBool>,
) -> Result<RunOutput, ScenarioError> {
    let total = built.loop_config.periods() + 1;
    let mut trace = Trace::new(
        &built.robot.model,
        &built.robot.joints,
        built.observer.is_some(),
        total,
    );
    let probe = built.contact_probe();
    if probe.is_some() {
        trace.enable_contact(total);
    }
    let start = Instant::now();
    let result = {
        let mut rec = WithProgress {
            trace: &mut trace,
            probe,
            every: (total / 100).max(1),
            total,
            progress,
        };
        run_recorded_until(built, &mut rec, stop)?
    };
    let wall_time_s = start.elapsed().as_secs_f64();
    let mut metrics = Metrics::compute(&trace, built.scenario.metrics.after_s);
    if let Some(c) = &trace.contact {
        let has_port = built
            .scenario
            .environment
            .as_ref()
            .is_some_and(|e| e.port.is_some());
        let mut cm = ContactMetrics::compute(c, built.loop_config.control_period, has_port);
        if built.observer_kind.kind().estimates_disturbance() {
            cm = cm.with_estimate(&trace, c, built.scenario.metrics.after_s);
        }
        metrics.contact = Some(cm);
    }
    let span_s = trace.t.last().copied().unwrap_or(0.0) - trace.t.first().copied().unwrap_or(0.0);
    Ok(RunOutput {
        samples: trace.len(),
        span_s,
        trace_stride: 1,
        trace,
        metrics,
        error: result,
        wall_time_s,
    })
}

/// Runs `built` from its initial state, handing every sample to
/// `recorder` (which sees the true state, the encoder readings, the
/// estimate and the held torque). Returns the error that stopped the run
/// early, if any; everything before it has been recorded.
///
/// # Errors
/// [`ScenarioError::InitialState`] if the initial state is rejected.
pub fn run_recorded(
    built: &mut Built,
    recorder: &mut dyn Recorder,
) -> Result<Option<SimError>, ScenarioError> {
    run_recorded_until(built, recorder, None)
}

/// [`run_recorded`] that stops at the next sample once `stop` is set
/// (with [`SimError::Interrupted`]; [`ClosedLoop::run_until`]).
///
/// # Errors
/// [`ScenarioError::InitialState`] if the initial state is rejected.
pub fn run_recorded_until(
    built: &mut Built,
    recorder: &mut dyn Recorder,
    stop: Option<&AtomicBool>,
) -> Result<Option<SimError>, ScenarioError> {
    reset(built)?;
    let samples = built.loop_config.periods() + 1;
    let mut log = built
        .controller
        .adapted_parameters()
        .map(|x| ParameterLog::new(x.len(), samples));
    let mut logging;
    let controller: &mut dyn flexjoint_core::Controller = match log.as_mut() {
        Some(log) => {
            logging = Logging {
                inner: built.controller.as_mut(),
                log,
            };
            &mut logging
        }
        None => built.controller.as_mut(),
    };
    let mut cl = ClosedLoop {
        plant: built.plant.as_mut(),
        sensors: &mut built.sensors,
        observer: built
            .observer
            .as_mut()
            .map(|o| &mut **o as &mut dyn flexjoint_core::Observer),
        controller,
        trajectory: built.trajectory.as_ref(),
        actuators: &built.actuators,
        joint_names: &built.joint_names,
    };
    let error = cl
        .run_until(&built.loop_config, Some(&built.disturbance), recorder, stop)
        .err();
    built.parameter_log = log;
    Ok(error)
}

/// The summary.json content.
#[must_use]
pub fn summary(built: &Built, out: &RunOutput, scenario_file: &str) -> serde_json::Value {
    let simulated = out.simulated_s();
    let m = &out.metrics;
    let mut v = json!({
        "scenario": scenario_file,
        "name": built.scenario.name,
        "robot": built.robot.name,
        "status": out.status().as_str(),
        "error": out.error.as_ref().map(ToString::to_string),
        "duration_s": built.scenario.duration,
        "simulated_s": simulated,
        "control_rate_hz": built.scenario.control_rate_hz,
        "samples": out.samples,
        "wall_time_s": out.wall_time_s,
        "realtime_factor": if out.wall_time_s > 0.0 { simulated / out.wall_time_s } else { f64::INFINITY },
        "joints": built.joint_names,
        "metrics_after_s": m.after_s,
        "tracking": { "rms": m.tracking.rms, "max_abs": m.tracking.max_abs },
        "deflection": { "rms": m.deflection.rms, "max_abs": m.deflection.max_abs },
        "deflection_rate": { "rms": m.deflection_rate.rms, "max_abs": m.deflection_rate.max_abs },
        "torque": { "rms": m.torque.rms, "max_abs": m.torque.max_abs },
    });
    for (key, value) in built.plant.summary_fields(&built.scenario) {
        v[key] = value;
    }
    v["plant"] = json!(built.scenario.plant);
    if let Some(c) = &m.contact {
        v["contact"] = json!({
            "max_force_n": c.max_force_n,
            "time_in_contact_s": c.time_in_contact_s,
            "max_depth_m": c.max_depth_m,
        });
        if let Some(e) = c.estimate_rms_error_n {
            v["contact"]["estimate_rms_error_n"] = json!(e);
        }
        if let Some(e) = c.estimate_rms_error_all_n {
            v["contact"]["estimate_rms_error_all_n"] = json!(e);
        }
        if let Some(p) = &c.port {
            v["port"] = json!({
                "min_clearance_m": p.min_clearance_m,
                "touched": p.touched,
                "max_force_n": p.max_force_n,
            });
        }
    }
    if let Some(o) = &m.observer {
        v["observer"] = json!({
            "kind": built.observer_kind.to_json(),
            "position_rms": o.position_rms,
            "velocity_rms": o.velocity_rms,
            "disturbance_rms": o.disturbance_rms,
        });
    }
    v
}

/// File names a run writes besides its figures (for a folder written
/// before manifests existed, see [`crate::folder`]).
pub(crate) const RUN_FILES: [&str; 2] = ["trace.csv", "summary.json"];

/// Writes `trace.csv`, `summary.json`, the figures of
/// [`write_plots`](crate::write_plots) and `manifest.json` as one run
/// folder `dir` (created if needed), by the rule of [`crate::folder`]: the
/// files go to a staging folder first and replace the run in `dir` only
/// once all are written (a completed run it replaces moves to
/// `dir/previous/`). Returns the final paths, manifest last.
///
/// # Errors
/// [`ScenarioError::Output`] naming the file or folder that could not be
/// written, or [`ScenarioError::Plot`] for a figure (the data and the
/// figures before it are then in place, with status `failed` in the
/// manifest).
pub fn write_outputs(
    dir: &Path,
    built: &Built,
    out: &RunOutput,
    scenario_file: &str,
) -> Result<Vec<PathBuf>, ScenarioError> {
    let staging = Staging::begin(dir, &RUN_FILES)?;
    let csv = staging.path().join("trace.csv");
    write_atomically(&csv, |w| out.trace.write_csv(w))
        .map_err(|e| ScenarioError::output(&csv, e))?;
    finish_run_folder(staging, vec![csv], built, out, scenario_file)
}

/// Writes summary.json and the figures of `out` into the staging folder,
/// which already holds `written`, and commits it with the run's status
/// (`failed` when a figure could not be written). Returns the final paths.
pub(crate) fn finish_run_folder(
    staging: Staging,
    mut written: Vec<PathBuf>,
    built: &Built,
    out: &RunOutput,
    scenario_file: &str,
) -> Result<Vec<PathBuf>, ScenarioError> {
    let result = write_summary_and_figures(staging.path(), built, out, scenario_file);
    let (status, error) = match &result {
        Ok(paths) => {
            written.extend(paths.iter().cloned());
            (out.status(), out.error.as_ref().map(ToString::to_string))
        }
        Err(e) => (RunStatus::Failed, Some(e.to_string())),
    };
    let finals: Vec<PathBuf> = written
        .iter()
        .filter_map(|p| p.file_name())
        .map(|n| staging.dir().join(n))
        .collect();
    let manifest = staging.dir().join(MANIFEST);
    staging.commit(status, error)?;
    result?;
    Ok(finals.into_iter().chain([manifest]).collect())
}

/// Writes `summary.json` and then the figures of `out` into `dir`; returns
/// the paths written.
fn write_summary_and_figures(
    dir: &Path,
    built: &Built,
    out: &RunOutput,
    scenario_file: &str,
) -> Result<Vec<PathBuf>, ScenarioError> {
    let js = dir.join("summary.json");
    let adaptation = Adaptation::of(built)?;
    let mut summary = summary(built, out, scenario_file);
    if let (Some(a), Some(map)) = (&adaptation, summary.as_object_mut()) {
        map.insert("adaptation".to_owned(), a.summary());
    }
    let text =
        serde_json::to_string_pretty(&summary).map_err(|e| ScenarioError::output(&js, e.into()))?;
    write_atomically(&js, |w| writeln!(w, "{text}")).map_err(|e| ScenarioError::output(&js, e))?;
    // Plots last: if they fail, the data is already on disk.
    let plots = write_plots(dir, &out.trace, &built.scenario.name)?;
    let mut paths = vec![js];
    paths.extend(plots);
    if let Some(a) = &adaptation {
        paths.extend(a.write(dir, &built.scenario.name)?);
    }
    if let Some(c) = &out.trace.contact {
        // the tissue force and the port clearance over time
        let gap_mm: Vec<f64> = c.port_clearance.iter().map(|g| g * 1e3).collect();
        let depth_mm: Vec<f64> = c.depth.iter().map(|d| d * 1e3).collect();
        let t = out.trace.t.as_slice();
        let panels = [
            Panel::new(
                "Tissue contact",
                "normal force [N]",
                vec![
                    Series::solid("tissue", t, &c.force),
                    Series::dashed("port wall", t, &c.port_force),
                ],
            ),
            Panel::new(
                "Penetration into the tissue",
                "depth [mm]",
                vec![Series::solid("depth", t, &depth_mm)],
            ),
            Panel::new(
                "Gap between the instrument and the port wall",
                "clearance [mm]",
                vec![Series::solid("clearance", t, &gap_mm)],
            ),
        ];
        let title = format!("{}: contact", built.scenario.name);
        paths.extend(write_figure(dir, "contact", &title, &panels, 1)?);
    }
    Ok(paths)
}
