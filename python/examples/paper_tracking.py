"""Paper Figs. 11-14 from Python: link position and velocity tracking of
joints 1 and 2 of the RCMM under the adaptive law (7)-(8) with the EHGO of
eq. (6) in the loop, from robots/rcmm/scenarios/adaptive.toml.

    python python/examples/paper_tracking.py [--out out/python] [--duration 20]

Cell by cell, as in a notebook: read the scenario, check it, run it, plot
from the numpy arrays of the result. Writes paper_tracking.png (and the
run folder of the CLI under <out>/run).
"""

# %% the scenario
import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")  # files only; matplotlib ships its own fonts
import matplotlib.pyplot as plt
import numpy as np

import flexjoint as fj

ROOT = pathlib.Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--out", default="out/python", help="output folder")
parser.add_argument("--duration", type=float, default=None, help="simulated time, s")
args = parser.parse_args()
out = pathlib.Path(args.out)
out.mkdir(parents=True, exist_ok=True)

overrides = {}
if args.duration is not None:
    overrides = {"duration": args.duration, "metrics.after_s": min(3.0, args.duration / 2)}
scenario = fj.Scenario.from_file(ROOT / "robots/rcmm/scenarios/adaptive.toml", overrides)
print(scenario)

# %% the pre-run analysis
for finding in scenario.check():
    if finding.severity != "info":
        print(finding)

# %% the run
result = scenario.run(out=out / "run")
print(result, "tracking RMS after", result.summary["metrics_after_s"], "s:",
      np.round(np.array(result.summary["tracking"]["rms"]) * 1e3, 3), "mrad")

# %% Figs. 11-14: position and velocity tracking of joints 1 and 2
t, tr = result.t, result.trace
fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex=True, constrained_layout=True)
for j, name in enumerate(result.joint_names[:2]):
    ax = axes[0, j]
    ax.plot(t, tr["q_d"][:, j], "k--", lw=1.0, label="desired $q_d$")
    ax.plot(t, tr["q"][:, j], lw=1.2, label="actual $q$")
    ax.plot(t, tr["q_hat"][:, j], ":", lw=1.2, label=r"EHGO $\hat q$")
    ax.set_ylabel(f"{name} position [rad]")
    ax.set_title(f"Joint {j + 1}: position tracking")
    ax.legend(loc="lower left", fontsize=8)
    ax = axes[1, j]
    ax.plot(t, tr["q_d_dot"][:, j], "k--", lw=1.0, label=r"desired $\dot q_d$")
    ax.plot(t, tr["q_dot"][:, j], lw=1.2, label=r"actual $\dot q$")
    ax.plot(t, tr["q_dot_hat"][:, j], ":", lw=1.2, label=r"EHGO $\hat{\dot q}$")
    ax.set_ylabel(f"{name} velocity [rad/s]")
    ax.set_xlabel("time [s]")
    ax.set_title(f"Joint {j + 1}: velocity tracking")
    ax.legend(loc="lower left", fontsize=8)
fig.suptitle(scenario.name)
png = out / "paper_tracking.png"
fig.savefig(png, dpi=120)
print("wrote", png)
