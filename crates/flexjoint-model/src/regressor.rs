//! The Slotine–Li inertial-parameter regressor.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use crate::data::{body_and_parent, body_and_parent_mut};
use crate::error::check_len;
use crate::kinematics::{body_velocities, joint_sin_cos, place_all, world_com};
use crate::spatial::{mul3, tr_mul3, Force, Motion, RigidInertia};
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
    if data.regressor.shape() != (n, 10 * n) {
        // sized on first use: n × 10n is the largest buffer of a workspace
        data.regressor = DMatrix::zeros(n, 10 * n);
    }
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
        let terms = BodyTerms::new(&to_local(&b.v), &to_local(&b.vr), &to_local(&b.a));

        // columns 10 i .. 10 i + 10 of Y, column-major
        let block = &mut y[10 * n * i..10 * n * (i + 1)];
        let mut j = i;
        while let Some(bj) = data.bodies.get(j) {
            let yj = terms.row(&to_local(&bj.s));
            for (column, value) in block.chunks_exact_mut(n).zip(yj) {
                column[j] = value;
            }
            j = cache[j].parent;
        }
    }
    Ok(&data.regressor)
}

/// The factors of the body regressor `K_i` of one body (see [`regressor`]),
/// from its body-frame motions `v = [ω; u]`, `v_r = [ω_r; u_r]`,
/// `a_r = [α; β]`.
struct BodyTerms {
    w: Vector3<f64>,
    wr: Vector3<f64>,
    al: Vector3<f64>,
    mass_n: Vector3<f64>,
    mass_f: Vector3<f64>,
    ma: Matrix3<f64>,
    mb: Matrix3<f64>,
}

impl BodyTerms {
    #[inline(always)]
    fn new(vl: &Motion, vrl: &Motion, arl: &Motion) -> Self {
        let (w, u, wr, ur, al, be) = (vl.w, vl.v, vrl.w, vrl.v, arl.w, arl.v);
        Self {
            w,
            wr,
            al,
            mass_n: u.cross(&ur),
            mass_f: be + w.cross(&ur),
            ma: be.cross_matrix() - cross2(&ur, &w) + cross2(&wr, &u),
            mb: cross2(&wr, &w) - al.cross_matrix(),
        }
    }

    /// `sᵀ K_i` for a motion `s = [s_ω; s_u]` in body coordinates: the ten
    /// entries of the regressor row of a joint with axis `s`.
    #[inline(always)]
    fn row(&self, s: &Motion) -> [f64; 10] {
        let (sw, sv, w, wr, al) = (s.w, s.v, self.w, self.wr, self.al);
        let yh = mul3(&self.ma, &sw) + mul3(&self.mb, &sv);
        let t = sw.cross(&w);
        [
            sw.dot(&self.mass_n) + sv.dot(&self.mass_f),
            yh.x,
            yh.y,
            yh.z,
            sw.x * al.x + t.x * wr.x,
            sw.x * al.y + sw.y * al.x + t.x * wr.y + t.y * wr.x,
            sw.y * al.y + t.y * wr.y,
            sw.x * al.z + sw.z * al.x + t.x * wr.z + t.z * wr.x,
            sw.y * al.z + sw.z * al.y + t.y * wr.z + t.z * wr.y,
            sw.z * al.z + t.z * wr.z,
        ]
    }
}

/// `∂(xᵀ I(π) y)/∂π` for the spatial inertia of the standard parameters
/// `π = [m, h, Ī_xx, Ī_xy, Ī_yy, Ī_xz, Ī_yz, Ī_zz]` and motions
/// `x = [x_ω; x_v]`, `y = [y_ω; y_v]` in the same frame: from
/// `xᵀ I y = x_ωᵀ Ī y_ω + h · (y_v × x_ω + x_v × y_ω) + m x_v · y_v`.
#[inline(always)]
fn bilinear_gradient(x: &Motion, y: &Motion) -> [f64; 10] {
    let (a, b) = (x.w, y.w);
    let h = y.v.cross(&x.w) + x.v.cross(&y.w);
    [
        x.v.dot(&y.v),
        h.x,
        h.y,
        h.z,
        a.x * b.x,
        a.x * b.y + a.y * b.x,
        a.y * b.y,
        a.x * b.z + a.z * b.x,
        a.y * b.z + a.z * b.y,
        a.z * b.z,
    ]
}

/// The two products of the Slotine–Li regressor that an adaptive law needs,
/// `Y(q, q̇, q̇_r, q̈_r) π` (into [`Data::tau`], returned) and
/// `Y(q, q̇, q̇_r, q̈_r)ᵀ r` (into `yt_r`, `10·dof`), without forming `Y`
/// (`π`: standard parameters, 10 per body as in [`regressor`]; they need not
/// be physically valid).
///
/// Both are `O(dof)` instead of the `O(dof · depth)` of [`regressor`]:
///
/// - `Y π` is the Newton–Euler recursion of the regressor's body forces
///   with the parameters π: `f_i = I_i(π_i) a_ri + v_i ×* (I_i(π_i) v_ri)`,
///   `τ_j = S_jᵀ Σ_{i ⪰ j} f_i` (Niemeyer & Slotine 1991);
/// - `Yᵀ r`: the block of body `i` is `Σ_{j ⪯ i} r_j S_jᵀ K_i = K_iᵀ w_i`
///   with `w_i = Σ_{j ⪯ i} S_j r_j`, the velocity body `i` would have with
///   the joint rates `r`; as `w · f_i = w · I_i a_ri − (v_i × w) · I_i v_ri`
///   (`m · (v ×* f) = −(v × m) · f`), `K_iᵀ w_i` is the sum of two
///   gradients of bilinear forms `xᵀ I(π) y` in the parameters.
///
/// With [`GravityTerm::Separate`] the regressor is evaluated **without
/// gravity** (`Y_s π = M q̈_r + C q̇_r` for the parameters π) and the
/// gravity vector `G(q)` of `model`'s own parameters goes into
/// [`Data::gravity`] from the same evaluation of the kinematics — the terms
/// of an adaptive law that adapts the inertial parameters and feeds the
/// nominal gravity forward.
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
#[allow(clippy::too_many_arguments)]
pub fn regressor_products<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    vr: &DVector<f64>,
    ar: &DVector<f64>,
    pi: &DVector<f64>,
    r: &DVector<f64>,
    yt_r: &mut DVector<f64>,
    gravity: GravityTerm,
) -> Result<&'a DVector<f64>, ModelError> {
    // the base acceleration `up = −g` of the separate G(q)
    let gravity = (gravity == GravityTerm::Separate).then(|| -model.gravity());
    let n = model.dof();
    check_len("v_r", n, vr.len())?;
    check_len("a_r", n, ar.len())?;
    check_len("v", n, v.len())?;
    check_len("q", n, q.len())?;
    check_len("r", n, r.len())?;
    check_len("inertial parameters", 10 * n, pi.len())?;
    check_len("Yᵀ r", 10 * n, yt_r.len())?;
    joint_sin_cos(model, data, q);
    place_all(model, data, q);
    body_velocities(model, data, v);
    let a0 = Motion {
        w: Vector3::zeros(),
        v: if gravity.is_some() {
            Vector3::zeros()
        } else {
            -model.gravity()
        },
    };
    let cache = model.cache();
    let (vr, ar, r) = (vr.as_slice(), ar.as_slice(), r.as_slice());
    for (i, c) in cache.iter().enumerate() {
        let (b, parent) = body_and_parent(&mut data.bodies, i, c.parent);
        let ds = b.s.scale(vr[i]);
        let dw = b.s.scale(r[i]);
        let (vrp, arp, wp) = match parent {
            Some(p) => (
                p.vr.add(&ds),
                p.a.add(&p.v.cross_motion(&ds)),
                p.wr.add(&dw),
            ),
            None => (ds, a0, dw),
        };
        b.vr = vrp;
        b.a = arp.axpy(ar[i], &b.s);
        b.wr = wp;
    }
    let pi = pi.as_slice();
    let out = yt_r.as_mut_slice();
    for (i, b) in data.bodies.iter_mut().enumerate() {
        let (rot, p) = (b.rot, b.pos);
        let to_local = |m: &Motion| Motion {
            w: tr_mul3(&rot, &m.w),
            v: tr_mul3(&rot, &(m.v + m.w.cross(&p))),
        };
        let (vl, vrl, arl, wl) = (
            to_local(&b.v),
            to_local(&b.vr),
            to_local(&b.a),
            to_local(&b.wr),
        );
        // w · f = w · I a_r − (v × w) · I v_r, so K_iᵀ w is the sum of two
        // gradients of bilinear forms in the parameters
        let row = bilinear_gradient(&wl, &arl);
        let minus = bilinear_gradient(&vl.cross_motion(&wl), &vrl);
        for k in 0..10 {
            out[10 * i + k] = row[k] - minus[k];
        }
        // f_i = I a_r + v ×* (I v_r) in body coordinates, then about the world origin
        let inertia = RigidInertia::from_parameters(&pi[10 * i..10 * i + 10]);
        let fl = inertia
            .mul_motion(&arl)
            .add(&vl.cross_force(&inertia.mul_motion(&vrl)));
        let f = mul3(&rot, &fl.f);
        b.f = Force {
            n: mul3(&rot, &fl.n) + p.cross(&f),
            f,
        };
    }
    backward_forces(model, data, false);
    if let Some(up) = gravity {
        // G(q): the body forces [h × up; m up] of the world centres of mass
        for (c, b) in cache.iter().zip(&mut data.bodies) {
            let h = world_com(c, &b.rot, &b.pos) * c.mass;
            b.f = Force {
                n: h.cross(&up),
                f: up * c.mass,
            };
        }
        backward_forces(model, data, true);
    }
    Ok(&data.tau)
}

/// Where [`regressor_products`] puts the gravity term.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GravityTerm {
    /// In the regressor: `Y π = M q̈_r + C q̇_r + G` for the parameters π.
    InRegressor,
    /// Out of the regressor, as `G(q)` of the model's own parameters in
    /// [`Data::gravity`].
    Separate,
}

/// `τ_i = S_iᵀ f_i` with the forces accumulated from the leaves, into
/// `data.tau` (or `data.gravity`).
#[inline(always)]
fn backward_forces(model: &Model, data: &mut Data, into_gravity: bool) {
    let out = if into_gravity {
        data.gravity.as_mut_slice()
    } else {
        data.tau.as_mut_slice()
    };
    for (i, c) in model.cache().iter().enumerate().rev() {
        let (b, parent) = body_and_parent_mut(&mut data.bodies, i, c.parent);
        out[i] = b.s.dot(&b.f);
        if let Some(p) = parent {
            p.f = p.f.add(&b.f);
        }
    }
}

/// `x× y× = y xᵀ − (x·y) 1`.
#[inline(always)]
fn cross2(x: &Vector3<f64>, y: &Vector3<f64>) -> Matrix3<f64> {
    y * x.transpose() - Matrix3::identity() * x.dot(y)
}
