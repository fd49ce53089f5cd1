//! Forward kinematics and energies.

use nalgebra::DVector;

use crate::error::check_len;
use crate::spatial::{parallel_axis, Motion, RigidInertia};
use crate::{Data, JointKind, Model, ModelError};

/// Places every body in the world frame for the joint positions `q` and
/// computes the world-frame motion subspaces `S_i` and body inertias.
///
/// Body `i` with parent `λ`: `R_i = R_λ E_i Rot(a_i, q_i)` and
/// `p_i = p_λ + R_λ r_i` (+ `R_λ E_i a_i q_i` for a prismatic joint), where
/// `(E_i, r_i)` is the joint placement and `a_i` the axis in the joint frame.
/// With the world axis `â = R_λ E_i a_i` and joint origin `o`, the motion
/// subspace is `S = [â; o × â]` (revolute) or `[0; â]` (prismatic)
/// (Featherstone 2008, §2.9 and §4.4, world-frame form).
///
/// # Errors
/// [`ModelError::DimensionMismatch`] when `q` does not have `dof` entries.
pub fn forward_kinematics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
) -> Result<(), ModelError> {
    check_len("q", model.dof(), q.len())?;
    let cache = model.cache();
    for (i, b) in model.bodies().iter().enumerate() {
        let c = &cache[i];
        // joint frame relative to the parent body: E·Rot(a, q) (revolute) or E
        let (local_rot, local_pos) = match b.kind {
            JointKind::Revolute => {
                let (s, co) = q[i].sin_cos();
                (
                    b.placement_rotation + c.ek * s + c.ek2 * (1.0 - co),
                    b.placement_translation,
                )
            }
            JointKind::Prismatic => (
                b.placement_rotation,
                b.placement_translation + c.axis_parent * q[i],
            ),
        };
        let (rot, pos, origin, axis_w) = match b.parent {
            Some(p) => {
                let (rp, pp) = (data.rot[p], data.pos[p]);
                (
                    rp * local_rot,
                    pp + rp * local_pos,
                    pp + rp * b.placement_translation,
                    rp * c.axis_parent,
                )
            }
            None => (local_rot, local_pos, b.placement_translation, c.axis_parent),
        };
        data.rot[i] = rot;
        data.pos[i] = pos;
        data.s[i] = match b.kind {
            JointKind::Revolute => Motion {
                w: axis_w,
                v: origin.cross(&axis_w),
            },
            JointKind::Prismatic => Motion {
                w: nalgebra::Vector3::zeros(),
                v: axis_w,
            },
        };
        // world inertia from the centre-of-mass form:
        // c_w = p + R c, Ī_w = R I_c Rᵀ + m (|c_w|² 1 − c_w c_wᵀ)
        let m = b.inertia.mass;
        let cw = pos + rot * c.com;
        let icw = rot * c.i_c * rot.transpose();
        data.iw[i] = RigidInertia {
            mass: m,
            h: cw * m,
            i_o: icw + parallel_axis(m, &cw),
        };
    }
    Ok(())
}

/// Forward kinematics and body velocities `v_i = v_λ + S_i q̇_i`.
pub(crate) fn velocities(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<(), ModelError> {
    check_len("v", model.dof(), v.len())?;
    forward_kinematics(model, data, q)?;
    for (i, b) in model.bodies().iter().enumerate() {
        let vp = b.parent.map_or_else(Motion::zero, |p| data.v[p]);
        data.v[i] = vp.axpy(v[i], &data.s[i]);
    }
    Ok(())
}

/// Kinetic energy `T = ½ q̇ᵀ M(q) q̇ = ½ Σ v_iᵀ I_i v_i` of the links.
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
pub fn kinetic_energy(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<f64, ModelError> {
    velocities(model, data, q, v)?;
    let mut t = 0.0;
    for i in 0..model.dof() {
        t += 0.5 * data.v[i].dot(&data.iw[i].mul_motion(&data.v[i]));
    }
    Ok(t)
}

/// Gravitational potential energy `U(q) = −Σ m_i gᵀ c_i` of the links, zero
/// with every centre of mass at the root origin; `G(q) = ∂U/∂q`.
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for a wrongly sized `q`.
pub fn potential_energy(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
) -> Result<f64, ModelError> {
    forward_kinematics(model, data, q)?;
    let g = model.gravity();
    Ok(-data.iw.iter().map(|iw| g.dot(&iw.h)).sum::<f64>())
}
