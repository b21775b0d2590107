"""Physics of the scene against closed-form results."""

import math

import pytest
import torch

from helpers import FAR, make_env, place, run
from physics.robots import BaseRobotParams

G = 9.81
HALF_BOX = 0.295
ROBOT_HALF_LENGTH = 0.30
IDLE = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]


def long_episode(**kw):
    return make_env(episode_length_s=100.0, **kw)


@pytest.mark.parametrize("mu", [0.3, 0.8])
def test_sliding_box_decelerates_at_mu_g_and_stops_at_v2_over_2mug(mu):
    env = long_episode(box_friction=mu, robot_box_friction=0.5)
    place(env, [0.0, 0.0, 0.0], [[-FAR, FAR, 0.0], [-FAR, -FAR, 0.0]])
    v0 = 1.0
    env.body_qd[:, 0, 0] = v0
    t_stop = v0 / (mu * G)
    steps = int(round(0.5 * t_stop / env.dt))
    run(env, IDLE, steps)
    decel = (v0 - env.object_velocity[0, 0].item()) / (steps * env.dt)
    assert decel == pytest.approx(mu * G, rel=0.10)
    run(env, IDLE, int(2 * t_stop / env.dt) + 25)
    assert abs(env.object_velocity[0, 0].item()) < 0.01
    assert env.object_pose[0, 0].item() == pytest.approx(v0**2 / (2 * mu * G), rel=0.10)


def test_robot_tracks_constant_command_with_first_order_lag():
    env = long_episode()
    tau = BaseRobotParams().tau
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.5], [-FAR, -FAR, 0.0]])
    cmd = [[0.6, -0.3, 0.4], IDLE[1]]
    steps_tau = int(round(tau / env.dt))
    run(env, cmd, steps_tau)
    # velocity in the base frame after one time constant: (1 - 1/e) of the command
    yaw = env.robot_pose[0, 0, 2]
    v = env.robot_velocity[0, 0]
    vx_b = math.cos(yaw) * v[0] + math.sin(yaw) * v[1]
    vy_b = -math.sin(yaw) * v[0] + math.cos(yaw) * v[1]
    frac = 1 - math.exp(-1)
    assert vx_b.item() == pytest.approx(0.6 * frac, rel=0.12)
    assert v[2].item() == pytest.approx(0.4 * frac, rel=0.12)
    run(env, cmd, 50)
    yaw = env.robot_pose[0, 0, 2]
    v = env.robot_velocity[0, 0]
    assert (math.cos(yaw) * v[0] + math.sin(yaw) * v[1]).item() == pytest.approx(0.6, abs=0.03)
    assert (-math.sin(yaw) * v[0] + math.cos(yaw) * v[1]).item() == pytest.approx(-0.3, abs=0.03)
    assert v[2].item() == pytest.approx(0.4, abs=0.03)
    assert vy_b.item() == pytest.approx(-0.3 * frac, rel=0.2)


def _shaped(target, steps, dt, tau=0.15, envelope=(0.8, 0.3, 0.8), limits=(2.0, 2.0, 4.0)):
    """The trot's command shaping in closed form (physics.legged.LeggedRobotParams), from rest, per substep dt."""
    reach = math.sqrt(sum((t / e) ** 2 for t, e in zip(target, envelope)))
    goal = [t / reach for t in target] if reach > 1.0 else list(target)
    c = [0.0, 0.0, 0.0]
    for _ in range(steps):
        c = [ck + max(-lim * dt, min(lim * dt, (g - ck) * min(dt / tau, 1.0))) for ck, g, lim in zip(c, goal, limits)]
    return c


def test_trot_command_shaping_on_base_ramps_to_the_envelope_and_the_robot_follows():
    """EnvConfig(command_shaping='trot'): a held command is scaled onto the trot's envelope, filtered with
    0.15 s and its change bounded by 2 m/s^2 (4 rad/s^2), per substep, as the trot does; the robot tracks
    the shaped command, not the raw one. Robot 0 holds the corner (1, 1, 1), robot 1 full speed ahead
    (1, 0, 0), whose first 0.25 s are the 2 m/s^2 ramp."""
    cmd = [[1.0, 1.0, 1.0], [1.0, 0.0, 0.0]]
    env = long_episode(command_shaping="trot")
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, -FAR, 0.0]])
    substeps, sub_dt = env.cfg.substeps, env.sim_dt
    shaped = env.robot_model._drive_views[3]
    done = 0
    for steps in (1, 10, 100):
        run(env, cmd, steps - done)
        done = steps
        for i in range(2):
            assert shaped[i].tolist() == pytest.approx(_shaped(cmd[i], steps * substeps, sub_dt), abs=2e-5)
        if steps == 1:
            assert shaped[1, 0].item() == pytest.approx(substeps * 2.0 * sub_dt, abs=1e-6)  # the 2 m/s^2 bound
    reach = math.sqrt(1 / 0.8**2 + 1 / 0.3**2 + 1 / 0.8**2)
    assert shaped[0].tolist() == pytest.approx([1 / reach] * 3, abs=1e-4)  # on the envelope after 2 s
    assert shaped[1].tolist() == pytest.approx([0.8, 0.0, 0.0], abs=1e-4)
    for i, expected in ((0, [1 / reach] * 3), (1, [0.8, 0.0, 0.0])):
        v, yaw = env.robot_velocity[0, i], env.robot_pose[0, i, 2]
        vx_b = (math.cos(yaw) * v[0] + math.sin(yaw) * v[1]).item()
        vy_b = (-math.sin(yaw) * v[0] + math.cos(yaw) * v[1]).item()
        assert [vx_b, vy_b, v[2].item()] == pytest.approx(expected, abs=0.02)
    # without shaping the same commands are tracked at the action limits (1 m/s, 1 rad/s)
    env = long_episode()
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, -FAR, 0.0]])
    run(env, cmd, 100)
    assert env.robot_velocity[0, 0, 2].item() == pytest.approx(1.0, abs=0.03)
    assert env.robot_velocity[0, 1, 0].item() == pytest.approx(1.0, abs=0.03)
    assert env.robot_model._drive_views[3].abs().max().item() == 0.0


def test_command_shaping_restarts_from_rest_at_reset():
    env = long_episode(command_shaping="trot")
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, -FAR, 0.0]])
    run(env, [[0.5, 0.0, 0.0], IDLE[1]], 20)
    assert env.robot_model._drive_views[3][0, 0].item() > 0.3
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, -FAR, 0.0]])
    assert env.robot_model._drive_views[3].abs().max().item() == 0.0


def behind_box(gap=0.005):
    """Robot 0 behind the box facing +x, nose at ``gap`` [m] from the box face; robot 1 parked."""
    return [[-(HALF_BOX + ROBOT_HALF_LENGTH + gap), 0.0, 0.0], [-FAR, FAR, 0.0]]


def test_robot_pushing_straight_moves_the_box_forward():
    env = long_episode()
    place(env, [0.0, 0.0, 0.0], behind_box())
    run(env, [[0.5, 0.0, 0.0], IDLE[1]], 100)
    pose = env.object_pose[0]
    assert pose[0].item() > 0.6  # 2 s at up to 0.5 m/s
    assert abs(pose[1].item()) < 0.05 and abs(pose[2].item()) < 0.1


@pytest.mark.parametrize("compensation", [True, False])
def test_pushing_speed_with_and_without_load_compensation(compensation):
    """A robot pushing a 4 kg box (mu 0.5) at a 0.5 m/s command: with the load observer's estimate cancelled
    it keeps 0.5 m/s; without (EnvConfig.base_load_compensation=False) the drive's force m (v_cmd - v) / tau
    balances the box's friction, v = v_cmd - mu m_box g tau / m."""
    env = long_episode(box_mass=4.0, box_friction=0.5, base_load_compensation=compensation)
    place(env, [0.0, 0.0, 0.0], behind_box())
    poses = run(env, [[0.5, 0.0, 0.0], IDLE[1]], 150)
    v = (poses[-1, 0, 0] - poses[-51, 0, 0]).item() / (50 * env.dt)  # the last second
    p = BaseRobotParams()
    expected = 0.5 if compensation else 0.5 - 0.5 * 4.0 * G * p.tau / p.mass
    assert v == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("contact, follows", [("free", False), ("attached", True)])
def test_backing_away_leaves_the_box_in_free_mode_and_drags_it_when_attached(contact, follows):
    env = long_episode(contact=contact)
    place(env, [0.0, 0.0, 0.0], behind_box())
    run(env, [[0.5, 0.0, 0.0], IDLE[1]], 50)
    assert env.box_contact[0, 0] or env.latched[0, 0]
    x_before = env.object_pose[0, 0].item()
    run(env, [[-0.5, 0.0, 0.0], IDLE[1]], 75)
    moved_back = x_before - env.object_pose[0, 0].item()
    if follows:
        assert env.latched[0, 0]
        assert moved_back > 0.4
    else:
        assert not env.latched[0, 0]
        assert moved_back < 0.03


def test_attachment_holds_under_full_traction():
    """Two latched robots on opposite faces pull apart at full command: the joint must hold."""
    env = long_episode(contact="attached")
    gap = 0.005
    x = HALF_BOX + ROBOT_HALF_LENGTH + gap
    place(env, [0.0, 0.0, 0.0], [[-x, 0.0, 0.0], [x, 0.0, math.pi]])
    assert env.latched.all(), "robots placed touching the box must start joined"
    rel0 = env.robot_pose[0] - env.object_pose[0]
    run(env, [[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]], 100)
    rel1 = env.robot_pose[0] - env.object_pose[0]
    assert torch.allclose(rel0[:, :2], rel1[:, :2], atol=0.01)
    # and the pair holds when one robot yaws hard
    run(env, [[0.0, 0.0, 1.0], [0.0, 0.0, 0.0]], 50)
    rel2 = env.robot_pose[0] - env.object_pose[0]
    assert torch.allclose(rel0[:, :2], rel2[:, :2], atol=0.02)


@pytest.mark.parametrize("mass", [5.0, 11.0, 20.0])
def test_two_latched_robots_push_and_turn_the_box_stably(mass):
    """Both robots joined side by side behind the box drive it forward and turn it: the coupled
    system stays stable for every box mass of the studies and the joints hold."""
    env = long_episode(contact="attached")
    env.set_box_params(mass=mass)
    x = HALF_BOX + ROBOT_HALF_LENGTH + 0.005
    place(env, [0.0, 0.0, 0.0], [[-x, 0.2, 0.0], [-x, -0.2, 0.0]])
    assert env.latched.all()
    rel0 = env.robot_pose[0] - env.object_pose[0]
    for k in range(100):
        cmd = [[0.5, 0.0, 0.2], [0.5, 0.0, 0.2]] if k < 50 else [[0.3, 0.2, 0.5], [0.3, 0.2, 0.5]]
        _, _, terminated, _, _ = env.step(torch.tensor(cmd).expand(1, 2, 3))
        assert not terminated.any(), f"terminated at step {k}"
    assert env.object_pose[0, 0].item() > 0.5  # the box went forward
    # the robots keep their places on the box: planar offsets in the box frame are unchanged
    yaw = env.object_pose[0, 2]
    c, s = torch.cos(yaw), torch.sin(yaw)
    d = env.robot_pose[0, :, :2] - env.object_pose[0, :2]
    local = torch.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], -1)
    assert torch.allclose(local, rel0[:, :2], atol=0.02)
    assert env.body_qd.abs().max().item() < 5.0
