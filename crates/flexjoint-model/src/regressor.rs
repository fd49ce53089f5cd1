//! The Slotine–Li inertial-parameter regressor.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::data::body_and_parent;
use crate::error::check_len;
use crate::kinematics::{body_velocities, joint_sin_cos, place_all};
use crate::spatial::{mul3, tr_mul3, Motion};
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
/// `S_jᵀ K_i` is computed in closed form (the body regressor of Atkeson,
/// An & Hollerbach 1986, projected): with the body-frame motions
/// `v = [ω; u]`, `v_r = [ω_r; u_r]`, `a_r = [α; β]` and `S_j = [s_ω; s_u]`
/// in body-`i` coordinates,
///
/// - mass: `s_ω · (u × u_r) + s_u · (β + ω × u_r)`,
/// - first moment `h`: `A s_ω + B s_u` with
///   `A = β× − u_r×ω× + ω_r×u×` and `B = −α× + ω_r×ω×`,
/// - rotational inertia `Ī` (`xx, xy, yy, xz, yz, zz`): the symmetric
///   products `sym(s_ω, α) + sym(s_ω × ω, ω_r)`, where `sym(z, x)` has the
///   entries `z_a x_a` (diagonal) and `z_a x_b + z_b x_a`, i.e. `zᵀ Ī x`
///   differentiated by the parameters.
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
    check_len("v", n, v.len())?;
    check_len("q", n, q.len())?;
    // kinematics without the world inertias, which the regressor does not use
    joint_sin_cos(model, data, q);
    place_all(model, data, q);
    body_velocities(model, data, v);
    let a0 = Motion {
        w: Vector3::zeros(),
        v: -model.gravity(),
    };
    let cache = model.cache();
    let y = data.regressor.as_mut_slice();
    y.fill(0.0);
    let (vr, ar) = (vr.as_slice(), ar.as_slice());
    for (i, c) in cache.iter().enumerate() {
        let (b, parent) = body_and_parent(&mut data.bodies, i, c.parent);
        let ds = b.s.scale(vr[i]);
        let (vrp, arp) = match parent {
            // v_λ × S_i equals v_i × S_i
            Some(p) => (p.vr.add(&ds), p.a.add(&p.v.cross_motion(&ds))),
            None => (ds, a0),
        };
        b.vr = vrp;
        b.a = arp.axpy(ar[i], &b.s);
    }
    for (i, b) in data.bodies.iter().enumerate() {
        // motions in body-i coordinates
        let (r, p) = (b.rot, b.pos);
        let to_local = |m: &Motion| Motion {
            w: tr_mul3(&r, &m.w),
            v: tr_mul3(&r, &(m.v + m.w.cross(&p))),
        };
        let (vl, vrl, arl) = (to_local(&b.v), to_local(&b.vr), to_local(&b.a));
        let (w, u, wr, ur, al, be) = (vl.w, vl.v, vrl.w, vrl.v, arl.w, arl.v);
        let mass_n = u.cross(&ur);
        let mass_f = be + w.cross(&ur);
        let ma = be.cross_matrix() - cross2(&ur, &w) + cross2(&wr, &u);
        let mb = cross2(&wr, &w) - al.cross_matrix();

        // columns 10 i .. 10 i + 10 of Y, column-major
        let block = &mut y[10 * n * i..10 * n * (i + 1)];
        let mut j = i;
        while let Some(bj) = data.bodies.get(j) {
            let s = to_local(&bj.s);
            let (sw, sv) = (s.w, s.v);
            let yh = mul3(&ma, &sw) + mul3(&mb, &sv);
            let t = sw.cross(&w);
            let yj = [
                sw.dot(&mass_n) + sv.dot(&mass_f),
                yh.x,
                yh.y,
                yh.z,
                sw.x * al.x + t.x * wr.x,
                sw.x * al.y + sw.y * al.x + t.x * wr.y + t.y * wr.x,
                sw.y * al.y + t.y * wr.y,
                sw.x * al.z + sw.z * al.x + t.x * wr.z + t.z * wr.x,
                sw.y * al.z + sw.z * al.y + t.y * wr.z + t.z * wr.y,
                sw.z * al.z + t.z * wr.z,
            ];
            for (column, value) in block.chunks_exact_mut(n).zip(yj) {
                column[j] = value;
            }
            j = cache[j].parent;
        }
    }
    Ok(&data.regressor)
}

/// `x× y× = y xᵀ − (x·y) 1`.
#[inline(always)]
fn cross2(x: &Vector3<f64>, y: &Vector3<f64>) -> Matrix3<f64> {
    y * x.transpose() - Matrix3::identity() * x.dot(y)
}
