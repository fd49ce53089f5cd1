//! State observers for flexible-joint robots, each implementing
//! [`flexjoint_core::Observer`].
//!
//! - [`FiniteDifference`]: encoder positions with backward-difference
//!   velocities, the baseline a user would otherwise write.

#![warn(missing_docs)]

mod difference;

pub use difference::FiniteDifference;
