//! Core abstractions of flexjoint.
//!
//! A flexible-joint robot has, per joint, a link coordinate `q` and a motor
//! coordinate `θ` (the motor angle itself, not divided by the gear ratio),
//! coupled by a spring of stiffness `K` through a reducer of ratio `N`:
//!
//! ```text
//! M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q̇) = K (θ/N − q)          (link side)
//! J θ̈ + B θ̇ + K (θ/N − q) / N = τ                           (motor side)
//! ```
//!
//! which is eq. (1) of the reference paper (Spong's reduced model of an
//! elastic-joint robot, Spong 1987). Units are SI throughout.
//!
//! This crate holds what every other part of the framework agrees on:
//!
//! - the component traits [`Plant`], [`Observer`], [`Controller`] and
//!   [`Trajectory`], which users implement for their own robots and methods;
//! - the data that flows between them: [`FlexState`], [`Measurement`],
//!   [`Estimate`], [`ReferenceSample`], [`ControlInput`];
//! - per-joint transmission data [`JointParams`] and the Stribeck friction
//!   model [`Stribeck`] of paper eq. (2);
//! - the error type [`Error`].
//!
//! Every trait method on a hot path (`step`, `update`, `compute`, `sample`)
//! writes into caller-provided buffers so that implementations can run
//! without heap allocation once constructed.
//!
//! # Place in the crate graph
//! The bottom: it depends only on nalgebra, serde and thiserror, and every
//! other flexjoint crate depends on it. `flexjoint-model` adds the
//! rigid-body dynamics, `flexjoint-sim` the plants and the loop,
//! `flexjoint-observers` and `flexjoint-control` the estimators and laws,
//! each implementing the traits defined here.
//!
//! # Example
//! The spring law of a joint (link side `q`, motor side `θ`):
//! ```
//! use flexjoint_core::{JointParams, Stribeck};
//!
//! let joint = JointParams::elastic(160.0, 360.0, 1.42e-5, 3.72e-5, Stribeck::none());
//! // K (θ/N − q) with θ = N (q + 0.01): 0.01 rad of deflection
//! let tau = joint.spring_torque(0.2, 360.0 * (0.2 + 0.01)).unwrap_or(0.0);
//! assert!((tau - 1.6).abs() < 1e-9);
//! ```

#![warn(missing_docs)]

mod error;
mod friction;
mod joint;
mod state;
mod traits;

pub use error::{escape_controls, Error};
pub use friction::{check_motor_friction, motor_coulomb_friction, MotorFriction, Stribeck};
pub use joint::{JointParams, Transmission, GEAR_RATIO_RANGE, MAX_MOTOR_INERTIA, MAX_STIFFNESS};
pub use state::{ControlInput, Estimate, FlexState, Measurement, ReferenceSample};
pub use traits::{Controller, Observer, Plant, Trajectory};

/// Everything a component author usually needs, in one import.
pub mod prelude {
    pub use crate::{
        ControlInput, Controller, Error, Estimate, FlexState, JointParams, Measurement, Observer,
        Plant, ReferenceSample, Stribeck, Trajectory, Transmission,
    };
    pub use nalgebra::{DMatrix, DVector};
}
