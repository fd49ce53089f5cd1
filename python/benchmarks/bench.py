"""Speed of the Python package against the CLI (docs/benchmarks.md, "The
Python package and sweeps").

    target/python-venv/bin/python python/benchmarks/bench.py [--ray ADDRESS] [--repeat 5]

Needs the release CLI (cargo build --release -p flexjoint-cli). Prints a
Markdown table:

1. Scenario.run(out=...) against `flexjoint run --out` on the shipped
   closed-loop scenario (20 s at 1 kHz), best and median of --repeat;
2. the per-step overhead of a controller written in Python (the loop with a
   Python law against the same loop with the Rust law);
3. sweep throughput on one and on two cores (`flexjoint sweep --jobs 1|2`);
4. with --ray: the overhead of one Ray task (an empty batch, round trip),
   sequential and 100 in parallel.
"""

import argparse
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import flexjoint as fj

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "flexjoint"
CLOSED = ROOT / "robots" / "rcmm" / "scenarios" / "closed_loop.toml"
SWEEP = pathlib.Path(__file__).resolve().with_name("throughput.toml")


def timed(f, repeat):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def row(what, value):
    print(f"| {what} | {value} |")


def scenario_vs_cli(tmp, repeat):
    out = tmp / "run"

    def cli():
        subprocess.run([CLI, "run", CLOSED, "--out", out], check=True, capture_output=True)

    def py():
        fj.Scenario.from_file(CLOSED).run(out=out)

    # alternate, so that both see the same machine
    c, p = [], []
    for _ in range(repeat):
        c.append(timed(cli, 1)[0])
        p.append(timed(py, 1)[0])
    row("`flexjoint run closed_loop.toml --out` (process), best / median", f"{min(c)*1e3:.1f} / {statistics.median(c)*1e3:.1f} ms")
    row("`Scenario.from_file(closed_loop.toml).run(out=…)`, best / median", f"{min(p)*1e3:.1f} / {statistics.median(p)*1e3:.1f} ms")
    row("Python / CLI (medians)", f"{statistics.median(p) / statistics.median(c):.3f}")


class ZeroLaw:
    def compute(self, t, estimate, reference):
        return np.zeros(3)


class GravityPd:
    def __init__(self, model, kp, kd):
        self.model, self.kp, self.kd = model, np.asarray(kp), np.asarray(kd)
        t = model.transmission
        self.N, self.K = t["gear_ratio"], t["stiffness"]

    def compute(self, t, estimate, reference):
        g = self.model.gravity(reference.q)
        theta_d = self.N * (reference.q + g / self.K)
        return self.kp * (theta_d - estimate.theta) + self.kd * (0.0 - estimate.theta_dot) + g / self.N


def python_controller(repeat):
    s = fj.Scenario.from_file(CLOSED, {"controller.mode": "set_point"})
    steps = int(round(s.duration * s.control_rate_hz))
    law = GravityPd(s.model_robot(), [2.5e-3, 1.95e-3, 5.0e-3], [2.3e-4, 5.9e-5, 7.5e-5])
    rust = timed(lambda: s.run(), repeat)[0]
    zero = timed(lambda: s.run(controller=ZeroLaw()), repeat)[0]
    pd = timed(lambda: s.run(controller=law), repeat)[0]
    row(f"closed loop, Rust PD law, {steps} steps (best)", f"{rust*1e3:.1f} ms ({rust/steps*1e6:.2f} µs/step)")
    row("the same loop, Python law returning zeros (best)", f"{zero*1e3:.1f} ms: **{(zero-rust)/steps*1e6:.2f} µs/step** over the Rust law")
    row("the same loop, the PD law in Python/numpy (best)", f"{pd*1e3:.1f} ms: {(pd-rust)/steps*1e6:.2f} µs/step over the Rust law")


def sweep_throughput(tmp, repeat):
    runs = len(fj._flexjoint.Sweep.from_file(SWEEP))
    res = {}
    for jobs in (1, 2):
        def go():
            out = tmp / f"sweep{jobs}"
            shutil.rmtree(out, ignore_errors=True)
            subprocess.run([CLI, "sweep", SWEEP, "--out", out, "--jobs", str(jobs)], check=True, capture_output=True)
        res[jobs] = timed(go, repeat)
    for jobs in (1, 2):
        best = res[jobs][0]
        row(f"`flexjoint sweep throughput.toml --jobs {jobs}` ({runs} runs, best)", f"{best:.2f} s, {runs/best:.2f} runs/s")
    row("throughput 2 cores / 1 core", f"**{res[1][0]/res[2][0]:.2f}×**")


def ray_overhead(address, tmp):
    import ray

    from flexjoint import _sweep

    ray.init(address=address, log_to_driver=False)
    try:
        task = ray.remote(num_cpus=1)(_sweep._run_batch)
        path, out = str(SWEEP), str(tmp / "ray")
        cpus = int(ray.cluster_resources().get("CPU", 1))
        # warm every worker process (the first task of a worker imports the package)
        ray.get([task.remote(path, [], out) for _ in range(4 * cpus)])
        n = 50
        t0 = time.perf_counter()
        for _ in range(n):
            ray.get(task.remote(path, [], out))
        seq = (time.perf_counter() - t0) / n
        m = 100
        t0 = time.perf_counter()
        ray.get([task.remote(path, [], out) for _ in range(m)])
        par = (time.perf_counter() - t0) / m
        # one real run per task, against the same run in this process
        one = [0]
        t0 = time.perf_counter()
        fj._flexjoint.Sweep.from_file(path).run_batch(one, out)
        local = time.perf_counter() - t0
        t0 = time.perf_counter()
        ray.get(task.remote(path, one, out))
        remote = time.perf_counter() - t0
    finally:
        ray.shutdown()
    row(f"Ray task with an empty batch, round trip, sequential ({n})", f"{seq*1e3:.2f} ms per task")
    row(f"Ray, {m} such tasks in parallel on {cpus} CPUs", f"{par*1e3:.2f} ms per task")
    row("one 20 s run: in this process / as one Ray task", f"{local*1e3:.1f} / {remote*1e3:.1f} ms")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--ray", default=None, help="address of a Ray cluster")
    p.add_argument("--repeat", type=int, default=5)
    a = p.parse_args()
    if not CLI.is_file():
        sys.exit(f"{CLI}: build it first (cargo build --release -p flexjoint-cli)")
    with tempfile.TemporaryDirectory() as d:
        tmp = pathlib.Path(d)
        print(f"`{' '.join(sys.argv)}`, load average before {os.getloadavg()[0]:.2f}\n")
        print("| what | measured |\n|---|---|")
        scenario_vs_cli(tmp, a.repeat)
        python_controller(a.repeat)
        sweep_throughput(tmp, max(1, a.repeat // 2))
        if a.ray:
            ray_overhead(a.ray, tmp)
        print(f"\nload average after {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
