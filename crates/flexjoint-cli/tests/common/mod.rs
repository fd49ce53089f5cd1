//! Helpers shared by the CLI test files.

#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::Output;

use flexjoint_testkit::cli::{scratch_dir, Cli};

pub const BIN: &str = env!("CARGO_BIN_EXE_flexjoint");

/// Mass, centre-of-mass distance and inertia about the centre of mass of
/// the test pendulum.
pub const M: f64 = 2.0;
/// Centre-of-mass distance, m.
pub const L: f64 = 0.4;
/// Inertia about the centre of mass, kg·m².
pub const IC: f64 = 0.03;
/// Gravity, m/s².
pub const G: f64 = 9.81;

pub fn pendulum_urdf() -> String {
    format!(
        r#"<robot name="pendulum">
  <link name="base"/>
  <link name="arm">
    <inertial><origin xyz="0 0 -{L}"/><mass value="{M}"/>
      <inertia ixx="{IC}" ixy="0" ixz="0" iyy="{IC}" iyz="0" izz="{IC}"/></inertial>
  </link>
  <joint name="hinge" type="continuous">
    <parent link="base"/><child link="arm"/><axis xyz="0 1 0"/>
  </joint>
</robot>"#
    )
}

/// A fresh directory for one test.
pub fn dir(test: &str) -> PathBuf {
    scratch_dir(env!("CARGO_TARGET_TMPDIR"), &format!("cli-{test}"))
}

pub fn run(args: &[&str]) -> Output {
    Cli::new(BIN).run(args)
}

/// Asserts exit code 2 and one stderr line starting with `error: ` that
/// contains every one of `needles`.
pub fn assert_input_error(out: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "expected one line, got: {err:?}");
    assert!(lines[0].starts_with("error: "), "{err}");
    for n in needles {
        assert!(lines[0].contains(n), "{n:?} missing from {err:?}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(out.stdout.is_empty(), "nothing on stdout on error");
}

pub fn shipped_scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots/rcmm/scenarios")
        .join(name)
}

pub fn identification_scenario() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../robots/rcmm/scenarios/identification.toml");
    p.display().to_string()
}

/// Runs the binary with `args`, killing it and failing the test when it
/// has not finished after `limit`: a hang must fail, not block. Its output
/// is read while it runs, so that a long output cannot fill the pipe and
/// stall it.
pub fn run_within(args: &[&str], limit: std::time::Duration) -> Output {
    use std::io::Read;
    use std::process::Stdio;
    let start = std::time::Instant::now();
    let mut child = Cli::new(BIN)
        .command()
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let drain = |mut pipe: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut bytes = Vec::new();
            let _ = pipe.read_to_end(&mut bytes);
            bytes
        })
    };
    let stdout = drain(Box::new(child.stdout.take().unwrap()));
    let stderr = drain(Box::new(child.stderr.take().unwrap()));
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("flexjoint {args:?} did not finish within {limit:?}");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    Output {
        status,
        stdout: stdout.join().unwrap(),
        stderr: stderr.join().unwrap(),
    }
}

pub const FEW_SECONDS: std::time::Duration = std::time::Duration::from_secs(10);

/// `flexjoint check <closed_loop.toml> --set <each of sets>`.
pub fn check_with(sets: &[&str]) -> Output {
    let f = shipped_scenario("closed_loop.toml");
    let mut args = vec!["check", f.to_str().unwrap()];
    for s in sets {
        args.extend(["--set", s]);
    }
    run_within(&args, FEW_SECONDS)
}
