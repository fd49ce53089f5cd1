use flexjoint_analysis::format::{g, vec_str};
use flexjoint_analysis::{DesignContext, Finding, MAX_DENSE_DOF};
use flexjoint_core::{ControlInput, Controller, Error, Transmission};
use flexjoint_model::{gravity, rnea, Data, Model, Robot};
use nalgebra::DVector;
use serde::{Deserialize, Serialize};

/// Set-point or tracking form of [`PdGravity`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PdMode {
    /// Regulation to `q_d(t)` treated as constant: gravity compensation at
    /// the reference, no feed-forward (Tomei 1991).
    SetPoint,
    /// Adds the rigid inverse dynamics of the reference and the motor
    /// inertia and damping as feed-forward.
    Tracking,
}

/// Motor-side PD with gravity compensation for elastic joints
/// (P. Tomei, "A simple PD controller for robots with elastic joints",
/// IEEE TAC 36(10), 1991), written in this project's conventions.
///
/// With the link torque the reference needs,
/// `τ_L = G(q_d)` (set-point) or `τ_L = M(q_d) q̈_d + C(q_d, q̇_d) q̇_d + G(q_d) + F(q̇_d)`
/// (tracking), the motor reference winds the spring to deliver it,
/// `θ_d,i = N_i (q_d,i + τ_L,i / K_i)` (rigid joints: `θ_d,i = N_i q_d,i`), and
///
/// ```text
/// τ_i = k_p,i (θ_d,i − θ̂_i) + k_d,i (θ̇_d,i − θ̂̇_i) + τ_L,i / N_i  [+ J_i θ̈_d,i + B_i θ̇_d,i]
/// ```
///
/// with `θ̇_d = N q̇_d`, `θ̈_d = N q̈_d` and the bracket only in tracking mode.
/// Gains are motor-side (N·m/rad, N·m·s/rad); the link-side equivalents
/// are `N² k_p`, `N² k_d`.
///
/// Stability (set-point, Tomei 1991): the closed loop has the unique,
/// globally asymptotically stable equilibrium `q = q_d` when `k_p, k_d > 0`
/// and the smallest eigenvalue of the link-side stiffness of the
/// spring–PD chain, `min_i K_i N_i² k_p,i / (K_i + N_i² k_p,i)`, exceeds
/// `α = max_q ‖∂G/∂q‖₂` (the gravity gradient bound). A rigid joint only
/// needs `N_i² k_p,i > α`.
#[derive(Debug, Clone)]
pub struct PdGravity {
    robot: Robot,
    data: Data,
    kp: DVector<f64>,
    kd: DVector<f64>,
    mode: PdMode,
}

impl PdGravity {
    /// A controller using `robot` (the controller's possibly inexact view
    /// of the robot, cloned once) with motor-side gains `kp`, `kd`.
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] for gains or joints of the wrong length,
    /// [`Error::InvalidParameter`] for a gain that is not positive.
    pub fn new(
        robot: &Robot,
        kp: DVector<f64>,
        kd: DVector<f64>,
        mode: PdMode,
    ) -> Result<Self, Error> {
        let n = robot.model.dof();
        Error::check_len("controller joints", n, robot.joints.len())?;
        Error::check_len("controller.kp", n, kp.len())?;
        Error::check_len("controller.kd", n, kd.len())?;
        for i in 0..n {
            Error::check_positive(&format!("controller.kp[{i}]"), kp[i])?;
            Error::check_positive(&format!("controller.kd[{i}]"), kd[i])?;
        }
        let data = Data::new(&robot.model);
        Ok(Self {
            robot: robot.clone(),
            data,
            kp,
            kd,
            mode,
        })
    }

    /// Motor-side proportional gains.
    #[must_use]
    pub fn kp(&self) -> &DVector<f64> {
        &self.kp
    }

    /// Motor-side derivative gains.
    #[must_use]
    pub fn kd(&self) -> &DVector<f64> {
        &self.kd
    }

    /// The controller's view of the robot.
    #[must_use]
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Set-point or tracking.
    #[must_use]
    pub fn mode(&self) -> PdMode {
        self.mode
    }

    /// The smallest link-side stiffness of the spring–PD chain,
    /// `min_i K_i N_i² k_p,i / (K_i + N_i² k_p,i)` (rigid joints: `N_i² k_p,i`),
    /// to compare with the gravity gradient bound (see the type docs).
    #[must_use]
    pub fn chain_stiffness(&self) -> f64 {
        self.robot
            .joints
            .iter()
            .zip(self.kp.iter())
            .map(|(j, kp)| {
                let kpl = j.gear_ratio * j.gear_ratio * kp;
                match j.transmission {
                    Transmission::Elastic { stiffness } => stiffness * kpl / (stiffness + kpl),
                    Transmission::Rigid => kpl,
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Tomei's set-point condition (Tomei 1991): the chain stiffness
    /// [`chain_stiffness`](Self::chain_stiffness) of this controller's model
    /// must exceed `α = max_q ‖∂G/∂q‖₂` of the plant's model `plant` over
    /// the joint limits ([`gravity_gradient_bound_about`](crate::gains::gravity_gradient_bound_about)
    /// the initial position `q0`); an error finding when it fails, naming
    /// the weakest joint.
    #[must_use]
    pub fn tomei_condition(
        &self,
        plant: &Model,
        q0: &DVector<f64>,
        ctx: &DesignContext<'_>,
    ) -> Vec<Finding> {
        let chain = self.chain_stiffness();
        if plant.dof() > MAX_DENSE_DOF {
            return vec![Finding::info(
                Finding::TOMEI,
                format!(
                    "{} joints: the scan of ‖∂G/∂q‖₂ for Tomei's condition is skipped above \
                     {MAX_DENSE_DOF} joints (chain stiffness min_i K N² kp/(K + N² kp) = {})",
                    plant.dof(),
                    g(chain)
                ),
            )];
        }
        let (alpha, at) = match crate::gains::gravity_gradient_bound_about(plant, q0) {
            Ok(v) => v,
            Err(e) => return vec![Finding::error(Finding::TOMEI, format!("∂G/∂q: {e}"))],
        };
        let weakest = self
            .robot
            .joints
            .iter()
            .zip(self.kp().iter())
            .enumerate()
            .map(|(i, (j, kp))| {
                let kpl = j.gear_ratio * j.gear_ratio * kp;
                let s = j.stiffness().map_or(kpl, |k| k * kpl / (k + kpl));
                (i, s)
            })
            .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
            .0;
        let msg = format!(
            "chain stiffness min_i K N² kp/(K + N² kp) = {} (joint {}) vs α = max ‖∂G/∂q‖₂ ≈ {} \
             over the joint limits (at q = {})",
            g(chain),
            ctx.names.get(weakest).map_or("?", String::as_str),
            g(alpha),
            vec_str(at.as_slice())
        );
        if chain > alpha {
            vec![Finding::info(
                Finding::TOMEI,
                format!(
                    "{msg}: Tomei's set-point condition holds (margin {}×)",
                    g(chain / alpha)
                ),
            )]
        } else {
            vec![Finding::error(
                Finding::TOMEI,
                format!(
                    "{msg}: Tomei's condition chain stiffness > α is violated, the PD with gravity \
                     compensation at q_d can have other equilibria than q_d (raise {}.kp)",
                    ctx.key
                ),
            )]
        }
    }
}

impl Controller for PdGravity {
    fn dof(&self) -> usize {
        self.robot.model.dof()
    }

    fn reset(&mut self) {}

    fn compute(&mut self, input: &ControlInput<'_>, tau: &mut DVector<f64>) -> Result<(), Error> {
        let r = input.reference;
        let e = input.estimate;
        let tracking = self.mode == PdMode::Tracking;
        let link = if tracking {
            rnea(&self.robot.model, &mut self.data, &r.q, &r.qd, &r.qdd)?
        } else {
            gravity(&self.robot.model, &mut self.data, &r.q)?
        };
        for (i, j) in self.robot.joints.iter().enumerate() {
            let mut tl = link[i];
            if tracking {
                tl += j.friction.force(r.qd[i]);
            }
            let theta_d = j.motor_angle_for(r.q[i], tl);
            let (thd_d, thdd_d) = if tracking {
                (j.motor_side(r.qd[i]), j.motor_side(r.qdd[i]))
            } else {
                (0.0, 0.0)
            };
            let mut u = self.kp[i] * (theta_d - e.theta[i])
                + self.kd[i] * (thd_d - e.thetad[i])
                + j.motor_side_torque(tl);
            if tracking {
                u += j.motor_inertia * thdd_d + j.motor_damping * thd_d;
            }
            tau[i] = u;
        }
        Ok(())
    }
}
