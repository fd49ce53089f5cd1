//! The Slotine–Li inertial-parameter regressor.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::error::check_len;
use crate::kinematics::velocities;
use crate::spatial::{Force, Motion, RigidInertia};
use crate::{Data, Model, ModelError};

/// Slotine–Li regressor `Y(q, q̇, q̇_r, q̈_r)` (size `dof × 10·dof`) with
///
/// ```text
/// Y π = M(q) q̈_r + C(q, q̇) q̇_r + G(q)
/// ```
///
/// for the standard inertial parameters π of [`Model::inertial_parameters`]
/// (10 per body, about the body frame) and the Coriolis matrix of
/// [`coriolis_matrix`](crate::coriolis_matrix). With `q̇_r = q̇` and
/// `q̈_r = q̈` it is the identification regressor of `τ = Y π` (paper
/// eq. 3, inertial and gravity part); with the reference velocity of the
/// adaptive law it is the `Y_s` of paper eq. (8) (Slotine & Li 1987).
///
/// Per body, `v_ri = v_rλ + S_i q̇_ri` and
/// `a_ri = a_rλ + S_i q̈_ri + v_i × S_i q̇_ri` (`a_r0 = −g`); the body force
/// `f_i = I_i a_ri + v_i ×* (I_i v_ri)` is linear in the body's parameters,
/// `f_i = K_i π_i`, evaluated in the body frame; then
/// `Y[j, 10 i..10 i + 10] = S_jᵀ K_i` for every ancestor `j` of `i`.
/// The result is also in [`Data::regressor`].
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
pub fn regressor<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    vr: &DVector<f64>,
    ar: &DVector<f64>,
) -> Result<&'a DMatrix<f64>, ModelError> {
    let n = model.dof();
    check_len("v_r", n, vr.len())?;
    check_len("a_r", n, ar.len())?;
    velocities(model, data, q, v)?;
    let a0 = Motion {
        w: Vector3::zeros(),
        v: -model.gravity(),
    };
    data.regressor.fill(0.0);
    for (i, b) in model.bodies().iter().enumerate() {
        let (vrp, arp) = match b.parent {
            Some(p) => (data.vr[p], data.a[p]),
            None => (Motion::zero(), a0),
        };
        data.vr[i] = vrp.axpy(vr[i], &data.s[i]);
        let sd = data.v[i].cross_motion(&data.s[i]);
        data.a[i] = arp.axpy(ar[i], &data.s[i]).axpy(vr[i], &sd);

        // motions in body-i coordinates
        let (r, p) = (data.rot[i], data.pos[i]);
        let to_local = |m: &Motion| Motion {
            w: r.tr_mul(&m.w),
            v: r.tr_mul(&(m.v + m.w.cross(&p))),
        };
        let (vl, vrl, arl) = (
            to_local(&data.v[i]),
            to_local(&data.vr[i]),
            to_local(&data.a[i]),
        );
        for k in 0..10 {
            let mut unit = [0.0; 10];
            unit[k] = 1.0;
            let ik = RigidInertia::from_parameters(&unit);
            let fl = ik
                .mul_motion(&arl)
                .add(&vl.cross_force(&ik.mul_motion(&vrl)));
            // back to world coordinates
            let fw = r * fl.f;
            let fk = Force {
                n: r * fl.n + p.cross(&fw),
                f: fw,
            };
            for j in model.ancestors(i) {
                data.regressor[(j, 10 * i + k)] = data.s[j].dot(&fk);
            }
        }
    }
    Ok(&data.regressor)
}
