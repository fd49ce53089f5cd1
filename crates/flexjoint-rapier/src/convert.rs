//! nalgebra ↔ glam conversions. The rest of flexjoint speaks nalgebra;
//! rapier3d (≥ 0.32) speaks glam. Nothing outside this crate sees glam.

use nalgebra::{Matrix3, Vector3};
use rapier3d_f64::math::{Matrix, Pose, Rotation, Vector};

/// nalgebra vector → glam vector.
#[inline]
pub(crate) fn vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

/// glam vector → nalgebra vector.
#[inline]
pub(crate) fn na_vec(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

/// nalgebra 3×3 matrix → glam matrix (column-major in both).
#[inline]
pub(crate) fn mat(m: &Matrix3<f64>) -> Matrix {
    Matrix::from_cols(
        Vector::new(m[(0, 0)], m[(1, 0)], m[(2, 0)]),
        Vector::new(m[(0, 1)], m[(1, 1)], m[(2, 1)]),
        Vector::new(m[(0, 2)], m[(1, 2)], m[(2, 2)]),
    )
}

/// A rotation matrix (nalgebra) → unit quaternion (glam).
#[inline]
pub(crate) fn rot(m: &Matrix3<f64>) -> Rotation {
    Rotation::from_mat3(&mat(m)).normalize()
}

/// A rigid transform from a rotation matrix and a translation.
#[inline]
pub(crate) fn pose(r: &Matrix3<f64>, p: &Vector3<f64>) -> Pose {
    Pose::from_parts(vec(p), rot(r))
}

/// The rotation taking the unit z axis onto the unit vector `to`.
#[inline]
pub(crate) fn z_onto(to: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::Z, to.normalize())
}

/// The rotation taking the unit x axis onto the unit vector `to`.
#[inline]
pub(crate) fn x_onto(to: Vector) -> Rotation {
    Rotation::from_rotation_arc(Vector::X, to.normalize())
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexjoint_model::spatial::rpy_matrix;

    #[test]
    fn rotation_round_trip_acts_like_the_matrix() {
        let r = rpy_matrix(0.3, -1.1, 2.0);
        let q = rot(&r);
        let v = Vector3::new(0.2, -0.7, 1.3);
        let a = r * v;
        let b = na_vec(q * vec(&v));
        assert!((a - b).norm() < 1e-12, "{a} vs {b}");
        let x = na_vec(x_onto(Vector::new(0.0, 0.6, 0.8)) * Vector::X);
        assert!((x - Vector3::new(0.0, 0.6, 0.8)).norm() < 1e-12);
    }
}
