//! Stability of the configured integrator step, `|R(λ h)| ≤ 1` with the
//! stability function of its kind ([`IntegratorConfig::stability_function`]).

use flexjoint_analysis::format::{g, time_str, vec_str, z_str};
use flexjoint_analysis::{balanced_eigenvalues, limiting_step, Finding};
use flexjoint_sim::IntegratorConfig;

use super::eigen::re_tolerance;
use super::linear::Linear;
use super::Context;

/// RK4: the sub-step against the largest stable step over the eigenvalues
/// of `A` with the friction slope at zero velocity (Error outside, with
/// the step, kind or smoothing velocity that would fix it).
/// Dormand–Prince: the step its stability region forces and the steps
/// over the run (Warning below `min_step`).
pub(super) fn findings(lin: &Linear, ctx: &Context, out: &mut Vec<Finding>) {
    let a_zero = lin.a_zero();
    let a_held = lin.a_with(&lin.slope_held);
    let (Some(e_zero), Some(e_held)) =
        (balanced_eigenvalues(&a_zero), balanced_eigenvalues(&a_held))
    else {
        out.push(Finding::error(
            Finding::INTEGRATOR,
            "the eigenvalue iteration did not converge on the open-loop Jacobian",
        ));
        return;
    };
    let tol = re_tolerance(&e_zero);
    let lam_max = e_zero.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let n = lin.coords.n();
    let r = ctx.integrator.stability_function();
    // friction rate of each joint at zero velocity, F'(0) (M_eff⁻¹)_ii
    let rates: Vec<f64> = (0..n)
        .map(|i| lin.slope_zero[i] * lin.d_cols[(n + i, i)])
        .collect();
    let head = format!(
        "open-loop Jacobian with the friction slope at zero velocity: max |λ| = {} 1/s \
         (friction rates F'(0) (M⁻¹)_ii = {} 1/s)",
        g(lam_max),
        vec_str(&rates)
    ) + &if lin.motor_zero.iter().any(|r| *r != 0.0) {
        format!(
            "; motor-side friction rates f_c/(v_m J) = {} 1/s",
            vec_str(&lin.motor_zero)
        )
    } else {
        String::new()
    };
    match ctx.integrator {
        IntegratorConfig::Rk4 { .. } => {
            // the plant's sub-step: the period split into equal steps ≤ step
            let h = ctx
                .integrator
                .fixed_substep(ctx.period)
                .unwrap_or(ctx.period);
            let (h_max, lim) = limiting_step(&e_zero, tol, r);
            let (h_held, _) = limiting_step(&e_held, re_tolerance(&e_held), r);
            let lim_str = lim.map_or_else(String::new, |z| {
                format!(
                    " set by λ = {} (|λ h| = {} at the configured step)",
                    z_str(z),
                    g(z.norm() * h)
                )
            });
            if h > h_max * (1.0 + 1e-9) {
                let mut advice = vec![format!("integrator.step ≤ {} (s)", g(h_max * 0.95))];
                advice.push("integrator.kind = \"dormand_prince\"".to_owned());
                let mut vs = Vec::new();
                for (i, rate) in rates.iter().enumerate() {
                    if rate * h > 2.785 {
                        let f = &ctx.friction[i];
                        let x = 2.785 / (h * lin.d_cols[(n + i, i)]);
                        if x > f.viscous {
                            vs.push(format!(
                                "{} smoothing_velocity ≥ {}",
                                ctx.name(i),
                                g((f.coulomb + f.stiction) / (x - f.viscous))
                            ));
                        }
                    }
                }
                if !vs.is_empty() {
                    advice.push(format!(
                        "a larger friction smoothing_velocity in the robot file ({}, at this step)",
                        vs.join(", ")
                    ));
                }
                out.push(Finding::error(
                    Finding::INTEGRATOR,
                    format!(
                        "rk4 sub-step {} is outside the RK4 stability region (|R(λh)| ≤ 1, \
                         |λh| ≤ 2.785 on the real axis): largest stable step {}{lim_str}; {head}; \
                         without the friction band (sign held) the limit is {}; use {}",
                        time_str(h),
                        time_str(h_max),
                        time_str(h_held),
                        advice.join(", or ")
                    ),
                ));
            } else {
                out.push(Finding::info(
                    Finding::INTEGRATOR,
                    format!(
                        "rk4 sub-step {} within the stability limit {}{lim_str}; {head}",
                        time_str(h),
                        time_str(h_max)
                    ),
                ));
            }
        }
        IntegratorConfig::DormandPrince {
            min_step, max_step, ..
        } => {
            let (h_dp, lim) = limiting_step(&e_zero, tol, r);
            let lim_str = lim.map_or_else(String::new, |z| format!(" (λ = {})", z_str(z)));
            let steps = ctx.duration / h_dp;
            let msg = format!(
                "dormand_prince: its stability region (|R5(λh)| ≤ 1) limits the step to {}{lim_str} \
                 while the Jacobian is this stiff (link velocities near zero), about {} steps ({} \
                 evaluations) over {} s if it lasts; {head}",
                time_str(h_dp),
                g(steps.ceil()),
                g((6.0 * steps).ceil()),
                g(ctx.duration)
            );
            let max_step = max_step.unwrap_or(ctx.period);
            out.push(if h_dp < min_step {
                Finding::warning(
                    Finding::INTEGRATOR,
                    format!(
                        "{msg}; below integrator.min_step = {}: the run will stop as stiff",
                        time_str(min_step)
                    ),
                )
            } else {
                Finding::info(
                    Finding::INTEGRATOR,
                    format!("{msg}; max_step = {}", time_str(max_step)),
                )
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use flexjoint_analysis::stable_step;
    use flexjoint_sim::{dormand_prince_stability, rk4_stability};
    use nalgebra::Complex;

    #[test]
    fn rk4_and_dormand_prince_real_axis_limits() {
        let h = stable_step(Complex::new(-1.0, 0.0), 0.0, rk4_stability).unwrap();
        assert!((h - 2.785).abs() < 1e-3, "{h}");
        let h = stable_step(Complex::new(0.0, 1.0), 0.0, rk4_stability).unwrap();
        assert!((h - 2.0 * 2f64.sqrt()).abs() < 1e-3, "{h}");
        assert!(stable_step(Complex::new(1.0, 0.0), 0.0, rk4_stability).is_none());
        let h = stable_step(Complex::new(-1.0, 0.0), 0.0, dormand_prince_stability).unwrap();
        assert!((h - 3.307).abs() < 1e-2, "{h}");
    }
}
