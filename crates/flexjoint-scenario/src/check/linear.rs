//! The loop linearised at the initial state: `A = ∂f/∂x`, `B = ∂f/∂τ` of
//! the plant and `K = ∂κ/∂x̂ + ∂κ/∂y P` of the controller, by central
//! differences ([`flexjoint_analysis::jacobian`]).

use flexjoint_analysis::format::vec_str;
use flexjoint_analysis::{central_steps, jacobian, linearise as linearise_plant, FD_REL};
use flexjoint_core::{
    ControlInput, Controller, Estimate, FlexState, JointParams, Measurement, ReferenceSample,
    Stribeck,
};
use flexjoint_model::Model;
use flexjoint_sim::{IntegratorConfig, NativePlant};
use nalgebra::{DMatrix, DVector};

use super::coords::Coords;
use super::Context;

/// The loop linearised at the initial state.
pub(super) struct Linear {
    pub coords: Coords,
    /// `∂f/∂x` without friction (its value at v₀ is held as a disturbance).
    pub a_nf: DMatrix<f64>,
    /// `∂f/∂τ`.
    pub b: DMatrix<f64>,
    /// `∂f/∂d` for a link-side torque `d`: friction adds `−(∂f/∂d) diag(F') `
    /// to the velocity columns.
    pub d_cols: DMatrix<f64>,
    /// `∂κ/∂x̂` (estimate).
    pub k_est: DMatrix<f64>,
    /// `∂κ/∂y` (measured positions).
    pub k_meas: DMatrix<f64>,
    /// Friction slope with the sign held, at the initial velocity.
    pub slope_held: Vec<f64>,
    /// Friction slope at zero velocity, regularised (for a rigid joint it
    /// includes the reflected motor-side friction slope `N² f_c / v_m`).
    pub slope_zero: Vec<f64>,
    /// Rate `f_c / (v_m J)` of the plant's motor-side friction at zero motor
    /// velocity, per elastic slot (1/s).
    pub motor_zero: Vec<f64>,
    /// Torque at the operating point.
    pub tau0: DVector<f64>,
}

impl Linear {
    /// `A` with the friction slopes `slope` on the link velocities.
    pub fn a_with(&self, slope: &[f64]) -> DMatrix<f64> {
        let mut a = self.a_nf.clone();
        let n = self.coords.n();
        for (j, s) in slope.iter().enumerate() {
            let col = self.d_cols.column(j) * (-s);
            let mut target = a.column_mut(n + j);
            target += col;
        }
        a
    }

    /// `A` with every friction slope at zero velocity, link and motor side.
    pub fn a_zero(&self) -> DMatrix<f64> {
        let mut a = self.a_with(&self.slope_zero);
        let (n, m) = (self.coords.n(), self.coords.m());
        for (e, r) in self.motor_zero.iter().enumerate() {
            a[(2 * n + m + e, 2 * n + m + e)] -= r;
        }
        a
    }

    /// `K = ∂κ/∂x̂ + ∂κ/∂y P`.
    pub fn k(&self) -> DMatrix<f64> {
        &self.k_est + &self.k_meas * self.coords.pos_selector()
    }
}

/// Evaluates `f` and `κ` on reduced states.
struct Evaluator<'a> {
    coords: Coords,
    plant: NativePlant,
    controller: &'a mut dyn Controller,
    reference: &'a ReferenceSample,
    dt: f64,
    state: FlexState,
    deriv: FlexState,
    est_state: FlexState,
    est: Estimate,
    meas: Measurement,
    tau: DVector<f64>,
}

impl Evaluator<'_> {
    fn f(&mut self, x: &DVector<f64>, tau: &DVector<f64>) -> Result<DVector<f64>, String> {
        self.coords.to_state(x, &mut self.state);
        self.plant
            .derivative(&self.state, tau, &mut self.deriv)
            .map_err(|e| e.to_string())?;
        let d = self.coords.pack(&self.deriv);
        if d.iter().all(|v| v.is_finite()) {
            Ok(d)
        } else {
            Err("the plant's derivative is not finite".to_owned())
        }
    }

    fn f_with_disturbance(
        &mut self,
        x: &DVector<f64>,
        tau: &DVector<f64>,
        d: &DVector<f64>,
    ) -> Result<DVector<f64>, String> {
        self.plant
            .set_link_disturbance(d)
            .map_err(|e| e.to_string())?;
        self.f(x, tau)
    }

    /// `κ(x̂, y)`, the controller reset first.
    fn kappa(
        &mut self,
        x_est: &DVector<f64>,
        y_pos: &DVector<f64>,
    ) -> Result<DVector<f64>, String> {
        self.coords.to_state(x_est, &mut self.est_state);
        self.est.set_from_state(&self.est_state);
        self.coords.to_measurement(y_pos, &mut self.meas);
        self.controller.reset();
        self.tau.fill(0.0);
        let input = ControlInput::new(0.0, self.dt, self.reference, &self.est, &self.meas);
        self.controller
            .compute(&input, &mut self.tau)
            .map_err(|e| format!("controller: {e}"))?;
        if self.tau.iter().all(|v| v.is_finite()) {
            Ok(self.tau.clone())
        } else {
            Err(format!(
                "the controller returned a non-finite torque {}",
                vec_str(self.tau.as_slice())
            ))
        }
    }
}

/// Friction slope with the sign held: `dF/dv` of the `v_s → 0` model,
/// `f₃ − f₂ f₄ e^{−f₄|v|}` for `v ≠ 0` and `f₃` at `v = 0`.
fn slope_sign_held(f: &Stribeck, v: f64) -> f64 {
    Stribeck {
        smoothing_velocity: 0.0,
        ..*f
    }
    .derivative(v)
}

/// Linearises plant and controller at the initial state. Steps: relative
/// [`FD_REL`] with a floor of 0.1 (link) or `0.1 max(|N|, 1)` (motor) for
/// the state, `10⁻⁴ max(|τ|, 10⁻³)` for the torque and `10⁻⁴ max(|d|, 1)`
/// for the link disturbance.
pub(super) fn linearise(
    model: &Model,
    joints: &[JointParams],
    controller: &mut dyn Controller,
    ctx: &Context,
) -> Result<Linear, String> {
    let n = model.dof();
    let coords = Coords::new(joints);
    let frictionless: Vec<JointParams> = joints
        .iter()
        .map(|j| JointParams {
            friction: Stribeck::none(),
            ..*j
        })
        .collect();
    let plant = NativePlant::new(
        &flexjoint_model::Robot::from_parts(model.clone(), frictionless),
        IntegratorConfig::default(),
    )
    .map_err(|e| e.to_string())?;
    let v0 = &ctx.initial.qd;
    let d0 = DVector::from_fn(n, |i, _| -joints[i].friction.force(v0[i]));
    let mut ev = Evaluator {
        coords: coords.clone(),
        plant,
        controller,
        reference: &ctx.reference,
        dt: ctx.period,
        state: FlexState::zeros(n),
        deriv: FlexState::zeros(n),
        est_state: FlexState::zeros(n),
        est: Estimate::zeros(n),
        meas: Measurement::zeros(n),
        tau: DVector::zeros(n),
    };
    let x0 = coords.pack(&ctx.initial);
    let dim = coords.dim();
    let steps = central_steps(&x0, FD_REL, |k| coords.scale_floor(k));
    let p0 = coords.positions(&x0);
    let tau0 = ev.kappa(&x0, &p0)?;
    ev.plant
        .set_link_disturbance(&d0)
        .map_err(|e| e.to_string())?;
    let tau_steps = central_steps(&tau0, 1e-4, |_| 1e-3);
    let (a_nf, b) = linearise_plant(|x: &_, t: &_| ev.f(x, t), &x0, &tau0, &steps, &tau_steps)?;
    let d_steps = central_steps(&d0, 1e-4, |_| 1.0);
    let d_cols = jacobian(&d0, &d_steps, dim, |d| ev.f_with_disturbance(&x0, &tau0, d))?;
    let k_est = jacobian(&x0, &steps, n, |x| ev.kappa(x, &p0))?;
    let p_steps: Vec<f64> = (0..coords.npos())
        .map(|p| steps[coords.pos_index(p)])
        .collect();
    let k_meas = jacobian(&p0, &p_steps, n, |p| ev.kappa(&x0, p))?;
    ev.controller.reset();
    let slope_held = joints
        .iter()
        .enumerate()
        .map(|(i, j)| slope_sign_held(&j.friction, v0[i]))
        .collect();
    let motor = |i: usize| ctx.motor_friction.get(i).copied().unwrap_or((0.0, 1.0));
    let slope_zero = joints
        .iter()
        .enumerate()
        .map(|(i, j)| {
            let (fc, vm) = motor(i);
            let reflected = if j.is_elastic() {
                0.0
            } else {
                j.gear_ratio * j.gear_ratio * fc / vm
            };
            j.friction.derivative(0.0) + reflected
        })
        .collect();
    let motor_zero = coords
        .layout
        .elastic_joints()
        .iter()
        .map(|&i| {
            let (fc, vm) = motor(i);
            fc / (vm * joints[i].motor_inertia)
        })
        .collect();
    for (what, m) in [
        ("A", &a_nf),
        ("B", &b),
        ("dF/dd", &d_cols),
        ("K", &k_est),
        ("K_y", &k_meas),
    ] {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(format!("the Jacobian {what} is not finite"));
        }
    }
    Ok(Linear {
        coords,
        a_nf,
        b,
        d_cols,
        k_est,
        k_meas,
        slope_held,
        slope_zero,
        motor_zero,
        tau0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexjoint_analysis::balanced_eigenvalues;

    /// A controller that commands nothing.
    struct Zero(usize);

    impl Controller for Zero {
        fn dof(&self) -> usize {
            self.0
        }
        fn reset(&mut self) {}
        fn compute(
            &mut self,
            _: &ControlInput<'_>,
            tau: &mut DVector<f64>,
        ) -> Result<(), flexjoint_core::Error> {
            tau.fill(0.0);
            Ok(())
        }
    }

    #[test]
    fn undamped_rcmm_modes_match_the_paper_notes() {
        // docs/paper-notes.md §6.1: at q = 0, without friction and motor
        // damping, ω² = −11.35, 0 (d3), 8.50 and the elastic modes 17.83,
        // 39.16, 259.12 rad/s
        let robot = super::super::rcmm();
        let joints: Vec<JointParams> = robot
            .joints
            .iter()
            .map(|j| JointParams {
                friction: Stribeck::none(),
                motor_damping: 0.0,
                ..*j
            })
            .collect();
        let ctx = Context::for_test(3, FlexState::zeros(3), true);
        let lin = linearise(&robot.model, &joints, &mut Zero(3), &ctx).unwrap();
        let e = balanced_eigenvalues(&lin.a_with(&lin.slope_held)).unwrap();
        let mut mags: Vec<f64> = e.iter().map(|z| z.norm()).collect();
        mags.sort_by(f64::total_cmp);
        let want = [
            0.0,
            0.0,
            8.50f64.sqrt(),
            8.50f64.sqrt(),
            11.35f64.sqrt(),
            11.35f64.sqrt(),
            17.83,
            17.83,
            39.16,
            39.16,
            259.12,
            259.12,
        ];
        for (got, w) in mags.iter().zip(want) {
            assert!((got - w).abs() <= 2e-3 * w.max(1.0), "{mags:?}");
        }
        // the upright joint-1 mode is real and positive
        assert!(
            (e[0].re - 11.35f64.sqrt()).abs() < 5e-3 && e[0].im == 0.0,
            "{e:?}"
        );
    }
}
