//! Gain validation: the Routh–Hurwitz test and polynomial roots.

use flexjoint_core::Error;
use nalgebra::{Complex, DMatrix};

/// Routh–Hurwitz test of the monic polynomial
/// `p(s) = sⁿ + c₁ sⁿ⁻¹ + … + cₙ` given `coeffs = [c₁, …, cₙ]`: true when
/// every root has a negative real part, i.e. when every entry of the first
/// column of the Routh array is positive (a zero entry counts as not
/// stable). The empty polynomial `p(s) = 1` has no roots and is stable.
///
/// For the EHGO of paper eq. (6) the link-side gains `[α₁, α₂]` and the
/// extended motor-side gains `[β₁, β₂, β₃]` must both pass; the paper's
/// `α = (3, 2)` and `β = (6, 11, 6)` do (roots −1, −2 and −1, −2, −3).
///
/// # Example
/// ```
/// use flexjoint_observers::hurwitz;
/// assert!(hurwitz(&[3.0, 2.0])); // (s + 1)(s + 2)
/// assert!(!hurwitz(&[1.0, 1.0, 2.0])); // s³ + s² + s + 2 has roots with Re > 0
/// ```
#[must_use]
pub fn hurwitz(coeffs: &[f64]) -> bool {
    if coeffs.iter().any(|c| !c.is_finite()) {
        return false;
    }
    let n = coeffs.len();
    if n == 0 {
        return true;
    }
    // Routh array rows: row k holds the coefficients a_k, a_{k+2}, … of
    // a_0 sⁿ + a_1 sⁿ⁻¹ + … with a_0 = 1.
    let mut a = Vec::with_capacity(n + 1);
    a.push(1.0);
    a.extend_from_slice(coeffs);
    let width = n / 2 + 1;
    let row = |start: usize| -> Vec<f64> {
        (0..width)
            .map(|j| a.get(start + 2 * j).copied().unwrap_or(0.0))
            .collect()
    };
    let mut prev = row(0);
    let mut cur = row(1);
    for _ in 0..n {
        // every first-column entry must be positive (the first is a_0 = 1)
        if cur[0] <= 0.0 {
            return false;
        }
        let next: Vec<f64> = (0..width)
            .map(|j| {
                let p1 = prev.get(j + 1).copied().unwrap_or(0.0);
                let c1 = cur.get(j + 1).copied().unwrap_or(0.0);
                (cur[0] * p1 - prev[0] * c1) / cur[0]
            })
            .collect();
        prev = cur;
        cur = next;
    }
    true
}

/// Roots of the monic polynomial `sⁿ + c₁ sⁿ⁻¹ + … + cₙ`, as the
/// eigenvalues of its companion matrix, sorted by decreasing real part.
#[must_use]
pub fn polynomial_roots(coeffs: &[f64]) -> Vec<Complex<f64>> {
    let n = coeffs.len();
    if n == 0 || coeffs.iter().any(|c| !c.is_finite()) {
        return Vec::new();
    }
    let mut c = DMatrix::zeros(n, n);
    for j in 0..n {
        c[(0, j)] = -coeffs[j];
    }
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    let Some(mut r) = eigenvalues(&c) else {
        return Vec::new();
    };
    r.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
    r
}

/// Eigenvalues of a real square matrix from its real Schur form, with an
/// iteration limit (`None` when the iteration does not converge).
#[must_use]
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if m.nrows() == 0 {
        return Some(Vec::new());
    }
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = nalgebra::linalg::Schur::try_new(m.clone(), f64::EPSILON, 10_000)?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// Spectral radius of a real square matrix: from [`eigenvalues`], or, when
/// the Schur iteration does not converge, Gelfand's `‖E^k‖^{1/k}` with
/// `k = 2¹⁶` (an upper bound, within a factor `cond^{1/k}`); `None` for a
/// non-finite matrix.
#[must_use]
pub fn spectral_radius(m: &DMatrix<f64>) -> Option<f64> {
    if let Some(e) = eigenvalues(m) {
        return Some(e.iter().map(|z| z.norm()).fold(0.0, f64::max));
    }
    spectral_radius_by_powers(m)
}

/// `ρ(E) = lim ‖E^k‖^{1/k}` (Gelfand) with `k = 2¹⁶` by repeated squaring
/// with rescaling: the fallback when the Schur iteration does not converge
/// (it can stall on exactly repeated eigenvalues, such as one pole per
/// joint). The factor `cond^{1/k}` of a non-normal matrix is below 1.0003
/// for condition numbers up to 10⁸. `None` for a non-finite matrix.
#[must_use]
pub fn spectral_radius_by_powers(m: &DMatrix<f64>) -> Option<f64> {
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let mut a = m.clone();
    let mut log = 0.0_f64;
    let squarings = 16;
    for _ in 0..squarings {
        let nrm = a.norm();
        if nrm == 0.0 {
            return Some(0.0);
        }
        a /= nrm;
        log += nrm.ln();
        a = &a * &a;
        log *= 2.0;
    }
    let nrm = a.norm();
    if nrm == 0.0 {
        return Some(0.0);
    }
    Some(((log + nrm.ln()) / f64::from(1u32 << squarings)).exp())
}

/// `[c₁, …]` and the roots, for messages: `s² + 3 s + 2 (roots -1, -2)`.
pub(crate) fn describe_polynomial(coeffs: &[f64]) -> String {
    let n = coeffs.len();
    let mut s = format!("s{}", superscript(n));
    for (k, c) in coeffs.iter().enumerate() {
        let p = n - k - 1;
        let sign = if *c < 0.0 { '-' } else { '+' };
        let term = match p {
            0 => String::new(),
            1 => " s".to_owned(),
            _ => format!(" s{}", superscript(p)),
        };
        s.push_str(&format!(" {sign} {}{term}", c.abs()));
    }
    let roots: Vec<String> = polynomial_roots(coeffs)
        .iter()
        .map(|z| {
            let re = round4(z.re);
            let im = round4(z.im);
            if im == 0.0 {
                format!("{re}")
            } else if im > 0.0 {
                format!("{re}+{im}i")
            } else {
                format!("{re}-{}i", -im)
            }
        })
        .collect();
    format!("{s} (roots {})", roots.join(", "))
}

fn round4(x: f64) -> f64 {
    let r = (x * 1e4).round() / 1e4;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

fn superscript(n: usize) -> &'static str {
    match n {
        0 => "⁰",
        1 => "",
        2 => "²",
        3 => "³",
        4 => "⁴",
        _ => "ⁿ",
    }
}

/// Checks that `coeffs` has `len` entries and that the monic polynomial is
/// Hurwitz; `key` names the setting in the error.
///
/// # Errors
/// [`Error::Invalid`] with the polynomial, its roots and the rule.
pub(crate) fn check_hurwitz(key: &str, coeffs: &[f64], len: usize) -> Result<(), Error> {
    if coeffs.len() != len {
        return Err(Error::Invalid(format!(
            "{key}: expected {len} gains (the coefficients of a monic polynomial of degree \
             {len}), got {}",
            coeffs.len()
        )));
    }
    if !hurwitz(coeffs) {
        let rule = if len == 2 {
            "both gains must be positive"
        } else {
            "the Routh-Hurwitz conditions are b1 > 0, b3 > 0 and b1 b2 > b3"
        };
        return Err(Error::Invalid(format!(
            "{key} = {coeffs:?}: {} is not Hurwitz ({rule})",
            describe_polynomial(coeffs)
        )));
    }
    Ok(())
}

/// Checks per-joint ε values: one value for every joint or one per joint,
/// each finite and positive; returns them expanded to `dof` entries.
///
/// # Errors
/// [`Error::InvalidParameter`] for `ε ≤ 0` or a non-finite value,
/// [`Error::Invalid`] for a wrong count.
pub(crate) fn check_epsilon(epsilon: &[f64], dof: usize) -> Result<Vec<f64>, Error> {
    let eps = match epsilon.len() {
        1 => vec![epsilon[0]; dof],
        l if l == dof => epsilon.to_vec(),
        l => {
            return Err(Error::Invalid(format!(
                "observer.epsilon: expected 1 value or {dof} (one per joint), got {l}"
            )))
        }
    };
    for &e in &eps {
        if !(e.is_finite() && e > 0.0) {
            return Err(Error::InvalidParameter {
                name: "observer.epsilon".to_owned(),
                value: e,
                reason: "the high-gain parameter must be a finite number ε > 0".to_owned(),
            });
        }
    }
    Ok(eps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn routh_hurwitz_matches_the_roots() {
        assert!(hurwitz(&[]));
        assert!(hurwitz(&[3.0, 2.0]));
        assert!(!hurwitz(&[3.0, 0.0]));
        assert!(!hurwitz(&[-1.0, 2.0]));
        assert!(hurwitz(&[6.0, 11.0, 6.0]));
        // b1 b2 = b3 is marginal (roots ±i on the axis)
        assert!(!hurwitz(&[1.0, 1.0, 1.0]));
        assert!(!hurwitz(&[1.0, 1.0, 2.0]));
        assert!(!hurwitz(&[f64::NAN, 1.0]));
        // cross-check random cubics against their roots
        let mut s = 12345_u64;
        let mut next = || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            #[allow(clippy::cast_precision_loss)]
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            8.0 * u - 2.0
        };
        for _ in 0..500 {
            let c = [next(), next(), next()];
            let stable = polynomial_roots(&c).iter().all(|z| z.re < -1e-9);
            let marginal = polynomial_roots(&c).iter().any(|z| z.re.abs() < 1e-6);
            if !marginal {
                assert_eq!(hurwitz(&c), stable, "{c:?}");
            }
        }
    }

    #[test]
    fn messages_name_the_polynomial_and_roots() {
        let e = check_hurwitz("observer.beta", &[1.0, 1.0, 2.0], 3).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("observer.beta") && m.contains("s³ + 1 s² + 1 s + 2"),
            "{m}"
        );
        assert!(m.contains("not Hurwitz") && m.contains("roots"), "{m}");
        let e = check_epsilon(&[0.0], 3).unwrap_err().to_string();
        assert!(
            e.contains("observer.epsilon = 0") && e.contains("ε > 0"),
            "{e}"
        );
        assert!(check_epsilon(&[0.1, 0.2], 3).is_err());
        assert_eq!(check_epsilon(&[0.1], 2).unwrap(), vec![0.1, 0.1]);
        assert_eq!(
            describe_polynomial(&[3.0, 2.0]),
            "s² + 3 s + 2 (roots -1, -2)"
        );
    }
}
