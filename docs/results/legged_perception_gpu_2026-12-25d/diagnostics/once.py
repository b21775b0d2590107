# Run on the 2-core AMD EPYC (python3 once.py legged|base: one frame, the box 2.0 / 1.2 / 0.8 m short of the one-goal landmark, robots 0.75 m behind it; once2.py: 1.25 / 1.0 / 0.85 m, robots 0.62 m behind), 2026-12-25 12:10-12:20 UTC.
import torch, math, sys
from physics.env import TransportEnv
from physics.config import EnvConfig
from colf_mb.perception.debug import perceive_once
from colf_mb.perception.grounding import make_grounder
from colf_mb.perception.localize import LocalizeConfig
torch.set_num_threads(2)
robot = sys.argv[1]
g = make_grounder("builtin", "cpu")
env = TransportEnv(EnvConfig(num_envs=4, scenario="one_goal", seed=0, device="cpu", robot=robot))
env.reset()
goal = env._goal_xy()[:, 0]
print("goal", goal[0].tolist())
# box at distance d in front of the goal (toward -x); robots 0.9 m behind the box, at y -+0.35, facing +x
for dbox in (2.0, 1.2, 0.8):
    obj = env.object_pose.clone(); obj[:, 0] = goal[:, 0] - dbox; obj[:, 1] = goal[:, 1]; obj[:, 2] = 0
    rob = env.robot_pose.clone()
    rob[:, 0, 0] = obj[:, 0] - 0.75; rob[:, 0, 1] = torch.tensor([-0.35, -0.6, -1.0, 0.0]); rob[:, 0, 2] = 0
    rob[:, 1, 0] = obj[:, 0] - 0.75; rob[:, 1, 1] = torch.tensor([0.35, 0.6, 1.0, 0.5]); rob[:, 1, 2] = 0
    env.reset_to(obj, rob, env.goal_pos.clone(), goal_index=env.goal_index.clone())
    for _ in range(5):
        env.step(torch.zeros(4, 2, 3))
    for centre in ("extent", "surface"):
        res = perceive_once(env, "Green cylinder", g, None, LocalizeConfig(centre=centre))
        det = res["detection"]
        est = det.point[:, :2].view(4, 2, 2)
        err = (est - goal[:, None]).norm(dim=-1)
        print(robot, "box-goal", dbox, centre, "found", det.found.view(4, 2).int().tolist(), "err", [[round(x, 2) for x in r] for r in err.tolist()], "pixels", det.pixels.view(4,2).tolist())
