# lf_mpc as registered (code default gains), legged, attached, one_goal, 100 trials; usage: python3 <this file> SEED > out.json (from the repository root)
import json, time
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.lf_mpc import LfMPC
t0 = time.perf_counter()
r = evaluate(LfMPC(), "one_goal", 100, contact="attached", seed=int(__import__("sys").argv[1]), record=True, robot="legged", episode_length_s=20.0)
d = correct_goal_distance(r["rollout"])
out = {k: v for k, v in r.items() if k != "rollout"}
out.update(final_distances=[round(x, 3) for x in d.tolist()], sr_065_check=float((d < 0.65).float().mean()), wall_s=round(time.perf_counter() - t0, 1), controller_stats=None)
print(json.dumps(out, default=str))
