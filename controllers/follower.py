"""Force-feedback follower (after Wang and Schwager, ICRA 2016): no goal, no communication.

The law (documented with its gains in :mod:`controllers.follower_law`): the follower pushes along
the object's motion sensed at its own contact, F_des = clip(k_f v_c + f_c n, F_cap) and
T_des = clip(k_t w_obj, T_cap), and turns that into the velocity command that makes its
locomotion layer apply exactly F_des: u = v + tau/m (F_des + l).

Information used by the follower (robot 1) only: the box's velocity at its contact point and
the box's yaw rate (local sensing at the contact), the direction to the box centre (its o_obj),
its own base-frame velocity, its own locomotion load estimate and tilt (proprioception). Nothing about
the goal, nothing from the leader.
"""

from __future__ import annotations

import torch

from controllers.follower_law import FollowerGains, follower_gains_for, follower_push_unclipped
from controllers.sensing import contact_velocity, locomotion_load, robot_base_velocity

FOLLOWER = 1


def clip_norm(vec: torch.Tensor, cap: float) -> torch.Tensor:
    """Scale vectors [..., k] down to norm ``cap`` where longer."""
    return vec * (cap / vec.norm(dim=-1, keepdim=True).clamp_min(cap))


class ForceFeedbackFollower:
    """Batched follower law for robot 1: ``command(env) -> [N, 3]`` (vx, vy [m/s], wz [rad/s]).

    gains: :class:`FollowerGains`, or None for the robot model's defaults
    (:data:`controllers.follower_law.ROBOT_FOLLOWER_GAINS`, bound by :meth:`reset`; ``base``'s
    until then). The force-to-command gain uses the mass, yaw inertia, time constant and command
    limits of ``physics.robots.BaseRobotParams`` (what the ``base`` locomotion layer uses); the
    contact point is the robot model's front (``contact_reach``), read at :meth:`reset`.
    """

    def __init__(self, gains: FollowerGains | None = None, robot: int = FOLLOWER):
        from physics.robots import BaseRobotParams

        self._given = gains
        self.gains = gains or FollowerGains()
        self.robot = robot
        p = BaseRobotParams()
        self.mass, self.izz, self.tau = p.mass, p.inertia_diag[2], p.tau
        self.reach = p.contact_reach  # its front: where it senses the box
        self.limits = (p.max_speed, p.max_speed, p.max_yaw_rate)

    def reset(self, env) -> None:
        """Bind the robot model's default gains (unless gains were given) and its contact reach."""
        if self._given is None:
            self.gains = follower_gains_for(env.cfg.robot)
        model = getattr(env, "robot_model", None)
        if model is not None:
            self.reach = model.params.contact_reach

    def push(self, env) -> torch.Tensor:
        """Desired push wrench [N, 3] (F_x, F_y [N], T_z [N m]) in the follower's base frame."""
        v_c, w_obj, n = contact_velocity(env, self.robot, self.reach)
        fx, fy, tz = follower_push_unclipped(self.gains, v_c[:, 0], v_c[:, 1], w_obj, n[:, 0], n[:, 1])
        force = clip_norm(torch.stack([fx, fy], -1), self.gains.force_cap)
        torque = tz.clamp(-self.gains.torque_cap, self.gains.torque_cap)
        relief = self.gains.tilt_relief(env.robot_tilt[:, self.robot])  # own IMU: stop pushing while tipping
        return torch.cat([force, torque[:, None]], -1) * relief[:, None]

    def command(self, env) -> torch.Tensor:
        """Velocity command [N, 3] that makes the locomotion layer apply :meth:`push`."""
        wrench = self.push(env)
        own_velocity = robot_base_velocity(env)[:, self.robot]
        load = locomotion_load(env)[:, self.robot]
        gain = torch.tensor([self.tau / self.mass, self.tau / self.mass, self.tau / self.izz], device=wrench.device)
        command = own_velocity + gain * (wrench + load)
        limit = torch.tensor(self.limits, device=wrench.device)
        return torch.maximum(torch.minimum(command, limit), -limit)
