# Run on the 2-core AMD EPYC (python3 goal_error.py CKPT SCENARIO SEED TRIALS GOAL_KEEP_RATIO), 2026-12-25 11:55-12:25 UTC; outputs in this folder.
"""Leader's goal and object estimate errors over time (one trial set), and the final distance per trial."""
import sys, json, torch
from colf_mb.registry import make_agent
from colf_mb.perception.pipeline import PerceptionConfig
from colf_mb.perception.wrapper import PerceivingController
from physics.env import TransportEnv
from physics.config import EnvConfig
torch.set_num_threads(1)
ckpt, scen, seed, trials = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
agent = make_agent(ckpt, "", "cpu")
ratio = float(sys.argv[5]) if len(sys.argv) > 5 else 0.0
ctrl = PerceivingController(agent, PerceptionConfig(grounder="builtin", goal_keep_ratio=ratio))
env = TransportEnv(EnvConfig(num_envs=trials, device="cpu", scenario=scen, contact="free", seed=seed, episode_length_s=20.0, robot="legged"))
env.reset(); obs = env.observe(); ctrl.reset(env)
active = torch.ones(trials, dtype=torch.bool)
ge, oe, bg = [], [], []
final = torch.zeros(trials)
for step in range(env.max_episode_steps):
    if not active.any(): break
    a = ctrl.act(env, obs)
    p = ctrl.perception
    tg = env._goal_xy()  # [N, 2, 2]
    g_err = (p.trackers["goal"].world_xy - tg).norm(dim=-1)
    o_err = (p.trackers["object"].world_xy - env.object_pose[:, None, :2]).norm(dim=-1)
    box_goal = (env.object_pose[:, :2] - tg[:, 0]).norm(dim=-1)
    ge.append(torch.where(p.trackers["goal"].seen & active[:, None], g_err, float('nan')))
    oe.append(torch.where(p.trackers["object"].seen & active[:, None], o_err, float('nan')))
    bg.append(torch.where(active, box_goal, float('nan')))
    obs, _, term, trunc, info = env.step(a)
    done = (term | trunc) & active
    final = torch.where(done, (info["object_pose"][:, :2] - tg[:, 0]).norm(dim=-1), final)
    active &= ~done
ge, oe, bg = torch.stack(ge), torch.stack(oe), torch.stack(bg)
torch.save(dict(ge=ge, oe=oe, bg=bg, final=final), f"/tmp/diag/d2_{ckpt}_{scen}_{seed}_{ratio}.pt")
# leader goal error binned by the true box-goal distance
out = {}
for lo, hi in ((0, 0.75), (0.75, 1.25), (1.25, 2.0), (2.0, 9)):
    m = (bg >= lo) & (bg < hi)
    for r, name in ((0, "leader"), (1, "follower")):
        v = ge[..., r][m]; v = v[~v.isnan()]
        w = oe[..., r][m]; w = w[~w.isnan()]
        out[f"{name} box-goal {lo}-{hi}"] = dict(goal_err_median=round(float(v.median()), 2) if v.numel() else None, goal_err_p90=round(float(v.quantile(0.9)), 2) if v.numel() else None,
                                                  obj_err_median=round(float(w.median()), 2) if w.numel() else None, n=int(v.numel()))
print(json.dumps(dict(sr075=float((final < 0.75).float().mean()), final=[round(x, 2) for x in final.tolist()], bins=out), indent=1))
