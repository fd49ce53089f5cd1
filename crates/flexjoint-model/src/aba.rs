//! Articulated-body algorithm: forward dynamics in O(n).

use nalgebra::{DVector, Vector6};

use crate::data::{body_and_parent, body_and_parent_mut};
use crate::error::check_len;
use crate::kinematics::{joint_sin_cos, place_all, world_inertia};
use crate::rnea::base_acceleration;
use crate::spatial::Motion;
use crate::{Data, Model, ModelError};

/// Forward dynamics `q̈ = (M(q) + diag(a))⁻¹ (τ − C(q, q̇) q̇ − G(q))` by the
/// articulated-body algorithm (Featherstone 2008, §7.3, in world
/// coordinates), in O(n) operations; `a` is a per-joint armature (for a
/// rigid geared drive, the reflected motor inertia `N² J`; zero for none).
/// The result is also in [`Data::ddq`].
///
/// 1. Outwards: `v_i = v_λ + S_i q̇_i`, `c_i = v_λ × S_i q̇_i`,
///    `I^A_i = I_i`, `p^A_i = v_i ×* I_i v_i`.
/// 2. Inwards: `U_i = I^A_i S_i`, `D_i = S_iᵀ U_i + a_i`,
///    `u_i = τ_i − S_iᵀ p^A_i`; the parent receives
///    `I^a = I^A_i − U_i U_iᵀ / D_i` and `p^a = p^A_i + I^a c_i + U_i u_i / D_i`
///    (in world coordinates no transform is needed).
/// 3. Outwards: `a'_i = a_λ + c_i` (with gravity as the base acceleration
///    `a_0 = [0; −g]`), `q̈_i = (u_i − U_iᵀ a'_i) / D_i`,
///    `a_i = a'_i + S_i q̈_i`.
///
/// The mass matrix is never formed, so a workspace for thousands of joints
/// costs O(n) here; [`crba`](crate::crba) with a Cholesky solve is O(n³)
/// and faster only for small trees (docs/benchmarks.md).
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs;
/// [`ModelError::Invalid`] naming the joint when its articulated inertia
/// about its axis `D_i` is not positive (a massless subtree without
/// armature), so that `M + diag(a)` is singular.
pub fn aba<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
    armature: &DVector<f64>,
) -> Result<&'a DVector<f64>, ModelError> {
    let n = model.dof();
    check_len("q", n, q.len())?;
    check_len("v", n, v.len())?;
    check_len("tau", n, tau.len())?;
    check_len("armature", n, armature.len())?;
    joint_sin_cos(model, data, q);
    place_all(model, data, q);
    let cache = model.cache();
    for (i, c) in cache.iter().enumerate() {
        let (b, parent) = body_and_parent(&mut data.bodies, i, c.parent);
        let dv = b.s.scale(v[i]);
        let (vel, bias_acc) = match parent {
            None => (dv, Motion::zero()),
            Some(p) => (p.v.add(&dv), p.v.cross_motion(&dv)),
        };
        b.v = vel;
        let inertia = world_inertia(c, &b.rot, &b.pos).0;
        let ab = &mut data.articulated[i];
        ab.inertia = inertia.to_matrix();
        ab.bias = vel.cross_force(&inertia.mul_motion(&vel)).to_vector();
        ab.c = bias_acc.to_vector();
    }
    for (i, c) in cache.iter().enumerate().rev() {
        let s = data.bodies[i].s.to_vector();
        let (ab, parent) = body_and_parent_mut(&mut data.articulated, i, c.parent);
        ab.u = ab.inertia * s;
        ab.d = s.dot(&ab.u) + armature[i];
        ab.torque = tau[i] - s.dot(&ab.bias);
        if !(ab.d > 0.0 && ab.d.is_finite()) {
            return Err(ModelError::Invalid {
                path: "<model>".to_owned(),
                element: format!("joint '{}'", model.bodies()[i].joint),
                message: format!(
                    "no inertia about its axis (articulated inertia {} kg·m² or kg): \
                     its subtree is massless and it has no armature",
                    ab.d
                ),
            });
        }
        if let Some(p) = parent {
            let ia = ab.inertia - ab.u * ab.u.transpose() / ab.d;
            p.bias += ab.bias + ia * ab.c + ab.u * (ab.torque / ab.d);
            p.inertia += ia;
        }
    }
    let a0 = base_acceleration(model).to_vector();
    for (i, c) in cache.iter().enumerate() {
        let (b, parent) = body_and_parent(&mut data.bodies, i, c.parent);
        let ab = &data.articulated[i];
        let a_parent = parent.map_or(a0, |p| p.a.to_vector());
        let a = a_parent + ab.c;
        let qdd = (ab.torque - ab.u.dot(&a)) / ab.d;
        b.a = motion(&(a + b.s.to_vector() * qdd));
        data.ddq[i] = qdd;
    }
    Ok(&data.ddq)
}

fn motion(x: &Vector6<f64>) -> Motion {
    Motion {
        w: x.fixed_rows::<3>(0).into_owned(),
        v: x.fixed_rows::<3>(3).into_owned(),
    }
}
