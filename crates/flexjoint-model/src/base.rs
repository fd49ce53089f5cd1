//! Base (identifiable) inertial parameters of the regressor.

use nalgebra::{DMatrix, DVector};

use crate::error::check_len;
use crate::{regressor, Data, JointKind, Model, ModelError};

/// Names of the 10 standard parameters of a body, in the order of
/// [`RigidInertia::to_parameters`](crate::spatial::RigidInertia::to_parameters).
pub const PARAMETER_SUFFIXES: [&str; 10] = [
    "m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz",
];

/// Names `"<link>.<parameter>"` of the `10·dof` standard parameters.
#[must_use]
pub fn parameter_names(model: &Model) -> Vec<String> {
    model
        .bodies()
        .iter()
        .flat_map(|b| {
            PARAMETER_SUFFIXES
                .iter()
                .map(move |s| format!("{}.{s}", b.link))
        })
        .collect()
}

/// The base parameters of the regressor: a minimal set of combinations
/// `β = P π` of the standard parameters with `Y(q, q̇, q̇_r, q̈_r) π =
/// Y_B(q, q̇, q̇_r, q̈_r) β` at every state, where `Y_B` keeps the
/// independent columns of `Y`.
///
/// Computed numerically (Gautier 1991, "Numerical calculation of the base
/// inertial parameters of robots"): the regressor is stacked at random
/// states; columns are taken in their natural order and kept when they are
/// not a linear combination of the kept ones (Gram–Schmidt with a relative
/// tolerance); the dependent columns satisfy `W_D = W_B K`, so
/// `β = π_B + K π_D`.
///
/// # Example
/// ```
/// use flexjoint_model::{BaseParameters, Model};
/// let urdf = r#"<robot name="p"><link name="base"/>
///   <link name="arm"><inertial><origin xyz="0 0 -0.5"/><mass value="1"/>
///   <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
///   <joint name="j" type="continuous"><parent link="base"/><child link="arm"/>
///   <axis xyz="0 1 0"/></joint></robot>"#;
/// let model = Model::from_urdf_str(urdf, "p.urdf")?;
/// let base = BaseParameters::compute(&model)?;
/// // a pendulum about y: only I_yy (about the axis), m·x and m·z act
/// assert_eq!(base.len(), 3);
/// # Ok::<(), flexjoint_model::ModelError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct BaseParameters {
    independent: Vec<usize>,
    projection: DMatrix<f64>,
    names: Vec<String>,
}

impl BaseParameters {
    /// Base parameters of `model` from 30 random states (seed fixed, so the
    /// result is reproducible).
    ///
    /// # Errors
    /// Propagates [`ModelError`] from the regressor (not expected for a
    /// valid model).
    pub fn compute(model: &Model) -> Result<Self, ModelError> {
        Self::compute_with(model, 30, 0x5eed_f1e7)
    }

    /// Base parameters from `samples` random states drawn with `seed`.
    ///
    /// # Errors
    /// Propagates [`ModelError`] from the regressor.
    pub fn compute_with(model: &Model, samples: usize, seed: u64) -> Result<Self, ModelError> {
        let n = model.dof();
        let p = 10 * n;
        let mut data = Data::new(model);
        let mut rng = SplitMix64(seed);
        let rows = samples.max(1) * n;
        let mut w = DMatrix::zeros(rows, p);
        let mut q = DVector::zeros(n);
        let mut v = DVector::zeros(n);
        let mut vr = DVector::zeros(n);
        let mut ar = DVector::zeros(n);
        for s in 0..samples.max(1) {
            for (i, b) in model.bodies().iter().enumerate() {
                q[i] = match b.kind {
                    JointKind::Revolute => rng.uniform(-std::f64::consts::PI, std::f64::consts::PI),
                    JointKind::Prismatic => rng.uniform(-0.5, 0.5),
                };
                v[i] = rng.uniform(-2.0, 2.0);
                vr[i] = rng.uniform(-2.0, 2.0);
                ar[i] = rng.uniform(-2.0, 2.0);
            }
            let y = regressor(model, &mut data, &q, &v, &vr, &ar)?;
            w.rows_mut(s * n, n).copy_from(y);
        }
        Ok(Self::from_stacked(&w, &crate::base::parameter_names(model)))
    }

    /// Base parameters of a stacked regressor `W` whose columns are named
    /// by `names`.
    fn from_stacked(w: &DMatrix<f64>, names: &[String]) -> Self {
        let p = w.ncols();
        let max_norm = (0..p).map(|j| w.column(j).norm()).fold(0.0, f64::max);
        let mut basis: Vec<DVector<f64>> = Vec::new();
        let mut independent = Vec::new();
        let mut dependent = Vec::new();
        for j in 0..p {
            let col = w.column(j).into_owned();
            let norm = col.norm();
            let mut r = col.clone();
            for _ in 0..2 {
                for b in &basis {
                    let c = b.dot(&r);
                    r.axpy(-c, b, 1.0);
                }
            }
            let rn = r.norm();
            if norm > 1e-12 * max_norm.max(f64::MIN_POSITIVE) && rn > 1e-8 * norm {
                basis.push(r / rn);
                independent.push(j);
            } else {
                dependent.push(j);
            }
        }
        let wb = w.select_columns(&independent);
        let wd = w.select_columns(&dependent);
        let k = if dependent.is_empty() || independent.is_empty() {
            DMatrix::zeros(independent.len(), dependent.len())
        } else {
            // W_B = Q R with Q the orthonormal Gram–Schmidt basis and
            // R = Qᵀ W_B upper triangular, so K = R⁻¹ Qᵀ W_D. (nalgebra's
            // SVD solve lost up to 1e-4 relative accuracy here even for
            // well-conditioned W_B, cf. dimforge/nalgebra#1172.)
            let q = DMatrix::from_columns(&basis);
            q.tr_mul(&wb)
                .solve_upper_triangular(&q.tr_mul(&wd))
                .unwrap_or_else(|| DMatrix::zeros(independent.len(), dependent.len()))
        };
        let mut projection = DMatrix::zeros(independent.len(), p);
        for (r, &j) in independent.iter().enumerate() {
            projection[(r, j)] = 1.0;
        }
        for (c, &j) in dependent.iter().enumerate() {
            for r in 0..independent.len() {
                let kv = k[(r, c)];
                projection[(r, j)] = if kv.abs() < 1e-10 { 0.0 } else { kv };
            }
        }
        let names = independent
            .iter()
            .enumerate()
            .map(|(r, &j)| {
                let mut s = names[j].clone();
                for &d in &dependent {
                    let kv = projection[(r, d)];
                    if kv != 0.0 {
                        s.push_str(&format!(
                            " {} {:.6}·{}",
                            if kv < 0.0 { "-" } else { "+" },
                            kv.abs(),
                            names[d]
                        ));
                    }
                }
                s
            })
            .collect();
        Self {
            independent,
            projection,
            names,
        }
    }

    /// Number of base parameters.
    #[must_use]
    pub fn len(&self) -> usize {
        self.independent.len()
    }

    /// True when the regressor is identically zero.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.independent.is_empty()
    }

    /// Indices of the regressor columns kept in `Y_B`.
    #[must_use]
    pub fn columns(&self) -> &[usize] {
        &self.independent
    }

    /// The map `P` (`len × 10·dof`) with `β = P π`.
    #[must_use]
    pub fn projection(&self) -> &DMatrix<f64> {
        &self.projection
    }

    /// Human-readable names of the base parameters, e.g.
    /// `"link2.Izz + 1.000000·link3.m"`.
    #[must_use]
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// `β = P π`.
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] when `pi` has the wrong length.
    pub fn from_standard(&self, pi: &DVector<f64>) -> Result<DVector<f64>, ModelError> {
        check_len("inertial parameters", self.projection.ncols(), pi.len())?;
        Ok(&self.projection * pi)
    }

    /// Writes the columns of the full regressor in `data` (from the last
    /// [`regressor`] call) that belong to the base set into `out`
    /// (`dof × len`), without allocating.
    ///
    /// # Errors
    /// [`ModelError::DimensionMismatch`] when `out` has the wrong shape.
    pub fn select(&self, data: &Data, out: &mut DMatrix<f64>) -> Result<(), ModelError> {
        check_len("base regressor rows", data.regressor.nrows(), out.nrows())?;
        check_len("base regressor columns", self.len(), out.ncols())?;
        for (c, &j) in self.independent.iter().enumerate() {
            out.column_mut(c).copy_from(&data.regressor.column(j));
        }
        Ok(())
    }
}

/// Base regressor `Y_B(q, q̇, q̇_r, q̈_r)` (`dof × len`): [`regressor`] followed by
/// [`BaseParameters::select`] into the workspace. `Y_B β = Y π`.
///
/// # Errors
/// [`ModelError::DimensionMismatch`] for wrongly sized inputs.
pub fn base_regressor<'a>(
    model: &Model,
    data: &'a mut Data,
    base: &BaseParameters,
    q: &DVector<f64>,
    v: &DVector<f64>,
    vr: &DVector<f64>,
    ar: &DVector<f64>,
) -> Result<&'a DMatrix<f64>, ModelError> {
    regressor(model, data, q, v, vr, ar)?;
    if data.base_regressor.ncols() != base.len() || data.base_regressor.nrows() != model.dof() {
        // first use with this base set: size the buffer once
        data.base_regressor = DMatrix::zeros(model.dof(), base.len());
    }
    let mut out = std::mem::take(&mut data.base_regressor);
    let r = base.select(data, &mut out);
    data.base_regressor = out;
    r?;
    Ok(&data.base_regressor)
}

/// A small, fast, reproducible generator (SplitMix64, Steele et al. 2014),
/// enough for sampling states; not for statistics.
#[derive(Debug, Clone)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// Random joint states for benchmarks and sampled checks: positions `q`
/// uniform inside each joint's limits (in `[−π, π]` rad or `[−0.5, 0.5]` m
/// where a limit is infinite), velocities `v`, accelerations `a` and
/// reference velocities `vr` uniform in `[−2, 2]`, drawn by [`SplitMix64`]
/// from `seed` (the same seed gives the same states).
#[derive(Debug, Clone)]
pub struct RandomStates {
    /// Positions.
    pub q: Vec<DVector<f64>>,
    /// Velocities.
    pub v: Vec<DVector<f64>>,
    /// Accelerations.
    pub a: Vec<DVector<f64>>,
    /// Reference velocities.
    pub vr: Vec<DVector<f64>>,
}

impl RandomStates {
    /// `count` states of `model`.
    #[must_use]
    pub fn new(model: &Model, count: usize, seed: u64) -> Self {
        let mut rng = SplitMix64(seed);
        let n = model.dof();
        let mut s = Self {
            q: Vec::with_capacity(count),
            v: Vec::with_capacity(count),
            a: Vec::with_capacity(count),
            vr: Vec::with_capacity(count),
        };
        let finite_or = |x: f64, default: f64| if x.is_finite() { x } else { default };
        for _ in 0..count {
            s.q.push(DVector::from_iterator(
                n,
                model.bodies().iter().map(|b| {
                    let range = match b.kind {
                        JointKind::Revolute => std::f64::consts::PI,
                        JointKind::Prismatic => 0.5,
                    };
                    let lo = finite_or(b.limits.lower, -range);
                    rng.uniform(lo, finite_or(b.limits.upper, range))
                }),
            ));
            for out in [&mut s.v, &mut s.a, &mut s.vr] {
                out.push(DVector::from_fn(n, |_, _| rng.uniform(-2.0, 2.0)));
            }
        }
        s
    }
}
