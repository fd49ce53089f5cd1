//! The documented gain sets of docs/controllers.md.

use flexjoint_control::{
    AdaptiveController, AdaptiveGains, AdaptiveOptions, CompositeGains, CompositeOptions,
    ExactGains, ExactOptions, ExactTracking, FrictionCompensation, PdGravity, PdMode, Projection,
    SingularPerturbation,
};
use flexjoint_model::Robot;
use nalgebra::{DMatrix, DVector};

pub fn v(x: &[f64]) -> DVector<f64> {
    DVector::from_column_slice(x)
}

/// Adaptive law, RCMM: λ = ω_s, K_d = (M_ii + N²J) ω_s, K_v = 2 ζ_f J ω_f
/// (ζ_f ≈ 0.7), Γ = 10 I, ±50 % projection.
pub fn adaptive_rcmm(model_robot: &Robot) -> AdaptiveController {
    let p = AdaptiveController::base_parameters_for(&model_robot.model, false)
        .unwrap()
        .len();
    AdaptiveController::new(
        model_robot,
        AdaptiveGains {
            lambda: v(&[3.5, 8.0, 20.0]),
            kd: v(&[9.0, 2.2, 47.0]),
            kv: v(&[3.6e-4, 5.8e-5, 1.8e-4]),
            gamma: DMatrix::identity(p, p) * 10.0,
        },
        adaptive_options(),
    )
    .unwrap()
}

pub fn adaptive_options() -> AdaptiveOptions {
    AdaptiveOptions {
        friction: FrictionCompensation::Reference,
        projection: Projection::Relative {
            fraction: 0.5,
            floor: 0.02,
        },
        ..AdaptiveOptions::default()
    }
}

pub fn adaptive_single_link(model_robot: &Robot) -> AdaptiveController {
    AdaptiveController::new(
        model_robot,
        AdaptiveGains {
            lambda: v(&[5.0]),
            kd: v(&[2.6]),
            kv: v(&[1.0e-3]),
            gamma: DMatrix::identity(1, 1) * 10.0,
        },
        adaptive_options(),
    )
    .unwrap()
}

/// Composite control, RCMM: k_p = ω_s², k_d = 2 ω_s, K_v = 2 ζ_f N J ω_f.
pub fn sp_rcmm(model_robot: &Robot) -> SingularPerturbation {
    SingularPerturbation::new(
        model_robot,
        CompositeGains {
            kp: v(&[12.25, 64.0, 400.0]),
            kd: v(&[7.0, 16.0, 40.0]),
            kv: v(&[0.127, 0.0186, 0.363]),
        },
        CompositeOptions::default(),
    )
    .unwrap()
}

pub fn sp_single_link(model_robot: &Robot) -> SingularPerturbation {
    SingularPerturbation::new(
        model_robot,
        CompositeGains {
            kp: v(&[25.0]),
            kd: v(&[10.0]),
            kv: v(&[0.1]),
        },
        CompositeOptions::default(),
    )
    .unwrap()
}

/// Exact tracking: the four poles of each joint at −ω_i with
/// ω = (30, 30, 60) rad/s on the RCMM (ω_i ≥ 0.25 √(K_i/M_ii,min)) and
/// 20 rad/s on the single link.
pub fn exact(model_robot: &Robot) -> ExactTracking {
    let omega = if model_robot.model.dof() == 3 {
        v(&[30.0, 30.0, 60.0])
    } else {
        DVector::from_element(model_robot.model.dof(), 20.0)
    };
    ExactTracking::new(
        model_robot,
        ExactGains::from_omega(&omega),
        ExactOptions::default(),
    )
    .unwrap()
}

/// PD, RCMM: the gains of robots/rcmm/scenarios/closed_loop.toml.
pub fn pd_rcmm(model_robot: &Robot, mode: PdMode) -> PdGravity {
    PdGravity::new(
        model_robot,
        v(&[2.5e-3, 1.95e-3, 5.0e-3]),
        v(&[2.3e-4, 5.9e-5, 7.5e-5]),
        mode,
    )
    .unwrap()
}

/// PD, single link: N² k_p = 2 K, motor mode near critical damping.
pub fn pd_single_link(model_robot: &Robot, mode: PdMode) -> PdGravity {
    PdGravity::new(model_robot, v(&[0.02]), v(&[1.4e-3]), mode).unwrap()
}
