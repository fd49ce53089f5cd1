//! Helpers shared by the model test files (each test file is its own crate
//! and uses only part of this module).
#![allow(dead_code)]

use flexjoint::model::{crba, kinetic_energy, potential_energy, Data, Model, SplitMix64};
use nalgebra::{DMatrix, DVector};

/// `‖a − b‖ ≤ tol · max(scale, ‖b‖)`, with a message naming `what`.
///
/// `scale` is the natural magnitude of the quantity (e.g. the sum of the
/// norms of the terms that make it up), so that a result that is zero by
/// cancellation is still compared against the size of its parts.
#[track_caller]
pub fn assert_close_vec(what: &str, a: &DVector<f64>, b: &DVector<f64>, tol: f64, scale: f64) {
    assert_eq!(a.len(), b.len(), "{what}: lengths differ");
    let err = (a - b).norm();
    let bound = tol * scale.max(b.norm());
    assert!(
        err <= bound && err.is_finite(),
        "{what}: error {err:e} exceeds {bound:e} (tol {tol:e})\n got      {a}\n expected {b}"
    );
}

/// Matrix version of [`assert_close_vec`] (Frobenius norm).
#[track_caller]
pub fn assert_close_mat(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64, scale: f64) {
    assert_eq!(a.shape(), b.shape(), "{what}: shapes differ");
    let err = (a - b).norm();
    let bound = tol * scale.max(b.norm());
    assert!(
        err <= bound && err.is_finite(),
        "{what}: error {err:e} exceeds {bound:e} (tol {tol:e})\n got      {a}\n expected {b}"
    );
}

/// A reproducible random vector with entries in `[lo, hi)`.
pub fn random_vec(rng: &mut SplitMix64, n: usize, lo: f64, hi: f64) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.uniform(lo, hi))
}

/// `Ṁ(q, q̇)` by a central difference of CRBA along `q̇`: error `O(h²)`.
///
/// The step along `q̇` is scaled to `h / ‖q̇‖`, so that the configuration
/// moves by `h` whatever the speed and the rounding error relative to
/// `‖M‖ ‖q̇‖` stays `≈ ε / h` even for a slow `q̇`.
pub fn mdot_fd(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    h: f64,
) -> DMatrix<f64> {
    let speed = v.norm();
    if speed == 0.0 {
        return DMatrix::zeros(model.dof(), model.dof());
    }
    let s = h / speed;
    let mp = crba(model, data, &(q + v * s)).unwrap().clone();
    let mm = crba(model, data, &(q - v * s)).unwrap().clone();
    (mp - mm) / (2.0 * s)
}

/// `∂U/∂q` by central differences of the potential energy.
pub fn grad_u_fd(model: &Model, data: &mut Data, q: &DVector<f64>, h: f64) -> DVector<f64> {
    let n = model.dof();
    DVector::from_fn(n, |k, _| {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[k] += h;
        qm[k] -= h;
        let up = potential_energy(model, data, &qp).unwrap();
        let um = potential_energy(model, data, &qm).unwrap();
        (up - um) / (2.0 * h)
    })
}

/// `∂T/∂q` at fixed `q̇` by central differences of the kinetic energy.
pub fn grad_t_fd(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    h: f64,
) -> DVector<f64> {
    let n = model.dof();
    DVector::from_fn(n, |k, _| {
        let mut qp = q.clone();
        let mut qm = q.clone();
        qp[k] += h;
        qm[k] -= h;
        let tp = kinetic_energy(model, data, &qp, v).unwrap();
        let tm = kinetic_energy(model, data, &qm, v).unwrap();
        (tp - tm) / (2.0 * h)
    })
}

/// Joint torques from the Euler–Lagrange equations,
/// `d/dt ∂T/∂q̇ − ∂T/∂q + ∂U/∂q`, with `∂T/∂q̇ = M(q) q̇` and the time
/// derivative taken by a central difference along the trajectory
/// `(q + t q̇, q̇ + t q̈)`; the other gradients by central differences of the
/// energies. Every difference has error `O(h²)`.
pub fn euler_lagrange_fd(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
    h: f64,
) -> DVector<f64> {
    let pp = crba(model, data, &(q + v * h)).unwrap() * (v + a * h);
    let pm = crba(model, data, &(q - v * h)).unwrap() * (v - a * h);
    let dp_dt = (pp - pm) / (2.0 * h);
    dp_dt - grad_t_fd(model, data, q, v, h) + grad_u_fd(model, data, q, h)
}

/// Is `m` symmetric positive definite? Cholesky must succeed and the
/// smallest eigenvalue be positive.
pub fn is_spd(m: &DMatrix<f64>) -> Result<(), String> {
    let asym = (m - m.transpose()).norm();
    if asym > 1e-12 * m.norm() {
        return Err(format!("not symmetric: ‖M − Mᵀ‖ = {asym:e}"));
    }
    if m.clone().cholesky().is_none() {
        return Err(format!("Cholesky failed for {m}"));
    }
    let min = m.clone().symmetric_eigen().eigenvalues.min();
    if min.is_nan() || min <= 0.0 {
        return Err(format!("smallest eigenvalue {min:e} is not positive"));
    }
    Ok(())
}

/// An inertial block for a URDF link. `i` is the tensor in the inertial
/// frame `[ixx, ixy, ixz, iyy, iyz, izz]`.
pub fn inertial(mass: f64, xyz: [f64; 3], rpy: [f64; 3], i: [f64; 6]) -> String {
    format!(
        r#"<inertial><origin xyz="{} {} {}" rpy="{} {} {}"/><mass value="{mass}"/><inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/></inertial>"#,
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2], i[0], i[1], i[2], i[3], i[4], i[5]
    )
}

/// A URDF link element with an optional inertial block.
pub fn link(name: &str, inertial: Option<&str>) -> String {
    match inertial {
        Some(i) => format!(r#"<link name="{name}">{i}</link>"#),
        None => format!(r#"<link name="{name}"/>"#),
    }
}

/// A URDF joint element. `kind` is the URDF type; revolute and prismatic
/// joints get a wide limit element.
pub fn joint(
    name: &str,
    kind: &str,
    parent: &str,
    child: &str,
    xyz: [f64; 3],
    rpy: [f64; 3],
    axis: [f64; 3],
) -> String {
    let limit = if kind == "revolute" || kind == "prismatic" {
        r#"<limit lower="-10" upper="10" effort="100" velocity="10"/>"#
    } else {
        ""
    };
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="{} {} {}" rpy="{} {} {}"/><axis xyz="{} {} {}"/>{limit}</joint>"#,
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2], axis[0], axis[1], axis[2]
    )
}

/// A robot element around links and joints.
pub fn robot(name: &str, elements: &[String]) -> String {
    format!(
        "<robot name=\"{name}\">\n{}\n</robot>\n",
        elements.join("\n")
    )
}
