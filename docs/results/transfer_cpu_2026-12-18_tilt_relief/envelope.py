"""Hack experiment: the leader's NMPC bounds both robots' commands J_i nu_cmd by the trot's envelope ellipsoid."""
import json, sys, time, dataclasses
import casadi as ca, numpy as np
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.lf_mpc import LfMPC
from controllers import nmpc as N
from controllers.model import unpack_composite
ENV = tuple(float(x) for x in sys.argv[4].split(",")) if len(sys.argv) > 4 else (0.8, 0.3, 0.8)
FOLLOWER = int(sys.argv[5]) if len(sys.argv) > 5 else 1
class EnvNMPC(N.RigidTransportNMPC):
    def _robot_limits(self, p_comp, twist_cmd, slack, x, follower_dir):
        rows, lower, upper = super()._robot_limits(p_comp, twist_cmd, slack, x, follower_dir)
        _, _, jac = unpack_composite(p_comp)
        extra, lo, hi = [], [], []
        for i in ((0, 1) if FOLLOWER else (0,)):
            u = ca.mtimes(jac[i], twist_cmd)
            extra.append((u[0] / ENV[0]) ** 2 + (u[1] / ENV[1]) ** 2 + (u[2] / ENV[2]) ** 2)
            lo.append(-np.inf); hi.append(1.0)
        return ca.vertcat(rows, *extra), lower + lo, upper + hi
class EnvLfMPC(LfMPC):
    def make_planner(self, params):
        return EnvNMPC("leader", params, self.options, self.follower.gains)
trials = int(sys.argv[1]); seed = int(sys.argv[2]); scen = sys.argv[3]
t0 = time.perf_counter()
r = evaluate(EnvLfMPC(), scen, trials, contact="attached", seed=seed, record=True, robot="legged", episode_length_s=20.0)
d = correct_goal_distance(r["rollout"])
print(json.dumps({"envelope": ENV, "follower": FOLLOWER, "scenario": scen, "seed": seed, "trials": trials, "sr_065": float((d < 0.65).float().mean()), "ogd": round(float(d.mean()), 3), "fallen": r["fallen"], "wall_s": round(time.perf_counter() - t0), "d": sorted(round(x, 2) for x in d.tolist())}), flush=True)
