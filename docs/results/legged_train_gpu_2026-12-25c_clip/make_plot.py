"""Selection curves on legs (SR<0.75 on the selection set: one goal, free contact, 50 trials, seed 200, every 50th
checkpoint) against env-steps on legs in all: the lambda 0.03 runs of ../legged_train_gpu_2026-12-25b_h200_std (std
0.5, no entropy bonus, thin) and this batch, trained on from their picks with L_CE fitted to the leader's clipped
action (clip) or its sampled action (samp, the control); each run's pick is ringed. The report sets' figure of each
pick (3 x 100 trials) is the black cross -> selection_curves.png. Run from this folder: python3 make_plot.py."""
import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from studies.batch_table import load_report, mean  # noqa: E402

here = Path(__file__).parent
prev = json.loads((here.parent / "legged_train_gpu_2026-12-25b_h200_std" / "r" / "selection" / "selection.json").read_text())["runs"]
runs = json.loads((here / "r" / "selection" / "selection.json").read_text())["runs"]
picks = json.loads((here / "picks.json").read_text())
SAMPLES = 4096 * 24
PREV_START = {0: 99.6e6, 1: 75.3e6, 2: 79.9e6}  # env-steps on legs of the batch before's starts
START = {0: 134.0e6, 1: 104.8e6, 2: 119.2e6}  # this batch's starts: that batch's std picks


fig, axes = plt.subplots(1, 2, figsize=(11, 3.9), sharey=True)
for ax, arm, title in zip(axes, ("clip", "samp"), ("L_CE on the leader's clipped (executed) action", "L_CE on the leader's sampled action (control)")):
    for seed in (0, 1, 2):
        p = sorted(prev[f"colf_std_seed{seed}"]["evaluations"], key=lambda e: e["iteration"])
        ax.plot([(PREV_START[seed] + e["iteration"] * SAMPLES) / 1e6 for e in p], [e["sr_075"] for e in p], color=f"C{seed}", lw=1, alpha=0.5)
        run = f"colf_{arm}_seed{seed}"
        ev = sorted(runs[run]["evaluations"], key=lambda e: e["iteration"])
        ax.plot([(START[seed] + e["iteration"] * SAMPLES) / 1e6 for e in ev], [e["sr_075"] for e in ev], "-o", ms=3,
                color=f"C{seed}", label=f"seed {seed}")
        it = picks[run]["iteration"]
        x = (START[seed] + it * SAMPLES) / 1e6
        ax.plot([x], [picks[run]["sr_075"]], "o", ms=9, mfc="none", color=f"C{seed}")
        ax.plot([x], [mean(load_report(here, f"pick_{run}_it{it}"))["sr_075"]], "kx", ms=7)
        ax.axvline(START[seed] / 1e6, color=f"C{seed}", lw=0.5, ls=":")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title(f"CoLF on legs, trained on from the 2026-12-25b picks (dotted):\n{title}", fontsize=9)
    ax.set_xlabel("env-steps on legs [M]")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower right")
axes[0].set_ylabel("SR<0.75, selection set (50 trials, seed 200)")
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
