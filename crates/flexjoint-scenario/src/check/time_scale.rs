//! Time-scale separation: the elastic modes against the controller bandwidth at
//! the initial position.

use std::f64::consts::PI;

use flexjoint_analysis::balanced_eigenvalues;
use flexjoint_analysis::format::g;
use flexjoint_analysis::Finding;
use flexjoint_core::{Controller, JointParams, Transmission};
use flexjoint_model::{crba, Data, Model};

use super::components;
use super::linear::linearise;
use super::Context;
use crate::build::Built;

/// Per elastic joint `ω_f,i = √(K_i (1/M_ii(q₀) + 1/(N_i² J_i)))` against
/// the bandwidth `√(N_i² k_p,i / M_ii)` (PD) or the largest `|λ|` of the
/// rigid-joint closed loop, as information.
pub(super) fn findings(built: &mut Built, ctx: &Context, out: &mut Vec<Finding>) {
    let model = built.robot.model.clone();
    let joints = built.robot.joints.clone();
    let mut data = Data::new(&model);
    let m = match crba(&model, &mut data, &ctx.initial.q) {
        Ok(m) => m.clone(),
        Err(e) => {
            out.push(Finding::error(Finding::TIME_SCALE, format!("M(q0): {e}")));
            return;
        }
    };
    // controller bandwidth: per joint for PD, one number otherwise
    let pd_kp = components::pd_kp(built, ctx.n);
    let generic_bandwidth = if pd_kp.is_none() && !ctx.open_loop {
        rigid_bandwidth(&model, &joints, built.controller.as_mut(), ctx)
    } else {
        None
    };
    let mut any = false;
    for (i, j) in joints.iter().enumerate() {
        let Some(k) = j.stiffness() else { continue };
        any = true;
        let mii = m[(i, i)];
        let refl = j.reflected_inertia();
        let wf = (k * (1.0 / mii + 1.0 / refl)).sqrt();
        let base = format!(
            "{}: elastic mode ω_f = √(K (1/M_ii + 1/(N²J))) = {} rad/s ({} Hz) with K = {}, \
             M_ii(q0) = {}, N²J = {} ({}× M_ii)",
            ctx.name(i),
            g(wf),
            g(wf / (2.0 * PI)),
            g(k),
            g(mii),
            g(refl),
            g(refl / mii)
        );
        let (bw, how) = if let Some(kp) = &pd_kp {
            let nn = j.gear_ratio;
            (
                (nn * nn * kp[i] / mii).sqrt(),
                format!(
                    "PD bandwidth √(N² kp / M_ii) = √({} / {})",
                    g(nn * nn * kp[i]),
                    g(mii)
                ),
            )
        } else if let Some(bw) = generic_bandwidth {
            (
                bw,
                "largest |λ| of the rigid-joint (K → ∞) closed loop".to_owned(),
            )
        } else {
            out.push(Finding::info(
                Finding::TIME_SCALE,
                format!("{base}; open-loop controller: no bandwidth to compare"),
            ));
            continue;
        };
        let ratio = wf / bw;
        let msg = format!(
            "{base}; {how} = {} rad/s; ω_f / bandwidth = {}",
            g(bw),
            g(ratio)
        );
        // descriptive: the laws that rely on the separation are checked per
        // joint against their own conditions under [design-conditions];
        // Tomei's PD and exact tracking do not need it
        out.push(Finding::info(
            Finding::TIME_SCALE,
            if ratio < 3.0 {
                format!("{msg} < 3: no time-scale separation at this bandwidth")
            } else {
                format!("{msg} ≥ 3")
            },
        ));
    }
    if !any {
        out.push(Finding::info(
            Finding::TIME_SCALE,
            "no elastic joints: no elastic modes to separate",
        ));
    }
}

/// Largest `|λ|` of the closed loop on the rigid-joint approximation
/// (`θ = N q`, inertia `M + N² J`), the slow subsystem of the singular
/// perturbation.
fn rigid_bandwidth(
    model: &Model,
    joints: &[JointParams],
    controller: &mut dyn Controller,
    ctx: &Context,
) -> Option<f64> {
    let rigid: Vec<JointParams> = joints
        .iter()
        .map(|j| JointParams {
            transmission: Transmission::Rigid,
            ..*j
        })
        .collect();
    let lin = linearise(model, &rigid, controller, ctx).ok()?;
    let a = lin.a_with(&lin.slope_held) + &lin.b * lin.k();
    balanced_eigenvalues(&a).map(|e| e.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexjoint_control::PdGravity;
    use flexjoint_core::FlexState;
    use nalgebra::DVector;

    #[test]
    fn rigid_bandwidth_of_a_pd_on_the_instrument() {
        // with θ = N q the d3 loop is (m3 + N²J) q̈ + (N² kd + N² B + f3) q̇ + N² kp q = 0,
        // |λ| = √(N² kp / (m3 + N² J)) for its complex pair: √(2e4 / 2.35) = 92.25 rad/s
        let robot = super::super::rcmm();
        let n = 3;
        let mut pd = PdGravity::new(
            &robot,
            DVector::from_row_slice(&[1e-5, 1e-5, 5e-3]),
            DVector::from_row_slice(&[1e-5, 1e-5, 7.5e-5]),
            flexjoint_control::PdMode::SetPoint,
        )
        .unwrap();
        let mut x0 = FlexState::zeros(n);
        x0.q[2] = 0.05;
        x0.theta[2] = 2000.0 * 0.05;
        let mut ctx = Context::for_test(n, x0, false);
        ctx.reference.q[2] = 0.05;
        let bw = rigid_bandwidth(&robot.model, &robot.joints, &mut pd, &ctx).unwrap();
        assert!((bw - (2e4f64 / 2.35).sqrt()).abs() < 1e-2 * bw, "{bw}");
    }
}
