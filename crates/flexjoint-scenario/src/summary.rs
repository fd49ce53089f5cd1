//! Metrics of a run, written as summary.json.

use serde::Serialize;

use crate::trace::Trace;

/// RMS and largest absolute value per joint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    /// Root mean square per joint.
    pub rms: Vec<f64>,
    /// Largest absolute value per joint.
    pub max_abs: Vec<f64>,
}

/// Statistics of `f(k)` for samples `k` in the window, per joint.
fn stats(trace: &Trace, first: usize, f: impl Fn(usize, usize) -> f64) -> Stats {
    let n = trace.joint_names().len();
    let mut rms = vec![0.0; n];
    let mut max_abs = vec![0.0_f64; n];
    let count = trace.len().saturating_sub(first);
    for j in 0..n {
        let mut s2 = 0.0;
        for k in first..trace.len() {
            let v = f(j, k);
            s2 += v * v;
            max_abs[j] = max_abs[j].max(v.abs());
        }
        #[allow(clippy::cast_precision_loss)]
        if count > 0 {
            rms[j] = (s2 / count as f64).sqrt();
        }
    }
    Stats { rms, max_abs }
}

/// Observer estimation errors over the window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObserverMetrics {
    /// RMS of q̂ − q per joint.
    pub position_rms: Vec<f64>,
    /// RMS of q̂̇ − q̇ per joint.
    pub velocity_rms: Vec<f64>,
    /// RMS of σ̂ − σ per joint (σ the motor-side disturbance the plant
    /// applied, N·m).
    pub disturbance_rms: Vec<f64>,
}

/// Metrics over the samples with `t ≥ after_s`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// Start of the window, s.
    pub after_s: f64,
    /// Samples in the window.
    pub samples: usize,
    /// Link position error q − q_d.
    pub tracking: Stats,
    /// Deflection θ/N − q.
    pub deflection: Stats,
    /// Deflection rate θ̇/N − q̇ (vibration).
    pub deflection_rate: Stats,
    /// Motor torque.
    pub torque: Stats,
    /// Estimation errors, when an observer runs.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observer: Option<ObserverMetrics>,
    /// Contact metrics over the whole run, when the plant has an environment.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact: Option<ContactMetrics>,
}

/// Contact over the whole run (not only the metrics window).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContactMetrics {
    /// Largest tissue normal force, N.
    pub max_force_n: f64,
    /// Time with a tissue force above zero: samples in contact × period, s.
    pub time_in_contact_s: f64,
    /// Largest penetration into the tissue, m.
    pub max_depth_m: f64,
    /// RMS of the extended observer's contact-force estimate minus the
    /// plant's tissue force over the samples in contact with `t ≥ after_s`,
    /// N (see [`ContactMetrics::with_estimate`]).
    pub estimate_rms_error_n: Option<f64>,
    /// The same over every sample in contact (the estimate lags at the
    /// moment of contact), N.
    pub estimate_rms_error_all_n: Option<f64>,
    /// The port, when there is one.
    pub port: Option<PortMetrics>,
}

/// Port metrics over the whole run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PortMetrics {
    /// Smallest signed gap between the instrument and the port wall, m
    /// (negative: the instrument pressed into the wall).
    pub min_clearance_m: f64,
    /// True when the gap was ever negative (the port wall was touched).
    pub touched: bool,
    /// Largest force of the port wall on the instrument, N.
    pub max_force_n: f64,
}

impl ContactMetrics {
    /// Metrics of the contact columns; `period` is the sample period, s;
    /// `has_port` says whether the environment has a port.
    #[must_use]
    pub fn compute(c: &crate::trace::ContactColumns, period: f64, has_port: bool) -> Self {
        let max = |v: &[f64]| v.iter().copied().fold(0.0_f64, f64::max);
        #[allow(clippy::cast_precision_loss)]
        let in_contact = c.force.iter().filter(|f| **f > 0.0).count() as f64;
        let port = has_port.then(|| {
            let min_clearance_m = c
                .port_clearance
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min);
            PortMetrics {
                min_clearance_m,
                touched: min_clearance_m < 0.0,
                max_force_n: max(&c.port_force),
            }
        });
        Self {
            max_force_n: max(&c.force),
            time_in_contact_s: in_contact * period,
            max_depth_m: max(&c.depth),
            estimate_rms_error_n: None,
            estimate_rms_error_all_n: None,
            port,
        }
    }

    /// Adds the error of the contact-force estimate of an extended observer
    /// (EHGO). An external force `f` on the instrument enters the link
    /// equation of the insertion joint as `Q = f (n · â)`; the extended
    /// observer, which does not model it, lumps its motor-side equivalent
    /// into its disturbance, `σ̂ → Q / N` at rest. With the tissue normal
    /// along the instrument (`n · â ≈ −1`) the force estimate is
    /// `f̂ = −N σ̂` of the insertion joint (the last prismatic joint): it
    /// estimates the force along the instrument axis and the plant's value
    /// is the normal force, which differ by the cosine of the angle between
    /// instrument and normal. RMS of `f̂ − f` over the samples with a tissue
    /// force, in the window `t ≥ after_s` and over the whole run. Does
    /// nothing without a prismatic joint or contact.
    pub fn with_estimate(
        mut self,
        trace: &Trace,
        c: &crate::trace::ContactColumns,
        after_s: f64,
    ) -> Self {
        let Some(j) = (0..trace.joint_names().len())
            .rev()
            .find(|&j| trace.is_prismatic(j))
        else {
            return self;
        };
        let Some(sigma) = trace.column("sigma_hat", j) else {
            return self;
        };
        let n = trace.gear_ratio(j);
        let rms = |from: f64| {
            let (mut s2, mut count) = (0.0, 0_usize);
            for ((&t, &s), &f) in trace.t.iter().zip(sigma).zip(&c.force) {
                if t >= from - 1e-12 && f > 0.0 {
                    let e = -n * s - f;
                    s2 += e * e;
                    count += 1;
                }
            }
            #[allow(clippy::cast_precision_loss)]
            (count > 0).then(|| (s2 / count as f64).sqrt())
        };
        self.estimate_rms_error_n = rms(after_s);
        self.estimate_rms_error_all_n = rms(f64::NEG_INFINITY);
        self
    }
}

impl Metrics {
    /// Computes the metrics of `trace` over `t ≥ after_s`.
    #[must_use]
    pub fn compute(trace: &Trace, after_s: f64) -> Self {
        let first = trace
            .t
            .iter()
            .position(|&t| t >= after_s - 1e-12)
            .unwrap_or(trace.len());
        let col = |name: &str, j: usize| trace.column(name, j).unwrap_or(&[]);
        let diff = |a: &'static str, b: &'static str| {
            move |j: usize, k: usize| col(a, j)[k] - col(b, j)[k]
        };
        let one = |a: &'static str| move |j: usize, k: usize| col(a, j)[k];
        let observer = trace.has_observer().then(|| ObserverMetrics {
            position_rms: stats(trace, first, diff("q_hat", "q")).rms,
            velocity_rms: stats(trace, first, diff("q_dot_hat", "q_dot")).rms,
            disturbance_rms: stats(trace, first, diff("sigma_hat", "sigma")).rms,
        });
        Self {
            after_s,
            samples: trace.len().saturating_sub(first),
            tracking: stats(trace, first, diff("q", "q_d")),
            deflection: stats(trace, first, one("deflection")),
            deflection_rate: stats(trace, first, one("deflection_rate")),
            torque: stats(trace, first, one("tau")),
            observer,
            contact: None,
        }
    }
}
