# Run on the 2-core AMD EPYC from /tmp/diag (python3 closebox.py CKPT SEED TRIALS SCENARIO NEAR), 2026-12-25 14:45-14:57 UTC,
# two at a time: closebox_*.json (NEAR = 0.94 m, seed 0, 40 trials, two goals).
"""Upper bound of a box-estimate fix at contact: the perceived runs with each robot's o_obj replaced by the truth
while that robot is within NEAR m of the box (the range where its camera no longer sees the box's near face)."""
import sys, json, torch
from colf_mb.evaluation import evaluate
from colf_mb.registry import make_agent
from colf_mb.perception.pipeline import PerceptionConfig, Perception, truth_in_robot_frame
torch.set_num_threads(1)
ckpt, seed, trials, scen, near = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], float(sys.argv[5])
orig = Perception.estimates
def estimates(self):
    o_obj, o_goal = orig(self)
    t_obj, _ = truth_in_robot_frame(self.env)
    close = (t_obj.norm(dim=-1) < near)[..., None]
    return torch.where(close, t_obj.to(o_obj), o_obj), o_goal
Perception.estimates = estimates
res = evaluate(make_agent(ckpt, "", "cpu"), scen, trials, contact="free", seed=seed, device="cpu", perception=PerceptionConfig(grounder="builtin"), robot="legged")
res.pop("perception", None)
print(json.dumps(res | {"near_m": near}))
