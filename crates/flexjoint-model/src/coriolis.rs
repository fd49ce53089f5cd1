//! A Coriolis matrix with `Ṁ − 2C` skew-symmetric.

use nalgebra::{DMatrix, DVector, Matrix3};

use crate::data::{body_and_parent_mut, CrossInertia};
use crate::kinematics::velocities;
use crate::spatial::{mul3, tr_mul3, Force, Motion, RigidInertia};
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
/// The 6×6 matrices `B^c_j` are kept in 3×3 blocks: with `v = [ω; u]` and
/// `I = (m, h, Ī)`, `v ×* I = [[ω×Ī − u×h×, P + m u×], [−P, m ω×]]`,
/// `P = ω×h×` (`x×` the cross-product matrix of `x`).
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
    for (b, x) in data.bodies.iter_mut().zip(data.cross_inertia.iter_mut()) {
        b.sdot = b.v.cross_motion(&b.s);
        b.composite = b.inertia;
        *x = cross_inertia(&b.v, &b.inertia);
    }
    for (i, c) in model.cache().iter().enumerate().rev() {
        let (b, parent) = body_and_parent_mut(&mut data.bodies, i, c.parent);
        if let Some(p) = parent {
            p.composite = p.composite.add(&b.composite);
            let xi = data.cross_inertia[i];
            let xp = &mut data.cross_inertia[c.parent];
            xp.b11 += xi.b11;
            xp.p += xi.p;
            xp.mu += xi.mu;
            xp.mw += xi.mw;
        }
    }
    let cache = model.cache();
    if data.coriolis.shape() != (n, n) {
        data.coriolis = nalgebra::DMatrix::zeros(n, n); // sized on first use
    }
    let cm = data.coriolis.as_mut_slice();
    cm.fill(0.0);
    for j in 0..n {
        let (bodies, bj, xj) = (&data.bodies, &data.bodies[j], &data.cross_inertia[j]);
        // column j above and on the diagonal: C_kj = S_k · (I^c_j Ṡ_j + B^c_j S_j)
        let fj = bj
            .composite
            .mul_motion(&bj.sdot)
            .add(&cross_inertia_mul(xj, &bj.s));
        cm[j + n * j] = bj.s.dot(&fj);
        // row j left of the diagonal: C_jk = (I^c_j S_j) · Ṡ_k + (B^cᵀ_j S_j) · S_k
        let gj = bj.composite.mul_motion(&bj.s);
        let hj = cross_inertia_tr_mul(xj, &bj.s);
        let mut k = cache[j].parent;
        while let Some(bk) = bodies[..j].get(k) {
            cm[k + n * j] = bk.s.dot(&fj);
            cm[j + n * k] = bk.sdot.dot(&gj) + bk.s.dot(&hj);
            k = cache[k].parent;
        }
    }
    Ok(&data.coriolis)
}

/// `v ×* I` in the blocks of [`CrossInertia`].
#[inline(always)]
fn cross_inertia(v: &Motion, i: &RigidInertia) -> CrossInertia {
    let (w, u, h) = (&v.w, &v.v, &i.h);
    // [x]×[y]× = y xᵀ − (x·y) 1
    let cross2 = |x: &nalgebra::Vector3<f64>| h * x.transpose() - Matrix3::identity() * x.dot(h);
    let wi = Matrix3::from_columns(&[
        w.cross(&i.i_o.column(0).into_owned()),
        w.cross(&i.i_o.column(1).into_owned()),
        w.cross(&i.i_o.column(2).into_owned()),
    ]);
    CrossInertia {
        b11: wi - cross2(u),
        p: cross2(w),
        mu: u * i.mass,
        mw: w * i.mass,
    }
}

/// `B s` for `B` in blocks: `[B₁₁ s_ω + P s_u + μ_u × s_u; −P s_ω + μ_ω × s_u]`.
#[inline(always)]
fn cross_inertia_mul(x: &CrossInertia, s: &Motion) -> Force {
    Force {
        n: mul3(&x.b11, &s.w) + mul3(&x.p, &s.v) + x.mu.cross(&s.v),
        f: x.mw.cross(&s.v) - mul3(&x.p, &s.w),
    }
}

/// `Bᵀ s` for `B` in blocks:
/// `[B₁₁ᵀ s_ω − Pᵀ s_u; Pᵀ s_ω − μ_u × s_ω − μ_ω × s_u]`, as a force
/// (to be paired with motions).
#[inline(always)]
fn cross_inertia_tr_mul(x: &CrossInertia, s: &Motion) -> Force {
    Force {
        n: tr_mul3(&x.b11, &s.w) - tr_mul3(&x.p, &s.v),
        f: tr_mul3(&x.p, &s.w) - x.mu.cross(&s.w) - x.mw.cross(&s.v),
    }
}
