//! A reproducible random source for sensor noise.

use flexjoint_model::SplitMix64;

/// Seeded generator of uniform and Gaussian numbers. The algorithm
/// (SplitMix64 and the Box–Muller transform) is fixed in this crate, so a
/// seed gives the same noise on every machine and every version of the
/// dependencies.
#[derive(Debug, Clone)]
pub struct NoiseRng {
    inner: SplitMix64,
    spare: Option<f64>,
}

impl NoiseRng {
    /// A generator from a seed.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        Self {
            inner: SplitMix64(seed),
            spare: None,
        }
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        self.inner.uniform(0.0, 1.0)
    }

    /// Standard normal sample (Box–Muller, both values used).
    pub fn normal(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - self.uniform(); // (0, 1]
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (2.0 * std::f64::consts::PI * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normal_has_unit_moments_and_is_reproducible() {
        let mut a = NoiseRng::new(7);
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = a.normal();
            s1 += z;
            s2 += z * z;
        }
        #[allow(clippy::cast_precision_loss)]
        let (m, v) = (s1 / n as f64, s2 / n as f64);
        // standard errors: 1/sqrt(n) ≈ 2.2e-3 for the mean, sqrt(2/n) ≈ 3.2e-3 for the variance
        assert!(m.abs() < 0.011, "mean {m}");
        assert!((v - 1.0).abs() < 0.016, "variance {v}");
        let mut b = NoiseRng::new(7);
        let mut c = NoiseRng::new(7);
        for _ in 0..10 {
            assert_eq!(b.normal().to_bits(), c.normal().to_bits());
        }
    }
}
