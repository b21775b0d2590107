import json, sys, torch, math
from physics import EnvConfig, TransportEnv
from controllers.lf_mpc import LfMPC
n = int(sys.argv[1]); seed = int(sys.argv[2]); kw = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
env = TransportEnv(EnvConfig(num_envs=n, scenario="two_goal", contact="attached", seed=seed, robot="legged", episode_length_s=20.0))
obs = env.reset(); c = LfMPC(options=kw); c.reset(env)
active = torch.ones(n, dtype=torch.bool)
fall_step = torch.full((n, 2), -1)
wmax = torch.zeros(n); cmdmax = torch.zeros(n, 2, 3); tiltmax = torch.zeros(n, 2)
hist = []
for t in range(env.max_episode_steps):
    a = c.act(env, obs)
    obs, _, term, trunc, info = env.step(a)
    w = env.object_velocity[:, 2].abs()
    wmax = torch.where(active, torch.maximum(wmax, w), wmax)
    cmdmax = torch.where(active[:, None, None], torch.maximum(cmdmax, a.abs().view(n, 2, -1)[..., :3]), cmdmax)
    tiltmax = torch.where(active[:, None], torch.maximum(tiltmax, env.robot_tilt), tiltmax)
    f = info["fallen"] & active[:, None] & (fall_step < 0)
    fall_step[f] = t
    hist.append((a.view(n, 2, -1)[..., :3].clone(), env.robot_tilt.clone(), w.clone()))
    active &= ~(term | trunc)
    if not active.any(): break
for i in range(n):
    fs = fall_step[i].tolist()
    line = {"env": i, "fall_step": fs, "w_obj_max": round(float(wmax[i]), 2), "cmd_max_leader": [round(x, 2) for x in cmdmax[i, 0].tolist()], "cmd_max_follower": [round(x, 2) for x in cmdmax[i, 1].tolist()], "tilt_max_deg": [round(math.degrees(x), 1) for x in tiltmax[i].tolist()]}
    if max(fs) >= 0:
        k = max(fs); lo = max(0, k - 25)
        line["before_fall"] = [[round(float(hist[s][2][i]), 2)] + [round(x, 2) for x in hist[s][0][i].flatten().tolist()] + [round(math.degrees(x), 0) for x in hist[s][1][i].tolist()] for s in range(lo, k + 1, 5)]
    print(json.dumps(line))
