//! Run folders of `flexjoint run`: a failed or interrupted run never
//! destroys the last completed one, the folder never mixes two runs, the
//! manifest tells a complete run from a partial one, and a run killed at
//! any moment (SIGKILL, SIGINT) leaves either the folder as it was or a
//! complete, manifest-checked new run.

use std::collections::BTreeMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use flexjoint_scenario::{recover, verify_manifest, Manifest, RunStatus};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use serde_json::Value;

mod common;
use common::*;

/// `flexjoint run closed_loop.toml --out out` with `duration` and extra `--set`s.
fn run_into(out: &Path, duration: f64, sets: &[&str]) -> std::process::Output {
    let f = shipped_scenario("closed_loop.toml");
    let d = format!("duration={duration}");
    let mut args = vec![
        "run",
        f.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--set",
        &d,
        "--set",
        "metrics.after_s=0",
    ];
    for s in sets {
        args.extend(["--set", s]);
    }
    run(&args)
}

/// Every visible file of `dir` and `dir/previous` with its SHA-256.
fn snapshot(dir: &Path) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    for (sub, prefix) in [(dir.to_path_buf(), ""), (dir.join("previous"), "previous/")] {
        let Ok(entries) = std::fs::read_dir(&sub) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') || !e.file_type().unwrap().is_file() {
                continue;
            }
            let (hash, _) = flexjoint_scenario::folder::hash_file(&e.path()).unwrap();
            m.insert(format!("{prefix}{name}"), hash);
        }
    }
    m
}

/// Asserts that the visible entries of `dir` are exactly the files of its
/// manifest, manifest.json and (optionally) previous/.
fn assert_only_manifest_files(dir: &Path, m: &Manifest) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || name == "manifest.json" || name == "previous" {
            continue;
        }
        assert!(
            m.files.iter().any(|f| f.name == name),
            "{}: {name} is not listed in the manifest",
            dir.display()
        );
    }
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn failed_runs_keep_the_last_completed_run() {
    let o = dir("folders-failed").join("out");
    assert!(run_into(&o, 0.3, &[]).status.success());
    let good = verify_manifest(&o).unwrap();
    assert_eq!(good.status, RunStatus::Completed);
    for attempt in 0..2 {
        let out = run_into(&o, 3.0, &["bounds.max_abs_q=0.5"]);
        assert_eq!(out.status.code(), Some(1), "attempt {attempt}");
        let top = verify_manifest(&o).unwrap();
        assert_eq!(top.status, RunStatus::Diverged);
        assert!(top.error.as_deref().unwrap().contains("diverged at t ="));
        assert_eq!(summary(&o)["status"], "diverged");
        assert_only_manifest_files(&o, &top);
        // the completed run is in previous/, unchanged, after one or two failures
        assert_eq!(verify_manifest(&o.join("previous")).unwrap(), good);
    }
    // a completed run replaces the failed one; the last completed moves on
    assert!(run_into(&o, 0.2, &[]).status.success());
    assert_eq!(verify_manifest(&o).unwrap().status, RunStatus::Completed);
    assert_eq!(verify_manifest(&o.join("previous")).unwrap(), good);
}

#[test]
fn a_rerun_with_fewer_figures_leaves_no_stale_figure() {
    let o = dir("folders-stale").join("out");
    assert!(run_into(&o, 0.2, &[]).status.success());
    assert!(o.join("estimate_position.png").is_file());
    assert!(run_into(&o, 0.2, &["observer.kind=none"]).status.success());
    let m = verify_manifest(&o).unwrap();
    assert!(!o.join("estimate_position.png").exists());
    assert_only_manifest_files(&o, &m);
    assert!(o.join("previous/estimate_position.png").is_file());
}

#[test]
fn the_manifest_detects_modified_and_truncated_files() {
    let o = dir("folders-tamper").join("out");
    assert!(run_into(&o, 0.2, &[]).status.success());
    let m = verify_manifest(&o).unwrap();
    assert!(m.files.iter().any(|f| f.name == "trace.csv"));
    assert_eq!(m.flexjoint_version, env!("CARGO_PKG_VERSION"));
    let csv = o.join("trace.csv");
    let text = std::fs::read_to_string(&csv).unwrap();
    std::fs::write(&csv, text.replacen('1', "2", 1)).unwrap();
    let e = verify_manifest(&o).unwrap_err().to_string();
    assert!(e.contains("trace.csv") && e.contains("SHA-256"), "{e}");
    std::fs::write(&csv, &text[..text.len() / 2]).unwrap();
    let e = verify_manifest(&o).unwrap_err().to_string();
    assert!(e.contains("trace.csv") && e.contains("truncated"), "{e}");
    std::fs::remove_file(o.join("torque.png")).unwrap();
    std::fs::write(&csv, &text).unwrap();
    let e = verify_manifest(&o).unwrap_err().to_string();
    assert!(e.contains("torque.png"), "{e}");
}

#[test]
fn stale_staging_folders_are_removed() {
    let o = dir("folders-stale-staging").join("out");
    // a pid that cannot run (above the kernel's limit)
    let stale = o.join(".staging-4000000000");
    std::fs::create_dir_all(&stale).unwrap();
    std::fs::write(stale.join("trace.csv"), "t [s]\n0.0").unwrap();
    assert!(run_into(&o, 0.1, &[]).status.success());
    assert!(!stale.exists());
    let hidden: Vec<String> = std::fs::read_dir(&o)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
}

/// Sends `signal` (`INT`) to `pid` with the `kill` command.
fn send(signal: &str, pid: u32) {
    let _ = Command::new("kill")
        .args([&format!("-{signal}"), &pid.to_string()])
        .status();
}

/// Starts a 20 s run (under a second of wall time) into `o`, waits `delay`, sends SIGKILL or SIGINT,
/// waits for the process; returns its exit code and stderr.
fn killed_run(o: &Path, delay: Duration, sigint: bool) -> (Option<i32>, String) {
    let f = shipped_scenario("closed_loop.toml");
    let mut child = Command::new(BIN)
        .args(["run", f.to_str().unwrap(), "--out", o.to_str().unwrap()])
        .args(["--set", "duration=20", "--set", "metrics.after_s=0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(delay);
    if sigint {
        send("INT", child.id());
    } else {
        let _ = child.kill();
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &to.join(e.file_name()));
        } else {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

#[test]
fn sigint_writes_an_interrupted_run() {
    let root = dir("folders-sigint");
    let o = root.join("out");
    assert!(run_into(&o, 0.2, &[]).status.success());
    let good = verify_manifest(&o).unwrap();
    // long enough that the signal lands in the loop
    let f = shipped_scenario("closed_loop.toml");
    let child = Command::new(BIN)
        .args(["run", f.to_str().unwrap(), "--out", o.to_str().unwrap()])
        .args(["--set", "duration=600", "--set", "metrics.after_s=0"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // wait for the loop to write the trace
    let start = std::time::Instant::now();
    while !std::fs::read_dir(&o).unwrap().flatten().any(|e| {
        let p = e.path().join("trace.csv");
        e.file_name().to_string_lossy().starts_with(".staging-")
            && std::fs::metadata(p).is_ok_and(|m| m.len() > 100_000)
    }) {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no trace written"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    send("INT", child.id());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(
        lines[0].starts_with("interrupted at t = ")
            && lines[0].contains("partial outputs written to"),
        "{err}"
    );
    let m = verify_manifest(&o).unwrap();
    assert_eq!(m.status, RunStatus::Interrupted);
    let s = summary(&o);
    assert_eq!(s["status"], "interrupted");
    let rows = std::fs::read_to_string(o.join("trace.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(s["samples"].as_u64(), Some(rows as u64));
    assert!(rows > 100 && rows < 600_001, "{rows}");
    assert_eq!(verify_manifest(&o.join("previous")).unwrap(), good);
}

/// The folder with one completed run that every kill case starts from.
static BASE: std::sync::OnceLock<std::path::PathBuf> = std::sync::OnceLock::new();

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 6,
        rng_seed: RngSeed::Fixed(20_261_217),
        ..ProptestConfig::default()
    })]

    /// Killed at a random moment, a run leaves the folder as it was, or a
    /// complete new run (completed or interrupted) with the old one in
    /// previous/; never a mix, never a partial file under a final name.
    #[test]
    fn a_killed_run_never_leaves_a_mixed_folder(delay_ms in 0_u64..1000, sigint in any::<bool>()) {
        let base_out = BASE.get_or_init(|| {
            let o = dir("folders-kill-base").join("out");
            assert!(run_into(&o, 0.2, &[]).status.success());
            o
        });
        let before = snapshot(base_out);
        let good = verify_manifest(base_out).unwrap();
        let case = dir(&format!("folders-kill-{delay_ms}-{sigint}"));
        let o = case.join("out");
        copy_dir(base_out, &o);
        let (code, err) = killed_run(&o, Duration::from_millis(delay_ms), sigint);
        // what the next run does first: finish a commit a kill interrupted
        recover(&o).unwrap();
        let m = verify_manifest(&o).unwrap();
        assert_only_manifest_files(&o, &m);
        let unchanged = snapshot(&o) == before;
        eprintln!("kill after {delay_ms} ms (SIGINT: {sigint}): exit {code:?}, {}", if unchanged { "unchanged".to_owned() } else { format!("{:?}", m.status) });
        if !unchanged {
            prop_assert!(
                m.status == RunStatus::Completed || m.status == RunStatus::Interrupted,
                "{:?}", m.status
            );
            prop_assert_eq!(verify_manifest(&o.join("previous")).unwrap(), good.clone());
            if m.status == RunStatus::Interrupted {
                prop_assert!(sigint);
                prop_assert_eq!(code, Some(1));
                prop_assert!(err.starts_with("interrupted at t = "), "{}", err);
            }
        }
        let _ = std::fs::remove_dir_all(&case);
    }
}
