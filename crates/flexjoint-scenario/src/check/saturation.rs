//! The first command against the actuator limits.

use flexjoint_analysis::format::g;
use flexjoint_analysis::Finding;

use super::linear::Linear;
use super::Context;

/// Warns when the first command `|τ_i(0)|` exceeds 80 % of the torque limit
/// (the linear analysis assumes the loop is not saturated).
pub(super) fn findings(lin: &Linear, ctx: &Context, out: &mut Vec<Finding>) {
    for i in 0..ctx.n {
        let (tau, lim) = (lin.tau0[i].abs(), ctx.max_torque[i]);
        if lim.is_finite() && tau > 0.8 * lim {
            let what = if tau > lim {
                "the loop starts saturated, outside the linear analysis"
            } else {
                "the loop starts near saturation"
            };
            out.push(Finding::warning(
                Finding::SATURATION,
                format!(
                    "{}: the first command |τ(0)| = {} N·m is {} % of actuators.max_torque = {}: \
                     {what}",
                    ctx.name(i),
                    g(tau),
                    g(100.0 * tau / lim),
                    g(lim)
                ),
            ));
        }
    }
}
