//! Recursive Newton–Euler inverse dynamics and the gravity vector.

use nalgebra::DVector;

use crate::error::check_len;
use crate::kinematics::velocities;
use crate::spatial::Motion;
use crate::{Data, Model, ModelError};

/// Inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + G(q)` by the recursive
/// Newton–Euler algorithm (Featherstone 2008, §5.3, in world coordinates).
///
/// Forward pass: `v_i = v_λ + S_i q̇_i`, `a_i = a_λ + S_i q̈_i + v_i × S_i q̇_i`
/// with `a_0 = −g` (gravity as a fictitious base acceleration);
/// `f_i = I_i a_i + v_i ×* I_i v_i`. Backward pass: `τ_i = S_iᵀ f_i`,
/// `f_λ += f_i`. The result is also in [`Data::tau`].
///
/// # Errors
/// [`ModelError::DimensionMismatch`] when `q`, `v` or `a` does not have `dof`
/// entries.
pub fn rnea<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> Result<&'a DVector<f64>, ModelError> {
    check_len("a", model.dof(), a.len())?;
    velocities(model, data, q, v)?;
    let a0 = Motion {
        w: nalgebra::Vector3::zeros(),
        v: -model.gravity(),
    };
    for (i, b) in model.bodies().iter().enumerate() {
        let ap = b.parent.map_or(a0, |p| data.a[p]);
        let sd = data.v[i].cross_motion(&data.s[i]);
        data.a[i] = ap.axpy(a[i], &data.s[i]).axpy(v[i], &sd);
        let h = data.iw[i].mul_motion(&data.v[i]);
        data.f[i] = data.iw[i]
            .mul_motion(&data.a[i])
            .add(&data.v[i].cross_force(&h));
    }
    backward(model, data);
    Ok(&data.tau)
}

/// `C(q, q̇) q̇ + G(q)` into `data.tau` (RNEA with `q̈ = 0`).
pub(crate) fn bias_forces(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<(), ModelError> {
    velocities(model, data, q, v)?;
    let a0 = Motion {
        w: nalgebra::Vector3::zeros(),
        v: -model.gravity(),
    };
    for (i, b) in model.bodies().iter().enumerate() {
        let ap = b.parent.map_or(a0, |p| data.a[p]);
        let sd = data.v[i].cross_motion(&data.s[i]);
        data.a[i] = ap.axpy(v[i], &sd);
        let h = data.iw[i].mul_motion(&data.v[i]);
        data.f[i] = data.iw[i]
            .mul_motion(&data.a[i])
            .add(&data.v[i].cross_force(&h));
    }
    backward(model, data);
    Ok(())
}

/// `τ_i = S_iᵀ f_i` with the forces accumulated from the leaves.
fn backward(model: &Model, data: &mut Data) {
    for i in (0..model.dof()).rev() {
        data.tau[i] = data.s[i].dot(&data.f[i]);
        if let Some(p) = model.bodies()[i].parent {
            let fi = data.f[i];
            data.f[p] = data.f[p].add(&fi);
        }
    }
}

/// Gravity vector `G(q) = ∂U/∂q`, the torques that hold the robot still;
/// RNEA with `q̇ = q̈ = 0`. The result is also in [`Data::gravity`].
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for a wrongly sized `q`.
pub fn gravity<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> Result<&'a DVector<f64>, ModelError> {
    crate::kinematics::forward_kinematics(model, data, q)?;
    let a0 = Motion {
        w: nalgebra::Vector3::zeros(),
        v: -model.gravity(),
    };
    for i in 0..model.dof() {
        data.f[i] = data.iw[i].mul_motion(&a0);
    }
    backward(model, data);
    data.gravity.copy_from(&data.tau);
    Ok(&data.gravity)
}
