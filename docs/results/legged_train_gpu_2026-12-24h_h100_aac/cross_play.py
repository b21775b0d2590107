"""Cross-play on legs (issue 21 diagnostic): one checkpoint's leader actor with another checkpoint's follower actor,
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
from rl.methods import select
from rl.policy import LearnedPolicy, to_commands

torch.set_num_threads(1)


class CrossPair:
    """The leader actor of ``lead`` and the follower actor of ``follow`` (both LearnedPolicy), each through its own
    observation source and action map, as LearnedPolicy.act does for one checkpoint."""

    def __init__(self, lead: LearnedPolicy, follow: LearnedPolicy):
        self.lead, self.follow = lead, follow
        self.name = f"{lead.name}_leader+{follow.name}_follower"

    def reset(self, env, env_ids=None):
        pass

    @torch.no_grad()
    def act(self, env, obs):
        a = self.lead.model.leader(select(obs, self.lead.sources["leader"]))
        b = self.follow.model.follower(select(obs, self.follow.sources["follower"]))
        return torch.stack([to_commands(a, self.lead.action_limit, self.lead.command_scale),
                            to_commands(b, self.follow.action_limit, self.follow.command_scale)], 1)


leader_ckpt, follower_ckpt, trials, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
r = evaluate(CrossPair(LearnedPolicy(leader_ckpt), LearnedPolicy(follower_ckpt)), scenario="one_goal", trials=trials,
             contact="free", seed=seed, robot="legged")
print(json.dumps({"leader": leader_ckpt, "follower": follower_ckpt, "trials": trials, "seed": seed,
                  **{k: v for k, v in r.items() if isinstance(v, (int, float, str))}}))
