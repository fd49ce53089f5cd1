//! Small allocation-free dense linear algebra for the update paths.

use nalgebra::{DMatrix, DVector};

pub(crate) use flexjoint_model::linalg::{
    cholesky_in_place, cholesky_solve_in_place, cholesky_substitute,
};

/// Solves `A x = b` in place for a symmetric positive-definite `A` by a
/// square-root-free factorisation `A = L D Lᵀ` (Golub & Van Loan, §4.1):
/// `a` is overwritten by `L` (strict lower triangle) and `D` (diagonal),
/// `b` by `x`. Returns `false` when a pivot is not positive.
///
/// Systems of up to six unknowns run a copy of the loops compiled for their
/// size (unrolled, without bounds checks); the arithmetic, and so every
/// digit of the result, is that of the general loops.
pub(crate) fn ldlt_solve_in_place(a: &mut DMatrix<f64>, b: &mut DVector<f64>) -> bool {
    let n = a.nrows();
    if a.ncols() != n || b.len() != n {
        return false;
    }
    let (l, x) = (a.as_mut_slice(), b.as_mut_slice());
    match n {
        1 => ldlt_fixed::<1>(l, x),
        2 => ldlt_fixed::<2>(l, x),
        3 => ldlt_fixed::<3>(l, x),
        4 => ldlt_fixed::<4>(l, x),
        5 => ldlt_fixed::<5>(l, x),
        6 => ldlt_fixed::<6>(l, x),
        _ => ldlt_kernel(l, x, n),
    }
}

/// [`ldlt_kernel`] for `N` unknowns known when compiled.
fn ldlt_fixed<const N: usize>(l: &mut [f64], x: &mut [f64]) -> bool {
    ldlt_kernel(&mut l[..N * N], &mut x[..N], N)
}

/// The factorisation and the substitutions of [`ldlt_solve_in_place`] on
/// the column-major `n × n` storage `l` (element `(i, j)` at `i + j n`)
/// and the right-hand side `x`.
#[inline(always)]
fn ldlt_kernel(l: &mut [f64], x: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut d = l[j + j * n];
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n] * l[k + k * n];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        l[j + j * n] = d;
        let inv = 1.0 / d;
        for i in (j + 1)..n {
            let mut s = l[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n] * l[k + k * n];
            }
            l[i + j * n] = s * inv;
        }
    }
    for i in 0..n {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i + k * n] * x[k];
        }
        x[i] = s;
    }
    for i in 0..n {
        x[i] /= l[i + i * n];
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in (i + 1)..n {
            s -= l[k + i * n] * x[k];
        }
        x[i] = s;
    }
    true
}

/// `out = alpha · a · b` for square matrices of the same size, by plain
/// loops over the column-major storage (no packing buffers, so no
/// allocation; fine for the 10–20 states of an EKF).
pub(crate) fn matmul_into(out: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    let n = a.nrows();
    let (o, a, b) = (out.as_mut_slice(), a.as_slice(), b.as_slice());
    o.fill(0.0);
    for j in 0..n {
        for k in 0..n {
            let bkj = alpha * b[k + j * n];
            if bkj == 0.0 {
                continue;
            }
            let col = &a[k * n..(k + 1) * n];
            let dst = &mut o[j * n..(j + 1) * n];
            for (d, x) in dst.iter_mut().zip(col) {
                *d += x * bkj;
            }
        }
    }
}

/// `out = a · bᵀ` for square matrices of the same size (see [`matmul_into`]).
pub(crate) fn matmul_nt_into(out: &mut DMatrix<f64>, a: &DMatrix<f64>, b: &DMatrix<f64>) {
    let n = a.nrows();
    let (o, a, b) = (out.as_mut_slice(), a.as_slice(), b.as_slice());
    o.fill(0.0);
    for j in 0..n {
        for k in 0..n {
            // (bᵀ)_kj = b_jk
            let bjk = b[j + k * n];
            if bjk == 0.0 {
                continue;
            }
            let col = &a[k * n..(k + 1) * n];
            let dst = &mut o[j * n..(j + 1) * n];
            for (d, x) in dst.iter_mut().zip(col) {
                *d += x * bjk;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_match_nalgebra() {
        let a = DMatrix::from_fn(4, 4, |i, j| (i * 4 + j) as f64 * 0.3 - 1.0);
        let b = DMatrix::from_fn(4, 4, |i, j| (i + 2 * j) as f64 * 0.1 + 0.5);
        let mut out = DMatrix::zeros(4, 4);
        matmul_into(&mut out, 2.0, &a, &b);
        assert!((&out - (&a * &b) * 2.0).norm() < 1e-12);
        matmul_nt_into(&mut out, &a, &b);
        assert!((&out - &a * b.transpose()).norm() < 1e-12);
    }

    #[test]
    fn fixed_size_solves_equal_the_general_loops_bit_for_bit() {
        for n in 1..=7 {
            // A = B Bᵀ + n 1 with an irregular B, and an irregular b
            let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.37 - 0.61);
            let a = &b * b.transpose() + DMatrix::identity(n, n) * n as f64;
            let rhs = DVector::from_fn(n, |i, _| (i as f64 * 1.3).sin() + 0.2);
            let (mut a1, mut x1) = (a.clone(), rhs.clone());
            assert!(ldlt_solve_in_place(&mut a1, &mut x1));
            let (mut a2, mut x2) = (a.clone(), rhs.clone());
            assert!(ldlt_kernel(a2.as_mut_slice(), x2.as_mut_slice(), n));
            assert_eq!(a1, a2, "n = {n}");
            assert_eq!(x1, x2, "n = {n}");
            assert!((&a * &x1 - &rhs).norm() < 1e-12, "n = {n}");
        }
    }

    #[test]
    fn solves_spd_systems() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let x = DVector::from_vec(vec![0.3, -1.0, 2.0]);
        let mut b = &m * &x;
        let mut a = m.clone();
        assert!(cholesky_solve_in_place(&mut a, &mut b));
        assert!((b - &x).norm() < 1e-14);
        let mut b = &m * &x;
        let mut a = m.clone();
        assert!(ldlt_solve_in_place(&mut a, &mut b));
        assert!((b - &x).norm() < 1e-14);
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky_in_place(&mut bad.clone()));
        assert!(!ldlt_solve_in_place(&mut bad, &mut DVector::zeros(2)));
    }
}
