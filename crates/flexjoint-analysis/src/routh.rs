//! The Routh–Hurwitz test.

/// Routh–Hurwitz test of the monic polynomial
/// `p(s) = sⁿ + c₁ sⁿ⁻¹ + … + cₙ` given `coeffs = [c₁, …, cₙ]`: true when
/// every root has a negative real part, i.e. when every entry of the first
/// column of the Routh array is positive (Gantmacher, *The Theory of
/// Matrices*, vol. II, §XV.6).
///
/// Convention: a zero first-column entry (a root on the imaginary axis or
/// a degenerate array) counts as not stable; a non-finite coefficient is
/// not stable; the empty polynomial `p(s) = 1` has no roots and is stable.
///
/// For the EHGO of paper eq. (6) the link-side gains `[α₁, α₂]` and the
/// extended motor-side gains `[β₁, β₂, β₃]` must both pass; the paper's
/// `α = (3, 2)` and `β = (6, 11, 6)` do (roots −1, −2 and −1, −2, −3).
///
/// # Example
/// ```
/// use flexjoint_analysis::hurwitz;
/// assert!(hurwitz(&[3.0, 2.0])); // (s + 1)(s + 2)
/// assert!(!hurwitz(&[1.0, 1.0, 2.0])); // s³ + s² + s + 2 has roots with Re > 0
/// assert!(hurwitz(&[])); // p(s) = 1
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::polynomial_roots;

    #[test]
    fn known_polynomials() {
        assert!(hurwitz(&[]));
        assert!(hurwitz(&[0.5]));
        assert!(!hurwitz(&[-0.5]));
        assert!(!hurwitz(&[0.0]));
        assert!(hurwitz(&[3.0, 2.0]));
        assert!(!hurwitz(&[3.0, 0.0]));
        assert!(!hurwitz(&[0.0, 1.0])); // s² + 1
        assert!(!hurwitz(&[-1.0, 2.0]));
        assert!(hurwitz(&[6.0, 11.0, 6.0]));
        // b1 b2 = b3 is marginal (roots ±i on the axis)
        assert!(!hurwitz(&[1.0, 1.0, 1.0]));
        assert!(!hurwitz(&[1.0, 1.0, 2.0]));
        // s⁴ + s³ + 5 s² + s + 10: the second Hurwitz minor is positive,
        // the third negative
        assert!(!hurwitz(&[1.0, 5.0, 1.0, 10.0]));
        assert!(hurwitz(&[1.0, 5.0, 1.0, 1.0]));
        assert!(hurwitz(&[4.0, 6.0, 4.0, 1.0])); // (s + 1)⁴
        assert!(hurwitz(&[5.0, 10.0, 10.0, 5.0, 1.0])); // (s + 1)⁵
        assert!(!hurwitz(&[f64::NAN, 1.0]));
        assert!(!hurwitz(&[1.0, f64::INFINITY]));
    }

    #[test]
    fn agrees_with_the_roots_of_random_cubics_and_quartics() {
        let mut s = 12345_u64;
        let mut next = || {
            s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
            #[allow(clippy::cast_precision_loss)]
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            8.0 * u - 2.0
        };
        for k in 0..1000 {
            let c: Vec<f64> = (0..3 + k % 2).map(|_| next()).collect();
            let roots = polynomial_roots(&c);
            let stable = roots.iter().all(|z| z.re < -1e-9);
            let marginal = roots.iter().any(|z| z.re.abs() < 1e-6);
            if !marginal {
                assert_eq!(hurwitz(&c), stable, "{c:?}");
            }
        }
    }
}
