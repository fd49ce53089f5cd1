//! flexjoint: modelling, simulation, observation and control of robots with
//! flexible (elastic) joints.
//!
//! This facade re-exports the member crates so that a downstream project
//! needs one dependency:
//!
//! - [`core`] (`flexjoint-core`): the [`Plant`], [`Observer`], [`Controller`]
//!   and [`Trajectory`] traits, state and estimate types, joint parameters,
//!   Stribeck friction;
//! - [`model`] (`flexjoint-model`): rigid-body models from URDF and the
//!   dynamics algorithms (RNEA, CRBA, Coriolis matrix, regressor, base
//!   parameters).
//! - [`sim`] (`flexjoint-sim`): the native plant, integrators, sensors and
//!   the sampled-data loop;
//! - [`observers`] (`flexjoint-observers`): EHGO, HGO, Luenberger, EKF and
//!   finite-difference observers;
//! - [`control`] (`flexjoint-control`): controllers;
//! - [`scenario`] (`flexjoint-scenario`): scenario files, runs, outputs and
//!   the pre-run check;
//! - [`ident`] (`flexjoint-ident`): parameter identification.
//!
//! # Example
//! ```no_run
//! use flexjoint::model::{crba, Data, Robot};
//! let robot = Robot::from_file("robots/rcmm/rcmm.toml")?;
//! let mut data = Data::new(&robot.model);
//! let q = nalgebra::DVector::zeros(robot.model.dof());
//! let m = crba(&robot.model, &mut data, &q)?;
//! println!("M(0) = {m}");
//! # Ok::<(), flexjoint::model::ModelError>(())
//! ```

pub use flexjoint_control as control;
pub use flexjoint_core as core;
pub use flexjoint_core::{
    ControlInput, Controller, Estimate, FlexState, JointParams, Measurement, Observer, Plant,
    ReferenceSample, Stribeck, Trajectory, Transmission,
};
pub use flexjoint_ident as ident;
pub use flexjoint_model as model;
pub use flexjoint_observers as observers;
pub use flexjoint_rapier as rapier;
pub use flexjoint_scenario as scenario;
pub use flexjoint_sim as sim;
pub use nalgebra;

/// The traits, data types and model entry points most programs use.
pub mod prelude {
    pub use flexjoint_core::prelude::*;
    pub use flexjoint_model::{Data, Model, ModelError, Robot};
}
