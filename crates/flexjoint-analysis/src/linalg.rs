//! Eigenvalues, spectral radii, balancing, polynomial roots and the
//! zero-order-hold discretisation.

use nalgebra::linalg::Schur;
use nalgebra::{Complex, DMatrix};

/// Diagonal similarity `D⁻¹ A D` with powers of two that equalises row and
/// column norms (Parlett & Reinsch 1969, LAPACK `gebal` without
/// permutations); eigenvalues are unchanged, their accuracy improves for
/// badly scaled matrices (rows in 1/s, 1/s², 1/J, …).
#[must_use]
pub fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    let mut a = a.clone();
    let n = a.nrows();
    for _ in 0..100 {
        let mut done = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / 2.0;
            while c < g {
                f *= 2.0;
                c *= 4.0;
                g /= 2.0;
            }
            g = r * 2.0;
            while c >= g {
                f /= 2.0;
                c /= 4.0;
                g *= 2.0;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 0..n {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if done {
            break;
        }
    }
    a
}

/// Eigenvalues of a real square matrix, [`balance`]d first, from its real
/// Schur form (up to 100 000 iterations), sorted by decreasing real part,
/// then decreasing `|Im|`, then decreasing `Im` (a conjugate pair as
/// `a + bi, a − bi`). `None` for a non-finite matrix or when the iteration
/// does not converge; empty for a 0 × 0 matrix.
#[must_use]
pub fn balanced_eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if a.nrows() == 0 {
        return Some(Vec::new());
    }
    if a.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = Schur::try_new(balance(a), f64::EPSILON, 100_000)?;
    let mut v: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
    v.sort_by(|x, y| {
        y.re.total_cmp(&x.re)
            .then_with(|| y.im.abs().total_cmp(&x.im.abs()))
            .then_with(|| y.im.total_cmp(&x.im))
    });
    Some(v)
}

/// `ρ(A) = max |λ_i|` from [`balanced_eigenvalues`] (no fallback).
#[must_use]
pub fn balanced_spectral_radius(a: &DMatrix<f64>) -> Option<f64> {
    balanced_eigenvalues(a).map(|v| v.iter().map(|z| z.norm()).fold(0.0, f64::max))
}

/// Eigenvalues of a real square matrix from its real Schur form, without
/// balancing, with up to 10 000 iterations, in the order of the Schur form
/// (`None` for a non-finite matrix or when the iteration does not
/// converge; empty for a 0 × 0 matrix).
#[must_use]
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if m.nrows() == 0 {
        return Some(Vec::new());
    }
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let schur = Schur::try_new(m.clone(), f64::EPSILON, 10_000)?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}

/// Spectral radius `ρ(M) = max |λ_i|` of a real square matrix: from
/// [`eigenvalues`], or, when the Schur iteration does not converge,
/// [`spectral_radius_by_powers`]; `None` for a non-finite matrix.
#[must_use]
pub fn spectral_radius(m: &DMatrix<f64>) -> Option<f64> {
    if let Some(e) = eigenvalues(m) {
        return Some(e.iter().map(|z| z.norm()).fold(0.0, f64::max));
    }
    spectral_radius_by_powers(m)
}

/// `ρ(E) = lim ‖E^k‖^{1/k}` (Gelfand's formula) with `k = 2¹⁶` by repeated
/// squaring with rescaling: the fallback when the Schur iteration does not
/// converge (it can stall on exactly repeated eigenvalues, such as one pole
/// per joint). An upper bound within the factor `cond^{1/k}` of a
/// non-normal matrix, below 1.0003 for condition numbers up to 10⁸. `None`
/// for a non-finite matrix.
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

/// Roots of the monic polynomial `sⁿ + c₁ sⁿ⁻¹ + … + cₙ` as the
/// [`eigenvalues`] of its companion matrix (first row `−c`, ones on the
/// subdiagonal), sorted by decreasing real part, then decreasing imaginary
/// part. Empty for no coefficients, a non-finite one, or when the
/// iteration does not converge.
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

/// Zero-order-hold discretisation of `ẋ = A x + B u` over a period `t`:
/// `exp([[A, B], [0, 0]] t) = [[Φ, Γ], [0, I]]`, so `Φ = e^{A t}` and
/// `Γ = ∫₀ᵗ e^{A s} ds B` (Franklin, Powell & Workman, *Digital Control of
/// Dynamic Systems*, §4.3.3). Returns `(Φ, Γ)`.
#[must_use]
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, t: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (d, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(d + m, d + m);
    aug.view_mut((0, 0), (d, d)).copy_from(&(a * t));
    aug.view_mut((0, d), (d, m)).copy_from(&(b * t));
    let e = aug.exp();
    (
        e.view((0, 0), (d, d)).into_owned(),
        e.view((0, d), (d, m)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn zoh_of_a_double_integrator_is_the_closed_form() {
        // Φ = [[1, T], [0, 1]], Γ = [T²/2, T]
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        for t in [0.1, 1e-3, 2.0] {
            let (phi, gamma) = zoh(&a, &b, t);
            let tol = 1e-14 * t.max(1.0) * t.max(1.0);
            assert!((phi[(0, 0)] - 1.0).abs() < tol && (phi[(1, 1)] - 1.0).abs() < tol);
            assert!((phi[(0, 1)] - t).abs() < tol && phi[(1, 0)].abs() < tol);
            assert!((gamma[(0, 0)] - t * t / 2.0).abs() < tol);
            assert!((gamma[(1, 0)] - t).abs() < tol);
        }
    }

    #[test]
    fn zoh_of_a_first_order_lag() {
        // ẋ = −a x + u: Φ = e^{−aT}, Γ = (1 − e^{−aT})/a
        let (phi, gamma) = zoh(
            &DMatrix::from_element(1, 1, -2.0),
            &DMatrix::from_element(1, 1, 1.0),
            0.3,
        );
        let e = (-0.6f64).exp();
        assert!((phi[(0, 0)] - e).abs() < 1e-14);
        assert!((gamma[(0, 0)] - (1.0 - e) / 2.0).abs() < 1e-14);
    }

    #[test]
    fn eigenvalues_of_known_matrices() {
        // rotation generator: ±i ω
        let w = 3.0;
        let m = DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0]);
        for e in [balanced_eigenvalues(&m).unwrap(), eigenvalues(&m).unwrap()] {
            assert_eq!(e.len(), 2);
            for z in &e {
                assert!(
                    z.re.abs() < 1e-12 && (z.im.abs() - w).abs() < 1e-12,
                    "{e:?}"
                );
            }
        }
        let e = balanced_eigenvalues(&m).unwrap();
        assert!(e[0].im > 0.0, "pair ordered +i first: {e:?}");
        // triangular: the diagonal, sorted by decreasing real part
        let t = DMatrix::from_row_slice(3, 3, &[-1.0, 5.0, 2.0, 0.0, 2.0, 7.0, 0.0, 0.0, -4.0]);
        let re: Vec<f64> = balanced_eigenvalues(&t)
            .unwrap()
            .iter()
            .map(|z| z.re)
            .collect();
        for (g, w) in re.iter().zip([2.0, -1.0, -4.0]) {
            assert!((g - w).abs() < 1e-12, "{re:?}");
        }
        assert!((balanced_spectral_radius(&t).unwrap() - 4.0).abs() < 1e-12);
        assert!((spectral_radius(&t).unwrap() - 4.0).abs() < 1e-12);
        assert!(balanced_eigenvalues(&DMatrix::zeros(0, 0))
            .unwrap()
            .is_empty());
        let bad = DMatrix::from_element(2, 2, f64::NAN);
        assert!(balanced_eigenvalues(&bad).is_none() && eigenvalues(&bad).is_none());
        assert!(spectral_radius(&bad).is_none() && spectral_radius_by_powers(&bad).is_none());
    }

    #[test]
    fn eigenvalues_of_a_badly_scaled_matrix() {
        // companion of (s + 1)(s + 1e3)(s + 1e6) under a diagonal similarity
        let c = DMatrix::from_row_slice(
            3,
            3,
            &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1e9, -1.001001e9, -1.001001e6],
        );
        let d = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0, 1e-4, 1e5]));
        let m = d.clone() * c * d.try_inverse().unwrap();
        let e = balanced_eigenvalues(&m).unwrap();
        let re: Vec<f64> = e.iter().map(|z| z.re).collect();
        for (got, want) in re.iter().zip([-1.0, -1e3, -1e6]) {
            assert!((got - want).abs() < 1e-6 * want.abs(), "{re:?}");
        }
        // balancing keeps the spectrum and evens out the norms
        let b = balance(&m);
        assert!((b.trace() - m.trace()).abs() < 1e-9 * m.trace().abs());
        assert!(b.amax() < m.amax());
    }

    #[test]
    fn spectral_radius_by_powers_bounds_a_jordan_block() {
        // ρ = 0.9 with a 2 × 2 Jordan block: the power estimate is close
        let m = DMatrix::from_row_slice(2, 2, &[0.9, 1.0, 0.0, 0.9]);
        let r = spectral_radius_by_powers(&m).unwrap();
        assert!((0.9 - 1e-9..0.9 * 1.0003).contains(&r), "{r}");
        assert_eq!(spectral_radius_by_powers(&DMatrix::zeros(2, 2)), Some(0.0));
    }

    #[test]
    fn roots_of_known_polynomials() {
        let r = polynomial_roots(&[6.0, 11.0, 6.0]);
        for (z, w) in r.iter().zip([-1.0, -2.0, -3.0]) {
            assert!((z.re - w).abs() < 1e-9 && z.im.abs() < 1e-9, "{r:?}");
        }
        let r = polynomial_roots(&[2.0, 5.0]); // −1 ± 2i
        assert!((r[0].im - 2.0).abs() < 1e-12 && (r[1].im + 2.0).abs() < 1e-12);
        assert!(polynomial_roots(&[]).is_empty());
        assert!(polynomial_roots(&[f64::NAN]).is_empty());
    }
}
