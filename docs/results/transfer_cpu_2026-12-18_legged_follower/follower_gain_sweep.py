"""Sweep (a diagnostic, not a controller of the project) behind LEGGED_FOLLOWER_GAINS; see follower_gain_sweep.md.

Usage, from the repository root: SEED=k python3 <this folder>/follower_gain_sweep.py legged TRIALS SPEC [SPEC ...]
SPEC: comma-separated FollowerGains fields and the sweep-only keys tin, tout, gs, lonly, vc, axial
(follower_gain_sweep.md). Written before the per-robot gains existed: the explicit FollowerGains
given here override the robot model's defaults, so it reproduces the table as it stands.
"""
import json, sys, time, torch
from colf_mb.evaluation import correct_goal_distance, evaluate
from controllers.follower_law import FollowerGains
from controllers.lf_mpc import LfMPC
from controllers.follower import ForceFeedbackFollower, clip_norm
from controllers.sensing import contact_velocity, locomotion_load, robot_base_velocity
robot = sys.argv[1]; trials = int(sys.argv[2]); specs = sys.argv[3:]
DT = 0.02
class Filtered(ForceFeedbackFollower):
    def __init__(self, gains, tau_in, tau_out, gain_scale):
        super().__init__(gains); self.tau_in, self.tau_out, self.gs = tau_in, tau_out, gain_scale; self.lonly = False; self.usevc = False; self.state = None; self.out = None
    def command(self, env):
        wrench = self.push(env)
        if getattr(self, "axial", False):
            v_c, w_obj, n = contact_velocity(env, self.robot, self.reach)
            along = (v_c * n).sum(-1)
            f = (self.gains.force_gain * along + self.gains.contact_force).clamp(0.0, self.gains.force_cap)
            wrench = torch.cat([f[:, None] * n, wrench[:, 2:]], -1)
        x = torch.cat([robot_base_velocity(env)[:, self.robot], locomotion_load(env)[:, self.robot]], -1)
        if self.state is None or self.state.shape != x.shape: self.state = x.clone()
        a = DT / (self.tau_in + DT) if self.tau_in > 0 else 1.0
        self.state = self.state + a * (x - self.state)
        v, l = self.state[:, :3], self.state[:, 3:]
        if self.lonly: v = x[:, :3]
        if self.usevc:
            v_c, w_obj, n = contact_velocity(env, self.robot, self.reach)
            v = torch.cat([v_c, w_obj[:, None]], -1)
        gain = self.gs * torch.tensor([self.tau / self.mass, self.tau / self.mass, self.tau / self.izz])
        command = v + gain * (wrench + l)
        if self.out is None or self.out.shape != command.shape: self.out = command.clone()
        b = DT / (self.tau_out + DT) if self.tau_out > 0 else 1.0
        self.out = self.out + b * (command - self.out)
        limit = torch.tensor(self.limits)
        return torch.maximum(torch.minimum(self.out, limit), -limit)
for spec in specs:
    kw = {k: float(v) for k, v in (kv.split("=") for kv in spec.split(","))} if spec != "shipped" else {}
    ti, to, gs = kw.pop("tin", 0.0), kw.pop("tout", 0.0), kw.pop("gs", 1.0)
    lo, vc, ax = kw.pop("lonly", 0.0), kw.pop("vc", 0.0), kw.pop("axial", 0.0)
    c = LfMPC(follower_gains=FollowerGains(**kw))
    c.follower = Filtered(c.follower.gains, ti, to, gs); c.follower.lonly = bool(lo); c.follower.usevc = bool(vc); c.follower.axial = bool(ax)
    c.follower_ref = c.follower
    t0 = time.perf_counter()
    r = evaluate(c, "one_goal", trials, contact="attached", seed=int(__import__("os").environ.get("SEED", 0)), record=True, robot=robot, episode_length_s=20.0)
    d = correct_goal_distance(r["rollout"])
    print(sorted(round(x, 2) for x in d.tolist()))
    print(json.dumps({"robot": robot, "spec": spec, "sr_065": float((d < 0.65).float().mean()), "ogd": float(d.mean()), "fallen": r["fallen"], "wall_s": round(time.perf_counter() - t0)}), flush=True)
