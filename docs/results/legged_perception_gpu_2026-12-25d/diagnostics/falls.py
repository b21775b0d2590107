# Run on the 2-core AMD EPYC from /tmp/diag (python3 falls.py CKPT truth|perceive|leader_oracle SEED TRIALS [SCENARIO]), 2026-12-25 11:10-12:00 UTC; outputs in this folder.
"""Where legged robots fall on two goals: per fall, what the robot was doing in the second before."""
import sys, json, torch
from colf_mb.registry import make_agent
from colf_mb.perception.pipeline import PerceptionConfig
from colf_mb.perception.wrapper import PerceivingController
from physics.env import TransportEnv
from physics.config import EnvConfig
torch.set_num_threads(1)
ckpt, mode, seed, trials = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
scen = sys.argv[5] if len(sys.argv) > 5 else "two_goal"
err_sum = torch.zeros(trials, 2); err_n = torch.zeros(trials, 2); err_far = torch.zeros(trials, 2)
agent = make_agent(ckpt, "", "cpu")
ctrl = agent if mode == "truth" else PerceivingController(agent, PerceptionConfig(grounder="builtin", leader="oracle" if mode == "leader_oracle" else "perceive"))
env = TransportEnv(EnvConfig(num_envs=trials, device="cpu", scenario=scen, contact="free", seed=seed, episode_length_s=20.0, robot="legged"))
env.reset(); obs = env.observe(); ctrl.reset(env)
n = trials
active = torch.ones(n, dtype=torch.bool)
fallen = torch.zeros(n, 2, dtype=torch.bool)
hist = []  # per step: searching [n,2], cmd [n,2,3], obj err [n,2]
events = []
for step in range(env.max_episode_steps):
    if not active.any(): break
    a = ctrl.act(env, obs)
    if mode != "truth":
        srch = ctrl.perception.searching().cpu()
    else:
        srch = torch.zeros(n, 2, dtype=torch.bool)
    rp = env.robot_pose.clone(); op = env.object_pose.clone()
    if mode != "truth":
        tr = ctrl.perception.trackers["object"]
        e = (tr.world_xy - op[:, None, :2]).norm(dim=-1)
        ok = tr.seen & active[:, None]
        err_sum += torch.where(ok, e, 0.0); err_n += ok.float(); err_far += (ok & (e > 0.5)).float()
    hist.append((srch, a.detach().clone().view(n, 2, -1)))
    obs, _, term, trunc, info = env.step(a)
    new = info["fallen"] & active[:, None] & ~fallen
    for i, r in new.nonzero().tolist():
        s_recent = torch.stack([h[0][i, r] for h in hist[-50:]]).float().mean().item()
        cmds = torch.stack([h[1][i, r] for h in hist[-50:]])
        other = (rp[i, r, :2] - rp[i, 1 - r, :2]).norm().item()
        box = (rp[i, r, :2] - op[i, :2]).norm().item()
        lm = (env.goal_pos[i] - rp[i, r, :2]).norm(dim=-1).min().item()
        events.append(dict(trial=i, robot=r, t=step * env.dt, search_frac_1s=round(s_recent, 2),
                           cmd_mean=[round(x, 2) for x in cmds.mean(0).tolist()], cmd_absmax=[round(x, 2) for x in cmds.abs().max(0).values.tolist()],
                           d_other=round(other, 2), d_box=round(box, 2), d_landmark=round(lm, 2)))
    fallen |= new
    active &= ~(term | trunc)
fd = env.object_pose[:, :2]
print(json.dumps(dict(obj_err_mean=(err_sum.sum(0) / err_n.sum(0).clamp(min=1)).tolist(), obj_err_gt05=(err_far.sum(0) / err_n.sum(0).clamp(min=1)).tolist(), ckpt=ckpt, mode=mode, seed=seed, falls=len(events), trials_fallen=int(fallen.any(-1).sum()), events=events)))
