"""Re-run of colf_mb/perception/README.md's closed-loop table with the code of 2026-12-22 (success toward
the leader's landmark, followers that search for a goal they condition on; CoLF's follower does not).
The shipped CoLF policy, free contact, seed 0, ground truth and the builtin grounder perceiving every
step, 8 trials per scenario, 1 torch thread. Run from the repository root:
python3 docs/results/perception_closed_loop_cpu_2026-12-22/run.py   (writes eval_colf_perception.jsonl here)"""
import json
import time
from pathlib import Path

import torch

from colf_mb.evaluation import evaluate
from colf_mb.jsonout import dumps
from colf_mb.scenarios import register_real_world
from rl.policy import LearnedPolicy

torch.set_num_threads(1)
register_real_world()
here = Path(__file__).parent
out = here / "eval_colf_perception.jsonl"
out.write_text("")
policy = LearnedPolicy("colf")
scenarios = ["one_goal", "two_goal", "multi_identical_chairs", "multi_colored_chairs", "different_height_boxes", "single_fridge", "clustered_cases"]
for scenario in scenarios:
    for mode in ("oracle", "builtin"):
        t0 = time.perf_counter()
        r = evaluate(policy, scenario, 8, contact="free", seed=0, perception=mode)
        r = {k: v for k, v in r.items() if k != "rollout"} | {"scenario": scenario, "controller": "colf", "perception_mode": mode,
                                                               "wall_s": time.perf_counter() - t0}
        with open(out, "a") as f:
            f.write(dumps(r) + "\n")
        print(scenario, mode, {k: r[k] for k in ("sr_065", "sr_075", "ogd_mean")}, f"{r['wall_s']:.0f} s", flush=True)
