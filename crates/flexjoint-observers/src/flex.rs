//! The observer's model of the robot: paper eq. (1) in reduced coordinates.

use flexjoint_core::{Error, Estimate, JointParams};
use flexjoint_model::{mass_matrix_and_bias, Data, Model, Robot};
use nalgebra::{DMatrix, DVector};

use crate::linalg::cholesky_solve_in_place;

/// Where each quantity sits in a reduced state vector
/// `x = (q [n], q̇ [n], θ_e [m], θ̇_e [m])`, `e` the `m` elastic joints.
/// A rigid joint has no motor states: `θ = N q`, `θ̇ = N q̇`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    n: usize,
    /// Joint of each elastic slot.
    elastic: Vec<usize>,
    /// Elastic slot of each joint.
    slot: Vec<Option<usize>>,
}

impl Layout {
    /// The layout of `joints`.
    #[must_use]
    pub fn new(joints: &[JointParams]) -> Self {
        let mut elastic = Vec::new();
        let slot = joints
            .iter()
            .enumerate()
            .map(|(i, j)| {
                j.is_elastic().then(|| {
                    elastic.push(i);
                    elastic.len() - 1
                })
            })
            .collect();
        Self {
            n: joints.len(),
            elastic,
            slot,
        }
    }

    /// Number of joints `n`.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.n
    }

    /// Number of elastic joints `m`.
    #[must_use]
    pub fn elastic(&self) -> usize {
        self.elastic.len()
    }

    /// The joints that are elastic, in slot order.
    #[must_use]
    pub fn elastic_joints(&self) -> &[usize] {
        &self.elastic
    }

    /// Elastic slot of joint `i`, `None` for a rigid joint.
    #[must_use]
    pub fn slot(&self, i: usize) -> Option<usize> {
        self.slot[i]
    }

    /// State dimension `2n + 2m`.
    #[must_use]
    pub fn dim(&self) -> usize {
        2 * self.n + 2 * self.elastic.len()
    }

    /// Number of measured positions `n + m` (`q` and the elastic `θ`).
    #[must_use]
    pub fn outputs(&self) -> usize {
        self.n + self.elastic.len()
    }

    /// State index of measured position `p` (`p < n`: link `p`; otherwise
    /// the motor of elastic slot `p − n`).
    #[must_use]
    pub fn position_index(&self, p: usize) -> usize {
        if p < self.n {
            p
        } else {
            2 * self.n + (p - self.n)
        }
    }

    /// State index of the velocity of measured position `p`.
    #[must_use]
    pub fn velocity_index(&self, p: usize) -> usize {
        if p < self.n {
            self.n + p
        } else {
            2 * self.n + self.elastic.len() + (p - self.n)
        }
    }

    /// Packs an estimate into a reduced state.
    pub fn pack(&self, e: &Estimate, x: &mut [f64]) {
        let (n, m) = (self.n, self.elastic.len());
        for i in 0..n {
            x[i] = e.q[i];
            x[n + i] = e.qd[i];
        }
        for (s, &i) in self.elastic.iter().enumerate() {
            x[2 * n + s] = e.theta[i];
            x[2 * n + m + s] = e.thetad[i];
        }
    }

    /// Unpacks a reduced state into an estimate (σ̂ untouched); rigid
    /// joints get `θ̂ = N q̂`, `θ̂̇ = N q̂̇` from `ratio`.
    pub fn unpack(&self, x: &[f64], ratio: &[f64], e: &mut Estimate) {
        let (n, m) = (self.n, self.elastic.len());
        for i in 0..n {
            e.q[i] = x[i];
            e.qd[i] = x[n + i];
            match self.slot[i] {
                Some(s) => {
                    e.theta[i] = x[2 * n + s];
                    e.thetad[i] = x[2 * n + m + s];
                }
                None => {
                    e.theta[i] = ratio[i] * x[i];
                    e.thetad[i] = ratio[i] * x[n + i];
                }
            }
        }
    }
}

/// The flexible-joint model an observer believes, paper eq. (1), with a
/// motor-side disturbance `σ`:
///
/// ```text
/// M(q) q̈ + C(q, q̇) q̇ + G(q) + F(q̇) = K (θ/N − q)
/// J θ̈ + B θ̇ + K (θ/N − q)/N = τ + σ
/// ```
///
/// and for a rigid joint (`θ = N q`) the motor equation times `N` added to
/// the link equation: `(M + N² J) q̈ = N (τ + σ) − N² B q̇ − F − C q̇ − G`.
/// One evaluation costs one `mass_matrix_and_bias` and an `n × n`
/// Cholesky solve, and allocates nothing.
#[derive(Debug, Clone)]
pub struct FlexModel {
    robot: Robot,
    data: Data,
    ratio: Vec<f64>,
    layout: Layout,
    m: DMatrix<f64>,
    rhs: DVector<f64>,
    q: DVector<f64>,
    qd: DVector<f64>,
}

impl FlexModel {
    /// The model of `robot` (its rigid-body model and per-joint data; the
    /// robot is cloned once).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for a wrong number of joints,
    /// [`Error::InvalidParameter`] for invalid joint data.
    pub fn new(robot: &Robot) -> Result<Self, Error> {
        let n = robot.model.dof();
        Error::check_len("observer model joints", n, robot.joints.len())?;
        for (j, name) in robot.joints.iter().zip(robot.model.joint_names()) {
            j.validate(name)?;
        }
        let layout = Layout::new(&robot.joints);
        Ok(Self {
            data: Data::new(&robot.model),
            ratio: robot.joints.iter().map(|j| j.gear_ratio).collect(),
            robot: robot.clone(),
            layout,
            m: DMatrix::zeros(n, n),
            rhs: DVector::zeros(n),
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
        })
    }

    /// The state layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The robot the model describes.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The rigid-body model.
    #[must_use]
    pub fn model(&self) -> &Model {
        &self.robot.model
    }

    /// Joint data.
    #[must_use]
    pub fn joints(&self) -> &[JointParams] {
        &self.robot.joints
    }

    /// Gear ratios per joint.
    #[must_use]
    pub fn ratios(&self) -> &[f64] {
        &self.ratio
    }

    /// `ẋ = f(x, τ, σ)` for the reduced state `x` into `dx`; `false` when the
    /// mass matrix is not positive definite at `x` or the result is not
    /// finite.
    pub fn derivative(
        &mut self,
        x: &[f64],
        tau: &DVector<f64>,
        sigma: &[f64],
        dx: &mut [f64],
    ) -> bool {
        let n = self.layout.n;
        let m = self.layout.elastic();
        for i in 0..n {
            self.q[i] = x[i];
            self.qd[i] = x[n + i];
        }
        if mass_matrix_and_bias(&self.robot.model, &mut self.data, &self.q, &self.qd).is_err() {
            return false;
        }
        self.m.copy_from(self.data.mass_matrix());
        let bias = self.data.tau();
        for (i, jp) in self.robot.joints.iter().enumerate() {
            let v = x[n + i];
            let mut r = -bias[i] - jp.friction.force(v);
            let u = tau[i] + sigma[i];
            // the layout gives every elastic joint a slot, and only those
            match self.layout.slot[i] {
                Some(s) => {
                    let tk = jp.spring(x[i], x[2 * n + s]);
                    r += tk;
                    dx[2 * n + s] = x[2 * n + m + s];
                    dx[2 * n + m + s] = jp.motor_acceleration(u, x[2 * n + m + s], tk);
                }
                None => {
                    self.m[(i, i)] += jp.reflected_inertia();
                    r += jp.rigid_drive(u, v);
                }
            }
            self.rhs[i] = r;
        }
        if !cholesky_solve_in_place(&mut self.m, &mut self.rhs) {
            return false;
        }
        for i in 0..n {
            dx[i] = x[n + i];
            dx[n + i] = self.rhs[i];
        }
        dx.iter().take(self.layout.dim()).all(|v| v.is_finite())
    }
}
