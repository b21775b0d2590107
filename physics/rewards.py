"""Reward terms of the CoLF paper, each a small Warp function returning its own value.

r_rob_i = w_i exp(-|p_i - p_obj|) (cos(theta_i) + 0.2), w = (2.5, 3.0) for (leader, follower) by default
(``EnvConfig.leader_rob_weight`` / ``follower_rob_weight`` set them),
theta_i the angle between robot i's heading and the vector from robot i to the object;
r_obj = 6 exp(-|p_obj - p_goal|); r_term = -2 for both robots of an environment in which a robot
fell or the robots collided. Distances are planar [m]. The step evaluates them for every
environment in one kernel (``physics.kernels.evaluate_step``) and returns each term separately.
"""

from __future__ import annotations

import warp as wp

ROBOT_WEIGHTS = (2.5, 3.0)
"""The paper's w_i (leader, follower), the defaults of ``EnvConfig.leader_rob_weight`` / ``follower_rob_weight``."""
OBJECT_WEIGHT = 6.0
TERMINATION_PENALTY = -2.0
HEADING_OFFSET = 0.2


@wp.func
def robot_object_reward(robot_xy: wp.vec2, robot_yaw: float, obj_xy: wp.vec2, weight: float) -> float:
    """r_rob of one robot: position [m], heading [rad], object position [m], weight w_i."""
    to_obj = obj_xy - robot_xy
    dist = wp.length(to_obj)
    cos_theta = wp.dot(wp.vec2(wp.cos(robot_yaw), wp.sin(robot_yaw)), to_obj) / wp.max(dist, 1.0e-6)
    return weight * wp.exp(-dist) * (cos_theta + HEADING_OFFSET)


@wp.func
def object_goal_reward(obj_xy: wp.vec2, goal_xy: wp.vec2) -> float:
    """r_obj from the object's and the leader's goal's positions [m]."""
    return OBJECT_WEIGHT * wp.exp(-wp.length(obj_xy - goal_xy))


@wp.func
def termination_reward(terminated: bool) -> float:
    """r_term of each robot of an environment."""
    if terminated:
        return TERMINATION_PENALTY
    return 0.0
