"""Force-feedback leader-follower without a planner (``ff_leader_follower``).

The leader runs a proportional law on the box instead of an NMPC: the composite's twist command
is nu_cmd = (k_p (p* - p), k_yaw wrap(theta* - theta)) (box frame, speed capped), sent as
u_0 = J_0 nu_cmd; the follower runs the force-feedback law, as in
:class:`controllers.lf_mpc.LfMPC`. Same approach, targets and information as that
controller (the leader: box pose and twist, goal, attachment geometry); it isolates what the
NMPC's prediction adds.
"""

from __future__ import annotations

import math
import time

import numpy as np

from controllers.approach import ApproachConfig
from controllers.base import PushController
from controllers.follower import ForceFeedbackFollower
from controllers.follower_law import FollowerGains
from controllers.nmpc import SolveResult


class ProportionalPlanner:
    """Closed-form 'planner' with the NMPC's solve signature: a capped P-law on the box pose.

    position_gain [1/s], yaw_gain [1/s], max_speed [m/s], max_yaw_rate [rad/s].
    """

    def __init__(self, params, follower_gains, position_gain=1.0, yaw_gain=1.0, max_speed=0.5, max_yaw_rate=0.5):
        for name, value in (("position_gain", position_gain), ("yaw_gain", yaw_gain), ("max_speed", max_speed), ("max_yaw_rate", max_yaw_rate)):
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        self.params, self.follower_gains = params, follower_gains
        self.kp, self.kyaw, self.vmax, self.wmax = position_gain, yaw_gain, max_speed, max_yaw_rate

    def solve(self, x_init, composite_vec, follower_dir, target, twist_prev, warm_start=None) -> SolveResult:
        start = time.perf_counter()
        x = np.asarray(x_init, dtype=float)
        error = np.asarray(target[:2], dtype=float) - x[:2]
        v_world = self.kp * error
        speed = np.linalg.norm(v_world)
        if speed > self.vmax:
            v_world *= self.vmax / speed
        c, s = math.cos(x[2]), math.sin(x[2])
        yaw_error = math.atan2(math.sin(target[2] - x[2]), math.cos(target[2] - x[2]))
        twist = np.array([c * v_world[0] + s * v_world[1], -s * v_world[0] + c * v_world[1],
                          float(np.clip(self.kyaw * yaw_error, -self.wmax, self.wmax))])
        ok = bool(np.all(np.isfinite(twist)))
        return SolveResult(twist0=twist, twists=twist[None], states=x[None], success=ok, status="closed_form" if ok else "non_finite",
                           solve_ms=1e3 * (time.perf_counter() - start), iterations=0)


class ForceFeedbackLeaderFollower(PushController):
    """P-law leader + force-feedback follower (see the module docstring)."""

    name = "ff_leader_follower"

    def __init__(self, period_s: float = 0.1, follower_gains: FollowerGains | None = None, approach: ApproachConfig | None = None, **gains):
        self.gains = gains
        super().__init__("leader", period_s, approach, ForceFeedbackFollower(follower_gains))

    def make_planner(self, params):
        return ProportionalPlanner(params, self.follower.gains, **self.gains)
