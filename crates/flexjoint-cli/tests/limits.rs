//! End-to-end tests of the `flexjoint` binary on hostile input: special
//! files, deep nesting, values outside their ranges, oversized runs and
//! unusable output paths. Each must exit with code 2 and one line naming
//! the file, key and value, promptly.

use std::path::{Path, PathBuf};

use flexjoint_testkit::cli::{write_file as write, Cli};

mod common;
use common::*;

#[cfg(unix)]
#[test]
fn special_files_exit_2_promptly_naming_the_path() {
    let out = run_within(&["check", "/dev/zero"], FEW_SECONDS);
    assert_input_error(&out, &["/dev/zero", "character device, not a regular file"]);
    let out = run_within(&["inspect", "/dev/zero", "--q=0"], FEW_SECONDS);
    assert_input_error(&out, &["/dev/zero", "character device, not a regular file"]);
    let d = dir("special-files");
    let out = run_within(&["check", d.to_str().unwrap()], FEW_SECONDS);
    assert_input_error(
        &out,
        &[d.to_str().unwrap(), "directory, not a regular file"],
    );
    let fifo = d.join("pipe.toml");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.is_ok_and(|s| s.success()), "mkfifo failed");
    for args in [
        vec!["check", fifo.to_str().unwrap()],
        vec!["inspect", fifo.to_str().unwrap(), "--q=0"],
        vec!["run", fifo.to_str().unwrap(), "--out", d.to_str().unwrap()],
    ] {
        let out = run_within(&args, FEW_SECONDS);
        assert_input_error(
            &out,
            &["pipe.toml", "named pipe (FIFO), not a regular file"],
        );
    }
}

#[test]
fn deeply_nested_urdf_named_by_a_robot_file_exits_2_naming_the_urdf() {
    let d = dir("deep-urdf");
    let levels = 20_000;
    let deep = pendulum_urdf().replace(
        "</robot>",
        &format!("{}{}</robot>", "<a>".repeat(levels), "</a>".repeat(levels)),
    );
    let urdf = write(&d, "deep.urdf", &deep);
    let robot = write(&d, "deep.toml", "urdf = \"deep.urdf\"\n");
    let message = "XML nested deeper than 64 levels (line 10)";
    let out = run_within(&["inspect", robot.to_str().unwrap(), "--q=0"], FEW_SECONDS);
    assert_input_error(&out, &[urdf.to_str().unwrap(), message]);
    let out = run_within(&["inspect", urdf.to_str().unwrap(), "--q=0"], FEW_SECONDS);
    assert_input_error(&out, &[urdf.to_str().unwrap(), message]);
    // a scenario whose robot file names the URDF
    let text = std::fs::read_to_string(shipped_scenario("closed_loop.toml"))
        .unwrap()
        .replace(
            "robot = \"../rcmm.toml\"",
            &format!("robot = {:?}", robot.to_str().unwrap()),
        );
    let scenario = write(&d, "scenario.toml", &text);
    let out = run_within(&["check", scenario.to_str().unwrap()], FEW_SECONDS);
    assert_input_error(&out, &[urdf.to_str().unwrap(), message]);
}

#[test]
fn bad_bounds_exit_2_naming_the_bound() {
    for (set, needle) in [
        ("bounds.max_abs_q=-1", "bounds.max_abs_q = -1"),
        ("bounds.max_abs_q_dot=0", "bounds.max_abs_q_dot = 0"),
        (
            "bounds.max_abs_theta_dot=nan",
            "bounds.max_abs_theta_dot = NaN",
        ),
        (
            "bounds.max_abs_deflection=-0.5",
            "bounds.max_abs_deflection = -0.5",
        ),
    ] {
        let out = check_with(&[set]);
        assert_input_error(&out, &["closed_loop.toml", needle, "positive"]);
    }
    // a negative bound is refused before the run, not a divergence at t = 0
    let d = dir("bad-bounds");
    let f = shipped_scenario("closed_loop.toml");
    let o = d.join("out");
    let out = run_within(
        &[
            "run",
            f.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--set",
            "bounds.max_abs_q=-1",
        ],
        FEW_SECONDS,
    );
    assert_input_error(&out, &["bounds.max_abs_q = -1"]);
    assert!(!o.join("trace.csv").exists());
}

#[test]
fn a_control_period_longer_than_the_duration_exits_2_naming_both_keys() {
    let out = check_with(&["control_rate_hz=0.5", "duration=1", "metrics.after_s=0"]);
    assert_input_error(
        &out,
        &[
            "closed_loop.toml",
            "control_rate_hz = 0.5",
            "duration = 1 s",
        ],
    );
}

#[test]
fn inconsistent_integrator_steps_exit_2_naming_the_key() {
    let out = check_with(&[
        r#"integrator={kind="dormand_prince", rtol=1e-6, atol=1e-9, min_step=1e-3, max_step=1e-4}"#,
    ]);
    assert_input_error(
        &out,
        &[
            "integrator.min_step = 0.001",
            "integrator.max_step = 0.0001",
        ],
    );
    let out =
        check_with(&[r#"integrator={kind="dormand_prince", rtol=1e-6, atol=1e-9, max_step=-1}"#]);
    assert_input_error(&out, &["integrator.max_step = -1"]);
    let out = check_with(&["integrator.step=0.01"]);
    assert_input_error(&out, &["integrator.step = 0.01", "control period 0.001 s"]);
    // a step equal to the control period is fine
    let out = check_with(&["integrator.step=1e-3"]);
    assert_ne!(out.status.code(), Some(2), "{out:?}");
}

#[test]
fn oversized_runs_exit_2_naming_the_estimate_unless_allowed() {
    let out = check_with(&["duration=1e12"]);
    assert_input_error(
        &out,
        &[
            "closed_loop.toml",
            "duration = 1000000000000",
            "control_rate_hz = 1000",
            "1.000e15 samples",
            "--allow-large",
        ],
    );
    let out = check_with(&["integrator.step=1e-9"]);
    assert_input_error(
        &out,
        &[
            "duration = 20",
            "integrator.step = 0.000000001",
            "2.000e10 integrator steps",
        ],
    );
    let f = shipped_scenario("closed_loop.toml");
    let d = dir("oversized");
    let o = d.join("out");
    let out = run_within(
        &[
            "run",
            f.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--set",
            "duration=1e12",
        ],
        FEW_SECONDS,
    );
    assert_input_error(&out, &["duration = 1000000000000", "1.000e15 samples"]);
    // within the sample limits, but trace.csv would outgrow --max-output-gb
    let out_arg = o.to_str().unwrap();
    let run = |extra: &[&str]| {
        let mut args = vec!["run", f.to_str().unwrap(), "--out", out_arg];
        args.extend_from_slice(extra);
        run_within(&args, FEW_SECONDS)
    };
    let out = run(&["--set", "duration=30000"]);
    assert_input_error(
        &out,
        &[
            "closed_loop.toml: duration = 30000",
            "trace.csv would take about",
            "3.000e7 samples",
            "more than --max-output-gb = 20",
        ],
    );
    let out = run(&["--max-output-gb", "1e-6"]);
    assert_input_error(&out, &["more than --max-output-gb = 0.000001"]);
    let out = run(&["--max-output-gb", "0"]);
    assert_input_error(
        &out,
        &["--max-output-gb=0: expected a positive number of GB"],
    );
    // allowed, the run starts (and is still running) instead of aborting
    let mut child = Cli::new(BIN)
        .command()
        .args([
            "run",
            f.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--set",
            "duration=1e12",
            "--allow-large",
        ])
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_secs(2));
    let status = child.try_wait().unwrap();
    let _ = child.kill();
    let out = child.wait_with_output().unwrap();
    assert!(
        status.is_none(),
        "exited early with {status:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn unusable_out_paths_exit_2_before_the_run_starts() {
    let d = dir("bad-out");
    let file = write(&d, "taken", "not a directory");
    let f = shipped_scenario("closed_loop.toml");
    let one_second = std::time::Duration::from_secs(1);
    for target in [file.clone(), PathBuf::from("/proc/x")] {
        let out = run_within(
            &[
                "run",
                f.to_str().unwrap(),
                "--out",
                target.to_str().unwrap(),
                "--set",
                "duration=1000",
            ],
            one_second,
        );
        assert_input_error(&out, &["--out", target.to_str().unwrap()]);
    }
    let out = run_within(
        &["run", f.to_str().unwrap(), "--out", file.to_str().unwrap()],
        one_second,
    );
    assert_input_error(&out, &["not a directory"]);
    let sc = identification_scenario();
    for target in [file, PathBuf::from("/proc/x")] {
        let out = run_within(
            &["identify", &sc, "--out", target.to_str().unwrap()],
            one_second,
        );
        assert_input_error(&out, &["--out", target.to_str().unwrap()]);
    }
}

#[test]
fn non_finite_dynamics_exit_2_naming_the_option_and_value() {
    let d = dir("inspect-overflow");
    let f = write(&d, "pendulum.urdf", &pendulum_urdf());
    let arm7 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/arm7/arm7.toml");
    let v = "1e300,1e300,1e300,1e300,1e300,1e300,1e300";
    let out = run(&[
        "inspect",
        arm7.to_str().unwrap(),
        "--q=0,0,0,0,0,0,0",
        &format!("--v={v}"),
        "--json",
    ]);
    assert_input_error(&out, &["--v", v, "not finite"]);
    // a finite product is still fine
    let out = run(&["inspect", f.to_str().unwrap(), "--q=0", "--a=1e308"]);
    assert_eq!(out.status.code(), Some(0));
    let rcmm = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots/rcmm/rcmm.toml");
    let a = "1e308,1e308,1e308";
    let out = run(&[
        "inspect",
        rcmm.to_str().unwrap(),
        "--q=0,0,0",
        &format!("--a={a}"),
    ]);
    assert_input_error(&out, &["--a", a, "inverse dynamics", "not finite"]);
}

#[test]
fn joint_data_outside_the_valid_range_exits_2_naming_key_and_value() {
    let d = dir("joint-ranges");
    write(&d, "pendulum.urdf", &pendulum_urdf());
    for (line, needle) in [
        ("gear_ratio = 1e308", "joints.hinge.gear_ratio = 1e308"),
        ("gear_ratio = 1e-4", "joints.hinge.gear_ratio = 1e-4"),
    ] {
        let text = format!(
            "urdf = \"pendulum.urdf\"\n[joints.hinge]\nstiffness = 100.0\n{line}\n\
             motor_inertia = 1e-4\n"
        );
        let robot = write(&d, "robot.toml", &text);
        let out = run(&["inspect", robot.to_str().unwrap(), "--q=0"]);
        assert_input_error(&out, &["robot.toml", needle, "valid range"]);
    }
    for (stiffness, inertia, needle) in [
        ("2e9", "1e-4", "joints.hinge.stiffness = 2e9"),
        ("100.0", "5e3", "joints.hinge.motor_inertia = 5e3"),
    ] {
        let text = format!(
            "urdf = \"pendulum.urdf\"\n[joints.hinge]\nstiffness = {stiffness}\n\
             gear_ratio = 100.0\nmotor_inertia = {inertia}\n"
        );
        let robot = write(&d, "robot.toml", &text);
        let out = run(&["inspect", robot.to_str().unwrap(), "--q=0"]);
        assert_input_error(&out, &[needle, "valid range"]);
    }
    // every shipped robot is in range
    for (r, dof) in [
        ("arm7/arm7.toml", 7),
        ("rcmm/rcmm.toml", 3),
        ("single-link/single-link.toml", 1),
    ] {
        let f = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../robots")
            .join(r);
        let q = format!("--q={}", vec!["0"; dof].join(","));
        let out = run(&["inspect", f.to_str().unwrap(), &q]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{r}: {err}");
    }
}

/// A serial chain of `n` elastic revolute joints (robot file, URDF and a
/// PD scenario of `duration` seconds) in `d`; returns the scenario path.
fn chain(d: &Path, n: usize, duration: f64) -> PathBuf {
    let mut urdf = String::from("<robot name=\"chain\"><link name=\"l0\"/>\n");
    let mut robot = String::from("urdf = \"chain.urdf\"\n");
    for i in 1..=n {
        let axis = if i % 2 == 1 { "0 1 0" } else { "1 0 0" };
        urdf += &format!(
            "<link name=\"l{i}\"><inertial><origin xyz=\"0 0 0.05\"/><mass value=\"0.1\"/>\
             <inertia ixx=\"1e-4\" iyy=\"1e-4\" izz=\"1e-5\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/>\
             </inertial></link>\n<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{p}\"/>\
             <child link=\"l{i}\"/><origin xyz=\"0 0 0.1\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-3\" upper=\"3\" effort=\"100\" velocity=\"10\"/></joint>\n",
            p = i - 1
        );
        robot += &format!(
            "[joints.j{i}]\nstiffness = 1000.0\ngear_ratio = 100.0\nmotor_inertia = 1e-5\n\
             motor_damping = 1e-4\n"
        );
    }
    write(d, "chain.urdf", &(urdf + "</robot>"));
    write(d, "chain.toml", &robot);
    write(
        d,
        "chain_pd.toml",
        &format!(
            "robot = \"chain.toml\"\nduration = {duration}\ncontrol_rate_hz = 1000.0\n\
             [trajectory]\nkind = \"constant\"\nposition = 0.0\n\
             [controller]\nkind = \"pd\"\nkp = 1.0\nkd = 0.1\n"
        ),
    )
}

#[test]
fn a_2000_joint_chain_runs_and_is_checked_and_a_larger_one_is_refused() {
    // the hang guard is generous for unoptimised test builds; the release
    // timings are in docs/benchmarks.md
    let limit = std::time::Duration::from_secs(120);
    let d = dir("chain-2000");
    let scenario = chain(&d, 2000, 0.003);
    let s = scenario.to_str().unwrap();
    let out = run_within(&["check", s], limit);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("2000 joints: the linear analyses of the loop"),
        "{stdout:.2000}"
    );
    assert!(
        stdout.contains("[tomei] 2000 joints: the scan"),
        "{stdout:.2000}"
    );
    let out_dir = d.join("out");
    let out = run_within(&["run", s, "--out", out_dir.to_str().unwrap()], limit);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let trace = std::fs::read_to_string(out_dir.join("trace.csv")).unwrap();
    assert_eq!(trace.lines().count(), 1 + 4, "header and 4 samples");
    // the figures show the first 12 joints: at most 12 rows of 330 px
    let png = std::fs::read(out_dir.join("position.png")).unwrap();
    let height = u32::from_be_bytes([png[20], png[21], png[22], png[23]]);
    assert!(height <= 12 * 330 + 60, "{height} px");

    let d = dir("chain-4097");
    let scenario = chain(&d, 4097, 0.003);
    let out = run_within(&["check", scenario.to_str().unwrap()], limit);
    assert_input_error(
        &out,
        &[
            "chain.urdf",
            "4097 moving joints, more than the limit of 4096",
        ],
    );
}

#[test]
fn an_oversized_identification_or_benchmark_exits_2_naming_the_key() {
    let scenario = identification_scenario();
    let d = dir("identify-too-long");
    let out = run_within(
        &[
            "identify",
            &scenario,
            "--out",
            d.to_str().unwrap(),
            "--set",
            "identification.periods=100000000",
        ],
        FEW_SECONDS,
    );
    assert_input_error(
        &out,
        &[
            "identification.toml",
            "identification.periods = 100000000",
            "more than the limit",
        ],
    );
    let closed = shipped_scenario("closed_loop.toml");
    let robot = closed.parent().unwrap().join("../rcmm.toml");
    let text = std::fs::read_to_string(&closed)
        .unwrap()
        .replace(
            "\"../rcmm.toml\"",
            &format!("{:?}", robot.display().to_string()),
        )
        .replace("duration = 20.0", "duration = 1e9");
    assert!(text.contains("duration = 1e9"), "closed_loop.toml changed");
    let long = write(&d, "long.toml", &text);
    let out = run_within(
        &["bench", "--scenario", long.to_str().unwrap()],
        FEW_SECONDS,
    );
    assert_input_error(&out, &["long.toml", "duration = 1000000000", "samples"]);
}

#[test]
fn an_initial_state_beyond_the_bounds_exits_2_naming_the_key() {
    for (set, needles) in [
        (
            "initial.q_dot=[1e6, 0.0, 0.0]",
            [
                "initial.q_dot",
                "1000000 at joint q1 is beyond bounds.max_abs_q_dot = 1000",
            ],
        ),
        (
            "initial.theta=[1e300, 0.0, 0.0]",
            ["initial.theta", "is beyond bounds.max_abs_deflection = 10"],
        ),
    ] {
        let out = check_with(&[set]);
        assert_input_error(&out, &["closed_loop.toml", needles[0], needles[1]]);
    }
}
