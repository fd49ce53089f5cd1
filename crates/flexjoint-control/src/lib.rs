//! Controllers for flexible-joint robots, each implementing
//! [`flexjoint_core::Controller`].
//!
//! | controller | law | reference |
//! |---|---|---|
//! | [`AdaptiveController`] | the paper's adaptive law (7)–(8) on the base inertial parameters, with gravity/friction feed-forward and σ̂ | Slotine & Li 1987; the paper |
//! | [`FullAdaptive`] | the adaptive law on the full regressor (inertial parameters with gravity, Coulomb, stiction and viscous friction) with the projection onto physically consistent pseudo-inertias; optionally composite (prediction error of the filtered joint torque) | Slotine & Li 1987, 1989; Wensing, Kim & Slotine 2017 |
//! | [`PdGravity`] | motor-side PD with gravity compensation, set-point and tracking | Tomei 1991 |
//! | [`SingularPerturbation`] | composite control: rigid-model computed torque + fast deflection-rate damping, optional integral-manifold correction | Spong, Khorasani & Kokotovic 1987 |
//! | [`ExactTracking`] | exact tracking by static feedback linearisation of the flexible model | Spong 1987 |
//! | [`ExactOnline`] | indirect adaptive exact tracking: [`ExactTracking`] on a model identified online by least squares with forgetting toward the prior ([`OnlineIdentification`]) | Spong 1987; Slotine & Li 1989; Kulhavý & Zarrop 1993 |
//! | [`TorqueProfile`] | open-loop motor torque `τ(t)`, for excitation and observer experiments | |
//!
//! Every controller is built from the controller's view of the robot (a
//! [`flexjoint_model::Robot`]: the rigid-body model and one
//! [`flexjoint_core::JointParams`] per joint), gains as `DVector`/`DMatrix` and options; constructors validate
//! and return [`flexjoint_core::Error`]; `compute` does not allocate.
//! Equations, stability conditions, gain rules and measured results:
//! docs/controllers.md. The adaptive law, the composite control and the PD
//! state their documented design conditions as findings
//! ([`flexjoint_analysis::DesignConditions`], [`PdGravity::tomei_condition`]).
//!
//! # Place in the crate graph
//! Above `flexjoint-core`, `flexjoint-analysis` and `flexjoint-model`, beside
//! `flexjoint-observers`; the library never depends on a plant (its tests
//! use `flexjoint-sim`). A controller reads a [`flexjoint_core::ControlInput`]
//! (time, period, reference, estimate, measurement) and writes the motor
//! torque, so it runs in `flexjoint-sim`'s `ClosedLoop` or in any other
//! loop, simulated or real.

#![warn(missing_docs)]

mod adaptive;
mod derivatives;
mod exact;
mod exact_online;
mod full_adaptive;
pub mod gains;
mod linalg;
mod online;
mod open_loop;
mod pd;
mod physical;
mod singular_perturbation;

pub use adaptive::{
    AdaptiveController, AdaptiveForm, AdaptiveGains, AdaptiveOptions, Projection,
    WindingDerivatives,
};
pub use derivatives::{
    friction_along, friction_derivatives, friction_second_derivative, SampledTorqueCurve,
    TorqueCurve, CONTINUATION_FLOOR, CONTINUATION_SAFETY, DEFAULT_FD_STEP,
};
pub use exact::{ExactGains, ExactOptions, ExactTracking, FrictionCompensation};
pub use exact_online::{ExactOnline, ExactOnlineOptions};
pub use full_adaptive::{
    CompositeAdaptation, FullAdaptive, FullAdaptiveGains, FullAdaptiveOptions, PredictionError,
};
pub use online::{OnlineIdentification, OnlineOptions};
pub use open_loop::{ModelFeedforward, TorqueProfile};
pub use pd::{PdGravity, PdMode};
pub use singular_perturbation::{CompositeGains, CompositeOptions, SingularPerturbation};
