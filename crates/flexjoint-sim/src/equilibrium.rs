//! The spring-equilibrium initial state of a flexible-joint robot.

use flexjoint_core::{FlexState, Transmission};
use flexjoint_model::{gravity, Data, Robot};
use nalgebra::DVector;

use crate::SimError;

/// The state at link position `q` and velocity `q_dot` whose springs hold
/// the links against gravity: the usual initial state of a run.
///
/// At rest the link side of paper eq. (1) reduces to `G(q) = K (θ/N − q)`,
/// so each motor sits where its spring carries the gravity torque of its
/// joint, and moves with the link through the reducer:
///
/// ```text
/// θ_i = N_i (q_i + G_i(q) / K_i)     elastic joint (stiffness K_i)
/// θ_i = N_i q_i                      rigid joint
/// θ̇_i = N_i q̇_i
/// ```
///
/// with `G(q)` the gravity torque of `robot.model` (RNEA with q̇ = q̈ = 0)
/// and `N_i` the gear ratio. With `q_dot = 0` the state is an equilibrium of
/// the unforced dynamics when friction and motor damping are ignored; a
/// constant motor torque `τ_i = G_i(q) / N_i` keeps it.
///
/// # Errors
/// [`SimError::Config`] when `q` or `q_dot` does not have one entry per
/// joint, or `robot.joints` does not; [`SimError::Model`] when the gravity
/// torque cannot be evaluated.
///
/// # Example
/// ```no_run
/// use flexjoint_model::Robot;
/// use flexjoint_sim::equilibrium_state;
/// use nalgebra::DVector;
///
/// let robot = Robot::from_file("robots/rcmm/rcmm.toml")?;
/// let n = robot.model.dof();
/// let x0 = equilibrium_state(&robot, &DVector::zeros(n), &DVector::zeros(n))?;
/// assert_eq!(x0.dof(), n);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn equilibrium_state(
    robot: &Robot,
    q: &DVector<f64>,
    q_dot: &DVector<f64>,
) -> Result<FlexState, SimError> {
    let n = robot.model.dof();
    for (what, len) in [
        ("q", q.len()),
        ("q_dot", q_dot.len()),
        ("joint parameters", robot.joints.len()),
    ] {
        if len != n {
            return Err(SimError::Config(format!(
                "equilibrium state of {}: {what} has {len} entries, the robot has {n} joints",
                robot.name
            )));
        }
    }
    let mut x = FlexState::zeros(n);
    x.q.copy_from(q);
    x.qd.copy_from(q_dot);
    let mut data = Data::new(&robot.model);
    let g = gravity(&robot.model, &mut data, &x.q)?;
    for (i, j) in robot.joints.iter().enumerate() {
        x.theta[i] = match j.transmission {
            Transmission::Elastic { stiffness } => j.gear_ratio * (x.q[i] + g[i] / stiffness),
            Transmission::Rigid => j.gear_ratio * x.q[i],
        };
        x.thetad[i] = j.gear_ratio * x.qd[i];
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use flexjoint_core::{JointParams, Stribeck};
    use flexjoint_model::Model;
    use std::path::PathBuf;

    const M: f64 = 1.5;
    const L: f64 = 0.3;
    const G0: f64 = 9.81;

    /// One link of mass `M`, centre of mass `L` along x from a horizontal
    /// axis: with this axis direction `G(q) = M g L cos q`.
    fn pendulum(joint: JointParams) -> Robot {
        let urdf = format!(
            r#"<robot name="p"><link name="base"/>
              <link name="arm"><inertial><origin xyz="{L} 0 0"/><mass value="{M}"/>
                <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
              <joint name="j" type="continuous"><parent link="base"/><child link="arm"/>
                <axis xyz="0 -1 0"/></joint></robot>"#
        );
        Robot {
            name: "p".to_owned(),
            model: Model::from_urdf_str(&urdf, "p.urdf").unwrap(),
            joints: vec![joint],
            source: PathBuf::from("p.urdf"),
        }
    }

    #[test]
    fn single_elastic_link_matches_the_closed_form() {
        let (k, n) = (120.0, 50.0);
        let robot = pendulum(JointParams::elastic(k, n, 1e-4, 0.0, Stribeck::none()));
        for q in [0.0, 0.4, -1.1, 2.5] {
            let x = equilibrium_state(
                &robot,
                &DVector::from_element(1, q),
                &DVector::from_element(1, 0.7),
            )
            .unwrap();
            let g = M * G0 * L * q.cos();
            let theta = n * (q + g / k);
            assert!(
                (x.theta[0] - theta).abs() <= 1e-12 * theta.abs().max(1.0),
                "q = {q}"
            );
            // the spring carries gravity
            let spring = k * (x.theta[0] / n - x.q[0]);
            assert!((spring - g).abs() < 1e-10, "{spring} vs {g}");
            assert_eq!(x.q[0], q);
            assert_eq!(x.qd[0], 0.7);
            assert_eq!(x.thetad[0], n * 0.7);
        }
    }

    #[test]
    fn rigid_joint_follows_the_link() {
        let robot = pendulum(JointParams::rigid(8.0, 1e-4, 0.0, Stribeck::none()));
        let x = equilibrium_state(
            &robot,
            &DVector::from_element(1, 0.3),
            &DVector::from_element(1, -0.2),
        )
        .unwrap();
        assert_eq!(x.theta[0], 8.0 * 0.3);
        assert_eq!(x.thetad[0], 8.0 * -0.2);
    }

    #[test]
    fn wrong_lengths_are_errors() {
        let robot = pendulum(JointParams::direct_drive());
        let e = equilibrium_state(&robot, &DVector::zeros(2), &DVector::zeros(1)).unwrap_err();
        assert!(
            matches!(e, SimError::Config(ref m) if m.contains("q has 2 entries")),
            "{e}"
        );
        let e = equilibrium_state(&robot, &DVector::zeros(1), &DVector::zeros(3)).unwrap_err();
        assert!(e.to_string().contains("q_dot has 3 entries"), "{e}");
    }
}
