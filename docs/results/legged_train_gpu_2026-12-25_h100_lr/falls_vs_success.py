"""Do the follower's falls cost the successes? (issue 21 diagnostic.) One checkpoint, one goal, free contact, ground truth,
TRIALS trials from seed SEED on the legged robots: per trial, whether each robot fell and whether the box ended within
0.75 m of the landmark (a fall ends the episode where the box is). Prints one JSON line: SR<0.75 among the trials where
the follower fell, where only the leader fell, where neither fell, and the share of the failures that had a follower fall.
Usage (from the repository root):

    python3 docs/results/legged_train_gpu_2026-12-25_h100_lr/falls_vs_success.py CHECKPOINT TRIALS SEED"""
import json
import sys

import torch

from colf_mb.evaluation import correct_goal_distance, evaluate
from rl.policy import LearnedPolicy

torch.set_num_threads(1)
checkpoint, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
r = evaluate(LearnedPolicy(checkpoint), scenario="one_goal", trials=trials, contact="free", seed=seed, robot="legged", record=True)
ro = r["rollout"]
success = correct_goal_distance(ro) < 0.75
leader, follower = ro.fallen_by_robot[:, 0], ro.fallen_by_robot[:, 1]
groups = {"follower_fell": follower, "only_leader_fell": leader & ~follower, "no_fall": ~leader & ~follower}
out = {"checkpoint": checkpoint, "trials": trials, "seed": seed, "sr_075": round(r["sr_075"], 3)}
for name, mask in groups.items():
    out[f"{name}/trials"] = int(mask.sum())
    out[f"{name}/sr_075"] = round(float(success[mask].float().mean()), 3) if mask.any() else None
failures = ~success
out["failures"] = int(failures.sum())
out["failures_with_follower_fall"] = round(float(follower[failures].float().mean()), 3) if failures.any() else None
print(json.dumps(out))
