use flexjoint_core::{FlexState, Plant};
use flexjoint_model::Robot;
use flexjoint_rapier::*;
use flexjoint_sim::{IntegratorConfig, NativePlant};
use nalgebra::DVector;

#[test]
fn quick() {
    let file = std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/rcmm/rcmm.toml"
    ));
    let robot = Robot::from_file(file).unwrap();
    let urdf = std::fs::read_to_string(urdf_path(file).unwrap()).unwrap();
    let cols = link_colliders(&robot.model, &urdf, "rcmm.urdf").unwrap();
    println!("{cols:?}");
    for dt in [1e-3, 5e-4, 2.5e-4, 1.25e-4] {
        let mut r = RapierPlant::new(
            &robot,
            cols.clone(),
            &EnvironmentConfig::default(),
            RapierConfig { dt },
        )
        .unwrap();
        let mut nat = NativePlant::new(&robot, IntegratorConfig::Rk4 { step: 1e-4 }).unwrap();
        let mut x = FlexState::zeros(3);
        x.q[0] = 0.3;
        x.q[1] = -0.2;
        x.q[2] = 0.05;
        x.theta[0] = 360.0 * 0.35;
        x.theta[1] = 320.0 * -0.2;
        x.theta[2] = 2000.0 * 0.05;
        r.reset(&x).unwrap();
        nat.reset(&x).unwrap();
        let tau = DVector::from_vec(vec![0.01, 0.0, 0.0]);
        let mut err = 0.0f64;
        for _ in 0..500 {
            r.step(&tau, 1e-3).unwrap();
            nat.step(&tau, 1e-3).unwrap();
            let (a, b) = (r.state(), nat.state());
            err = err.max((&a.q - &b.q).amax());
        }
        println!(
            "dt {dt:e}: max |dq| {err:e}  r {:?} n {:?}",
            r.state().q.as_slice(),
            nat.state().q.as_slice()
        );
    }
}
