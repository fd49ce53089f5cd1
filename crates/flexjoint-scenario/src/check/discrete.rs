//! Discrete-time stability: the spectral radius of the zero-order-hold loop map
//! at the control rate, and the largest stable control period.

use flexjoint_analysis::format::{g, g6, time_str};
use flexjoint_analysis::{balanced_spectral_radius, zoh, Finding};
use nalgebra::DMatrix;

use super::linear::Linear;
use super::Context;
use crate::kinds::Estimation;

/// What the controller sees in the sampled loop.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Seen {
    /// The exact state at `t_k`.
    State,
    /// Encoder positions and backward-difference velocities.
    Difference,
}

/// The linear sampled loop at period `t`. The augmented state is
/// `z_k = (x_k, p_{k−1}, …, p_{k−H})` (`p` the measured positions), the
/// measurement `y_k = p_{k−δ}` (`δ = 1` with a one-sample sensor delay),
/// the estimate `x̂ = x_k` (exact) or `(y_k, (y_k − y_{k−1})/T)` (backward
/// differences), `τ_k = K_x̂ x̂ + K_y y_k` and `x_{k+1} = Φ x_k + Γ τ_k`
/// ([`zoh`]).
fn loop_map(lin: &Linear, a: &DMatrix<f64>, seen: Seen, delay: bool, t: f64) -> DMatrix<f64> {
    let (phi, gamma) = zoh(a, &lin.b, t);
    let c = &lin.coords;
    let (d, p) = (c.dim(), c.npos());
    let delta = usize::from(delay);
    let hist = match seen {
        Seen::State => delta,
        Seen::Difference => delta + 1,
    };
    let zd = d + hist * p;
    let psel = c.pos_selector();
    let sel = |lag: usize| -> DMatrix<f64> {
        let mut s = DMatrix::zeros(p, zd);
        if lag == 0 {
            s.view_mut((0, 0), (p, d)).copy_from(&psel);
        } else {
            s.view_mut((0, d + (lag - 1) * p), (p, p))
                .fill_with_identity();
        }
        s
    };
    let y = sel(delta);
    let xhat = match seen {
        Seen::State => {
            let mut s = DMatrix::zeros(d, zd);
            s.view_mut((0, 0), (d, d)).fill_with_identity();
            s
        }
        Seen::Difference => {
            psel.transpose() * &y + c.vel_selector().transpose() * ((&y - sel(delta + 1)) / t)
        }
    };
    let l = &lin.k_est * xhat + &lin.k_meas * &y;
    let mut mz = DMatrix::zeros(zd, zd);
    let mut top = &gamma * l;
    {
        let mut v = top.view_mut((0, 0), (d, d));
        v += &phi;
    }
    mz.view_mut((0, 0), (d, zd)).copy_from(&top);
    for lag in 1..=hist {
        mz.view_mut((d + (lag - 1) * p, 0), (p, zd))
            .copy_from(&sel(lag - 1));
    }
    mz
}

/// Result of the search for the largest stable control period.
enum PeriodSearch {
    /// Unstable already at the smallest period tried.
    None(f64),
    /// Radius below one for every period up to this one.
    Up(f64),
    /// Stable up to the largest period tried.
    Beyond(f64),
}

/// Scans `T` geometrically from `t_min` (factor 1.15) for the first period
/// with `ρ(T) > 1 + tol(T)`, then bisects the boundary (40 halvings in
/// `log T`).
fn largest_stable_period(t_min: f64, t_max: f64, unstable: impl Fn(f64) -> bool) -> PeriodSearch {
    if unstable(t_min) {
        return PeriodSearch::None(t_min);
    }
    let mut lo = t_min;
    let mut hi = None;
    while lo < t_max {
        let next = (lo * 1.15).min(t_max);
        if unstable(next) {
            hi = Some(next);
            break;
        }
        lo = next;
    }
    let Some(mut hi) = hi else {
        return PeriodSearch::Beyond(t_max);
    };
    for _ in 0..40 {
        let mid = (lo * hi).sqrt();
        if unstable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    PeriodSearch::Up(lo)
}

fn period_str(s: &PeriodSearch) -> String {
    match s {
        PeriodSearch::None(t) => format!(
            "no control period ≥ {} is stable (the continuous-time loop is not stable)",
            time_str(*t)
        ),
        PeriodSearch::Up(t) => format!(
            "largest stable control period {} ({} Hz)",
            time_str(*t),
            g(1.0 / t)
        ),
        PeriodSearch::Beyond(t) => {
            format!("stable for every control period up to {}", time_str(*t))
        }
    }
}

/// The spectral radius of `Φ + Γ K` at the control period (friction sign
/// held and at zero velocity), for state feedback and for the loop the
/// configured observer and sensor delay make; Error above `1 + tol`
/// (Warning for an open-loop controller), with the largest stable period.
pub(super) fn findings(lin: &Linear, ctx: &Context, tol_ct: f64, out: &mut Vec<Finding>) {
    let t = ctx.period;
    let a_held = lin.a_with(&lin.slope_held);
    let a_zero = lin.a_zero();
    let tol = |tt: f64| 1e-9 + tt * tol_ct;
    let radius = |a: &DMatrix<f64>, seen: Seen, delay: bool, tt: f64| {
        balanced_spectral_radius(&loop_map(lin, a, seen, delay, tt)).unwrap_or(f64::INFINITY)
    };
    let t_min = (t * 1e-4).max(1e-9);
    let t_max = (t * 1e3).max(1.0);
    let mut cases = vec![(
        Seen::State,
        false,
        "state feedback (the controller sees x at t_k)".to_owned(),
    )];
    let delay_note = if ctx.delay {
        ", readings one sample late"
    } else {
        ""
    };
    match ctx.estimation {
        Estimation::BackwardDifference => cases.push((
            Seen::Difference,
            ctx.delay,
            format!(
                "the configured finite-difference observer (velocities (y_k - y_(k-1))/T{delay_note})"
            ),
        )),
        Estimation::ModelBased | Estimation::Other => {}
        Estimation::Exact => {
            if ctx.delay && lin.k_meas.iter().any(|v| *v != 0.0) {
                cases.push((
                    Seen::State,
                    true,
                    "the configured loop (exact state, measurement one sample late)".to_owned(),
                ));
            }
        }
    }
    for (seen, delay, label) in cases {
        let r_held = radius(&a_held, seen, delay, t);
        let r_zero = radius(&a_zero, seen, delay, t);
        let r = r_held.max(r_zero);
        let search = largest_stable_period(t_min, t_max, |tt| {
            radius(&a_held, seen, delay, tt) > 1.0 + tol(tt)
                || radius(&a_zero, seen, delay, tt) > 1.0 + tol(tt)
        });
        let nums = format!(
            "spectral radius of the loop map Φ + ΓK at {} Hz (T = {}): {} with the friction \
             sign held, {} with the friction slope at zero velocity; {}",
            g(ctx.rate_hz),
            time_str(t),
            g6(r_held),
            g6(r_zero),
            period_str(&search)
        );
        if r > 1.0 + tol(t) {
            let msg = format!(
                "spectral radius {} > 1 at {} Hz with {label}: the sampled loop diverges; {nums}",
                g6(r),
                g(ctx.rate_hz)
            );
            out.push(if ctx.open_loop {
                Finding::warning(
                    Finding::DISCRETE_STABILITY,
                    format!(
                        "{msg} (open-loop controller: the plant's own instability, not the gains)"
                    ),
                )
            } else {
                Finding::error(Finding::DISCRETE_STABILITY, msg)
            });
        } else {
            out.push(Finding::info(
                Finding::DISCRETE_STABILITY,
                format!("{label}: {nums}"),
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::coords::Coords;
    use flexjoint_core::{JointParams, Stribeck};
    use nalgebra::DVector;

    #[test]
    fn difference_observer_loop_of_a_rotor() {
        // J θ̈ = τ under a zero-order hold, a = kd T / J. Exact velocity:
        // θ̇_(k+1) = (1 − a) θ̇_k, stable for a < 2. Backward difference
        // Δ_k = θ_k − θ_(k−1), u_k = T θ̇_k: u_(k+1) = u_k − a Δ_k,
        // Δ_(k+1) = u_k − (a/2) Δ_k, characteristic z² − (1 − a/2) z + a/2,
        // stable (Jury) for a < 2 as well, with complex roots of modulus √(a/2).
        let (j, kd) = (1.0, 1.0);
        let coords = Coords::new(&[JointParams::rigid(1.0, 1.0, 0.0, Stribeck::none())]);
        assert_eq!((coords.n(), coords.m(), coords.ratio[0]), (1, 0, 1.0));
        let lin = Linear {
            coords,
            a_nf: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
            b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / j]),
            d_cols: DMatrix::zeros(2, 1),
            k_est: DMatrix::from_row_slice(1, 2, &[0.0, -kd]),
            k_meas: DMatrix::zeros(1, 1),
            slope_held: vec![0.0],
            slope_zero: vec![0.0],
            motor_zero: vec![],
            tau0: DVector::zeros(1),
        };
        let a = lin.a_with(&[0.0]);
        let rho = |seen, t| balanced_spectral_radius(&loop_map(&lin, &a, seen, false, t)).unwrap();
        // exact velocity: θ̇_(k+1) = (1 − kd T / J) θ̇_k, limit T = 2 J / kd
        assert!(rho(Seen::State, 1.9) < 1.0 + 1e-9 && rho(Seen::State, 2.1) > 1.0);
        let r: Vec<f64> = [0.5, 1.5, 1.9, 2.1]
            .iter()
            .map(|t| rho(Seen::Difference, *t))
            .collect();
        assert!(r[2] < 1.0 + 1e-9 && r[3] > 1.0, "{r:?}");
        assert!((r[3] - 1.05f64.sqrt()).abs() < 1e-9, "{r:?}");
    }
}
