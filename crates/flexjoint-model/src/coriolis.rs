//! A Coriolis matrix with `Ṁ − 2C` skew-symmetric.

use nalgebra::{DMatrix, DVector, Matrix6, Vector6};

use crate::kinematics::velocities;
use crate::{Data, Model, ModelError};

/// Coriolis and centripetal matrix `C(q, q̇)` such that `C q̇` is the
/// velocity-product term of the dynamics and `Ṁ = C + Cᵀ`, i.e. `Ṁ − 2C` is
/// skew-symmetric (the property the passivity-based and adaptive laws use,
/// Slotine & Li 1987).
///
/// With body Jacobians `J_i` (world frame), `M = Σ J_iᵀ I_i J_i` and
/// `İ_i = v_i ×* I_i − I_i v_i ×`, the choice
/// `C = Σ_i J_iᵀ (I_i J̇_i + (v_i ×* I_i) J_i)` satisfies both: `C q̇` is the
/// RNEA bias `Σ J_iᵀ (I_i J̇_i q̇ + v_i ×* I_i v_i)` and
/// `C + Cᵀ = Σ (J̇_iᵀ I_i J_i + J_iᵀ İ_i J_i + J_iᵀ I_i J̇_i) = Ṁ`
/// (the same factorisation as Pinocchio's `computeCoriolisMatrix`; see
/// Echeandia & Wensing 2021). With `Ṡ_j = v_j × S_j`, composite sums
/// `I^c_j = Σ_{sub(j)} I_i` and `B^c_j = Σ_{sub(j)} v_i ×* I_i`:
///
/// - `C_kj = S_kᵀ (I^c_j Ṡ_j + B^c_j S_j)` for `k` an ancestor of `j` or `j` itself,
/// - `C_kj = S_kᵀ (I^c_k Ṡ_j + B^c_k S_j)` for `j` a strict ancestor of `k`,
/// - zero otherwise.
///
/// The result is also in [`Data::coriolis`].
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
pub fn coriolis_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<&'a DMatrix<f64>, ModelError> {
    velocities(model, data, q, v)?;
    let n = model.dof();
    for i in 0..n {
        data.sdot[i] = data.v[i].cross_motion(&data.s[i]);
        let im = data.iw[i].to_matrix();
        data.bc[i] = data.v[i].cross_force_matrix() * im;
        data.icm[i] = im;
    }
    for i in (0..n).rev() {
        if let Some(p) = model.bodies()[i].parent {
            let (ci, bi) = (data.icm[i], data.bc[i]);
            data.icm[p] += ci;
            data.bc[p] += bi;
        }
    }
    data.coriolis.fill(0.0);
    for j in 0..n {
        let sj = data.s[j].to_vector();
        let sdj = data.sdot[j].to_vector();
        // column j above and on the diagonal
        let fj: Vector6<f64> = data.icm[j] * sdj + data.bc[j] * sj;
        for k in model.ancestors(j) {
            data.coriolis[(k, j)] = data.s[k].to_vector().dot(&fj);
        }
        // row j left of the diagonal: C_jk for k strict ancestor of j
        let gj: Vector6<f64> = data.icm[j] * sj;
        let hj: Vector6<f64> = tr_mul(&data.bc[j], &sj);
        for k in model.ancestors(j).skip(1) {
            let sk = data.s[k].to_vector();
            let sdk = data.sdot[k].to_vector();
            data.coriolis[(j, k)] = gj.dot(&sdk) + hj.dot(&sk);
        }
    }
    Ok(&data.coriolis)
}

#[inline]
fn tr_mul(m: &Matrix6<f64>, x: &Vector6<f64>) -> Vector6<f64> {
    m.tr_mul(x)
}
