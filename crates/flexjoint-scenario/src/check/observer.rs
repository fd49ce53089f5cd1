//! The observer: its gains and the spectral radius of its linearised error map
//! over one period.

use flexjoint_analysis::format::{g, g6, time_str};
use flexjoint_analysis::{balanced_spectral_radius, spectral_radius_by_powers, Finding};
use flexjoint_core::{Estimate, Measurement};
use flexjoint_model::{gravity, Data};
use flexjoint_observers::{error_map, StateObserver};
use nalgebra::DVector;

use super::components;
use super::Context;
use crate::build::Built;

/// The observer built with the controller's model, as the run does: its
/// gain findings, then its error map.
pub(super) fn findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    let obs = match components::model_observer_of(built, ctx) {
        Ok(o) => o,
        Err(f) => {
            out.extend(f);
            return;
        }
    };
    out.extend(components::observer_gain_findings(built, ctx));
    error_map_findings(
        obs.observer.as_ref(),
        obs.kind,
        obs.settles_covariance,
        built,
        ctx,
        out,
    );
}

/// The observer's gain findings only, without its error map (for robots
/// above [`MAX_LINEAR_DOF`](super::MAX_LINEAR_DOF) joints).
pub(super) fn gain_findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    match components::model_observer_of(built, ctx) {
        Ok(_) => out.extend(components::observer_gain_findings(built, ctx)),
        Err(f) => out.extend(f),
    }
}

/// Spectral radius of the observer's error map over one control period,
/// linearised at the initial state at rest (friction slope at zero
/// velocity) and moving outside the friction band (`q̇ = 10 v_s`).
fn error_map_findings(
    obs: &dyn StateObserver,
    kind: &str,
    settles_covariance: bool,
    built: &Built,
    ctx: &Context,
    out: &mut Vec<Finding>,
) {
    let n = ctx.n;
    let t = ctx.period;
    // the operating point of the observer's own model: at rest at q0, the
    // springs holding its gravity Ĝ(q0), the motors holding them with
    // τ0 = Ĝ(q0)/N, so that the exact estimate is a fixed point of the update
    let model = &built.model_robot;
    let mut data = Data::new(&model.model);
    let g_hat = match gravity(&model.model, &mut data, &ctx.initial.q) {
        Ok(g) => g.clone(),
        Err(e) => {
            out.push(Finding::error(Finding::OBSERVER, format!("Ĝ(q0): {e}")));
            return;
        }
    };
    let mut op = ctx.initial.clone();
    let mut tau = DVector::zeros(n);
    for (i, j) in model.joints.iter().enumerate() {
        op.qd[i] = 0.0;
        op.thetad[i] = 0.0;
        op.theta[i] = match j.stiffness() {
            Some(k) => j.gear_ratio * (op.q[i] + g_hat[i] / k),
            None => j.gear_ratio * op.q[i],
        };
        tau[i] = g_hat[i] / j.gear_ratio;
    }
    let mut y = Measurement::zeros(n);
    y.q.copy_from(&op.q);
    y.theta.copy_from(&op.theta);
    let moving: Vec<f64> = model
        .joints
        .iter()
        .map(|j| {
            if j.friction.is_zero() {
                0.0
            } else {
                10.0 * j.friction.smoothing_velocity
            }
        })
        .collect();
    let mut cases = vec![("at rest (friction slope at zero velocity)", vec![0.0; n])];
    if moving.iter().any(|v| *v != 0.0) {
        cases.push(("moving at q_dot = 10 v_s", moving));
    }
    let mut parts = Vec::new();
    let mut worst = 0.0_f64;
    for (label, qd) in cases {
        let mut state = op.clone();
        for (i, v) in qd.iter().enumerate().take(n) {
            state.qd[i] = *v;
            state.thetad[i] = model.joints[i].gear_ratio * v;
        }
        let mut e = Estimate::zeros(n);
        e.set_from_state(&state);
        let mut o = obs.boxed_clone();
        o.reset(&y);
        o.set_estimate(&e);
        if settles_covariance {
            // let the covariance settle at the operating point
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            let warm = ((2.0 / t) as usize).clamp(10, 4000);
            for _ in 0..warm {
                o.update(&y, &tau, t);
                o.set_estimate(&e);
            }
        }
        let em = error_map(o.as_ref(), &y, &tau, t);
        let Some(rho) = balanced_spectral_radius(&em).or_else(|| spectral_radius_by_powers(&em))
        else {
            out.push(Finding::error(
                Finding::OBSERVER,
                format!("kind = {kind}: the error map is not finite"),
            ));
            return;
        };
        worst = worst.max(rho);
        let decay = if rho > 0.0 {
            -rho.ln() / t
        } else {
            f64::INFINITY
        };
        parts.push(format!(
            "{} {label} (slowest error decay {} 1/s)",
            g6(rho),
            g(decay)
        ));
    }
    let msg = format!(
        "kind = {kind}: spectral radius of the linearised error map x̂_(k+1)/x̂_k over one period \
         T = {} at the initial position (the observer's model at rest there): {}",
        time_str(t),
        parts.join("; ")
    );
    if worst > 1.0 + 1e-9 {
        out.push(Finding::error(
            Finding::OBSERVER,
            format!("{msg}: the sampled observer's error grows, the estimate diverges"),
        ));
    } else {
        out.push(Finding::info(Finding::OBSERVER, msg));
    }
}
