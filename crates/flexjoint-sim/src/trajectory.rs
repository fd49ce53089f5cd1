//! Reference trajectories.

use flexjoint_core::{ReferenceSample, Trajectory};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// `q_d,i(t) = offset_i + amplitude_i · sin(ω_i t + phase_i)`, ω in rad/s;
/// the paper's tracking reference is `sin(π t / 3)` on joints 1 and 2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Sinusoid {
    /// Amplitude per joint.
    pub amplitude: DVector<f64>,
    /// Angular frequency per joint, rad/s.
    pub omega: DVector<f64>,
    /// Phase per joint, rad.
    pub phase: DVector<f64>,
    /// Offset per joint.
    pub offset: DVector<f64>,
}

impl Trajectory for Sinusoid {
    fn dof(&self) -> usize {
        self.amplitude.len()
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        for i in 0..self.dof() {
            let (a, w) = (self.amplitude[i], self.omega[i]);
            let (s, c) = (w * t + self.phase[i]).sin_cos();
            out.q[i] = self.offset[i] + a * s;
            out.qd[i] = a * w * c;
            out.qdd[i] = -a * w * w * s;
            out.q3[i] = -a * w * w * w * c;
            out.q4[i] = a * w * w * w * w * s;
        }
    }
}

/// Quintic point-to-point motion from `start` to `goal` over
/// `[t0, t0 + duration]` with zero velocity and acceleration at both ends:
/// `q = q0 + Δ (10 s³ − 15 s⁴ + 6 s⁵)`, `s = (t − t0)/T`; held constant
/// outside the interval. Its fourth derivative jumps at the ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Quintic {
    /// Start position per joint.
    pub start: DVector<f64>,
    /// Goal position per joint.
    pub goal: DVector<f64>,
    /// Start time, s.
    pub t0: f64,
    /// Duration T > 0, s.
    pub duration: f64,
}

impl Trajectory for Quintic {
    fn dof(&self) -> usize {
        self.start.len()
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        let tt = self.duration;
        let s = ((t - self.t0) / tt).clamp(0.0, 1.0);
        let inside = t > self.t0 && t < self.t0 + tt;
        for i in 0..self.dof() {
            let d = self.goal[i] - self.start[i];
            out.q[i] = self.start[i] + d * s * s * s * (10.0 - 15.0 * s + 6.0 * s * s);
            if inside {
                out.qd[i] = d * (30.0 * s * s - 60.0 * s * s * s + 30.0 * s.powi(4)) / tt;
                out.qdd[i] = d * (60.0 * s - 180.0 * s * s + 120.0 * s * s * s) / (tt * tt);
                out.q3[i] = d * (60.0 - 360.0 * s + 360.0 * s * s) / tt.powi(3);
                out.q4[i] = d * (-360.0 + 720.0 * s) / tt.powi(4);
            } else {
                out.qd[i] = 0.0;
                out.qdd[i] = 0.0;
                out.q3[i] = 0.0;
                out.q4[i] = 0.0;
            }
        }
    }
}

/// A constant reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Constant {
    /// Position per joint.
    pub position: DVector<f64>,
}

impl Trajectory for Constant {
    fn dof(&self) -> usize {
        self.position.len()
    }

    fn sample(&self, _t: f64, out: &mut ReferenceSample) {
        out.q.copy_from(&self.position);
        out.qd.fill(0.0);
        out.qdd.fill(0.0);
        out.q3.fill(0.0);
        out.q4.fill(0.0);
    }
}

/// Finite Fourier series per joint, the periodic excitation of Swevers,
/// Ganseman, Tükel, De Schutter & Van Brussel (1997), "Optimal robot
/// excitation and identification", IEEE T-RA 13(5), eq. (9):
///
/// ```text
/// q_i(t) = q_i0 + Σ_{l=1..L} [ a_il/(ω_f l) sin(ω_f l t) − b_il/(ω_f l) cos(ω_f l t) ]
/// ```
///
/// so that `q̇_i = Σ a_il cos(ω_f l t) + b_il sin(ω_f l t)`. `a` and `b` are
/// `dof × L` (row `i`, column `l − 1`); the period is `2π/ω_f`. Every
/// derivative up to the fourth is exact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fourier {
    /// Offsets `q_i0`.
    pub offset: DVector<f64>,
    /// Base angular frequency `ω_f`, rad/s.
    pub omega: f64,
    /// Sine (velocity-cosine) coefficients `a_il`, rad/s or m/s.
    pub a: nalgebra::DMatrix<f64>,
    /// Cosine (velocity-sine) coefficients `b_il`, rad/s or m/s.
    pub b: nalgebra::DMatrix<f64>,
}

impl Fourier {
    /// Number of harmonics `L`.
    #[must_use]
    pub fn harmonics(&self) -> usize {
        self.a.ncols()
    }

    /// Period `2π/ω_f`, s.
    #[must_use]
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI / self.omega
    }
}

impl Trajectory for Fourier {
    fn dof(&self) -> usize {
        self.offset.len()
    }

    fn sample(&self, t: f64, out: &mut ReferenceSample) {
        for i in 0..self.dof() {
            let (mut p, mut v, mut a, mut j, mut s4) = (self.offset[i], 0.0, 0.0, 0.0, 0.0);
            for l in 0..self.harmonics() {
                let w = self.omega * (l + 1) as f64;
                let (sn, cs) = (w * t).sin_cos();
                // q = s sin + c cos with s = a/w, c = -b/w
                let (s, c) = (self.a[(i, l)] / w, -self.b[(i, l)] / w);
                let even = s * sn + c * cs;
                let odd = s * cs - c * sn;
                p += even;
                v += w * odd;
                a -= w * w * even;
                j -= w * w * w * odd;
                s4 += w * w * w * w * even;
            }
            out.q[i] = p;
            out.qd[i] = v;
            out.qdd[i] = a;
            out.q3[i] = j;
            out.q4[i] = s4;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks each derivative against a central difference of the one below.
    fn check_derivatives(traj: &dyn Trajectory, ts: &[f64]) {
        let n = traj.dof();
        let h = 1e-5;
        let (mut a, mut b, mut c) = (
            ReferenceSample::zeros(n),
            ReferenceSample::zeros(n),
            ReferenceSample::zeros(n),
        );
        for &t in ts {
            traj.sample(t - h, &mut a);
            traj.sample(t + h, &mut b);
            traj.sample(t, &mut c);
            for i in 0..n {
                let pairs = [
                    (a.q[i], b.q[i], c.qd[i]),
                    (a.qd[i], b.qd[i], c.qdd[i]),
                    (a.qdd[i], b.qdd[i], c.q3[i]),
                    (a.q3[i], b.q3[i], c.q4[i]),
                ];
                for (k, (lo, hi, d)) in pairs.into_iter().enumerate() {
                    let fd = (hi - lo) / (2.0 * h);
                    assert!(
                        (fd - d).abs() < 1e-5 * d.abs().max(1.0),
                        "t={t} joint {i} order {k}: {fd} vs {d}"
                    );
                }
            }
        }
    }

    #[test]
    fn sinusoid_derivatives() {
        let s = Sinusoid {
            amplitude: DVector::from_vec(vec![1.0, 0.3]),
            omega: DVector::from_vec(vec![std::f64::consts::PI / 3.0, 2.0]),
            phase: DVector::from_vec(vec![0.0, 0.4]),
            offset: DVector::from_vec(vec![0.0, -0.1]),
        };
        check_derivatives(&s, &[0.0, 0.7, 2.5, 9.1]);
    }

    #[test]
    fn quintic_derivatives_and_ends() {
        let q = Quintic {
            start: DVector::from_vec(vec![0.0, 1.0]),
            goal: DVector::from_vec(vec![0.5, -1.0]),
            t0: 1.0,
            duration: 2.0,
        };
        check_derivatives(&q, &[1.3, 2.0, 2.9]);
        let mut r = ReferenceSample::zeros(2);
        q.sample(0.0, &mut r);
        assert_eq!((r.q[0], r.qd[0]), (0.0, 0.0));
        q.sample(5.0, &mut r);
        assert!((r.q[1] + 1.0).abs() < 1e-15);
        q.sample(2.0, &mut r);
        assert!((r.q[0] - 0.25).abs() < 1e-15);
    }

    #[test]
    fn fourier_derivatives_and_period() {
        let f = Fourier {
            offset: DVector::from_vec(vec![0.1, -0.2]),
            omega: 2.0 * std::f64::consts::PI * 0.1,
            a: nalgebra::DMatrix::from_row_slice(2, 3, &[0.3, -0.1, 0.2, 0.05, 0.4, -0.3]),
            b: nalgebra::DMatrix::from_row_slice(2, 3, &[-0.2, 0.1, 0.0, 0.3, -0.1, 0.2]),
        };
        check_derivatives(&f, &[0.0, 1.3, 4.7, 8.9]);
        let (mut r0, mut r1) = (ReferenceSample::zeros(2), ReferenceSample::zeros(2));
        f.sample(1.7, &mut r0);
        f.sample(1.7 + f.period(), &mut r1);
        assert!((&r0.q - &r1.q).norm() < 1e-12 && (&r0.qd - &r1.qd).norm() < 1e-12);
        // at t = 0 the velocity is the sum of the a coefficients
        f.sample(0.0, &mut r0);
        assert!((r0.qd[0] - 0.4).abs() < 1e-12 && (r0.qd[1] - 0.15).abs() < 1e-12);
    }
}
