//! Central-difference linearisation of `ẋ = f(x, u)`.

use nalgebra::{DMatrix, DVector};

/// Default relative finite-difference step, about `ε^{1/3}` (ε the machine
/// epsilon) for central differences, which balances the `O(h²)`
/// truncation error against the `O(ε/h)` rounding error.
pub const FD_REL: f64 = 1e-5;

/// Steps `h_k = rel · max(|x0_k|, floor(k))` for [`jacobian`]: relative to
/// the value, with an absolute floor for components near zero.
#[must_use]
pub fn central_steps(x0: &DVector<f64>, rel: f64, floor: impl Fn(usize) -> f64) -> Vec<f64> {
    (0..x0.len())
        .map(|k| rel * x0[k].abs().max(floor(k)))
        .collect()
}

/// Central-difference Jacobian `J_{:,k} = (g(x0 + h_k e_k) − g(x0 − h_k e_k)) / (2 h_k)`
/// of a vector function `g` with `rows` outputs at `x0`, one step `h_k` per
/// component of `x0`; `g` is evaluated at `x0 + h_k e_k`, then at
/// `x0 − h_k e_k`, component by component. The first error of `g` is
/// returned.
///
/// # Errors
/// The first error returned by `g`.
pub fn jacobian<E>(
    x0: &DVector<f64>,
    steps: &[f64],
    rows: usize,
    mut g: impl FnMut(&DVector<f64>) -> Result<DVector<f64>, E>,
) -> Result<DMatrix<f64>, E> {
    let mut jac = DMatrix::zeros(rows, x0.len());
    let mut x = x0.clone();
    for (k, &h) in steps.iter().enumerate() {
        x[k] = x0[k] + h;
        let fp = g(&x)?;
        x[k] = x0[k] - h;
        let fm = g(&x)?;
        x[k] = x0[k];
        jac.set_column(k, &((fp - fm) / (2.0 * h)));
    }
    Ok(jac)
}

/// A system `ẋ = f(x, u)` that can be linearised. Every closure
/// `FnMut(&x, &u) -> Result<ẋ, E>` is one.
pub trait Dynamics<E> {
    /// `ẋ = f(x, u)`, a vector of the dimension of `x`.
    ///
    /// # Errors
    /// Whatever keeps the system from being evaluated at `(x, u)`.
    fn derivative(&mut self, x: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, E>;
}

impl<E, F> Dynamics<E> for F
where
    F: FnMut(&DVector<f64>, &DVector<f64>) -> Result<DVector<f64>, E>,
{
    fn derivative(&mut self, x: &DVector<f64>, u: &DVector<f64>) -> Result<DVector<f64>, E> {
        self(x, u)
    }
}

/// `A = ∂f/∂x (x0, u0)` and `B = ∂f/∂u (x0, u0)` by central differences
/// ([`jacobian`]) with steps `x_steps` and `u_steps` (see
/// [`central_steps`]); `A` first, then `B`.
///
/// # Errors
/// The first error of the system.
pub fn linearise<E>(
    mut dynamics: impl Dynamics<E>,
    x0: &DVector<f64>,
    u0: &DVector<f64>,
    x_steps: &[f64],
    u_steps: &[f64],
) -> Result<(DMatrix<f64>, DMatrix<f64>), E> {
    let rows = x0.len();
    let a = jacobian(x0, x_steps, rows, |x| dynamics.derivative(x, u0))?;
    let b = jacobian(u0, u_steps, rows, |u| dynamics.derivative(x0, u))?;
    Ok((a, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_linear_system_returns_its_matrices() {
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -4.0, -0.5, 2.0, 1.0, 0.0, -3.0]);
        let b = DMatrix::from_row_slice(3, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 2.0]);
        let f = |x: &DVector<f64>, u: &DVector<f64>| -> Result<DVector<f64>, ()> {
            Ok(&a * x + &b * u)
        };
        let x0 = DVector::from_row_slice(&[0.3, -2.0, 10.0]);
        let u0 = DVector::from_row_slice(&[1.0, 0.0]);
        let xs = central_steps(&x0, FD_REL, |_| 0.1);
        let us = central_steps(&u0, 1e-4, |_| 1e-3);
        assert_eq!(xs[2], FD_REL * 10.0);
        assert_eq!(us[1], 1e-4 * 1e-3);
        let (ga, gb) = linearise(f, &x0, &u0, &xs, &us).unwrap();
        // rounding of f over the step: ε |f| / h
        assert!((ga - &a).amax() < 1e-6, "A");
        assert!((gb - &b).amax() < 1e-6, "B");
    }

    #[test]
    fn a_quadratic_is_differentiated_exactly_and_errors_pass_through() {
        // central differences are exact for quadratics
        let g = |x: &DVector<f64>| -> Result<DVector<f64>, String> {
            Ok(DVector::from_row_slice(&[x[0] * x[0], x[0] * x[1]]))
        };
        let x0 = DVector::from_row_slice(&[2.0, 3.0]);
        let j = jacobian(&x0, &[0.5, 0.25], 2, g).unwrap();
        assert_eq!(j, DMatrix::from_row_slice(2, 2, &[4.0, 0.0, 3.0, 2.0]));
        let bad = |_: &DVector<f64>| -> Result<DVector<f64>, String> { Err("no".to_owned()) };
        assert_eq!(jacobian(&x0, &[0.1, 0.1], 2, bad), Err("no".to_owned()));
    }
}
