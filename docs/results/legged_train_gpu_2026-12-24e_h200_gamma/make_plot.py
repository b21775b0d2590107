"""Selection curves (SR<0.75 and falls on the selection set, every 100th checkpoint) of the CoLF runs with gamma 0.995
and 0.998 (this folder) and 0.99 (../legged_train_gpu_2026-12-24_h200), colour by seed -> selection_curves.png.
Run from this folder: python3 make_plot.py."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
sources = {"0.99": (here.parent / "legged_train_gpu_2026-12-24_h200" / "selection.json", ":"),
           "0.995": (here / "selection.json", "-"), "0.998": (here / "selection.json", "--")}
fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
for ax, (gamma, (path, style)) in zip(axes, sources.items()):
    for run, r in sorted(json.loads(path.read_text())["runs"].items()):
        if not run.startswith("colf_") or (gamma != "0.99" and f"_g{gamma[2:]}_" not in run):
            continue
        ev = sorted(r["evaluations"], key=lambda e: e["iteration"])
        seed = run.rsplit("_seed", 1)[1]
        x = [e["iteration"] * 6144 / 1e6 for e in ev]
        ax.plot(x, [e["sr_075"] for e in ev], style, marker="o", ms=3, color=f"C{seed}", label=f"SR, seed {seed}")
        ax.plot(x, [e["fallen"] for e in ev], style, color=f"C{seed}", alpha=0.35, lw=1, label=f"falls, seed {seed}")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title(f"CoLF on legs, gamma {gamma} (H200, 256 x 24)")
    ax.set_xlabel("env-steps [M]")
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
axes[0].set_ylabel("selection set (50 trials, seed 200)")
axes[0].legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
