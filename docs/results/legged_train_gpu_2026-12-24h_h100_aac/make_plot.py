"""Selection curves (SR<0.75 and falls on the selection set: one goal, free contact, 50 trials, seed 200, every 50th
checkpoint) against env-steps: CoLF and MAPPO (AAC) on legs with 4,096 environments a run (this folder, seeds 0-2),
beside CoLF with 2,048 (../legged_train_gpu_2026-12-24g_h200_batch); 24 steps an iteration -> selection_curves.png.
Run from this folder: python3 make_plot.py."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
panels = [(2048, here.parent / "legged_train_gpu_2026-12-24g_h200_batch" / "selection.json", "colf_n2048_seed",
           "colf, 2,048 envs (H200, 800 s)"),
          (4096, here / "selection.json", "colf_n4096_seed", "colf, 4,096 envs (H100, 1,250 s)"),
          (4096, here / "selection.json", "mappo_aac_n4096_seed", "mappo_aac, 4,096 envs (H100, 1,250 s)")]
fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
for ax, (envs, path, prefix, title) in zip(axes, panels):
    for run, r in sorted(json.loads(path.read_text())["runs"].items()):
        if not run.startswith(prefix):
            continue
        ev = sorted(r["evaluations"], key=lambda e: e["iteration"])
        seed = run.rsplit("_seed", 1)[1]
        x = [e["iteration"] * envs * 24 / 1e6 for e in ev]
        ax.plot(x, [e["sr_075"] for e in ev], marker="o", ms=3, color=f"C{seed}", label=f"SR, seed {seed}")
        ax.plot(x, [e["fallen"] for e in ev], color=f"C{seed}", alpha=0.35, lw=1, label=f"falls, seed {seed}")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title(f"{title}\nfine-tuned on legs from base, 24 steps an iteration", fontsize=9)
    ax.set_xlabel("env-steps [M]")
    ax.set_xlim(0, 60)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
axes[0].set_ylabel("selection set (50 trials, seed 200)")
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
