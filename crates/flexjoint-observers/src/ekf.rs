//! Extended Kalman filter on the full flexible model.

use flexjoint_core::{Error, Estimate, Measurement, Observer};
use flexjoint_model::Robot;
use nalgebra::{DMatrix, DVector};

use crate::flex::{FlexModel, Layout};
use crate::linalg::{cholesky_in_place, cholesky_substitute, matmul_into, matmul_nt_into};
use crate::state::StateObserver;

/// Noise settings of the [`Ekf`].
#[derive(Debug, Clone, PartialEq)]
pub struct EkfNoise {
    /// Process-noise spectral densities of the link accelerations
    /// (rad²/s³), the motor accelerations (rad²/s³) and, with the
    /// disturbance states, the random walk of σ (N²·m²/s).
    pub q: [f64; 3],
    /// Standard deviation of the link-encoder and motor-encoder errors
    /// (rad or m; rad).
    pub r: [f64; 2],
    /// Initial standard deviation of the link positions (rad or m; the
    /// motor positions start with the motor-encoder `r`), of the link
    /// velocities (rad/s), of the motor velocities (rad/s at the link,
    /// multiplied by N) and of σ (N·m).
    pub p0: [f64; 4],
}

impl EkfNoise {
    /// The measurement noise of an encoder with resolution `res` (0: none)
    /// and additive noise `std`: `√(std² + res²/12)` (uniform quantization
    /// error), at least 10⁻⁹.
    #[must_use]
    pub fn encoder_std(res: f64, std: f64) -> f64 {
        (std * std + res * res / 12.0).sqrt().max(1e-9)
    }

    /// Defaults for encoders of standard deviation `r_link`, `r_motor`:
    /// `q = [10, 1e4, 1e-4]`, `p0 = [r_link, 0.5 rad/s, 0.5 rad/s,
    /// 0.01 N·m]` (docs/observers.md explains the choice).
    #[must_use]
    pub fn with_encoders(r_link: f64, r_motor: f64) -> Self {
        Self {
            q: [10.0, 1e4, 1e-4],
            r: [r_link, r_motor],
            p0: [r_link, 0.5, 0.5, 0.01],
        }
    }

    fn validate(&self) -> Result<(), Error> {
        for (k, v) in self.q.iter().enumerate() {
            Error::check_non_negative(&format!("observer.q[{k}]"), *v)?;
        }
        for (k, v) in self.r.iter().enumerate() {
            Error::check_positive(&format!("observer.r[{k}]"), *v)?;
        }
        for (k, v) in self.p0.iter().enumerate() {
            Error::check_positive(&format!("observer.p0[{k}]"), *v)?;
        }
        Ok(())
    }
}

/// Extended Kalman filter (e.g. Simon, *Optimal State Estimation*, §13.2)
/// on the full flexible model of paper eq. (1) with the observer's
/// parameters. State: the reduced `x = (q, q̇, θ_e, θ̇_e)` and, optionally,
/// a motor-side disturbance `σ` per joint modelled as a random walk
/// (`σ̇ = w_σ`), entering the motor equation as `τ + σ` (for a rigid joint
/// the link equation as `N (τ + σ)`). Measurements: the link encoders and
/// the motor encoders of the elastic joints, `y = (q, θ_e) + v`.
///
/// Per sample of period `T`:
///
/// - prediction: `s` RK4 steps of `h = T/s` with τ held; the transition
///   Jacobian `F = R(A h)^s` with `A = ∂f/∂x` (forward differences at the
///   start of the period) and `R(z) = 1 + z + z²/2 + z³/6 + z⁴/24`, RK4's
///   own amplification matrix, so `F` is the Jacobian of the discrete map
///   applied to the linearised model; `P⁻ = F P Fᵀ + Q T` with
///   `Q = diag(0, q₁, 0, q₂, q₃)` (link accelerations, motor
///   accelerations, σ random walk);
/// - correction: `S = H P⁻ Hᵀ + R`, `K = P⁻ Hᵀ S⁻¹` (Cholesky),
///   `x̂ = x̂⁻ + K (y − H x̂⁻)`, Joseph form
///   `P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ`.
///
/// `s` is chosen at construction so that `ρ(A) h ≤ 2`, inside RK4's
/// stability interval (2.785 on the negative real axis), for the Jacobian
/// `A` at rest at the operating point, where the friction slope is
/// largest. State layout ([`StateObserver`]): `(q̂, q̂̇, θ̂_e, θ̂̇_e,
/// σ̂)`; the covariance is not part of it. The update uses preallocated
/// buffers.
#[derive(Debug, Clone)]
pub struct Ekf {
    fm: FlexModel,
    layout: Layout,
    noise: EkfNoise,
    extended: bool,
    substeps: usize,
    dim: usize,
    est: Estimate,
    x: DVector<f64>,
    p: DMatrix<f64>,
    // workspace
    /// RK4 stage derivatives (the first doubles as the Jacobian's column).
    k: [Vec<f64>; 4],
    f0: Vec<f64>,
    jac: DMatrix<f64>,
    z: DMatrix<f64>,
    r: DMatrix<f64>,
    f: DMatrix<f64>,
    work: DMatrix<f64>,
    work2: DMatrix<f64>,
    s: DMatrix<f64>,
    gain_t: DMatrix<f64>,
    innov: Vec<f64>,
    sigma: Vec<f64>,
    zbuf: Vec<f64>,
    base: Vec<f64>,
    col: Vec<f64>,
}

/// `f` at the full state `z` (σ from `z` when extended) into `out`.
fn eval_into(
    fm: &mut FlexModel,
    sigma: &mut [f64],
    extended: bool,
    z: &[f64],
    tau: &DVector<f64>,
    out: &mut [f64],
) -> bool {
    let d = fm.layout().dim();
    if extended {
        let n = sigma.len();
        sigma.copy_from_slice(&z[d..d + n]);
    }
    fm.derivative(&z[..d], tau, sigma, out)
}

impl Ekf {
    /// An EKF on `robot` (the observer's view of the robot, cloned once);
    /// `extended` adds the disturbance states;
    /// `q0` (link positions) sets the number of RK4 sub-steps for `period`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for negative noise densities or
    /// non-positive standard deviations; errors of invalid joint data.
    pub fn new(
        robot: &Robot,
        noise: &EkfNoise,
        extended: bool,
        q0: &DVector<f64>,
        period: f64,
    ) -> Result<Self, Error> {
        noise.validate()?;
        Error::check_positive("observer period", period)?;
        let n = robot.model.dof();
        Error::check_len("ekf operating point", n, q0.len())?;
        let mut fm = FlexModel::new(robot)?;
        let layout = fm.layout().clone();
        let d = layout.dim();
        let dim = d + if extended { n } else { 0 };
        let np = layout.outputs();
        let substeps = Self::substeps_for(&mut fm, q0, period);
        let mut obs = Self {
            layout,
            noise: noise.clone(),
            extended,
            substeps,
            dim,
            est: Estimate::zeros(n),
            x: DVector::zeros(dim),
            p: DMatrix::zeros(dim, dim),
            k: std::array::from_fn(|_| vec![0.0; d]),
            f0: vec![0.0; d],
            jac: DMatrix::zeros(dim, dim),
            z: DMatrix::zeros(dim, dim),
            r: DMatrix::zeros(dim, dim),
            f: DMatrix::zeros(dim, dim),
            work: DMatrix::zeros(dim, dim),
            work2: DMatrix::zeros(dim, dim),
            s: DMatrix::zeros(np, np),
            gain_t: DMatrix::zeros(np, dim),
            innov: vec![0.0; np],
            sigma: vec![0.0; n],
            zbuf: vec![0.0; dim],
            base: vec![0.0; dim],
            col: vec![0.0; np],
            fm,
        };
        obs.init_covariance();
        Ok(obs)
    }

    /// RK4 sub-steps per period: `ρ(A) h ≤ 2` (inside RK4's real-axis
    /// limit 2.785) for the Jacobian `A` of the model at rest at `q0`
    /// (where the friction slope is largest), the motors at the spring
    /// equilibrium.
    fn substeps_for(fm: &mut FlexModel, q0: &DVector<f64>, period: f64) -> usize {
        let layout = fm.layout().clone();
        let (n, d) = (layout.dof(), layout.dim());
        let mut data = flexjoint_model::Data::new(&fm.robot().model);
        let Ok(g) = flexjoint_model::gravity(&fm.robot().model, &mut data, q0) else {
            return 1;
        };
        let mut x0 = vec![0.0; d];
        for i in 0..n {
            x0[i] = q0[i];
            if let Some(s) = layout.slot(i) {
                x0[2 * n + s] = fm.robot().joints[i].motor_angle_for(q0[i], g[i]);
            }
        }
        let tau = DVector::zeros(n);
        let sigma = vec![0.0; n];
        let (mut f0, mut f1) = (vec![0.0; d], vec![0.0; d]);
        if !fm.derivative(&x0, &tau, &sigma, &mut f0) {
            return 1;
        }
        let mut a = DMatrix::zeros(d, d);
        let mut x = x0.clone();
        for k in 0..d {
            let h = 1e-7 * x0[k].abs().max(1.0);
            x[k] = x0[k] + h;
            let ok = fm.derivative(&x, &tau, &sigma, &mut f1);
            x[k] = x0[k];
            if !ok {
                return 1;
            }
            for i in 0..d {
                a[(i, k)] = (f1[i] - f0[i]) / h;
            }
        }
        let rho = flexjoint_analysis::spectral_radius(&a).unwrap_or(0.0);
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let s = (rho * period / 2.0).ceil().max(1.0) as usize;
        s.min(1000)
    }

    /// RK4 sub-steps per period.
    #[must_use]
    pub fn substeps(&self) -> usize {
        self.substeps
    }

    /// The state covariance.
    #[must_use]
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }

    /// True when σ is estimated.
    #[must_use]
    pub fn is_extended(&self) -> bool {
        self.extended
    }

    /// The noise settings.
    #[must_use]
    pub fn noise(&self) -> &EkfNoise {
        &self.noise
    }

    fn init_covariance(&mut self) {
        let (n, m) = (self.layout.dof(), self.layout.elastic());
        self.p.fill(0.0);
        let rm = self.noise.r[1];
        let [pq, pv, pm, ps] = self.noise.p0;
        for i in 0..n {
            self.p[(i, i)] = pq * pq;
            self.p[(n + i, n + i)] = pv * pv;
        }
        for (s, &i) in self.layout.elastic_joints().iter().enumerate() {
            let nn = self.fm.ratios()[i];
            self.p[(2 * n + s, 2 * n + s)] = rm * rm;
            self.p[(2 * n + m + s, 2 * n + m + s)] = (pm * nn).powi(2);
        }
        if self.extended {
            let d = self.layout.dim();
            for i in 0..n {
                self.p[(d + i, d + i)] = ps * ps;
            }
        }
    }

    /// One RK4 step of length `h` on `x[..d]` (σ held).
    fn rk4(&mut self, tau: &DVector<f64>, h: f64) -> bool {
        let d = self.layout.dim();
        self.base.copy_from_slice(self.x.as_slice());
        self.zbuf.copy_from_slice(self.x.as_slice());
        let mut ok = true;
        // stage s evaluates at base + c_s h k_{s−1}, c = (½, ½, 1)
        for (s, c) in [0.5 * h, 0.5 * h, h, 0.0].into_iter().enumerate() {
            let k = &mut self.k[s];
            ok &= eval_into(
                &mut self.fm,
                &mut self.sigma,
                self.extended,
                &self.zbuf,
                tau,
                k,
            );
            if s < 3 {
                let next = self.zbuf[..d].iter_mut().zip(&self.base[..d]).zip(&k[..d]);
                for ((z, b), ki) in next {
                    *z = b + c * ki;
                }
            }
        }
        if ok {
            let [k1, k2, k3, k4] = &self.k;
            for i in 0..d {
                self.x[i] = self.base[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
            }
        }
        ok
    }

    /// Continuous Jacobian `∂f/∂z` (rows of σ zero) by forward differences.
    fn jacobian(&mut self, tau: &DVector<f64>) -> bool {
        let d = self.layout.dim();
        let n = self.layout.dof();
        let ext = self.extended;
        self.zbuf.copy_from_slice(self.x.as_slice());
        if !eval_into(
            &mut self.fm,
            &mut self.sigma,
            ext,
            &self.zbuf,
            tau,
            &mut self.f0,
        ) {
            return false;
        }
        self.jac.fill(0.0);
        for k in 0..self.dim {
            let x0 = self.x[k];
            // positions and velocities in rad, motor angles scaled by their size
            let scale = if (2 * n..d).contains(&k) {
                x0.abs().max(1.0)
            } else {
                1.0
            };
            let h = 1e-7 * scale;
            self.zbuf[k] = x0 + h;
            let ok = eval_into(
                &mut self.fm,
                &mut self.sigma,
                ext,
                &self.zbuf,
                tau,
                &mut self.k[0],
            );
            self.zbuf[k] = x0;
            if !ok {
                return false;
            }
            for i in 0..d {
                self.jac[(i, k)] = (self.k[0][i] - self.f0[i]) / h;
            }
        }
        true
    }

    fn step(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64) {
        let dim = self.dim;
        #[allow(clippy::cast_precision_loss)]
        let h = dt / self.substeps as f64;
        if !self.jacobian(tau) {
            return;
        }
        // F = R(A h)^s with R(z) = I + z (I + z/2 (I + z/3 (I + z/4)))
        self.z.copy_from(&self.jac);
        self.z *= h;
        self.r.fill_with_identity();
        for c in [4.0, 3.0, 2.0, 1.0] {
            // r = I + (z / c) r
            matmul_into(&mut self.work, 1.0 / c, &self.z, &self.r);
            self.r.copy_from(&self.work);
            for i in 0..dim {
                self.r[(i, i)] += 1.0;
            }
        }
        self.f.copy_from(&self.r);
        for _ in 1..self.substeps {
            matmul_into(&mut self.work, 1.0, &self.r, &self.f);
            self.f.copy_from(&self.work);
        }
        // mean prediction
        for _ in 0..self.substeps {
            if !self.rk4(tau, h) {
                return;
            }
        }
        // P⁻ = F P Fᵀ + Q T
        matmul_into(&mut self.work, 1.0, &self.f, &self.p);
        matmul_nt_into(&mut self.p, &self.work, &self.f);
        let (n, m) = (self.layout.dof(), self.layout.elastic());
        let d = self.layout.dim();
        let [qa, qm, qs] = self.noise.q;
        for i in 0..n {
            self.p[(n + i, n + i)] += qa * dt;
        }
        for s in 0..m {
            self.p[(2 * n + m + s, 2 * n + m + s)] += qm * dt;
        }
        if self.extended {
            for i in 0..n {
                self.p[(d + i, d + i)] += qs * dt;
            }
        }
        // correction
        let np = self.layout.outputs();
        let [rl, rm] = self.noise.r;
        for a in 0..np {
            let ia = self.layout.position_index(a);
            for b in 0..np {
                self.s[(a, b)] = self.p[(ia, self.layout.position_index(b))];
            }
            self.s[(a, a)] += if a < n { rl * rl } else { rm * rm };
            self.innov[a] = self.layout.measured(y, a) - self.x[ia];
        }
        if !cholesky_in_place(&mut self.s) {
            return;
        }
        // Kᵀ = S⁻¹ H P⁻ (P⁻ symmetric)
        for a in 0..np {
            let ia = self.layout.position_index(a);
            for k in 0..dim {
                self.gain_t[(a, k)] = self.p[(ia, k)];
            }
        }
        for k in 0..dim {
            for a in 0..np {
                self.col[a] = self.gain_t[(a, k)];
            }
            cholesky_substitute(&self.s, &mut self.col);
            for a in 0..np {
                self.gain_t[(a, k)] = self.col[a];
            }
        }
        for k in 0..dim {
            let mut dx = 0.0;
            for a in 0..np {
                dx += self.gain_t[(a, k)] * self.innov[a];
            }
            self.x[k] += dx;
        }
        // Joseph form: P = (I − K H) P⁻ (I − K H)ᵀ + K R Kᵀ
        self.work.fill_with_identity();
        for a in 0..np {
            let ia = self.layout.position_index(a);
            for k in 0..dim {
                self.work[(k, ia)] -= self.gain_t[(a, k)];
            }
        }
        matmul_into(&mut self.work2, 1.0, &self.work, &self.p);
        matmul_nt_into(&mut self.p, &self.work2, &self.work);
        for a in 0..np {
            let r2 = if a < n { rl * rl } else { rm * rm };
            for i in 0..dim {
                let ki = self.gain_t[(a, i)] * r2;
                for j in 0..dim {
                    self.p[(i, j)] += ki * self.gain_t[(a, j)];
                }
            }
        }
        // symmetrise against rounding
        for i in 0..dim {
            for j in 0..i {
                let v = 0.5 * (self.p[(i, j)] + self.p[(j, i)]);
                self.p[(i, j)] = v;
                self.p[(j, i)] = v;
            }
        }
        self.publish();
    }

    fn publish(&mut self) {
        let d = self.layout.dim();
        self.layout
            .unpack(&self.x.as_slice()[..d], self.fm.ratios(), &mut self.est);
        if self.extended {
            for i in 0..self.layout.dof() {
                self.est.sigma[i] = self.x[d + i];
            }
        } else {
            self.est.sigma.fill(0.0);
        }
    }
}

impl Observer for Ekf {
    fn dof(&self) -> usize {
        self.layout.dof()
    }

    fn reset(&mut self, y: &Measurement) {
        // the initial covariance does not depend on the state
        self.init_covariance();
        self.layout.reset_from(y, self.x.as_mut_slice());
        self.publish();
    }

    fn update(&mut self, y: &Measurement, tau: &DVector<f64>, dt: f64) {
        self.step(y, tau, dt);
    }

    fn estimate(&self) -> &Estimate {
        &self.est
    }
}

impl StateObserver for Ekf {
    fn state_dim(&self) -> usize {
        self.dim
    }

    fn state(&self, out: &mut [f64]) {
        out.copy_from_slice(self.x.as_slice());
    }

    fn set_state(&mut self, x: &[f64]) {
        self.x.copy_from_slice(x);
        self.publish();
    }

    fn set_estimate(&mut self, e: &Estimate) {
        let d = self.layout.dim();
        self.layout.pack(e, &mut self.x.as_mut_slice()[..d]);
        if self.extended {
            for i in 0..self.layout.dof() {
                self.x[d + i] = e.sigma[i];
            }
        }
        self.publish();
    }

    fn boxed_clone(&self) -> Box<dyn StateObserver> {
        Box::new(self.clone())
    }
}
