//! Continuous-time closed-loop eigenvalues of `A + B K`.

use flexjoint_analysis::balanced_eigenvalues;
use flexjoint_analysis::format::{chop, eig_str, g, vec_str};
use flexjoint_analysis::Finding;
use nalgebra::Complex;

use super::linear::Linear;
use super::Context;

/// Tolerance on "positive" real parts: `10⁻⁶ max(1, max |λ|)`, above the
/// finite-difference and rounding noise of structurally zero eigenvalues.
pub(super) fn re_tolerance(eigs: &[Complex<f64>]) -> f64 {
    1e-6 * eigs.iter().map(|z| z.norm()).fold(1.0, f64::max)
}

/// Smallest `|Re λ|` and the most negative (or largest-magnitude) real part.
fn extreme_real_parts(e: &[Complex<f64>]) -> (f64, f64) {
    let slow = e.iter().map(|z| z.re.abs()).fold(f64::INFINITY, f64::min);
    let fast = e
        .iter()
        .map(|z| z.re)
        .fold(0.0, |acc: f64, r| if r.abs() > acc.abs() { r } else { acc });
    (if slow.is_finite() { slow } else { 0.0 }, fast)
}

/// Reports the closed-loop eigenvalues with the friction sign held and with
/// the friction slope at zero velocity; Error (Warning for an open-loop
/// controller) when `max Re λ > tol`. Returns the tolerance on positive
/// real parts used (1/s).
pub(super) fn findings(lin: &Linear, ctx: &Context, out: &mut Vec<Finding>) -> f64 {
    let k = lin.k();
    let a_held = lin.a_with(&lin.slope_held) + &lin.b * &k;
    let a_zero = lin.a_zero() + &lin.b * &k;
    let (Some(e_held), Some(e_zero)) =
        (balanced_eigenvalues(&a_held), balanced_eigenvalues(&a_zero))
    else {
        out.push(Finding::error(
            Finding::EIGENVALUES,
            "the eigenvalue iteration did not converge on the closed-loop Jacobian",
        ));
        return 1e-6;
    };
    let tol = re_tolerance(&e_held);
    let v0 = vec_str(ctx.initial.qd.as_slice());
    let (slow, fast) = extreme_real_parts(&e_held);
    out.push(Finding::info(
        Finding::EIGENVALUES,
        format!(
            "closed loop A + BK at t = 0 (q_dot = {v0}, tau = {} N·m, friction sign held, \
             F'(v0) = {}): {} eigenvalues {}; slowest |Re| = {} 1/s, fastest Re = {} 1/s",
            vec_str(lin.tau0.as_slice()),
            vec_str(&lin.slope_held),
            e_held.len(),
            eig_str(&e_held),
            g(chop(slow, tol)),
            g(fast)
        ),
    ));
    let (_, fast_zero) = extreme_real_parts(&e_zero);
    out.push(Finding::info(
        Finding::EIGENVALUES,
        format!(
            "with the friction slope at zero velocity F'(0) = (f1 + f2)/v_s + f3 = {}: {}; \
             fastest Re = {} 1/s",
            vec_str(&lin.slope_zero),
            eig_str(&e_zero),
            g(fast_zero)
        ),
    ));
    let unstable: Vec<Complex<f64>> = e_held.iter().copied().filter(|z| z.re > tol).collect();
    if !unstable.is_empty() {
        let worst = unstable[0].re;
        let zero_note = if e_zero.iter().any(|z| z.re > re_tolerance(&e_zero)) {
            "also with the friction slope at zero velocity"
        } else {
            "stiction at zero velocity hides it only until the link slides"
        };
        let msg = format!(
            "{} eigenvalue(s) with positive real part {} (tolerance {} 1/s): the loop is unstable \
             at the start of the reference, errors grow by e every {} s; {zero_note}",
            unstable.len(),
            eig_str(&unstable),
            g(tol),
            g(1.0 / worst)
        );
        out.push(if ctx.open_loop {
            Finding::warning(
                Finding::EIGENVALUES,
                format!(
                    "{msg} (open-loop controller: nothing corrects the plant's own instability \
                     or the residual of an inexact gravity feed-forward)"
                ),
            )
        } else {
            Finding::error(Finding::EIGENVALUES, msg)
        });
    }
    tol
}
