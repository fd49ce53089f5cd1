//! Gravity torque at the initial position and along the reference against
//! the actuator limits.

use flexjoint_analysis::format::{chop, g};
use flexjoint_analysis::{Finding, Severity};
use flexjoint_core::ReferenceSample;
use flexjoint_model::{gravity, Data};

use super::Context;
use crate::build::Built;

/// Per joint `|G_i(q₀)|/N_i` (the plant's model) against
/// `actuators.max_torque`: Error above the limit, Warning above 80 % or when
/// the peak along the reference (400 samples) exceeds it.
pub(super) fn findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    let model = &built.robot.model;
    let joints = &built.robot.joints;
    let mut data = Data::new(model);
    let g0 = match gravity(model, &mut data, &ctx.initial.q) {
        Ok(v) => v.clone(),
        Err(e) => {
            out.push(Finding::error(
                Finding::GRAVITY_TORQUE,
                format!("G(q0): {e}"),
            ));
            return;
        }
    };
    // peak over the reference, sampled
    let mut r = ReferenceSample::zeros(ctx.n);
    let mut peak = vec![0.0_f64; ctx.n];
    let samples = 400;
    for k in 0..=samples {
        #[allow(clippy::cast_precision_loss)]
        let t = ctx.duration * k as f64 / samples as f64;
        built.trajectory.sample(t, &mut r);
        if let Ok(gv) = gravity(model, &mut data, &r.q) {
            for i in 0..ctx.n {
                peak[i] = peak[i].max(gv[i].abs() / joints[i].gear_ratio);
            }
        }
    }
    for (i, j) in joints.iter().enumerate() {
        let gi = chop(g0[i].abs(), 1e-12);
        let need = gi / j.gear_ratio;
        let lim = built.actuators.max_torque[i];
        let head = format!(
            "{}: holding gravity at q0 needs |G(q0)|/N = {} / {} = {} N·m at the motor",
            ctx.name(i),
            g(gi),
            g(j.gear_ratio),
            g(need)
        );
        let along = format!(
            "(up to {} N·m along the reference)",
            g(chop(peak[i], 1e-15))
        );
        let pct = || g(100.0 * need / lim);
        let (severity, message) = if !lim.is_finite() {
            (Severity::Info, format!("{head} {along}; no torque limit"))
        } else if need > lim {
            let m = format!(
                "{head} > actuators.max_torque = {} ({} %): the motor cannot hold the link",
                g(lim),
                pct()
            );
            (Severity::Error, m)
        } else if need > 0.8 * lim {
            let m = format!(
                "{head}, {} % of actuators.max_torque = {}: little margin for control",
                pct(),
                g(lim)
            );
            (Severity::Warning, m)
        } else if peak[i] > lim {
            let m = format!(
                "{head}, but {} exceeds actuators.max_torque = {} along the reference",
                g(peak[i]),
                g(lim)
            );
            (Severity::Warning, m)
        } else {
            let m = format!(
                "{head} {along}, {} % of actuators.max_torque = {}",
                pct(),
                g(lim)
            );
            (Severity::Info, m)
        };
        out.push(Finding::new(severity, Finding::GRAVITY_TORQUE, message));
    }
}
