"""Trace of lf_mpc on the legged robots, attached contact, one_goal, with a light, slippery box
(the rigid_vs_free cell mass 5 kg, mu 0.3; 4 trials, seed 0): the box's progress along the line to
the goal and its lateral drift every 2 s. Run from the repository root:
    python3 docs/results/rigid_vs_free_legged_cpu_2026-12-22/trace_light_box.py 5 0.3
Output (AMD EPYC, 2 cores, 2026-12-22 10:47 UTC, main 68262cb) in trace_light_box.txt."""
import sys, torch
torch.set_num_threads(1)
from colf_mb.registry import make_controller
from colf_mb.evaluation import evaluate
mass, fr = float(sys.argv[1]), float(sys.argv[2])
out = evaluate(make_controller("lf_mpc"), "one_goal", 4, contact="attached", seed=0, record=True, robot="legged",
               box_mass=mass, box_friction=fr, robot_box_friction=max(0.5, fr / 2))
r = out.pop("rollout")
print({k: round(v, 3) for k, v in out.items() if isinstance(v, float)})
O = r.object_traj; g = r.goal_pos
for i in range(4):
    gi = g[i].reshape(-1, g.shape[-1])[int(r.goal_index[i])][:2]; start = O[0, i, :2]; u = (gi - start); L = u.norm(); u = u / L
    prog = ((O[:, i, :2] - start) @ u)
    lat = ((O[:, i, :2] - start) @ torch.tensor([-u[1], u[0]]))
    d = (O[:, i, :2] - gi).norm(dim=-1)
    print(f"trial {i}: start-goal {L:.2f} m; progress every 2 s", [round(x, 2) for x in prog[::100].tolist()],
          "lateral", [round(x, 2) for x in lat[::100].tolist()], "min dist", round(d.min().item(), 2), "final", round(r.final_distance[i].item(), 2), "fallen", bool(r.fallen[i]))
