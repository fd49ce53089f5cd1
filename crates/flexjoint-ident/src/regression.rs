//! The identification model: the link-side joint torque as a linear
//! function of the base inertial parameters and the Coulomb, stiction and
//! viscous friction coefficients, nonlinear only in the Stribeck exponents.

use flexjoint_core::{JointParams, Stribeck};
use flexjoint_model::{base_regressor, BaseParameters, Data, Model};
use nalgebra::{DMatrix, DVector};

use crate::filter::Butterworth2;
use crate::IdentError;

/// The columns of the identification regressor (paper eq. 3, written on
/// the link side as in eq. 4):
///
/// ```text
/// τ_s,i = K_i (θ_i/N_i − q_i) = [Y_B(q, q̇, q̈) β]_i
///         + f_i1 s(q̇_i) + f_i2 e^(−f_i4 |q̇_i|) s(q̇_i) + f_i3 q̇_i,   s(v) = tanh(v / v_s,i)
/// ```
///
/// `β` are the base parameters of [`BaseParameters`] (inertia and
/// gravity together, Gautier & Khalil 1990), `f_i1 … f_i4` the Stribeck
/// coefficients of paper eq. (2) with the smoothing velocity `v_s` of the
/// model (a known regularisation, not identified). Without `stribeck` the
/// `f_i2`, `f_i4` columns are left out.
#[derive(Debug, Clone)]
pub struct Structure {
    /// Base parameters of the model.
    pub base: BaseParameters,
    /// Smoothing velocity per joint.
    pub smoothing: Vec<f64>,
    /// Whether the stiction term is fitted.
    pub stribeck: bool,
    /// Joint names.
    pub joints: Vec<String>,
}

impl Structure {
    /// The structure of `model` with the smoothing velocities of `joints`.
    ///
    /// # Errors
    /// [`IdentError::Model`] if the base parameters cannot be computed.
    pub fn new(model: &Model, joints: &[JointParams], stribeck: bool) -> Result<Self, IdentError> {
        let base = BaseParameters::compute(model)?;
        Ok(Self {
            base,
            smoothing: joints
                .iter()
                .map(|j| j.friction.smoothing_velocity)
                .collect(),
            stribeck,
            joints: model.joint_names().map(str::to_owned).collect(),
        })
    }

    /// Degrees of freedom.
    #[must_use]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// A friction law carrying only joint `i`'s smoothing velocity: its
    /// [`Stribeck::smooth_sign`] is the regularised sign `s(v)` of the
    /// friction columns.
    fn sign(&self, i: usize) -> Stribeck {
        Stribeck {
            smoothing_velocity: self.smoothing[i],
            ..Stribeck::none()
        }
    }

    /// Friction coefficients per joint that enter linearly (Coulomb,
    /// stiction, viscous; or Coulomb, viscous).
    #[must_use]
    pub fn friction_per_joint(&self) -> usize {
        if self.stribeck {
            3
        } else {
            2
        }
    }

    /// Number of linear parameters (base parameters and linear friction).
    #[must_use]
    pub fn linear_len(&self) -> usize {
        self.base.len() + self.friction_per_joint() * self.dof()
    }

    /// Names of the linear parameters, then (with `stribeck`) one Stribeck
    /// exponent per joint.
    #[must_use]
    pub fn names(&self) -> Vec<String> {
        let mut v: Vec<String> = self.base.names().to_vec();
        for j in &self.joints {
            v.push(format!("{j}.coulomb"));
            if self.stribeck {
                v.push(format!("{j}.stiction"));
            }
            v.push(format!("{j}.viscous"));
        }
        if self.stribeck {
            v.extend(self.joints.iter().map(|j| format!("{j}.stribeck")));
        }
        v
    }

    /// The parameter vector of a model and its friction: `β`, the linear
    /// friction coefficients and the Stribeck exponents.
    ///
    /// # Errors
    /// [`IdentError::Model`] for a model of another size.
    pub fn parameters_of(
        &self,
        model: &Model,
        joints: &[JointParams],
    ) -> Result<(DVector<f64>, DVector<f64>), IdentError> {
        let beta = self.base.from_standard(&model.inertial_parameters())?;
        let mut lin = Vec::with_capacity(self.linear_len());
        lin.extend(beta.iter());
        for j in joints {
            lin.push(j.friction.coulomb);
            if self.stribeck {
                lin.push(j.friction.stiction);
            }
            lin.push(j.friction.viscous);
        }
        let f4 = if self.stribeck {
            joints.iter().map(|j| j.friction.stribeck).collect()
        } else {
            Vec::new()
        };
        Ok((DVector::from_vec(lin), DVector::from_vec(f4)))
    }
}

/// Kinematic samples and measured joint torques, stacked for the fit.
#[derive(Debug, Clone)]
pub struct Samples {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Link positions per sample.
    pub q: Vec<DVector<f64>>,
    /// Link velocities.
    pub qd: Vec<DVector<f64>>,
    /// Link accelerations.
    pub qdd: Vec<DVector<f64>>,
    /// Measured link-side joint torques.
    pub tau: Vec<DVector<f64>>,
}

impl Samples {
    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.q.len()
    }

    /// True without samples.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }
}

/// The stacked regression of a sample set. Row `k·n + i` is joint `i` at
/// kept sample `k`.
///
/// With a parallel filter (Gautier 1997, "Dynamic identification of robots
/// with power model", §4), every regressor column and the measured torque
/// are evaluated at the full sample rate, low-pass filtered alike
/// (zero-phase) and then decimated: the filter acts on both sides of
/// `τ = A x` in the same way, so nonlinear columns such as `tanh(q̇/v_s)`
/// stay consistent with the torque they explain even where they switch
/// faster than the filter.
#[derive(Debug, Clone)]
pub struct Stacked {
    /// `Y_B` rows, `(kept·n) × len(β)`.
    pub yb: DMatrix<f64>,
    /// Measured torque of each row.
    pub y: DVector<f64>,
    /// Joint of each row.
    pub joint: Vec<usize>,
    /// Full-rate joint velocities `vfull[i][k]`.
    vfull: Vec<Vec<f64>>,
    /// Full-rate indices of the kept samples.
    kept: Vec<usize>,
    filter: Option<Butterworth2>,
}

impl Stacked {
    /// Evaluates the base regressor at every sample and keeps `kept` (all
    /// samples when `None`); with `filter`, columns and torques are
    /// filtered at the full rate first.
    ///
    /// # Errors
    /// [`IdentError::Model`] for samples of the wrong size.
    pub fn new(
        model: &Model,
        s: &Structure,
        samples: &Samples,
        kept: Option<Vec<usize>>,
        filter: Option<Butterworth2>,
    ) -> Result<Self, IdentError> {
        let n = s.dof();
        let m = samples.len();
        let kept = kept.unwrap_or_else(|| (0..m).collect());
        let nb = s.base.len();
        let mut data = Data::new(model);
        // full-rate columns per joint: full[i][c][k]
        let mut full = vec![vec![vec![0.0; m]; nb]; n];
        for k in 0..m {
            let r = base_regressor(
                model,
                &mut data,
                &s.base,
                &samples.q[k],
                &samples.qd[k],
                &samples.qd[k],
                &samples.qdd[k],
            )?;
            for (i, cols) in full.iter_mut().enumerate() {
                for (c, col) in cols.iter_mut().enumerate() {
                    col[k] = r[(i, c)];
                }
            }
        }
        let mut tau: Vec<Vec<f64>> = (0..n)
            .map(|i| samples.tau.iter().map(|t| t[i]).collect())
            .collect();
        if let Some(f) = &filter {
            for col in full.iter_mut().flatten() {
                *col = f.filtfilt(col);
            }
            for t in &mut tau {
                *t = f.filtfilt(t);
            }
        }
        let rows = kept.len() * n;
        let mut yb = DMatrix::zeros(rows, nb);
        let mut y = DVector::zeros(rows);
        let mut joint = Vec::with_capacity(rows);
        for (kk, &k) in kept.iter().enumerate() {
            for i in 0..n {
                let r = kk * n + i;
                for c in 0..nb {
                    yb[(r, c)] = full[i][c][k];
                }
                y[r] = tau[i][k];
                joint.push(i);
            }
        }
        let vfull = (0..n)
            .map(|i| samples.qd.iter().map(|v| v[i]).collect())
            .collect();
        Ok(Self {
            yb,
            y,
            joint,
            vfull,
            kept,
            filter,
        })
    }

    /// Rows.
    #[must_use]
    pub fn rows(&self) -> usize {
        self.y.len()
    }

    /// RMS of joint `i`'s velocity over the kept samples.
    #[must_use]
    pub fn velocity_rms(&self, i: usize) -> f64 {
        let ss: f64 = self.kept.iter().map(|&k| self.vfull[i][k].powi(2)).sum();
        #[allow(clippy::cast_precision_loss)]
        let m = self.kept.len().max(1) as f64;
        (ss / m).sqrt()
    }

    /// Number of joints.
    fn dof(&self) -> usize {
        self.vfull.len()
    }

    /// A friction column of joint `i` at the kept samples, computed from the
    /// full-rate velocities by `f` (then filtered and decimated).
    pub fn friction_column(&self, i: usize, f: impl Fn(f64) -> f64) -> Vec<f64> {
        let col: Vec<f64> = self.vfull[i].iter().map(|&v| f(v)).collect();
        let col = match &self.filter {
            Some(flt) => flt.filtfilt(&col),
            None => col,
        };
        self.kept.iter().map(|&k| col[k]).collect()
    }

    /// The three friction columns of joint `i` (Coulomb, stiction for
    /// exponent `f4`, viscous) at the kept samples.
    fn friction_columns(&self, s: &Structure, i: usize, f4: f64) -> [Vec<f64>; 3] {
        let f = s.sign(i);
        [
            self.friction_column(i, |v| f.smooth_sign(v)),
            self.friction_column(i, |v| (-f4 * v.abs()).exp() * f.smooth_sign(v)),
            self.friction_column(i, |v| v),
        ]
    }

    /// The stiction column of joint `i` for exponent `f4`.
    #[must_use]
    pub fn stiction_column(&self, s: &Structure, i: usize, f4: f64) -> Vec<f64> {
        let f = s.sign(i);
        self.friction_column(i, |v| (-f4 * v.abs()).exp() * f.smooth_sign(v))
    }

    /// `∂/∂f4` of the stiction column of joint `i` (per unit stiction).
    #[must_use]
    pub fn stiction_slope(&self, s: &Structure, i: usize, f4: f64) -> Vec<f64> {
        let f = s.sign(i);
        self.friction_column(i, |v| -v.abs() * (-f4 * v.abs()).exp() * f.smooth_sign(v))
    }

    /// The full linear regressor `[Y_B, friction columns]` for Stribeck
    /// exponents `f4` (ignored without `stribeck`).
    #[must_use]
    pub fn matrix(&self, s: &Structure, f4: &DVector<f64>) -> DMatrix<f64> {
        let nb = s.base.len();
        let fp = s.friction_per_joint();
        let n = self.dof();
        let mut a = DMatrix::zeros(self.rows(), s.linear_len());
        a.columns_mut(0, nb).copy_from(&self.yb);
        for i in 0..n {
            let [coul, stic, visc] = self.friction_columns(s, i, f4.get(i).copied().unwrap_or(0.0));
            let c = nb + fp * i;
            for kk in 0..self.kept.len() {
                let r = kk * n + i;
                a[(r, c)] = coul[kk];
                if s.stribeck {
                    a[(r, c + 1)] = stic[kk];
                    a[(r, c + 2)] = visc[kk];
                } else {
                    a[(r, c + 1)] = visc[kk];
                }
            }
        }
        a
    }

    /// Predicted torques `A(f4) x`.
    #[must_use]
    pub fn predict(&self, s: &Structure, x: &DVector<f64>, f4: &DVector<f64>) -> DVector<f64> {
        self.matrix(s, f4) * x
    }
}
