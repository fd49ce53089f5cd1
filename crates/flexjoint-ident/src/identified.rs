//! From a fit back to a robot: standard link inertials consistent with the
//! identified base parameters, and the identified friction.

use flexjoint_model::{Model, Robot};
use nalgebra::{DMatrix, DVector, Vector3};

use crate::fit::Fit;
use crate::regression::Structure;
use crate::IdentError;

/// The identified robot and how it was obtained.
#[derive(Debug, Clone)]
pub struct IdentifiedRobot {
    /// The prior robot with the mapped link inertials, the given gravity
    /// and the identified friction; stiffness, gear ratios, motor inertias
    /// and damping stay those of the prior.
    pub robot: Robot,
    /// Scale factor of every body ([`StandardMapping::body_scale`]).
    pub body_scale: Vec<f64>,
    /// Fraction of the correction applied ([`StandardMapping::fraction`]).
    pub fraction: f64,
    /// Relative base-parameter residual ([`StandardMapping::base_residual`]).
    pub base_residual: f64,
    /// `<joint>.<coefficient>` of every friction coefficient estimated below
    /// zero (not significant, or a model error), entered as zero.
    pub clamped: Vec<String>,
}

/// The robot of a fit: the prior's link inertials mapped onto the estimated
/// base parameters ([`standard_parameters`]), gravity `gravity`, and per
/// joint the estimated Coulomb, stiction, viscous and Stribeck
/// coefficients (negative estimates clamped to zero; without the Stribeck
/// term the stiction is zero).
///
/// # Errors
/// As [`standard_parameters`].
pub fn identified_robot(
    prior: &Robot,
    structure: &Structure,
    result: &Fit,
    gravity: &Vector3<f64>,
) -> Result<IdentifiedRobot, IdentError> {
    let pi0 = prior.model.inertial_parameters();
    let nbase = structure.base.len();
    let beta = result.linear.rows(0, nbase).into_owned();
    let beta_std = result.std_err.rows(0, nbase).into_owned();
    let map = standard_parameters(
        &prior.model,
        structure.base.projection(),
        &pi0,
        &beta,
        &beta_std,
    )?;
    let mut m = map.model;
    m.set_gravity(*gravity);
    let mut r = prior.clone();
    r.model = m;
    let mut clamped: Vec<String> = Vec::new();
    let fp = structure.friction_per_joint();
    let nb = structure.base.len();
    for (i, j) in r.joints.iter_mut().enumerate() {
        let x = &result.linear;
        let mut take = |what: &str, v: f64| {
            if v < 0.0 {
                clamped.push(format!("{}.{what}", structure.joints[i]));
                0.0
            } else {
                v
            }
        };
        j.friction.coulomb = take("coulomb", x[nb + fp * i]);
        if structure.stribeck {
            j.friction.stiction = take("stiction", x[nb + fp * i + 1]);
            j.friction.viscous = take("viscous", x[nb + fp * i + 2]);
            j.friction.stribeck = result.stribeck[i];
        } else {
            j.friction.stiction = 0.0;
            j.friction.viscous = take("viscous", x[nb + fp * i + 1]);
        }
    }
    Ok(IdentifiedRobot {
        robot: r,
        body_scale: map.body_scale,
        fraction: map.fraction,
        base_residual: map.base_residual,
        clamped,
    })
}

/// How the identified base parameters were mapped onto standard
/// parameters of the links.
#[derive(Debug, Clone)]
pub struct StandardMapping {
    /// The prior model with the mapped standard parameters `π`.
    pub model: Model,
    /// Scale factor `α_b` of every body (step 1 below).
    pub body_scale: Vec<f64>,
    /// Fraction `t` of the correction applied (step 3 below).
    pub fraction: f64,
    /// Relative residual `‖P π − β̂‖ / ‖β̂‖`.
    pub base_residual: f64,
}

/// Standard parameters `π` for the identified base parameters `β̂`, kept
/// physically valid. Only `P π` is identifiable; the rest comes from the
/// prior `π₀`:
///
/// 1. per-body scale factors `α_b > 0`, least squares of
///    `Σ_b α_b P π₀,b ≈ β̂` weighted by the inverse standard errors (a
///    scaled body stays physically valid);
/// 2. from `π_s = α ⊙ π₀`, the correction `Δπ` with `P (π_s + Δπ) = β̂`
///    that is smallest relative to the parameter sizes: minimises
///    `Σ_j (Δπ_j / s_j)²`, `s_j = |π_s,j| + 10⁻⁴ ‖π_s‖_∞`, so
///    `Δπ = S² Pᵀ (P S² Pᵀ)⁻¹ (β̂ − P π_s)`;
/// 3. `π = π_s + t Δπ` with the largest `t ∈ [0, 1]` (bisection) for which
///    every body has positive mass, a positive definite rotational inertia
///    and principal moments obeying the triangle inequality.
///
/// `t < 1` means the base parameters are matched only approximately; the
/// relative residual `‖P π − β̂‖ / ‖β̂‖` is reported. A physically
/// consistent projection by semidefinite programming (Wensing, Kim &
/// Slotine 2017) would do better and is not implemented.
///
/// `p` is the base-parameter projection `P` ([`BaseParameters::projection`](flexjoint_model::BaseParameters::projection)),
/// `pi0` the prior's standard parameters, `beta` and `beta_std` the
/// estimates and their standard errors.
///
/// # Errors
/// [`IdentError::NoValidInertials`] when not even the scaled prior is
/// physically valid.
pub fn standard_parameters(
    prior: &Model,
    p: &DMatrix<f64>,
    pi0: &DVector<f64>,
    beta: &DVector<f64>,
    beta_std: &DVector<f64>,
) -> Result<StandardMapping, IdentError> {
    let n = prior.dof();
    let w = beta_std.map(|s| {
        if s.is_finite() && s > 0.0 {
            1.0 / s
        } else {
            0.0
        }
    });
    let wmax = w.amax();
    let w = if wmax > 0.0 {
        w / wmax
    } else {
        DVector::from_element(beta.len(), 1.0)
    };
    let u = DMatrix::from_fn(p.nrows(), n, |r, b| {
        w[r] * (0..10)
            .map(|k| p[(r, 10 * b + k)] * pi0[10 * b + k])
            .sum::<f64>()
    });
    let wb = beta.component_mul(&w);
    let mut alpha = (u.tr_mul(&u)).cholesky().map_or_else(
        || DVector::from_element(n, 1.0),
        |c| c.solve(&u.tr_mul(&wb)),
    );
    for a in alpha.iter_mut() {
        if !(a.is_finite() && *a > 0.0) {
            *a = 1.0;
        }
    }
    let pis = DVector::from_fn(pi0.len(), |j, _| alpha[j / 10] * pi0[j]);
    let floor = 1e-4 * pis.amax();
    let s2 = pis.map(|v| (v.abs() + floor).powi(2));
    let ps2 = DMatrix::from_fn(p.nrows(), p.ncols(), |i, j| p[(i, j)] * s2[j]);
    let g = &ps2 * p.transpose();
    let delta = g.cholesky().map_or_else(
        || DVector::zeros(pi0.len()),
        |c| ps2.transpose() * c.solve(&(beta - p * &pis)),
    );
    let valid = |t: f64| prior.with_inertial_parameters(&(&pis + &delta * t)).ok();
    let (model, t) = if let Some(m) = valid(1.0) {
        (m, 1.0)
    } else {
        let Some(m0) = valid(0.0) else {
            return Err(IdentError::NoValidInertials);
        };
        let (mut lo, mut hi, mut best) = (0.0, 1.0, m0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            match valid(mid) {
                Some(m) => {
                    lo = mid;
                    best = m;
                }
                None => hi = mid,
            }
        }
        (best, lo)
    };
    let base_residual = (p * model.inertial_parameters() - beta).norm() / beta.norm().max(1e-300);
    Ok(StandardMapping {
        model,
        body_scale: alpha.iter().copied().collect(),
        fraction: t,
        base_residual,
    })
}
