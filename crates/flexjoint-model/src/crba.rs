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
    composite_mass_matrix(model, data);
    Ok(&data.mass_matrix)
}

/// Mass matrix from the world inertias already in `data`.
pub(crate) fn composite_mass_matrix(model: &Model, data: &mut Data) {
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
}

/// The two terms a forward-dynamics step needs, with one kinematics pass:
/// the mass matrix `M(q)` (into [`Data::mass_matrix`]) and the bias
/// `C(q, q̇) q̇ + G(q)` (into [`Data::tau`]); cheaper than [`crba`] and
/// [`rnea`](crate::rnea) with `q̈ = 0` called separately.
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
pub fn mass_matrix_and_bias(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<(), ModelError> {
    crate::rnea::bias_forces(model, data, q, v)?;
    composite_mass_matrix(model, data);
    Ok(())
}
