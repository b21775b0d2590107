"""Observations of the CoLF paper, computed in torch from the batched state.

Per robot i, in its own base frame (x forward, y left, yaw only for planar vectors):

| name   | size | content                                                                          | unit        |
|--------|------|----------------------------------------------------------------------------------|-------------|
| o_obj  | 2    | object position relative to the robot                                            | m           |
| o_goal | 2    | goal position (landmark ``goal_index[:, i]``) relative to the robot              | m           |
| o_rest | 9    | linear velocity in the base frame (3), gravity direction in the base frame (3),   | m/s, -, m,  |
|        |      | other robot's relative planar position (2) and relative yaw (1)                  | rad         |

Groups: ``leader`` = [o_obj, o_goal, o_rest] of robot 0 (13); ``follower`` = [o_obj, o_rest] of
robot 1 (11, no goal information); ``symmetric`` [N, 2, 13] = [o_obj, o_goal, o_rest] per robot;
``critic`` (20) = world-frame global state: per robot x, y, cos(yaw), sin(yaw) (8), per robot
vx, vy, wz (6), object x, y, cos(yaw), sin(yaw) (4), leader's goal x, y (2); ``critic_aac`` (23) =
critic plus object vx, vy [m/s] and wz [rad/s].
"""

from __future__ import annotations

import functools
import math

import torch

OBS_DIMS = {"leader": 13, "follower": 11, "symmetric": 13, "critic": 20, "critic_aac": 23}


@functools.lru_cache(maxsize=64)
def device_constant(values: tuple, device: str) -> torch.Tensor:
    """A float32 constant on ``device``, made once: a fresh ``torch.tensor(..., device="cuda")`` in
    the step would be a blocking host-to-device copy every step."""
    return torch.tensor(values, dtype=torch.float32, device=device)


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Wrap angles [rad] to [-pi, pi)."""
    return torch.remainder(a + math.pi, 2 * math.pi) - math.pi


def rotate_to_frame(vec_xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Express planar world vectors [..., 2] in frames of heading ``yaw`` [...]."""
    c, s = yaw.cos(), yaw.sin()
    x, y = vec_xy[..., 0], vec_xy[..., 1]
    return torch.stack([c * x + s * y, -s * x + c * y], -1)


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """Rotate world vectors v [..., 3] into body frames of quaternions q [..., 4] (x, y, z, w)."""
    xyz, w = q[..., :3], q[..., 3:4]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v - w * t + torch.cross(xyz, t, dim=-1)


def body_up_in_base(q: torch.Tensor) -> torch.Tensor:
    """World z axis expressed in body frames of quaternions q [..., 4] (x, y, z, w): R^T e_z."""
    x, y, z, w = q.unbind(-1)
    return torch.stack([2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)], -1)


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading [rad] of quaternions [..., 4] (x, y, z, w)."""
    x, y, z, w = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def robot_observations(
    robot_xy: torch.Tensor,
    robot_yaw: torch.Tensor,
    robot_quat: torch.Tensor,
    robot_lin_vel: torch.Tensor,
    obj_xy: torch.Tensor,
    goal_xy: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-robot (o_obj, o_goal, o_rest), shapes [N, 2, 2], [N, 2, 2], [N, 2, 9].

    robot_xy [N, 2, 2] m, robot_yaw [N, 2] rad, robot_quat [N, 2, 4], robot_lin_vel [N, 2, 3] m/s
    (world), obj_xy [N, 2] m, goal_xy [N, 2, 2] m (the landmark each robot refers to).
    """
    o_obj = rotate_to_frame(obj_xy[:, None, :] - robot_xy, robot_yaw)
    o_goal = rotate_to_frame(goal_xy - robot_xy, robot_yaw)
    v_base = quat_rotate_inverse(robot_quat, robot_lin_vel)
    g_base = -body_up_in_base(robot_quat)
    other_xy = robot_xy.flip(1)
    other_rel = rotate_to_frame(other_xy - robot_xy, robot_yaw)
    other_yaw = wrap_angle(robot_yaw.flip(1) - robot_yaw)[..., None]
    o_rest = torch.cat([v_base, g_base, other_rel, other_yaw], -1)
    return o_obj, o_goal, o_rest


def observation_groups(
    o_obj: torch.Tensor,
    o_goal: torch.Tensor,
    o_rest: torch.Tensor,
    robot_xy: torch.Tensor,
    robot_yaw: torch.Tensor,
    robot_vel: torch.Tensor,
    obj_xy: torch.Tensor,
    obj_yaw: torch.Tensor,
    obj_vel: torch.Tensor,
    leader_goal_xy: torch.Tensor,
) -> dict[str, torch.Tensor]:
    """Assemble the observation groups (see the module table). robot_vel [N, 2, 3] and obj_vel
    [N, 3] are world-frame (vx, vy, wz)."""
    symmetric = torch.cat([o_obj, o_goal, o_rest], -1)
    n = robot_xy.shape[0]
    robot_pose = torch.cat([robot_xy, robot_yaw.cos()[..., None], robot_yaw.sin()[..., None]], -1).reshape(n, 8)
    critic = torch.cat(
        [robot_pose, robot_vel.reshape(n, 6), obj_xy, obj_yaw.cos()[:, None], obj_yaw.sin()[:, None], leader_goal_xy], -1
    )
    return {
        "leader": symmetric[:, 0],
        "follower": torch.cat([o_obj[:, 1], o_rest[:, 1]], -1),
        "symmetric": symmetric,
        "critic": critic,
        "critic_aac": torch.cat([critic, obj_vel], -1),
    }
