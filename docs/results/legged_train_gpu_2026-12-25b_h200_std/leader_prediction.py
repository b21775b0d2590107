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
from rl.policy import LearnedPolicy, clip_to_bound, command_bounds, to_commands


class Recording(LearnedPolicy):
    """The checkpoint's mean-action policy, recording each step both actors' raw means, the follower's observation and,
    for a CoLF follower, its prediction of the leader (also used by prediction_ceiling.py)."""

    def __init__(self, checkpoint):
        super().__init__(checkpoint)
        self.raw, self.pred, self.follower_obs = {"leader": [], "follower": []}, [], []

    @torch.no_grad()
    def act(self, env, obs):
        """The commands of :meth:`LearnedPolicy.act`, from the one actor pass whose outputs are recorded."""
        commands = []
        for role, actor in (("leader", self.model.leader), ("follower", self.model.follower)):
            o = select(obs, self.sources[role])
            mean, aux = actor.heads(o)
            self.raw[role].append(mean)
            if role == "follower":
                self.follower_obs.append(o.clone())
            if aux is not None:
                self.pred.append(aux)
            commands.append(to_commands(mean, self.action_limit, self.command_scale))
        return torch.stack(commands, 1)


def r2(target, estimate):
    """Coefficient of determination per axis over the samples: [S, 3] -> [3]."""
    return 1.0 - ((target - estimate) ** 2).sum(0) / ((target - target.mean(0)) ** 2).sum(0)


def fmt(t):
    return [round(float(x), 3) for x in t]


def main():
    torch.set_num_threads(1)
    checkpoint, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    policy = Recording(checkpoint)
    r = evaluate(policy, scenario="one_goal", trials=trials, contact="free", seed=seed, robot="legged")
    bound = command_bounds(policy.action_limit, policy.command_scale)[0]
    out = {"checkpoint": checkpoint, "method": policy.cfg.method, "trials": trials, "seed": seed, "sr_075": round(r["sr_075"], 3),
           "action_bound": fmt(bound)}
    for role, means in policy.raw.items():
        raw = torch.cat(means)
        out[f"{role}_raw_past_bound"] = fmt((raw.abs() > bound).float().mean(0))
        out[f"{role}_raw_rms"] = fmt(raw.square().mean(0).sqrt())
    out["samples"] = int(raw.shape[0])
    if policy.pred:
        raw, pred = torch.cat(policy.raw["leader"]), torch.cat(policy.pred)
        cr, cp = clip_to_bound(raw, bound), clip_to_bound(pred, bound)
        out |= {"r2_raw": fmt(r2(raw, pred)), "rmse_raw": fmt((raw - pred).square().mean(0).sqrt()),
                "r2_clipped": fmt(r2(cr, cp)), "rmse_clipped": fmt((cr - cp).square().mean(0).sqrt()),
                "aux_std": fmt(policy.model.follower.aux_log_std.detach().exp())}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
