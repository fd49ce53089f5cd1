//! Small allocation-free dense linear algebra shared by the plant, the
//! observers and the controllers (the `n × n` systems of a few joints,
//! where nalgebra's general decompositions would allocate).

use nalgebra::{DMatrix, DVector};

/// Cholesky factorisation `A = L Lᵀ` in place (Golub & Van Loan, *Matrix
/// Computations*, §4.2): the lower triangle of `a` is overwritten by `L`,
/// the strict upper triangle is left untouched. Returns `false` when `a` is
/// not square or a pivot is not positive and finite (A not positive
/// definite).
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    if a.ncols() != n {
        return false;
    }
    // column-major storage: element (i, j) at i + j n
    let l = a.as_mut_slice();
    for j in 0..n {
        let mut d = l[j + j * n];
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        l[j + j * n] = d;
        for i in (j + 1)..n {
            let mut s = l[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s / d;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place (`x` holds `b` on entry) with the factor
/// of [`cholesky_in_place`]: forward substitution `L y = b`, then backward
/// `Lᵀ x = y`.
pub fn cholesky_substitute(l: &DMatrix<f64>, x: &mut [f64]) {
    let n = l.nrows();
    let l = l.as_slice();
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i + k * n] * x[k];
        }
        x[i] = s / l[i + i * n];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= l[k + i * n] * x[k];
        }
        x[i] = s / l[i + i * n];
    }
}

/// Solves `A x = b` in place for a symmetric positive-definite `A`: `a` is
/// overwritten by its Cholesky factor, `b` by `x`. Returns `false` (leaving
/// `b` unchanged) when `A` is not positive definite or the sizes differ.
pub fn cholesky_solve_in_place(a: &mut DMatrix<f64>, b: &mut DVector<f64>) -> bool {
    if b.len() != a.nrows() || !cholesky_in_place(a) {
        return false;
    }
    cholesky_substitute(a, b.as_mut_slice());
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_systems_and_rejects_indefinite() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let x = DVector::from_vec(vec![0.3, -1.0, 2.0]);
        let mut b = &m * &x;
        let mut a = m.clone();
        assert!(cholesky_solve_in_place(&mut a, &mut b));
        assert!((b - x).norm() < 1e-14);
        // the factor reproduces the matrix
        let l = a.lower_triangle();
        assert!((&l * l.transpose() - m).norm() < 1e-14);
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let mut b = DVector::from_vec(vec![1.0, 1.0]);
        assert!(!cholesky_solve_in_place(&mut bad, &mut b));
        assert_eq!(b[0], 1.0);
    }
}
