//! Recorded data: reading and writing the trace format, and turning
//! encoder readings into the kinematics and joint torques of the fit.

use std::io::Write;
use std::path::Path;

use flexjoint_core::JointParams;
use nalgebra::DVector;

use crate::filter::{derivative, second_derivative, Butterworth2};
use crate::regression::Samples;
use crate::IdentError;

/// Sampled measurements of a run: per joint the link encoder `q`, the
/// motor encoder `θ` and the commanded motor torque `τ`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Record {
    /// Sample times, s (uniformly spaced).
    pub t: Vec<f64>,
    /// `q[j][k]`: link position of joint `j` at sample `k`.
    pub q: Vec<Vec<f64>>,
    /// Motor positions.
    pub theta: Vec<Vec<f64>>,
    /// Motor torques.
    pub tau: Vec<Vec<f64>>,
}

impl Record {
    /// An empty record of `n` joints with room for `samples`.
    #[must_use]
    pub fn with_capacity(n: usize, samples: usize) -> Self {
        let cols = || (0..n).map(|_| Vec::with_capacity(samples)).collect();
        Self {
            t: Vec::with_capacity(samples),
            q: cols(),
            theta: cols(),
            tau: cols(),
        }
    }

    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True without samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Reads the columns `t`, `q.<joint>`, `theta.<joint>` and
    /// `tau.<joint>` of a CSV file in the trace format of `flexjoint run`
    /// (a header of `name.joint [unit]` cells; other columns are ignored).
    ///
    /// # Errors
    /// [`IdentError::Input`] naming the file and the missing column, or the
    /// line and column of a value that is not a number, or irregular
    /// sampling.
    pub fn read_csv(path: &Path, joints: &[String]) -> Result<Self, IdentError> {
        let shown = path.display();
        // a regular file of at most 1 GiB (records are far larger than robot files)
        let text = flexjoint_model::read_input_file_with_limit(path, "data file", 1 << 30)
            .map_err(|e| IdentError::Input(e.to_string()))?;
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| IdentError::Input(format!("{shown}: empty file")))?
            .split(',')
            .map(|h| h.split(" [").next().unwrap_or("").trim().to_owned())
            .collect();
        let find = |name: &str| {
            header.iter().position(|h| h == name).ok_or_else(|| {
                IdentError::Input(format!("{shown}: no column '{name}' in the header"))
            })
        };
        let ti = find("t")?;
        let idx = |q: &str| -> Result<Vec<usize>, IdentError> {
            joints.iter().map(|j| find(&format!("{q}.{j}"))).collect()
        };
        let (qi, thi, tai) = (idx("q")?, idx("theta")?, idx("tau")?);
        let mut rec = Self::with_capacity(joints.len(), 0);
        for (ln, line) in lines.enumerate() {
            if line.trim().is_empty() {
                continue;
            }
            let cells: Vec<&str> = line.split(',').collect();
            let get = |c: usize| -> Result<f64, IdentError> {
                let cell = cells.get(c).copied().unwrap_or("").trim();
                cell.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        IdentError::Input(format!(
                            "{shown}: line {}, column '{}': '{cell}' is not a finite number",
                            ln + 2,
                            header[c]
                        ))
                    })
            };
            rec.t.push(get(ti)?);
            for j in 0..joints.len() {
                rec.q[j].push(get(qi[j])?);
                rec.theta[j].push(get(thi[j])?);
                rec.tau[j].push(get(tai[j])?);
            }
        }
        rec.sample_period()
            .map_err(|m| IdentError::Input(format!("{shown}: {m}")))?;
        Ok(rec)
    }

    /// Writes the record in the trace format (`t [s]`, then `q.<joint>`,
    /// `theta.<joint>` and `tau.<joint>` with units).
    ///
    /// # Errors
    /// [`IdentError::Output`] naming the file.
    pub fn write_csv(
        &self,
        path: &Path,
        joints: &[String],
        prismatic: &[bool],
    ) -> Result<(), IdentError> {
        let fail = |e: std::io::Error| IdentError::Output(format!("{}: {e}", path.display()));
        let mut w = std::io::BufWriter::new(std::fs::File::create(path).map_err(fail)?);
        let mut header = String::from("t [s]");
        for (name, rev, pri) in [
            ("q", "rad", "m"),
            ("theta", "rad", "rad"),
            ("tau", "N·m", "N·m"),
        ] {
            for (j, joint) in joints.iter().enumerate() {
                let unit = if prismatic[j] { pri } else { rev };
                header.push_str(&format!(",{name}.{joint} [{unit}]"));
            }
        }
        writeln!(w, "{header}").map_err(fail)?;
        for k in 0..self.len() {
            let mut line = format!("{:.9}", self.t[k]);
            for col in [&self.q, &self.theta, &self.tau] {
                for c in col {
                    line.push_str(&format!(",{:e}", c[k]));
                }
            }
            writeln!(w, "{line}").map_err(fail)?;
        }
        w.flush().map_err(fail)
    }

    /// The sample period, checked to be uniform within 0.1 %.
    ///
    /// # Errors
    /// A message for fewer than 3 samples or irregular sampling.
    pub fn sample_period(&self) -> Result<f64, String> {
        let n = self.len();
        if n < 3 {
            return Err(format!("{n} samples: at least 3 are needed"));
        }
        let h = (self.t[n - 1] - self.t[0]) / (n - 1) as f64;
        if h.is_nan() || h <= 0.0 {
            return Err("time does not increase".to_owned());
        }
        for k in 1..n {
            let d = self.t[k] - self.t[k - 1];
            if (d - h).abs() > 1e-3 * h {
                return Err(format!(
                    "irregular sampling at t = {} s: step {d} s, mean step {h} s",
                    self.t[k]
                ));
            }
        }
        Ok(h)
    }
}

/// How measured data become regression samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Processing {
    /// Cut-off of the zero-phase low-pass filter, Hz.
    pub cutoff_hz: f64,
    /// Keep every `decimation`-th sample.
    pub decimation: usize,
    /// Discard samples before this time (transient), s.
    pub skip_before_s: f64,
}

/// Regression samples at the full rate, the samples kept after
/// decimation and the parallel filter to apply before decimating (see
/// [`Stacked`](crate::Stacked)).
#[derive(Debug, Clone)]
pub struct Processed {
    /// Every sample (full rate).
    pub samples: Samples,
    /// Indices of the samples kept in the regression.
    pub kept: Vec<usize>,
    /// The zero-phase low-pass filter of the data.
    pub filter: Butterworth2,
}

/// Turns a record into regression samples. Link positions are low-pass
/// filtered forward and backward ([`Butterworth2::filtfilt`]); `q̇` and
/// `q̈` are central differences of the filtered `q`. The measured
/// link-side joint torque is
///
/// ```text
/// τ_s = K (θ/N − q)                    (elastic joint, from both encoders)
/// τ_s = N (τ − J N q̈ − B N q̇)          (rigid joint, motor equation with θ = N q)
/// ```
///
/// from the raw readings: it is filtered later together with the regressor
/// columns by the same filter (parallel filtering, see
/// [`Stacked`](crate::Stacked)). Samples before `skip_before_s` and
/// within `2/f_c` of either end (where the filter has not settled) are not
/// kept; of the rest every `decimation`-th is.
///
/// # Errors
/// [`IdentError::Input`] for a cut-off at or above the Nyquist frequency of
/// the decimated rate, or too short a record.
pub fn process(
    rec: &Record,
    joints: &[JointParams],
    p: &Processing,
) -> Result<Processed, IdentError> {
    let h = rec.sample_period().map_err(IdentError::Input)?;
    let n = joints.len();
    let dec = p.decimation.max(1);
    #[allow(clippy::cast_precision_loss)]
    let nyquist = 0.5 / (h * dec as f64);
    if p.cutoff_hz >= nyquist {
        return Err(IdentError::Input(format!(
            "identification.cutoff_hz = {}: must stay below {nyquist} Hz, the Nyquist frequency after decimation by {dec}",
            p.cutoff_hz
        )));
    }
    let filter = Butterworth2::lowpass(p.cutoff_hz, 1.0 / h)?;
    let q: Vec<Vec<f64>> = rec.q.iter().map(|c| filter.filtfilt(c)).collect();
    let qd: Vec<Vec<f64>> = q.iter().map(|c| derivative(c, h)).collect();
    let qdd: Vec<Vec<f64>> = q.iter().map(|c| second_derivative(c, h)).collect();
    let m = rec.len();
    let col = |c: &Vec<Vec<f64>>, k: usize| DVector::from_fn(n, |j, _| c[j][k]);
    let mut samples = Samples {
        t: rec.t.clone(),
        q: (0..m).map(|k| col(&q, k)).collect(),
        qd: (0..m).map(|k| col(&qd, k)).collect(),
        qdd: (0..m).map(|k| col(&qdd, k)).collect(),
        tau: Vec::with_capacity(m),
    };
    for k in 0..m {
        samples.tau.push(DVector::from_fn(n, |j, _| {
            let jp = &joints[j];
            jp.spring_torque(rec.q[j][k], rec.theta[j][k])
                .unwrap_or_else(|| {
                    let ng = jp.gear_ratio;
                    ng * (rec.tau[j][k]
                        - jp.motor_inertia * ng * qdd[j][k]
                        - jp.motor_damping * ng * qd[j][k])
                })
        }));
    }
    let edge = 2.0 / p.cutoff_hz;
    let t0 = rec.t[0] + p.skip_before_s.max(edge);
    let t1 = rec.t[m - 1] - edge;
    let kept: Vec<usize> = (0..m)
        .step_by(dec)
        .filter(|&k| rec.t[k] >= t0 && rec.t[k] <= t1)
        .collect();
    if kept.is_empty() {
        return Err(IdentError::Input(format!(
            "no samples left after discarding the first {} s and the last {edge} s",
            p.skip_before_s.max(edge)
        )));
    }
    Ok(Processed {
        samples,
        kept,
        filter,
    })
}
