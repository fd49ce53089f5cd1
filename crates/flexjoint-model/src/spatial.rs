//! Spatial (6-D) vectors and rigid-body inertia in a fixed frame.
//!
//! All algorithms of this crate work in the root (world) frame: a motion
//! vector `[ω; v_O]` holds the angular velocity and the velocity of the
//! body-fixed point that coincides with the world origin O; a force vector
//! `[n_O; f]` holds the moment about O and the resultant force
//! (Featherstone, *Rigid Body Dynamics Algorithms*, 2008, ch. 2).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// A spatial motion vector `[ω; v_O]` in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Motion {
    /// Angular part ω.
    pub w: Vector3<f64>,
    /// Linear part v_O.
    pub v: Vector3<f64>,
}

/// A spatial force vector `[n_O; f]` in world coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Force {
    /// Moment about the world origin.
    pub n: Vector3<f64>,
    /// Resultant force.
    pub f: Vector3<f64>,
}

impl Motion {
    /// The zero motion.
    #[must_use]
    pub fn zero() -> Self {
        Self::default()
    }

    /// `self × m`, the spatial motion cross product (Featherstone eq. 2.31).
    #[inline]
    #[must_use]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }

    /// `self ×* f`, the spatial force cross product (Featherstone eq. 2.32).
    #[inline]
    #[must_use]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }

    /// Scalar product with a force (power).
    #[inline]
    #[must_use]
    pub fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }

    /// `self · s`, scaled copy.
    #[inline]
    #[must_use]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            w: self.w * s,
            v: self.v * s,
        }
    }

    /// `self + other`.
    #[inline]
    #[must_use]
    pub fn add(&self, o: &Motion) -> Motion {
        Motion {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }

    /// `self + s · other`.
    #[inline]
    #[must_use]
    pub fn axpy(&self, s: f64, o: &Motion) -> Motion {
        Motion {
            w: self.w + o.w * s,
            v: self.v + o.v * s,
        }
    }

    /// As a 6-vector `[ω; v]`.
    #[must_use]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.w.x, self.w.y, self.w.z, self.v.x, self.v.y, self.v.z)
    }

    /// The 6×6 matrix of `self ×*`.
    #[must_use]
    pub fn cross_force_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let wx = self.w.cross_matrix();
        let vx = self.v.cross_matrix();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&wx);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&vx);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&wx);
        m
    }
}

impl Force {
    /// The zero force.
    #[must_use]
    pub fn zero() -> Self {
        Self::default()
    }

    /// `self + other`.
    #[inline]
    #[must_use]
    pub fn add(&self, o: &Force) -> Force {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }

    /// As a 6-vector `[n; f]`.
    #[must_use]
    pub fn to_vector(&self) -> Vector6<f64> {
        Vector6::new(self.n.x, self.n.y, self.n.z, self.f.x, self.f.y, self.f.z)
    }

    /// From a 6-vector `[n; f]`.
    #[must_use]
    pub fn from_vector(x: &Vector6<f64>) -> Force {
        Force {
            n: Vector3::new(x[0], x[1], x[2]),
            f: Vector3::new(x[3], x[4], x[5]),
        }
    }
}

/// Rigid-body inertia about the origin of the frame it is expressed in:
/// mass `m`, first moment `h = m c` (c the centre of mass) and rotational
/// inertia `Ī` about the origin, `Ī = I_c + m (|c|² 1 − c cᵀ)`.
///
/// In this form it acts on a motion vector as
/// `I [ω; v] = [Ī ω + h × v; m v − h × ω]` (Featherstone eq. 2.63).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidInertia {
    /// Mass m, kg.
    pub mass: f64,
    /// First moment h = m c, kg·m.
    pub h: Vector3<f64>,
    /// Rotational inertia about the frame origin, kg·m².
    pub i_o: Matrix3<f64>,
}

impl Default for RigidInertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl RigidInertia {
    /// The inertia of nothing.
    #[must_use]
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            h: Vector3::zeros(),
            i_o: Matrix3::zeros(),
        }
    }

    /// From mass, centre of mass `c` and inertia `i_c` about the centre of
    /// mass, all in the same frame.
    #[must_use]
    pub fn from_com(mass: f64, c: &Vector3<f64>, i_c: &Matrix3<f64>) -> Self {
        Self {
            mass,
            h: c * mass,
            i_o: i_c + parallel_axis(mass, c),
        }
    }

    /// Centre of mass (undefined for zero mass: returns the origin).
    #[must_use]
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.h / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// Rotational inertia about the centre of mass.
    #[must_use]
    pub fn inertia_com(&self) -> Matrix3<f64> {
        self.i_o - parallel_axis(self.mass, &self.com())
    }

    /// Re-expresses an inertia given in a frame with orientation `r` and
    /// origin `p` (relative to the target frame) in the target frame.
    #[inline]
    #[must_use]
    pub fn transformed(&self, r: &Matrix3<f64>, p: &Vector3<f64>) -> Self {
        // Ī about the new origin: rotate, then shift by p through the identity
        // Ī' = R Ī Rᵀ − S(p) S(R h) − S(R h) S(p) − m S(p)² (Featherstone eq. 2.66)
        let rh = r * self.h;
        let rir = r * self.i_o * r.transpose();
        let px = p.cross_matrix();
        let rhx = rh.cross_matrix();
        Self {
            mass: self.mass,
            h: rh + p * self.mass,
            i_o: rir - px * rhx - rhx * px - px * px * self.mass,
        }
    }

    /// Sum of two inertias in the same frame.
    #[inline]
    #[must_use]
    pub fn add(&self, o: &RigidInertia) -> Self {
        Self {
            mass: self.mass + o.mass,
            h: self.h + o.h,
            i_o: self.i_o + o.i_o,
        }
    }

    /// `I · m`, the momentum of a motion.
    #[inline]
    #[must_use]
    pub fn mul_motion(&self, m: &Motion) -> Force {
        Force {
            n: mul3(&self.i_o, &m.w) + self.h.cross(&m.v),
            f: m.v * self.mass - self.h.cross(&m.w),
        }
    }

    /// The 6×6 spatial inertia matrix.
    #[must_use]
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        let hx = self.h.cross_matrix();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.i_o);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
        m.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(Matrix3::identity() * self.mass));
        m
    }

    /// The 10 standard inertial parameters
    /// `[m, h_x, h_y, h_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz]`, with the
    /// rotational inertia about the frame origin (the ordering of Pinocchio's
    /// `Inertia::toDynamicParameters`).
    #[must_use]
    pub fn to_parameters(&self) -> [f64; 10] {
        let i = &self.i_o;
        [
            self.mass,
            self.h.x,
            self.h.y,
            self.h.z,
            i[(0, 0)],
            i[(0, 1)],
            i[(1, 1)],
            i[(0, 2)],
            i[(1, 2)],
            i[(2, 2)],
        ]
    }

    /// Inverse of [`RigidInertia::to_parameters`].
    #[must_use]
    pub fn from_parameters(p: &[f64]) -> Self {
        Self {
            mass: p[0],
            h: Vector3::new(p[1], p[2], p[3]),
            i_o: Matrix3::new(p[4], p[5], p[7], p[5], p[6], p[8], p[7], p[8], p[9]),
        }
    }
}

/// `m v` written out row by row (compiles to fewer instructions than the
/// generic product in the kernels).
#[inline(always)]
pub(crate) fn mul3(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        m.m11 * v.x + m.m12 * v.y + m.m13 * v.z,
        m.m21 * v.x + m.m22 * v.y + m.m23 * v.z,
        m.m31 * v.x + m.m32 * v.y + m.m33 * v.z,
    )
}

/// `mᵀ v` written out.
#[inline(always)]
pub(crate) fn tr_mul3(m: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(
        m.m11 * v.x + m.m21 * v.y + m.m31 * v.z,
        m.m12 * v.x + m.m22 * v.y + m.m32 * v.z,
        m.m13 * v.x + m.m23 * v.y + m.m33 * v.z,
    )
}

/// `m (|c|² 1 − c cᵀ)`, the parallel-axis term.
#[inline]
#[must_use]
pub fn parallel_axis(mass: f64, c: &Vector3<f64>) -> Matrix3<f64> {
    (Matrix3::identity() * c.norm_squared() - c * c.transpose()) * mass
}

/// Rotation matrix of URDF roll-pitch-yaw angles: `Rz(yaw) Ry(pitch) Rx(roll)`.
#[must_use]
pub fn rpy_matrix(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    *nalgebra::Rotation3::from_euler_angles(roll, pitch, yaw).matrix()
}

/// Rotation by `angle` about the unit vector `axis` (Rodrigues' formula).
#[inline]
#[must_use]
pub fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (s, c) = angle.sin_cos();
    let k = axis.cross_matrix();
    Matrix3::identity() + k * s + k * k * (1.0 - c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_inertia() -> RigidInertia {
        RigidInertia::from_com(
            2.5,
            &Vector3::new(0.1, -0.3, 0.2),
            &Matrix3::new(0.4, 0.01, -0.02, 0.01, 0.3, 0.03, -0.02, 0.03, 0.2),
        )
    }

    #[test]
    fn transformed_matches_matrix_congruence() {
        // X*ᵀ-style congruence with the 6×6 matrices: I_A = X*_{A←B} I_B X_{B←A}
        let ib = sample_inertia();
        let r = rpy_matrix(0.3, -0.7, 1.1);
        let p = Vector3::new(0.5, 0.2, -0.4);
        let ia = ib.transformed(&r, &p);
        // motion transform from A to B coordinates: ω_B = Rᵀ ω_A, v_B = Rᵀ (v_A + ω_A × p)
        let mut x = Matrix6::zeros();
        let rt = r.transpose();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-rt * p.cross_matrix()));
        let expected = x.transpose() * ib.to_matrix() * x;
        assert!((ia.to_matrix() - expected).norm() < 1e-12);
    }

    #[test]
    fn com_and_parameters_round_trip() {
        let i = sample_inertia();
        assert!((i.com() - Vector3::new(0.1, -0.3, 0.2)).norm() < 1e-15);
        let back = RigidInertia::from_parameters(&i.to_parameters());
        assert!((back.to_matrix() - i.to_matrix()).norm() < 1e-15);
        assert!((i.inertia_com()[(0, 1)] - 0.01).abs() < 1e-15);
    }

    #[test]
    fn cross_force_matrix_matches_operator() {
        let m = Motion {
            w: Vector3::new(0.1, 2.0, -1.0),
            v: Vector3::new(-0.3, 0.4, 0.5),
        };
        let f = Force {
            n: Vector3::new(1.0, -2.0, 0.5),
            f: Vector3::new(0.2, 0.3, -0.7),
        };
        let a = m.cross_force(&f).to_vector();
        let b = m.cross_force_matrix() * f.to_vector();
        assert!((a - b).norm() < 1e-15);
        // (v×*) = −(v×)ᵀ: the power of a force along its own cross is zero
        assert!(m.dot(&m.cross_force(&f)).abs() < 1e-14);
    }

    #[test]
    fn rotations() {
        let r = rpy_matrix(0.2, 0.0, 0.0);
        let a = axis_angle(&Vector3::x(), 0.2);
        assert!((r - a).norm() < 1e-15);
        let r = rpy_matrix(0.0, 0.0, 0.5);
        assert!((r - axis_angle(&Vector3::z(), 0.5)).norm() < 1e-15);
        let r = rpy_matrix(0.1, 0.2, 0.3);
        let e = axis_angle(&Vector3::z(), 0.3)
            * axis_angle(&Vector3::y(), 0.2)
            * axis_angle(&Vector3::x(), 0.1);
        assert!((r - e).norm() < 1e-14);
    }
}
