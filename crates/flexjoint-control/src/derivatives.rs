//! Time derivatives of the link torque along a motion, by directional
//! finite differences of the model functions, and of the friction law
//! analytically.

use flexjoint_core::Stribeck;
use flexjoint_model::{rnea, Data, Model, ModelError};
use nalgebra::DVector;

/// Default step of [`TorqueCurve`], s.
pub const DEFAULT_FD_STEP: f64 = 1e-4;

/// Derivatives of the rigid-body link torque
///
/// ```text
/// τ(t) = M(q) q̈ + C(q, q̇) q̇ + G(q)
/// ```
///
/// along a motion known through its derivatives `q, q̇, q̈, q⁽³⁾, q⁽⁴⁾` at
/// one instant, without differentiating the model analytically.
///
/// The motion is replaced by its Taylor polynomial
/// `q(s) = q + s q̇ + s²/2 q̈ + s³/6 q⁽³⁾ + s⁴/24 q⁽⁴⁾` (with `q̇(s)`, `q̈(s)`
/// its derivatives), which has the same first four derivatives at `s = 0`,
/// and `τ(s) = rnea(q(s), q̇(s), q̈(s))` is differenced centrally with the
/// step `h` (a time, s):
///
/// ```text
/// τ̇ ≈ (τ(h) − τ(−h)) / 2h,     τ̈ ≈ (τ(h) − 2 τ(0) + τ(−h)) / h²
/// ```
///
/// `τ̇` needs `q … q⁽³⁾` and `τ̈` needs `q … q⁽⁴⁾`; a derivative passed as
/// zero simply drops its terms (the exact controller uses this to separate
/// `M q⁽³⁾` and `M q⁽⁴⁾` from the rest). Errors: truncation `h² τ⁽³⁾/6` and
/// `h² τ⁽⁴⁾/12`, rounding about `ε |τ| / h` and `4 ε |τ| / h²`
/// (ε = 2.2e−16). For a motion of angular frequency ω the relative
/// truncation error is about `(ω h)²/6`; with the default `h = 1e−4 s` it
/// is below 2e−6 for ω ≤ 100 rad/s, and rounding stays below 1e−6 N·m/s²
/// per N·m of torque. Three RNEA calls (two for `τ̇` alone), no allocation.
#[derive(Debug, Clone)]
pub struct TorqueCurve {
    h: f64,
    qs: DVector<f64>,
    vs: DVector<f64>,
    acc: DVector<f64>,
    value: DVector<f64>,
    first: DVector<f64>,
    second: DVector<f64>,
    plus: DVector<f64>,
}

impl TorqueCurve {
    /// A curve evaluator for `dof` joints with the step `h` (s).
    #[must_use]
    pub fn new(dof: usize, h: f64) -> Self {
        Self {
            h,
            qs: DVector::zeros(dof),
            vs: DVector::zeros(dof),
            acc: DVector::zeros(dof),
            value: DVector::zeros(dof),
            first: DVector::zeros(dof),
            second: DVector::zeros(dof),
            plus: DVector::zeros(dof),
        }
    }

    /// The difference step, s.
    #[must_use]
    pub fn step(&self) -> f64 {
        self.h
    }

    /// `τ(0)` of the last [`TorqueCurve::evaluate`] (not set by
    /// [`TorqueCurve::first_derivative`]).
    #[must_use]
    pub fn value(&self) -> &DVector<f64> {
        &self.value
    }

    /// `τ̇(0)` of the last evaluation.
    #[must_use]
    pub fn first(&self) -> &DVector<f64> {
        &self.first
    }

    /// `τ̈(0)` of the last [`TorqueCurve::evaluate`].
    #[must_use]
    pub fn second(&self) -> &DVector<f64> {
        &self.second
    }

    #[allow(clippy::too_many_arguments)]
    fn at(
        &mut self,
        model: &Model,
        data: &mut Data,
        s: f64,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        qdd: &DVector<f64>,
        q3: &DVector<f64>,
        q4: &DVector<f64>,
    ) -> Result<(), ModelError> {
        let (s2, s3, s4) = (s * s / 2.0, s * s * s / 6.0, s * s * s * s / 24.0);
        for i in 0..q.len() {
            self.qs[i] = q[i] + s * qd[i] + s2 * qdd[i] + s3 * q3[i] + s4 * q4[i];
            self.vs[i] = qd[i] + s * qdd[i] + s2 * q3[i] + s3 * q4[i];
            self.acc[i] = qdd[i] + s * q3[i] + s2 * q4[i];
        }
        rnea(model, data, &self.qs, &self.vs, &self.acc)?;
        Ok(())
    }

    /// `τ̇(0)` only (two RNEA calls), into [`TorqueCurve::first`].
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
    #[allow(clippy::too_many_arguments)]
    pub fn first_derivative(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        qdd: &DVector<f64>,
        q3: &DVector<f64>,
        q4: &DVector<f64>,
    ) -> Result<(), ModelError> {
        let h = self.h;
        self.at(model, data, h, q, qd, qdd, q3, q4)?;
        self.plus.copy_from(data.tau());
        self.at(model, data, -h, q, qd, qdd, q3, q4)?;
        let minus = data.tau();
        for i in 0..q.len() {
            self.first[i] = (self.plus[i] - minus[i]) / (2.0 * h);
        }
        Ok(())
    }

    /// `τ(0)`, `τ̇(0)` and `τ̈(0)` (three RNEA calls).
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
    #[allow(clippy::too_many_arguments)]
    pub fn evaluate(
        &mut self,
        model: &Model,
        data: &mut Data,
        q: &DVector<f64>,
        qd: &DVector<f64>,
        qdd: &DVector<f64>,
        q3: &DVector<f64>,
        q4: &DVector<f64>,
    ) -> Result<(), ModelError> {
        let h = self.h;
        rnea(model, data, q, qd, qdd)?;
        self.value.copy_from(data.tau());
        self.at(model, data, h, q, qd, qdd, q3, q4)?;
        self.plus.copy_from(data.tau());
        self.at(model, data, -h, q, qd, qdd, q3, q4)?;
        let minus = data.tau();
        for i in 0..q.len() {
            self.first[i] = (self.plus[i] - minus[i]) / (2.0 * h);
            self.second[i] = (self.plus[i] - 2.0 * self.value[i] + minus[i]) / (h * h);
        }
        Ok(())
    }
}

/// Second derivative `F''(v)` of the friction law of paper eq. (2) with the
/// regularised sign: with `L(v) = f1 + f2 e^(−f4|v|)` and `s(v) = tanh(v/v_s)`,
/// `F = L s + f3 v` and `F'' = L'' s + 2 L' s' + L s''`, where
/// `L' = −f4 f2 e^(−f4|v|) sgn v`, `L'' = f4² f2 e^(−f4|v|)`,
/// `s' = (1 − s²)/v_s`, `s'' = −2 s (1 − s²)/v_s²`. `F''` jumps at `v = 0`
/// (the `|v|` kink of the Stribeck term) and is taken as 0 there. With the
/// exact sign (`v_s = 0`) the sign is treated as locally constant.
#[must_use]
pub fn friction_second_derivative(f: &Stribeck, v: f64) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    let e = (-f.stribeck * v.abs()).exp();
    let level = f.coulomb + f.stiction * e;
    let d_level = -f.stribeck * f.stiction * e * v.signum();
    let dd_level = f.stribeck * f.stribeck * f.stiction * e;
    let s = f.smooth_sign(v);
    let (ds, dds) = if f.smoothing_velocity > 0.0 {
        let vs = f.smoothing_velocity;
        ((1.0 - s * s) / vs, -2.0 * s * (1.0 - s * s) / (vs * vs))
    } else {
        (0.0, 0.0)
    };
    dd_level * s + 2.0 * d_level * ds + level * dds
}

/// Friction along a motion with velocity `v`, acceleration `a` and jerk `j`:
/// `(F(v), dF/dt = F'(v) a, d²F/dt² = F''(v) a² + F'(v) j)`.
#[must_use]
pub fn friction_along(f: &Stribeck, v: f64, a: f64, j: f64) -> (f64, f64, f64) {
    if f.is_zero() {
        return (0.0, 0.0, 0.0);
    }
    let d1 = f.derivative(v);
    (
        f.force(v),
        d1 * a,
        friction_second_derivative(f, v) * a * a + d1 * j,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_second_derivative_matches_differences() {
        let f = Stribeck::new(13.04, 1.05, 12.79, 24.6, 1e-2).unwrap();
        for &v in &[-0.4, -0.02, -3e-3, 2e-3, 0.011, 0.3, 1.2] {
            let h = 1e-6;
            let fd = (f.derivative(v + h) - f.derivative(v - h)) / (2.0 * h);
            let d = friction_second_derivative(&f, v);
            assert!(
                (fd - d).abs() < 1e-4 * d.abs().max(1.0),
                "v={v}: {fd} vs {d}"
            );
        }
        let (f0, f1, f2) = friction_along(&f, 0.2, 1.5, -0.7);
        assert!((f0 - f.force(0.2)).abs() < 1e-15);
        assert!((f1 - f.derivative(0.2) * 1.5).abs() < 1e-12);
        let expect = friction_second_derivative(&f, 0.2) * 2.25 - 0.7 * f.derivative(0.2);
        assert!((f2 - expect).abs() < 1e-9);
        assert_eq!(
            friction_along(&Stribeck::none(), 1.0, 1.0, 1.0),
            (0.0, 0.0, 0.0)
        );
    }
}
