"""Selection curves on legs (SR<0.75 on the selection set: one goal, free contact, 50 trials, seed 200, every 50th
checkpoint) against env-steps on legs in all: the 2026-12-25 lr 3e-4 CoLF runs (../legged_train_gpu_2026-12-25_h100_lr,
entropy bonus 0.005, thin) and this batch, trained on from their picks with the std set to 0.5 and no entropy bonus,
lambda 0.03 (std) or 0.3 (ce03) -> selection_curves.png. Run from this folder: python3 make_plot.py."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
prev = json.loads((here.parent / "legged_train_gpu_2026-12-25_h100_lr" / "selection" / "selection.json").read_text())["runs"]
runs = json.loads((here / "r" / "selection" / "selection.json").read_text())["runs"]
SAMPLES = 4096 * 24
PREV_START = 55.3e6  # env-steps on legs of the 2026-12-24h finals the earlier runs started from (seed 1: 55.6 M)
START = {0: 99.6e6, 1: 75.3e6, 2: 79.9e6}

fig, axes = plt.subplots(1, 2, figsize=(11, 3.9), sharey=True)
for ax, arm, title in zip(axes, ("std", "ce03"), ("std 0.5, no entropy bonus, lambda 0.03", "std 0.5, no entropy bonus, lambda 0.3")):
    for seed in (0, 1, 2):
        p = prev[f"colf_lr3e-4_seed{seed}"]["evaluations"]
        s0 = 55.6e6 if seed == 1 else PREV_START
        ax.plot([(s0 + e["iteration"] * SAMPLES) / 1e6 for e in p], [e["sr_075"] for e in p], color=f"C{seed}", lw=1, alpha=0.5)
        ev = sorted(runs[f"colf_{arm}_seed{seed}"]["evaluations"], key=lambda e: e["iteration"])
        ax.plot([(START[seed] + e["iteration"] * SAMPLES) / 1e6 for e in ev], [e["sr_075"] for e in ev], "-o", ms=3,
                color=f"C{seed}", label=f"seed {seed}")
        ax.axvline(START[seed] / 1e6, color=f"C{seed}", lw=0.5, ls=":")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title(f"CoLF on legs, trained on from the 2026-12-25 picks (dotted):\n{title}", fontsize=9)
    ax.set_xlabel("env-steps on legs [M]")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
axes[0].set_ylabel("SR<0.75, selection set (50 trials, seed 200)")
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
