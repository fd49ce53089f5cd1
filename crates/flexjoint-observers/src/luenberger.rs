//! Luenberger observer on the flexible model linearised at an operating
//! point, discretised exactly, with gains by pole placement.

use flexjoint_core::{Error, Estimate, FlexState, JointParams, Measurement, Observer, Stribeck};
use flexjoint_model::Robot;
use nalgebra::{DMatrix, DVector};

use crate::flex::{FlexModel, Layout};
use crate::state::StateObserver;

/// Continuous-time observer poles (1/s, real and negative): two per link
/// channel and two per motor channel, the same for every joint.
#[derive(Debug, Clone, PartialEq)]
pub struct LuenbergerPoles {
    /// Poles of each link channel `(q, q̇)`.
    pub link: [f64; 2],
    /// Poles of each motor channel `(θ, θ̇)` (elastic joints).
    pub motor: [f64; 2],
}

impl LuenbergerPoles {
    /// The roots of the EHGO's link polynomial `s² + 3 s + 2` over
    /// ε = 0.06, `−1/ε` and `−2/ε` (−16.7 and −33.3 1/s), for every channel.
    #[must_use]
    pub fn paper() -> Self {
        let e = 0.06;
        Self {
            link: [-1.0 / e, -2.0 / e],
            motor: [-1.0 / e, -2.0 / e],
        }
    }

    fn validate(&self) -> Result<(), Error> {
        for (key, p) in [
            ("observer.link_poles", self.link),
            ("observer.motor_poles", self.motor),
        ] {
            for v in p {
                if !(v.is_finite() && v < 0.0) {
                    return Err(Error::InvalidParameter {
                        name: key.to_owned(),
                        value: v,
                        reason: "observer poles must be finite and negative (1/s)".to_owned(),
                    });
                }
            }
        }
        Ok(())
    }
}

/// A Luenberger observer (Luenberger 1971) on the robot's flexible model
/// linearised at an operating point `x₀ = (q₀, 0, θ₀, 0)`:
///
/// ```text
/// ẋ = A (x − x₀) + B τ + c,   c = f(x₀, 0),   y = C x = (q, θ_e)
/// ```
///
/// with `A = ∂f/∂x` (central differences) of paper eq. (1) in the
/// observer's model, gravity linearised as `Ĝ(q₀) + ∂Ĝ/∂q (q − q₀)`,
/// friction reduced to its viscous part `f₃ q̇` (the Coulomb and Stribeck
/// terms are not linearisable at rest), and `B = ∂f/∂τ`. The model is
/// discretised exactly for a zero-order hold on τ at the period `T`,
/// `Φ = e^{AT}`, `[Γ, γ] = ∫₀ᵀ e^{As} ds [B, c]` (one matrix exponential of
/// the augmented matrix), and the observer is a current estimator
/// (Franklin, Powell & Workman, *Digital Control*, §8.2):
///
/// ```text
/// x̄ = x₀ + Φ (x̂ − x₀) + Γ τ + γ,    x̂ ← x̄ + L (y_k − C x̄)
/// ```
///
/// so the estimation error obeys `e⁺ = (I − L C) Φ e` on the linear model.
/// `L = Φ⁻¹ L_p` with `L_p` placing the eigenvalues of `Φ − L_p C` at
/// `z = e^{pT}` for the configured continuous poles `p`, two per measured
/// channel. The placement is exact for any coupling: with the positions
/// `P` and velocities `V` of the reduced state, `L_p` makes
/// `Φ − L_p C` similar to `[[A₁ − W, I], [W (A₁ − W) − A₀, W]]`,
/// `W = Φ_PV Φ_VV Φ_PV⁻¹`, whose characteristic polynomial is
/// `det(z² I − A₁ z + A₀)` with the diagonal `A₁ = diag(z₁ + z₂)`,
/// `A₀ = diag(z₁ z₂)` of each channel's poles (docs/observers.md).
///
/// State layout ([`StateObserver`]): the reduced state `(q̂, q̂̇, θ̂_e, θ̂̇_e)`;
/// σ̂ = 0. The update allocates nothing (matrix–vector products into
/// preallocated buffers); a period other than the designed one triggers a
/// new design (which allocates).
#[derive(Debug, Clone)]
pub struct Luenberger {
    layout: Layout,
    ratio: Vec<f64>,
    poles: LuenbergerPoles,
    period: f64,
    x0: DVector<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    c0: DVector<f64>,
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
    gamma_c: DVector<f64>,
    gain: DMatrix<f64>,
    x: DVector<f64>,
    dx: DVector<f64>,
    pred: DVector<f64>,
    innov: DVector<f64>,
    est: Estimate,
}

impl Luenberger {
    /// Linearises `robot` (the observer's view of the robot) at
    /// `operating_point` (velocities are taken as zero) and places the
    /// poles for the sample period `period`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for poles that are not negative or a
    /// period that is not positive; [`Error::Invalid`] when the model
    /// cannot be evaluated at the operating point or the placement is
    /// singular.
    pub fn new(
        robot: &Robot,
        operating_point: &FlexState,
        poles: &LuenbergerPoles,
        period: f64,
    ) -> Result<Self, Error> {
        poles.validate()?;
        Error::check_positive("observer period", period)?;
        let n = robot.model.dof();
        operating_point.check_dof(n)?;
        let linear_friction: Vec<JointParams> = robot
            .joints
            .iter()
            .map(|j| JointParams {
                friction: Stribeck {
                    coulomb: 0.0,
                    stiction: 0.0,
                    ..j.friction
                },
                ..*j
            })
            .collect();
        let mut fm = FlexModel::new(&Robot {
            joints: linear_friction,
            ..robot.clone()
        })?;
        let layout = fm.layout().clone();
        let d = layout.dim();
        let mut at = Estimate::zeros(n);
        at.q.copy_from(&operating_point.q);
        at.theta.copy_from(&operating_point.theta);
        let mut x0 = vec![0.0; d];
        layout.pack(&at, &mut x0);
        let zero_tau = DVector::zeros(n);
        let zero_sigma = vec![0.0; n];
        let mut c0 = vec![0.0; d];
        if !fm.derivative(&x0, &zero_tau, &zero_sigma, &mut c0) {
            return Err(Error::Invalid(
                "luenberger: the model cannot be evaluated at the operating point".to_owned(),
            ));
        }
        // A by central differences
        let mut a = DMatrix::zeros(d, d);
        let mut xp = x0.clone();
        let (mut fp, mut fmv) = (vec![0.0; d], vec![0.0; d]);
        for k in 0..d {
            let scale = if k < 2 * n {
                1.0
            } else {
                1.0_f64.max(x0[k].abs())
            };
            let h = 1e-6 * scale;
            xp[k] = x0[k] + h;
            let ok1 = fm.derivative(&xp, &zero_tau, &zero_sigma, &mut fp);
            xp[k] = x0[k] - h;
            let ok2 = fm.derivative(&xp, &zero_tau, &zero_sigma, &mut fmv);
            xp[k] = x0[k];
            if !(ok1 && ok2) {
                return Err(Error::Invalid(
                    "luenberger: the model cannot be linearised at the operating point".to_owned(),
                ));
            }
            for i in 0..d {
                a[(i, k)] = (fp[i] - fmv[i]) / (2.0 * h);
            }
        }
        // B: the model is affine in τ
        let mut b = DMatrix::zeros(d, n);
        let mut tau = DVector::zeros(n);
        for k in 0..n {
            tau[k] = 1.0;
            if !fm.derivative(&x0, &tau, &zero_sigma, &mut fp) {
                return Err(Error::Invalid("luenberger: ∂f/∂τ failed".to_owned()));
            }
            tau[k] = 0.0;
            for i in 0..d {
                b[(i, k)] = fp[i] - c0[i];
            }
        }
        let ratio = fm.ratios().to_vec();
        let outputs = layout.outputs();
        let mut obs = Self {
            layout,
            ratio,
            poles: poles.clone(),
            period,
            x0: DVector::from_vec(x0),
            a,
            b,
            c0: DVector::from_vec(c0),
            phi: DMatrix::zeros(d, d),
            gamma: DMatrix::zeros(d, n),
            gamma_c: DVector::zeros(d),
            gain: DMatrix::zeros(d, outputs),
            x: DVector::zeros(d),
            dx: DVector::zeros(d),
            pred: DVector::zeros(d),
            innov: DVector::zeros(outputs),
            est: Estimate::zeros(n),
        };
        obs.design(period)?;
        Ok(obs)
    }

    /// The continuous-time model `(A, B, c)` at the operating point.
    #[must_use]
    pub fn linear_model(&self) -> (&DMatrix<f64>, &DMatrix<f64>, &DVector<f64>) {
        (&self.a, &self.b, &self.c0)
    }

    /// The discrete model `(Φ, Γ, γ)` and the current-estimator gain `L`
    /// for the designed period.
    #[must_use]
    pub fn discrete(&self) -> (&DMatrix<f64>, &DMatrix<f64>, &DVector<f64>, &DMatrix<f64>) {
        (&self.phi, &self.gamma, &self.gamma_c, &self.gain)
    }

    /// The operating point as a reduced state.
    #[must_use]
    pub fn operating_point(&self) -> &DVector<f64> {
        &self.x0
    }

    /// The state layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The designed sample period, s.
    #[must_use]
    pub fn period(&self) -> f64 {
        self.period
    }

    /// The error map `(I − L C) Φ` of the linear model.
    #[must_use]
    pub fn error_matrix(&self) -> DMatrix<f64> {
        let d = self.layout.dim();
        let mut ic = DMatrix::identity(d, d);
        for p in 0..self.layout.outputs() {
            let col = self.layout.position_index(p);
            for i in 0..d {
                ic[(i, col)] -= self.gain[(i, p)];
            }
        }
        ic * &self.phi
    }

    /// Discretises and places the poles for period `t`.
    fn design(&mut self, t: f64) -> Result<(), Error> {
        let d = self.layout.dim();
        let n = self.layout.dof();
        let np = self.layout.outputs();
        // exact zero-order hold of [A, B, c]
        let mut aug = DMatrix::zeros(d + n + 1, d + n + 1);
        aug.view_mut((0, 0), (d, d)).copy_from(&(&self.a * t));
        aug.view_mut((0, d), (d, n)).copy_from(&(&self.b * t));
        aug.view_mut((0, d + n), (d, 1)).copy_from(&(&self.c0 * t));
        let e = aug.exp();
        let phi = e.view((0, 0), (d, d)).into_owned();
        let gamma = e.view((0, d), (d, n)).into_owned();
        let gamma_c = e.view((0, d + n), (d, 1)).column(0).into_owned();
        // blocks in (positions, velocities) order
        let pi: Vec<usize> = (0..np).map(|p| self.layout.position_index(p)).collect();
        let vi: Vec<usize> = (0..np).map(|p| self.layout.velocity_index(p)).collect();
        let block = |r: &[usize], c: &[usize]| DMatrix::from_fn(np, np, |i, j| phi[(r[i], c[j])]);
        let (ppp, ppv, pvp, pvv) = (
            block(&pi, &pi),
            block(&pi, &vi),
            block(&vi, &pi),
            block(&vi, &vi),
        );
        let ppv_inv = ppv.clone().try_inverse().ok_or_else(|| {
            Error::Invalid(format!(
                "luenberger: the position-velocity block of e^(A T) is singular at T = {t} s"
            ))
        })?;
        let w = &ppv * &pvv * &ppv_inv;
        let mut a1 = DMatrix::zeros(np, np);
        let mut a0 = DMatrix::zeros(np, np);
        for p in 0..np {
            let pl = if p < n {
                self.poles.link
            } else {
                self.poles.motor
            };
            let (z1, z2) = ((pl[0] * t).exp(), (pl[1] * t).exp());
            a1[(p, p)] = z1 + z2;
            a0[(p, p)] = z1 * z2;
        }
        let x = &a1 - &w;
        let y = &w * &x - &a0;
        let lp_pos = &ppp - &x;
        let lp_vel = &pvp - &ppv_inv * &y;
        let mut lp = DMatrix::zeros(d, np);
        for (i, &r) in pi.iter().enumerate() {
            lp.row_mut(r).copy_from(&lp_pos.row(i));
        }
        for (i, &r) in vi.iter().enumerate() {
            lp.row_mut(r).copy_from(&lp_vel.row(i));
        }
        let phi_inv = phi.clone().try_inverse().ok_or_else(|| {
            Error::Invalid(format!("luenberger: e^(A T) is singular at T = {t} s"))
        })?;
        let gain = phi_inv * lp;
        if gain.iter().any(|v| !v.is_finite()) {
            return Err(Error::Invalid(format!(
                "luenberger: pole placement failed at T = {t} s (non-finite gain)"
            )));
        }
        self.phi = phi;
        self.gamma = gamma;
        self.gamma_c = gamma_c;
        self.gain = gain;
        self.period = t;
        Ok(())
    }

    fn publish(&mut self) {
        self.layout
            .unpack(self.x.as_slice(), &self.ratio, &mut self.est);
        self.est.sigma.fill(0.0);
    }
}

impl Observer for Luenberger {
    fn dof(&self) -> usize {
        self.layout.dof()
    }

    fn reset(&mut self, y: &Measurement) {
        self.layout.reset_from(y, self.x.as_mut_slice());
        self.publish();
    }

    fn update(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64) {
        if (dt - self.period).abs() > 1e-12 * self.period && self.design(dt).is_err() {
            return;
        }
        // x̄ = x₀ + Φ (x̂ − x₀) + Γ τ + γ
        self.dx.copy_from(&self.x);
        self.dx -= &self.x0;
        self.pred.copy_from(&self.x0);
        self.pred += &self.gamma_c;
        self.pred.gemv(1.0, &self.phi, &self.dx, 1.0);
        self.pred.gemv(1.0, &self.gamma, tau, 1.0);
        for p in 0..self.layout.outputs() {
            self.innov[p] = self.layout.measured(y, p) - self.pred[self.layout.position_index(p)];
        }
        self.x.copy_from(&self.pred);
        self.x.gemv(1.0, &self.gain, &self.innov, 1.0);
        self.publish();
    }

    fn estimate(&self) -> &Estimate {
        &self.est
    }
}

impl StateObserver for Luenberger {
    fn state_dim(&self) -> usize {
        self.layout.dim()
    }

    fn state(&self, out: &mut [f64]) {
        out.copy_from_slice(self.x.as_slice());
    }

    fn set_state(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
        self.publish();
    }

    fn set_estimate(&mut self, e: &Estimate) {
        self.layout.pack(e, self.x.as_mut_slice());
        self.publish();
    }

    fn boxed_clone(&self) -> Box<dyn StateObserver> {
        Box::new(self.clone())
    }
}
