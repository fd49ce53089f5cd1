//! Least squares and weighted least squares for the identification model,
//! with the Stribeck exponents found by variable projection and a final
//! Levenberg–Marquardt polish, and standard errors from the covariance.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::config::FitMethod;
use crate::regression::{Stacked, Structure};
use crate::IdentError;

/// Search interval of the Stribeck exponents `f_i4`, s/rad (or s/m).
pub const STRIBECK_RANGE: (f64, f64) = (0.1, 1.0e4);

/// A joint is taken as moving when the RMS of its velocity exceeds this
/// many smoothing velocities `v_s` of its friction model.
pub const MIN_VELOCITY_RMS_BANDS: f64 = 10.0;

/// The result of a fit.
#[derive(Debug, Clone)]
pub struct Fit {
    /// Linear parameters (base parameters, then friction per joint).
    pub linear: DVector<f64>,
    /// Stribeck exponents per joint (empty without the Stribeck term).
    pub stribeck: DVector<f64>,
    /// Standard error of every parameter, in the order of
    /// [`Structure::names`]; infinite for a direction the data do not
    /// determine.
    pub std_err: DVector<f64>,
    /// Weight `1/σ_i²` of each joint's rows (all 1 for OLS).
    pub weights: Vec<f64>,
    /// RMS of the residual per joint, N·m or N.
    pub residual_rms: Vec<f64>,
    /// Condition number of the stacked regressor `[Y_B, friction]`.
    pub condition_number: f64,
    /// Condition number after scaling every column to unit norm.
    pub condition_number_scaled: f64,
    /// Rows of the regression.
    pub rows: usize,
}

/// Fits the parameters of `s` to the stacked data `st`, starting the
/// Stribeck exponents at `f4_start`.
///
/// Ordinary least squares minimises `Σ_r (y_r − a_rᵀ x)²`; weighted least
/// squares repeats it with weights `1/σ_i²` per joint, `σ_i²` the residual
/// variance of the OLS fit on that joint (Gautier 1997, "Dynamic
/// identification of robots with power model", ICRA). The exponents enter
/// nonlinearly: for fixed `f4` the problem is linear, so `f4` is searched
/// per joint on a logarithmic grid and refined by golden section on the
/// projected residual (variable projection, Golub & Pereyra 1973), then
/// all parameters are polished together by Levenberg–Marquardt. Standard
/// errors are `√diag(σ̂² (JᵀWJ)⁻¹)` with `σ̂² = rᵀWr / (rows − parameters)`.
///
/// # Errors
/// [`IdentError::Unidentifiable`] when a joint barely moves (RMS velocity
/// below [`MIN_VELOCITY_RMS_BANDS`] `v_s`: its friction parameters), when
/// the regressor is rank deficient (all named). Parameters that the data
/// determine only in combination (the covariance is singular in their
/// direction) get an infinite standard error,
/// [`IdentError::TooFewRows`] for too few rows.
pub fn fit(
    st: &Stacked,
    s: &Structure,
    method: FitMethod,
    f4_start: &DVector<f64>,
) -> Result<Fit, IdentError> {
    let p = s.linear_len() + if s.stribeck { s.dof() } else { 0 };
    if st.rows() <= p {
        return Err(IdentError::TooFewRows {
            rows: st.rows(),
            parameters: p,
        });
    }
    // a joint that barely moves: its friction is not separable (the speed
    // must leave the smoothing band of tanh(v/v_s) for Coulomb and viscous
    // friction to differ)
    let still: Vec<String> = (0..s.dof())
        .filter(|&i| st.velocity_rms(i) < MIN_VELOCITY_RMS_BANDS * s.smoothing[i])
        .flat_map(|i| {
            let j = &s.joints[i];
            let mut v = vec![format!("{j}.coulomb")];
            if s.stribeck {
                v.push(format!("{j}.stiction"));
            }
            v.push(format!("{j}.viscous"));
            if s.stribeck {
                v.push(format!("{j}.stribeck"));
            }
            v
        })
        .collect();
    if !still.is_empty() {
        let a = st.matrix(s, f4_start);
        let cond = a.svd(false, false).singular_values;
        return Err(IdentError::Unidentifiable {
            parameters: still,
            condition: cond.max() / cond.min(),
        });
    }
    let mut f4 = f4_start.map(|v| v.clamp(STRIBECK_RANGE.0, STRIBECK_RANGE.1));
    let a0 = st.matrix(s, &f4);
    let (condition_number, condition_number_scaled) = check_rank(&a0, s)?;

    let mut weights = vec![1.0; s.dof()];
    let (mut x, mut f4_fit) = solve(st, s, &weights, &mut f4);
    if method == FitMethod::Wls {
        let r = residual(st, s, &x, &f4_fit);
        let dof_ratio = st.rows() as f64 / (st.rows() - p) as f64;
        for (i, w) in weights.iter_mut().enumerate() {
            let (ss, cnt) = joint_sum_sq(st, &r, i);
            let var = ss / cnt.max(1) as f64 * dof_ratio;
            *w = if var > 0.0 { 1.0 / var } else { 1.0 };
        }
        // normalise so the largest weight is 1 (the solution does not change)
        let wmax = weights.iter().copied().fold(0.0, f64::max);
        for w in &mut weights {
            *w /= wmax;
        }
        f4 = f4_fit.clone();
        (x, f4_fit) = solve(st, s, &weights, &mut f4);
    }
    let r = residual(st, s, &x, &f4_fit);
    let residual_rms = joint_rms(st, &r);
    let std_err = standard_errors(st, s, &x, &f4_fit, &weights, &r, p);
    Ok(Fit {
        linear: x,
        stribeck: f4_fit,
        std_err,
        weights,
        residual_rms,
        condition_number,
        condition_number_scaled,
        rows: st.rows(),
    })
}

fn joint_sum_sq(st: &Stacked, r: &DVector<f64>, i: usize) -> (f64, usize) {
    let mut ss = 0.0;
    let mut cnt = 0;
    for (k, &j) in st.joint.iter().enumerate() {
        if j == i {
            ss += r[k] * r[k];
            cnt += 1;
        }
    }
    (ss, cnt)
}

/// RMS of a per-row quantity `r` (e.g. a residual) per joint.
#[must_use]
pub fn joint_rms(st: &Stacked, r: &DVector<f64>) -> Vec<f64> {
    let n = st.joint.iter().max().map_or(0, |m| m + 1);
    (0..n)
        .map(|i| {
            let (ss, cnt) = joint_sum_sq(st, r, i);
            #[allow(clippy::cast_precision_loss)]
            let m = ss / cnt.max(1) as f64;
            m.sqrt()
        })
        .collect()
}

/// Residual `y − A(f4) x`.
#[must_use]
pub fn residual(st: &Stacked, s: &Structure, x: &DVector<f64>, f4: &DVector<f64>) -> DVector<f64> {
    &st.y - st.predict(s, x, f4)
}

/// Condition numbers of `a` (raw and column-scaled); rank deficiency of
/// the column-scaled matrix is reported with the parameters involved.
fn check_rank(a: &DMatrix<f64>, s: &Structure) -> Result<(f64, f64), IdentError> {
    let names = s.names();
    let norms: Vec<f64> = a.column_iter().map(|c| c.norm()).collect();
    let max_norm = norms.iter().copied().fold(0.0, f64::max);
    let mut unidentifiable: Vec<String> = norms
        .iter()
        .enumerate()
        .filter(|(_, &nrm)| nrm <= 1e-10 * max_norm)
        .map(|(j, _)| names[j].clone())
        .collect();
    let mut scaled = a.clone();
    for (j, mut c) in scaled.column_iter_mut().enumerate() {
        if norms[j] > 0.0 {
            c /= norms[j];
        }
    }
    let sv = scaled.clone().svd(false, false).singular_values;
    let smax = sv.max();
    let smin = sv.min();
    let cond_scaled = smax / smin;
    if unidentifiable.is_empty() && cond_scaled > 1e8 {
        // the parameters in the near-null space of the scaled Gram matrix
        let g = scaled.tr_mul(&scaled);
        let eig = SymmetricEigen::new(g);
        let lmax = eig.eigenvalues.max();
        for (k, &l) in eig.eigenvalues.iter().enumerate() {
            if l <= 1e-16 * lmax {
                for (j, &c) in eig.eigenvectors.column(k).iter().enumerate() {
                    if c.abs() > 0.2 && !unidentifiable.contains(&names[j]) {
                        unidentifiable.push(names[j].clone());
                    }
                }
            }
        }
        if unidentifiable.is_empty() {
            unidentifiable.push("(a combination of parameters)".to_owned());
        }
    }
    if !unidentifiable.is_empty() {
        // the Stribeck exponent of a joint whose friction is not excited
        if s.stribeck {
            for (i, j) in s.joints.iter().enumerate() {
                let name = format!("{j}.coulomb");
                if unidentifiable.contains(&name) {
                    unidentifiable.push(names[s.linear_len() + i].clone());
                }
            }
        }
        return Err(IdentError::Unidentifiable {
            parameters: unidentifiable,
            condition: cond_scaled,
        });
    }
    let sv_raw = a.clone().svd(false, false).singular_values;
    Ok((sv_raw.max() / sv_raw.min(), cond_scaled))
}

/// Weighted normal equations `G = AᵀWA`, `h = AᵀWy`.
fn normal(st: &Stacked, a: &DMatrix<f64>, w: &[f64]) -> (DMatrix<f64>, DVector<f64>) {
    let mut aw = a.clone();
    let mut yw = st.y.clone();
    for r in 0..st.rows() {
        let sw = w[st.joint[r]].sqrt();
        aw.row_mut(r).scale_mut(sw);
        yw[r] *= sw;
    }
    (aw.tr_mul(&aw), aw.tr_mul(&yw))
}

/// Solves `G x = h` with Jacobi scaling and Cholesky; `None` if singular.
fn solve_spd(g: &DMatrix<f64>, h: &DVector<f64>) -> Option<DVector<f64>> {
    let d: DVector<f64> = g
        .diagonal()
        .map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 1.0 });
    let gs = DMatrix::from_fn(g.nrows(), g.ncols(), |i, j| g[(i, j)] * d[i] * d[j]);
    let hs = h.component_mul(&d);
    let chol = gs.cholesky()?;
    Some(chol.solve(&hs).component_mul(&d))
}

/// Variable projection over the Stribeck exponents, then the joint polish.
fn solve(
    st: &Stacked,
    s: &Structure,
    w: &[f64],
    f4: &mut DVector<f64>,
) -> (DVector<f64>, DVector<f64>) {
    let mut a = st.matrix(s, f4);
    let (mut g, mut h) = normal(st, &a, w);
    let yy: f64 = (0..st.rows())
        .map(|r| w[st.joint[r]] * st.y[r] * st.y[r])
        .sum();
    if s.stribeck {
        let nb = s.base.len();
        let fp = s.friction_per_joint();
        let rows_of: Vec<Vec<usize>> = (0..s.dof())
            .map(|i| (0..st.rows()).filter(|&r| st.joint[r] == i).collect())
            .collect();
        // projected cost with joint i's exponent set to exp(u)
        let set = |i: usize,
                   u: f64,
                   a: &mut DMatrix<f64>,
                   g: &mut DMatrix<f64>,
                   h: &mut DVector<f64>|
         -> f64 {
            let c = nb + fp * i + 1;
            let col = st.stiction_column(s, i, u.exp());
            for (kk, &r) in rows_of[i].iter().enumerate() {
                a[(r, c)] = col[kk];
            }
            let wi = w[i];
            for k in 0..a.ncols() {
                let mut acc = 0.0;
                for &r in &rows_of[i] {
                    acc += a[(r, c)] * a[(r, k)];
                }
                g[(c, k)] = wi * acc;
                g[(k, c)] = wi * acc;
            }
            h[c] = wi * rows_of[i].iter().map(|&r| a[(r, c)] * st.y[r]).sum::<f64>();
            match solve_spd(g, h) {
                Some(x) => yy - h.dot(&x),
                None => f64::INFINITY,
            }
        };
        let (lo, hi) = (STRIBECK_RANGE.0.ln(), STRIBECK_RANGE.1.ln());
        let grid = 49;
        for _cycle in 0..2 {
            for i in 0..s.dof() {
                let step = (hi - lo) / (grid - 1) as f64;
                let mut best = (f64::INFINITY, 0usize);
                for k in 0..grid {
                    let cst = set(i, lo + step * k as f64, &mut a, &mut g, &mut h);
                    if cst < best.0 {
                        best = (cst, k);
                    }
                }
                // golden section in the bracket around the best grid point
                let (mut x0, mut x3) = (
                    lo + step * best.1.saturating_sub(1) as f64,
                    lo + step * (best.1 + 1).min(grid - 1) as f64,
                );
                let gr = 0.5 * (5f64.sqrt() - 1.0);
                let mut x1 = x3 - gr * (x3 - x0);
                let mut x2 = x0 + gr * (x3 - x0);
                let mut c1 = set(i, x1, &mut a, &mut g, &mut h);
                let mut c2 = set(i, x2, &mut a, &mut g, &mut h);
                while x3 - x0 > 1e-7 {
                    if c1 < c2 {
                        x3 = x2;
                        x2 = x1;
                        c2 = c1;
                        x1 = x3 - gr * (x3 - x0);
                        c1 = set(i, x1, &mut a, &mut g, &mut h);
                    } else {
                        x0 = x1;
                        x1 = x2;
                        c1 = c2;
                        x2 = x0 + gr * (x3 - x0);
                        c2 = set(i, x2, &mut a, &mut g, &mut h);
                    }
                }
                let u = 0.5 * (x0 + x3);
                set(i, u, &mut a, &mut g, &mut h);
                f4[i] = u.exp();
            }
        }
    }
    let x = solve_spd(&g, &h).unwrap_or_else(|| DVector::zeros(s.linear_len()));
    if s.stribeck {
        polish(st, s, w, x, f4.clone())
    } else {
        // one refinement step with the explicit residual
        let r = residual(st, s, &x, f4);
        let a = st.matrix(s, f4);
        let (g, _) = normal(st, &a, w);
        let rhs = weighted_tr_mul(st, &a, &r, w);
        let dx = solve_spd(&g, &rhs).unwrap_or_else(|| DVector::zeros(x.len()));
        (x + dx, f4.clone())
    }
}

fn weighted_tr_mul(st: &Stacked, a: &DMatrix<f64>, r: &DVector<f64>, w: &[f64]) -> DVector<f64> {
    let wr = DVector::from_fn(r.len(), |k, _| w[st.joint[k]] * r[k]);
    a.tr_mul(&wr)
}

/// Jacobian of the prediction with respect to `[x, f4]`.
fn jacobian(st: &Stacked, s: &Structure, x: &DVector<f64>, f4: &DVector<f64>) -> DMatrix<f64> {
    let a = st.matrix(s, f4);
    let pl = s.linear_len();
    let mut j = DMatrix::zeros(st.rows(), pl + s.dof());
    j.columns_mut(0, pl).copy_from(&a);
    let nb = s.base.len();
    let fp = s.friction_per_joint();
    let n = s.dof();
    for i in 0..n {
        let fs = x[nb + fp * i + 1];
        let slope = st.stiction_slope(s, i, f4[i]);
        for (kk, d) in slope.iter().enumerate() {
            j[(kk * n + i, pl + i)] = fs * d;
        }
    }
    j
}

fn wcost(st: &Stacked, r: &DVector<f64>, w: &[f64]) -> f64 {
    (0..r.len()).map(|k| w[st.joint[k]] * r[k] * r[k]).sum()
}

/// Levenberg–Marquardt on all parameters (Marquardt 1963, with the
/// diagonal scaling of Moré 1978).
fn polish(
    st: &Stacked,
    s: &Structure,
    w: &[f64],
    mut x: DVector<f64>,
    mut f4: DVector<f64>,
) -> (DVector<f64>, DVector<f64>) {
    let pl = s.linear_len();
    let mut r = residual(st, s, &x, &f4);
    let mut cost = wcost(st, &r, w);
    let mut mu = 1e-6;
    for _ in 0..60 {
        let j = jacobian(st, s, &x, &f4);
        let (g, _) = normal(st, &j, w);
        let rhs = weighted_tr_mul(st, &j, &r, w);
        let mut accepted = false;
        for _ in 0..12 {
            let mut gd = g.clone();
            for k in 0..gd.nrows() {
                gd[(k, k)] += mu * g[(k, k)].max(1e-300);
            }
            let Some(d) = solve_spd(&gd, &rhs) else {
                mu *= 10.0;
                continue;
            };
            let xn = &x + d.rows(0, pl);
            let fn_ = &f4 + d.rows(pl, s.dof());
            if fn_.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
                mu *= 10.0;
                continue;
            }
            let rn = residual(st, s, &xn, &fn_);
            let cn = wcost(st, &rn, w);
            if cn <= cost {
                let small = d
                    .iter()
                    .zip(x.iter().chain(f4.iter()))
                    .all(|(dv, v)| dv.abs() <= 1e-13 * v.abs().max(1e-9));
                x = xn;
                f4 = fn_;
                r = rn;
                let converged = small || cost - cn <= 1e-15 * cost;
                cost = cn;
                mu = (mu * 0.1).max(1e-12);
                accepted = true;
                if converged {
                    return (x, f4);
                }
                break;
            }
            mu *= 10.0;
        }
        if !accepted {
            break;
        }
    }
    (x, f4)
}

fn standard_errors(
    st: &Stacked,
    s: &Structure,
    x: &DVector<f64>,
    f4: &DVector<f64>,
    w: &[f64],
    r: &DVector<f64>,
    p: usize,
) -> DVector<f64> {
    let j = if s.stribeck {
        jacobian(st, s, x, f4)
    } else {
        st.matrix(s, f4)
    };
    let (g, _) = normal(st, &j, w);
    let sigma2 = wcost(st, r, w) / (st.rows() - p) as f64;
    let d: DVector<f64> = g
        .diagonal()
        .map(|v| if v > 0.0 { 1.0 / v.sqrt() } else { 0.0 });
    let gs = DMatrix::from_fn(p, p, |a, b| g[(a, b)] * d[a] * d[b]);
    let eig = SymmetricEigen::new(gs);
    let lmax = eig.eigenvalues.max();
    let mut var = DVector::zeros(p);
    for (k, &l) in eig.eigenvalues.iter().enumerate() {
        let v = eig.eigenvectors.column(k);
        for a in 0..p {
            let c = v[a];
            if l > 1e-14 * lmax {
                var[a] += c * c / l;
            } else if c.abs() > 1e-6 {
                var[a] = f64::INFINITY;
            }
        }
    }
    DVector::from_fn(p, |a, _| {
        if d[a] == 0.0 {
            f64::INFINITY
        } else {
            (sigma2 * var[a]).sqrt() * d[a]
        }
    })
}
