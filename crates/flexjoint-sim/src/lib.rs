//! Simulation of flexible-joint robots: the native plant of paper eq. (1),
//! Runge–Kutta integrators, encoders and actuator limits, reference
//! trajectories and the sampled-data closed loop.
//!
//! Main types:
//!
//! - [`NativePlant`]: the flexible-joint dynamics integrated by an
//!   [`Integrator`] chosen with [`IntegratorConfig`] (RK4, Dormand–Prince,
//!   …), implementing [`flexjoint_core::Plant`];
//! - [`Sensors`] (link and motor encoders: quantization, noise, one-sample
//!   delay) and [`Actuators`] (torque and motor velocity limits);
//! - trajectories [`Sinusoid`], [`Fourier`], [`Quintic`], [`Constant`];
//! - [`ClosedLoop`]: plant, sensors, observer, controller and reference run
//!   as a sampled-data loop with a zero-order hold, timed by [`LoopConfig`],
//!   each sample handed to a [`Recorder`];
//! - [`equilibrium_state`]: the initial state whose springs hold the links
//!   against gravity.
//!
//! # Place in the crate graph
//! Above `flexjoint-core` and `flexjoint-model`; it does not depend on the
//! observers or controllers (any implementation of the core traits runs in
//! the loop). The rapier plant, the scenario layer and the identification
//! build on it. The facade crate `flexjoint` has a complete composed-loop
//! example.

#![warn(missing_docs)]

mod closed_loop;
mod equilibrium;
mod error;
mod integrator;
pub mod linalg;
mod plant;
mod rng;
mod sensors;
mod trajectory;

pub use closed_loop::{Bounds, ClosedLoop, Disturbance, LoopConfig, Recorder, Sample};
pub use equilibrium::equilibrium_state;
pub use error::SimError;
pub use integrator::{
    dormand_prince_stability, rk4_stability, Integrator, IntegratorConfig, IntegratorStats,
    OdeSystem,
};
pub use plant::{Energy, FlexibleDynamics, ForwardDynamics, NativePlant, ABA_MIN_DOF};
pub use rng::NoiseRng;
pub use sensors::{Actuators, EncoderConfig, SensorConfig, Sensors};
pub use trajectory::{Constant, Fourier, Quintic, Sinusoid};
