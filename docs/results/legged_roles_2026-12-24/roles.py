"""Where each robot pushes from (issue 21 diagnostic): cos of the angle between (box - robot) and (goal - box), i.e. 1 when
the robot stands right behind the box on the line to the landmark; per robot, averaged over the steps where the robot is
within NEAR_M = 0.75 m of the box centre (near_frac: the fraction of steps it is), for the first and second half of each
episode, over all trials and over the successes (SR<0.75) and failures apart. One goal, free contact, ground truth.
A robot pushing a face with its head stands about 0.57-0.60 m from the box centre (half the box, 0.295 m, plus its
contact reach, 0.275 m legged / 0.30 m base, more when it pushes off the face's middle), so 0.75 m is within about
0.15 m of contact.
Usage (from the repository root):

    python3 docs/results/legged_roles_2026-12-24/roles.py CHECKPOINT TRIALS SEED ROBOT

Prints one JSON line."""
import json
import sys

import torch

from colf_mb.evaluation import evaluate
from rl.policy import LearnedPolicy

torch.set_num_threads(1)
NEAR_M = 0.75
checkpoint, trials, seed, robot = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
r = evaluate(LearnedPolicy(checkpoint), scenario="one_goal", trials=trials, contact="free", seed=seed, robot=robot, record=True)
ro = r["rollout"]
box = ro.object_traj[..., :2]                       # [T, N, 2]
rob = ro.robot_traj[..., :2]                        # [T, N, 2, 2]
goal = ro.goal_pos[None, :, 0]                      # [1, N, 2]
to_goal = torch.nn.functional.normalize(goal - box, dim=-1)
behind = torch.nn.functional.normalize(box[:, :, None] - rob, dim=-1)
cos = (behind * to_goal[:, :, None]).sum(-1)        # [T, N, 2]
near = (box[:, :, None] - rob).norm(dim=-1) < NEAR_M
T = cos.shape[0]
success = ro.final_distance < 0.75
out = {"checkpoint": checkpoint, "robot": robot, "trials": trials, "seed": seed, "sr_075": round(r["sr_075"], 3), "T": T}
for half, sl in (("first_half", slice(0, T // 2)), ("second_half", slice(T // 2, T))):
    for who, k in (("leader", 0), ("follower", 1)):
        for group, mask in (("all", torch.ones_like(success)), ("success", success), ("failure", ~success)):
            c, n = cos[sl, :, k][:, mask], near[sl, :, k][:, mask]
            out[f"{half}/{who}/{group}/cos"] = round(float(c[n].mean()), 3) if n.any() else None
            out[f"{half}/{who}/{group}/near_frac"] = round(float(n.float().mean()), 3)
print(json.dumps(out))
