//! Everything the check needs to know about the configured component kinds
//! (controller, observer), behind small functions: the only place in the
//! check that looks at the controller and observer settings.

use flexjoint_analysis::format::{g, vec_str};
use flexjoint_analysis::Finding;
use flexjoint_control::{AdaptiveController, CompositeGains, PdGravity, SingularPerturbation};
use flexjoint_observers::{HighGain, StateObserver};
use nalgebra::DVector;

use super::Context;
use crate::build::{model_observer, Built};
use crate::config::{ControllerConfig, ObserverConfig};

/// True for an open-loop controller (nothing corrects the plant).
pub(super) fn is_open_loop(built: &Built) -> bool {
    matches!(built.scenario.controller, ControllerConfig::OpenLoop { .. })
}

/// The PD's motor-side `k_p` per joint, when the controller is a PD.
pub(super) fn pd_kp(built: &Built, n: usize) -> Option<Vec<f64>> {
    if let ControllerConfig::Pd { kp, .. } = &built.scenario.controller {
        kp.expand("controller.kp", n).ok()
    } else {
        None
    }
}

/// The PD with gravity compensation on the controller's model, when the
/// controller is a PD (`None` otherwise or when its gains do not expand).
pub(super) fn pd_gravity(built: &Built) -> Option<Result<PdGravity, flexjoint_core::Error>> {
    let ControllerConfig::Pd { kp, kd, mode } = &built.scenario.controller else {
        return None;
    };
    let n = built.model_robot.model.dof();
    let (Ok(kp), Ok(kd)) = (kp.expand("controller.kp", n), kd.expand("controller.kd", n)) else {
        return None;
    };
    Some(PdGravity::new(
        built.model_robot.model.clone(),
        built.model_robot.joints.clone(),
        DVector::from_vec(kp),
        DVector::from_vec(kd),
        *mode,
    ))
}

/// The design conditions of the configured controller
/// ([`flexjoint_analysis::DesignConditions`]), on the controller's model;
/// empty for a law without documented conditions.
pub(super) fn controller_design_conditions(built: &Built, ctx: &Context) -> Vec<Finding> {
    let n = ctx.n;
    let dc = ctx.design("controller");
    let (model, joints) = (&built.model_robot.model, &built.model_robot.joints);
    match &built.scenario.controller {
        ControllerConfig::Adaptive(c) => {
            let (Ok(lambda), Ok(kd), Ok(kv)) = (
                c.lambda.expand("controller.lambda", n),
                c.kd.expand("controller.kd", n),
                c.kv.expand("controller.kv", n),
            ) else {
                return Vec::new();
            };
            AdaptiveController::design_conditions_of(model, joints, &lambda, &kd, &kv, c.form, &dc)
        }
        ControllerConfig::SingularPerturbation(c) => {
            let (Ok(kp), Ok(kd), Ok(kv)) = (
                c.kp.expand("controller.kp", n),
                c.kd.expand("controller.kd", n),
                c.kv.expand("controller.kv", n),
            ) else {
                return Vec::new();
            };
            let gains = CompositeGains {
                kp: DVector::from_vec(kp),
                kd: DVector::from_vec(kd),
                kv: DVector::from_vec(kv),
            };
            SingularPerturbation::design_conditions_of(model, joints, &gains, &dc)
        }
        _ => Vec::new(),
    }
}

/// How the configured observer enters the sampled loop map of the
/// discrete-time analysis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum ObserverLoop {
    /// No observer: the controller sees the exact state.
    Exact,
    /// Backward differences of the encoders.
    Difference,
    /// A model-based observer (analysed on its own error map).
    Model,
}

/// The [`ObserverLoop`] of the configured observer.
pub(super) fn observer_loop(built: &Built) -> ObserverLoop {
    match built.scenario.observer {
        ObserverConfig::None => ObserverLoop::Exact,
        ObserverConfig::Difference => ObserverLoop::Difference,
        ObserverConfig::Ehgo { .. }
        | ObserverConfig::Hgo { .. }
        | ObserverConfig::Luenberger { .. }
        | ObserverConfig::Ekf { .. } => ObserverLoop::Model,
    }
}

/// A model-based observer as the run builds it, with its kind's name.
pub(super) struct ModelObserver {
    /// `ehgo`, `hgo`, `luenberger` or `ekf`.
    pub kind: &'static str,
    /// The observer, on the controller's model.
    pub observer: Box<dyn StateObserver>,
}

/// Builds the configured observer with the controller's model, as the run
/// does. `Err` holds the findings to report instead: the kind has no gains
/// to check, or its gains are invalid.
pub(super) fn model_observer_of(
    built: &Built,
    ctx: &Context,
) -> Result<ModelObserver, Vec<Finding>> {
    let cfg = &built.scenario.observer;
    let kind = match cfg {
        ObserverConfig::None => {
            return Err(vec![Finding::info(
                Finding::OBSERVER,
                "kind = none (the controller sees the exact state): no observer gains to check",
            )]);
        }
        ObserverConfig::Difference => {
            return Err(vec![Finding::info(
                Finding::OBSERVER,
                "kind = difference (backward differences of the encoders): no observer gains to \
                 check",
            )]);
        }
        ObserverConfig::Ehgo { .. } => "ehgo",
        ObserverConfig::Hgo { .. } => "hgo",
        ObserverConfig::Luenberger { .. } => "luenberger",
        ObserverConfig::Ekf { .. } => "ekf",
    };
    match model_observer(
        cfg,
        &built.model_robot,
        &built.initial,
        ctx.period,
        &built.sensors,
        "observer",
    ) {
        Ok(Some(observer)) => Ok(ModelObserver { kind, observer }),
        Ok(None) => Err(Vec::new()),
        Err(e) => Err(vec![Finding::error(
            Finding::OBSERVER,
            format!("kind = {kind}: invalid gains: {e}"),
        )]),
    }
}

/// The configured observer's gain findings: the sampled gain conditions of
/// a high-gain observer ([`HighGain::sampled_gain_conditions`]), the poles
/// of a Luenberger observer, the noise settings of an EKF.
pub(super) fn observer_gain_findings(built: &Built, kind: &str, ctx: &Context) -> Vec<Finding> {
    let t = ctx.period;
    match &built.scenario.observer {
        ObserverConfig::Ehgo {
            epsilon,
            alpha,
            beta,
            ..
        }
        | ObserverConfig::Hgo {
            epsilon,
            alpha,
            beta,
            ..
        } => {
            let Ok(eps) = epsilon.expand("observer.epsilon", ctx.n) else {
                return Vec::new();
            };
            HighGain::sampled_gain_conditions(kind, alpha, beta, &eps, &ctx.design("observer"))
        }
        ObserverConfig::Luenberger {
            link_poles,
            motor_poles,
            ..
        } => {
            let z = |p: &[f64]| -> Vec<f64> { p.iter().map(|s| (s * t).exp()).collect() };
            vec![Finding::info(
                Finding::OBSERVER,
                format!(
                    "kind = luenberger: linearised at the initial state (friction reduced to \
                     its viscous part); poles {} 1/s (link), {} 1/s (motor), placed as z = e^(pT) \
                     = {} and {} at {} Hz",
                    vec_str(link_poles),
                    vec_str(motor_poles),
                    vec_str(&z(link_poles)),
                    vec_str(&z(motor_poles)),
                    g(ctx.rate_hz)
                ),
            )]
        }
        ObserverConfig::Ekf {
            q, r, disturbance, ..
        } => vec![Finding::info(
            Finding::OBSERVER,
            format!(
                "kind = ekf: {} states per elastic joint; process noise q = {}, measurement \
                 noise r = {}",
                if *disturbance { 5 } else { 4 },
                q.as_deref().map_or("default".to_owned(), vec_str),
                r.as_deref().map_or("from the encoders".to_owned(), vec_str)
            ),
        )],
        ObserverConfig::None | ObserverConfig::Difference => Vec::new(),
    }
}

/// True when the observer needs its covariance settled at the operating
/// point before its error map is taken (the EKF).
pub(super) fn settles_covariance(kind: &str) -> bool {
    kind == "ekf"
}
