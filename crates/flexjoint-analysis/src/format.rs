//! Numbers in messages: significant digits, vectors, complex numbers,
//! eigenvalue lists and durations, as every finding prints them.

use nalgebra::Complex;

/// `x` with four significant digits, exponent form outside `[1e-3, 1e5)`,
/// trailing zeros dropped: `1.37`, `22200`, `2.22e5`, `-1.26e-4`.
#[must_use]
pub fn g(x: f64) -> String {
    fmt_sig(x, 4)
}

/// Six significant digits (spectral radii near one).
#[must_use]
pub fn g6(x: f64) -> String {
    fmt_sig(x, 6)
}

/// `x`, or zero when `|x| < tol` (rounding noise of structurally zero values).
#[must_use]
pub fn chop(x: f64, tol: f64) -> f64 {
    if x.abs() < tol {
        0.0
    } else {
        x
    }
}

fn fmt_sig(x: f64, sig: i32) -> String {
    if x == 0.0 {
        return "0".to_owned();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        #[allow(clippy::cast_possible_truncation)]
        let mag = a.log10().floor() as i32;
        let decimals = usize::try_from((sig - 1 - mag).max(0)).unwrap_or(0);
        let s = format!("{x:.decimals$}");
        trim_zeros(&s)
    } else {
        let decimals = usize::try_from(sig - 1).unwrap_or(0);
        let s = format!("{x:.decimals$e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim_zeros(m)),
            None => s,
        }
    }
}

fn trim_zeros(s: &str) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s.to_owned()
    }
}

/// `[a, b, …]` with [`g`] for each entry.
#[must_use]
pub fn vec_str(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter().map(|x| g(*x)).collect::<Vec<_>>().join(", ")
    )
}

/// `a`, `a+bi` or `a-bi` with [`g`].
#[must_use]
pub fn z_str(z: Complex<f64>) -> String {
    if z.im == 0.0 {
        g(z.re)
    } else if z.im > 0.0 {
        format!("{}+{}i", g(z.re), g(z.im))
    } else {
        format!("{}-{}i", g(z.re), g(-z.im))
    }
}

/// Eigenvalues compactly, `[-1±2i, -3]`: an exact conjugate pair (as the
/// real Schur form gives them) once as `a±bi`, parts below `10⁻⁹ max |λ|`
/// printed as zero.
#[must_use]
pub fn eig_str(e: &[Complex<f64>]) -> String {
    let thr = 1e-9 * e.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let mut parts = Vec::new();
    for z in e {
        if z.im < 0.0 && e.iter().any(|w| w.re == z.re && w.im == -z.im) {
            continue;
        }
        let c = Complex::new(chop(z.re, thr), chop(z.im, thr));
        if z.im > 0.0 && e.iter().any(|w| w.re == z.re && w.im == -z.im) {
            parts.push(format!("{}±{}i", g(c.re), g(c.im)));
        } else {
            parts.push(z_str(c));
        }
    }
    format!("[{}]", parts.join(", "))
}

/// A duration in µs below 1 ms, in ms below 1 s, else in s; `∞` when not
/// finite.
#[must_use]
pub fn time_str(t: f64) -> String {
    if !t.is_finite() {
        "∞".to_owned()
    } else if t < 1e-3 {
        format!("{} µs", g(t * 1e6))
    } else if t < 1.0 {
        format!("{} ms", g(t * 1e3))
    } else {
        format!("{} s", g(t))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formatting() {
        assert_eq!(g(1.3700), "1.37");
        assert_eq!(g(22_200.0), "22200");
        assert_eq!(g(222_000.0), "2.22e5");
        assert_eq!(g(-0.000_126), "-1.26e-4");
        assert_eq!(g(1000.0), "1000");
        assert_eq!(g6(0.999_999_4), "0.999999");
        assert_eq!(g(f64::INFINITY), "inf");
        assert_eq!(time_str(1.26e-4), "126 µs");
        assert_eq!(time_str(0.02), "20 ms");
        assert_eq!(time_str(f64::INFINITY), "∞");
        assert_eq!(vec_str(&[1.0, 0.5]), "[1, 0.5]");
        let e = [
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
            Complex::new(-3.0, 0.0),
        ];
        assert_eq!(eig_str(&e), "[-1±2i, -3]");
        assert_eq!(z_str(Complex::new(1.0, -2.0)), "1-2i");
    }
}
