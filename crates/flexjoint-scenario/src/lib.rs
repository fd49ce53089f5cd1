//! Scenario files: a TOML description of a run (robot, plant, integrator,
//! trajectory, controller, observer, sensors, actuator limits, model
//! mismatch, metrics window), the components built from it, the run, and
//! its outputs (trace.csv, summary.json, plots); and [`identify`], the
//! identification of a scenario's robot from simulated or measured runs.

#![warn(missing_docs)]

mod build;
mod check;
mod compare;
mod config;
mod identify;
mod kinds;
mod per_joint;
mod plots;
mod run;
mod summary;
mod trace;

pub use build::{build, mismatched, model_observer, reset, Built, ScenarioPlant};
pub use check::{check, has_errors, hurwitz, Finding, Severity};
pub use compare::{
    compare_controllers, compare_one, markdown, ComparisonRow, COMPARED_LAWS, STIFFNESS_SCALES,
};
pub use config::{
    ActuatorConfig, DisturbanceConfig, InitialState, MetricsConfig, Mismatch, PlantKind,
    RapierSettings, Scenario, TrajectoryConfig,
};
pub use flexjoint_ident::{FitMethod, IdentificationConfig};
pub use identify::{identify, Identified};
pub use kinds::{
    model_based, AdaptiveConfig, BuildContext, CheckContext, ComponentConfig, CompositeConfig,
    ControllerKind, DifferenceConfig, EhgoConfig, EkfConfig, EstimateOffset, Estimation,
    ExactConfig, GammaConfig, HgoConfig, HighGainConfig, LuenbergerConfig, NoObserverConfig,
    ObserverKind, OpenLoopConfig, PdConfig, ProjectionConfig, Registry, Resolved,
    ResolvedController, ResolvedObserver,
};
pub use per_joint::PerJoint;
pub use plots::{plot_grid, plot_series, write_figure, write_plots, Panel, Series};
pub use run::{run, run_recorded, summary, write_outputs, RunOutput};
pub use summary::{ContactMetrics, Metrics, ObserverMetrics, PortMetrics, Stats};
pub use trace::{ContactColumns, Trace, QUANTITIES};

/// Errors of scenario handling.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// Invalid input: a file, key or value (exit code 2 in the CLI).
    #[error("{0}")]
    Input(String),
    /// An output could not be written.
    #[error("{0}")]
    Output(String),
    /// An identification step failed (see [`identify`]).
    #[error(transparent)]
    Ident(#[from] flexjoint_ident::IdentError),
}

pub(crate) use flexjoint_model::describe_toml_error as toml_error_line;
