"""What the shipped base CoLF sees and does in its first rollout on each robot model (issue 21).

One rollout of 32 environments x 48 steps (training scenario, free contact, seed 0) of the shipped
`colf` checkpoint, as `colf-mb train --init-from colf` collects it, on `--robot base` and on
`--robot legged`; then, on legs, the same samples through observation normalisers refit on that
rollout (what `--init-from-obs-stats refit` does after the first rollout). Prints the largest
normalised input per feature, the mean |action|, and CoLF's leader-prediction loss L_CE.

    python3 docs/results/legged_obs_stats_2026-12-23/obs_stats.py base
    python3 docs/results/legged_obs_stats_2026-12-23/obs_stats.py legged
"""
import sys

import torch

from physics.config import EnvConfig
from rl.config import TrainConfig
from rl.networks import gaussian_log_prob
from rl.runner import Runner

robot = sys.argv[1]
torch.set_num_threads(1)
torch.manual_seed(0)
cfg = TrainConfig(method="colf", env=EnvConfig(num_envs=32, robot=robot), init_from="colf", init_from_obs_stats="keep",
                  num_steps_per_env=48, out="/tmp/obs_stats_runs", run_name=f"obs_stats_{robot}", overwrite=True, progress=False)
r = Runner(cfg)
r.collect(r.env.reset())
m, s = r.model, r.storage
lo, fo, co = (s.obs[k].flatten(0, 1) for k in ("leader", "follower", "critic"))
fmt = lambda t: "[" + ", ".join(f"{x:.2f}" for x in t.tolist()) + "]"


def report(tag):
    with torch.no_grad():
        lmean, _ = m.leader.heads(lo)
        fmean, aux = m.follower.heads(fo)
        zl, zf = m.leader.normalizer(lo), m.follower.normalizer(fo)
        leader_action = lmean + torch.randn(lmean.shape, generator=torch.Generator().manual_seed(1)) * m.leader.log_std.exp()
        ce = -gaussian_log_prob(leader_action, aux, m.follower.aux_log_std)
    print(f"--- {robot}, {tag}")
    print("leader input, largest |z| per feature:  ", fmt(zl.abs().max(0).values))
    print("follower input, largest |z| per feature:", fmt(zf.abs().max(0).values))
    print("mean |action|, leader (vx, vy, wz):    ", fmt(lmean.abs().mean(0)), " limit 1")
    print("mean |action|, follower (vx, vy, wz):  ", fmt(fmean.abs().mean(0)))
    print(f"L_CE [nats]: mean {ce.mean():.2f}, median {ce.median():.2f}, 90th percentile {ce.quantile(0.9):.2f}")


print("leader features: o_obj (2), o_goal (2), base-frame velocity vx, vy, vz (3), gravity in the base frame (3), "
      "other robot x, y (2), yaw (1); follower: the same without o_goal")
report("the checkpoint's observation statistics")
if robot != "base":
    m.restart_normalizer_counts()  # what --init-from-obs-stats refit does, then the runner's update after the rollout
    m.update_normalizers(lo, fo, co)
    report("statistics refit on this rollout")
