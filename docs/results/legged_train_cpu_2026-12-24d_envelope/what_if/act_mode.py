"""What-if: one-goal legged SR<0.75 of a checkpoint under three ways of turning its Gaussian into commands:
mean (clip(mu), as evaluated), sample (clip(mu + std*eps), as trained), expect (E[clip(mu + std*eps)], closed form).
Usage (from the repository root): python3 act_mode.py CHECKPOINT TRIALS SEED MODE [STD_SCALE]; prints one JSON line."""
import json, sys, math
import torch
from physics.config import EnvConfig
from physics.env import TransportEnv
from rl.policy import LearnedPolicy
from rl.methods import select
torch.set_num_threads(1)
ckpt, n, seed, mode = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
scale = float(sys.argv[5]) if len(sys.argv) > 5 else 1.0
env = TransportEnv(EnvConfig(num_envs=n, device="cpu", scenario="one_goal", contact="free", seed=seed, robot="legged"))
env.reset(); pol = LearnedPolicy(ckpt); obs = env.observe()
g = torch.Generator().manual_seed(seed)
lim = pol.action_limit
def eclip(mu, s, L):
    # E[clip(X,-L,L)], X~N(mu,s^2)
    a = (-L - mu) / s; b = (L - mu) / s
    N = torch.distributions.Normal(0., 1.)
    Pa, Pb = N.cdf(a), N.cdf(b); pa, pb = N.log_prob(a).exp(), N.log_prob(b).exp()
    return -L * Pa + L * (1 - Pb) + mu * (Pb - Pa) + s * (pa - pb)
goal0 = env.goal_pos[:, 0].clone(); active = torch.ones(n, dtype=torch.bool); final = torch.zeros(n); fell = torch.zeros(n, dtype=torch.bool)
with torch.no_grad():
    for t in range(env.max_episode_steps):
        mus, stds = [], []
        for role, actor in (("leader", pol.model.leader), ("follower", pol.model.follower)):
            mus.append(actor(select(obs, pol.sources[role]))); stds.append(actor.log_std.exp().expand_as(mus[-1]) * scale)
        mu = torch.stack(mus, 1); s = torch.stack(stds, 1)
        if mode == "mean": a = torch.maximum(torch.minimum(mu, lim), -lim)
        elif mode == "sample": a = torch.maximum(torch.minimum(mu + s * torch.randn(mu.shape, generator=g), lim), -lim)
        elif mode == "expect": a = eclip(mu, s, lim)
        obs, _, term, trunc, info = env.step(a)
        done = (term | trunc) & active
        final = torch.where(done, (info["object_pose"][:, :2] - goal0).norm(dim=-1), final)
        fell |= done & info["fallen"].any(-1)
        active &= ~done
        if not active.any(): break
print(json.dumps({"ckpt": ckpt, "mode": mode, "scale": scale, "seed": seed, "n": n, "sr075": float((final < 0.75).float().mean()),
                  "sr065": float((final < 0.65).float().mean()), "falls": float(fell.float().mean()), "ogd": float(final.mean())}))
