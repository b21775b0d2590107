"""Curves of the CPU fine-tune of CoLF on the legged robots (2026-12-22): training reward per step
and r_obj (every 4th logged iteration), and the one-goal, free-contact evaluation on legs (20 trials,
seed 0, mean action) of every 200th checkpoint. Run from this folder: python3 plot_finetune.py"""
import glob, json, os
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

here = os.path.dirname(os.path.abspath(__file__))
rows = [json.loads(l) for l in open(os.path.join(here, "scalars_every4th.jsonl"))]
evals = []
for f in glob.glob(os.path.join(here, "evals", "free_*.json")):
    it = int(os.path.basename(f)[5:-5])
    evals.append((it, json.load(open(f))))
evals.sort()
steps_per_it = rows[0]["env_steps"] / rows[0]["train/iteration"]
fig, ax = plt.subplots(1, 3, figsize=(13, 3.6))
x = [r["env_steps"] / 1e6 for r in rows]
ax[0].plot(x, [r["step/reward_mean_over_robots"] for r in rows], lw=0.6, label="reward per step")
ax[0].plot(x, [r["step/r_obj"] for r in rows], lw=0.6, label="r_obj per step")
ax[0].set_xlabel("env-steps [M]"); ax[0].legend(); ax[0].set_title("training (train scenario, free)")
ex = [it * steps_per_it / 1e6 for it, _ in evals]
ax[1].plot(ex, [e["sr_065"] for _, e in evals], "o-", label="SR<0.65")
ax[1].plot(ex, [e["sr_075"] for _, e in evals], "s-", label="SR<0.75")
ax[1].plot(ex, [e["fallen"] for _, e in evals], "x--", label="fallen")
ax[1].axhline(0.76, color="k", lw=0.5, ls=":", label="target SR<0.75 (issue 21)")
ax[1].set_ylim(-0.02, 1.0); ax[1].set_xlabel("env-steps [M]"); ax[1].legend(fontsize=7)
ax[1].set_title("one_goal, free, on legs, 20 trials")
ax[2].plot(ex, [e["ogd_mean"] for _, e in evals], "o-")
ax[2].set_xlabel("env-steps [M]"); ax[2].set_ylabel("OGD [m]"); ax[2].set_title("final box-goal distance")
fig.tight_layout()
fig.savefig(os.path.join(here, "finetune_curves.png"), dpi=110)
print("wrote finetune_curves.png")
