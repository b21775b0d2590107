"""Selection curves (SR<0.75 and falls on the selection set) against env-steps: CoLF on legs with 256 (the refit
batch, ../legged_train_gpu_2026-12-24_h200, every 100th checkpoint), 1,024 and 2,048 environments a run (this
folder, every 50th checkpoint), seeds 0-2, 24 steps an iteration -> selection_curves.png.
Run from this folder: python3 make_plot.py."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
panels = {256: (here.parent / "legged_train_gpu_2026-12-24_h200" / "selection.json", "colf_seed", "refit batch, 840 s"),
          1024: (here / "selection.json", "colf_n1024_seed", "this batch, 800 s"),
          2048: (here / "selection.json", "colf_n2048_seed", "this batch, 800 s")}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
for ax, (envs, (path, prefix, label)) in zip(axes, panels.items()):
    for run, r in sorted(json.loads(path.read_text())["runs"].items()):
        if not run.startswith(prefix):
            continue
        ev = sorted(r["evaluations"], key=lambda e: e["iteration"])
        seed = run.rsplit("_seed", 1)[1]
        x = [e["iteration"] * envs * 24 / 1e6 for e in ev]
        ax.plot(x, [e["sr_075"] for e in ev], marker="o", ms=3, color=f"C{seed}", label=f"SR, seed {seed}")
        ax.plot(x, [e["fallen"] for e in ev], color=f"C{seed}", alpha=0.35, lw=1, label=f"falls, seed {seed}")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title(f"colf, {envs} envs x 24 steps ({label})\nH200, fine-tuned on legs from base", fontsize=9)
    ax.set_xlabel("env-steps [M]")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
axes[0].set_ylabel("selection set (50 trials, seed 200)")
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
