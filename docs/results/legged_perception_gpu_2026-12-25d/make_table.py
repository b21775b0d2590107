"""Prints this folder's table (docs/results.md, issue 21's second target): each legged policy's SR on two goals
(both robots perceiving, the leader given the true object and goal) and on one goal (both perceiving) from
evals/ (one NVIDIA H100, 3 x 100 trials, trial seeds 0-2), beside the same policies on two goals with ground
truth from truth/ (this project's CPU, 3 x 100 trials, the same seeds). Mean +- std over the trial seeds; the
95 % interval of the 300 trials' SR<0.75 in brackets (normal approximation). Run from the repository root:
python docs/results/legged_perception_gpu_2026-12-25d/make_table.py"""

import statistics as st
from pathlib import Path

from studies.batch_table import last_json, rate_cell as sr

HERE = Path(__file__).parent
POLICIES = [("colf_legged", "CoLF (`colf_legged`)"), ("colf_clip_seed0_model_000300", "CoLF clip seed 0 (it 300)"),
            ("colf_clip_seed1_model_000150", "CoLF clip seed 1 (it 150)"), ("colf_clip_seed2_model_000100", "CoLF clip seed 2 (it 100)"),
            ("mappo_aac_legged", "MAPPO (AAC) (`mappo_aac_legged`)"), ("colf_no_ce_legged", "CoLF w/o CE (`colf_no_ce_legged`)")]
CELLS = [("truth", "two_goal_truth"), ("perceive", "two_goal_leader-perceive"), ("oracle", "two_goal_leader-oracle"),
         ("one_goal", "one_goal_leader-perceive")]


def cell(name: str, kind: str, pattern: str) -> list[dict] | None:
    folder = HERE / ("truth" if kind == "truth" else "evals")
    files = [folder / f"{name}_{pattern}_seed{s}_100.json" for s in range(3)]
    return [last_json(f) for f in files] if all(f.exists() for f in files) else None


def columns(kind: str, ds: list[dict] | None) -> list[str]:
    """A cell's columns: SR, then either landmark (two goals, perceived) and falls (perceived); "not run" in each
    where its files are missing."""
    fields = [sr]
    if kind in ("perceive", "oracle"):
        fields.append(lambda ds: f"{st.mean(d['sr_any_075'] for d in ds):.2f}")
    if kind != "truth":
        fields.append(lambda ds: f"{st.mean(d['fallen'] for d in ds):.2f}")
    return [f(ds) if ds is not None else "not run" for f in fields]


print("| policy | two goals, ground truth | two goals, both perceiving | either landmark | falls | "
      "two goals, leader oracle | either landmark | falls | one goal, both perceiving | falls |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for name, label in POLICIES:
    row = [label] + [c for kind, pattern in CELLS for c in columns(kind, cell(name, kind, pattern))]
    print("| " + " | ".join(row) + " |")
