"""Hack: the follower scales its push by its own tilt (IMU): full below t0, zero at t1 [deg]."""
import json, sys, time, math, torch
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.lf_mpc import LfMPC
from controllers.follower import ForceFeedbackFollower
t0d, t1d = float(sys.argv[4]), float(sys.argv[5])
class Reflex(ForceFeedbackFollower):
    def push(self, env):
        w = super().push(env)
        tilt = env.robot_tilt[:, self.robot]
        s = ((math.radians(t1d) - tilt) / math.radians(t1d - t0d)).clamp(0.0, 1.0)
        return w * s[:, None]
trials = int(sys.argv[1]); seed = int(sys.argv[2]); scen = sys.argv[3]
c = LfMPC(); c.follower = Reflex()
t0 = time.perf_counter()
r = evaluate(c, scen, trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
d = correct_goal_distance(r["rollout"])
print(json.dumps({"reflex": [t0d, t1d], "scenario": scen, "seed": seed, "trials": trials, "sr_065": float((d < 0.65).float().mean()), "ogd": round(float(d.mean()), 3), "fallen": r["fallen"], "wall_s": round(time.perf_counter() - t0), "d": sorted(round(x, 2) for x in d.tolist())}), flush=True)
