"""Diagnostic (not a controller of the project): where lf_mpc loses on the legged robots.

Same cell as the transfer study's (lf_mpc, legged, attached, one_goal, 20 trials, seed 0, 20 s):
  shipped      lf_mpc as registered (force-feedback follower, default gains)
  copy_leader  the follower's command replaced, once both robots push, by the leader's own
               base-frame command (a communicating follower: not the project's lf_mpc)
  f_c_30       the follower's constant contact push f_c raised from 5 N to 30 N (leader's model too)
  trot_gain    the follower's force-to-command gain tau / m of the base locomotion (0.0083 m/(N s))
               replaced by the trot's 1 / (m force_gain) = 0.039 (same law, the legs' constant)
Run from the repository root: python3 docs/results/<folder>/lf_mpc_follower_diagnostic.py
"""
import json, sys, time
import torch
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.follower_law import FollowerGains
from controllers.lf_mpc import LfMPC


class CopyLeader:
    name = "lf_mpc_copy_leader"

    def __init__(self):
        self.inner = LfMPC()

    def reset(self, env, env_ids=None):
        self.inner.reset(env, env_ids)

    def act(self, env, obs):
        a = self.inner.act(env, obs)
        pushing = (self.inner.approach.phase == 2).all(-1)
        a = a.clone()
        a[pushing, 1] = a[pushing, 0]
        return a

    def __getattr__(self, k):
        return getattr(self.__dict__["inner"], k)


def trot_gain():
    c = LfMPC()
    c.follower.tau, c.follower.mass = 1.0 / 2.0, 12.744  # gain tau / m = 1 / (m force_gain)
    return c


variants = {"trot_gain": trot_gain, "shipped": LfMPC, "copy_leader": CopyLeader, "f_c_30": lambda: LfMPC(follower_gains=FollowerGains(contact_force=30.0))}
rows = []
for name in sys.argv[1:] or variants:
    t0 = time.perf_counter()
    r = evaluate(variants[name](), "one_goal", 20, contact="attached", seed=0, record=True, robot="legged", episode_length_s=20.0)
    d = correct_goal_distance(r["rollout"])
    rows.append({"variant": name, "sr_065": float((d < 0.65).float().mean()), "ogd_mean": float(d.mean()), "fallen": r["fallen"], "wall_s": round(time.perf_counter() - t0)})
    print(json.dumps(rows[-1]), flush=True)
