//! Small allocation-free dense linear algebra for the control hot paths.

use nalgebra::{DMatrix, DVector};

/// Cholesky factorisation `A = L Lᵀ` in place (Golub & Van Loan, §4.2): the
/// lower triangle of `a` is overwritten by `L`, the strict upper triangle is
/// left untouched. Returns `false` when a pivot is not positive and finite
/// (A not positive definite).
pub(crate) fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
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

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    let l = l.as_slice();
    let x = b.as_mut_slice();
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

/// `out = A x` without allocating.
pub(crate) fn mat_vec(a: &DMatrix<f64>, x: &DVector<f64>, out: &mut DVector<f64>) {
    out.gemv(1.0, a, x, 0.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factor_and_solve() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let x = DVector::from_vec(vec![0.3, -1.0, 2.0]);
        let mut b = &m * &x;
        let mut l = m.clone();
        assert!(cholesky_in_place(&mut l));
        cholesky_solve(&l, &mut b);
        assert!((b - &x).norm() < 1e-14);
        let mut out = DVector::zeros(3);
        mat_vec(&m, &x, &mut out);
        assert!((out - &m * &x).norm() < 1e-15);
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky_in_place(&mut bad));
    }
}
