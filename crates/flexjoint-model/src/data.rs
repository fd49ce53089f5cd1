//! The preallocated workspace of the dynamics algorithms.

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Vector3};

use crate::spatial::{Force, Motion, RigidInertia};
use crate::Model;

/// Scratch memory and results of the dynamics algorithms for one [`Model`],
/// sized once by [`Data::new`]. The algorithms write into it and never
/// allocate (Pinocchio's `Data`).
///
/// Results are read through the accessors, or through the references the
/// algorithms return.
#[derive(Debug, Clone)]
pub struct Data {
    /// Body orientations in the world frame.
    pub(crate) rot: Vec<Matrix3<f64>>,
    /// Body-frame origins in the world frame.
    pub(crate) pos: Vec<Vector3<f64>>,
    /// Joint motion subspaces in world coordinates.
    pub(crate) s: Vec<Motion>,
    /// Body inertias in world coordinates.
    pub(crate) iw: Vec<RigidInertia>,
    /// Composite (subtree) inertias.
    pub(crate) ic: Vec<RigidInertia>,
    /// Body velocities.
    pub(crate) v: Vec<Motion>,
    /// Body accelerations (or reference accelerations).
    pub(crate) a: Vec<Motion>,
    /// Reference velocities of the Slotine–Li regressor.
    pub(crate) vr: Vec<Motion>,
    /// Body forces.
    pub(crate) f: Vec<Force>,
    /// Time derivative of the motion subspaces, v_i × S_i.
    pub(crate) sdot: Vec<Motion>,
    /// Composite 6×6 inertias for the Coriolis matrix.
    pub(crate) icm: Vec<Matrix6<f64>>,
    /// Composite `Σ v_i ×* I_i` for the Coriolis matrix.
    pub(crate) bc: Vec<Matrix6<f64>>,
    pub(crate) tau: DVector<f64>,
    pub(crate) gravity: DVector<f64>,
    pub(crate) mass_matrix: DMatrix<f64>,
    pub(crate) coriolis: DMatrix<f64>,
    pub(crate) regressor: DMatrix<f64>,
    pub(crate) base_regressor: DMatrix<f64>,
}

impl Data {
    /// Allocates a workspace for `model`.
    #[must_use]
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            rot: vec![Matrix3::identity(); n],
            pos: vec![Vector3::zeros(); n],
            s: vec![Motion::zero(); n],
            iw: vec![RigidInertia::zero(); n],
            ic: vec![RigidInertia::zero(); n],
            v: vec![Motion::zero(); n],
            a: vec![Motion::zero(); n],
            vr: vec![Motion::zero(); n],
            f: vec![Force::zero(); n],
            sdot: vec![Motion::zero(); n],
            icm: vec![Matrix6::zeros(); n],
            bc: vec![Matrix6::zeros(); n],
            tau: DVector::zeros(n),
            gravity: DVector::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            coriolis: DMatrix::zeros(n, n),
            regressor: DMatrix::zeros(n, 10 * n),
            base_regressor: DMatrix::zeros(n, 0),
        }
    }

    /// Number of joints the workspace was sized for.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.tau.len()
    }

    /// Joint torques of the last [`rnea`](crate::rnea) call.
    #[must_use]
    pub fn tau(&self) -> &DVector<f64> {
        &self.tau
    }

    /// Gravity vector of the last [`gravity`](crate::gravity) call.
    #[must_use]
    pub fn gravity(&self) -> &DVector<f64> {
        &self.gravity
    }

    /// Mass matrix of the last [`crba`](crate::crba) call (both triangles).
    #[must_use]
    pub fn mass_matrix(&self) -> &DMatrix<f64> {
        &self.mass_matrix
    }

    /// Coriolis matrix of the last [`coriolis_matrix`](crate::coriolis_matrix) call.
    #[must_use]
    pub fn coriolis(&self) -> &DMatrix<f64> {
        &self.coriolis
    }

    /// Regressor of the last [`regressor`](crate::regressor) call.
    #[must_use]
    pub fn regressor(&self) -> &DMatrix<f64> {
        &self.regressor
    }

    /// World orientation of body `i` after the last kinematics update.
    #[must_use]
    pub fn body_rotation(&self, i: usize) -> &Matrix3<f64> {
        &self.rot[i]
    }

    /// World position of body `i`'s frame origin after the last kinematics update.
    #[must_use]
    pub fn body_position(&self, i: usize) -> &Vector3<f64> {
        &self.pos[i]
    }
}
