"""Can CoLF's follower observation predict what its leader executes? (issue 21 diagnostic.) One checkpoint, one goal,
free contact, ground truth, TRIALS trials from seed SEED on the legged robots, mean actions as in evaluation. Every
control step's follower observation and the leader's mean action are recorded; the trials are split 70 / 30. On the
70 %, a fresh MLP of the actors' size (256, 256, 128; inputs standardised on the training part) is fitted by least
squares to the leader's action clipped to the action bound (what the robot executes), and another to the raw action
(what L_CE's default target, the sampled action, centres on). On the held-out 30 %, per command axis (vx, vy, wz), the
R^2 against the clipped action of: each fit (its output clipped), and the checkpoint's own follower head
q(a_leader | o_follower) (clipped). Prints one JSON line. Usage (from the repository root):

    python3 docs/results/legged_train_gpu_2026-12-25b_h200_std/prediction_ceiling.py CHECKPOINT TRIALS SEED"""
import json
import sys

import torch
from torch import nn

from colf_mb.evaluation import evaluate
from leader_prediction import Recording, fmt, r2  # this folder's script (python puts its folder on sys.path)
from rl.networks import mlp
from rl.policy import clip_to_bound, command_bounds


def fit(x, y, steps=4000, seed=0):
    x, y = x.clone(), y.clone()  # out of the evaluation's no-grad mode
    torch.manual_seed(seed)
    net = mlp(x.shape[1], (256, 256, 128), y.shape[1])
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    g = torch.Generator().manual_seed(seed)
    for _ in range(steps):  # the caller turns grad mode on (the evaluation may leave it off)
        i = torch.randint(0, x.shape[0], (1024,), generator=g)
        loss = nn.functional.mse_loss(net(x[i]), y[i])
        opt.zero_grad()
        loss.backward()
        opt.step()
    return net


def main():
    torch.set_num_threads(1)
    checkpoint, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
    policy = Recording(checkpoint)
    if not policy.model.follower.aux_action_dim:
        raise ValueError(f"{checkpoint}: the follower has no leader-prediction head (not a CoLF checkpoint)")
    r = evaluate(policy, scenario="one_goal", trials=trials, contact="free", seed=seed, robot="legged")
    bound = command_bounds(policy.action_limit, policy.command_scale)[0]
    clip = lambda a: clip_to_bound(a, bound)  # noqa: E731
    # [T, trials, ...]
    obs, lead, pred = (torch.stack(v) for v in (policy.follower_obs, policy.raw["leader"], policy.pred))
    cut = int(0.7 * trials)
    tr = lambda t: t[:, :cut].flatten(0, 1)  # noqa: E731
    te = lambda t: t[:, cut:].flatten(0, 1)  # noqa: E731
    mu, sd = tr(obs).mean(0), tr(obs).std(0) + 1e-6
    x_tr, x_te = (tr(obs) - mu) / sd, (te(obs) - mu) / sd
    y_te = clip(te(lead))
    with torch.enable_grad():
        nets = fit(x_tr, clip(tr(lead))), fit(x_tr, tr(lead))
    with torch.no_grad():
        clipped_fit, raw_fit = (clip(net(x_te)) for net in nets)
    print(json.dumps({"checkpoint": checkpoint, "trials": trials, "seed": seed, "sr_075": round(r["sr_075"], 3),
                      "train_samples": int(x_tr.shape[0]), "test_samples": int(x_te.shape[0]),
                      "r2_clipped_fit_on_clipped": fmt(r2(y_te, clipped_fit)), "r2_raw_fit_on_clipped": fmt(r2(y_te, raw_fit)),
                      "r2_follower_head_on_clipped": fmt(r2(y_te, clip(te(pred))))}))


if __name__ == "__main__":
    main()
