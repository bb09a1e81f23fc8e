"""06: robust tuning of the adaptive law of paper-fig3-physical under its +/-20 % spread of the
plant's coefficients, against a pointing requirement of 0.02 deg after 6 s; the tuned gains are
judged on a held-out sample and the two envelopes of the tracking error are plotted.

    python examples/06_tune_gains.py          # a small budget (about 20 s)
    python examples/06_tune_gains.py --full   # the budget of docs/tuning.md (a few minutes)
"""
import sys
import time
from typing import Any

import numpy as np

import hsuv

full = "--full" in sys.argv
n, maxiter, popsize = (64, 8, 6) if full else (16, 2, 3)
held_out = 1000 if full else 64
requirement = ["verdict.max_e1_settled_deg=0.02"]  # |e1| <= 0.02 deg from 6 s on, every run

t0 = time.perf_counter()
res = hsuv.tune("paper-fig3-physical",
                gains={"controller.c": (1.0, 20.0), "controller.k": (1.0, 40.0), "controller.gamma": (1.0, 100.0)},
                objective="success_rate", seed=0, overrides=requirement, log="tune.jsonl", resume=True,
                progress=False, n=n, maxiter=maxiter, popsize=popsize)
print(res.summary())
print(f"tuning: {time.perf_counter() - t0:.1f} s")

t0 = time.perf_counter()
check = res.validate(n=held_out, seed=1)  # a fresh sample: not the one the gains were tuned on
print(check.summary())
print(f"held-out check: {time.perf_counter() - t0:.1f} s")

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no envelope plot (pip install 'hsuv[plot]')")
    sys.exit(0)
from hsuv.montecarlo import success_rate
from hsuv.sweep_plots import plot_envelope

grid = np.arange(0.0, 10.0 + 1e-9, 0.05)
env = res.validate(n=200 if full else 32, seed=2, grid=grid, trajectory_columns=["e1"])
fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
panels: list[tuple[Any, Any, Any, str]] = [(axes[0], env.trajectories_before, env.table_before, "scenario's gains"),
                                          (axes[1], env.trajectories_after, env.table_after, "tuned gains")]
for ax, traj, table, label in panels:
    rate = 100.0 * success_rate(table)
    plot_envelope(traj.grid, traj.column("e1"), ax=ax, ylabel="e1 [deg]",
                  title=f"{label}: {rate:.0f} % of {len(table)} runs within 0.02 deg after 6 s")
    for bound in (-0.02, 0.02):  # the requirement, from 6 s on
        ax.plot([6.0, 10.0], [bound, bound], color="k", lw=1, ls=":")
    ax.set_ylim(-0.3, 0.3)
fig.savefig("tune_envelope.png", dpi=120)
print("wrote tune_envelope.png")
