//! The observer updates do not allocate: a counting global allocator
//! measures it, counting only the allocations of the thread that measures
//! (the test harness's own threads may allocate at any time).

use flexjoint_core::{FlexState, Measurement, Observer};
use flexjoint_model::Robot;
use flexjoint_observers::{
    Ekf, EkfNoise, FiniteDifference, HighGain, HighGainGains, LinkExtendedGains,
    LinkExtendedHighGain, Luenberger, LuenbergerPoles,
};
use flexjoint_testkit::allocations_during as allocations;
use nalgebra::DVector;

flexjoint_testkit::count_allocations!();

/// 200 updates along a moving measurement, after a first (warm-up) one.
fn updates(obs: &mut dyn Observer) -> usize {
    let mut y = Measurement::zeros(3);
    y.q[2] = 0.05;
    obs.reset(&y);
    let tau = DVector::from_vec(vec![0.01, -0.005, 0.001]);
    obs.update(&y, &tau, 1e-3);
    allocations(|| {
        for k in 0..200 {
            let s = f64::from(k) * 1e-3;
            y.q[0] = 0.2 * s;
            y.q[1] = -0.1 * s;
            y.theta[0] = 360.0 * 0.2 * s;
            y.theta[1] = -320.0 * 0.1 * s;
            y.theta[2] = 2000.0 * 0.05;
            obs.update(&y, &tau, 1e-3);
        }
    })
}

#[test]
fn observer_updates_do_not_allocate() {
    assert!(allocations(|| drop(std::hint::black_box(vec![1u8; 64]))) >= 1);
    let robot = Robot::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../robots/rcmm/rcmm.toml"
    ))
    .unwrap();
    let mut ehgo = HighGain::ehgo(&robot, &HighGainGains::paper()).unwrap();
    assert_eq!(updates(&mut ehgo), 0, "ehgo");
    let hgo_gains = HighGainGains {
        beta: vec![6.0, 11.0],
        ..HighGainGains::paper()
    };
    let mut hgo = HighGain::hgo(&robot, &hgo_gains).unwrap();
    assert_eq!(updates(&mut hgo), 0, "hgo");
    let mut link = LinkExtendedHighGain::new(&robot, &LinkExtendedGains::tuned()).unwrap();
    assert_eq!(updates(&mut link), 0, "ehgo_link");
    let mut x0 = FlexState::zeros(3);
    x0.q[2] = 0.05;
    x0.theta[2] = 100.0;
    let mut lu = Luenberger::new(&robot, &x0, &LuenbergerPoles::paper(), 1e-3).unwrap();
    assert_eq!(updates(&mut lu), 0, "luenberger");
    let mut ekf = Ekf::new(
        &robot,
        &EkfNoise::with_encoders(1e-5, 1e-3),
        true,
        &x0.q,
        1e-3,
    )
    .unwrap();
    assert_eq!(updates(&mut ekf), 0, "ekf");
    let mut fd = FiniteDifference::new(3);
    assert_eq!(updates(&mut fd), 0, "finite difference");
}
