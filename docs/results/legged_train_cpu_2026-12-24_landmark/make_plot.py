"""Selection-set SR<0.75 and falls (one goal, free contact, 50 trials, seed 200; every 100th checkpoint) of this
folder's three runs against env-steps since the shipped base colf: the shipped colf_legged (9.85 M env-steps) trained on
with point goals (train) and with the landmark standing (train_landmark), and a third seed of the recipe from the base.
The dotted line is the shipped colf_legged on the same set (0.40, selection_set_colf_legged.json).

    python3 docs/results/legged_train_cpu_2026-12-24_landmark/make_plot.py
"""
import json
import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).resolve().parent
STEPS = 6144  # env-steps per iteration (64 x 96)
SHIPPED_M = 9.85  # colf_legged's env-steps [M]
curves = {}
for line in (here / "selection_first.log").read_text().splitlines() + (here / "selection_landmark.log").read_text().splitlines():
    m = re.match(r"(\S+) (\d+): SR<0.75 ([\d.]+), falls ([\d.]+)", line)
    if m:
        curves.setdefault(m[1], []).append((int(m[2]), float(m[3]), float(m[4])))
shipped = json.loads((here / "selection_set_colf_legged.json").read_text())
style = {"colf_cont_seed0": ("from colf_legged, train (point goal)", "tab:gray", SHIPPED_M),
         "colf_landmark_seed0": ("from colf_legged, train_landmark", "tab:green", SHIPPED_M),
         "colf_trot_seed2": ("from the base colf, train, seed 2", "tab:brown", 0.0)}
fig, (ax_sr, ax_f) = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
for name, pts in curves.items():
    label, color, x0 = style[name]
    x = [x0 + it * STEPS / 1e6 for it, _, _ in pts]
    ax_sr.plot(x, [p[1] for p in pts], color=color, marker="o", ms=3, label=label)
    ax_f.plot(x, [p[2] for p in pts], color=color, marker="x", ms=3, label=label)
ax_sr.axhline(shipped["sr_075"], color="k", lw=0.8, ls=":", label=f"shipped colf_legged ({shipped['sr_075']:.2f})")
ax_sr.axhline(0.76, color="gray", lw=0.8, ls="--", label="target 0.76")
for ax, name in ((ax_sr, "SR<0.75"), (ax_f, "falls")):
    ax.set_xlabel("env-steps on legs [M]"); ax.set_ylabel(name); ax.set_ylim(-0.02, 0.8)
ax_sr.set_title("selection set (one goal, free, 50 trials, seed 200)")
ax_f.set_title("falls, same checkpoints")
ax_sr.legend(fontsize=7, loc="upper left")
fig.tight_layout()
fig.savefig(here / "landmark.png", dpi=110)
print("wrote", here / "landmark.png")
