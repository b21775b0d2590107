"""Why trials on legs fail (issue 21): each trial of a shipped legged checkpoint, one goal, free contact, ground truth,
sorted into one outcome. Usage (from the repository root):

    python3 docs/results/legged_failures_2026-12-24/failures.py CHECKPOINT TRIALS SEED EPISODE_LENGTH_S

Outcomes, in this order: ``success`` (SR<0.75: the box's final distance to its landmark under 0.75 m, a trial that
ends in a fall or a collision after getting there included, as the evaluation counts it); ``fall`` (the episode ended
when a trunk tilted past EnvConfig.fall_tilt_rad); ``robot_collision`` (it ended when the robots touched);
``time_out_closing`` (it ran its full length and the box was still closing in: at least 0.05 m nearer over the last
quarter of the episode); ``time_out_stalled`` (the rest). Also the median time [s] at which a successful trial's box
first came within 0.75 m. Prints one JSON line."""
import json
import sys

import torch

from colf_mb.evaluation import evaluate
from rl.policy import LearnedPolicy

torch.set_num_threads(1)
checkpoint, trials, seed, length_s = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
r = evaluate(LearnedPolicy(checkpoint), scenario="one_goal", trials=trials, contact="free", seed=seed, robot="legged",
             episode_length_s=length_s, record=True)
ro = r["rollout"]
dt = length_s / ro.object_traj.shape[0]
d = (ro.object_traj[..., :2] - ro.goal_pos[None, :, 0]).norm(dim=-1)  # [T, trials] to the one landmark
T = d.shape[0]
outcomes: dict[str, int] = {k: 0 for k in ("success", "fall", "robot_collision", "time_out_closing", "time_out_stalled")}
reach_s = []
for i in range(trials):
    if ro.final_distance[i] < 0.75:
        outcomes["success"] += 1
        reach_s.append(float((d[:, i] < 0.75).nonzero()[0, 0]) * dt)
    elif ro.fallen[i]:
        outcomes["fall"] += 1
    elif ro.robots_collided[i]:
        outcomes["robot_collision"] += 1
    elif d[3 * T // 4, i] - d[-1, i] >= 0.05:
        outcomes["time_out_closing"] += 1
    else:
        outcomes["time_out_stalled"] += 1


def median(x):
    return round(float(torch.tensor(x).median()), 2) if x else None


print(json.dumps({"checkpoint": checkpoint, "trials": trials, "seed": seed, "episode_length_s": length_s,
                  "sr_075": round(r["sr_075"], 3), "fallen": round(r["fallen"], 3), "robots_collided": round(r["robots_collided"], 3),
                  "outcomes": outcomes, "median_reach_s_of_successes": median(reach_s)}))
