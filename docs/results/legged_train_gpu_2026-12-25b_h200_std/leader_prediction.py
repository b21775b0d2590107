"""Where do the actors' mean actions lie against the action clip, and how well does CoLF's follower predict its leader?
(issue 21 diagnostic.) One checkpoint, one goal, free contact, ground truth, TRIALS trials from seed SEED on the legged
robots, mean actions as in evaluation. At every control step (of every trial, a finished one's steps included): each
actor's raw action mean (before the action map clips it to the action bound), and, for a CoLF follower, its auxiliary
prediction q(a_leader | o_follower)'s mean. Prints one JSON line, per command axis (vx, vy, wz): each actor's share of
raw means past the bound and their RMS; for CoLF the prediction's R^2 and RMS error against the leader's raw means and
against its clipped actions (the prediction clipped too), and the head's std. Usage (from the repository root):

    python3 docs/results/legged_train_gpu_2026-12-25b_h200_std/leader_prediction.py CHECKPOINT TRIALS SEED"""
import json
import sys

import torch

from colf_mb.evaluation import evaluate
from rl.methods import select
from rl.policy import LearnedPolicy, command_bounds

torch.set_num_threads(1)


class Recording(LearnedPolicy):
    """The checkpoint's mean-action policy, recording both actors' raw means and the follower's prediction each step."""

    def __init__(self, checkpoint):
        super().__init__(checkpoint)
        self.raw, self.pred = {"leader": [], "follower": []}, []

    @torch.no_grad()
    def act(self, env, obs):
        for role, actor in (("leader", self.model.leader), ("follower", self.model.follower)):
            mean, aux = actor.heads(select(obs, self.sources[role]))
            self.raw[role].append(mean)
            if aux is not None:
                self.pred.append(aux)
        return super().act(env, obs)


def r2(target, estimate):
    return 1.0 - ((target - estimate) ** 2).sum(0) / ((target - target.mean(0)) ** 2).sum(0)


def fmt(t):
    return [round(float(x), 3) for x in t]


checkpoint, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
policy = Recording(checkpoint)
r = evaluate(policy, scenario="one_goal", trials=trials, contact="free", seed=seed, robot="legged")
bound = command_bounds(policy.action_limit, policy.command_scale)[0]
clip = lambda a: torch.maximum(torch.minimum(a, bound), -bound)  # noqa: E731
out = {"checkpoint": checkpoint, "method": policy.cfg.method, "trials": trials, "seed": seed, "sr_075": round(r["sr_075"], 3),
       "action_bound": fmt(bound)}
for role, means in policy.raw.items():
    raw = torch.cat(means)
    out[f"{role}_raw_past_bound"] = fmt((raw.abs() > bound).float().mean(0))
    out[f"{role}_raw_rms"] = fmt(raw.square().mean(0).sqrt())
out["samples"] = int(raw.shape[0])
if policy.pred:
    raw, pred = torch.cat(policy.raw["leader"]), torch.cat(policy.pred)
    out |= {"r2_raw": fmt(r2(raw, pred)), "rmse_raw": fmt((raw - pred).square().mean(0).sqrt()),
            "r2_clipped": fmt(r2(clip(raw), clip(pred))), "rmse_clipped": fmt((clip(raw) - clip(pred)).square().mean(0).sqrt()),
            "aux_std": fmt(policy.model.follower.aux_log_std.detach().exp())}
print(json.dumps(out))
