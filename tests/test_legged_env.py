"""EnvConfig(robot="legged"): the Go1-class robots on Newton's SolverMuJoCo with the trot controller.

Small and seeded (3 environments, a few seconds of simulated time); tolerances, not exact values.
"""

import math

import numpy as np
import pytest
import torch

pytest.importorskip("mujoco")

from controllers.sensing import robot_base_velocity  # noqa: E402
from physics import EnvConfig, TransportEnv  # noqa: E402
from physics.config import MUJOCO_INTEGRATORS  # noqa: E402
from physics.legged_env import LeggedTransportEnv  # noqa: E402
from physics.rewards import TERMINATION_PENALTY  # noqa: E402

GOALS = torch.tensor([[[5.0, 5.0]]] * 3)


@pytest.fixture(scope="module")
def env():
    return TransportEnv(EnvConfig(num_envs=3, robot="legged", scenario="train", episode_length_s=100.0, seed=0))


def _place(env, robots, boxes=None):
    boxes = torch.tensor([[4.0, -4.0, 0.0]] * 3) if boxes is None else boxes
    return env.reset_to(boxes, torch.as_tensor(robots, dtype=torch.float32), GOALS)


def _far(n=3):
    return [[[-3.0, -2.0 + 0.0 * e, 0.0], [-3.0, 2.0, 0.0]] for e in range(n)]


def test_legged_env_is_a_transport_env_with_the_same_interface(env):
    assert isinstance(env, LeggedTransportEnv) and isinstance(env, TransportEnv)
    obs = env.reset()
    assert obs["leader"].shape == (3, 13) and obs["follower"].shape == (3, 11) and obs["critic_aac"].shape == (3, 23)
    out = env.step(torch.zeros(3, 2, 3))
    assert out[1].shape == (3, 2) and out[2].shape == (3,) and torch.isfinite(out[1]).all()
    # o_rest: gravity in the trunk frame of a robot standing level points down
    obs = _place(env, _far())
    assert torch.allclose(obs["leader"][:, 9], torch.full((3,), -1.0), atol=0.02)


def test_standing_still_for_5_s_stays_up(env):
    _place(env, _far())
    zero = torch.zeros(3, 2, 3)
    start = env.robot_pose.clone()
    for _ in range(250):
        _, _, terminated, _, _ = env.step(zero)
        assert not terminated.any()
    assert env.robot_tilt.max() < 0.1
    z = env.body_q[:, 1:3, 2]
    assert ((z > 0.24) & (z < 0.32)).all()
    assert (env.robot_pose[..., :2] - start[..., :2]).norm(dim=-1).max() < 0.05


def test_fall_terminates_with_the_penalty(env):
    _place(env, _far())
    roll = torch.tensor([math.sin(0.75), 0.0, 0.0, math.cos(0.75)])  # 1.5 rad roll: on its side
    env.body_q[1, 1, 3:7] = roll
    _, reward, terminated, _, info = env.step(torch.zeros(3, 2, 3))
    assert terminated.tolist() == [False, True, False]
    assert info["fallen"][1, 0] and not info["fallen"][0].any()
    assert info["terms"]["r_term"][1].tolist() == [TERMINATION_PENALTY] * 2
    assert (info["terms"]["r_term"][0] == 0).all()


def test_trot_tracks_forward_sideways_and_turning_commands(env):
    _place(env, _far())
    commands = torch.zeros(3, 2, 3)
    commands[0, 0, 0] = 0.5  # forward
    commands[1, 0, 1] = 0.3  # sideways
    commands[2, 0, 2] = 0.8  # turning
    velocities = []
    for k in range(150):
        _, _, terminated, _, _ = env.step(commands)
        assert not terminated.any()
        if k >= 50:
            velocities.append(robot_base_velocity(env)[:, 0])
    mean = torch.stack(velocities).mean(0)
    assert mean[0, 0] == pytest.approx(0.5, rel=0.2)
    assert mean[1, 1] == pytest.approx(0.3, rel=0.2)
    assert mean[2, 2] == pytest.approx(0.8, rel=0.2)
    assert env.robot_tilt.max() < 0.3


@pytest.mark.parametrize("iterations", [0, 10])
def test_box_slides_to_a_stop_at_mu_g(iterations):
    """Closed form under SolverMuJoCo: a box given 1 m/s on mu = 0.5 stops after v^2 / (2 mu g), with
    MuJoCo's default solver and with its iterations capped at 10 (line search 10)."""
    env = TransportEnv(EnvConfig(num_envs=1, robot="legged", scenario="train", episode_length_s=100.0,
                                 mujoco_iterations=iterations, mujoco_ls_iterations=iterations))
    assert (env.solver.mj_model.opt.iterations, env.solver.mj_model.opt.ls_iterations) == ((iterations, iterations) if iterations else (100, 50))
    env.reset_to(torch.zeros(1, 3), torch.tensor([[[-3.0, -2.0, 0.0], [-3.0, 2.0, 0.0]]]), torch.tensor([[[5.0, 5.0]]]))
    env.body_qd[0, 0, 0] = 1.0
    for _ in range(60):
        env.step(torch.zeros(1, 2, 3))
    expected = 1.0 / (2 * 0.5 * 9.81)
    assert float(env.object_pose[0, 0]) == pytest.approx(expected, rel=0.05)
    assert abs(float(env.object_velocity[0, 0])) < 1e-3


def test_landmarks_are_mocap_bodies_that_stop_the_box():
    """The landmarks are massless kinematic roots, which SolverMuJoCo drives as MuJoCo mocap bodies:
    per world the model has the box's and the two robots' 6 + 2 x 18 = 42 degrees of freedom and no
    equality constraint (a landmark with mass was a free body held by a weld, 6 more of each). A box
    sent at 3 m/s into the one_goal landmark (r 0.3 m at x = 0.5) stops at its face, and the
    landmark does not move."""
    env = TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="one_goal", episode_length_s=100.0))
    m = env.solver.mj_model
    assert (m.nv, m.neq, m.nmocap) == (2 * 42, 0, 2)
    env.reset_to(torch.tensor([[-0.6, 0.0, 0.0]] * 2), torch.tensor([[[-3.0, -2.0, 0.0], [-3.0, 2.0, 0.0]]] * 2),
                 torch.tensor([[[0.5, 0.0]]] * 2))
    landmark = env.body_q[:, -1].clone()
    env.body_qd[0, 0, 0] = 3.0
    xs = []
    for _ in range(40):
        env.step(torch.zeros(2, 2, 3))
        xs.append(float(env.object_pose[0, 0]))
    face = 0.5 - 0.3 - 0.5 * 0.59  # box centre with its face on the landmark's
    assert max(xs) < face + 0.03  # an impact at about 2 m/s: a few centimetres of contact penetration
    assert xs[-1] == pytest.approx(face, abs=0.02)
    assert torch.equal(env.body_q[:, -1], landmark)
    assert float(env.object_pose[1, 0]) == pytest.approx(-0.6, abs=1e-3)  # the other environment's box at rest


def test_bench_reports_the_mujoco_solver_settings_the_model_holds():
    """``bench_env`` reads MuJoCo's iteration caps back from the legged model (MuJoCo's 100 / 50 when
    left at 0), and reports none for ``base``, which has no MuJoCo solver."""
    from physics.bench import bench_env

    default = bench_env(1, 1, warmup=0, robot="legged")
    capped = bench_env(1, 1, warmup=0, robot="legged", mujoco_iterations=10, mujoco_ls_iterations=5)
    assert (default["mujoco_iterations"], default["mujoco_ls_iterations"]) == (100, 50)
    assert (capped["mujoco_iterations"], capped["mujoco_ls_iterations"]) == (10, 5)
    assert (default["mujoco_solver"], default["mujoco_jacobian"]) == ("newton", "auto")
    assert (default["mujoco_nv_per_env"], default["mujoco_neq_per_env"]) == (42.0, 0.0)
    cg = bench_env(1, 1, warmup=0, robot="legged", mujoco_solver="cg", mujoco_jacobian="sparse", locomotion="learned",
                   mujoco_integrator="implicitfast")
    assert (cg["mujoco_solver"], cg["mujoco_jacobian"]) == ("cg", "sparse")
    assert (default["locomotion"], cg["locomotion"]) == ("trot", "learned")
    assert (default["mujoco_integrator"], cg["mujoco_integrator"]) == ("euler", "implicitfast")
    assert "mujoco_iterations" not in bench_env(1, 1, warmup=0)


def test_attached_mode_latches_the_trunk_to_the_box():
    env = TransportEnv(EnvConfig(num_envs=1, robot="legged", scenario="train", contact="attached", episode_length_s=100.0))
    # robot 0's head 2.5 cm from the box's face: within the touch distance after Newton's gap
    env.reset_to(torch.zeros(1, 3), torch.tensor([[[-0.60, 0.0, 0.0], [-3.0, 3.0, 0.0]]]), torch.tensor([[[5.0, 5.0]]]))
    command = torch.zeros(1, 2, 3)
    command[0, 0, 0] = 0.3
    for _ in range(40):
        _, _, terminated, _, info = env.step(command)
        assert not terminated.any()
    assert env.latched[0, 0] and not env.latched[0, 1]
    assert info["box_contact"][0, 0]


def test_legged_refuses_what_it_does_not_support():
    with pytest.raises(ValueError, match="not differentiable"):
        TransportEnv(EnvConfig(num_envs=1, robot="legged"), requires_grad=True)
    with pytest.raises(ValueError, match="SolverMuJoCo"):
        TransportEnv(EnvConfig(num_envs=1, robot="legged", solver="xpbd"))
    with pytest.raises(ValueError, match="mujoco_iterations must be a non-negative integer .* got -1"):
        EnvConfig(robot="legged", mujoco_iterations=-1)
    with pytest.raises(ValueError, match="robot='base' runs on Newton's own solver"):
        EnvConfig(robot="base", mujoco_ls_iterations=5)
    with pytest.raises(ValueError, match="unknown MuJoCo solver 'pgs'; valid choices: newton, cg"):
        EnvConfig(robot="legged", mujoco_solver="pgs")
    with pytest.raises(ValueError, match="unknown MuJoCo Jacobian 'full'; valid choices: auto, dense, sparse"):
        EnvConfig(robot="legged", mujoco_jacobian="full")
    with pytest.raises(ValueError, match="mujoco_solver='cg' .* robot='base' runs on Newton's own solver"):
        EnvConfig(robot="base", mujoco_solver="cg")
    with pytest.raises(ValueError, match="unknown MuJoCo integrator 'rk4'; valid choices: euler, implicitfast"):
        EnvConfig(robot="legged", mujoco_integrator="rk4")
    with pytest.raises(ValueError, match="mujoco_integrator='implicitfast' set the MuJoCo solver of robot='legged'; robot='base'"):
        EnvConfig(robot="base", mujoco_integrator="implicitfast")
    with pytest.raises(ValueError, match="mujoco_jacobian='dense' with MuJoCo's C library needs num_envs=1, got 2"):
        TransportEnv(EnvConfig(num_envs=2, robot="legged", mujoco_jacobian="dense"))


def test_cpu_collision_masks_pair_only_what_can_touch(env):
    """On the tiled CPU scene MuJoCo's contype/conaffinity masks replace Newton's body excludes: no
    self-collision within a robot; robot-robot, robot-ground, robot-box, box-ground pairs collide."""
    m = env.solver.mj_model
    assert m.nexclude == 0
    shape = env.solver.mjc_geom_to_newton_shape.numpy()[0]
    geom_of = {int(s): g for g, s in enumerate(shape)}
    r0, r1 = env.layout.robot_shapes(0)[0], env.layout.robot_shapes(1)[0]
    box, ground = int(env.layout.shape_index("box")[0]), 0

    def collides(a, b):
        ga, gb = geom_of[int(a)], geom_of[int(b)]
        return bool(m.geom_contype[ga] & m.geom_conaffinity[gb]) or bool(m.geom_contype[gb] & m.geom_conaffinity[ga])

    assert not any(collides(a, b) for a in r0 for b in r0)
    assert all(collides(a, b) for a in r0 for b in r1)
    assert all(collides(a, ground) and collides(a, box) for a in list(r0) + list(r1))
    assert collides(box, ground)


def test_trot_pushes_the_11_kg_box():
    """Force-aware stance: one robot commanded at 0.3 m/s against the 11 kg box (mu 0.5, about 54 N of
    friction) moves it well over 0.4 m in 3 s without falling (0.11 m before the stance force)."""
    env = TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="train", episode_length_s=100.0, seed=0))
    robots = torch.tensor([[[-0.60 - 0.02 * e, 0.0, 0.0], [-3.0, 4.0, 0.0]] for e in range(2)])
    env.reset_to(torch.zeros(2, 3), robots, torch.tensor([[[5.0, 5.0]]] * 2))
    command = torch.zeros(2, 2, 3)
    command[:, 0, 0] = 0.3
    for _ in range(150):
        _, _, terminated, _, _ = env.step(command)
        assert not terminated.any()
    moved = env.object_pose[:, 0]
    assert (moved > 0.4).all(), moved
    assert env.robot_tilt.max() < 0.5
    assert (env.body_q[:, 1, 2] > 0.2).all()  # the pushing robot is still on its feet


def test_trot_rides_out_bang_bang_sideways_commands_and_saturates_at_its_envelope(env):
    """Commands that jump between the limits every control step (as policies trained on ``base``
    give) are ramped at accel_limit: 5 s of 1 m/s sideways bang-bang tips no robot. A constant
    command outside the envelope is scaled onto it: (0, 1 m/s, 0) walks at about 0.5 m/s."""
    _place(env, _far())
    gen = torch.Generator().manual_seed(0)
    for _ in range(250):
        command = torch.zeros(3, 2, 3)
        command[..., 1] = torch.randint(0, 2, (3, 2), generator=gen).float() * 2 - 1
        _, _, terminated, _, _ = env.step(command)
        assert not terminated.any()
    _place(env, _far())
    command = torch.zeros(3, 2, 3)
    command[..., 1] = 1.0
    sideways = []
    for k in range(150):
        env.step(command)
        if k >= 50:
            sideways.append(robot_base_velocity(env)[..., 1])
    envelope = env.robot_model.params.envelope[1]
    assert float(torch.stack(sideways).mean()) == pytest.approx(envelope, rel=0.15)


def test_load_estimate_holds_the_pushed_box_friction():
    """The force-feedback follower's sensor on legs (the momentum observer of ``LeggedRobot.load``):
    while one robot pushes the 11 kg box (mu 0.5, 54 N of friction), its load estimate points
    backwards with about that size (measured -62 to -74 N, the box also accelerating); the idle
    robot reads its standing bias, -5.5 N along x (the legs' own weight read as foot force)."""
    env = TransportEnv(EnvConfig(num_envs=1, robot="legged", scenario="train", episode_length_s=100.0))
    env.reset_to(torch.zeros(1, 3), torch.tensor([[[-0.62, 0.0, 0.0], [-3.0, 4.0, 0.0]]]), torch.tensor([[[5.0, 5.0]]]))
    command = torch.zeros(1, 2, 3)
    command[0, 0, 0] = 0.3
    loads = []
    for k in range(150):
        env.step(command)
        if k >= 100:
            loads.append(torch.as_tensor(env.robot_model.load.numpy()).view(1, 2, 3)[0])
    load = torch.stack(loads).mean(0)
    friction = 0.5 * 11.0 * 9.81
    assert float(load[0, 0]) == pytest.approx(-friction, rel=0.35), load
    assert abs(float(load[0, 1])) < 0.3 * friction and float(load[1].abs().max()) < 8.0  # the idle robot: its bias only


def test_trunk_camera_bobs_with_the_trot(env):
    """The onboard camera is mounted 0.40 m above the trunk and follows its whole pose: trotting at
    0.5 m/s it rises and falls by millimetres and pitches by about a degree (measured 3.8 mm and
    1.0 deg over 2 s), which the base model's flat-riding camera never does."""
    from colf_mb.perception.camera import MOUNT_HEIGHT, mounted_camera_pose

    _place(env, _far())
    command = torch.zeros(3, 2, 3)
    command[:, 0, 0] = 0.5
    height, axis_z, trunk_z = [], [], []
    for k in range(150):
        env.step(command)
        if k >= 50:
            pose = mounted_camera_pose(env.body_q[:, 1:3])
            height.append(pose.position[0, 0, 2])
            axis_z.append(pose.rotation[0, 0, 2, 2])  # the optical axis' vertical component
            trunk_z.append(env.body_q[0, 1, 2])
    height, axis_z = torch.stack(height), torch.stack(axis_z)
    assert 0.001 < float(height.max() - height.min()) < 0.03
    assert 0.005 < float(axis_z.max() - axis_z.min()) < 0.1
    assert float((height - torch.stack(trunk_z)).mean()) == pytest.approx(MOUNT_HEIGHT, abs=0.01)


def test_load_observer_senses_a_robot_pushed_while_it_stands():
    """Robot 0 pushes a 3 kg box (mu 0.5: 14.7 N of friction) into robot 1, which stands still
    facing it. Robot 1's load estimate reads the push it receives (world +x), robot 0's the
    reaction, and the two differ by about the box's friction (momentum balance through the box;
    measured +64..71 N and -74..81 N). An estimate taken from the trot's own stance-force integral
    reads 0 N on a standing robot (the integral is held at zero while it stands)."""
    env = TransportEnv(EnvConfig(num_envs=1, robot="legged", scenario="train", episode_length_s=100.0, box_mass=3.0))
    env.reset_to(torch.zeros(1, 3), torch.tensor([[[-0.62, 0.0, 0.0], [0.62, 0.0, math.pi]]]), torch.tensor([[[5.0, 5.0]]]))
    command = torch.zeros(1, 2, 3)
    command[0, 0, 0] = 0.3
    loads = []
    for k in range(110):
        _, _, terminated, _, info = env.step(command)
        assert not terminated.any()
        if k >= 60:
            assert info["box_contact"][0].all()
            loads.append(torch.as_tensor(env.robot_model.load.numpy()).view(2, 3))
    load = torch.stack(loads).mean(0)
    friction = 0.5 * 3.0 * 9.81
    assert float(load[1, 0]) > 40.0 and float(load[0, 0]) < -40.0, load
    assert float(load[0, 0] + load[1, 0]) == pytest.approx(-friction, abs=10.0), load


def test_onboard_cameras_see_their_own_environment(env):
    """On the CPU the environments are tiled in one Newton world (``TILE_SPACING`` apart) while every
    pose is reported in its own environment's frame: each camera must render its own tile. Every shape a
    camera of environment k sees is environment k's (or the shared ground), and the box placed in front
    of robot 0 fills part of every environment's image (before ``env_origins`` the cameras of
    environments 1 and 2 looked at environment 0's scene from their own poses). The other tiles lie
    ``TILE_SPACING`` (40 m) apart and may show, below a pixel, beyond 30 m."""
    from colf_mb.perception.camera import OnboardCameras
    from physics.legged import TILE_SPACING

    boxes = torch.tensor([[-1.8, -2.0, 0.0], [-1.6, -2.0, 0.3], [-2.0, -2.0, -0.2]])
    _place(env, _far(), boxes)
    assert torch.allclose(env.env_origins[:, :2], torch.as_tensor(env._offsets))
    frame = OnboardCameras(env).render(shape_index=True)
    per_world, box = env.layout.shapes_per_world, env.layout.shape_index("box")
    for k in range(3):
        shapes, depth = frame.shape_index[k], frame.depth[k]
        world = torch.where(shapes > 0, (shapes - 1) // per_world, torch.full_like(shapes, k))  # -1: no hit, 0: the ground
        assert bool((depth[world != k] > TILE_SPACING - 10.0).all()), (k, depth[world != k].min())
        assert int((world != k).sum()) < 10
        assert int((shapes[0] == int(box[k])).sum()) > 50


@pytest.mark.parametrize("mujoco", ["c", "warp"])
def test_pulling_only_the_root_bodies_between_substeps_changes_nothing(monkeypatch, mujoco):
    """The step runs Newton's forward kinematics of every body only after its last substep (and
    before a substep that detects contact flags); after the others the solver's pull writes the
    free roots' bodies from their joints (``_SolverMuJoCo.roots_only``). Against forward kinematics
    after every substep: the same trajectory of every body (legs included) and the same
    observations, with the learned locomotion policy (its load observer reads the feet by
    ``leg_fk`` from the trunk) in attached contact, and the cheaper pull was taken 3 times a step;
    on MuJoCo's C library and on MuJoCo Warp (here on the CPU: the pull reads each library's data)."""
    from physics import legged_env

    pulls = {"roots": 0, "full": 0}
    pull = legged_env._SolverMuJoCo._update_newton_state

    def counted(self, *args, **kwargs):
        pulls["roots" if self.roots_only is not None else "full"] += 1
        return pull(self, *args, **kwargs)

    monkeypatch.setattr(legged_env._SolverMuJoCo, "_update_newton_state", counted)
    runs = []
    for full in (True, False):
        env = TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="train", contact="attached", locomotion="learned",
                                     episode_length_s=100.0, seed=0, mujoco=mujoco))
        env.full_kinematics_every_substep = full
        env.reset_to(torch.zeros(2, 3), torch.tensor([[[-0.62, 0.0, 0.0], [-2.5, 1.5, 0.0]]] * 2), torch.tensor([[[5.0, 5.0]]] * 2))
        command = torch.zeros(2, 2, 3)
        command[:, 0, 0], command[:, 1, 1], command[:, 1, 2] = 0.3, 0.2, 0.5
        pulls.update(roots=0, full=0)
        obs = [env.step(command)[0]["leader"] for _ in range(25)]
        runs.append((env.state_0.body_q.numpy(), env.state_0.body_qd.numpy(), torch.stack(obs), dict(pulls)))
    (q_ref, qd_ref, obs_ref, pulls_ref), (q, qd, obs, pulls_roots) = runs
    assert pulls_ref == {"roots": 0, "full": 100} and pulls_roots == {"roots": 75, "full": 25}
    assert abs(q - q_ref).max() < 1e-5 and abs(qd - qd_ref).max() < 1e-4
    assert torch.allclose(obs, obs_ref, atol=1e-5)
    assert float(torch.as_tensor(q[0, :3]).norm()) > 0.0  # the box was pushed off the origin


def test_euler_and_implicitfast_integrate_the_same_legged_model():
    """The legged model's only velocity-dependent force is joint damping, which MuJoCo's Euler
    integrates implicitly as implicitfast does (``EnvConfig.mujoco_integrator``): the same walking
    to rounding over 0.2 s (from there on the contacts amplify rounding as chaos does)."""
    runs = []
    for integrator in MUJOCO_INTEGRATORS:
        env = TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="train", episode_length_s=100.0, seed=0,
                                     mujoco_integrator=integrator))
        assert int(env.solver.mj_model.opt.integrator) == {"euler": 0, "implicitfast": 3}[integrator]
        env.reset_to(torch.zeros(2, 3), torch.tensor([[[-0.62, 0.0, 0.0], [-2.5, 1.5, 0.0]]] * 2), torch.tensor([[[5.0, 5.0]]] * 2))
        command = torch.zeros(2, 2, 3)
        command[:, 0, 0], command[:, 1, 2] = 0.3, 0.5
        start = env.state_0.body_q.numpy()[:, :3].copy()
        for _ in range(10):
            env.step(command)
        runs.append(env.state_0.body_q.numpy())
    moved = float(np.linalg.norm(runs[0][:, :3] - start, axis=1).max())
    assert moved > 0.01, moved  # the robots walked
    assert abs(runs[0] - runs[1]).max() < 1e-2 * moved
