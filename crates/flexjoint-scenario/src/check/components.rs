//! What the check asks of the configured component kinds, through their
//! traits ([`ControllerKind`](crate::ControllerKind),
//! [`ObserverKind`](crate::ObserverKind)): the only place in the check that
//! touches the controller and observer settings.

use flexjoint_analysis::Finding;
use flexjoint_observers::StateObserver;

use super::Context;
use crate::build::{model_observer, Built};
use crate::kinds::{CheckContext, Estimation};

/// What the kinds' own findings see.
fn check_context<'a>(built: &'a Built, ctx: &'a Context, key: &'a str) -> CheckContext<'a> {
    CheckContext {
        robot: &built.robot,
        model_robot: &built.model_robot,
        initial: &built.initial,
        design: ctx.design(key),
    }
}

/// True for an open-loop controller (nothing corrects the plant).
pub(super) fn is_open_loop(built: &Built) -> bool {
    built.controller_kind.kind().is_open_loop()
}

/// The motor-side `k_p` per joint, when the controller is a motor-side PD.
pub(super) fn pd_kp(built: &Built, n: usize) -> Option<Vec<f64>> {
    built.controller_kind.kind().motor_side_kp(n)
}

/// The design conditions the configured controller kind states (Tomei's
/// condition for the PD, the per-joint conditions of the adaptive law and
/// of the composite control), on the controller's model.
pub(super) fn controller_design_conditions(built: &Built, ctx: &Context) -> Vec<Finding> {
    built
        .controller_kind
        .kind()
        .design_conditions(&check_context(built, ctx, "controller"))
}

/// How the configured observer enters the sampled loop map.
pub(super) fn estimation(built: &Built) -> Estimation {
    built.observer_kind.kind().estimation()
}

/// A model-based observer as the run builds it, with its kind's name.
pub(super) struct ModelObserver<'a> {
    /// The `kind` string, e.g. `ehgo`.
    pub kind: &'a str,
    /// The observer, on the controller's model.
    pub observer: Box<dyn StateObserver>,
    /// Its covariance settles at the operating point before the error map
    /// is taken.
    pub settles_covariance: bool,
}

/// Builds the configured observer with the controller's model, as the run
/// does. `Err` holds the findings to report instead: the kind is not model
/// based (its own findings), or its gains are invalid.
pub(super) fn model_observer_of<'a>(
    built: &'a Built,
    ctx: &Context,
) -> Result<ModelObserver<'a>, Vec<Finding>> {
    let resolved = &built.observer_kind;
    let kind = resolved.name();
    if resolved.kind().estimation() != Estimation::ModelBased {
        return Err(observer_gain_findings(built, ctx));
    }
    match model_observer(
        resolved,
        &built.model_robot,
        &built.initial,
        ctx.period,
        &built.sensors,
        "observer",
    ) {
        Ok(Some(observer)) => Ok(ModelObserver {
            kind,
            observer,
            settles_covariance: resolved.kind().settles_covariance(),
        }),
        Ok(None) => Err(Vec::new()),
        Err(e) => Err(vec![Finding::error(
            Finding::OBSERVER,
            format!("kind = {kind}: invalid gains: {e}"),
        )]),
    }
}

/// The configured observer kind's gain findings.
pub(super) fn observer_gain_findings(built: &Built, ctx: &Context) -> Vec<Finding> {
    built
        .observer_kind
        .kind()
        .gain_findings(&check_context(built, ctx, "observer"))
}
