//! Recorded data: reading and writing the trace format, and turning
//! encoder readings into the kinematics and joint torques of the fit.

use std::io::Write;
use std::path::Path;

use flexjoint_core::JointParams;
use flexjoint_model::ValueError;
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
    /// [`IdentError::Io`] for an unreadable file,
    /// [`IdentError::EmptyFile`], [`IdentError::MissingColumn`],
    /// [`IdentError::NotANumber`] (with the line and column of a value that
    /// is not a number) or [`IdentError::Sampling`] for irregular sampling,
    /// each naming the file.
    pub fn read_csv(path: &Path, joints: &[String]) -> Result<Self, IdentError> {
        // a regular file of at most 1 GiB (records are far larger than robot files)
        let text = flexjoint_model::read_input_file_with_limit(path, "data file", 1 << 30)?;
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .ok_or_else(|| IdentError::EmptyFile {
                path: path.to_path_buf(),
            })?
            .split(',')
            .map(|h| h.split(" [").next().unwrap_or("").trim().to_owned())
            .collect();
        let find = |name: &str| {
            header
                .iter()
                .position(|h| h == name)
                .ok_or_else(|| IdentError::MissingColumn {
                    path: path.to_path_buf(),
                    column: name.to_owned(),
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
                    .ok_or_else(|| IdentError::NotANumber {
                        path: path.to_path_buf(),
                        line: ln + 2,
                        column: header[c].clone(),
                        cell: cell.to_owned(),
                    })
            };
            rec.t.push(get(ti)?);
            for j in 0..joints.len() {
                rec.q[j].push(get(qi[j])?);
                rec.theta[j].push(get(thi[j])?);
                rec.tau[j].push(get(tai[j])?);
            }
        }
        rec.sample_period().map_err(|source| IdentError::Sampling {
            path: Some(path.to_path_buf()),
            source,
        })?;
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
        let fail = |source| IdentError::Output {
            path: path.to_path_buf(),
            source,
        };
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
    /// A [`SamplingError`] for fewer than 3 samples, time that does not
    /// increase or irregular sampling.
    pub fn sample_period(&self) -> Result<f64, SamplingError> {
        let n = self.len();
        if n < 3 {
            return Err(SamplingError::TooFew { samples: n });
        }
        let h = (self.t[n - 1] - self.t[0]) / (n - 1) as f64;
        if h.is_nan() || h <= 0.0 {
            return Err(SamplingError::NotIncreasing);
        }
        for k in 1..n {
            let d = self.t[k] - self.t[k - 1];
            if (d - h).abs() > 1e-3 * h {
                return Err(SamplingError::Irregular {
                    t: self.t[k],
                    step: d,
                    mean_step: h,
                });
            }
        }
        Ok(h)
    }
}

/// Why the sample times of a [`Record`] are unusable
/// ([`Record::sample_period`]).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SamplingError {
    /// Fewer than 3 samples.
    #[error("{samples} samples: at least 3 are needed")]
    TooFew {
        /// Number of samples.
        samples: usize,
    },
    /// The last sample is not later than the first.
    #[error("time does not increase")]
    NotIncreasing,
    /// A step differs from the mean step by more than 0.1 %.
    #[error("irregular sampling at t = {t} s: step {step} s, mean step {mean_step} s")]
    Irregular {
        /// Time of the sample that ends the step, s.
        t: f64,
        /// The step, s.
        step: f64,
        /// The mean step over the record, s.
        mean_step: f64,
    },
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
/// [`IdentError::Invalid`] for a cut-off at or above the Nyquist frequency
/// of the decimated rate, [`IdentError::Sampling`] or
/// [`IdentError::NoSamplesLeft`] for too short a record.
pub fn process(
    rec: &Record,
    joints: &[JointParams],
    p: &Processing,
) -> Result<Processed, IdentError> {
    let h = rec
        .sample_period()
        .map_err(|source| IdentError::Sampling { path: None, source })?;
    let n = joints.len();
    let dec = p.decimation.max(1);
    #[allow(clippy::cast_precision_loss)]
    let nyquist = 0.5 / (h * dec as f64);
    if p.cutoff_hz >= nyquist {
        return Err(ValueError::with_value(
            "identification.cutoff_hz",
            p.cutoff_hz,
            format!(
                "must stay below {nyquist} Hz, the Nyquist frequency after decimation by {dec}"
            ),
        )
        .into());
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
        return Err(IdentError::NoSamplesLeft {
            first_s: p.skip_before_s.max(edge),
            last_s: edge,
        });
    }
    Ok(Processed {
        samples,
        kept,
        filter,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write(tag: &str, text: &str) -> std::path::PathBuf {
        let p = std::env::temp_dir().join(format!(
            "flexjoint-ident-data-{tag}-{}.csv",
            std::process::id()
        ));
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn csv_errors_name_the_file_the_column_and_the_line() {
        let joints = vec!["q1".to_owned()];
        let p = write("missing", "t [s],q.q1 [rad],theta.q1 [rad]\n0,0,0\n");
        match Record::read_csv(&p, &joints) {
            Err(IdentError::MissingColumn { path, column }) => {
                assert_eq!(path, p);
                assert_eq!(column, "tau.q1");
            }
            other => panic!("{other:?}"),
        }
        let p = write(
            "cell",
            "t [s],q.q1 [rad],theta.q1 [rad],tau.q1 [N·m]\n0,0,0,0\n0.1,x,0,0\n",
        );
        let e = Record::read_csv(&p, &joints).unwrap_err();
        assert!(e.is_input());
        match &e {
            IdentError::NotANumber {
                line, column, cell, ..
            } => assert_eq!((*line, column.as_str(), cell.as_str()), (3, "q.q1", "x")),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            e.to_string(),
            format!(
                "{}: line 3, column 'q.q1': 'x' is not a finite number",
                p.display()
            )
        );
        let p = write(
            "short",
            "t [s],q.q1 [rad],theta.q1 [rad],tau.q1 [N·m]\n0,0,0,0\n0.1,0,0,0\n",
        );
        let e = Record::read_csv(&p, &joints).unwrap_err();
        assert!(
            matches!(
                e,
                IdentError::Sampling {
                    path: Some(_),
                    source: SamplingError::TooFew { samples: 2 }
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            format!("{}: 2 samples: at least 3 are needed", p.display())
        );
        let missing = p.with_extension("absent");
        assert!(matches!(
            Record::read_csv(&missing, &joints),
            Err(IdentError::Model(flexjoint_model::ModelError::Io { .. }))
        ));
    }

    #[test]
    fn irregular_sampling_gives_the_time_and_the_steps() {
        let mut r = Record::with_capacity(0, 4);
        r.t = vec![0.0, 1.0, 2.0, 4.0];
        match r.sample_period() {
            Err(SamplingError::Irregular { t, step, mean_step }) => {
                assert_eq!((t, step), (1.0, 1.0));
                assert!((mean_step - 4.0 / 3.0).abs() < 1e-12);
            }
            other => panic!("{other:?}"),
        }
        r.t = vec![0.0, 0.0, 0.0];
        assert_eq!(r.sample_period(), Err(SamplingError::NotIncreasing));
    }
}
