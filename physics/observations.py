"""Observations of the CoLF paper, computed by one Warp kernel from the batched state.

Per robot i, in its own base frame (x forward, y left, yaw only for planar vectors):

| name   | size | content                                                                          | unit        |
|--------|------|----------------------------------------------------------------------------------|-------------|
| o_obj  | 2    | object position relative to the robot                                            | m           |
| o_goal | 2    | goal position (landmark ``goal_index[:, i]``) relative to the robot              | m           |
| o_rest | 9    | linear velocity in the base frame (3), gravity direction in the base frame (3),   | m/s, -, m,  |
|        |      | other robot's relative planar position (2) and relative yaw (1)                  | rad         |

Groups: ``leader`` = [o_obj, o_goal, o_rest] of robot 0 (13); ``follower`` = [o_obj, o_rest] of
robot 1 (11, no goal information); ``follower_motion`` (13) = ``follower`` then the object's planar
velocity (vx, vy) [m/s] in robot 1's base frame (the box's motion, still no goal information; the
follower of the ``colf_motion`` method); ``symmetric`` [N, 2, 13] = [o_obj, o_goal, o_rest] per robot;
``critic`` (20) = world-frame global state: per robot x, y, cos(yaw), sin(yaw) (8), per robot
vx, vy, wz (6), object x, y, cos(yaw), sin(yaw) (4), leader's goal x, y (2); ``critic_aac`` (23) =
critic plus object vx, vy [m/s] and wz [rad/s].

The kernel :func:`observe_envs` writes every group in one launch (one thread per environment and robot), so
that the CUDA graph of the step holds one node for the observations instead of about a hundred small
torch kernels. The torch helpers below serve the code outside the step (perception, properties).
"""

from __future__ import annotations

import functools

import torch
import warp as wp

OBS_DIMS = {"leader": 13, "follower": 11, "follower_motion": 13, "symmetric": 13, "critic": 20, "critic_aac": 23}
GROUP_SHAPES = {"symmetric": (2, 13), "follower": (11,), "follower_motion": (13,), "critic": (20,), "critic_aac": (23,)}
"""Per-environment shapes of the groups that :func:`observe_envs` writes, in its argument order (``leader``
is a view of ``symmetric``)."""
EXTENDS = {"follower_motion": "follower"}
"""Groups whose first entries are another group's, in the same order: ``EXTENDS[a] = b`` means
``obs[a][:, :OBS_DIMS[b]] == obs[b]``. A network trained on b can start one on a with the extra inputs'
weights at zero (:func:`rl.checkpoint.widen_inputs`)."""

BOX, ROBOT0, LANDMARK0 = 0, 1, 3
"""Body slots within a world: box, robot 0, robot 1, then the landmarks."""


@functools.lru_cache(maxsize=64)
def device_constant(values: tuple, device: str) -> torch.Tensor:
    """A float32 constant on ``device``, made once: a fresh ``torch.tensor(..., device="cuda")`` in
    the step would be a blocking host-to-device copy every step."""
    return torch.tensor(values, dtype=torch.float32, device=device)


def rotate_to_frame(vec_xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """Express planar world vectors [..., 2] in frames of heading ``yaw`` [...]."""
    c, s = yaw.cos(), yaw.sin()
    x, y = vec_xy[..., 0], vec_xy[..., 1]
    return torch.stack([c * x + s * y, -s * x + c * y], -1)


def yaw_from_quat(q: torch.Tensor) -> torch.Tensor:
    """Heading [rad] of quaternions [..., 4] (x, y, z, w)."""
    x, y, z, w = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


# ---------------------------------------------------------------------------------- Warp functions
@wp.func
def yaw_of(q: wp.quat) -> float:
    """Heading [rad] of a quaternion (x, y, z, w)."""
    return wp.atan2(2.0 * (q[3] * q[2] + q[0] * q[1]), 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2]))


@wp.func
def to_frame(v: wp.vec2, yaw: float) -> wp.vec2:
    """A planar world vector [m] expressed in the frame of heading ``yaw`` [rad]."""
    c = wp.cos(yaw)
    s = wp.sin(yaw)
    return wp.vec2(c * v[0] + s * v[1], -s * v[0] + c * v[1])


@wp.func
def wrap_to_pi(a: float) -> float:
    """Angle [rad] wrapped to [-pi, pi)."""
    two_pi = 2.0 * wp.pi
    r = wp.mod(a + wp.pi, two_pi)
    if r < 0.0:
        r += two_pi
    return r - wp.pi


@wp.func
def planar(p: wp.vec3) -> wp.vec2:
    return wp.vec2(p[0], p[1])


@wp.func
def goal_of(goal_pos: wp.array2d[wp.vec2], goal_index: wp.array2d[wp.int64], env: int, robot: int) -> wp.vec2:
    """Landmark position [m] that robot ``robot``'s o_goal refers to."""
    return goal_pos[env, int(goal_index[env, robot])]


@wp.func
def write_critic_pair(critic: wp.array2d[wp.float32], critic_aac: wp.array2d[wp.float32], env: int, k: int, value: float):
    """Critic entry ``k`` of ``env``, which critic_aac repeats (its first 20 entries are the critic's)."""
    critic[env, k] = value
    critic_aac[env, k] = value


@wp.func
def write_follower_row(out: wp.array2d[wp.float32], env: int, o_obj: wp.vec2, v_base: wp.vec3, g_base: wp.vec3,
                       other_rel: wp.vec2, other_yaw: float):
    """The follower's 11 entries [o_obj, o_rest] into row ``env`` of ``out`` (follower or follower_motion)."""
    out[env, 0] = o_obj[0]
    out[env, 1] = o_obj[1]
    for k in range(3):
        out[env, 2 + k] = v_base[k]
        out[env, 5 + k] = g_base[k]
    out[env, 8] = other_rel[0]
    out[env, 9] = other_rel[1]
    out[env, 10] = other_yaw


@wp.kernel
def observe_envs(
    body_q: wp.array2d[wp.transform],
    body_qd: wp.array2d[wp.spatial_vector],
    goal_pos: wp.array2d[wp.vec2],
    goal_index: wp.array2d[wp.int64],
    symmetric: wp.array3d[wp.float32],
    follower: wp.array2d[wp.float32],
    follower_motion: wp.array2d[wp.float32],
    critic: wp.array2d[wp.float32],
    critic_aac: wp.array2d[wp.float32],
):
    """Observation groups (module table) of every environment; one thread per (environment, robot).

    body_q [N, B] poses, body_qd [N, B] (linear [m/s], angular [rad/s]) world-frame velocities,
    goal_pos [N, G] landmark positions [m], goal_index [N, 2] the landmark each robot refers to.
    Outputs: symmetric [N, 2, 13], follower [N, 11], follower_motion [N, 13], critic [N, 20], critic_aac [N, 23]. Robot i's
    thread writes its own entries; robot 0's also writes the object's and the goal's. Every value
    is written from registers (no read-back of the outputs): at 65,536 environments one thread
    per environment left most of the GPU idle behind 80 strided stores each.
    """
    env, i = wp.tid()
    obj_xy = planar(wp.transform_get_translation(body_q[env, BOX]))
    X = body_q[env, ROBOT0 + i]
    other = body_q[env, ROBOT0 + 1 - i]
    q = wp.transform_get_rotation(X)
    xy = planar(wp.transform_get_translation(X))
    yaw = yaw_of(q)
    o_obj = to_frame(obj_xy - xy, yaw)
    o_goal = to_frame(goal_of(goal_pos, goal_index, env, i) - xy, yaw)
    qd = body_qd[env, ROBOT0 + i]
    v_base = wp.quat_rotate_inv(q, wp.spatial_top(qd))
    g_base = wp.quat_rotate_inv(q, wp.vec3(0.0, 0.0, -1.0))
    other_rel = to_frame(planar(wp.transform_get_translation(other)) - xy, yaw)
    other_yaw = wrap_to_pi(yaw_of(wp.transform_get_rotation(other)) - yaw)
    symmetric[env, i, 0] = o_obj[0]
    symmetric[env, i, 1] = o_obj[1]
    symmetric[env, i, 2] = o_goal[0]
    symmetric[env, i, 3] = o_goal[1]
    for k in range(3):
        symmetric[env, i, 4 + k] = v_base[k]
        symmetric[env, i, 7 + k] = g_base[k]
    symmetric[env, i, 10] = other_rel[0]
    symmetric[env, i, 11] = other_rel[1]
    symmetric[env, i, 12] = other_yaw
    if i == 1:  # the follower's groups leave out o_goal
        write_follower_row(follower, env, o_obj, v_base, g_base, other_rel, other_yaw)
        write_follower_row(follower_motion, env, o_obj, v_base, g_base, other_rel, other_yaw)
        box_v = to_frame(planar(wp.spatial_top(body_qd[env, BOX])), yaw)
        follower_motion[env, 11] = box_v[0]
        follower_motion[env, 12] = box_v[1]
    # critic: per robot x, y, cos(yaw), sin(yaw), then per robot vx, vy, wz
    write_critic_pair(critic, critic_aac, env, 4 * i + 0, xy[0])
    write_critic_pair(critic, critic_aac, env, 4 * i + 1, xy[1])
    write_critic_pair(critic, critic_aac, env, 4 * i + 2, wp.cos(yaw))
    write_critic_pair(critic, critic_aac, env, 4 * i + 3, wp.sin(yaw))
    write_critic_pair(critic, critic_aac, env, 8 + 3 * i + 0, qd[0])
    write_critic_pair(critic, critic_aac, env, 8 + 3 * i + 1, qd[1])
    write_critic_pair(critic, critic_aac, env, 8 + 3 * i + 2, qd[5])
    if i == 1:
        return
    obj_yaw = yaw_of(wp.transform_get_rotation(body_q[env, BOX]))
    goal = goal_of(goal_pos, goal_index, env, 0)
    write_critic_pair(critic, critic_aac, env, 14, obj_xy[0])
    write_critic_pair(critic, critic_aac, env, 15, obj_xy[1])
    write_critic_pair(critic, critic_aac, env, 16, wp.cos(obj_yaw))
    write_critic_pair(critic, critic_aac, env, 17, wp.sin(obj_yaw))
    write_critic_pair(critic, critic_aac, env, 18, goal[0])
    write_critic_pair(critic, critic_aac, env, 19, goal[1])
    box_qd = body_qd[env, BOX]
    critic_aac[env, 20] = box_qd[0]
    critic_aac[env, 21] = box_qd[1]
    critic_aac[env, 22] = box_qd[5]


def groups_from_buffers(buffers: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The observation dict (module table) from the tensors :func:`observe_envs` wrote."""
    b = buffers
    return {"leader": b["symmetric"][:, 0], "follower": b["follower"], "follower_motion": b["follower_motion"],
            "symmetric": b["symmetric"], "critic": b["critic"], "critic_aac": b["critic_aac"]}
