//! The largest stable step of a one-step method along an eigenvalue's ray.

use nalgebra::Complex;

/// The stability function `R(z)` of a one-step method: one step of
/// `ẏ = λ y` with step `h` maps `y` to `R(λ h) y`.
pub type StabilityFunction = fn(Complex<f64>) -> Complex<f64>;

/// Largest `h` with `|R(λ h')| ≤ 1 + 10⁻¹²` for all `0 < h' ≤ h`, along the
/// ray of `λ` (a real part within `tol` of zero is taken as zero): a scan
/// of `|λ h|` in steps of 10⁻³ up to 8, then 60 bisections. `None` for an
/// eigenvalue with `Re λ > tol` (a physical instability, which no step
/// makes stable) or when the region extends beyond `|λ h| = 8` along the
/// ray; `∞` for `λ = 0`.
#[must_use]
pub fn stable_step(lambda: Complex<f64>, tol: f64, r: StabilityFunction) -> Option<f64> {
    if lambda.re > tol {
        return None;
    }
    let lam = Complex::new(lambda.re.min(0.0), lambda.im);
    let mag = lam.norm();
    if mag == 0.0 {
        return Some(f64::INFINITY);
    }
    let dir = lam / mag;
    let bad = |rho: f64| r(dir * rho).norm() > 1.0 + 1e-12;
    let mut lo = 0.0;
    let mut hi = None;
    let mut rho = 0.0;
    while rho < 8.0 {
        rho += 1e-3;
        if bad(rho) {
            hi = Some(rho);
            break;
        }
        lo = rho;
    }
    let mut hi = hi?;
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if bad(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(lo / mag)
}

/// The smallest [`stable_step`] over `eigs` and the eigenvalue that sets
/// it (`(∞, None)` when no eigenvalue limits the step).
#[must_use]
pub fn limiting_step(
    eigs: &[Complex<f64>],
    tol: f64,
    r: StabilityFunction,
) -> (f64, Option<Complex<f64>>) {
    let mut best = (f64::INFINITY, None);
    for z in eigs {
        if let Some(h) = stable_step(*z, tol, r) {
            if h < best.0 {
                best = (h, Some(*z));
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn euler(z: Complex<f64>) -> Complex<f64> {
        Complex::new(1.0, 0.0) + z
    }

    #[test]
    fn explicit_euler_limit_is_two_over_lambda() {
        // |1 + hλ| ≤ 1 on the real axis: h ≤ 2/|λ|
        let h = stable_step(Complex::new(-10.0, 0.0), 0.0, euler).unwrap();
        assert!((h - 0.2).abs() < 1e-6, "{h}");
        // on the imaginary axis explicit Euler is never stable
        let h = stable_step(Complex::new(0.0, 1.0), 0.0, euler).unwrap();
        assert!(h < 2e-3, "{h}");
        assert!(stable_step(Complex::new(1.0, 0.0), 0.0, euler).is_none());
        assert_eq!(
            stable_step(Complex::new(0.0, 0.0), 0.0, euler),
            Some(f64::INFINITY)
        );
        let eigs = [Complex::new(-1.0, 0.0), Complex::new(-100.0, 0.0)];
        let (h, z) = limiting_step(&eigs, 0.0, euler);
        assert!((h - 0.02).abs() < 1e-7 && z == Some(eigs[1]), "{h}");
    }
}
