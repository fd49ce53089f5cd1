//! Building the components of a scenario.

use std::f64::consts::PI;
use std::path::Path;

use flexjoint_control::{ModelFeedforward, PdGravity, TorqueProfile};
use flexjoint_core::{
    Controller, FlexState, Observer, Plant, ReferenceSample, Trajectory, Transmission,
};
use flexjoint_model::{gravity, Data, Robot};
use flexjoint_observers::FiniteDifference;
use flexjoint_sim::{Actuators, Constant, LoopConfig, NativePlant, Quintic, Sensors, Sinusoid};
use nalgebra::DVector;

use crate::config::{
    ControllerConfig, Mismatch, ObserverConfig, PlantKind, Scenario, TrajectoryConfig,
};
use crate::per_joint::PerJoint;
use crate::ScenarioError;

/// Every component of a scenario, ready to run.
pub struct Built {
    /// The scenario as read (after overrides).
    pub scenario: Scenario,
    /// The true robot (the plant's).
    pub robot: Robot,
    /// The robot as the controller and observer believe it (with the
    /// scenario's mismatch applied).
    pub model_robot: Robot,
    /// The plant.
    pub plant: NativePlant,
    /// Encoders.
    pub sensors: Sensors,
    /// Observer (`None`: exact state feedback).
    pub observer: Option<Box<dyn Observer>>,
    /// Controller.
    pub controller: Box<dyn Controller>,
    /// Reference.
    pub trajectory: Box<dyn Trajectory>,
    /// Actuator limits.
    pub actuators: Actuators,
    /// Loop timing and bounds.
    pub loop_config: LoopConfig,
    /// Initial plant state.
    pub initial: FlexState,
    /// Joint names.
    pub joint_names: Vec<String>,
}

fn input(msg: impl Into<String>) -> ScenarioError {
    ScenarioError::Input(msg.into())
}

fn expand(v: &PerJoint, key: &str, n: usize, source: &str) -> Result<DVector<f64>, ScenarioError> {
    let vals = v
        .expand(key, n)
        .map_err(|m| input(format!("{source}: {m}")))?;
    if let Some(x) = vals.iter().find(|x| !x.is_finite()) {
        return Err(input(format!(
            "{source}: {key}: {x} is not a finite number"
        )));
    }
    Ok(DVector::from_vec(vals))
}

/// The controller's view of the robot: inertial parameters scaled by
/// `1 + inertia_percent/100`, gravity by `1 + gravity_percent/100` and
/// every friction coefficient by `1 + friction_percent/100`.
///
/// # Errors
/// [`ScenarioError::Input`] if the scaled model is not physically valid
/// (it always is for percentages above −100).
pub fn mismatched(robot: &Robot, m: &Mismatch) -> Result<Robot, ScenarioError> {
    let mut r = robot.clone();
    let pi = robot.model.inertial_parameters() * (1.0 + m.inertia_percent / 100.0);
    r.model = robot
        .model
        .with_inertial_parameters(&pi)
        .map_err(|e| input(e.to_string()))?;
    r.model
        .set_gravity(robot.model.gravity() * (1.0 + m.gravity_percent / 100.0));
    let fs = 1.0 + m.friction_percent / 100.0;
    for j in &mut r.joints {
        j.friction.coulomb *= fs;
        j.friction.stiction *= fs;
        j.friction.viscous *= fs;
    }
    Ok(r)
}

/// Builds every component of `scenario`; `dir` is the scenario file's
/// directory and `source` its name for messages.
///
/// # Errors
/// [`ScenarioError::Input`] for a missing or invalid robot file, values of
/// the wrong length, or invalid gains.
pub fn build(scenario: Scenario, dir: &Path, source: &str) -> Result<Built, ScenarioError> {
    let robot_path = dir.join(&scenario.robot);
    let robot = Robot::from_file(&robot_path).map_err(|e| input(e.to_string()))?;
    let n = robot.model.dof();
    let joint_names: Vec<String> = robot.model.joint_names().map(str::to_owned).collect();
    let model_robot = mismatched(&robot, &scenario.mismatch)?;

    let plant = match scenario.plant {
        PlantKind::Native => NativePlant::new(&robot, scenario.integrator)
            .map_err(|e| input(format!("{source}: {e}")))?,
    };
    let sensors = Sensors::new(&robot.model, scenario.sensors, scenario.seed)
        .map_err(|e| input(format!("{source}: {e}")))?;

    let trajectory: Box<dyn Trajectory> = match &scenario.trajectory {
        TrajectoryConfig::Sinusoid {
            amplitude,
            frequency_hz,
            phase,
            offset,
        } => Box::new(Sinusoid {
            amplitude: expand(amplitude, "trajectory.amplitude", n, source)?,
            omega: expand(frequency_hz, "trajectory.frequency_hz", n, source)? * (2.0 * PI),
            phase: expand(phase, "trajectory.phase", n, source)?,
            offset: expand(offset, "trajectory.offset", n, source)?,
        }),
        TrajectoryConfig::Quintic {
            start,
            goal,
            t0,
            move_duration,
        } => Box::new(Quintic {
            start: expand(start, "trajectory.start", n, source)?,
            goal: expand(goal, "trajectory.goal", n, source)?,
            t0: *t0,
            duration: *move_duration,
        }),
        TrajectoryConfig::Constant { position } => Box::new(Constant {
            position: expand(position, "trajectory.position", n, source)?,
        }),
    };

    let controller: Box<dyn Controller> = match &scenario.controller {
        ControllerConfig::Pd { kp, kd, mode } => Box::new(
            PdGravity::new(
                model_robot.model.clone(),
                model_robot.joints.clone(),
                expand(kp, "controller.kp", n, source)?,
                expand(kd, "controller.kd", n, source)?,
                *mode,
            )
            .map_err(|e| input(format!("{source}: {e}")))?,
        ),
        ControllerConfig::OpenLoop {
            amplitude,
            frequency_hz,
            phase,
            offset,
            gravity_feedforward,
        } => Box::new(TorqueProfile {
            amplitude: expand(amplitude, "controller.amplitude", n, source)?,
            omega: expand(frequency_hz, "controller.frequency_hz", n, source)? * (2.0 * PI),
            phase: expand(phase, "controller.phase", n, source)?,
            offset: expand(offset, "controller.offset", n, source)?,
            feedforward: gravity_feedforward.then(|| {
                ModelFeedforward::new(
                    model_robot.model.clone(),
                    model_robot.joints.clone(),
                    true,
                    false,
                )
            }),
        }),
    };

    let observer: Option<Box<dyn Observer>> = match scenario.observer {
        ObserverConfig::None => None,
        ObserverConfig::Difference => Some(Box::new(FiniteDifference::new(n))),
    };

    let mut actuators = Actuators::unlimited(n);
    if let Some(v) = &scenario.actuators.max_torque {
        actuators.max_torque = expand(v, "actuators.max_torque", n, source)?;
    }
    if let Some(v) = &scenario.actuators.max_motor_velocity {
        actuators.max_motor_velocity = expand(v, "actuators.max_motor_velocity", n, source)?;
    }
    for (k, v) in [
        ("actuators.max_torque", &actuators.max_torque),
        (
            "actuators.max_motor_velocity",
            &actuators.max_motor_velocity,
        ),
    ] {
        if let Some(x) = v.iter().find(|x| x.is_nan() || **x <= 0.0) {
            return Err(input(format!("{source}: {k}: {x} must be positive")));
        }
    }

    let initial = initial_state(&scenario, &robot, trajectory.as_ref(), source)?;
    let loop_config = LoopConfig {
        control_period: scenario.control_period(),
        duration: scenario.duration,
        bounds: scenario.bounds,
    };
    Ok(Built {
        scenario,
        robot,
        model_robot,
        plant,
        sensors,
        observer,
        controller,
        trajectory,
        actuators,
        loop_config,
        initial,
        joint_names,
    })
}

/// The initial state: `q` from the file or the reference at t = 0, `θ` from
/// the file or the static spring equilibrium `θ = N (q + K⁻¹ G(q))` of the
/// true robot.
fn initial_state(
    s: &Scenario,
    robot: &Robot,
    trajectory: &dyn Trajectory,
    source: &str,
) -> Result<FlexState, ScenarioError> {
    let n = robot.model.dof();
    let mut x = FlexState::zeros(n);
    match &s.initial.q {
        Some(v) => x.q = expand(v, "initial.q", n, source)?,
        None => {
            let mut r = ReferenceSample::zeros(n);
            trajectory.sample(0.0, &mut r);
            x.q.copy_from(&r.q);
        }
    }
    if let Some(v) = &s.initial.q_dot {
        x.qd = expand(v, "initial.q_dot", n, source)?;
    }
    match &s.initial.theta {
        Some(v) => x.theta = expand(v, "initial.theta", n, source)?,
        None => {
            let mut data = Data::new(&robot.model);
            let g = gravity(&robot.model, &mut data, &x.q).map_err(|e| input(e.to_string()))?;
            for (i, j) in robot.joints.iter().enumerate() {
                x.theta[i] = match j.transmission {
                    Transmission::Elastic { stiffness } => {
                        j.gear_ratio * (x.q[i] + g[i] / stiffness)
                    }
                    Transmission::Rigid => j.gear_ratio * x.q[i],
                };
            }
        }
    }
    match &s.initial.theta_dot {
        Some(v) => x.thetad = expand(v, "initial.theta_dot", n, source)?,
        None => {
            for (i, j) in robot.joints.iter().enumerate() {
                x.thetad[i] = j.gear_ratio * x.qd[i];
            }
        }
    }
    Ok(x)
}

/// Resets the plant to the initial state and resets the controller.
///
/// # Errors
/// [`ScenarioError::Input`] if the plant rejects the state.
pub fn reset(built: &mut Built) -> Result<(), ScenarioError> {
    built
        .plant
        .reset(&built.initial)
        .map_err(|e| input(format!("initial state: {e}")))?;
    built.controller.reset();
    Ok(())
}
