"""Selection curves (SR<0.75 on the selection set, every 100th checkpoint) of the envelope runs (this folder, solid)
and the clip runs (../legged_train_gpu_2026-12-24_h200, dashed), one panel per method -> selection_curves.png."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
sources = {"envelope": (here / "selection.json", "-"), "clip": (here.parent / "legged_train_gpu_2026-12-24_h200" / "selection.json", "--")}
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
for ax, method in zip(axes, ("colf", "mappo_aac")):
    for name, (path, style) in sources.items():
        for run, r in sorted(json.loads(path.read_text())["runs"].items()):
            if run.rsplit("_seed", 1)[0].replace("_env", "") != method:
                continue
            ev = sorted(r["evaluations"], key=lambda e: e["iteration"])
            seed = run.rsplit("_seed", 1)[1]
            ax.plot([e["iteration"] * 6144 / 1e6 for e in ev], [e["sr_075"] for e in ev], style, marker="o", ms=3,
                    color=f"C{seed}", label=f"{name}, seed {seed}")
    ax.axhline(0.76, color="gray", lw=0.8)
    ax.set_title({"colf": "CoLF", "mappo_aac": "MAPPO (AAC)"}[method] + " on legs (H200, 256 x 24)")
    ax.set_xlabel("env-steps [M]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
axes[0].set_ylabel("selection SR<0.75 (50 trials, seed 200)")
fig.tight_layout()
fig.savefig(here / "selection_curves.png", dpi=110)
