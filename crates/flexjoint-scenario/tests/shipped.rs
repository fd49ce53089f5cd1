use std::path::Path;

use flexjoint_scenario::{build, run, Scenario};

fn run_file(rel: &str, overrides: &[String]) -> flexjoint_scenario::RunOutput {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots/rcmm/scenarios")
        .join(rel);
    let (s, dir) = Scenario::from_file(&p, overrides).unwrap();
    let mut b = build(s, &dir, rel).unwrap();
    run(&mut b, &mut |_| {}).unwrap()
}

#[test]
fn closed_loop_runs_and_tracks() {
    let out = run_file("closed_loop.toml", &[]);
    assert!(out.error.is_none(), "{:?}", out.error);
    eprintln!(
        "tracking rms {:?} max {:?}",
        out.metrics.tracking.rms, out.metrics.tracking.max_abs
    );
    eprintln!("torque max {:?}", out.metrics.torque.max_abs);
    eprintln!("defl rate rms {:?}", out.metrics.deflection_rate.rms);
    eprintln!("wall {} s", out.wall_time_s);
}

#[test]
fn open_loop_runs() {
    let out = run_file("open_loop.toml", &[]);
    assert!(out.error.is_none(), "{:?}", out.error);
    let q = out.trace.column("q", 0).unwrap();
    eprintln!(
        "q1 range {} {}",
        q.iter().cloned().fold(f64::INFINITY, f64::min),
        q.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
    );
    let q = out.trace.column("q", 1).unwrap();
    eprintln!(
        "q2 range {} {}",
        q.iter().cloned().fold(f64::INFINITY, f64::min),
        q.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
    );
    let q = out.trace.column("q", 2).unwrap();
    eprintln!(
        "d3 range {} {}",
        q.iter().cloned().fold(f64::INFINITY, f64::min),
        q.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
    );
}
