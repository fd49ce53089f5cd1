//! Gain-selection helpers and the documented stability bounds of the
//! controllers (docs/controllers.md).

use flexjoint_core::{Error, JointParams, Transmission};
use flexjoint_model::{crba, gravity, Data, JointKind, Model, SplitMix64};
use nalgebra::{DMatrix, DVector, SymmetricEigen};

/// Coefficients `[c1, …, cm]` of `(s + ω)^m = s^m + c1 s^(m−1) + … + cm`,
/// i.e. `c_k = C(m, k) ω^k`: gains that put every closed-loop pole of a
/// chain of `m` integrators at `−ω`. For `m = 4`: `[4ω, 6ω², 4ω³, ω⁴]`.
#[must_use]
pub fn binomial_gains(omega: f64, order: usize) -> Vec<f64> {
    let mut c = Vec::with_capacity(order);
    let mut binom = 1.0;
    let mut pow = 1.0;
    for k in 1..=order {
        #[allow(clippy::cast_precision_loss)]
        let (num, den) = ((order + 1 - k) as f64, k as f64);
        binom = binom * num / den;
        pow *= omega;
        c.push(binom * pow);
    }
    c
}

/// True when the monic polynomial `s^m + c1 s^(m−1) + … + cm` is Hurwitz
/// (every root in the open left half-plane), by the Routh array: all
/// first-column entries must be positive. A zero entry counts as not
/// Hurwitz.
#[must_use]
pub fn is_hurwitz(coeffs: &[f64]) -> bool {
    if coeffs.iter().any(|c| !c.is_finite() || *c <= 0.0) {
        return false;
    }
    let m = coeffs.len();
    let mut a = Vec::with_capacity(m + 1);
    a.push(1.0);
    a.extend_from_slice(coeffs);
    let width = m / 2 + 1;
    let mut prev: Vec<f64> = (0..width).map(|j| *a.get(2 * j).unwrap_or(&0.0)).collect();
    let mut cur: Vec<f64> = (0..width)
        .map(|j| *a.get(2 * j + 1).unwrap_or(&0.0))
        .collect();
    for _ in 1..m {
        if cur[0] <= 0.0 {
            return false;
        }
        let next: Vec<f64> = (0..width)
            .map(|j| {
                let p = prev.get(j + 1).copied().unwrap_or(0.0);
                let c = cur.get(j + 1).copied().unwrap_or(0.0);
                (cur[0] * p - prev[0] * c) / cur[0]
            })
            .collect();
        prev = cur;
        cur = next;
    }
    cur[0] > 0.0
}

/// Checks that a per-joint gain vector has `n` finite entries, all positive
/// (`positive`) or all non-negative; names the entry as `name[i]`.
///
/// # Errors
/// [`Error::DimensionMismatch`] or [`Error::InvalidParameter`].
pub fn check_gains(name: &str, v: &DVector<f64>, n: usize, positive: bool) -> Result<(), Error> {
    Error::check_len(name, n, v.len())?;
    for (i, x) in v.iter().enumerate() {
        if positive {
            Error::check_positive(&format!("{name}[{i}]"), *x)?;
        } else {
            Error::check_non_negative(&format!("{name}[{i}]"), *x)?;
        }
    }
    Ok(())
}

/// The frequency of the elastic (fast) mode of joint `i` with the link
/// inertia `m_ii` seen by it: `ω_f = √(K (1/(N² J) + 1/m_ii))`, rad/s (the
/// two-mass mode of the spring between the motor inertia at the link, `N² J`,
/// and the link). Infinite for a rigid joint.
#[must_use]
pub fn elastic_frequency(joint: &JointParams, m_ii: f64) -> f64 {
    match joint.transmission {
        Transmission::Elastic { stiffness } => {
            (stiffness * (1.0 / joint.reflected_inertia() + 1.0 / m_ii)).sqrt()
        }
        Transmission::Rigid => f64::INFINITY,
    }
}

/// Position ranges used to scan a model: the URDF limits, or `±π` for an
/// unlimited revolute joint and `±1 m` for an unlimited prismatic one.
#[must_use]
pub fn scan_ranges(model: &Model) -> Vec<(f64, f64)> {
    model
        .bodies()
        .iter()
        .map(|b| {
            let (lo, hi) = (b.limits.lower, b.limits.upper);
            if lo.is_finite() && hi.is_finite() && hi >= lo {
                (lo, hi)
            } else {
                match b.kind {
                    JointKind::Revolute => (-std::f64::consts::PI, std::f64::consts::PI),
                    JointKind::Prismatic => (-1.0, 1.0),
                }
            }
        })
        .collect()
}

/// Sample points of a scan: a full grid of about `budget` points for up to
/// four joints, pseudo-random points (fixed seed) beyond.
fn scan_points(model: &Model, budget: usize, mut f: impl FnMut(&DVector<f64>)) {
    let n = model.dof();
    let ranges = scan_ranges(model);
    let mut q = DVector::zeros(n);
    if n == 0 {
        return;
    }
    if n <= 4 {
        #[allow(
            clippy::cast_possible_truncation,
            clippy::cast_sign_loss,
            clippy::cast_precision_loss
        )]
        let pts = ((budget as f64).powf(1.0 / n as f64).floor() as usize).max(3);
        let total = pts.pow(u32::try_from(n).unwrap_or(4));
        for idx in 0..total {
            let mut rest = idx;
            for (k, r) in ranges.iter().enumerate() {
                let c = rest % pts;
                rest /= pts;
                #[allow(clippy::cast_precision_loss)]
                let s = c as f64 / (pts - 1) as f64;
                q[k] = r.0 + s * (r.1 - r.0);
            }
            f(&q);
        }
    } else {
        let mut rng = SplitMix64(0x5eed_ca11);
        for _ in 0..budget {
            for (k, r) in ranges.iter().enumerate() {
                q[k] = rng.uniform(r.0, r.1);
            }
            f(&q);
        }
    }
}

/// `α ≈ max_q ‖∂G/∂q‖₂` over the joint ranges of [`scan_ranges`], the
/// gravity-gradient bound of Tomei's condition (PD with gravity
/// compensation). `∂G/∂q` by central differences of [`gravity`] (step
/// 1e−6), symmetrised (it is the Hessian of the potential energy); a grid of
/// about 5000 points for up to four joints, 5000 pseudo-random points
/// beyond. Returns `α` and the configuration where it was found. A sampled
/// maximum can miss a sharper peak between the samples: use a margin.
///
/// # Errors
/// [`Error::Invalid`] if the model functions fail (not expected).
pub fn gravity_gradient_bound(model: &Model) -> Result<(f64, DVector<f64>), Error> {
    let n = model.dof();
    let mut data = Data::new(model);
    let mut best = (0.0, DVector::zeros(n));
    let mut jac = DMatrix::zeros(n, n);
    let mut x = DVector::zeros(n);
    let mut failed = None;
    scan_points(model, 5000, |q| {
        x.copy_from(q);
        for k in 0..n {
            let h = 1e-6 * q[k].abs().max(1.0);
            x[k] = q[k] + h;
            let gp = match gravity(model, &mut data, &x) {
                Ok(g) => g.clone(),
                Err(e) => {
                    failed = Some(e.to_string());
                    return;
                }
            };
            x[k] = q[k] - h;
            let gm = match gravity(model, &mut data, &x) {
                Ok(g) => g.clone(),
                Err(e) => {
                    failed = Some(e.to_string());
                    return;
                }
            };
            x[k] = q[k];
            jac.set_column(k, &((gp - gm) / (2.0 * h)));
        }
        let sym = (&jac + jac.transpose()) * 0.5;
        let norm = SymmetricEigen::new(sym)
            .eigenvalues
            .iter()
            .map(|v| v.abs())
            .fold(0.0, f64::max);
        if norm > best.0 {
            best = (norm, q.clone());
        }
    });
    match failed {
        Some(e) => Err(Error::Invalid(format!("gravity gradient: {e}"))),
        None => Ok(best),
    }
}

/// Smallest and largest diagonal entries `M_ii(q)` of the mass matrix over
/// the joint ranges of [`scan_ranges`] (same sampling as
/// [`gravity_gradient_bound`]): the link inertia each joint sees, for the
/// time-scale rules of docs/controllers.md.
///
/// # Errors
/// [`Error::Invalid`] if the model functions fail (not expected).
pub fn link_inertia_range(model: &Model) -> Result<(DVector<f64>, DVector<f64>), Error> {
    let n = model.dof();
    let mut data = Data::new(model);
    let mut lo = DVector::from_element(n, f64::INFINITY);
    let mut hi: DVector<f64> = DVector::zeros(n);
    let mut failed = None;
    scan_points(model, 2000, |q| match crba(model, &mut data, q) {
        Ok(m) => {
            for i in 0..n {
                lo[i] = lo[i].min(m[(i, i)]);
                hi[i] = hi[i].max(m[(i, i)]);
            }
        }
        Err(e) => failed = Some(e.to_string()),
    });
    match failed {
        Some(e) => Err(Error::Invalid(format!("mass matrix: {e}"))),
        None => Ok((lo, hi)),
    }
}

/// Tomei's set-point condition for [`PdGravity`](crate::PdGravity) as a
/// per-joint bound on the motor-side proportional gain: the link-side
/// stiffness of the spring–PD chain, `K N² k_p / (K + N² k_p)`, exceeds `α`
/// iff `k_p > K α / (N² (K − α))` (elastic joint, possible only when
/// `K > α`; infinite otherwise), or `k_p > α / N²` (rigid joint).
#[must_use]
pub fn tomei_min_kp(joints: &[JointParams], alpha: f64) -> DVector<f64> {
    DVector::from_iterator(
        joints.len(),
        joints.iter().map(|j| {
            let n2 = j.gear_ratio * j.gear_ratio;
            match j.transmission {
                Transmission::Elastic { stiffness } if stiffness > alpha => {
                    stiffness * alpha / (n2 * (stiffness - alpha))
                }
                Transmission::Elastic { .. } => f64::INFINITY,
                Transmission::Rigid => alpha / n2,
            }
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomial_and_routh() {
        let c = binomial_gains(2.0, 4);
        assert_eq!(c, vec![8.0, 24.0, 32.0, 16.0]);
        assert!(is_hurwitz(&c));
        assert!(is_hurwitz(&binomial_gains(30.0, 5)));
        assert!(is_hurwitz(&[3.0, 2.0]));
        // s^3 + s^2 + s + 2: Routh 1, 1, -1 -> unstable
        assert!(!is_hurwitz(&[1.0, 1.0, 2.0]));
        // s^4 + s^3 + 5 s^2 + s + 10: k3 k2 - k1 = 4 > 0 but k3 k2 k1 - k1² - k3² k0 = -6 < 0
        assert!(!is_hurwitz(&[1.0, 5.0, 1.0, 10.0]));
        assert!(is_hurwitz(&[1.0, 5.0, 1.0, 1.0]));
        assert!(!is_hurwitz(&[1.0, -1.0]));
        assert!(!is_hurwitz(&[f64::NAN, 1.0]));
    }

    #[test]
    fn tomei_bound_inverts_the_chain_stiffness() {
        let j = JointParams::elastic(160.0, 360.0, 1.42e-5, 0.0, flexjoint_core::Stribeck::none());
        let kp = tomei_min_kp(&[j], 25.0)[0];
        let kpl = 360.0 * 360.0 * kp;
        assert!((160.0 * kpl / (160.0 + kpl) - 25.0).abs() < 1e-9);
        assert!(tomei_min_kp(&[j], 200.0)[0].is_infinite());
    }
}
