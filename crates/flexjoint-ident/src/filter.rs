//! Zero-phase low-pass filtering and numerical differentiation of sampled
//! encoder data.

use flexjoint_model::ValueError;

use crate::IdentError;

/// Second-order Butterworth low-pass section from the bilinear transform
/// with frequency pre-warping (Oppenheim & Schafer, *Discrete-Time Signal
/// Processing*, §7.1): with `K = tan(π f_c / f_s)`,
///
/// ```text
/// H(z) = K² (1 + 2 z⁻¹ + z⁻²) / ((1 + √2 K + K²) + 2 (K² − 1) z⁻¹ + (1 − √2 K + K²) z⁻²)
/// ```
///
/// Run forward and backward ([`Butterworth2::filtfilt`]) it has zero phase
/// and the magnitude `1 / (1 + (f/f_c)⁴)`: one half at the cut-off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Butterworth2 {
    b: [f64; 3],
    a: [f64; 2],
    pad: usize,
}

impl Butterworth2 {
    /// A low-pass section with cut-off `cutoff_hz` for data sampled at
    /// `sample_rate_hz`.
    ///
    /// # Errors
    /// [`IdentError::Invalid`] (key `identification.cutoff_hz`) unless
    /// `0 < cutoff_hz < sample_rate_hz / 2`.
    pub fn lowpass(cutoff_hz: f64, sample_rate_hz: f64) -> Result<Self, IdentError> {
        if !(cutoff_hz.is_finite()
            && sample_rate_hz.is_finite()
            && cutoff_hz > 0.0
            && cutoff_hz < 0.5 * sample_rate_hz)
        {
            return Err(ValueError::with_value(
                "identification.cutoff_hz",
                cutoff_hz,
                format!(
                    "must lie between 0 and half the sample rate ({} Hz)",
                    0.5 * sample_rate_hz
                ),
            )
            .into());
        }
        let k = (std::f64::consts::PI * cutoff_hz / sample_rate_hz).tan();
        let s2 = std::f64::consts::SQRT_2;
        let norm = 1.0 / (1.0 + s2 * k + k * k);
        let b0 = k * k * norm;
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let pad = (6.0 * sample_rate_hz / cutoff_hz).ceil() as usize;
        Ok(Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - s2 * k + k * k) * norm],
            pad,
        })
    }

    /// One causal pass, started in steady state at the first sample (unit
    /// DC gain).
    fn pass(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        let (mut x1, mut x2, mut y1, mut y2) = (x0, x0, x0, x0);
        for v in x.iter_mut() {
            let xn = *v;
            let yn =
                self.b[0] * xn + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
            x2 = x1;
            x1 = xn;
            y2 = y1;
            y1 = yn;
            *v = yn;
        }
    }

    /// Zero-phase filtering: forward and backward passes over the signal
    /// extended at both ends, by `6 f_s/f_c` samples, with its point reflection (`2 x₀ − x_k`, as
    /// `scipy.signal.filtfilt` does), which keeps the ends free of start-up
    /// transients for slowly varying signals.
    #[must_use]
    pub fn filtfilt(&self, x: &[f64]) -> Vec<f64> {
        let n = x.len();
        if n < 2 {
            return x.to_vec();
        }
        let pad = self.pad.min(n - 1);
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|k| 2.0 * x[0] - x[k]));
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
        self.pass(&mut ext);
        ext.reverse();
        self.pass(&mut ext);
        ext.reverse();
        ext[pad..pad + n].to_vec()
    }
}

/// First derivative by central differences `(x_{k+1} − x_{k−1}) / 2h`
/// (one-sided at the ends), second-order accurate.
#[must_use]
pub fn derivative(x: &[f64], h: f64) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|k| {
            if k == 0 {
                (x[1] - x[0]) / h
            } else if k == n - 1 {
                (x[n - 1] - x[n - 2]) / h
            } else {
                (x[k + 1] - x[k - 1]) / (2.0 * h)
            }
        })
        .collect()
}

/// Second derivative `(x_{k+1} − 2 x_k + x_{k−1}) / h²` (the ends repeat
/// their neighbour), second-order accurate.
#[must_use]
pub fn second_derivative(x: &[f64], h: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let mut d: Vec<f64> = (0..n)
        .map(|k| {
            if k == 0 || k == n - 1 {
                0.0
            } else {
                (x[k + 1] - 2.0 * x[k] + x[k - 1]) / (h * h)
            }
        })
        .collect();
    d[0] = d[1];
    d[n - 1] = d[n - 2];
    d
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn amplitude_after(f: &Butterworth2, freq: f64, fs: f64) -> f64 {
        let n = 20_000;
        let x: Vec<f64> = (0..n)
            .map(|k| (2.0 * PI * freq * k as f64 / fs).sin())
            .collect();
        let y = f.filtfilt(&x);
        // amplitude by projection on the sine over the middle half
        let (lo, hi) = (n / 4, 3 * n / 4);
        let num: f64 = (lo..hi).map(|k| y[k] * x[k]).sum();
        let den: f64 = (lo..hi).map(|k| x[k] * x[k]).sum();
        num / den
    }

    #[test]
    fn zero_phase_gain_is_half_at_cutoff() {
        let fs = 1000.0;
        let f = Butterworth2::lowpass(10.0, fs).unwrap();
        for (freq, expected) in [(1.0, 1.0 / (1.0 + 1e-4)), (10.0, 0.5), (20.0, 1.0 / 17.0)] {
            let g = amplitude_after(&f, freq, fs);
            assert!(
                (g - expected).abs() < 2e-3,
                "gain at {freq} Hz: {g} vs {expected}"
            );
        }
    }

    #[test]
    fn constant_and_ramp_pass_unchanged() {
        let f = Butterworth2::lowpass(5.0, 1000.0).unwrap();
        let x: Vec<f64> = (0..3000).map(|k| 0.3 + 1e-3 * k as f64).collect();
        let y = f.filtfilt(&x);
        let worst = x
            .iter()
            .zip(&y)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "ramp changed by {worst}");
    }

    #[test]
    fn derivatives_are_second_order() {
        let err = |h: f64| {
            let x: Vec<f64> = (0..200).map(|k| (k as f64 * h).sin()).collect();
            let d = derivative(&x, h);
            let dd = second_derivative(&x, h);
            (1..199)
                .map(|k| {
                    let t = k as f64 * h;
                    (d[k] - t.cos()).abs().max((dd[k] + t.sin()).abs())
                })
                .fold(0.0, f64::max)
        };
        let ratio = err(0.01) / err(0.005);
        assert!((ratio - 4.0).abs() < 0.2, "order ratio {ratio}");
    }

    #[test]
    fn bad_cutoff_is_rejected() {
        match Butterworth2::lowpass(600.0, 1000.0) {
            Err(IdentError::Invalid {
                file: None,
                key,
                value,
                ..
            }) => assert_eq!(
                (key.as_str(), value.as_deref()),
                ("identification.cutoff_hz", Some("600"))
            ),
            other => panic!("{other:?}"),
        }
        assert!(Butterworth2::lowpass(0.0, 1000.0).is_err());
    }
}
