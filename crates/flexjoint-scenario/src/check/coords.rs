//! Reduced coordinates of the check: the observers' [`Layout`] with the
//! gear ratios that fill in the motor states of rigid joints.

use flexjoint_core::{FlexState, JointParams, Measurement};
use flexjoint_observers::Layout;
use nalgebra::{DMatrix, DVector};

/// Reduced state layout `[q (n), q̇ (n), θ_e (m), θ̇_e (m)]` with `e` the
/// elastic joints; rigid joints have `θ = N q`, `θ̇ = N q̇`.
#[derive(Debug, Clone)]
pub(super) struct Coords {
    pub layout: Layout,
    pub ratio: Vec<f64>,
}

impl Coords {
    pub fn new(joints: &[JointParams]) -> Self {
        Self {
            layout: Layout::new(joints),
            ratio: joints.iter().map(|j| j.gear_ratio).collect(),
        }
    }

    /// Number of joints `n`.
    pub fn n(&self) -> usize {
        self.layout.dof()
    }

    /// Number of elastic joints `m`.
    pub fn m(&self) -> usize {
        self.layout.elastic()
    }

    pub fn dim(&self) -> usize {
        self.layout.dim()
    }

    /// Number of measured positions `(q, θ_e)`.
    pub fn npos(&self) -> usize {
        self.layout.outputs()
    }

    /// Reduced index of measured position `p`.
    pub fn pos_index(&self, p: usize) -> usize {
        self.layout.position_index(p)
    }

    pub fn pack(&self, s: &FlexState) -> DVector<f64> {
        let mut x = DVector::zeros(self.dim());
        self.layout.pack_state(s, x.as_mut_slice());
        x
    }

    pub fn to_state(&self, x: &DVector<f64>, s: &mut FlexState) {
        self.layout.unpack_state(x.as_slice(), &self.ratio, s);
    }

    /// Measurement of the reduced positions `(q, θ_e)` (rigid: `θ = N q`).
    pub fn to_measurement(&self, p: &DVector<f64>, y: &mut Measurement) {
        self.layout.unpack_positions(p.as_slice(), &self.ratio, y);
    }

    pub fn positions(&self, x: &DVector<f64>) -> DVector<f64> {
        DVector::from_fn(self.npos(), |p, _| x[self.pos_index(p)])
    }

    /// Floor of the finite-difference scale of reduced component `k`: 0.1
    /// for link states, `0.1 max(|N|, 1)` for motor states.
    pub fn scale_floor(&self, k: usize) -> f64 {
        if k < 2 * self.n() {
            0.1
        } else {
            0.1 * self.ratio[self.layout.joint_of(k)].abs().max(1.0)
        }
    }

    /// Position selector `P` (npos × dim): `P x = (q, θ_e)`.
    pub fn pos_selector(&self) -> DMatrix<f64> {
        self.layout.position_selector()
    }

    /// Velocity selector `V` (npos × dim): `V x = (q̇, θ̇_e)`.
    pub fn vel_selector(&self) -> DMatrix<f64> {
        self.layout.velocity_selector()
    }
}
