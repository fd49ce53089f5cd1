//! The built-in controller kinds, one per file (docs/controllers.md has the
//! equations, stability conditions and gain sets).

use flexjoint_control::{FrictionCompensation, DEFAULT_FD_STEP};

// One line per kind: its file, its settings type and its `kind` string.
builtin_kinds! { register_controller;
    pd { PdConfig => "pd" },
    open_loop { OpenLoopConfig => "open_loop" },
    adaptive { AdaptiveConfig => "adaptive" },
    adaptive_full {
        FullAdaptiveConfig => "adaptive_full",
        CompositeAdaptiveConfig => "adaptive_composite",
    },
    composite { CompositeConfig => "singular_perturbation" },
    exact { ExactConfig => "exact" },
    exact_online { ExactOnlineConfig => "exact_online" },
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
