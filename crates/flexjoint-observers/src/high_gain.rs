//! The extended high-gain observer of paper eq. (6) and the plain
//! high-gain observer, discretised for a sampled controller.

use flexjoint_analysis::format::{eig_str, g, g6, vec_str};
use flexjoint_analysis::{polynomial_roots, DesignConditions, DesignContext, Finding};
use flexjoint_core::{Error, Estimate, Measurement, Observer};
use flexjoint_model::{mass_matrix_and_bias, Data, Robot};
use nalgebra::{Complex, DMatrix, DVector};

use crate::flex::Layout;
use crate::gains::{check_epsilon, check_hurwitz};
use crate::linalg::ldlt_solve_in_place;
use crate::state::StateObserver;

/// Gains of a high-gain observer: `ε` (one for every joint, or one per
/// joint), the link-channel coefficients `α = [α₁, α₂]` and the motor
/// channel `β = [β₁, β₂, β₃]` (extended, EHGO) or `[β₁, β₂]` (HGO).
///
/// The paper's values are [`HighGainGains::paper`]: ε = 0.06, α = (3, 2),
/// β = (6, 11, 6).
#[derive(Debug, Clone, PartialEq)]
pub struct HighGainGains {
    /// High-gain parameter ε > 0 (s), one value or one per joint.
    pub epsilon: Vec<f64>,
    /// `s² + α₁ s + α₂` must be Hurwitz.
    pub alpha: Vec<f64>,
    /// `s³ + β₁ s² + β₂ s + β₃` (EHGO) or `s² + β₁ s + β₂` (HGO) must be
    /// Hurwitz.
    pub beta: Vec<f64>,
}

impl HighGainGains {
    /// The paper's EHGO gains: ε = 0.06, α = (3, 2), β = (6, 11, 6).
    #[must_use]
    pub fn paper() -> Self {
        Self {
            epsilon: vec![0.06],
            alpha: vec![3.0, 2.0],
            beta: vec![6.0, 11.0, 6.0],
        }
    }
}

/// Per-joint correction gains of one channel: `c[k] = coeff_k / ε^k`
/// (`c3 = 0` for a second-order channel).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Channel {
    pub(crate) c1: f64,
    pub(crate) c2: f64,
    pub(crate) c3: f64,
}

impl Channel {
    /// The gains of the polynomial coefficients `coeffs` (two or three)
    /// at `ε = e`.
    pub(crate) fn new(coeffs: &[f64], e: f64) -> Self {
        Self {
            c1: coeffs[0] / e,
            c2: coeffs[1] / (e * e),
            c3: coeffs.get(2).map_or(0.0, |c| c / (e * e * e)),
        }
    }
}

/// The state and workspace that the high-gain observers share, and their
/// one-period update: the EHGO and HGO of [`HighGain`] and the
/// link-extended [`crate::LinkExtendedHighGain`].
#[derive(Debug, Clone)]
pub(crate) struct HighGainCore {
    pub(crate) robot: Robot,
    pub(crate) data: Data,
    pub(crate) link: Vec<Channel>,
    pub(crate) motor: Vec<Channel>,
    pub(crate) est: Estimate,
    a: DMatrix<f64>,
    rhs: DVector<f64>,
    pub(crate) reflected: Vec<f64>,
    motor_pred: Vec<f64>,
    /// `(F̂(x̂₂), F̂'(x̂₂))` per joint, scratch of [`HighGainCore::step`].
    friction: Vec<(f64, f64)>,
}

impl HighGainCore {
    /// Zero estimate and sized workspace for `robot` with the channels.
    pub(crate) fn new(robot: &Robot, link: Vec<Channel>, motor: Vec<Channel>) -> Self {
        let n = robot.model.dof();
        Self {
            robot: robot.clone(),
            data: Data::new(&robot.model),
            link,
            motor,
            est: Estimate::zeros(n),
            a: DMatrix::zeros(n, n),
            rhs: DVector::zeros(n),
            reflected: vec![0.0; n],
            motor_pred: vec![0.0; n],
            friction: vec![(0.0, 0.0); n],
        }
    }

    /// The estimate a reset from `y` starts at: the measured positions
    /// (a rigid joint's motor at `N q`), every velocity and σ̂ zero.
    pub(crate) fn reset(&mut self, y: &Measurement) {
        for (i, jp) in self.robot.joints.iter().enumerate() {
            self.est.q[i] = y.q[i];
            self.est.qd[i] = 0.0;
            self.est.theta[i] = if jp.is_elastic() {
                y.theta[i]
            } else {
                jp.motor_side(y.q[i])
            };
            self.est.thetad[i] = 0.0;
            self.est.sigma[i] = 0.0;
        }
    }

    /// The positions and velocities of the reduced state `x` (`layout`)
    /// into the estimate.
    pub(crate) fn unpack(&mut self, layout: &Layout, x: &[f64]) {
        let ratio: Vec<f64> = self.robot.joints.iter().map(|j| j.gear_ratio).collect();
        layout.unpack(x, &ratio, &mut self.est);
    }

    /// One update of the scheme documented on [`HighGain`]; with `delta`
    /// (the link-extended observer) the link velocity is predicted with
    /// `δ̂` as well, `Δ = T δ̂ + Δ'` with `(M̂ + T D) Δ' = T r − T² D δ̂`,
    /// and `δ̂` is corrected with the link channel's third gain on elastic
    /// joints. `extended`: whether σ̂ is estimated.
    pub(crate) fn step(
        &mut self,
        y: &Measurement,
        tau: &DVector<f64>,
        h: f64,
        extended: bool,
        delta: Option<&mut [f64]>,
    ) {
        if mass_matrix_and_bias(&self.robot.model, &mut self.data, &self.est.q, &self.est.qd)
            .is_err()
        {
            return;
        }
        let joints = self.robot.joints.as_slice();
        let n = joints.len();
        // Every per-joint slice is cut to n once, so that the loops below
        // index them without bounds checks.
        let est = &mut self.est;
        // friction first, in a pass of its own: the library calls of `exp`
        // then keep no other values of the prediction live across them
        let friction = &mut self.friction[..n];
        for ((fs, jp), &v) in friction.iter_mut().zip(joints).zip(&est.qd.as_slice()[..n]) {
            *fs = force_and_slope(&jp.friction, v);
        }
        let a = &mut self.a.as_mut_slice()[..n * n];
        a.copy_from_slice(self.data.mass_matrix().as_slice());
        // plain slices in the per-joint loops (the matrix column-major)
        let bias = &self.data.tau().as_slice()[..n];
        let rhs = &mut self.rhs.as_mut_slice()[..n];
        let tau = &tau.as_slice()[..n];
        let motor_pred = &mut self.motor_pred[..n];
        let reflected = &mut self.reflected[..n];
        let mut delta = delta.map(|d| &mut d[..n]);
        {
            let (q, qd, theta, thetad, sigma) = (
                &est.q.as_slice()[..n],
                &est.qd.as_slice()[..n],
                &est.theta.as_slice()[..n],
                &est.thetad.as_slice()[..n],
                &est.sigma.as_slice()[..n],
            );
            // prediction of the velocities
            for (i, jp) in joints.iter().enumerate() {
                let v = qd[i];
                let (f, slope) = friction[i];
                let mut r = -bias[i] - f;
                let mut d = slope.max(0.0);
                let ii = i + i * n;
                if jp.is_elastic() {
                    let tk = jp.spring(q[i], theta[i]);
                    r += tk;
                    motor_pred[i] = jp.motor_velocity_step(thetad[i], tau[i] + sigma[i], tk, h);
                    reflected[i] = jp.motor_inertia;
                } else {
                    a[ii] += jp.reflected_inertia();
                    reflected[i] = a[ii] / jp.gear_ratio;
                    r += jp.link_side_torque(tau[i] + sigma[i]);
                    d += jp.reflected_damping();
                    // the damping is implicit: its explicit part is −D v, added back below
                    r -= jp.reflected_damping() * v;
                }
                a[ii] += h * d;
                rhs[i] = match delta.as_deref() {
                    // δ̂ is zero on rigid joints, so their reflected motor
                    // inertia on the diagonal does not multiply it
                    Some(dl) => h * (r - h * d * dl[i]),
                    None => h * r,
                };
            }
        }
        if !ldlt_solve_in_place(&mut self.a, &mut self.rhs) {
            return;
        }
        let rhs = &self.rhs.as_slice()[..n];
        let (yq, ytheta) = (&y.q.as_slice()[..n], &y.theta.as_slice()[..n]);
        let (q, qd, theta, thetad, sigma) = (
            &mut est.q.as_mut_slice()[..n],
            &mut est.qd.as_mut_slice()[..n],
            &mut est.theta.as_mut_slice()[..n],
            &mut est.thetad.as_mut_slice()[..n],
            &mut est.sigma.as_mut_slice()[..n],
        );
        let (link, motor) = (&self.link[..n], &self.motor[..n]);
        // prediction of the positions with the new velocities, then the
        // correction with the innovation of the predicted positions
        for (i, jp) in joints.iter().enumerate() {
            let qd_pred = match delta.as_deref() {
                Some(dl) => qd[i] + h * dl[i] + rhs[i],
                None => qd[i] + rhs[i],
            };
            let q_pred = q[i] + h * qd_pred;
            let e1 = yq[i] - q_pred;
            let l = link[i];
            q[i] = q_pred + h * l.c1 * e1;
            qd[i] = qd_pred + h * l.c2 * e1;
            if jp.is_elastic() {
                if let Some(dl) = delta.as_deref_mut() {
                    dl[i] += h * l.c3 * e1;
                }
                let thd_pred = motor_pred[i];
                let th_pred = theta[i] + h * thd_pred;
                let e3 = ytheta[i] - th_pred;
                let c = motor[i];
                theta[i] = th_pred + h * c.c1 * e3;
                thetad[i] = thd_pred + h * c.c2 * e3;
                if extended {
                    sigma[i] += h * c.c3 * reflected[i] * e3;
                }
            } else {
                if extended {
                    sigma[i] += h * l.c3 * reflected[i] * e1;
                }
                theta[i] = jp.motor_side(q[i]);
                thetad[i] = jp.motor_side(qd[i]);
            }
        }
    }
}

/// Extended high-gain observer (EHGO, paper eq. 6) or plain high-gain
/// observer (HGO), per joint `i`, with the link encoder `y₁ = q` and the
/// motor encoder `y₂ = θ`:
///
/// ```text
/// x̂₁' = x̂₂ + (α₁/ε)(y₁ − x̂₁)
/// x̂₂' = φ₁(x̂) + (α₂/ε²)(y₁ − x̂₁)
/// x̂₃' = x̂₄ + (β₁/ε)(y₂ − x̂₃)
/// x̂₄' = φ₂(τ, σ̂, x̂) + (β₂/ε²)(y₂ − x̂₃)
/// σ̂'  = Ĵ (β₃/ε³)(y₂ − x̂₃)                      (EHGO only)
///
/// φ₁ = M̂(x̂₁)⁻¹ (K (x̂₃/N − x̂₁) − Ĉ(x̂₁, x̂₂) x̂₂ − Ĝ(x̂₁) − F̂(x̂₂))
/// φ₂ = Ĵ⁻¹ (τ + σ̂ − B̂ x̂₄ − K (x̂₃/N − x̂₁)/N)
/// ```
///
/// with the observer's model `M̂, Ĉ, Ĝ, F̂, Ĵ, B̂` (the controller's view of
/// the robot). Compared with the paper as printed: the estimate `x̂`
/// replaces the true state inside `φ₁, φ₂`, the motor channel runs on the
/// motor-encoder innovation `y₂ − x̂₃`, `φ₁` includes the gravity `Ĝ`, and
/// `σ̂` (a torque, N·m) is driven by `Ĵ β₃/ε³` so that the motor-channel
/// error polynomial is `s³ + (β₁/ε) s² + (β₂/ε²) s + β₃/ε³` (docs/observers.md).
///
/// **Rigid joints** (`θ = N q`) have no motor channel: their link channel
/// has the motor's reflected inertia `N² Ĵ` and damping `N² B̂` and the input
/// `N (τ + σ̂)`; for the EHGO it is third order with the gains β and
/// `σ̂' = (M̂_ii + N² Ĵ)/N · (β₃/ε³)(y₁ − x̂₁)`; θ̂ = N q̂ is reported.
///
/// **Discretisation** at the sample period `T` (docs/observers.md): a
/// prediction over `T` by semi-implicit Euler, velocities first, then
/// positions with the new velocities, with the friction slope
/// `D = max(F̂'(x̂₂), 0)` and the motor damping taken implicitly,
/// `(M̂ + T D) Δx̂₂ = T (K(x̂₃/N − x̂₁) − Ĉx̂₂ − Ĝ − F̂(x̂₂))`,
/// `x̂₄⁺ = (x̂₄ + T (τ + σ̂ − K(x̂₃/N − x̂₁)/N)/Ĵ) / (1 + T B̂/Ĵ)`;
/// then the correction with the innovation of the *predicted* positions,
/// `x̂ ← x̂⁻ + T L (y_k − C x̂⁻)`. One update costs one
/// `mass_matrix_and_bias` of the model and an `n × n` Cholesky solve, and
/// does not allocate.
///
/// State layout ([`StateObserver`]): `(q̂ [n], q̂̇ [n], θ̂_e [m], θ̂̇_e [m],
/// σ̂ [n] (EHGO))`, `e` the `m` elastic joints. [`Observer::reset`] sets
/// `q̂ = y₁`, `θ̂ = y₂` and zero velocities and σ̂.
///
/// # Example
/// ```
/// use flexjoint_core::{Measurement, Observer};
/// use flexjoint_model::Robot;
/// use flexjoint_observers::{HighGain, HighGainGains};
/// # let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../");
/// let robot = Robot::from_file(format!("{root}robots/single-link/single-link.toml"))?;
/// let mut obs = HighGain::ehgo(&robot, &HighGainGains::paper())?;
/// let y = Measurement::zeros(1);
/// obs.reset(&y);
/// obs.update(&y, &nalgebra::DVector::zeros(1), 1e-3);
/// assert_eq!(obs.estimate().qd[0], 0.0); // at rest, hanging: nothing to correct
/// // non-Hurwitz gains are rejected
/// let bad = HighGainGains { beta: vec![1.0, 1.0, 2.0], ..HighGainGains::paper() };
/// assert!(HighGain::ehgo(&robot, &bad).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct HighGain {
    core: HighGainCore,
    layout: Layout,
    extended: bool,
    gains: HighGainGains,
    epsilon: Vec<f64>,
}

impl HighGain {
    /// The extended high-gain observer (with σ̂), `beta` of length 3, on
    /// `robot` (the observer's view of the robot; cloned once).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for `ε ≤ 0`, [`Error::Invalid`] for gains
    /// whose polynomial is not Hurwitz or of the wrong degree, and errors
    /// of invalid joint data.
    pub fn ehgo(robot: &Robot, gains: &HighGainGains) -> Result<Self, Error> {
        Self::new(robot, gains, true)
    }

    /// The high-gain observer without σ̂, `beta` of length 2, on `robot`.
    ///
    /// # Errors
    /// As [`HighGain::ehgo`].
    pub fn hgo(robot: &Robot, gains: &HighGainGains) -> Result<Self, Error> {
        Self::new(robot, gains, false)
    }

    fn new(robot: &Robot, gains: &HighGainGains, extended: bool) -> Result<Self, Error> {
        let (model, joints) = (&robot.model, &robot.joints);
        let n = model.dof();
        robot.check_joints("observer joints")?;
        let epsilon = check_epsilon(&gains.epsilon, n)?;
        check_hurwitz("observer.alpha", &gains.alpha, 2)?;
        check_hurwitz("observer.beta", &gains.beta, if extended { 3 } else { 2 })?;
        let (a, b) = (&gains.alpha, &gains.beta);
        let b3 = if extended { b[2] } else { 0.0 };
        let mut link = Vec::with_capacity(n);
        let mut motor = Vec::with_capacity(n);
        for (i, j) in joints.iter().enumerate() {
            let e = epsilon[i];
            let motor_channel = Channel {
                c1: b[0] / e,
                c2: b[1] / (e * e),
                c3: b3 / (e * e * e),
            };
            if j.is_elastic() || !extended {
                link.push(Channel::new(&a[..2], e));
            } else {
                // rigid joint of an EHGO: the link channel is the extended one
                link.push(motor_channel);
            }
            motor.push(motor_channel);
        }
        let layout = Layout::new(joints);
        Ok(Self {
            core: HighGainCore::new(robot, link, motor),
            layout,
            extended,
            gains: gains.clone(),
            epsilon,
        })
    }

    /// True for the EHGO (with σ̂).
    #[must_use]
    pub fn is_extended(&self) -> bool {
        self.extended
    }

    /// The gains as configured.
    #[must_use]
    pub fn gains(&self) -> &HighGainGains {
        &self.gains
    }

    /// ε per joint.
    #[must_use]
    pub fn epsilon(&self) -> &[f64] {
        &self.epsilon
    }

    /// The observer's view of the robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.core.robot
    }

    /// Continuous-time poles of the correction channels of joint `i`
    /// (1/s): the roots of `s² + α₁ s + α₂` over ε (link) and of the β
    /// polynomial over ε (motor; the link channel of a rigid joint of an
    /// EHGO uses β).
    #[must_use]
    pub fn channel_poles(
        &self,
        i: usize,
    ) -> (Vec<nalgebra::Complex<f64>>, Vec<nalgebra::Complex<f64>>) {
        let e = self.epsilon[i];
        let rigid_ext = self.extended && !self.core.robot.joints[i].is_elastic();
        let link_poly = if rigid_ext {
            &self.gains.beta
        } else {
            &self.gains.alpha
        };
        let scale = |c: &[f64]| -> Vec<nalgebra::Complex<f64>> {
            flexjoint_analysis::polynomial_roots(c)
                .iter()
                .map(|z| z / e)
                .collect()
        };
        let motor = if self.core.robot.joints[i].is_elastic() {
            scale(&self.gains.beta)
        } else {
            Vec::new()
        };
        (scale(link_poly), motor)
    }

    /// Khalil's peaking constant of each channel of joint `i`:
    /// `k = sup_{s ≥ 0} ‖exp(A₀ s)‖₂` for the channel's companion matrix
    /// `A₀` (`[[−c₁, 1, 0], [−c₂, 0, 1], [−c₃, 0, 0]]` with the monic
    /// coefficients `c`). With the scaled errors `η = (ẽ₁/ε, ẽ₂)` (second
    /// order) or `(ẽ₁/ε², ẽ₂/ε, ẽ_σ)` (third order), the pure chain obeys
    /// `‖η(t)‖ ≤ k ‖η(0)‖` (Khalil 2017, §2.2), so the velocity error peaks
    /// at most at `k ‖η(0)‖`, of order `1/ε` for an initial position error.
    /// Returns `(k_link, k_motor)` (`k_motor = 0` for a rigid joint).
    #[must_use]
    pub fn peaking_constants(&self, i: usize) -> (f64, f64) {
        let rigid_ext = self.extended && !self.core.robot.joints[i].is_elastic();
        let link = if rigid_ext {
            &self.gains.beta
        } else {
            &self.gains.alpha
        };
        let motor = if self.core.robot.joints[i].is_elastic() {
            sup_exp_norm(&self.gains.beta)
        } else {
            0.0
        };
        (sup_exp_norm(link), motor)
    }

    /// One update; see the type's documentation for the scheme.
    fn step(&mut self, y: &Measurement, tau: &DVector<f64>, h: f64) {
        self.core.step(y, tau, h, self.extended, None);
    }
}

/// `F(v)` and `dF/dv` of eq. (2) with one exponential for the regularised
/// sign (`tanh x = (1 − e^{−2|x|}) / (1 + e^{−2|x|})`, exactly ±1 beyond
/// |x| = 20) and one for the Stribeck term.
#[inline]
pub(crate) fn force_and_slope(f: &flexjoint_core::Stribeck, v: f64) -> (f64, f64) {
    if f.is_zero() {
        return (0.0, 0.0);
    }
    let ex = if f.stiction == 0.0 {
        0.0
    } else {
        (-f.stribeck * v.abs()).exp()
    };
    let level = f.coulomb + f.stiction * ex;
    let dlevel = -f.stribeck * f.stiction * ex * v.signum();
    let (s, ds) = if f.smoothing_velocity > 0.0 {
        let x = v / f.smoothing_velocity;
        if x.abs() > 20.0 {
            (x.signum(), 0.0)
        } else {
            let e = (-2.0 * x.abs()).exp();
            let t = (1.0 - e) / (1.0 + e);
            (t.copysign(x), (1.0 - t * t) / f.smoothing_velocity)
        }
    } else {
        (f.smooth_sign(v), 0.0)
    };
    (
        level * s + f.viscous * v,
        level * ds + dlevel * s + f.viscous,
    )
}

/// `sup_{s ≥ 0} ‖exp(A₀ s)‖₂` of the companion matrix of the monic
/// polynomial with coefficients `c` (sampled until the norm has decayed
/// below 10⁻³).
pub(crate) fn sup_exp_norm(c: &[f64]) -> f64 {
    let k = c.len();
    if k == 0 {
        return 1.0;
    }
    let mut a = DMatrix::zeros(k, k);
    for i in 0..k {
        a[(i, 0)] = -c[i];
        if i + 1 < k {
            a[(i, i + 1)] = 1.0;
        }
    }
    let slow = flexjoint_analysis::polynomial_roots(c)
        .iter()
        .map(|z| -z.re)
        .fold(f64::INFINITY, f64::min)
        .max(1e-3);
    let horizon = 30.0 / slow;
    let steps = 3000;
    #[allow(clippy::cast_precision_loss)]
    let ds = horizon / steps as f64;
    let step = (&a * ds).exp();
    let mut e = DMatrix::identity(k, k);
    let mut best = 1.0_f64;
    for _ in 0..steps {
        e = &step * &e;
        let norm = e.clone().svd(false, false).singular_values[0];
        best = best.max(norm);
        if norm < 1e-3 {
            break;
        }
    }
    best
}

impl Observer for HighGain {
    fn dof(&self) -> usize {
        self.layout.dof()
    }

    fn reset(&mut self, y: &Measurement) {
        self.core.reset(y);
    }

    fn update(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64) {
        self.step(y, tau, dt);
    }

    fn estimate(&self) -> &Estimate {
        &self.core.est
    }
}

impl StateObserver for HighGain {
    fn state_dim(&self) -> usize {
        self.layout.dim() + if self.extended { self.layout.dof() } else { 0 }
    }

    fn state(&self, out: &mut [f64]) {
        self.layout.pack(&self.core.est, out);
        if self.extended {
            let d = self.layout.dim();
            for i in 0..self.layout.dof() {
                out[d + i] = self.core.est.sigma[i];
            }
        }
    }

    fn set_state(&mut self, x: &[f64]) {
        self.core.unpack(&self.layout, x);
        if self.extended {
            let d = self.layout.dim();
            for i in 0..self.layout.dof() {
                self.core.est.sigma[i] = x[d + i];
            }
        } else {
            self.core.est.sigma.fill(0.0);
        }
    }

    fn set_estimate(&mut self, e: &Estimate) {
        let mut x = vec![0.0; self.state_dim()];
        self.layout.pack(e, &mut x);
        if self.extended {
            let d = self.layout.dim();
            for i in 0..self.layout.dof() {
                x[d + i] = e.sigma[i];
            }
        }
        self.set_state(&x);
    }

    fn boxed_clone(&self) -> Box<dyn StateObserver> {
        Box::new(self.clone())
    }
}

/// Spectral radius of the discrete error map of one correction channel of
/// the scheme of [`HighGain`] for a chain of integrators (no model terms):
/// prediction `x⁻ = P x` (P the exact shift of the chain, with the
/// extended state held), correction `x ← x⁻ + T L (y − x⁻₁)`, `L =
/// (c₁/ε, c₂/ε², c₃/ε³)`. Below one means the channel is stable at the
/// period `t`; for `s² + α₁ s + α₂` this is `T α₁/ε < 2` and
/// `2 T α₁/ε + T² α₂/ε² < 4` (Jury).
#[must_use]
pub fn chain_spectral_radius(coeffs: &[f64], epsilon: f64, t: f64) -> f64 {
    let k = coeffs.len();
    if k == 0 {
        return 0.0;
    }
    // prediction: semi-implicit Euler of the chain x1' = x2, x2' = x3, x3' = 0
    let mut p = DMatrix::identity(k, k);
    // velocities first: x2 += T x3; then position with the new velocity
    // x1 += T x2⁺ = T (x2 + T x3)
    if k >= 2 {
        p[(0, 1)] = t;
    }
    if k == 3 {
        p[(1, 2)] = t;
        p[(0, 2)] = t * t;
    }
    let mut l = DVector::zeros(k);
    let mut e = 1.0;
    for (i, c) in coeffs.iter().enumerate() {
        e *= epsilon;
        l[i] = t * c / e;
    }
    let mut c = DMatrix::zeros(1, k);
    c[(0, 0)] = 1.0;
    let m = (DMatrix::identity(k, k) - &l * &c) * p;
    flexjoint_analysis::eigenvalues(&m).map_or(f64::INFINITY, |e| {
        e.iter().map(|z| z.norm()).fold(0.0, f64::max)
    })
}

impl HighGain {
    /// The sampled-data gain conditions of a high-gain observer of `kind`
    /// (`"ehgo"` or `"hgo"`) with link gains `alpha`, motor gains `beta` and
    /// one `epsilon` per joint, at the control period `T` of `ctx`:
    ///
    /// - the poles `s/ε` of the link polynomial `s² + α₁ s + α₂` and of the
    ///   motor polynomial (roots of the polynomials scaled by `1/ε_min`);
    /// - the spectral radius of each correction chain sampled at `T`
    ///   ([`chain_spectral_radius`]), maximised over the joints, and the
    ///   smallest `ε` that keeps both chains stable (bisection in `log ε` on
    ///   `[10⁻⁹, 10]`, 80 halvings).
    ///
    /// One [`Finding::OBSERVER`]: information when both radii are below
    /// one, an error naming `<key>.epsilon` otherwise. The gains are assumed
    /// Hurwitz (the observer's constructor rejects others).
    #[must_use]
    pub fn sampled_gain_conditions(
        kind: &str,
        alpha: &[f64],
        beta: &[f64],
        epsilon: &[f64],
        ctx: &DesignContext<'_>,
    ) -> Vec<Finding> {
        sampled_conditions(kind, "s² + α1 s + α2", alpha, beta, epsilon, ctx)
    }
}

/// The body of [`HighGain::sampled_gain_conditions`], shared with
/// [`crate::LinkExtendedHighGain`]: `link_poly` names the link polynomial
/// in the message.
pub(crate) fn sampled_conditions(
    kind: &str,
    link_poly: &str,
    alpha: &[f64],
    beta: &[f64],
    epsilon: &[f64],
    ctx: &DesignContext<'_>,
) -> Vec<Finding> {
    let t = ctx.period;
    let roots_str = |c: &[f64], scale: f64| -> String {
        let r: Vec<Complex<f64>> = polynomial_roots(c).iter().map(|z| z * scale).collect();
        eig_str(&r)
    };
    let e_min = epsilon.iter().copied().fold(f64::INFINITY, f64::min);
    let rho_link = epsilon
        .iter()
        .map(|e| chain_spectral_radius(alpha, *e, t))
        .fold(0.0, f64::max);
    let rho_motor = epsilon
        .iter()
        .map(|e| chain_spectral_radius(beta, *e, t))
        .fold(0.0, f64::max);
    let smallest = |c: &[f64]| -> f64 {
        // the chain is stable for ε above a threshold: bisect in log ε
        let (mut lo, mut hi) = (1e-9_f64, 10.0_f64);
        if chain_spectral_radius(c, hi, t) >= 1.0 {
            return f64::INFINITY;
        }
        for _ in 0..80 {
            let mid = (lo * hi).sqrt();
            if chain_spectral_radius(c, mid, t) < 1.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    };
    let eps_min = smallest(alpha).max(smallest(beta));
    let msg = format!(
        "kind = {kind}: {link_poly} with α = {} and the motor polynomial with β = {} \
         are Hurwitz; ε = {} s puts the link poles at {} 1/s and the motor poles at {} \
         1/s (smallest ε); the correction chains sampled at {} Hz have spectral radii {} \
         (link) and {} (motor), stable for ε > {} s",
        vec_str(alpha),
        vec_str(beta),
        vec_str(epsilon),
        roots_str(alpha, 1.0 / e_min),
        roots_str(beta, 1.0 / e_min),
        g(ctx.rate_hz),
        g6(rho_link),
        g6(rho_motor),
        g(eps_min)
    );
    vec![if rho_link >= 1.0 || rho_motor >= 1.0 {
        Finding::error(
            Finding::OBSERVER,
            format!(
                "{msg}: ε is too small for the control rate, the sampled observer \
                 diverges (raise {} or control_rate_hz)",
                ctx.key("epsilon")
            ),
        )
    } else {
        Finding::info(Finding::OBSERVER, msg)
    }]
}

impl DesignConditions for HighGain {
    /// [`HighGain::sampled_gain_conditions`] of this observer's gains and
    /// per-joint ε.
    fn design_conditions(&self, ctx: &DesignContext<'_>) -> Vec<Finding> {
        let kind = if self.extended { "ehgo" } else { "hgo" };
        Self::sampled_gain_conditions(
            kind,
            &self.gains.alpha,
            &self.gains.beta,
            &self.epsilon,
            ctx,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn second_order_chain_matches_the_jury_conditions() {
        let (a1, a2) = (3.0, 2.0);
        for &eps in &[1e-3, 1.7e-3, 1.8e-3, 2e-3, 0.01, 0.06] {
            let t = 1e-3;
            let x = t / eps;
            let jury = a1 * x < 2.0 && 2.0 * a1 * x + a2 * x * x < 4.0;
            let rho = chain_spectral_radius(&[a1, a2], eps, t);
            assert_eq!(rho < 1.0, jury, "eps {eps}: rho {rho}");
        }
    }

    #[test]
    fn sampled_gain_conditions_flag_a_too_small_epsilon() {
        let names = vec!["j".to_owned()];
        let ctx = DesignContext::new(1e-3, &names, "observer");
        let ok = HighGain::sampled_gain_conditions(
            "ehgo",
            &[3.0, 2.0],
            &[6.0, 11.0, 6.0],
            &[0.06],
            &ctx,
        );
        assert_eq!(ok.len(), 1);
        assert_eq!(
            ok[0].severity,
            flexjoint_analysis::Severity::Info,
            "{}",
            ok[0]
        );
        let bad = HighGain::sampled_gain_conditions(
            "ehgo",
            &[3.0, 2.0],
            &[6.0, 11.0, 6.0],
            &[1e-3],
            &ctx,
        );
        assert_eq!(bad[0].severity, flexjoint_analysis::Severity::Error);
        assert!(
            bad[0].message.contains("raise observer.epsilon"),
            "{}",
            bad[0]
        );
    }

    #[test]
    fn paper_gains_are_stable_at_one_kilohertz() {
        for c in [&[3.0, 2.0][..], &[6.0, 11.0, 6.0], &[6.0, 11.0]] {
            assert!(chain_spectral_radius(c, 0.06, 1e-3) < 1.0);
        }
        // and the third-order chain becomes unstable for a small enough ε
        assert!(chain_spectral_radius(&[6.0, 11.0, 6.0], 1e-3, 1e-3) > 1.0);
    }

    #[test]
    fn slope_matches_the_friction_derivative() {
        let f = flexjoint_core::Stribeck::new(13.04, 1.05, 12.79, 24.6, 1e-2).unwrap();
        for &v in &[-0.5, -0.011, -1e-3, 0.0, 2e-3, 0.02, 1.0] {
            let (force, slope) = force_and_slope(&f, v);
            assert!((force - f.force(v)).abs() < 1e-12);
            assert!((slope - f.derivative(v)).abs() < 1e-9 * slope.abs().max(1.0));
        }
    }

    #[test]
    fn peaking_constant_of_the_paper_gains() {
        // A0 = [[-3, 1], [-2, 0]]: ‖exp(A0 s)‖ starts at 1 and grows a little
        let k = sup_exp_norm(&[3.0, 2.0]);
        assert!((1.0..3.0).contains(&k), "{k}");
        let k3 = sup_exp_norm(&[6.0, 11.0, 6.0]);
        assert!((1.0..20.0).contains(&k3), "{k3}");
    }
}
