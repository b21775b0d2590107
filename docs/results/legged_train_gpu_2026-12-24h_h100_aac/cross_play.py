"""Cross-play on legs (issue 21 diagnostic, rl.policy.ActorPair; ../legged_failures_2026-12-24/swap.py did the same on
the checkpoints shipped then): one checkpoint's leader actor with another checkpoint's follower actor,
each reading its own observation source (CoLF's follower: no goal; MAPPO (AAC)'s follower: its goal-seeing
symmetric observation), mean actions, one goal, free contact, ground truth. The two were never trained together,
so a cross pair also pays for the partner mismatch; the self pairs are the checkpoints as trained.
Usage (from the repository root):

    python3 docs/results/legged_train_gpu_2026-12-24h_h100_aac/cross_play.py LEADER_CKPT FOLLOWER_CKPT TRIALS SEED

Prints one JSON line (the evaluation's metrics plus the two checkpoints)."""
import json
import sys

import torch

from colf_mb.evaluation import evaluate
from rl.policy import ActorPair, LearnedPolicy

torch.set_num_threads(1)
leader_ckpt, follower_ckpt, trials, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
r = evaluate(ActorPair(LearnedPolicy(leader_ckpt), LearnedPolicy(follower_ckpt)), scenario="one_goal", trials=trials,
             contact="free", seed=seed, robot="legged")
print(json.dumps({"leader": leader_ckpt, "follower": follower_ckpt, "trials": trials, "seed": seed,
                  **{k: v for k, v in r.items() if isinstance(v, (int, float, str))}}))
