//! Reproduces the reference paper's experiments on the RCMM and writes every
//! figure and the controller comparison to ./out:
//!
//! - out/observer/: the estimation experiment (paper Figs. 5–10):
//!   estimate_position.png (link position, actual vs estimated, joints 1
//!   and 2 = Figs. 5 and 8), estimate_velocity.png (Figs. 6 and 9) and
//!   estimate_disturbance.png (Figs. 7 and 10), with the EHGO of eq. (6);
//! - out/adaptive/: the tracking experiment (Figs. 11–14): position.png and
//!   velocity.png (link position and velocity tracking of joints 1 and 2)
//!   with the adaptive law (7)–(8) and the EHGO in the loop;
//! - out/adaptive_paper_gains/: the same with the paper's literal gains
//!   (they diverge at 1 kHz; the trace up to the failure is written);
//! - out/comparison.md: adaptive, PD, singular-perturbation and exact
//!   control at the paper stiffness, 10× softer and 10× stiffer.
//!
//! Run: `cargo run --release --example rcmm_paper`

use std::path::Path;

use flexjoint::scenario::{build, compare_controllers, markdown, run, write_outputs, Scenario};

fn run_to(file: &Path, out: &Path) -> Result<String, Box<dyn std::error::Error>> {
    let shown = file.display().to_string();
    let (s, d) = Scenario::from_file(file, &[])?;
    let mut b = build(s, &d, &shown)?;
    let o = run(&mut b, &mut |_| {})?;
    write_outputs(out, &b, &o, &shown)?;
    let m = &o.metrics;
    let mut line = format!("{}: ", b.scenario.name);
    match &o.error {
        Some(e) => line.push_str(&format!("stopped: {e}")),
        None => {
            line.push_str(&format!(
                "tracking RMS q1 {:.3e}, q2 {:.3e} rad",
                m.tracking.rms[0], m.tracking.rms[1]
            ));
            if let Some(obs) = &m.observer {
                line.push_str(&format!(
                    "; estimation RMS position {:.2e}, {:.2e} rad, velocity {:.2e}, {:.2e} rad/s",
                    obs.position_rms[0],
                    obs.position_rms[1],
                    obs.velocity_rms[0],
                    obs.velocity_rms[1]
                ));
            }
        }
    }
    Ok(line)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/rcmm/scenarios");
    let out = Path::new("out");
    for (file, sub) in [
        ("observer.toml", "observer"),
        ("adaptive.toml", "adaptive"),
        ("adaptive_paper_gains.toml", "adaptive_paper_gains"),
    ] {
        let line = run_to(&dir.join(file), &out.join(sub))?;
        println!("{line}\n  -> {}", out.join(sub).display());
    }
    let rows = compare_controllers(
        &dir,
        &["adaptive", "pd", "singular_perturbation", "exact"],
        &[("K", 1.0), ("K/10", 0.1), ("10 K", 10.0)],
        &[],
        &mut |what| eprintln!("ran {what}"),
    )?;
    let table = markdown(&rows);
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("comparison.md"), &table)?;
    print!("{table}");
    println!("wrote {}", out.join("comparison.md").display());
    Ok(())
}
