//! Encoder resolutions.

use flexjoint_analysis::format::{g, vec_str};
use flexjoint_analysis::Finding;
use flexjoint_model::JointKind;

use super::Context;
use crate::build::Built;
use crate::kinds::Estimation;

/// The link and motor encoder resolutions per joint (the motor's also at
/// the link, `r/N`), the velocity steps `r/T` of backward differences when
/// they are the observer, and the sensor delay.
pub(super) fn findings(built: &Built, ctx: &Context, out: &mut Vec<Finding>) {
    let link = built.sensors.link_resolution();
    let motor = built.sensors.motor_resolution();
    let kinds: Vec<JointKind> = built.robot.model.bodies().iter().map(|b| b.kind).collect();
    let res = |r: f64, kind: JointKind| -> String {
        if r == 0.0 {
            "continuous".to_owned()
        } else {
            match kind {
                JointKind::Revolute => format!("{} µrad", g(r * 1e6)),
                JointKind::Prismatic => format!("{} µm", g(r * 1e6)),
            }
        }
    };
    let mut parts = Vec::new();
    for i in 0..ctx.n {
        let nn = built.robot.joints[i].gear_ratio;
        let motor_at_link = if motor == 0.0 {
            "continuous".to_owned()
        } else {
            res(motor / nn, kinds[i])
        };
        parts.push(format!(
            "{}: link {}, motor {} = {} at the link",
            ctx.name(i),
            res(link[i], kinds[i]),
            res(motor, JointKind::Revolute),
            motor_at_link
        ));
    }
    let mut msg = format!("encoder resolution {}", parts.join("; "));
    if ctx.estimation == Estimation::BackwardDifference {
        let lv: Vec<f64> = link.iter().map(|r| r / ctx.period).collect();
        msg.push_str(&format!(
            "; backward differences at {} Hz resolve velocities in steps of r/T = {} (link), {} \
             rad/s (motor)",
            g(ctx.rate_hz),
            vec_str(&lv),
            g(motor / ctx.period)
        ));
    }
    if built.sensors.config().delay_one_sample {
        msg.push_str("; readings arrive one sample late");
    }
    out.push(Finding::info(Finding::ENCODERS, msg));
}
