# lf_mpc on legs, attached, one goal: when each trial's approach phases end (both staged, push hand-over), the
# trial's final distance, with an optional ApproachConfig override (JSON). Usage: python3 phase_trace.py TRIALS SEED '{...}'
import json, sys, time
import torch
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers import approach as A
from controllers.lf_mpc import LfMPC
trials, seed = int(sys.argv[1]), int(sys.argv[2])
over = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
events = {"dock": None, "push": None, "step": 0}
orig = A.ApproachPlanner.step
def step(self, env):
    out = orig(self, env)
    if events["dock"] is None or events["dock"].shape[0] != env.num_envs:
        events["dock"] = torch.full((env.num_envs,), -1); events["push"] = torch.full((env.num_envs,), -1); events["step"] = 0
    events["step"] += 1
    k = events["step"]
    d = (self.phase >= A.DOCK).all(-1) & (events["dock"] < 0)
    p = (self.phase == A.PUSH).all(-1) & (events["push"] < 0)
    events["dock"][d] = k; events["push"][p] = k
    return out
A.ApproachPlanner.step = step
t0 = time.perf_counter()
ctrl = LfMPC(approach=A.ApproachConfig(**over)) if over else LfMPC()
r = evaluate(ctrl, "one_goal", trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
d = correct_goal_distance(r["rollout"])
out = {k: v for k, v in r.items() if k not in ("rollout",)}
out.update(over=over, final=[round(x, 3) for x in d.tolist()], dock_step=events["dock"].tolist(), push_step=events["push"].tolist(),
           sr_065=float((d < 0.65).float().mean()), wall_s=round(time.perf_counter() - t0, 1))
print(json.dumps(out, default=str))
