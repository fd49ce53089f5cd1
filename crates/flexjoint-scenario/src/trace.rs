//! Recording a run, one row per control sample.

use std::io::Write;

use flexjoint_core::JointParams;
use flexjoint_model::{JointKind, Model};
use flexjoint_sim::{Recorder, Sample};

/// Per-joint quantities of the trace, in column order, with their unit for
/// a revolute and a prismatic joint. `sigma` is the motor-side disturbance
/// torque the plant applied at the sample (external motor torque plus the
/// plant's motor-side friction), the true value of `sigma_hat`.
pub const QUANTITIES: [(&str, &str, &str); 15] = [
    ("q", "rad", "m"),
    ("q_d", "rad", "m"),
    ("q_dot", "rad/s", "m/s"),
    ("q_d_dot", "rad/s", "m/s"),
    ("theta", "rad", "rad"),
    ("theta_dot", "rad/s", "rad/s"),
    ("tau", "N·m", "N·m"),
    ("deflection", "rad", "m"),
    ("deflection_rate", "rad/s", "m/s"),
    ("q_hat", "rad", "m"),
    ("q_dot_hat", "rad/s", "m/s"),
    ("theta_hat", "rad", "rad"),
    ("theta_dot_hat", "rad/s", "rad/s"),
    ("sigma_hat", "N·m", "N·m"),
    ("sigma", "N·m", "N·m"),
];

/// Most rows a trace reserves up front (10⁶); a longer run grows the
/// trace as it records, so a huge `duration` cannot abort at the start.
pub const PREALLOCATED_SAMPLES: usize = 1_000_000;

/// Index of the first observer column in [`QUANTITIES`].
const OBSERVER_FIRST: usize = 9;

/// An in-memory trace: time plus [`QUANTITIES`] per joint (the observer
/// columns only when an observer runs). Columns are preallocated for the
/// whole run, so recording does not allocate.
#[derive(Debug, Clone)]
pub struct Trace {
    joint_names: Vec<String>,
    prismatic: Vec<bool>,
    gear: Vec<f64>,
    with_observer: bool,
    /// Time column, s.
    pub t: Vec<f64>,
    /// `columns[q][j]`: quantity `q` of [`QUANTITIES`] for joint `j`.
    pub columns: Vec<Vec<Vec<f64>>>,
    /// Contact columns, when the plant has an environment.
    pub contact: Option<ContactColumns>,
}

/// Contact quantities per sample (rapier plant with an `[environment]`),
/// written after the joint columns as `contact_force [N]`,
/// `contact_depth [m]`, `port_clearance [m]` and `port_force [N]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ContactColumns {
    /// Normal force of the tissue on the instrument, N.
    pub force: Vec<f64>,
    /// Penetration of the instrument into the tissue, m.
    pub depth: Vec<f64>,
    /// Signed gap between the instrument and the port wall, m (`inf` when
    /// farther than the hole radius, or without a port).
    pub port_clearance: Vec<f64>,
    /// Normal force of the port wall on the instrument, N.
    pub port_force: Vec<f64>,
}

impl ContactColumns {
    /// Appends one reading.
    pub fn push(&mut self, r: &flexjoint_rapier::ContactReading) {
        self.force.push(r.tissue_force);
        self.depth.push(r.tissue_depth);
        self.port_clearance.push(r.port_clearance);
        self.port_force.push(r.port_force);
    }
}

impl Trace {
    /// An empty trace with room for `samples` rows (at most
    /// [`PREALLOCATED_SAMPLES`]; it grows beyond).
    #[must_use]
    pub fn new(model: &Model, joints: &[JointParams], with_observer: bool, samples: usize) -> Self {
        let samples = samples.min(PREALLOCATED_SAMPLES);
        let n = model.dof();
        let nq = if with_observer {
            QUANTITIES.len()
        } else {
            OBSERVER_FIRST
        };
        Self {
            joint_names: model.joint_names().map(str::to_owned).collect(),
            prismatic: model
                .bodies()
                .iter()
                .map(|b| b.kind == JointKind::Prismatic)
                .collect(),
            gear: joints.iter().map(|j| j.gear_ratio).collect(),
            with_observer,
            t: Vec::with_capacity(samples),
            columns: (0..nq)
                .map(|_| (0..n).map(|_| Vec::with_capacity(samples)).collect())
                .collect(),
            contact: None,
        }
    }

    /// Adds the contact columns (with room for `samples` rows, at most
    /// [`PREALLOCATED_SAMPLES`]); they are filled by [`ContactColumns::push`],
    /// one reading per sample.
    pub fn enable_contact(&mut self, samples: usize) {
        let samples = samples.min(PREALLOCATED_SAMPLES);
        self.contact = Some(ContactColumns {
            force: Vec::with_capacity(samples),
            depth: Vec::with_capacity(samples),
            port_clearance: Vec::with_capacity(samples),
            port_force: Vec::with_capacity(samples),
        });
    }

    /// Joint names.
    #[must_use]
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// True when joint `j` is prismatic.
    #[must_use]
    pub fn is_prismatic(&self, j: usize) -> bool {
        self.prismatic.get(j).copied().unwrap_or(false)
    }

    /// Gear ratio `N` of joint `j`.
    #[must_use]
    pub fn gear_ratio(&self, j: usize) -> f64 {
        self.gear.get(j).copied().unwrap_or(1.0)
    }

    /// Number of recorded samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when nothing was recorded.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// True when observer columns are recorded.
    #[must_use]
    pub fn has_observer(&self) -> bool {
        self.with_observer
    }

    /// The column of quantity `name` for joint `j`.
    #[must_use]
    pub fn column(&self, name: &str, j: usize) -> Option<&[f64]> {
        let q = QUANTITIES.iter().position(|(n, _, _)| *n == name)?;
        self.columns.get(q).map(|c| c[j].as_slice())
    }

    /// Unit of quantity `name` for joint `j`.
    #[must_use]
    pub fn unit(&self, name: &str, j: usize) -> &'static str {
        QUANTITIES
            .iter()
            .find(|(n, _, _)| *n == name)
            .map_or("", |(_, r, p)| if self.prismatic[j] { p } else { r })
    }

    /// Number of recorded quantities per joint: [`QUANTITIES`], or the
    /// first nine without an observer.
    #[must_use]
    pub fn quantities(&self) -> usize {
        self.columns.len()
    }

    /// The CSV header line (without the line break): `t [s],q.q1 [rad],…`,
    /// one column per quantity and joint, then the contact columns when
    /// they are enabled.
    #[must_use]
    pub fn csv_header(&self) -> String {
        let mut header = String::from("t [s]");
        for (name, _, _) in QUANTITIES.iter().take(self.columns.len()) {
            for (j, joint) in self.joint_names.iter().enumerate() {
                header.push_str(&format!(",{name}.{joint} [{}]", self.unit(name, j)));
            }
        }
        if self.contact.is_some() {
            header
                .push_str(",contact_force [N],contact_depth [m],port_clearance [m],port_force [N]");
        }
        header
    }

    /// Writes the trace as CSV: the [`Trace::csv_header`] then one row per
    /// sample (time with six decimals, every value in `{:e}` notation, the
    /// shortest text that reads back as the same `f64`).
    ///
    /// # Errors
    /// I/O errors of the writer.
    pub fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        writeln!(w, "{}", self.csv_header())?;
        for k in 0..self.t.len() {
            write!(w, "{:.6}", self.t[k])?;
            for col in &self.columns {
                for c in col {
                    write!(w, ",{:e}", c[k])?;
                }
            }
            if let Some(c) = &self.contact {
                for col in [&c.force, &c.depth, &c.port_clearance, &c.port_force] {
                    write!(w, ",{:e}", col.get(k).copied().unwrap_or(f64::NAN))?;
                }
            }
            writeln!(w)?;
        }
        Ok(())
    }
}

/// Quantity `q` of [`QUANTITIES`] for joint `j` at sample `s`, with gear
/// ratio `n` (the deflection `θ/N − q` and its rate need it).
#[must_use]
pub fn quantity(s: &Sample<'_>, q: usize, j: usize, n: f64) -> f64 {
    let st = s.state;
    match q {
        0 => st.q[j],
        1 => s.reference.q[j],
        2 => st.qd[j],
        3 => s.reference.qd[j],
        4 => st.theta[j],
        5 => st.thetad[j],
        6 => s.tau[j],
        7 => st.theta[j] / n - st.q[j],
        8 => st.thetad[j] / n - st.qd[j],
        9 => s.estimate.q[j],
        10 => s.estimate.qd[j],
        11 => s.estimate.theta[j],
        12 => s.estimate.thetad[j],
        13 => s.estimate.sigma[j],
        14 => s.disturbance.map_or(0.0, |d| d[j]),
        _ => f64::NAN,
    }
}

impl Recorder for Trace {
    fn record(&mut self, s: &Sample<'_>) {
        self.t.push(s.t);
        for j in 0..self.joint_names.len() {
            let n = self.gear[j];
            for (q, col) in self.columns.iter_mut().enumerate() {
                col[j].push(quantity(s, q, j, n));
            }
        }
    }
}
