"""CoLF fine-tuned on legs with the leader's r_rob weight raised (leader 3.0, follower 1.5; the paper's 2.5 / 3.0),
against the paper-weight fine-tunes of the same recipe (64 x 96, fixed lr 1e-4, from the shipped base colf).

Left: mean-action SR<0.75 of every 100th checkpoint on the selection set (one goal, free contact, 50 trials, seed 200):
this folder's two runs (observation statistics kept) and the 2026-12-23 paper-weight runs: seed 1 with the statistics kept
(transfer_cpu_2026-12-23_seed1/, the recipe of the shipped colf_legged), seeds 0 and 1 refit (transfer_cpu_2026-12-23_refit/,
seed 0 with its 2026-12-24 continuation legged_train_cpu_2026-12-24_long/). Right: the falls on the same checkpoints.

    python3 docs/results/legged_train_cpu_2026-12-24_lead/make_plot.py
"""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).resolve().parent
STEPS = 6144  # env-steps per iteration (64 environments x 96 steps)
ours = json.loads((here / "selection.json").read_text())["runs"]
refit = json.loads((here.parent / "transfer_cpu_2026-12-23_refit/selection.json").read_text())["runs"]
keep1 = json.loads((here.parent / "transfer_cpu_2026-12-23_seed1/selection.json").read_text())["runs"]["colf_legged_cpu_seed1"]
long_run = json.loads((here.parent / "legged_train_cpu_2026-12-24_long/selection.json").read_text())["runs"]["colf_refit"]
curves = [
    (ours["colf_lead_seed0"]["evaluations"], "leader 3.0 / follower 1.5, trot, keep, seed 0", "tab:blue", "-"),
    (ours["colf_learned_lead_seed0"]["evaluations"], "leader 3.0 / follower 1.5, learned locomotion, keep, seed 0", "tab:cyan", "-"),
    (keep1["evaluations"], "paper 2.5 / 3.0, trot, keep, seed 1", "tab:olive", "--"),
    (refit["colf_refit"]["evaluations"] + long_run["evaluations"][1:], "paper 2.5 / 3.0, trot, refit, seed 0", "tab:gray", "--"),
    (refit["colf_refit_seed1"]["evaluations"], "paper 2.5 / 3.0, trot, refit, seed 1", "tab:brown", "--"),
]
fig, (ax_sr, ax_f) = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
for evals, label, color, ls in curves:
    steps = [e["iteration"] * STEPS / 1e6 for e in evals]
    ax_sr.plot(steps, [e["sr_075"] for e in evals], color=color, ls=ls, marker="o", ms=3, label=label)
    ax_f.plot(steps, [e["fallen"] for e in evals], color=color, ls=ls, marker="x", ms=3, label=label)
ax_sr.axhline(0.76, color="gray", lw=0.8, ls=":", label="target 0.76")
ax_sr.set_ylim(-0.02, 0.8); ax_f.set_ylim(-0.02, 0.8)
ax_sr.set_ylabel("SR<0.75"); ax_f.set_ylabel("falls")
for ax in (ax_sr, ax_f):
    ax.set_xlabel("env-steps [M]"); ax.set_xlim(0, 10)
ax_sr.set_title("selection set (one goal, free, 50 trials, seed 200)")
ax_f.set_title("falls, same checkpoints")
ax_sr.legend(fontsize=7, loc="upper left")
fig.tight_layout()
fig.savefig(here / "lead_weights.png", dpi=110)
print("wrote", here / "lead_weights.png")
