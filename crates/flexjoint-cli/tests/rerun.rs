//! `flexjoint run --rerun`, `--rerun-spawn` and `flexjoint view`: with the
//! `rerun` feature they write recordings (read back in
//! crates/flexjoint-rerun/tests/recording.rs); without it, and for a
//! missing viewer or an unwritable file, one line and exit code 2.

mod common;
use common::*;
#[cfg(feature = "rerun")]
use flexjoint_testkit::cli::Cli;

fn tissue() -> String {
    shipped_scenario("tissue_contact.toml")
        .to_str()
        .unwrap()
        .to_owned()
}

#[cfg(not(feature = "rerun"))]
#[test]
fn without_the_feature_the_options_exit_2_naming_the_feature() {
    let d = dir("rerun-nofeature");
    let o = d.join("out");
    let rrd = d.join("x.rrd");
    let out = run(&[
        "run",
        &tissue(),
        "--out",
        o.to_str().unwrap(),
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    assert_input_error(&out, &["without Rerun support", "--features rerun"]);
    assert!(!o.join("trace.csv").exists(), "refused before the run");
    let out = run(&["view", o.to_str().unwrap(), "--out", rrd.to_str().unwrap()]);
    assert_input_error(&out, &["without Rerun support", "--features rerun"]);
    let out = run(&[
        "run",
        &tissue(),
        "--out",
        o.to_str().unwrap(),
        "--rerun-spawn",
    ]);
    assert_input_error(&out, &["without Rerun support"]);
}

#[cfg(feature = "rerun")]
#[test]
fn run_and_view_write_recordings() {
    let d = dir("rerun-write");
    let o = d.join("out");
    let rrd = d.join("run.rrd");
    let out = run(&[
        "run",
        &tissue(),
        "--out",
        o.to_str().unwrap(),
        "--set",
        "duration=0.5",
        "--set",
        "metrics.after_s=0.2",
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("Rerun recording: 501 samples"), "{stdout}");
    let size = std::fs::metadata(&rrd).unwrap().len();
    assert!(size > 10_000, "{size} bytes");

    // the same folder again, with the scenario given (summary.json names it
    // relative to the directory the run was started in: here it is absolute)
    let again = d.join("view.rrd");
    let out = run(&[
        "view",
        o.to_str().unwrap(),
        "--set",
        "duration=0.5",
        "--set",
        "metrics.after_s=0.2",
        "--out",
        again.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("501 samples"), "{stdout}");
}

#[cfg(feature = "rerun")]
#[test]
fn unwritable_file_missing_viewer_and_bad_folder_exit_2() {
    let d = dir("rerun-bad");
    let o = d.join("out");
    let out = run(&[
        "run",
        &tissue(),
        "--out",
        o.to_str().unwrap(),
        "--rerun",
        "/nonexistent-dir/x.rrd",
    ]);
    assert_input_error(
        &out,
        &["cannot write the recording", "/nonexistent-dir/x.rrd"],
    );
    assert!(!o.join("trace.csv").exists(), "refused before the run");

    let out = Cli::new(BIN)
        .command()
        .args([
            "run",
            &tissue(),
            "--out",
            o.to_str().unwrap(),
            "--rerun-spawn",
        ])
        .env("PATH", d.as_os_str())
        .output()
        .unwrap();
    assert_input_error(
        &out,
        &[
            "Rerun viewer is not installed",
            "pip install rerun-sdk==0.36.3",
        ],
    );

    let rrd = d.join("x.rrd");
    let out = run(&[
        "view",
        d.join("nothing").to_str().unwrap(),
        "--out",
        rrd.to_str().unwrap(),
    ]);
    assert_input_error(&out, &["summary.json"]);
}
