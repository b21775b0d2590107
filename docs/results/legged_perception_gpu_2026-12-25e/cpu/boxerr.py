# Run on the 2-core AMD EPYC from /tmp/diag (python3 boxerr.py CKPT SEED TRIALS SCENARIO [touch]), 2026-12-25 14:36-14:42 UTC;
# boxerr_colf_two_goal.json (camera alone) was written before the touching column and the touch argument were added.
"""Per robot and step: the box estimate's error against the robot-box distance (perceiving, two goals)."""
import sys, json, torch
from colf_mb.registry import make_agent
from colf_mb.perception.pipeline import PerceptionConfig
from colf_mb.perception.wrapper import PerceivingController
from physics.env import TransportEnv
from physics.config import EnvConfig
from physics.observations import rotate_to_frame
torch.set_num_threads(1)
ckpt, seed, trials, scen = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
touch = len(sys.argv) > 5 and sys.argv[5] == "touch"
agent = make_agent(ckpt, "", "cpu")
ctrl = PerceivingController(agent, PerceptionConfig(grounder="builtin", object_touch=touch))
env = TransportEnv(EnvConfig(num_envs=trials, device="cpu", scenario=scen, contact="free", seed=seed, episode_length_s=20.0, robot="legged"))
env.reset(); obs = env.observe(); ctrl.reset(env)
n = trials; active = torch.ones(n, dtype=torch.bool)
bins = [0.0, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 10.0]
rows = []
for step in range(env.max_episode_steps):
    if not active.any(): break
    a = ctrl.act(env, obs)
    p = ctrl.perception
    det = p.last["detections"]["object"]
    found = det.found.view(n, 2); pix = det.pixels.view(n, 2); touching = env.box_contact
    m = p.last["maps"][:, :, 0] > 0.5  # [n, 2, S, S]
    border = m[..., -1, :].any(-1) | m[..., :, 0].any(-1) | m[..., :, -1].any(-1)
    rp = env.robot_pose; op = env.object_pose
    d = (rp[..., :2] - op[:, None, :2]).norm(dim=-1)
    est = p.trackers["object"].world_xy
    err_w = est - op[:, None, :2]
    err_r = rotate_to_frame(err_w, rp[..., 2])  # robot frame: x forward, y left
    seen = p.trackers["object"].seen
    ok = active[:, None] & seen
    for i, r in ok.nonzero().tolist():
        rows.append((float(d[i, r]), bool(found[i, r]), int(pix[i, r]), bool(border[i, r]), float(err_r[i, r, 0]), float(err_r[i, r, 1]), r, bool(touching[i, r])))
    obs, _, term, trunc, info = env.step(a)
    active &= ~(term | trunc)
t = torch.tensor([[float(v) for v in x] for x in rows])
out = {"ckpt": ckpt, "seed": seed, "trials": trials, "scenario": scen, "object_touch": touch, "bins": []}
for lo, hi in zip(bins[:-1], bins[1:]):
    sel = (t[:, 0] >= lo) & (t[:, 0] < hi)
    if not sel.any(): continue
    s = t[sel]; e = s[:, 4:6].norm(dim=-1)
    out["bins"].append(dict(d=f"{lo}-{hi}", n=int(sel.sum()), detected=round(float(s[:, 1].mean()), 3), touching=round(float(s[:, 7].mean()), 3), border=round(float(s[:, 3].mean()), 3),
                            pixels_median=float(s[:, 2].median()), err_median=round(float(e.median()), 3), err_p90=round(float(e.quantile(0.9)), 3),
                            err_fwd_median=round(float(s[:, 4].median()), 3), err_left_median=round(float(s[:, 5].median()), 3),
                            err_detected_median=round(float(e[s[:, 1] > 0].median()), 3) if (s[:, 1] > 0).any() else None,
                            err_held_median=round(float(e[s[:, 1] == 0].median()), 3) if (s[:, 1] == 0).any() else None))
print(json.dumps(out))
