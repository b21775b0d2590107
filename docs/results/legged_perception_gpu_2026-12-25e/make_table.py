"""Prints this folder's table (docs/results.md, issue 21's second target): the legged policies under perception with
--object-touch (evals/, one NVIDIA H200, 3 x 100 trials, trial seeds 0-2) beside the same cells with the camera alone
(../legged_perception_gpu_2026-12-25d/evals/, one NVIDIA H100, the same seeds and trial count, so the same starts).
Mean +- std over the trial seeds; the 95 % interval of the 300 trials' SR<0.75 in brackets (normal approximation); the
difference CoLF - MAPPO (AAC) with its 95 % interval (independent trials). Run from the repository root:
python docs/results/legged_perception_gpu_2026-12-25e/make_table.py"""

import math
import statistics as st
from pathlib import Path

from studies.batch_table import last_json, rate_cell as sr

HERE = Path(__file__).parent
CAMERA = HERE.parent / "legged_perception_gpu_2026-12-25d" / "evals"
POLICIES = [("colf_legged", "CoLF (`colf_legged`)"), ("mappo_aac_legged", "MAPPO (AAC) (`mappo_aac_legged`)")]
CELLS = [("two_goal", "two goals, both perceiving"), ("one_goal", "one goal, both perceiving")]


def runs(name: str, scenario: str, touch: bool) -> list[dict]:
    folder, suffix = (HERE / "evals", "_touch") if touch else (CAMERA, "")
    return [last_json(folder / f"{name}_{scenario}_leader-perceive_seed{s}_100{suffix}.json") for s in range(3)]


def mean(ds: list[dict], key: str) -> str:
    return f"{st.mean(d[key] for d in ds):.2f}"


print("| policy | cell | camera alone: SR<0.75 | either landmark | falls | `--object-touch`: SR<0.75 | either landmark | falls | touched (leader / follower) |")
print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
for scenario, label in CELLS:
    for name, policy in POLICIES:
        cam, touch = runs(name, scenario, False), runs(name, scenario, True)
        any_cols = [mean(cam, "sr_any_075"), mean(touch, "sr_any_075")] if scenario == "two_goal" else ["-", "-"]
        touched = " / ".join(f"{st.mean(d['perception']['object'][r]['touched'] for d in touch):.2f}" for r in ("leader", "follower"))
        print(f"| {policy} | {label} | {sr(cam)} | {any_cols[0]} | {mean(cam, 'fallen')} | {sr(touch)} | {any_cols[1]} | {mean(touch, 'fallen')} | {touched} |")
print()
for scenario, label in CELLS:
    for touch in (False, True):
        a, b = (st.mean(d["sr_075"] for d in runs(n, scenario, touch)) for n, _ in POLICIES)
        se = math.sqrt(a * (1 - a) / 300 + b * (1 - b) / 300)
        print(f"{label}, {'--object-touch' if touch else 'camera alone'}: CoLF - MAPPO (AAC) = {a - b:+.3f} "
              f"[{a - b - 1.96 * se:+.3f}, {a - b + 1.96 * se:+.3f}] ({(a - b) / se:+.1f} standard errors)")
