"""The force-feedback follower law, written once for torch (the controller) and CasADi (the
leader's model of its partner).

After Wang and Schwager, "Kinematic multi-robot manipulation with no communication using force
feedback" (ICRA 2016): a follower knows neither the goal nor the leader's intent; it senses how
the object moves at its own contact and moves along with it, so that its effort adds to the
leader's. Our robots are velocity-commanded through a first-order locomotion layer
(force = m_r (v_cmd - v) / tau), so "push along the sensed motion" becomes a velocity command a
little *ahead* of the sensed contact velocity:

    u_xy = L_xy * tanh(((1 + k_v) v_c + k_c n) / L_xy)
    u_w  = L_w  * tanh(((1 + k_w) w_obj) / L_w)

v_c [m/s] (2): the object's velocity at the follower's contact point, in the follower's base frame;
w_obj [rad/s]: the object's yaw rate; n (2): unit vector from the follower to the object centre
in its base frame (the follower's own o_obj direction); L: the command limits.

With the robot moving with the object (v = v_c), the tracking force is
m_r (k_v v_c + k_c n) / tau: the amplification term is Wang and Schwager's force proportional to
the sensed motion (gain m_r k_v / tau [N s/m]), the small k_c term keeps the follower pressed on
its face of the box (free contact) instead of drifting off. ``k_v < 1`` keeps the closed loop
damped: the leader's own tracking damping m_r/tau exceeds the follower's positive feedback.
The tanh keeps the command smooth (the leader's NMPC differentiates it) and inside the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class FollowerGains:
    """Gains of the force-feedback follower.

    velocity_gain k_v [-]: amplification of the sensed contact velocity (0: pure compliance);
    yaw_gain k_w [-]: amplification of the sensed object yaw rate;
    contact_speed k_c [m/s]: constant push toward the object centre;
    command_limit (vx, vy [m/s], wz [rad/s]).
    """

    velocity_gain: float = 0.6
    yaw_gain: float = 0.3
    contact_speed: float = 0.05
    command_limit: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        checks = {
            "velocity_gain": (self.velocity_gain, "in [0, 1) (>= 1 lets the follower's feedback outrun the leader's damping)"),
            "yaw_gain": (self.yaw_gain, "in [0, 1)"),
        }
        for name, (value, valid) in checks.items():
            if not (math.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"{name} must be {valid}, got {value!r}")
        if not (math.isfinite(self.contact_speed) and self.contact_speed >= 0.0):
            raise ValueError(f"contact_speed must be a finite number >= 0 [m/s], got {self.contact_speed!r}")
        if len(self.command_limit) != 3 or any(not (v > 0) for v in self.command_limit):
            raise ValueError(f"command_limit must be 3 numbers > 0, got {self.command_limit!r}")


def follower_command(gains: FollowerGains, vcx, vcy, w_obj, nx, ny, tanh):
    """Command (ux, uy [m/s], uw [rad/s]) of the follower; elementwise, any backend.

    vcx, vcy: sensed object velocity at the contact in the follower's base frame [m/s];
    w_obj: object yaw rate [rad/s]; nx, ny: unit direction follower -> object centre (base frame);
    tanh: the backend's tanh (``torch.tanh`` or ``casadi.tanh``). Shapes: anything broadcastable.
    """
    lx, ly, lw = gains.command_limit
    raw_x = (1.0 + gains.velocity_gain) * vcx + gains.contact_speed * nx
    raw_y = (1.0 + gains.velocity_gain) * vcy + gains.contact_speed * ny
    raw_w = (1.0 + gains.yaw_gain) * w_obj
    return lx * tanh(raw_x / lx), ly * tanh(raw_y / ly), lw * tanh(raw_w / lw)
