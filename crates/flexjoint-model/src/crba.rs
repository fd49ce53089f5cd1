//! Composite-rigid-body algorithm for the joint-space mass matrix.

use nalgebra::{DMatrix, DVector};

use crate::kinematics::forward_kinematics;
use crate::{Data, Model, ModelError};

/// Mass matrix `M(q)` by the composite-rigid-body algorithm (Featherstone
/// 2008, §6.2, world-frame form): composite inertias `I^c_i = Σ_{k ∈ sub(i)}
/// I_k`, then `M_ij = M_ji = S_jᵀ I^c_i S_i` for every ancestor `j` of `i`.
/// Both triangles are filled. The result is also in [`Data::mass_matrix`].
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for a wrongly sized `q`.
pub fn crba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> Result<&'a DMatrix<f64>, ModelError> {
    forward_kinematics(model, data, q)?;
    let n = model.dof();
    data.ic.copy_from_slice(&data.iw);
    for i in (0..n).rev() {
        if let Some(p) = model.bodies()[i].parent {
            let ci = data.ic[i];
            data.ic[p] = data.ic[p].add(&ci);
        }
    }
    data.mass_matrix.fill(0.0);
    for i in 0..n {
        let f = data.ic[i].mul_motion(&data.s[i]);
        for j in model.ancestors(i) {
            let m = data.s[j].dot(&f);
            data.mass_matrix[(i, j)] = m;
            data.mass_matrix[(j, i)] = m;
        }
    }
    Ok(&data.mass_matrix)
}
