//! The built-in controller kinds, one per file (docs/controllers.md has the
//! equations, stability conditions and gain sets).

use flexjoint_control::{FrictionCompensation, DEFAULT_FD_STEP};

use super::Registry;

mod adaptive;
mod composite;
mod exact;
mod open_loop;
mod pd;

pub use adaptive::{AdaptiveConfig, GammaConfig, ProjectionConfig};
pub use composite::CompositeConfig;
pub use exact::ExactConfig;
pub use open_loop::OpenLoopConfig;
pub use pd::PdConfig;

/// Registers every built-in controller kind: one line per kind.
pub(super) fn register(r: &mut Registry) {
    r.register_controller::<PdConfig>("pd");
    r.register_controller::<OpenLoopConfig>("open_loop");
    r.register_controller::<AdaptiveConfig>("adaptive");
    r.register_controller::<CompositeConfig>("singular_perturbation");
    r.register_controller::<ExactConfig>("exact");
}

fn yes() -> bool {
    true
}

fn fd_step() -> f64 {
    DEFAULT_FD_STEP
}

fn reference() -> FrictionCompensation {
    FrictionCompensation::Reference
}
