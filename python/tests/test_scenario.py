"""Scenario: check, run, outputs, overrides, errors."""

import csv
import json

import numpy as np
import pytest

import flexjoint as fj

SHORT = {"duration": 2.0, "metrics.after_s": 1.0}


def test_run_returns_the_trace_the_summary_is_computed_from(closed_loop):
    s = fj.Scenario.from_file(closed_loop, overrides=SHORT)
    r = s.run()
    assert r.status == "completed" and r.error is None
    n = int(round(s.duration * s.control_rate_hz)) + 1
    assert len(r) == n and r.t.shape == (n,)
    assert r.joint_names == ["q1", "q2", "d3"]
    for name in ("q", "q_d", "tau", "deflection"):
        assert r.trace[name].shape == (n, 3)
    # the tracking metric of the summary, recomputed from the arrays
    window = r.t >= 1.0
    e = r.trace["q"][window] - r.trace["q_d"][window]
    rms = np.sqrt(np.mean(e**2, axis=0))
    assert np.allclose(rms, r.summary["tracking"]["rms"], rtol=1e-12)
    # the deflection is theta/N - q
    N = s.robot().transmission["gear_ratio"]
    assert np.allclose(r.trace["deflection"], r.trace["theta"] / N - r.trace["q"], atol=1e-15)
    assert np.array_equal(r.column("q", "q2"), r.trace["q"][:, 1])
    with pytest.raises(fj.InputError, match="not a joint"):
        r.column("q", "elbow")


def test_out_writes_the_run_folder_of_the_cli(closed_loop, tmp_path):
    r = fj.Scenario.from_file(closed_loop, overrides=SHORT).run(out=tmp_path / "run")
    names = {p.name for p in r.files}
    assert {"trace.csv", "summary.json", "manifest.json"} <= names
    assert r.files[-1].name == "manifest.json"
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["status"] == "completed"
    with open(tmp_path / "run" / "trace.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert header[1] == "q.q1 [rad]"
    # the CSV holds the same numbers (shortest round-trip text)
    assert np.array_equal(data[:, 1:4], r.trace["q"])
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["tracking"] == r.summary["tracking"]


def test_pandas_frame_has_the_csv_columns(closed_loop):
    pd = pytest.importorskip("pandas")
    r = fj.Scenario.from_file(closed_loop, overrides=SHORT).run()
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert df.shape == (len(r), 1 + 15 * 3)
    assert list(df.columns[:4]) == ["t", "q.q1", "q.q2", "q.d3"]
    assert np.array_equal(df["tau.q2"].to_numpy(), r.trace["tau"][:, 1])


def test_overrides_and_whole_tables(closed_loop):
    s = fj.Scenario.from_file(closed_loop, overrides=SHORT)
    assert s.overrides == ["duration=2.0", "metrics.after_s=1.0"]
    t = s.with_overrides({"observer": {"kind": "none"}, "controller.kp": np.array([2e-3, 1e-3, 4e-3])})
    assert t.observer_kind == "none" and s.observer_kind == "difference"
    r = t.run()
    assert "q_hat" not in r.trace and "q_hat" in s.run().trace


def test_check_returns_findings(closed_loop):
    findings = fj.Scenario.from_file(closed_loop).check()
    assert findings
    assert {f.severity for f in findings} <= {"info", "warning", "error"}
    assert any(f.topic == "eigenvalues" for f in findings)
    assert all("\n" not in f.message for f in findings)


def test_bad_input_raises_input_error_with_the_cli_line(closed_loop, tmp_path):
    with pytest.raises(fj.InputError, match="unknown field `kpp`"):
        fj.Scenario.from_file(closed_loop, overrides={"controller.kpp": 1.0})
    with pytest.raises(fj.InputError, match="duration"):
        fj.Scenario.from_file(closed_loop, overrides={"duration": -1.0})
    with pytest.raises(fj.InputError, match="cannot be written as a scenario value"):
        fj.Scenario.from_file(closed_loop, overrides={"duration": object()})
    with pytest.raises(fj.InputError, match="cannot read file"):
        fj.Scenario.from_file(tmp_path / "missing.toml")


def test_divergence_raises_with_time_joint_value_and_the_partial_run(closed_loop, tmp_path):
    s = fj.Scenario.from_file(closed_loop, overrides={**SHORT, "bounds.max_abs_q": 0.5})
    with pytest.raises(fj.DivergedError) as info:
        s.run(out=tmp_path / "run")
    e = info.value
    assert e.joint in ("q1", "q2") and e.quantity == "q"
    assert abs(e.value) > 0.5 and 0.0 < e.time < 2.0
    assert f"t = {e.time:.6f}" in str(e)
    r = e.result
    assert r.status == "diverged"
    # the last recorded sample is the one before the failing step
    assert 0.0 <= e.time - r.t[-1] <= s.control_period + 1e-12
    # nothing lost: the run folder holds the partial trace
    manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
    assert manifest["status"] == "diverged"
    rows = (tmp_path / "run" / "trace.csv").read_text().splitlines()
    assert len(rows) - 1 == len(r)


def test_identify_writes_and_returns_the_report(root, tmp_path):
    scenario = root / "robots" / "rcmm" / "scenarios" / "identification.toml"
    report = fj.identify(scenario, tmp_path / "id", overrides={"identification.periods": 2})
    assert (tmp_path / "id" / "identified-model.toml").is_file()
    assert isinstance(report, dict) and report


def test_to_rerun_needs_the_run_folder_and_the_feature(closed_loop, tmp_path):
    s = fj.Scenario.from_file(closed_loop, overrides=SHORT)
    with pytest.raises(fj.InputError, match="run with out=DIR"):
        s.run().to_rerun(tmp_path / "x.rrd")
    r = s.run(out=tmp_path / "run")
    assert r.run_dir == tmp_path / "run" and r.scenario == closed_loop
    try:
        samples = r.to_rerun(tmp_path / "x.rrd")
    except fj.FlexjointError as e:
        # the default wheel: one line saying how to get the feature
        assert "--features rerun" in str(e) and "\n" not in str(e)
        assert not (tmp_path / "x.rrd").exists()
    else:
        assert samples == len(r) and (tmp_path / "x.rrd").stat().st_size > 0
