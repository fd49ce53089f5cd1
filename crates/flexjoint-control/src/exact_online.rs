//! Indirect adaptive exact tracking: the feedback-linearising controller
//! whose model is identified online while it runs.

use flexjoint_core::{ControlInput, Controller, Error};
use flexjoint_model::{Robot, StandardMap};
use nalgebra::DVector;

use crate::online::{OnlineIdentification, OnlineOptions};
use crate::{ExactGains, ExactOptions, ExactTracking};

/// Options of [`ExactOnline`].
#[derive(Debug, Clone, PartialEq)]
pub struct ExactOnlineOptions {
    /// The exact controller's options.
    pub exact: ExactOptions,
    /// The online identification's options.
    pub online: OnlineOptions,
    /// No estimate is committed before this time, s (the filters and the
    /// first rows settle).
    pub warmup: f64,
    /// Time between commits of the estimate into the controller's model, s.
    pub commit_period: f64,
}

impl ExactOnlineOptions {
    /// Defaults for `dof` joints: the exact controller's defaults, the
    /// online defaults ([`OnlineOptions::new`]), a 2 s warm-up and a commit
    /// every 0.1 s.
    #[must_use]
    pub fn new(dof: usize) -> Self {
        Self {
            exact: ExactOptions::default(),
            online: OnlineOptions::new(dof),
            warmup: 2.0,
            commit_period: 0.1,
        }
    }
}

/// Indirect adaptive exact tracking (certainty equivalence; Ioannou & Sun,
/// *Robust Adaptive Control*, 1996, §7.4 on indirect schemes): the
/// [`ExactTracking`] law of Spong (1987) on a model whose base inertial
/// parameters and Coulomb, stiction and viscous friction are estimated
/// online by [`OnlineIdentification`] from the encoders alone (the spring
/// torque `K (θ/N − q)`), starting from the controller's (mismatched)
/// model with no offline identification.
///
/// Every [`ExactOnlineOptions::commit_period`] after
/// [`ExactOnlineOptions::warmup`], the estimate `(β̂, f̂)` is mapped onto
/// standard link parameters ([`StandardMap`], `P π = β̂`) and committed
/// into the controller's model only when every body is physically valid
/// (positive mass, positive definite inertia, triangle inequality);
/// negative friction estimates are committed as zero. Otherwise the
/// previous model stays and the rejection is counted
/// ([`ExactOnline::commits`]). Gravity, stiffness, gear ratios, motor
/// inertia and damping stay the controller's.
///
/// Between commits the law is exactly [`ExactTracking`] (its stability
/// conditions and gain rule apply to the committed model's error, which
/// shrinks as the estimate converges); the control torque does not enter
/// the estimation (the regressor uses the encoders and the reference), so
/// the estimate's convergence depends on the excitation of the motion, not
/// on the law. Cost per step: the exact law plus the estimator's update
/// ([`OnlineIdentification`]: three regressor recursions, `n` rank-one
/// updates of the `p × p` information matrix, a solve every few samples);
/// no allocation.
#[derive(Debug, Clone)]
pub struct ExactOnline {
    exact: ExactTracking,
    ident: OnlineIdentification,
    map: StandardMap,
    options: ExactOnlineOptions,
    prior: Robot,
    prior_pi: DVector<f64>,
    last_commit: f64,
    commits: u64,
    rejected: u64,
    last_fraction: f64,
    trial: DVector<f64>,
}

impl ExactOnline {
    /// The controller on the controller's view `robot` of the robot.
    ///
    /// # Errors
    /// As [`ExactTracking::new`] and [`OnlineIdentification::new`], and
    /// [`Error::InvalidParameter`] for a negative warm-up or a non-positive
    /// commit period.
    pub fn new(
        robot: &Robot,
        gains: ExactGains,
        options: ExactOnlineOptions,
    ) -> Result<Self, Error> {
        if !(options.warmup.is_finite() && options.warmup >= 0.0) {
            return Err(Error::InvalidParameter {
                name: "controller.warmup".to_owned(),
                value: options.warmup,
                reason: "must be a finite time ≥ 0 s".to_owned(),
            });
        }
        Error::check_positive("controller.commit_period", options.commit_period)?;
        let exact = ExactTracking::new(robot, gains, options.exact)?;
        let ident = OnlineIdentification::new(robot, options.online.clone())?;
        let map = StandardMap::new(&robot.model, ident.base());
        Ok(Self {
            exact,
            ident,
            map,
            options,
            prior: robot.clone(),
            prior_pi: robot.model.inertial_parameters(),
            last_commit: f64::NEG_INFINITY,
            commits: 0,
            rejected: 0,
            last_fraction: 0.0,
            trial: robot.model.inertial_parameters(),
        })
    }

    /// The online estimator (estimate, names, information matrix).
    #[must_use]
    pub fn identification(&self) -> &OnlineIdentification {
        &self.ident
    }

    /// The exact controller with the model committed last.
    #[must_use]
    pub fn exact(&self) -> &ExactTracking {
        &self.exact
    }

    /// The options.
    #[must_use]
    pub fn options(&self) -> &ExactOnlineOptions {
        &self.options
    }

    /// Commits made and estimates rejected (no physically valid mapping).
    #[must_use]
    pub fn commits(&self) -> (u64, u64) {
        (self.commits, self.rejected)
    }

    /// Maps the current estimate and commits the largest physically valid
    /// step toward it; returns the fraction committed (1: all of it).
    fn commit(&mut self) -> f64 {
        self.ident.solve();
        let x = self.ident.estimate();
        self.map.map(x);
        let robot = self.exact.robot_mut();
        let fraction = valid_fraction(
            &robot.model,
            self.map.scaled_prior(),
            self.map.mapped(),
            &mut self.trial,
        );
        if fraction <= 0.0 {
            return 0.0;
        }
        if robot.model.set_inertial_parameters(&self.trial).is_err() {
            return 0.0;
        }
        let nb = self.ident.base_len();
        for (i, j) in robot.joints.iter_mut().enumerate() {
            j.friction.coulomb = x[nb + 3 * i].max(0.0);
            j.friction.stiction = x[nb + 3 * i + 1].max(0.0);
            j.friction.viscous = x[nb + 3 * i + 2].max(0.0);
        }
        fraction
    }
}

/// The largest `t ∈ [0, 1]` (bisection, 2⁻²⁰) for which
/// `π_s + t (π − π_s)` is physically valid, written into `trial`; 0 when
/// not even `π_s` is.
fn valid_fraction(
    model: &flexjoint_model::Model,
    pis: &DVector<f64>,
    pi: &DVector<f64>,
    trial: &mut DVector<f64>,
) -> f64 {
    let set = |t: f64, trial: &mut DVector<f64>| {
        for j in 0..pi.len() {
            trial[j] = pis[j] + t * (pi[j] - pis[j]);
        }
        model.first_invalid_body(trial).is_none()
    };
    if set(1.0, trial) {
        return 1.0;
    }
    if !set(0.0, trial) {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..20 {
        let mid = 0.5 * (lo + hi);
        if set(mid, trial) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    set(lo, trial);
    lo
}

impl Controller for ExactOnline {
    fn dof(&self) -> usize {
        self.exact.dof()
    }

    fn reset(&mut self) {
        self.exact.reset();
        self.ident.reset();
        let prior = &self.prior;
        let robot = self.exact.robot_mut();
        // the prior was valid when the controller was built
        let _ = robot.model.set_inertial_parameters(&self.prior_pi);
        for (j, p) in robot.joints.iter_mut().zip(&prior.joints) {
            j.friction = p.friction;
        }
        self.last_commit = f64::NEG_INFINITY;
        self.commits = 0;
        self.rejected = 0;
    }

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        self.ident
            .update(input.measurement, Some(&input.reference.qd), input.dt)?;
        if input.t >= self.options.warmup
            && input.t - self.last_commit >= self.options.commit_period * (1.0 - 1e-9)
        {
            self.last_commit = input.t;
            let f = self.commit();
            self.last_fraction = f;
            if f >= 1.0 {
                self.commits += 1;
            } else {
                self.rejected += 1;
            }
        }
        self.exact.compute(input, tau)
    }

    fn adapted_parameters(&self) -> Option<&DVector<f64>> {
        Some(self.ident.estimate())
    }

    fn adaptation_information(&self) -> Option<nalgebra::DMatrix<f64>> {
        Some(self.ident.information_si())
    }
}
