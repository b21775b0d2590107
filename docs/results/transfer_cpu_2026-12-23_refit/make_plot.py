"""Keep against refit of the observation statistics, CPU fine-tunes of CoLF on legs (64 x 96, fixed lr 1e-4).

Left: the follower's leader-prediction loss L_CE per logged iteration. Right: SR<0.75 of every 100th
checkpoint on the selection set (one goal, free contact, 50 trials, seed 200); the seed-0 keep run was
evaluated on 20 trials of seed 0 every 200th checkpoint instead.

    python3 docs/results/transfer_cpu_2026-12-23_refit/make_plot.py
"""
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = Path(__file__).resolve().parent
results = here.parent
curves = {
    "keep, seed 0 (colf_legged's run)": results / "transfer_cpu_2026-12-22_finetune_fixed_lr/scalars_every4th.jsonl",
    "keep, seed 1": results / "transfer_cpu_2026-12-23_seed1/scalars_every4th.jsonl",
    "refit, seed 0": here / "runs/colf_refit/scalars.jsonl",
    "refit, seed 1": here / "runs/colf_refit_seed1/scalars.jsonl",
}
styles = {"keep, seed 0 (colf_legged's run)": ("tab:gray", "--"), "keep, seed 1": ("tab:gray", "-"),
          "refit, seed 0": ("tab:blue", "--"), "refit, seed 1": ("tab:blue", "-")}
fig, (ax_ce, ax_sr) = plt.subplots(1, 2, figsize=(11, 4))
for name, path in curves.items():
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    color, ls = styles[name]
    ax_ce.plot([r["train/iteration"] for r in rows], [r["loss/cross_entropy"] for r in rows], color=color, ls=ls, lw=1, label=name)
ax_ce.set_yscale("log"); ax_ce.set_xlabel("iteration (6,144 env-steps each)"); ax_ce.set_ylabel("L_CE [nats]")
ax_ce.set_title("follower's leader-prediction loss"); ax_ce.legend(fontsize=8)
selections = {"keep, seed 1": (results / "transfer_cpu_2026-12-23_seed1/selection.json", "colf_legged_cpu_seed1"),
              "refit, seed 0": (here / "selection.json", "colf_refit"), "refit, seed 1": (here / "selection.json", "colf_refit_seed1")}
for name, (path, run) in selections.items():
    evals = json.loads(path.read_text())["runs"][run]["evaluations"]
    color, ls = styles[name]
    ax_sr.plot([e["iteration"] for e in evals], [e["sr_075"] for e in evals], color=color, ls=ls, marker="o", ms=3, label=name)
seed0 = sorted((int(p.stem.split("_")[1]), json.loads(p.read_text())["sr_075"])
               for p in (results / "transfer_cpu_2026-12-22_finetune_fixed_lr/evals").glob("free_*.json"))
color, ls = styles["keep, seed 0 (colf_legged's run)"]
ax_sr.plot(*zip(*seed0), color=color, ls=ls, marker="s", ms=3, label="keep, seed 0 (20 trials, seed 0)")
ax_sr.set_xlabel("iteration"); ax_sr.set_ylabel("SR<0.75, one goal, free"); ax_sr.set_ylim(-0.02, 0.6)
ax_sr.set_title("mean-action success on the selection set"); ax_sr.legend(fontsize=8)
fig.tight_layout()
fig.savefig(here / "keep_vs_refit.png", dpi=110)
print("wrote", here / "keep_vs_refit.png")
