//! Controllers for flexible-joint robots, each implementing
//! [`flexjoint_core::Controller`].
//!
//! - [`PdGravity`]: motor-side PD with gravity compensation (Tomei 1991), in
//!   set-point and tracking forms;
//! - [`TorqueProfile`]: an open-loop motor torque `τ(t)`, for excitation and
//!   observer experiments.

#![warn(missing_docs)]

mod open_loop;
mod pd;

pub use open_loop::{ModelFeedforward, TorqueProfile};
pub use pd::{PdGravity, PdMode};
