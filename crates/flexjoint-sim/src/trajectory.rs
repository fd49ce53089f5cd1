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
}
