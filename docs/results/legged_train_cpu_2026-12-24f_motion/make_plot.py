"""Selection curves (SR<0.75 on the selection set: one goal, free contact, 50 trials, seed 200, every 100th checkpoint)
of the CPU colf_motion runs (this folder, solid) against plain CoLF with the same recipe: seed 1
(../transfer_cpu_2026-12-23_seed1, dashed) and the shipped colf_legged (seed 0: 0.40 on the same set at its final
1,603 iterations, star) -> motion_cpu.png. Run from this folder: python3 make_plot.py."""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).parent
STEPS = 64 * 96 / 1e6  # env-steps per iteration [M]
fig, ax = plt.subplots(figsize=(7, 3.8))
for run, r in sorted(json.loads((here / "selection.json").read_text())["runs"].items()):
    ev = sorted(r["evaluations"], key=lambda e: e["iteration"])
    seed = int(run.rsplit("_seed", 1)[1])
    ax.plot([e["iteration"] * STEPS for e in ev], [e["sr_075"] for e in ev], "-", marker="o", ms=3, color=f"C{seed}",
            label=f"colf_motion, seed {seed}")
base = json.loads((here.parent / "transfer_cpu_2026-12-23_seed1" / "selection.json").read_text())["runs"]
for run, r in base.items():
    ev = sorted(r["evaluations"], key=lambda e: e["iteration"])
    ax.plot([e["iteration"] * STEPS for e in ev], [e["sr_075"] for e in ev], "--", marker="o", ms=3, color="C1",
            label="colf, seed 1")
ax.plot([1603 * STEPS], [0.40], "*", ms=11, color="C0", label="colf, seed 0 (shipped colf_legged)")
ax.axhline(0.76, color="gray", lw=0.8)
ax.set_xlabel("env-steps on legs [M]")
ax.set_ylabel("selection SR<0.75 (50 trials, seed 200)")
ax.set_title("CoLF fine-tuned on legs, CPU recipe (64 x 96, fixed lr 1e-4, statistics kept)", fontsize=9)
ax.set_ylim(0, 1)
ax.grid(alpha=0.3)
ax.legend(fontsize=7)
fig.tight_layout()
fig.savefig(here / "motion_cpu.png", dpi=110)
