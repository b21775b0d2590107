# lf_mpc on legs, attached, one goal: final distance, the box's face misalignment to the landmark (deg,
# folded into [0, 45]) and the face-on/corner contact distance it implies, per trial.
import json, math, sys, time
import torch
from colf_mb.evaluation import correct_goal_distance, evaluate, metrics
from controllers.lf_mpc import LfMPC
trials, seed = int(sys.argv[1]), int(sys.argv[2])
opts = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
t0 = time.perf_counter()
if "follower" in opts:
    from dataclasses import replace
    from controllers.follower_law import LEGGED_FOLLOWER_GAINS
    opts["follower_gains"] = replace(LEGGED_FOLLOWER_GAINS, **opts.pop("follower"))
r = evaluate(LfMPC(**opts), "one_goal", trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
ro = r["rollout"]
if len(sys.argv) > 4: torch.save(dict(obj=ro.object_traj, robot=ro.robot_traj, goal_pos=ro.goal_pos, goal_index=ro.goal_index, fallen=ro.fallen), sys.argv[4])
d = correct_goal_distance(ro)
goal = torch.gather(ro.goal_pos, 1, ro.goal_index.long().view(-1, 1, 1).expand(-1, 1, 2))[:, 0]
traj = ro.object_traj  # [T, N, >=3]
rows = []
for i in range(trials):
    x = traj[:, i]
    last = int(torch.nonzero(torch.isfinite(x[:, 0])).max()) if torch.isfinite(x[:, 0]).any() else -1
    p = x[last]
    los = math.atan2(goal[i, 1] - p[1], goal[i, 0] - p[0])
    mis = math.degrees((float(p[2]) - los) % (math.pi / 2))
    mis = min(mis, 90 - mis)
    dist_t = (x[:, :2] - goal[i]).norm(dim=-1)
    moved = (x[:, :2] - x[0, :2]).norm(dim=-1) > 0.05
    push0 = int(torch.nonzero(moved).min()) if moved.any() else -1
    t75 = int(torch.nonzero(dist_t < 0.75).min()) if (dist_t < 0.75).any() else -1
    rows.append(dict(env=i, d=round(float(d[i]), 3), misalign_deg=round(mis, 1), contact_d=round(0.3 + 0.295 * (math.cos(math.radians(mis)) + math.sin(math.radians(mis))), 3),
                     step_075=t75, push_start=push0, d0=round(float(dist_t[0]), 3), fallen=bool(ro.fallen[i].any()) if ro.fallen.dim() > 1 else bool(ro.fallen[i])))
out = {k: v for k, v in r.items() if k != "rollout"}
out.update(rows=rows, wall_s=round(time.perf_counter() - t0, 1), traj_shape=list(traj.shape))
print(json.dumps(out, default=str))
