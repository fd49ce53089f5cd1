//! The design conditions the configured controller states
//! ([`flexjoint_analysis::DesignConditions`]).

use flexjoint_analysis::Finding;

use super::components;
use super::Context;
use crate::build::Built;

/// The controller's design conditions on the controller's model: Tomei's
/// set-point condition for the PD
/// ([`PdGravity::tomei_condition`](flexjoint_control::PdGravity::tomei_condition)),
/// per elastic joint for the adaptive law
/// ([`AdaptiveController::design_conditions_of`](flexjoint_control::AdaptiveController::design_conditions_of))
/// and the composite control
/// ([`SingularPerturbation::design_conditions_of`](flexjoint_control::SingularPerturbation::design_conditions_of)),
/// nothing for the other laws; a kind states them through
/// [`ControllerKind::design_conditions`](crate::ControllerKind::design_conditions).
pub(super) fn findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    out.extend(components::controller_design_conditions(built, ctx));
}
