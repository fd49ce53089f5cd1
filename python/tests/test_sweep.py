"""Sweeps from Python: the local executor, resuming, bad input, the command
line, and the Ray executor on a real cluster (FLEXJOINT_RAY_ADDRESS)."""

import csv
import os
import pathlib
import subprocess
import sys

import pytest

import flexjoint as fj

SWEEP = """
scenario = "{scenario}"
samples = 3
seed = 11

[set]
duration = 0.6
"metrics.after_s" = 0.3

[grid]
"mismatch.inertia_percent" = [0.0, 20.0]

[random]
"mismatch.friction_percent" = {{ dist = "uniform", low = -20.0, high = 20.0 }}
"""


@pytest.fixture
def sweep_file(root, tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SWEEP.format(scenario=root / "robots" / "rcmm" / "scenarios" / "pd.toml"))
    return p


def rows(out):
    """results.csv without the wall-clock column, which differs run to run."""
    with open(pathlib.Path(out) / "results.csv", newline="") as f:
        r = list(csv.DictReader(f))
    for row in r:
        row.pop("wall_time_s")
    return r


def test_local_sweep_writes_every_output_and_resumes(sweep_file, tmp_path):
    out = tmp_path / "out"
    report = fj.sweep(sweep_file, out, jobs=2)
    assert report["total"] == 6 and report["ran"] == 6 and report["completed"] == 6
    assert report["summary"]["runs"] == 6
    first = rows(out)
    assert len(first) == 6
    assert {r["status"] for r in first} == {"completed"}
    assert (out / "sweep.json").is_file() and (out / "figures").is_dir()
    # resume: a removed record is the only run done again, with the same result
    records = sorted((out / "runs").glob("*.json"))
    records[2].unlink()
    again = fj.sweep(sweep_file, out, jobs=1)
    assert (again["ran"], again["skipped"]) == (1, 5)
    assert rows(out) == first
    # the submodule of `python -m flexjoint.sweep`, once imported, is callable too
    import flexjoint.sweep as module

    assert module(sweep_file, out)["ran"] == 0 == module.sweep(sweep_file, out)["ran"]


def test_the_cli_and_python_give_the_same_results(sweep_file, tmp_path, root):
    exe = root / "target" / "release" / "flexjoint"
    if not exe.is_file():
        pytest.skip("no release build of the flexjoint CLI")
    subprocess.run([exe, "sweep", sweep_file, "--out", tmp_path / "cli"], check=True, capture_output=True)
    fj.sweep(sweep_file, tmp_path / "py")
    assert rows(tmp_path / "cli") == rows(tmp_path / "py")


def test_bad_sweep_files_fail_before_any_run(sweep_file, tmp_path):
    bad = tmp_path / "bad.toml"
    text = sweep_file.read_text()
    bad.write_text(text.replace('dist = "uniform", low = -20.0, high = 20.0', 'dist = "uniform", low = 5.0, high = 1.0'))
    with pytest.raises(fj.InputError, match=r"bad.toml: random.\"mismatch.friction_percent\": low = 5 must be below high = 1"):
        fj.sweep(bad, tmp_path / "o1")
    bad.write_text(text.replace('"mismatch.inertia_percent"', '"mismatch.inertia_pct"'))
    with pytest.raises(fj.InputError, match="bad.toml"):
        fj.sweep(bad, tmp_path / "o2")
    assert not (tmp_path / "o2" / "runs").exists() or not list((tmp_path / "o2" / "runs").iterdir())
    with pytest.raises(fj.InputError, match="backend"):
        fj.sweep(sweep_file, tmp_path / "o3", backend="spark")


def test_command_line_exit_codes(sweep_file, tmp_path):
    ok = subprocess.run(
        [sys.executable, "-m", "flexjoint.sweep", str(sweep_file), "--out", str(tmp_path / "o"), "--jobs", "2"],
        capture_output=True, text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert "6 runs, 6 finished" in ok.stdout
    bad = subprocess.run(
        [sys.executable, "-m", "flexjoint.sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")],
        capture_output=True, text=True,
    )
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and "missing.toml" in bad.stderr


RAY = os.environ.get("FLEXJOINT_RAY_ADDRESS")


@pytest.mark.skipif(not RAY, reason="no Ray cluster (set FLEXJOINT_RAY_ADDRESS, see .ci/ray)")
def test_ray_results_equal_local_results(sweep_file, tmp_path):
    ray = pytest.importorskip("ray")
    local = fj.sweep(sweep_file, tmp_path / "local", jobs=2)
    try:
        remote = fj.sweep(sweep_file, tmp_path / "ray", backend="ray", address=RAY, batch_size=2)
    finally:
        ray.shutdown()
    assert remote["backend"] == "ray" and remote["ran"] == 6 and remote["completed"] == 6
    assert rows(tmp_path / "ray") == rows(tmp_path / "local")
    assert remote["summary"]["metrics"] == local["summary"]["metrics"]
    # resumable the same way: nothing left to run
    try:
        again = fj.sweep(sweep_file, tmp_path / "ray", backend="ray", address=RAY)
    finally:
        ray.shutdown()
    assert (again["ran"], again["skipped"]) == (0, 6)


@pytest.mark.skipif(not RAY, reason="no Ray cluster (set FLEXJOINT_RAY_ADDRESS, see .ci/ray)")
def test_ray_command_line(sweep_file, tmp_path):
    p = subprocess.run(
        [sys.executable, "-m", "flexjoint.sweep", str(sweep_file), "--out", str(tmp_path / "o"), "--ray", RAY],
        capture_output=True, text=True,
    )
    assert p.returncode == 0, p.stderr
    assert "(ray)" in p.stdout and "6 completed" in p.stdout


def test_a_failing_run_is_a_record_and_the_sweep_goes_on(sweep_file, tmp_path):
    text = sweep_file.read_text().replace("duration = 0.6", "duration = 2.0")
    f = tmp_path / "div.toml"
    f.write_text(text.replace('[grid]\n', '[grid]\n"bounds.max_abs_q" = [0.2, 2.0]\n'))
    report = fj.sweep(f, tmp_path / "o", jobs=2)
    assert report["total"] == 12 and report["diverged"] == 6 and report["completed"] == 6
    diverged = [r for r in rows(tmp_path / "o") if r["status"] == "diverged"]
    assert all(r["bounds.max_abs_q"] == "0.2" for r in diverged)
    assert all("diverged at t =" in r["message"] for r in diverged)
