//! Tomei's set-point condition for the PD with gravity compensation.

use flexjoint_analysis::format::{g, vec_str};
use flexjoint_analysis::Finding;
use flexjoint_control::gains::gravity_gradient_bound_about;

use super::components;
use crate::build::Built;

/// For a PD: the chain stiffness `min_i K N² k_p/(K + N² k_p)` of the
/// controller's model against `α = max_q ‖∂G/∂q‖₂` of the plant's model
/// over the joint limits
/// ([`gravity_gradient_bound_about`] the initial position); Error when
/// the condition fails.
pub(super) fn findings(built: &Built, out: &mut Vec<Finding>) {
    let pd = match components::pd_gravity(built) {
        None => return,
        Some(Ok(pd)) => pd,
        Some(Err(e)) => {
            out.push(Finding::error(Finding::TOMEI, e.to_string()));
            return;
        }
    };
    let chain = pd.chain_stiffness();
    let (alpha, at) = match gravity_gradient_bound_about(&built.robot.model, &built.initial.q) {
        Ok(v) => v,
        Err(e) => {
            out.push(Finding::error(Finding::TOMEI, format!("∂G/∂q: {e}")));
            return;
        }
    };
    let weakest = pd
        .joints()
        .iter()
        .zip(pd.kp().iter())
        .enumerate()
        .map(|(i, (j, kp))| {
            let kpl = j.gear_ratio * j.gear_ratio * kp;
            let s = j.stiffness().map_or(kpl, |k| k * kpl / (k + kpl));
            (i, s)
        })
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
        .0;
    let msg = format!(
        "chain stiffness min_i K N² kp/(K + N² kp) = {} (joint {}) vs α = max ‖∂G/∂q‖₂ ≈ {} \
         over the joint limits (at q = {})",
        g(chain),
        built.joint_names.get(weakest).map_or("?", String::as_str),
        g(alpha),
        vec_str(at.as_slice())
    );
    if chain > alpha {
        out.push(Finding::info(
            Finding::TOMEI,
            format!(
                "{msg}: Tomei's set-point condition holds (margin {}×)",
                g(chain / alpha)
            ),
        ));
    } else {
        out.push(Finding::error(
            Finding::TOMEI,
            format!(
                "{msg}: Tomei's condition chain stiffness > α is violated, the PD with gravity \
                 compensation at q_d can have other equilibria than q_d (raise controller.kp)"
            ),
        ));
    }
}
