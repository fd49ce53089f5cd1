//! From base parameters back to standard link parameters, without
//! allocating: the map an online estimator needs to update a model.

use nalgebra::{DMatrix, DVector};

use crate::linalg::{cholesky_in_place, cholesky_substitute};
use crate::{BaseParameters, Model};

/// Standard parameters `π` with `P π = β̂` for estimated base parameters
/// `β̂`, close to a prior `π₀` (Gautier & Khalil 1990 for `P`):
///
/// 1. per-body scale factors `α_b`, least squares of
///    `Σ_b α_b P π₀,b ≈ β̂` (a body scaled by `α_b > 0` stays physically
///    valid; an `α_b` that is not positive and finite is set to 1);
/// 2. from `π_s = α ⊙ π₀`, the correction that is smallest relative to the
///    parameter sizes, `s_j = |π_s,j| + 10⁻⁴ ‖π_s‖_∞`:
///    `π = π_s + S² Pᵀ (P S² Pᵀ)⁻¹ (β̂ − P π_s)`.
///
/// `P π = β̂` holds exactly (up to rounding), so a model with `π` has the
/// dynamics of `β̂`; whether its bodies are physically valid is for the
/// caller to check ([`Model::first_invalid_body`]).
/// `flexjoint_ident::standard_parameters` adds a bisection on the
/// correction for offline use. Every buffer is sized at construction;
/// [`StandardMap::map`] does not allocate.
#[derive(Debug, Clone)]
pub struct StandardMap {
    p: DMatrix<f64>,
    pi0: DVector<f64>,
    u: DMatrix<f64>,
    utu: DMatrix<f64>,
    alpha: DVector<f64>,
    pis: DVector<f64>,
    ps2: DMatrix<f64>,
    g: DMatrix<f64>,
    r: DVector<f64>,
    pi: DVector<f64>,
}

impl StandardMap {
    /// The map for the prior `prior` (its standard parameters are `π₀`)
    /// and its base parameters `base`.
    #[must_use]
    pub fn new(prior: &Model, base: &BaseParameters) -> Self {
        let p = base.projection().clone();
        let (nb, n) = (p.nrows(), prior.dof());
        let pi0 = prior.inertial_parameters();
        Self {
            u: DMatrix::zeros(nb, n),
            utu: DMatrix::zeros(n, n),
            alpha: DVector::zeros(n),
            pis: pi0.clone(),
            ps2: DMatrix::zeros(nb, 10 * n),
            g: DMatrix::zeros(nb, nb),
            r: DVector::zeros(nb),
            pi: pi0.clone(),
            pi0,
            p,
        }
    }

    /// Number of base parameters.
    #[must_use]
    pub fn base_len(&self) -> usize {
        self.p.nrows()
    }

    /// The per-body scale factors `α` of the last [`StandardMap::map`].
    #[must_use]
    pub fn body_scale(&self) -> &DVector<f64> {
        &self.alpha
    }

    /// The scaled prior `π_s = α ⊙ π₀` of the last [`StandardMap::map`]
    /// (physically valid when the prior is).
    #[must_use]
    pub fn scaled_prior(&self) -> &DVector<f64> {
        &self.pis
    }

    /// The result of the last [`StandardMap::map`].
    #[must_use]
    pub fn mapped(&self) -> &DVector<f64> {
        &self.pi
    }

    /// The standard parameters for the base parameters in the first
    /// `len(β)` entries of `estimate` (further entries are ignored).
    ///
    /// # Panics
    /// When `estimate` is shorter than `len(β)`.
    pub fn map(&mut self, estimate: &DVector<f64>) -> &DVector<f64> {
        let nb = self.p.nrows();
        let n = self.alpha.len();
        let beta = estimate.rows(0, nb);
        for r in 0..nb {
            for b in 0..n {
                let mut s = 0.0;
                for k in 0..10 {
                    s += self.p[(r, 10 * b + k)] * self.pi0[10 * b + k];
                }
                self.u[(r, b)] = s;
            }
        }
        self.utu.gemm_tr(1.0, &self.u, &self.u, 0.0);
        self.alpha.gemv_tr(1.0, &self.u, &beta, 0.0);
        // a body the base set does not see has a zero column: keep α = 1
        for b in 0..n {
            if self.utu[(b, b)] <= 0.0 {
                self.utu[(b, b)] = 1.0;
                self.alpha[b] = 1.0;
            }
        }
        if cholesky_in_place(&mut self.utu) {
            cholesky_substitute(&self.utu, self.alpha.as_mut_slice());
        } else {
            self.alpha.fill(1.0);
        }
        for a in self.alpha.iter_mut() {
            if !(a.is_finite() && *a > 0.0) {
                *a = 1.0;
            }
        }
        for j in 0..self.pi0.len() {
            self.pis[j] = self.alpha[j / 10] * self.pi0[j];
        }
        let floor = 1e-4 * self.pis.amax();
        for j in 0..self.pis.len() {
            let s2 = (self.pis[j].abs() + floor).powi(2);
            for r in 0..nb {
                self.ps2[(r, j)] = self.p[(r, j)] * s2;
            }
        }
        // G = (P S²) Pᵀ by dot products: nalgebra's dense product would call
        // matrixmultiply, which allocates its packing buffers
        for a in 0..nb {
            for b in 0..nb {
                let mut sum = 0.0;
                for j in 0..self.ps2.ncols() {
                    sum += self.ps2[(a, j)] * self.p[(b, j)];
                }
                self.g[(a, b)] = sum;
            }
        }
        self.r.copy_from(&beta);
        self.r.gemv(-1.0, &self.p, &self.pis, 1.0);
        self.pi.copy_from(&self.pis);
        if cholesky_in_place(&mut self.g) {
            cholesky_substitute(&self.g, self.r.as_mut_slice());
            self.pi.gemv_tr(1.0, &self.ps2, &self.r, 1.0);
        }
        &self.pi
    }
}
