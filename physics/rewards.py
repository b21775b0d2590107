"""Reward terms of the CoLF paper, each a small function returning its own tensor.

r_rob_i = w_i exp(-|p_i - p_obj|) (cos(theta_i) + 0.2), w = (2.5, 3.0) for (leader, follower),
theta_i the angle between robot i's heading and the vector from robot i to the object;
r_obj = 6 exp(-|p_obj - p_goal|); r_term = -2 for both robots of an environment in which a robot
fell or the robots collided. Distances are planar [m].
"""

from __future__ import annotations

import torch

from physics.observations import device_constant

ROBOT_WEIGHTS = (2.5, 3.0)
OBJECT_WEIGHT = 6.0
TERMINATION_PENALTY = -2.0
HEADING_OFFSET = 0.2


def robot_object_reward(robot_xy: torch.Tensor, robot_yaw: torch.Tensor, obj_xy: torch.Tensor) -> torch.Tensor:
    """r_rob [N, 2] from robot_xy [N, 2, 2], robot_yaw [N, 2], obj_xy [N, 2]."""
    to_obj = obj_xy[:, None, :] - robot_xy
    dist = to_obj.norm(dim=-1)
    heading = torch.stack([robot_yaw.cos(), robot_yaw.sin()], -1)
    cos_theta = (heading * to_obj).sum(-1) / dist.clamp_min(1e-6)
    weights = device_constant(ROBOT_WEIGHTS, str(robot_xy.device))
    return weights * torch.exp(-dist) * (cos_theta + HEADING_OFFSET)


def object_goal_reward(obj_xy: torch.Tensor, goal_xy: torch.Tensor) -> torch.Tensor:
    """r_obj [N] from obj_xy [N, 2] and goal_xy [N, 2]."""
    return OBJECT_WEIGHT * torch.exp(-(obj_xy - goal_xy).norm(dim=-1))


def termination_reward(terminated: torch.Tensor) -> torch.Tensor:
    """r_term [N, 2] from terminated [N] (bool)."""
    return (TERMINATION_PENALTY * terminated.float())[:, None].expand(-1, 2)


def total_reward(r_rob: torch.Tensor, r_obj: torch.Tensor, r_term: torch.Tensor) -> torch.Tensor:
    """Per-robot reward [N, 2] = r_rob_i + r_obj + r_term_i."""
    return r_rob + r_obj[:, None] + r_term
