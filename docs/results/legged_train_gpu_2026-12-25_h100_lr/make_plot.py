"""Selection curves on legs over both GPU batches (SR<0.75 and falls on the selection set: one goal, free contact,
50 trials, seed 200, every 50th checkpoint) against env-steps on legs in all: the 2026-12-24h runs to 56 M
(../legged_train_gpu_2026-12-24h_h100_aac, lr 1e-4), then this batch trained on from their finals at lr 1e-4 or 3e-4
(4,096 environments x 24 steps an iteration) -> selection_curves.png. Run from this folder: python3 make_plot.py."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
prev_dir = here.parent / "legged_train_gpu_2026-12-24h_h100_aac"
prev = json.loads((prev_dir / "selection.json").read_text())["runs"]
runs = json.loads((here / "selection" / "selection.json").read_text())["runs"]
SAMPLES = 4096 * 24


def curve(evaluations, offset=0.0):
    ev = sorted(evaluations, key=lambda e: e["iteration"])
    return [offset + e["iteration"] * SAMPLES / 1e6 for e in ev], [e["sr_075"] for e in ev], [e["fallen"] for e in ev]


fig, axes = plt.subplots(1, 2, figsize=(11, 3.9), sharey=True)
for ax, method in zip(axes, ("colf", "mappo_aac")):
    for seed in (0, 1, 2):
        first = prev.get(f"{method}_n4096_seed{seed}")
        if first is None:
            continue
        x, sr, _ = curve(first["evaluations"])
        start = json.loads((prev_dir / f"train_{method}_n4096_seed{seed}.log").read_text().strip().splitlines()[-1])["env_steps"] / 1e6
        ax.plot(x, sr, color=f"C{seed}", lw=1, alpha=0.6)
        for lr, style in (("1e-4", "--"), ("3e-4", "-")):
            r = runs.get(f"{method}_lr{lr}_seed{seed}")
            if r is None:
                continue
            x, sr, falls = curve(r["evaluations"], start)
            ax.plot(x, sr, style, marker="o", ms=3, color=f"C{seed}", label=f"seed {seed}, lr {lr}")
            pick = r["report"]
            ax.plot([start + pick["iteration"] * SAMPLES / 1e6], [pick["sr_075"]], "*", ms=11, color=f"C{seed}",
                    markeredgecolor="k")
        ax.axvline(start, color="gray", lw=0.5, ls=":")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title(f"{method} on legs: to 56 M at lr 1e-4 (thin), then trained on (markers)\n"
                 "stars: the pick on the report sets (3 x 100 trials)", fontsize=9)
    ax.set_xlabel("env-steps on legs [M]")
    ax.set_xlim(0, 110)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
axes[0].set_ylabel("SR<0.75, selection set (50 trials, seed 200)")
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
