# As lf_mpc_legged_attached.py, with the legged gains without the tilt relief (the gains of 9134e3e).
# Usage, from the repository root: python3 <this file> SCENARIO TRIALS SEED > out.json
import json, sys, time
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.follower_law import FollowerGains
from controllers.lf_mpc import LfMPC
scenario, trials, seed = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
gains = FollowerGains(force_gain=200.0, contact_force=60.0, force_cap=80.0, torque_gain=0.0)
t0 = time.perf_counter()
r = evaluate(LfMPC(follower_gains=gains), scenario, trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
d = correct_goal_distance(r["rollout"])
out = {k: v for k, v in r.items() if k != "rollout"}
out.update(final_distances=[round(x, 3) for x in d.tolist()], sr_065_check=float((d < 0.65).float().mean()), wall_s=round(time.perf_counter() - t0, 1))
print(json.dumps(out, default=str))
