//! Fixed-step and adaptive Runge–Kutta integrators.

use nalgebra::{Complex, DVector};
use serde::{Deserialize, Serialize};

use crate::SimError;

/// A first-order ODE `ẋ = f(t, x)`.
pub trait OdeSystem {
    /// Writes `f(t, x)` into `dx`.
    ///
    /// # Errors
    /// Whatever the system reports (e.g. a singular mass matrix).
    fn derivative(
        &mut self,
        t: f64,
        x: &DVector<f64>,
        dx: &mut DVector<f64>,
    ) -> Result<(), SimError>;
}

/// Which integrator advances the plant between control samples, and how.
///
/// - `rk4`: classical fourth-order Runge–Kutta with a fixed step no larger
///   than `step` (the control period is split into equal sub-steps). Order 4:
///   halving the step divides the error by 16. Cheapest for smooth,
///   non-stiff plants; the recommended setting for the shipped scenarios.
/// - `dormand_prince`: the embedded 5(4) pair of Dormand & Prince (1980) with
///   local extrapolation and error control on `atol + rtol·|x|` (Hairer,
///   Nørsett & Wanner, *Solving ODEs I*, §II.4–5). Use it as the converged
///   reference, for plants whose time scales are unknown, and to detect
///   stiffness: when the step falls below `min_step` the run stops with
///   advice instead of crawling.
///
/// Explicit methods are only stable for `|λ h|` inside their stability
/// region (about 2.8 on the negative real axis for both). Soft joints driven
/// by high motor-side gains, or a tight friction regularisation
/// (small `smoothing_velocity`), put eigenvalues far out; `flexjoint check`
/// estimates them and reports the largest stable step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum IntegratorConfig {
    /// Fixed-step RK4.
    Rk4 {
        /// Largest sub-step, s.
        step: f64,
    },
    /// Adaptive Dormand–Prince 5(4).
    DormandPrince {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance.
        atol: f64,
        /// Smallest step before the run is declared stiff, s.
        #[serde(default = "default_min_step")]
        min_step: f64,
        /// Largest step, s (defaults to the control period).
        #[serde(default)]
        max_step: Option<f64>,
    },
}

fn default_min_step() -> f64 {
    1e-9
}

impl Default for IntegratorConfig {
    fn default() -> Self {
        IntegratorConfig::Rk4 { step: 1e-3 }
    }
}

impl IntegratorConfig {
    /// Checks the settings.
    ///
    /// # Errors
    /// [`SimError::Config`] naming the bad value.
    pub fn validate(&self) -> Result<(), SimError> {
        let pos = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(SimError::Config(format!(
                    "integrator.{name} = {v}: must be a finite positive number"
                )))
            }
        };
        match *self {
            IntegratorConfig::Rk4 { step } => pos("step", step),
            IntegratorConfig::DormandPrince {
                rtol,
                atol,
                min_step,
                max_step,
            } => {
                pos("rtol", rtol)?;
                pos("atol", atol)?;
                pos("min_step", min_step)?;
                if let Some(m) = max_step {
                    pos("max_step", m)?;
                    if min_step > m {
                        return Err(SimError::Config(format!(
                            "integrator.min_step = {min_step}: must not exceed \
                             integrator.max_step = {m}"
                        )));
                    }
                }
                Ok(())
            }
        }
    }

    /// Checks the settings against the control period `period` (s): as
    /// [`IntegratorConfig::validate`], and the fixed RK4 `step` must not be
    /// longer than the period (it would be cut to the period silently).
    ///
    /// # Errors
    /// [`SimError::Config`] naming the bad value.
    pub fn validate_for_period(&self, period: f64) -> Result<(), SimError> {
        self.validate()?;
        if let IntegratorConfig::Rk4 { step } = *self {
            // a step equal to the period up to rounding is fine
            if step > period * (1.0 + 1e-9) {
                return Err(SimError::Config(format!(
                    "integrator.step = {step}: longer than the control period \
                     {period} s (1 / control_rate_hz)"
                )));
            }
        }
        Ok(())
    }
}

impl IntegratorConfig {
    /// The stability function `R(z)` of this kind's step (one step of
    /// `ẏ = λ y` with step `h` maps `y` to `R(λ h) y`; the step is stable
    /// for `|R(λ h)| ≤ 1`): [`rk4_stability`] or
    /// [`dormand_prince_stability`].
    #[must_use]
    pub fn stability_function(&self) -> fn(Complex<f64>) -> Complex<f64> {
        match self {
            IntegratorConfig::Rk4 { .. } => rk4_stability,
            IntegratorConfig::DormandPrince { .. } => dormand_prince_stability,
        }
    }

    /// The sub-step the fixed-step RK4 takes over a period `dt`: `dt`
    /// split into the fewest equal steps no longer than `step`,
    /// `h = dt / ⌈dt/step⌉` (as [`Integrator::advance`] does). `None` for
    /// the adaptive kind.
    #[must_use]
    pub fn fixed_substep(&self, dt: f64) -> Option<f64> {
        match *self {
            IntegratorConfig::Rk4 { step } => {
                let k = ((dt / step) * (1.0 - 1e-12)).ceil().max(1.0);
                Some(dt / k)
            }
            IntegratorConfig::DormandPrince { .. } => None,
        }
    }
}

/// Stability function of the classical RK4 step (the tableau of
/// `rk4_step`): `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`, the degree-4 Taylor
/// polynomial of `e^z` (Hairer & Wanner, *Solving ODEs II*, §IV.2). Real
/// stability interval `[−2.785, 0]`, imaginary `|Im z| ≤ 2√2`.
#[must_use]
pub fn rk4_stability(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))
}

/// Stability function of the 5th-order solution of Dormand–Prince 5(4)
/// (7 stages, the tableau `A` above, weights its last row):
/// `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 + z⁵/120 + z⁶/600` (Hairer, Nørsett
/// & Wanner, *Solving ODEs I*, §II.5). Real stability interval about
/// `[−3.307, 0]`.
#[must_use]
pub fn dormand_prince_stability(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    one + z * (one + z * (0.5 + z * (1.0 / 6.0 + z * (1.0 / 24.0 + z * (1.0 / 120.0 + z / 600.0)))))
}

/// Counters of an integrator's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct IntegratorStats {
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps (adaptive only).
    pub rejected: u64,
    /// Evaluations of the right-hand side.
    pub evaluations: u64,
    /// Smallest accepted step, s.
    pub min_step: f64,
}

/// An integrator with preallocated stages; `advance` does not allocate.
#[derive(Debug, Clone)]
pub struct Integrator {
    config: IntegratorConfig,
    k: [DVector<f64>; 7],
    xt: DVector<f64>,
    xnew: DVector<f64>,
    h: f64,
    stats: IntegratorStats,
}

// Dormand–Prince 5(4) tableau (Hairer, Nørsett & Wanner, Table II.5.2).
const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
/// Difference between the 5th- and 4th-order weights.
const E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339_200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

impl Integrator {
    /// An integrator for systems of dimension `dim`.
    ///
    /// # Errors
    /// [`SimError::Config`] for invalid settings.
    pub fn new(config: IntegratorConfig, dim: usize) -> Result<Self, SimError> {
        config.validate()?;
        let z = DVector::zeros(dim);
        Ok(Self {
            config,
            k: std::array::from_fn(|_| z.clone()),
            xt: z.clone(),
            xnew: z,
            h: 0.0,
            stats: IntegratorStats {
                min_step: f64::INFINITY,
                ..IntegratorStats::default()
            },
        })
    }

    /// The settings.
    #[must_use]
    pub fn config(&self) -> &IntegratorConfig {
        &self.config
    }

    /// Work done so far.
    #[must_use]
    pub fn stats(&self) -> &IntegratorStats {
        &self.stats
    }

    /// Forgets the adaptive step size and the counters.
    pub fn reset(&mut self) {
        self.h = 0.0;
        self.stats = IntegratorStats {
            min_step: f64::INFINITY,
            ..IntegratorStats::default()
        };
    }

    /// Advances `x` from `t` to `t + dt`.
    ///
    /// # Errors
    /// Errors of the system, and [`SimError::Stiff`] when the adaptive step
    /// falls below `min_step`.
    pub fn advance(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &mut DVector<f64>,
        dt: f64,
    ) -> Result<(), SimError> {
        match self.config {
            IntegratorConfig::Rk4 { step } => {
                #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                let n = ((dt / step) * (1.0 - 1e-12)).ceil().max(1.0) as usize;
                #[allow(clippy::cast_precision_loss)]
                let h = dt / n as f64;
                for i in 0..n {
                    #[allow(clippy::cast_precision_loss)]
                    self.rk4_step(sys, t + i as f64 * h, x, h)?;
                }
                Ok(())
            }
            IntegratorConfig::DormandPrince {
                rtol,
                atol,
                min_step,
                max_step,
            } => self.dopri(sys, t, x, dt, rtol, atol, min_step, max_step.unwrap_or(dt)),
        }
    }

    fn rk4_step(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        x: &mut DVector<f64>,
        h: f64,
    ) -> Result<(), SimError> {
        let [k1, k2, k3, k4, ..] = &mut self.k;
        sys.derivative(t, x, k1)?;
        self.xt.copy_from(x);
        self.xt.axpy(0.5 * h, k1, 1.0);
        sys.derivative(t + 0.5 * h, &self.xt, k2)?;
        self.xt.copy_from(x);
        self.xt.axpy(0.5 * h, k2, 1.0);
        sys.derivative(t + 0.5 * h, &self.xt, k3)?;
        self.xt.copy_from(x);
        self.xt.axpy(h, k3, 1.0);
        sys.derivative(t + h, &self.xt, k4)?;
        x.axpy(h / 6.0, k1, 1.0);
        x.axpy(h / 3.0, k2, 1.0);
        x.axpy(h / 3.0, k3, 1.0);
        x.axpy(h / 6.0, k4, 1.0);
        self.stats.steps += 1;
        self.stats.evaluations += 4;
        self.stats.min_step = self.stats.min_step.min(h);
        Ok(())
    }

    #[allow(clippy::too_many_arguments)]
    fn dopri(
        &mut self,
        sys: &mut dyn OdeSystem,
        t0: f64,
        x: &mut DVector<f64>,
        dt: f64,
        rtol: f64,
        atol: f64,
        min_step: f64,
        max_step: f64,
    ) -> Result<(), SimError> {
        let t_end = t0 + dt;
        let mut t = t0;
        let max_step = max_step.min(dt);
        let mut h = if self.h > 0.0 {
            self.h.min(max_step)
        } else {
            max_step
        };
        // The input changed at t0 (zero-order hold), so the first stage is
        // evaluated afresh; within the interval k7 is reused (FSAL).
        sys.derivative(t, x, &mut self.k[0])?;
        self.stats.evaluations += 1;
        loop {
            let remaining = t_end - t;
            if remaining <= 1e-14 * dt.max(1.0) {
                break;
            }
            let last = h >= remaining * (1.0 - 1e-12);
            if last {
                h = remaining;
            }
            for s in 1..7 {
                self.xt.copy_from(x);
                for (j, a) in A[s].iter().enumerate().take(s) {
                    if *a != 0.0 {
                        self.xt.axpy(h * a, &self.k[j], 1.0);
                    }
                }
                sys.derivative(t + C[s] * h, &self.xt, &mut self.k[s])?;
            }
            self.stats.evaluations += 6;
            // xt holds the 5th-order solution (stage 7 is evaluated at it)
            self.xnew.copy_from(&self.xt);
            let mut err2 = 0.0;
            for i in 0..x.len() {
                let mut e = 0.0;
                for (j, ej) in E.iter().enumerate() {
                    e += ej * self.k[j][i];
                }
                e *= h;
                let sc = atol + rtol * x[i].abs().max(self.xnew[i].abs());
                err2 += (e / sc) * (e / sc);
            }
            #[allow(clippy::cast_precision_loss)]
            let err = (err2 / x.len().max(1) as f64).sqrt();
            if !err.is_finite() {
                h *= 0.2;
                self.stats.rejected += 1;
            } else if err <= 1.0 {
                x.copy_from(&self.xnew);
                t = if last { t_end } else { t + h };
                self.stats.steps += 1;
                self.stats.min_step = self.stats.min_step.min(h);
                let (first, rest) = self.k.split_at_mut(1);
                first[0].copy_from(&rest[5]);
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
                };
                if !last {
                    h = (h * fac).min(max_step);
                } else {
                    self.h = (h * fac).min(max_step);
                }
                continue;
            } else {
                h *= (0.9 * err.powf(-0.2)).clamp(0.1, 0.9);
                self.stats.rejected += 1;
            }
            if h < min_step {
                return Err(SimError::Stiff {
                    time: t,
                    step: h,
                    min_step,
                    advice: "increase the joints' friction smoothing_velocity, lower the motor-side gains, \
                             or raise the control rate and use rk4 with a step inside its stability limit \
                             (flexjoint check reports it)"
                        .to_owned(),
                });
            }
        }
        if self.h == 0.0 {
            self.h = h;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `R(z) = 1 + z bᵀ (I − z A)⁻¹ 𝟙` of an explicit Runge–Kutta tableau
    /// (strictly lower-triangular `A`, so forward substitution).
    fn tableau_stability(a: &[&[f64]], b: &[f64], z: Complex<f64>) -> Complex<f64> {
        let s = b.len();
        let mut y = vec![Complex::new(0.0, 0.0); s];
        for i in 0..s {
            let mut v = Complex::new(1.0, 0.0);
            for (j, yj) in y.iter().enumerate().take(i) {
                v += z * a[i].get(j).copied().unwrap_or(0.0) * yj;
            }
            y[i] = v;
        }
        let by: Complex<f64> = b.iter().zip(&y).map(|(bi, yi)| yi * *bi).sum();
        Complex::new(1.0, 0.0) + z * by
    }

    #[test]
    fn stability_functions_match_their_tableaux() {
        let rk4_a: [&[f64]; 4] = [&[], &[0.5], &[0.0, 0.5], &[0.0, 0.0, 1.0]];
        let rk4_b = [1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0];
        let dp_a: Vec<&[f64]> = A[..6].iter().map(|r| &r[..]).collect();
        let dp_b = &A[6][..6];
        for z in [
            Complex::new(-1.0, 0.0),
            Complex::new(-2.5, 1.5),
            Complex::new(0.3, -2.0),
            Complex::new(0.0, 2.8),
        ] {
            let d = rk4_stability(z) - tableau_stability(&rk4_a, &rk4_b, z);
            assert!(d.norm() < 1e-12, "rk4 at {z}: {d}");
            let d = dormand_prince_stability(z) - tableau_stability(&dp_a, dp_b, z);
            assert!(d.norm() < 1e-12, "dp5 at {z}: {d}");
        }
        assert_eq!(
            IntegratorConfig::default().stability_function()(Complex::new(-1.0, 0.0)),
            rk4_stability(Complex::new(-1.0, 0.0))
        );
        // the RK4 step splits a period into equal sub-steps no longer than `step`
        let c = IntegratorConfig::Rk4 { step: 4e-4 };
        assert_eq!(c.fixed_substep(1e-3), Some(1e-3 / 3.0));
        assert_eq!(
            IntegratorConfig::Rk4 { step: 1e-3 }.fixed_substep(1e-3),
            Some(1e-3)
        );
    }

    /// Harmonic oscillator ẍ = −ω² x with an exact solution.
    struct Oscillator(f64);
    impl OdeSystem for Oscillator {
        fn derivative(
            &mut self,
            _t: f64,
            x: &DVector<f64>,
            dx: &mut DVector<f64>,
        ) -> Result<(), SimError> {
            dx[0] = x[1];
            dx[1] = -self.0 * self.0 * x[0];
            Ok(())
        }
    }

    fn error_after(config: IntegratorConfig, dt: f64, t_end: f64) -> (f64, IntegratorStats) {
        let w = 2.0;
        let mut sys = Oscillator(w);
        let mut integ = Integrator::new(config, 2).unwrap();
        let mut x = DVector::from_vec(vec![1.0, 0.0]);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let n = (t_end / dt).round() as usize;
        for k in 0..n {
            #[allow(clippy::cast_precision_loss)]
            integ.advance(&mut sys, k as f64 * dt, &mut x, dt).unwrap();
        }
        // error of the whole state, in units of the amplitude
        let (c, s) = ((w * t_end).cos(), (w * t_end).sin());
        let e = ((x[0] - c).powi(2) + (x[1] / w + s).powi(2)).sqrt();
        (e, *integ.stats())
    }

    #[test]
    fn rk4_is_fourth_order() {
        let mut prev: Option<f64> = None;
        for &h in &[0.04, 0.02, 0.01, 0.005] {
            let (e, _) = error_after(IntegratorConfig::Rk4 { step: h }, 0.04, 4.0);
            if let Some(p) = prev {
                let order: f64 = (p / e).log2();
                assert!((order - 4.0).abs() < 0.15, "observed order {order}");
            }
            prev = Some(e);
        }
    }

    #[test]
    fn dormand_prince_meets_tolerance_and_is_fifth_order_in_fixed_mode() {
        // with a loose tolerance replaced by max_step control, the local
        // extrapolated solution is 5th order
        let mut prev: Option<f64> = None;
        for &h in &[0.08, 0.04, 0.02] {
            let cfg = IntegratorConfig::DormandPrince {
                rtol: 1.0,
                atol: 1.0,
                min_step: 1e-12,
                max_step: Some(h),
            };
            let (e, st) = error_after(cfg, 0.08, 4.0);
            assert_eq!(st.rejected, 0);
            if let Some(p) = prev {
                let order: f64 = (p / e).log2();
                assert!((order - 5.0).abs() < 0.3, "observed order {order}");
            }
            prev = Some(e);
        }
        for &tol in &[1e-6, 1e-9, 1e-12] {
            let cfg = IntegratorConfig::DormandPrince {
                rtol: tol,
                atol: tol,
                min_step: 1e-12,
                max_step: None,
            };
            let (e, _) = error_after(cfg, 0.05, 4.0);
            assert!(e < 100.0 * tol, "tol {tol}: error {e}");
        }
    }

    #[test]
    fn stiffness_is_reported() {
        struct Stiff;
        impl OdeSystem for Stiff {
            fn derivative(
                &mut self,
                _t: f64,
                x: &DVector<f64>,
                dx: &mut DVector<f64>,
            ) -> Result<(), SimError> {
                dx[0] = -1e12 * (x[0] - 1.0);
                Ok(())
            }
        }
        let cfg = IntegratorConfig::DormandPrince {
            rtol: 1e-8,
            atol: 1e-8,
            min_step: 1e-9,
            max_step: None,
        };
        let mut integ = Integrator::new(cfg, 1).unwrap();
        let mut x = DVector::from_vec(vec![0.0]);
        let e = integ.advance(&mut Stiff, 0.0, &mut x, 1e-3).unwrap_err();
        assert!(matches!(e, SimError::Stiff { .. }), "{e}");
        assert!(e.to_string().contains("stiff"));
    }

    #[test]
    fn rejects_bad_settings() {
        assert!(Integrator::new(IntegratorConfig::Rk4 { step: 0.0 }, 1).is_err());
        assert!(Integrator::new(
            IntegratorConfig::DormandPrince {
                rtol: -1.0,
                atol: 1e-6,
                min_step: 1e-9,
                max_step: None
            },
            1
        )
        .is_err());
    }
}
