//! Small allocation-free dense linear algebra for the control hot paths.

use nalgebra::{DMatrix, DVector};

pub(crate) use flexjoint_model::linalg::cholesky_in_place;

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky_in_place`].
pub(crate) fn cholesky_solve(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    flexjoint_model::linalg::cholesky_substitute(l, b.as_mut_slice());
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
