# lf_mpc as registered (code default gains, tilt relief included), legged, attached, 20 s episodes.
# Usage, from the repository root: python3 <this file> SCENARIO TRIALS SEED > out.json
import json, sys, time
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.lf_mpc import LfMPC
scenario, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
t0 = time.perf_counter()
r = evaluate(LfMPC(), scenario, trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
d = correct_goal_distance(r["rollout"])
out = {k: v for k, v in r.items() if k != "rollout"}
out.update(final_distances=[round(x, 3) for x in d.tolist()], sr_065_check=float((d < 0.65).float().mean()), wall_s=round(time.perf_counter() - t0, 1))
print(json.dumps(out, default=str))
