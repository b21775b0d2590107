"""What the model-based controllers read from the environment, in one place (batched torch).

Every quantity is named with the robot that uses it, so each controller's information use can be
stated precisely:

- box state (pose, twist): the leader and the centralised planner (object tracking);
- box velocity at a robot's contact and the direction to the box centre: the follower
  (local sensing at its own contact);
- a robot's own base-frame velocity and locomotion load estimate: that robot only
  (proprioception: the load observer of its own locomotion layer, ``physics.robots.BaseRobot``);
- relative poses robot-in-box-frame at hand-over: the planners' attachment geometry.
"""

from __future__ import annotations

import torch

import warp as wp

from controllers.approach import to_body, wrap


def box_plan_state(env) -> torch.Tensor:
    """Planning-model state [N, 6]: box (x, y [m], yaw [rad]) and its twist in the box frame."""
    pose, vel = env.object_pose, env.object_velocity
    return torch.cat([pose, to_body(vel[:, :2], pose[:, 2]), vel[:, 2:3]], -1)


def robot_poses_in_box(env) -> torch.Tensor:
    """Robot poses [N, 2, 3] (x, y [m], yaw [rad]) in the box frame."""
    box, robots = env.object_pose, env.robot_pose
    rel = to_body(robots[..., :2] - box[:, None, :2], box[:, None, 2].expand(-1, 2))
    return torch.cat([rel, wrap(robots[..., 2] - box[:, None, 2])[..., None]], -1)


def robot_base_velocity(env) -> torch.Tensor:
    """Each robot's own velocity [N, 2, 3] (vx, vy [m/s] base frame, wz [rad/s])."""
    vel, yaw = env.robot_velocity, env.robot_pose[..., 2]
    return torch.cat([to_body(vel[..., :2], yaw), vel[..., 2:3]], -1)


def locomotion_load(env) -> torch.Tensor:
    """Each robot's own load estimate [N, 2, 3] (l_x, l_y [N] base frame, l_z [N m]).

    Read from the locomotion layer's disturbance observer (``env.robot_model.load``, world frame).
    Raises if the robot model has no such observer (the follower's force loop needs it).
    """
    load = getattr(env.robot_model, "load", None)
    if load is None:
        raise AttributeError(
            f"robot model {type(env.robot_model).__name__} exposes no locomotion load estimate ('load'); "
            "the force-feedback follower needs it"
        )
    world = wp.to_torch(load).view(env.num_envs, 2, 3)
    yaw = env.robot_pose[..., 2]
    return torch.cat([to_body(world[..., :2], yaw), world[..., 2:3]], -1)


def contact_velocity(env, robot: int, reach: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """What robot ``robot`` senses of the box at its contact, in its base frame.

    The contact point is the robot's front, ``reach`` [m] ahead of its base. Returns
    (v_c [N, 2] box velocity at that point [m/s], w_obj [N] box yaw rate [rad/s],
    n [N, 2] unit direction robot -> box centre).
    """
    box_pose, box_vel = env.object_pose, env.object_velocity
    pose = env.robot_pose[:, robot]
    front = pose[:, :2] + reach * torch.stack([pose[:, 2].cos(), pose[:, 2].sin()], -1)
    r = front - box_pose[:, :2]
    w = box_vel[:, 2]
    v_world = box_vel[:, :2] + torch.stack([-w * r[:, 1], w * r[:, 0]], -1)
    to_centre = box_pose[:, :2] - pose[:, :2]
    n = to_body(to_centre, pose[:, 2])
    n = n / n.norm(dim=-1, keepdim=True).clamp_min(1e-6)
    return to_body(v_world, pose[:, 2]), w, n
