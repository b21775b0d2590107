"""One frame of the leader's and follower's goal detections with the box short of the one-goal landmark.

python3 once.py ROBOT BEHIND DISTANCES LAYOUT, run on the 2-core AMD EPYC, 2026-12-25:
  once_legged.txt:  python3 once.py legged 0.75 2.0,1.2,0.8 apart   (robots 0.75 m behind the box, y -+0.35 / 0.6 / 1.0 / 0-0.5)
  once2_legged.txt: python3 once.py legged 0.62 1.25,1.0,0.85 touch (robots touching the box, y -+0.2 / 0.4 / 0.55 / 0-0.35)
Per box-landmark distance [m] and localiser centre rule: found, error [m] against the landmark, mask pixels;
with the extent rule also the detections' image point (uv) and depth [m].
"""
import sys

import torch

from colf_mb.perception.debug import perceive_once
from colf_mb.perception.grounding import make_grounder
from colf_mb.perception.localize import LocalizeConfig
from physics.config import EnvConfig
from physics.env import TransportEnv

torch.set_num_threads(2)
robot, behind, distances, layout = sys.argv[1], float(sys.argv[2]), [float(x) for x in sys.argv[3].split(",")], sys.argv[4]
LAYOUTS = {"apart": ([-0.35, -0.6, -1.0, 0.0], [0.35, 0.6, 1.0, 0.5]), "touch": ([-0.2, -0.4, -0.55, 0.0], [0.2, 0.4, 0.55, 0.35])}
y0, y1 = (torch.tensor(v) for v in LAYOUTS[layout])
g = make_grounder("builtin", "cpu")
env = TransportEnv(EnvConfig(num_envs=4, scenario="one_goal", seed=0, device="cpu", robot=robot))
env.reset()
goal = env._goal_xy()[:, 0]
print("goal", goal[0].tolist())
for dbox in distances:
    obj = env.object_pose.clone()
    obj[:, 0], obj[:, 1], obj[:, 2] = goal[:, 0] - dbox, goal[:, 1], 0.0
    rob = env.robot_pose.clone()
    rob[:, :, 0] = (obj[:, 0] - behind)[:, None]
    rob[:, 0, 1], rob[:, 1, 1], rob[:, :, 2] = y0, y1, 0.0
    env.reset_to(obj, rob, env.goal_pos.clone(), goal_index=env.goal_index.clone())
    for _ in range(5):
        env.step(torch.zeros(4, 2, 3))
    for centre in ("extent", "surface"):
        det = perceive_once(env, "Green cylinder", g, None, LocalizeConfig(centre=centre))["detection"]
        err = (det.point[:, :2].view(4, 2, 2) - goal[:, None]).norm(dim=-1)
        print(robot, "box-goal", dbox, centre, "found", det.found.view(4, 2).int().tolist(),
              "err", [[round(x, 2) for x in r] for r in err.tolist()], "pixels", det.pixels.view(4, 2).tolist())
        if centre == "extent":
            print("   uv", det.uv.view(4, 2, 2).round().tolist(), "depth", det.depth.view(4, 2).round(decimals=2).tolist())
