"""The 2026-12-23 refit CoLF run (seed 0, 64 x 96, fixed lr 1e-4) resumed on 2026-12-24 past its 1,200 iterations.

Left: mean-action success and falls of every 100th checkpoint on the selection set (one goal, free contact, 50 trials,
seed 200): iterations 100-1,200 from the first segment's selection, 1,200 on from this one's (1,200 was scored again).
Right: the training reward per step and the exploration std of both actors per logged iteration.

    python3 docs/results/legged_train_cpu_2026-12-24_long/make_plot.py
"""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).resolve().parent
first = json.loads((here.parent / "transfer_cpu_2026-12-23_refit/selection.json").read_text())["runs"]["colf_refit"]["evaluations"]
later = json.loads((here / "selection.json").read_text())["runs"]["colf_refit"]["evaluations"]
rows = [json.loads(line) for line in (here / "runs/colf_refit/scalars.jsonl").read_text().splitlines() if line.strip()]
fig, (ax_sr, ax_tr) = plt.subplots(1, 2, figsize=(11, 4))
for evals, label, ls in ((first, "first segment (2026-12-23)", "-"), (later, "resumed (2026-12-24)", "--")):
    its = [e["iteration"] for e in evals]
    ax_sr.plot(its, [e["sr_075"] for e in evals], color="tab:blue", ls=ls, marker="o", ms=3, label=f"SR<0.75, {label}")
    ax_sr.plot(its, [e["fallen"] for e in evals], color="tab:red", ls=ls, marker="x", ms=3, label=f"falls, {label}")
ax_sr.axhline(0.76, color="gray", lw=0.8, ls=":", label="target 0.76")
ax_sr.set_xlabel("iteration (6,144 env-steps each)"); ax_sr.set_ylim(-0.02, 0.8)
ax_sr.set_title("selection set (50 trials, seed 200)"); ax_sr.legend(fontsize=7)
its = [r["train/iteration"] for r in rows]
ax_tr.plot(its, [r["step/reward_mean_over_robots"] for r in rows], color="tab:green", lw=0.8, label="reward per step")
ax_tr.set_xlabel("iteration"); ax_tr.set_ylabel("reward per step")
ax_std = ax_tr.twinx()
ax_std.plot(its, [r["policy/std_leader"] for r in rows], color="tab:purple", lw=0.8, label="std, leader")
ax_std.plot(its, [r["policy/std_follower"] for r in rows], color="tab:orange", lw=0.8, label="std, follower")
ax_std.set_ylabel("exploration std")
ax_tr.axvline(1200, color="gray", lw=0.8, ls=":")
ax_tr.set_title("training (the dotted line: the resume)")
lines = ax_tr.get_lines()[:1] + ax_std.get_lines()
ax_tr.legend(lines, [l.get_label() for l in lines], fontsize=7, loc="lower right")
fig.tight_layout()
fig.savefig(here / "long_run.png", dpi=110)
print("wrote", here / "long_run.png")
