"""Observation frames, rewards, terminations, resets, determinism and input validation."""

import math

import pytest
import torch

from helpers import FAR, make_env, place, run
from physics import EnvConfig, TransportEnv
from physics.observations import OBS_DIMS


def test_observation_frames_for_hand_placed_poses():
    env = make_env()
    # leader at the origin facing +y; object 1 m ahead of it; goal 1 m to its right... in world -x
    obs = place(env, [0.0, 1.0, 0.3], [[0.0, 0.0, math.pi / 2], [2.0, 0.0, 0.0]], goal=[[-1.0, 0.0]])
    lead = obs["leader"][0]
    assert torch.allclose(lead[0:2], torch.tensor([1.0, 0.0]), atol=1e-5)  # o_obj: straight ahead
    assert torch.allclose(lead[2:4], torch.tensor([0.0, 1.0]), atol=1e-5)  # o_goal: to the left
    o_rest = lead[4:]
    assert torch.allclose(o_rest[0:3], torch.zeros(3), atol=1e-5)  # at rest
    assert torch.allclose(o_rest[3:6], torch.tensor([0.0, 0.0, -1.0]), atol=1e-5)  # upright
    assert torch.allclose(o_rest[6:8], torch.tensor([0.0, -2.0]), atol=1e-5)  # other robot: 2 m to the right
    assert o_rest[8].item() == pytest.approx(-math.pi / 2, abs=1e-5)
    foll = obs["follower"][0]
    assert torch.allclose(foll[0:2], torch.tensor([-2.0, 1.0]), atol=1e-5)  # object seen from (2, 0) facing +x
    assert torch.allclose(foll[8:10], torch.tensor([-2.0, 0.0]), atol=1e-5)
    assert foll[10].item() == pytest.approx(math.pi / 2, abs=1e-5)
    assert {k: v.shape[-1] for k, v in obs.items()} == OBS_DIMS
    critic = obs["critic"][0]
    assert torch.allclose(critic[-2:], torch.tensor([-1.0, 0.0]))
    assert obs["critic_aac"].shape[-1] == obs["critic"].shape[-1] + 3


def test_follower_group_carries_no_goal_information():
    env = make_env()
    robots = [[0.0, 0.0, 0.2], [1.0, 2.0, -0.4]]
    a = place(env, [1.0, 1.0, 0.0], robots, goal=[[3.0, -2.0]])
    b = place(env, [1.0, 1.0, 0.0], robots, goal=[[-4.0, 5.0]])
    assert torch.equal(a["follower"], b["follower"])
    assert not torch.allclose(a["leader"], b["leader"])


def test_follower_motion_is_the_follower_group_then_the_box_velocity_in_its_frame():
    env = make_env()
    robots = [[0.0, 0.0, 0.2], [1.0, 2.0, math.pi / 2]]  # the follower faces world +y
    place(env, [1.0, 1.0, 0.0], robots, goal=[[3.0, -2.0]])
    env.body_qd[0, 0, 0:3] = torch.tensor([0.3, -0.2, 0.0])  # the box slides at (0.3, -0.2) m/s in the world
    obs = env.observe()
    motion = obs["follower_motion"][0]
    assert torch.equal(motion[:11], obs["follower"][0])
    # world (0.3, -0.2) in a frame of heading +90 deg: x_robot = world y, y_robot = -world x
    assert torch.allclose(motion[11:13], torch.tensor([-0.2, -0.3]), atol=1e-6)
    moved = place(env, [1.0, 1.0, 0.0], robots, goal=[[-4.0, 5.0]])  # at rest, another goal
    assert torch.allclose(moved["follower_motion"][0, 11:13], torch.zeros(2), atol=1e-6)
    assert torch.equal(moved["follower_motion"][0, :11], obs["follower"][0])  # no goal information either


@pytest.mark.parametrize("weights", [None, (3.0, 1.5)])
def test_rewards_equal_the_formulas(weights):
    from physics.rewards import ROBOT_WEIGHTS

    if weights is None:  # the defaults are the paper's (2.5, 3.0)
        env, (w0, w1) = make_env(), ROBOT_WEIGHTS
        assert ROBOT_WEIGHTS == (2.5, 3.0)
    else:
        env, (w0, w1) = make_env(leader_rob_weight=weights[0], follower_rob_weight=weights[1]), weights
    robots = [[-1.0, 0.0, 0.0], [0.0, 2.0, math.pi]]
    place(env, [0.0, 0.0, 0.0], robots, goal=[[3.0, 4.0]])
    _, reward, terminated, _, info = env.step(torch.zeros(1, 2, 3))
    assert not terminated.any()
    # robots barely move in one step at rest; compare with the formulas at the start poses
    d0, d1 = 1.0, 2.0
    cos0 = 1.0  # leader faces the object
    cos1 = math.cos(math.pi / 2)  # follower faces -x, object straight below it (-y)
    r_rob = torch.tensor([w0 * math.exp(-d0) * (cos0 + 0.2), w1 * math.exp(-d1) * (cos1 + 0.2)])
    r_obj = 6.0 * math.exp(-5.0)
    terms = info["terms"]
    assert torch.allclose(terms["r_rob"][0], r_rob, atol=1e-3)
    assert terms["r_obj"][0].item() == pytest.approx(r_obj, abs=1e-4)
    assert torch.equal(terms["r_term"], torch.zeros(1, 2))
    assert torch.allclose(reward[0], r_rob + r_obj, atol=1e-3)


def test_robot_robot_collision_terminates_with_penalty():
    env = make_env()
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [0.603, 0.0, 0.0]])
    _, reward, terminated, truncated, info = env.step(torch.tensor([[[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]]))
    assert terminated.item() and not truncated.item()
    assert info["robots_collided"].item()
    assert torch.equal(info["terms"]["r_term"], torch.full((1, 2), -2.0))


def test_tipping_terminates():
    env = make_env()
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, 0.0, 0.0]])
    env.body_qd[0, 1, 3] = 12.0  # a hard shove about the roll axis [rad/s]
    terminated = torch.zeros(1, dtype=torch.bool)
    for _ in range(50):
        _, _, terminated, _, info = env.step(torch.zeros(1, 2, 3))
        if terminated.any():
            break
    assert terminated.item() and info["fallen"][0, 0].item()


def test_moderate_shove_is_absorbed_by_the_stance():
    env = make_env()
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, 0.0, 0.0]])
    env.body_qd[0, 1, 3] = 1.5
    for _ in range(50):
        _, _, terminated, _, _ = env.step(torch.zeros(1, 2, 3))
        assert not terminated.any()
    assert env.robot_tilt[0, 0].item() < 0.05


def test_time_out_sets_truncated_only():
    env = make_env(num_envs=2, episode_length_s=0.1)
    env.reset()
    flags = [env.step(torch.zeros(2, 2, 3))[2:4] for _ in range(5)]
    for terminated, truncated in flags[:-1]:
        assert not truncated.any() and not terminated.any()
    terminated, truncated = flags[-1]
    assert truncated.all() and not terminated.any()
    assert (env.episode_step == 0).all()  # auto-reset


def test_final_obs_holds_the_pre_reset_observation():
    env = make_env(num_envs=2, episode_length_s=0.04)
    env.reset()
    env.step(torch.zeros(2, 2, 3))
    obs, _, _, truncated, info = env.step(torch.zeros(2, 2, 3))
    assert truncated.all()
    assert not torch.allclose(obs["critic"], info["final_obs"]["critic"])


def test_masked_reset_touches_only_masked_envs():
    env = make_env(num_envs=4, seed=3)
    env.reset()
    run(env, [[0.3, 0.0, 0.2], [0.3, 0.0, -0.2]], 10)
    q_before = env.body_q.clone()
    steps_before = env.episode_step.clone()
    mask = torch.tensor([True, False, True, False])
    env.reset(mask)
    assert torch.equal(env.body_q[~mask], q_before[~mask])
    assert torch.equal(env.episode_step[~mask], steps_before[~mask])
    assert (env.episode_step[mask] == 0).all()
    assert not torch.allclose(env.body_q[mask], q_before[mask])


def test_same_seed_gives_the_same_trajectory():
    def rollout():
        env = make_env(num_envs=8, seed=11, episode_length_s=0.5)
        env.reset()
        gen = torch.Generator().manual_seed(5)
        for _ in range(40):  # crosses a time-out, so resets are included
            env.step(torch.rand(8, 2, 3, generator=gen) * 2 - 1)
        return env.body_q.clone()

    assert torch.equal(rollout(), rollout())


@pytest.mark.parametrize("contact", ["free", "attached"])
def test_cpu_graph_replays_the_eager_physics_exactly(contact):
    """The Warp CPU graph (EnvConfig.cpu_graph) replays the recorded launches and memsets of one
    control period on the same buffers: over a push with contacts opening and closing, a time-out
    reset and random commands it gives the eager environment's states. The two environments run
    the same kernels on the same inputs in the same order on one processor, so equality is exact."""
    def rollout(cpu_graph):
        env = make_env(num_envs=3, seed=4, contact=contact, episode_length_s=1.0, cpu_graph=cpu_graph)
        place(env, [0.0, 0.0, 0.0], [[-0.63, 0.0, 0.0], [-0.63, 0.6, 0.0]])  # both robots at the box's -x face
        gen = torch.Generator().manual_seed(2)
        states = []
        for k in range(70):  # 50 steps of pushing, then the time-out reset and 20 random steps
            push = torch.tensor([[0.6, 0.0, 0.0], [0.6, 0.0, 0.0]]).expand(3, 2, 3)
            env.step(push if k < 50 else torch.rand(3, 2, 3, generator=gen) * 2 - 1)
            states.append(torch.cat([env.body_q.flatten(1), env.body_qd.flatten(1)], 1).clone())
        return env, torch.stack(states)

    eager_env, eager = rollout(False)
    graph_env, graph = rollout(True)
    assert eager_env._period.graph is None and graph_env._period.graph is not None  # the graph was recorded and replayed
    assert eager[49, :, 0].max() > 0.2  # the box was pushed
    assert torch.equal(graph, eager)


def test_actions_are_clipped_to_the_command_limits():
    env = make_env(episode_length_s=100.0)
    place(env, [FAR, FAR, 0.0], [[0.0, 0.0, 0.0], [-FAR, 0.0, 0.0]])
    run(env, [[5.0, 0.0, 0.0], [0.0, 0.0, 0.0]], 60)
    assert env.robot_velocity[0, 0, 0].item() == pytest.approx(1.0, abs=0.03)


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"box_mass": -1.0}, "box_mass"),
        ({"box_mass": 0.0}, "box_mass"),
        ({"scenario": "moon"}, "valid choices: train, one_goal, two_goal"),
        ({"contact": "glued"}, "valid choices: free, attached"),
        ({"robot": "wheeled"}, "valid choices: base, legged"),
        ({"solver": "euler"}, "valid choices"),
        ({"num_envs": 0}, "num_envs"),
        ({"box_friction": float("nan")}, "box_friction"),
        ({"collision_interval": 0}, "collision_interval must be an integer from 1 to substeps=4"),
        ({"collision_interval": 5}, "collision_interval must be an integer from 1 to substeps=4"),
        ({"leader_rob_weight": -1.0}, r"leader_rob_weight must be a finite number >= 0, got -1.0; the paper's weights"),
        ({"follower_rob_weight": float("inf")}, r"follower_rob_weight must be a finite number >= 0, got inf"),
    ],
)
def test_bad_config_gets_a_clear_error(kw, match):
    with pytest.raises(ValueError, match=match):
        EnvConfig(**kw)


def test_bad_actions_are_rejected_and_never_reach_the_state():
    env = make_env(num_envs=2)
    env.reset()
    with pytest.raises(ValueError, match=r"shape \[2, 2, 3\]"):
        env.step(torch.zeros(2, 3))
    q = env.body_q.clone()
    bad = torch.zeros(2, 2, 3)
    bad[1, 0, 2] = float("nan")
    with pytest.raises(ValueError, match=r"non-finite actions in environments \[1\]"):
        env.step(bad)
    assert torch.equal(env.body_q, q)
    with pytest.raises(ValueError, match="mass must be positive"):
        env.set_box_params(mass=torch.tensor([1.0, -2.0]))
    with pytest.raises(ValueError, match="robot_pose must have shape"):
        env.reset_to(torch.zeros(2, 3), torch.zeros(2, 3), torch.zeros(2, 1, 2))


def test_per_env_box_mass_changes_the_dynamics():
    """A heavier box slows a pushing robot less than traction allows: compare 5 kg and 20 kg."""
    env = make_env(num_envs=2, episode_length_s=100.0, box_friction=0.5)
    env.set_box_params(mass=torch.tensor([5.0, 20.0]))
    place(env, [0.0, 0.0, 0.0], [[-0.6, 0.0, 0.0], [-FAR, FAR, 0.0]])
    env.body_qd[:, 0, 0] = 1.0
    run(env, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], 5)
    # sliding deceleration mu*g does not depend on mass; the stopping point must agree within 10 %
    run(env, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], 30)
    x = env.object_pose[:, 0]
    assert x[0].item() == pytest.approx(x[1].item(), rel=0.1)
    assert env.box_mass.tolist() == [5.0, 20.0]


def test_unchecked_nonfinite_actions_become_zero_commands_and_are_reported():
    """With ``check_nan`` off (as the CUDA-graph step defers its checks) a NaN action must not reach
    the state: that robot gets a zero command, and ``check_health`` names the environment."""
    env = make_env(num_envs=2, check_nan=False)
    place(env, [0.0, 0.0, 0.0], [[-0.6, 0.0, 0.0], [-FAR, FAR, 0.0]])
    bad = torch.zeros(2, 2, 3)
    bad[1, 0, 0] = float("nan")
    bad[0, 0, 0] = 0.5
    env.step(bad)
    assert torch.isfinite(env.body_q).all()
    assert env._commands_t[1].abs().max().item() == 0.0
    assert env._commands_t[0, 0, 0].item() == pytest.approx(0.5)
    with pytest.raises(ValueError, match=r"non-finite actions in environments \[1\]; they were replaced by zero commands"):
        env.check_health()
    env.check_health()  # the report clears the record


def test_a_resting_world_holds_only_the_box_ground_contacts():
    """Standing robots float 5 cm above the ground, beyond their 3 cm pair gap: the only contacts of
    a world with the robots apart are the box's four corners on the ground."""
    env = make_env(num_envs=3)
    place(env, [0.0, 0.0, 0.0], [[-2.0, 0.0, 0.0], [-FAR, FAR, 0.0]])
    run(env, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], 3)
    assert env.contacts.rigid_contact_count.numpy()[0] == 3 * 4
    assert env.contacts.rigid_contact_max == 3 * 16 + 256  # the automatic capacity


def test_contact_buffer_overflow_stops_with_the_count():
    env = make_env(num_envs=2, contacts_per_world=1)
    with pytest.raises(RuntimeError, match=r"contact buffer overflowed: 8 contacts for a capacity of 2 \(1 per environment\)"):
        place(env, [0.0, 0.0, 0.0], [[-2.0, 0.0, 0.0], [-FAR, FAR, 0.0]])
        env.step(torch.zeros(2, 2, 3))
    with pytest.raises(ValueError, match="contacts_per_world must be a non-negative integer"):
        EnvConfig(contacts_per_world=-1)


def test_static_outputs_hand_out_copies_of_the_step_buffers():
    """The CUDA-graph step hands out its results by cloning each underlying buffer once; views
    (strided ones included) come back with their values, and later replays leave them unchanged."""
    from physics.env import _carve
    from physics.graphs import StaticOutputs

    f = _carve(2, "cpu", torch.float32, {"a": (3,), "c": (2,)})
    b = _carve(2, "cpu", torch.bool, {"x": (), "d": (1,)})
    f["a"].copy_(torch.arange(6.0).view(2, 3))
    f["c"].fill_(1.0)
    b["x"].copy_(torch.tensor([True, False]))
    b["d"].copy_(torch.tensor([[False], [True]]))
    tree = ({"a": f["a"], "a0": f["a"][:, 0]}, b["x"], {"b": {"c": f["c"]}, "d": b["d"]})
    pack = StaticOutputs(tree)
    assert len(pack.storages) == 2  # one float and one bool buffer
    out = pack.read()
    assert torch.equal(out[0]["a"], torch.arange(6.0).view(2, 3)) and torch.equal(out[0]["a0"], torch.tensor([0.0, 3.0]))
    assert torch.equal(out[1], torch.tensor([True, False])) and torch.equal(out[2]["d"], torch.tensor([[False], [True]]))
    assert torch.equal(out[2]["b"]["c"], torch.ones(2, 2))
    f["a"].zero_()  # the next replay overwrites the buffers: results already handed out keep their values
    b["x"].fill_(False)
    assert torch.equal(out[0]["a"], torch.arange(6.0).view(2, 3)) and torch.equal(out[1], torch.tensor([True, False]))


def test_kernel_profile_needs_cuda():
    from physics.bench import kernel_profile

    with pytest.raises(ValueError, match="needs a CUDA device"):
        kernel_profile(4, 1, "cpu")


@pytest.mark.parametrize("scenario, blocked", [("one_goal", True), ("train", False), ("train_landmark", True)])
def test_a_standing_landmark_stops_the_box_and_a_point_goal_does_not(scenario, blocked):
    """The box slides at 3 m/s toward the landmark at (1, 0): free, it would slide
    v^2 / (2 mu g) = 0.92 m past its start; a standing landmark (one_goal) stops it where the two
    touch (box half-size 0.295 m + landmark radius 0.3 m before the landmark's centre), a point goal
    (train: no landmark body to hit) does not."""
    env = make_env(scenario=scenario, episode_length_s=100.0, box_friction=0.5)
    place(env, [0.0, 0.0, 0.0], [[-FAR, -FAR, 0.0], [-FAR, FAR, 0.0]], goal=[[1.0, 0.0]])
    env.body_qd[:, 0, 0] = 3.0
    run(env, [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]], 40)
    x = env.object_pose[0, 0].item()
    if blocked:
        assert x < 1.0 - 0.595 + 0.02
    else:
        assert x == pytest.approx(9.0 / (2 * 0.5 * 9.81), rel=0.1)


def test_train_landmark_keeps_train_starts_and_puts_the_landmark_clear_of_both_robots(monkeypatch):
    """train_landmark draws train's starts from the same generator (object, robots identical), keeps
    each goal 1.5-3.0 m from the object, moves only the goals within LANDMARK_CLEARANCE of a robot
    (about 14 % of train's), and leaves none that close, the bisector fallback included."""
    import physics.scenarios as sc
    from physics.scenarios import LANDMARK_CLEARANCE, _sample_train_landmark, get_scenario

    n = 20000
    obj, robots, goal = get_scenario("train_landmark").sample(n, torch.Generator().manual_seed(3), "cpu")
    obj_t, robots_t, goal_t = get_scenario("train").sample(n, torch.Generator().manual_seed(3), "cpu")
    assert torch.equal(obj, obj_t) and torch.equal(robots, robots_t)
    dist = (goal[:, 0] - obj[:, :2]).norm(dim=-1)
    assert float(dist.min()) >= 1.5 - 1e-5 and float(dist.max()) <= 3.0 + 1e-5
    clear = (robots[..., :2] - goal).norm(dim=-1).min(-1).values
    assert float(clear.min()) >= LANDMARK_CLEARANCE
    close_t = ((robots_t[..., :2] - goal_t).norm(dim=-1) < LANDMARK_CLEARANCE).any(-1)
    moved = (goal - goal_t).norm(dim=-1)[:, 0] > 1e-6
    assert torch.equal(moved, close_t) and 0.05 < float(close_t.float().mean()) < 0.3
    # the fallback alone (no redraws left) also clears both robots
    monkeypatch.setattr(sc, "LANDMARK_REDRAWS", 0)
    obj0, robots0, goal0 = _sample_train_landmark(n, torch.Generator().manual_seed(3), "cpu")
    assert float((robots0[..., :2] - goal0).norm(dim=-1).min()) >= LANDMARK_CLEARANCE
    assert float((goal0[:, 0] - obj0[:, :2]).norm(dim=-1).min()) >= 1.5 - 1e-5


@pytest.mark.parametrize("scenario", ["train", "train_landmark", "one_goal", "two_goal"])
def test_contact_pairs_each_have_a_movable_shape(scenario):
    """Pairs of immovable shapes (ground, kinematic landmarks) are left out of collision detection,
    and a point-goal scenario's parked landmarks collide with nothing; standing landmarks keep
    their pairs with the box and the robots."""
    env = make_env(scenario=scenario)
    pairs = env.collision.shape_pairs_filtered.numpy().reshape(-1, 2)
    labels = [env.model.shape_label[i] for i in pairs.reshape(-1)]
    named = {tuple(sorted((labels[2 * k], labels[2 * k + 1]))) for k in range(len(pairs))}
    assert ("ground", "landmark") not in named
    touches_landmark = any("landmark" in pair for pair in named)
    assert touches_landmark == env.scenario.landmarks_collide
    if env.scenario.landmarks_collide:
        assert ("box", "landmark") in named
    assert ("box", "ground") in named and ("robot0_envelope", "robot1_envelope") in named


def test_set_box_params_gives_the_model_a_scene_built_with_those_params():
    """Per-environment parameters (as a batched study sets them) must give every shape the
    friction a scene built with them has: ground, box, robots, and the landmarks and props."""
    built = make_env(scenario="one_goal", box_friction=0.8, robot_box_friction=0.6, box_mass=20.0)
    changed = make_env(scenario="one_goal")
    changed.set_box_params(mass=20.0, friction=0.8, robot_box_friction=0.6)
    m0, m1 = built.model, changed.model
    assert torch.allclose(torch.as_tensor(m1.shape_material_mu.numpy()), torch.as_tensor(m0.shape_material_mu.numpy()), atol=1e-6)
    for name in ("shape_material_ke", "shape_material_kd", "shape_material_kf", "body_mass"):
        a, b = (torch.as_tensor(getattr(m, name).numpy()) for m in (m0, m1))
        assert torch.allclose(b, a, rtol=1e-5), name


def test_detecting_collisions_once_per_step_keeps_the_pushed_trajectory():
    """A robot drives into the box and pushes it for 1.5 s: the trajectory with one collision
    detection per control step (the default) stays within 1 cm and 0.02 rad of detection at every
    substep, and the box has moved (the check is not of a box at rest)."""
    poses = []
    for interval in (1, 4):
        env = make_env(collision_interval=interval, episode_length_s=100.0)
        place(env, [0.0, 0.0, 0.0], [[-0.9, 0.1, 0.0], [-FAR, FAR, 0.0]])
        poses.append(run(env, [[0.6, 0.0, 0.1], [0.0, 0.0, 0.0]], 75))
    every_substep, once_per_step = poses
    assert every_substep[-1, 0, 0].item() > 0.4
    assert (once_per_step[:, :, :2] - every_substep[:, :, :2]).abs().max().item() < 0.01
    assert (once_per_step[:, :, 2] - every_substep[:, :, 2]).abs().max().item() < 0.02
