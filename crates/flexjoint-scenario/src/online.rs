//! The metrics of summary.json computed sample by sample, for runs whose
//! trace is streamed to disk instead of kept in memory.
//!
//! [`OnlineMetrics`] adds up exactly what [`Metrics::compute`] and
//! [`ContactMetrics`] add up over a whole [`Trace`](crate::Trace), in the
//! same order (sample by sample, per joint), so both give bit-identical
//! numbers: the sums of squares and the largest absolute values over the
//! samples with `t ≥ after_s − 10⁻¹²`, the contact extremes over every
//! sample, and the contact-force estimate error of an extended observer.
//! Its buffers are sized when it is made; [`OnlineMetrics::push`] does not
//! allocate.

use flexjoint_rapier::ContactReading;
use flexjoint_sim::Sample;

use crate::summary::{ContactMetrics, Metrics, ObserverMetrics, PortMetrics, Stats};
use crate::trace::quantity;

/// Sum of squares and largest absolute value per joint.
#[derive(Debug, Clone)]
struct Accumulator {
    s2: Vec<f64>,
    max_abs: Vec<f64>,
}

impl Accumulator {
    fn new(n: usize) -> Self {
        Self {
            s2: vec![0.0; n],
            max_abs: vec![0.0; n],
        }
    }

    fn add(&mut self, j: usize, v: f64) {
        self.s2[j] += v * v;
        self.max_abs[j] = self.max_abs[j].max(v.abs());
    }

    fn stats(&self, count: usize) -> Stats {
        #[allow(clippy::cast_precision_loss)]
        let rms = self
            .s2
            .iter()
            .map(|s2| {
                if count > 0 {
                    (s2 / count as f64).sqrt()
                } else {
                    0.0
                }
            })
            .collect();
        Stats {
            rms,
            max_abs: self.max_abs.clone(),
        }
    }
}

/// Sum of squares and count of the contact-force estimate error.
#[derive(Debug, Clone, Copy, Default)]
struct ErrorSum {
    s2: f64,
    count: usize,
}

impl ErrorSum {
    fn add(&mut self, e: f64) {
        self.s2 += e * e;
        self.count += 1;
    }

    #[allow(clippy::cast_precision_loss)]
    fn rms(self) -> Option<f64> {
        (self.count > 0).then(|| (self.s2 / self.count as f64).sqrt())
    }
}

/// Contact extremes over the whole run.
#[derive(Debug, Clone)]
struct ContactSums {
    period: f64,
    has_port: bool,
    max_force: f64,
    in_contact: usize,
    max_depth: f64,
    min_clearance: f64,
    max_port_force: f64,
    /// Insertion joint and its gear ratio, when the estimate error is computed.
    estimate: Option<(usize, f64)>,
    error_window: ErrorSum,
    error_all: ErrorSum,
}

/// Which metrics a run computes; see the module documentation.
#[derive(Debug, Clone)]
pub struct OnlineMetrics {
    after_s: f64,
    gear: Vec<f64>,
    with_observer: bool,
    samples: usize,
    tracking: Accumulator,
    deflection: Accumulator,
    deflection_rate: Accumulator,
    torque: Accumulator,
    position_error: Accumulator,
    velocity_error: Accumulator,
    disturbance_error: Accumulator,
    contact: Option<ContactSums>,
}

impl OnlineMetrics {
    /// Metrics over `t ≥ after_s` of a run on joints with gear ratios
    /// `gear`, with observer errors when `with_observer`.
    #[must_use]
    pub fn new(gear: &[f64], with_observer: bool, after_s: f64) -> Self {
        let n = gear.len();
        Self {
            after_s,
            gear: gear.to_vec(),
            with_observer,
            samples: 0,
            tracking: Accumulator::new(n),
            deflection: Accumulator::new(n),
            deflection_rate: Accumulator::new(n),
            torque: Accumulator::new(n),
            position_error: Accumulator::new(n),
            velocity_error: Accumulator::new(n),
            disturbance_error: Accumulator::new(n),
            contact: None,
        }
    }

    /// Adds the contact metrics of [`ContactMetrics::compute`] (`period`
    /// the sample period, s) and, when `estimate` names the insertion joint
    /// and its gear ratio, those of [`ContactMetrics::with_estimate`].
    #[must_use]
    pub fn with_contact(
        mut self,
        period: f64,
        has_port: bool,
        estimate: Option<(usize, f64)>,
    ) -> Self {
        self.contact = Some(ContactSums {
            period,
            has_port,
            max_force: 0.0,
            in_contact: 0,
            max_depth: 0.0,
            min_clearance: f64::INFINITY,
            max_port_force: 0.0,
            estimate: estimate.filter(|_| self.with_observer),
            error_window: ErrorSum::default(),
            error_all: ErrorSum::default(),
        });
        self
    }

    /// Adds sample `s`, with the contact reading at that sample when the
    /// plant has an environment.
    pub fn push(&mut self, s: &Sample<'_>, contact: Option<&ContactReading>) {
        let in_window = s.t >= self.after_s - 1e-12;
        if in_window {
            self.samples += 1;
            for (j, &n) in self.gear.iter().enumerate() {
                let v = |q: usize| quantity(s, q, j, n);
                self.tracking.add(j, v(0) - v(1));
                self.deflection.add(j, v(7));
                self.deflection_rate.add(j, v(8));
                self.torque.add(j, v(6));
                if self.with_observer {
                    self.position_error.add(j, v(9) - v(0));
                    self.velocity_error.add(j, v(10) - v(2));
                    self.disturbance_error.add(j, v(13) - v(14));
                }
            }
        }
        if let (Some(c), Some(r)) = (self.contact.as_mut(), contact) {
            c.max_force = c.max_force.max(r.tissue_force);
            if r.tissue_force > 0.0 {
                c.in_contact += 1;
            }
            c.max_depth = c.max_depth.max(r.tissue_depth);
            c.min_clearance = c.min_clearance.min(r.port_clearance);
            c.max_port_force = c.max_port_force.max(r.port_force);
            if let Some((j, n)) = c.estimate {
                if r.tissue_force > 0.0 {
                    let e = -n * s.estimate.sigma[j] - r.tissue_force;
                    c.error_all.add(e);
                    if in_window {
                        c.error_window.add(e);
                    }
                }
            }
        }
    }

    /// The metrics of the samples pushed so far.
    #[must_use]
    pub fn metrics(&self) -> Metrics {
        let count = self.samples;
        let observer = self.with_observer.then(|| ObserverMetrics {
            position_rms: self.position_error.stats(count).rms,
            velocity_rms: self.velocity_error.stats(count).rms,
            disturbance_rms: self.disturbance_error.stats(count).rms,
        });
        let contact = self.contact.as_ref().map(|c| {
            #[allow(clippy::cast_precision_loss)]
            let in_contact = c.in_contact as f64;
            ContactMetrics {
                max_force_n: c.max_force,
                time_in_contact_s: in_contact * c.period,
                max_depth_m: c.max_depth,
                estimate_rms_error_n: c.estimate.and(c.error_window.rms()),
                estimate_rms_error_all_n: c.estimate.and(c.error_all.rms()),
                port: c.has_port.then_some(PortMetrics {
                    min_clearance_m: c.min_clearance,
                    touched: c.min_clearance < 0.0,
                    max_force_n: c.max_port_force,
                }),
            }
        });
        Metrics {
            after_s: self.after_s,
            samples: count,
            tracking: self.tracking.stats(count),
            deflection: self.deflection.stats(count),
            deflection_rate: self.deflection_rate.stats(count),
            torque: self.torque.stats(count),
            observer,
            contact,
        }
    }
}
