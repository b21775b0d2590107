"""The force-feedback follower: its law by hand, and its behaviour beside a box moved by the leader."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from controllers.follower import ForceFeedbackFollower
from controllers.follower_law import FollowerGains, follower_push_unclipped
from tests.helpers import make_env, place


def test_push_law_by_hand():
    g = FollowerGains(force_gain=60.0, contact_force=5.0, force_cap=60.0, torque_gain=5.0, torque_cap=8.0)
    fx, fy, tz = follower_push_unclipped(g, 0.4, -0.1, 0.2, 0.6, 0.8)
    assert (fx, fy, tz) == pytest.approx((60 * 0.4 + 5 * 0.6, 60 * -0.1 + 5 * 0.8, 1.0))


def test_gain_validation_lists_valid_names():
    with pytest.raises(ValueError, match="force_cap must be a finite number > 0"):
        FollowerGains(force_cap=0.0)
    with pytest.raises(ValueError, match="valid:.*force_gain"):
        FollowerGains.create(gain=1.0)


def test_tilt_relief_by_hand():
    """The push scale: 1 up to relief_tilt_start, 0 from relief_tilt_end, linear between; off (1) at
    the base gains; bad bounds refused with both values."""
    g = FollowerGains(relief_tilt_start=0.1, relief_tilt_end=0.3)
    scale = g.tilt_relief(torch.tensor([0.0, 0.1, 0.2, 0.25, 0.3, 0.6]))
    np.testing.assert_allclose(scale.numpy(), [1.0, 1.0, 0.5, 0.25, 0.0, 0.0], atol=1e-6)
    assert torch.equal(FollowerGains().tilt_relief(torch.tensor([0.0, 1.0])), torch.ones(2))
    with pytest.raises(ValueError, match="relief_tilt_start < relief_tilt_end <= pi/2 .*got 0.3 and 0.1"):
        FollowerGains(relief_tilt_start=0.3, relief_tilt_end=0.1)


def test_a_tipping_follower_stops_pushing():
    """The follower's push on the legged robot, from the same box state, with its IMU tilt read as
    0, midway through the legged relief band and past it: full, half and no push."""
    from controllers.follower_law import LEGGED_FOLLOWER_GAINS as g

    env = make_env(robot="legged", scenario="one_goal", contact="attached")
    env.reset()
    follower = ForceFeedbackFollower()
    follower.reset(env)

    class Tilted:  # the environment, with robot 1's tilt replaced
        def __init__(self, tilt):
            self.tilt = tilt

        def __getattr__(self, name):
            return getattr(env, name)

        @property
        def robot_tilt(self):
            t = env.robot_tilt.clone()
            t[:, 1] = self.tilt
            return t

    full = follower.push(Tilted(0.0))
    assert float(full[0, :2].norm()) == pytest.approx(g.contact_force, rel=0.05)  # at rest: the contact push
    half = follower.push(Tilted(0.5 * (g.relief_tilt_start + g.relief_tilt_end)))
    torch.testing.assert_close(half, 0.5 * full)
    assert torch.equal(follower.push(Tilted(g.relief_tilt_end + 0.01)), torch.zeros_like(full))


def _command_world(env, follower) -> np.ndarray:
    cmd = follower.command(env)[0]
    yaw = float(env.robot_pose[0, 1, 2])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([c * cmd[0] - s * cmd[1], s * cmd[0] + c * cmd[1]])


def _angle_deg(a: np.ndarray, b: np.ndarray) -> float:
    return math.degrees(math.acos(np.clip(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)), -1, 1)))


def test_follower_turns_toward_the_box_motion():
    """The leader pushes the box along +x; the follower, on the box's +y side facing it (-y),
    first presses into the box (-y) and then turns its command toward the box's motion (+x)."""
    env = make_env(contact="free", scenario="one_goal")
    env.reset()
    follower = ForceFeedbackFollower()
    place(env, [0.0, 0.0, 0.0], [[-0.5955, 0.0, 0.0], [0.0, 0.5955, -math.pi / 2]], goal=[[5.0, 0.0]])
    first = _command_world(env, follower)
    assert first[1] < 0 and abs(first[0]) < 1e-3  # at rest: only the contact push, into the box
    angles = []
    for _ in range(60):  # 1.2 s: the leader pushes at 0.4 m/s, the follower runs its law
        action = torch.zeros(1, 2, 3)
        action[0, 0, 0] = 0.4
        action[0, 1] = follower.command(env)[0]
        _, _, terminated, _, _ = env.step(action)
        assert not terminated.any()
        angles.append(_angle_deg(_command_world(env, follower), env.object_velocity[0, :2].numpy().astype(float)))
    box_speed = float(env.object_velocity[0, :2].norm())
    assert box_speed > 0.2  # the leader moved the box
    final = _command_world(env, follower)
    assert final[0] > 0.2  # the follower now moves along +x with the box
    assert angles[-1] < 20.0 < angles[2]  # its command turned toward the box's motion


def test_follower_gains_follow_the_robot_model_unless_given():
    """Gains=None binds the robot model's defaults at reset, for the follower and for the leader's
    model of it (the NMPC is built per gains), and the leader's yaw weights; explicit gains and
    options are kept; an unknown model is refused."""
    from controllers.follower_law import LEGGED_FOLLOWER_GAINS, follower_gains_for
    from controllers.lf_mpc import LfMPC

    assert follower_gains_for("base") == FollowerGains()
    assert follower_gains_for("legged") == LEGGED_FOLLOWER_GAINS != FollowerGains()
    with pytest.raises(ValueError, match=r"robot model 'wheeled'.*valid: \['base', 'legged'\]"):
        follower_gains_for("wheeled")
    env = make_env(robot="legged", scenario="one_goal", contact="attached")
    controller, given = LfMPC(), LfMPC(follower_gains=FollowerGains(contact_force=7.0))
    for c in (controller, given):
        c.reset(env)
    assert controller.follower.gains == LEGGED_FOLLOWER_GAINS
    assert controller.follower.reach == pytest.approx(env.robot_model.params.contact_reach)
    assert controller.planner_for(env, 0).follower_gains == LEGGED_FOLLOWER_GAINS
    assert given.follower.gains.contact_force == 7.0 and given.planner_for(env, 0).follower_gains.contact_force == 7.0
    # the leader NMPC's yaw weights follow the robot model too, under any given in options
    assert (controller.options.w_yaw, controller.options.terminal_yaw) == (4.0, 20.0)
    assert controller.planner_for(env, 0).options.terminal_yaw == 20.0
    explicit = LfMPC(options={"w_yaw": 2.0})
    explicit.reset(env)
    assert (explicit.options.w_yaw, explicit.options.terminal_yaw) == (2.0, 20.0)
    base = make_env(scenario="one_goal", contact="attached")
    controller.reset(base)
    assert controller.follower.gains == FollowerGains() and controller.planner_for(base, 0).follower_gains == FollowerGains()
    assert (controller.options.w_yaw, controller.options.terminal_yaw) == (1.0, 5.0)
    assert controller.planner_for(base, 0).options.terminal_yaw == 5.0


def test_lf_mpc_moves_the_box_on_legs_in_attached_contact():
    """lf_mpc on the legged robots, attached contact, two seeded one-goal episodes of 20 s: with the
    legged follower gains the composite ends at the NMPC's stand-off (measured 0.598 and 0.605 m from
    the goal after starting 1.77 and 1.68 m away; 0.60 and 0.62 before the tilt relief); with the
    base gains the same two ended at 0.80 and 1.06 m (the follower pushed only once the box moved;
    docs/results.md, "transfer")."""
    from colf_mb.evaluation import correct_goal_distance, evaluate
    from controllers.lf_mpc import LfMPC

    r = evaluate(LfMPC(), "one_goal", 2, contact="attached", seed=0, record=True, robot="legged", episode_length_s=20.0)
    start = (r["rollout"].object_traj[0, :, :2] - r["rollout"].goal_pos[:, 0, :2]).norm(dim=-1)
    final = correct_goal_distance(r["rollout"])
    assert r["fallen"] == 0.0
    assert bool((start - final > 0.8).all()) and bool((final < 0.7).all()), (start, final)
