"""Learned locomotion: the task's kernels against closed form, the Warp policy against the torch actor,
and a trained-and-exported policy running inside the legged transport environment.

Small and seeded (2-4 robots, a few policy steps); no learning target here (that is a benchmark:
docs/physics.md, "Learned locomotion").
"""

import json
import math

import numpy as np
import pytest
import torch
import warp as wp

pytest.importorskip("mujoco")

from physics import EnvConfig, TransportEnv  # noqa: E402
from physics.legged import LeggedRobotParams  # noqa: E402
from physics.locomotion import LocomotionTask, LocomotionTaskConfig  # noqa: E402
from physics.locomotion_policy import LocomotionPolicy, dense_layer, joint_pd  # noqa: E402
from rl.locomotion import LocomotionPPO, LocomotionTrainConfig, export_policy, train_locomotion  # noqa: E402


@pytest.fixture(scope="module")
def task():
    return LocomotionTask(LocomotionTaskConfig(num_envs=3, seed=3, push_speed=0.0, reset_joint_scale=(1.0, 1.0), reset_speed=0.0))


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("loco")
    cfg = LocomotionTrainConfig(num_envs=4, total_steps=4 * 8 * 2, steps_per_env=8, mini_batches=2, epochs=2,
                                hidden_dims="32,16", out=str(out), progress=False)
    return out, train_locomotion(cfg)


def test_joint_pd_is_the_clamped_pd_law(task):
    p = LeggedRobotParams()
    task.reset()
    rng = np.random.default_rng(0)
    q = task.joint_q.clone()
    q[:, 7:] += torch.as_tensor(rng.uniform(-0.3, 0.3, (3, 12)), dtype=torch.float32)
    task.joint_q.copy_(q)
    task.joint_qd[:, 6:] = torch.as_tensor(rng.uniform(-8, 8, (3, 12)), dtype=torch.float32)
    targets = torch.as_tensor(rng.uniform(-2, 2, (3, 12)), dtype=torch.float32)
    task.targets_t.copy_(targets)
    kp, kd = 20.0, 0.5
    wp.launch(joint_pd, dim=(3, 12), device="cpu",
              inputs=[task.state_0.joint_q, task.state_0.joint_qd, task._wp["targets"], task.leg_q, task.leg_dof, kp, kd,
                      p.torque_limit_hip, p.torque_limit_knee],
              outputs=[task._wp["torques"], task.control.joint_f])
    limit = torch.tensor([p.torque_limit_hip, p.torque_limit_hip, p.torque_limit_knee] * 4)
    expected = (kp * (targets - task.joint_q[:, 7:]) - kd * task.joint_qd[:, 6:]).clamp(-limit, limit)
    assert torch.allclose(task.torques_t, expected, atol=1e-4)
    assert (task.torques_t.abs() >= limit - 1e-4).any()  # some clamp was exercised
    joint_f = wp.to_torch(task.control.joint_f).view(3, 18)[:, 6:]
    assert torch.allclose(joint_f, expected, atol=1e-4)
    task.reset()


def test_observation_reads_the_trunk_state_in_the_base_frame(task):
    task.reset()
    yaw = 0.7
    task.joint_q[0, 3:7] = torch.tensor([0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)])
    task.joint_qd[0, :6] = 0.0
    from newton import eval_fk

    eval_fk(task.model, task.state_0.joint_q, task.state_0.joint_qd, task.state_0)
    task.body_qd[0, 0, :3] = torch.tensor([math.cos(yaw), math.sin(yaw), 0.0]) * 0.4  # 0.4 m/s along the heading
    task.body_qd[0, 0, 3:6] = torch.tensor([0.0, 0.0, 0.6])
    task.commands_t[0] = torch.tensor([0.5, -0.2, 0.3])
    obs = task.observe()
    assert obs.shape == (3, 48) and torch.isfinite(obs).all()
    assert torch.allclose(obs[0, 0:3], torch.tensor([0.8, 0.0, 0.0]), atol=1e-5)  # 2 x base-frame velocity
    assert torch.allclose(obs[0, 3:6], torch.tensor([0.0, 0.0, 0.15]), atol=1e-5)  # 0.25 x yaw rate
    assert torch.allclose(obs[0, 6:9], torch.tensor([0.0, 0.0, -1.0]), atol=1e-5)  # upright
    assert torch.allclose(obs[0, 9:12], torch.tensor([1.0, -0.4, 0.075]), atol=1e-6)
    assert torch.allclose(obs[:, 12:24], torch.zeros(3, 12), atol=1e-6)  # at the standing pose
    task.reset()


def test_randomisation_sets_foot_friction_and_trunk_payload(task):
    cfg = task.cfg
    mass = task.model.body_mass.numpy()[np.arange(3) * 13]
    assert np.allclose(mass, 5.204 + task.payload, atol=1e-4)
    assert (task.payload >= cfg.payload_range[0]).all() and (task.payload <= cfg.payload_range[1]).all()
    labels = np.array(task.model.shape_label)
    feet = [i for i, lbl in enumerate(labels) if lbl.endswith("_foot")]
    mu = task.model.shape_material_mu.numpy()[feet].reshape(3, 4)
    assert np.allclose(mu, task.foot_friction[:, None])
    assert len(set(np.round(task.foot_friction, 4))) == 3


def test_a_tipped_robot_terminates_and_is_reset(task):
    task.reset()
    tilt = 1.3  # past fall_tilt_rad = 1.0
    task.joint_q[1, 3:7] = torch.tensor([math.sin(tilt / 2), 0.0, 0.0, math.cos(tilt / 2)])
    from newton import eval_fk

    eval_fk(task.model, task.state_0.joint_q, task.state_0.joint_qd, task.state_0)
    _, reward, terminated, truncated, _ = task.step(torch.zeros(3, 12))
    assert terminated.tolist() == [False, True, False] and not truncated.any()
    assert task.episode_step[1] == 0 and float(task.body_q[1, 0, 2]) > 0.2
    assert float(task.fallen()[1]) == 0  # upright again
    assert (reward >= 0).all()  # only_positive_rewards


def test_warp_policy_equals_the_torch_actor(tmp_path):
    cfg = LocomotionTrainConfig(num_envs=2, hidden_dims="24,16", progress=False)
    ppo = LocomotionPPO(cfg, LocomotionTask(LocomotionTaskConfig(num_envs=2)))
    path = export_policy(ppo, tmp_path / "policy.npz")
    policy = LocomotionPolicy(path)
    policy.allocate(5, "cpu")
    obs = torch.randn(5, 48, generator=torch.Generator().manual_seed(1))
    x = wp.from_torch(obs.contiguous())
    active = wp.ones(5, dtype=wp.int32, device="cpu")
    for i, ((w, b), y) in enumerate(zip(policy._w, policy.hidden)):
        wp.launch(dense_layer, dim=(5, w.shape[0]), device="cpu", inputs=[x, w, b, int(i < len(policy._w) - 1), active], outputs=[y])
        x = y
    with torch.no_grad():
        expected = ppo.net.actor(obs)
    assert torch.allclose(wp.to_torch(x), expected, atol=1e-5)


def test_trained_policy_runs_inside_the_legged_transport_env(trained):
    out, summary = trained
    assert summary["env_steps"] == 64 and summary["iterations"] == 2
    for name in ("checkpoint.pt", "policy.npz", "curves.jsonl", "curves.png", "summary.json"):
        assert (out / name).is_file(), name
    assert math.isfinite(summary["final"]["reward_per_step"])
    env = TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="one_goal", locomotion=str(out / "policy.npz"), seed=0))
    env.reset()
    for _ in range(5):
        _, reward, *_ = env.step(torch.zeros(2, 2, 3))
        assert torch.isfinite(reward).all()
    policy = env.robot_model.policy
    assert policy.counter[0].numpy().tolist() == [20] * 4  # 5 steps x 4 substeps, the MLP ran at every 4th
    torques = wp.to_torch(policy.torques)
    assert torch.isfinite(torques).all() and torques.abs().max() > 0.1
    assert torch.isfinite(wp.to_torch(env.robot_model.load)).all()


def test_bad_locomotion_settings_are_refused_with_the_value(tmp_path, trained):
    with pytest.raises(ValueError, match="needs robot='legged'"):
        EnvConfig(robot="base", locomotion="policy.npz")
    with pytest.raises(ValueError, match="does not exist"):
        LocomotionPolicy(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a policy")
    with pytest.raises(ValueError, match="not an exported policy"):
        LocomotionPolicy(tmp_path / "junk.npz")
    out, _ = trained
    policy = LocomotionPolicy(out / "policy.npz")
    with pytest.raises(ValueError, match="5 ms substep; the environment's is 2.5 ms"):
        policy.check_rate(0.0025)
    with pytest.raises(ValueError, match="hidden_dims"):
        LocomotionTrainConfig(hidden_dims="64,x").validate()
    with pytest.raises(ValueError, match="friction_range"):
        LocomotionTaskConfig(friction_range=(0.0, 1.0))


def test_randomised_resets_keep_every_foot_above_the_ground():
    task = LocomotionTask(LocomotionTaskConfig(num_envs=4, seed=5))
    task.reset()
    calves = task.body_q[:, 3::3]
    from physics.locomotion import _quat_rotate

    foot = calves[..., :3] + _quat_rotate(calves[..., 3:7], torch.tensor([0.0, 0.0, -0.213]).expand(4, 4, 3))
    assert (foot[..., 2] >= task.params.foot_radius).all()
    assert foot[..., 2].amin(-1).sub(task.params.foot_radius + 0.005).abs().max() < 0.02  # lowest foot about 5 mm up
    assert task.joint_qd[:, :6].abs().max() > 0.1 and task.joint_qd[:, :6].abs().max() <= 0.5


def test_a_run_resumes_where_it_stopped(trained, tmp_path):
    import shutil

    src, _ = trained
    run = tmp_path / "run"
    shutil.copytree(src, run)
    before = torch.load(run / "checkpoint.pt", weights_only=False)
    summary = train_locomotion(LocomotionTrainConfig(resume=str(run / "checkpoint.pt"), total_steps=4 * 8 * 4, progress=False))
    assert (summary["env_steps"], summary["iterations"]) == (128, 4)
    rows = [json.loads(line) for line in (run / "curves.jsonl").read_text().splitlines()]
    assert [r["iteration"] for r in rows] == [1, 2, 3, 4] and rows[2]["wall_s"] >= rows[1]["wall_s"]
    after = torch.load(run / "checkpoint.pt", weights_only=False)
    assert after["train_config"]["hidden_dims"] == "32,16" and after["env_steps"] == 128
    assert not torch.equal(before["net"]["actor.0.weight"], after["net"]["actor.0.weight"])  # it trained on
    with pytest.raises(ValueError, match="already has 128 env-steps; give --total-steps above that"):
        train_locomotion(LocomotionTrainConfig(resume=str(run / "checkpoint.pt"), total_steps=100, progress=False))
    with pytest.raises(ValueError, match="does not exist"):
        train_locomotion(LocomotionTrainConfig(resume=str(tmp_path / "none.pt"), progress=False))
    # options of the saved run (its folder included) cannot change on resume: an error, not ignored
    with pytest.raises(ValueError, match=r"cannot change --lr, --out \(allowed: --total-steps, --time-budget-s"):
        train_locomotion(LocomotionTrainConfig(resume=str(run / "checkpoint.pt"), out=str(tmp_path / "elsewhere"), lr=5e-4,
                                               total_steps=1000, progress=False))


def test_a_resumed_run_stays_on_its_own_device_unless_one_is_given(trained, tmp_path):
    """Without --device a resumed run continues where it trained: a GPU run is refused on a machine
    without CUDA (before, it silently moved to the CPU default, where 8,192 robots ran out of memory);
    an explicit --device cpu continues it on the CPU."""
    import shutil

    src, _ = trained
    run = tmp_path / "run"
    shutil.copytree(src, run)
    payload = torch.load(run / "checkpoint.pt", weights_only=False)
    payload["train_config"]["device"] = "cuda:0"  # as a GPU run saves it
    torch.save(payload, run / "checkpoint.pt")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match=r"trained on cuda:0 and this machine has no CUDA device; give --device cpu"):
            train_locomotion(LocomotionTrainConfig(resume=str(run / "checkpoint.pt"), total_steps=4 * 8 * 3, progress=False))
    summary = train_locomotion(LocomotionTrainConfig(resume=str(run / "checkpoint.pt"), device="cpu", total_steps=4 * 8 * 3,
                                                     progress=False))
    assert summary["device"] == "cpu" and summary["env_steps"] == 96
    assert torch.load(run / "checkpoint.pt", weights_only=False)["train_config"]["device"] == "cpu"


def test_a_run_starts_from_an_exported_policy(trained, tmp_path):
    """--init-policy copies an exported actor into a fresh run: before any update its actor gives the
    exported MLP's numbers (numpy, ELU between layers); mismatched widths and missing files are refused."""
    from rl.locomotion import load_actor

    src, _ = trained
    data = np.load(src / "policy.npz")
    cfg = LocomotionTrainConfig(num_envs=4, steps_per_env=8, mini_batches=2, hidden_dims="32,16", seed=5, progress=False,
                                init_policy=str(src / "policy.npz"))
    run_task = LocomotionTask(LocomotionTaskConfig(num_envs=4, seed=5))
    ppo = LocomotionPPO(cfg, run_task)
    obs = torch.randn(6, 48, generator=torch.Generator().manual_seed(0))
    assert not torch.allclose(ppo.net.actor(obs), torch.as_tensor(_numpy_mlp(data, obs.numpy())), atol=1e-3)  # fresh weights differ
    load_actor(ppo, cfg.init_policy)
    np.testing.assert_allclose(ppo.net.actor(obs).detach().numpy(), _numpy_mlp(data, obs.numpy()), rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match=r"has layers .*this run's actor .*hidden_dims='64'"):
        load_actor(LocomotionPPO(LocomotionTrainConfig(num_envs=4, steps_per_env=8, mini_batches=2, hidden_dims="64"), run_task), cfg.init_policy)
    with pytest.raises(ValueError, match="does not exist"):
        load_actor(ppo, tmp_path / "none.npz")
    with pytest.raises(ValueError, match="--init-policy or --resume, not both"):
        LocomotionTrainConfig(init_policy="a.npz", resume="b.pt").validate()
    with pytest.raises(ValueError, match="--init-policy '.*none.npz' does not exist; give the policy.npz of a train-locomotion run"):
        LocomotionTrainConfig(init_policy=str(tmp_path / "none.npz")).validate()  # at parsing, before the task is built


def _numpy_mlp(data, x):
    layers = sum(1 for k in data.files if k.startswith("w"))
    for i in range(layers):
        x = x @ data[f"w{i}"].T + data[f"b{i}"]
        if i < layers - 1:
            x = np.where(x > 0, x, np.expm1(np.minimum(x, 0)))
    return x


def test_the_training_load_adds_its_impulse_against_the_command():
    """The horizontal load (load_prob, load_range): over one policy step of a robot in the air, the
    robots' total linear momentum differs from the unloaded task's by exactly F dt, F of magnitude
    load_t against the commanded planar velocity in the world frame; no load under 0.1 m/s."""
    import newton

    from physics.observations import yaw_from_quat

    def one_step(load_prob):
        t = LocomotionTask(LocomotionTaskConfig(num_envs=3, seed=3, push_speed=0.0, reset_joint_scale=(1.0, 1.0), reset_speed=0.0,
                                                payload_range=(0.0, 0.0), load_prob=load_prob, load_range=(40.0, 40.0)))
        t.reset()
        t.commands_t[:] = torch.tensor([[0.5, 0.0, 0.0], [0.0, -0.3, 0.2], [0.05, 0.0, 0.8]])
        t.joint_q[:, 2] += 1.0  # lifted 1 m: no ground contact within the step
        newton.eval_fk(t.model, t.state_0.joint_q, t.state_0.joint_qd, t.state_0)
        force = t.load_force().clone()
        mass = torch.as_tensor(t.model.body_mass.numpy()).view(3, -1, 1)
        p0 = (mass * t.body_qd[..., :3]).sum(1).clone()
        t.simulate(torch.zeros(3, 12))
        return (mass * t.body_qd[..., :3]).sum(1) - p0, force, t

    dp_load, force, t = one_step(1.0)
    dp_free, zero, _ = one_step(0.0)
    assert torch.equal(t.load_t, torch.full((3,), 40.0))
    np.testing.assert_allclose(force[:, :2].norm(dim=-1), [40.0, 40.0, 0.0], atol=1e-4)  # robot 2's 0.05 m/s: none
    heading = yaw_from_quat(t.body_q[:, 0, 3:7])
    cmd = t.commands_t[:, :2]
    world = torch.stack([torch.cos(heading) * cmd[:, 0] - torch.sin(heading) * cmd[:, 1],
                         torch.sin(heading) * cmd[:, 0] + torch.cos(heading) * cmd[:, 1]], -1)
    cos = (force[:2, :2] * world[:2]).sum(-1) / (force[:2, :2].norm(dim=-1) * world[:2].norm(dim=-1))
    np.testing.assert_allclose(cos, [-1.0, -1.0], atol=1e-4)
    np.testing.assert_allclose((dp_load - dp_free).numpy(), (force * t.cfg.dt).numpy(), atol=2e-3)
    assert torch.equal(zero, torch.zeros(3, 3))
    with pytest.raises(ValueError, match="load_prob must be in \\[0, 1\\], got 1.5"):
        LocomotionTaskConfig(load_prob=1.5)
    with pytest.raises(ValueError, match="load_prob must be a number in \\[0, 1\\], got -0.1"):
        LocomotionTrainConfig(load_prob=-0.1).validate()


def test_critic_warmup_keeps_the_loaded_actor(trained, tmp_path):
    """--init-policy with critic_warmup >= the run's iterations: the exported actor is the loaded one,
    weight for weight, while the critic has trained."""
    src, _ = trained
    cfg = LocomotionTrainConfig(num_envs=4, total_steps=4 * 8 * 2, steps_per_env=8, mini_batches=2, epochs=2, hidden_dims="32,16",
                                init_policy=str(src / "policy.npz"), critic_warmup=2, load_prob=0.5, out=str(tmp_path / "w"), progress=False)
    train_locomotion(cfg)
    before, after = np.load(src / "policy.npz"), np.load(tmp_path / "w" / "policy.npz")
    for k in ("w0", "b0", "w1", "b1", "w2", "b2"):
        np.testing.assert_array_equal(before[k], after[k])
    rows = [json.loads(line) for line in (tmp_path / "w" / "curves.jsonl").read_text().splitlines()]
    assert [r["critic_only"] for r in rows] == [True, True] and rows[-1]["value_loss"] > 0
    ckpt = torch.load(tmp_path / "w" / "checkpoint.pt", weights_only=False)
    assert ckpt["task_config"]["load_prob"] == 0.5 and ckpt["task_config"]["load_range"] == (0.0, 60.0)
    fresh = LocomotionPPO(cfg, LocomotionTask(LocomotionTaskConfig(num_envs=4)))  # the run's initial critic (same seed)
    assert not torch.equal(fresh.net.state_dict()["critic.0.weight"], ckpt["net"]["critic.0.weight"])


def _sampled_commands(n, **cfg):
    """Draw n commands with LocomotionTask's own sampler on a bare holder (no MuJoCo scene needed)."""
    from types import SimpleNamespace

    holder = SimpleNamespace(cfg=LocomotionTaskConfig(**cfg), generator=torch.Generator().manual_seed(7), tdevice="cpu",
                             commands_t=torch.zeros(n, 3), load_t=torch.zeros(n))
    LocomotionTask._resample_commands(holder, torch.ones(n, dtype=torch.bool))
    return holder.commands_t, holder.generator


def test_turn_in_place_commands_keep_the_yaw_rate():
    """turn_prob: that share of the non-zero commands turns in place (vx = vy = 0, wz still uniform in
    +-1 rad/s); at 0 the sampler draws exactly legged_gym's numbers (the same stream as before)."""
    n = 4000
    c, _ = _sampled_commands(n, zero_command_prob=0.1, turn_prob=0.5)
    planar_zero = (c[:, :2] == 0).all(-1)
    zero = (c == 0).all(-1)
    turning = planar_zero & ~zero
    assert abs(zero.float().mean().item() - 0.1) < 0.02
    assert abs(turning.float().mean().item() - 0.45) < 0.03  # 0.9 x 0.5
    assert abs(c[turning, 2].abs().mean().item() - 0.5) < 0.03  # |wz| uniform in [0, 1]
    assert (c[~planar_zero, :2] != 0).all()
    c0, g0 = _sampled_commands(n, zero_command_prob=0.1, turn_prob=0.0)
    ref = torch.Generator().manual_seed(7)
    expected = (2.0 * torch.rand(n, 3, generator=ref) - 1.0) * torch.tensor([1.0, 0.5, 1.0])
    expected[torch.rand(n, generator=ref) < 0.1] = 0.0
    assert torch.equal(c0, expected)
    assert torch.equal(torch.rand(5, generator=g0), torch.rand(5, generator=ref))  # no extra draws
    with pytest.raises(ValueError, match="turn_prob must be in \\[0, 1\\], got 1.2"):
        LocomotionTaskConfig(turn_prob=1.2)
    with pytest.raises(ValueError, match="turn_prob must be a number in \\[0, 1\\], got -0.5"):
        LocomotionTrainConfig(turn_prob=-0.5).validate()


def test_error_memory_is_a_leaky_integral_of_the_velocity_error():
    """error_memory: k updates with a constant error e give m = e dt (1 - d^k) / (1 - d) (a geometric
    sum), written into obs[48:51] times (2, 2, 1) before each update; inactive robots are untouched."""
    from physics.locomotion_policy import error_memory

    obs = np.zeros((3, 51), np.float32)
    obs[:, 0:3] = [[0.2, -0.4, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]  # 2 x (0.1, -0.2, 0) m/s
    obs[:, 5] = [0.25 * 0.3, 0.0, 0.0]  # 0.25 x 0.3 rad/s
    obs[:, 9:12] = [[1.0, 0.0, 0.25 * 0.8], [1.0, 0.0, 0.0], [0.4, 0.0, 0.0]]  # commands (0.5, 0, 0.8), (0.5, 0, 0), (0.2, 0, 0)
    obs_wp = wp.array(obs, dtype=float, device="cpu")
    memory = wp.zeros(3, dtype=wp.vec3, device="cpu")
    active = wp.array([1, 1, 0], dtype=wp.int32, device="cpu")
    tau, dt, k = 0.5, 0.02, 25
    d = math.exp(-dt / tau)
    for _ in range(k):
        wp.launch(error_memory, dim=3, device="cpu", inputs=[active, d, dt, 1], outputs=[memory, obs_wp])
    geometric = dt * (1 - d ** k) / (1 - d)
    expected = np.array([[0.4, 0.2, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]) * geometric  # e = command - velocity
    np.testing.assert_allclose(memory.numpy(), expected, rtol=1e-5, atol=1e-7)
    before_last = np.array([0.4, 0.2, 0.5]) * dt * (1 - d ** (k - 1)) / (1 - d)
    np.testing.assert_allclose(obs_wp.numpy()[0, 48:51], before_last * [2.0, 2.0, 1.0], rtol=1e-5)
    assert (obs_wp.numpy()[2, 48:51] == 0).all()
    wp.launch(error_memory, dim=3, device="cpu", inputs=[active, d, dt, 0], outputs=[memory, obs_wp])  # write only
    np.testing.assert_allclose(memory.numpy(), expected, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs_wp.numpy()[0, 48:51], expected[0] * [2.0, 2.0, 1.0], rtol=1e-5)


def test_the_task_advances_the_memory_by_the_error_it_observed():
    """With error_memory_s > 0 the task's observation has 51 values; each step advances the memory by the
    error in the observation the policy acted on, and a reset zeroes it."""
    t = LocomotionTask(LocomotionTaskConfig(num_envs=2, seed=4, push_speed=0.0, error_memory_s=0.5))
    assert t.cfg.obs_dim == 51
    obs0 = t.reset()
    assert obs0.shape == (2, 51) and (obs0[:, 48:] == 0).all()

    def error(obs):
        return torch.stack([(obs[:, 9] - obs[:, 0]) / 2.0, (obs[:, 10] - obs[:, 1]) / 2.0, (obs[:, 11] - obs[:, 5]) / 0.25], -1)

    obs1, *_ = t.step(torch.zeros(2, 12))
    m1 = error(obs0) * t.cfg.dt
    assert torch.allclose(t.memory_t, m1, atol=1e-6) and m1.abs().max() > 1e-4
    assert torch.allclose(obs1[:, 48:], m1 * torch.tensor([2.0, 2.0, 1.0]), atol=1e-6)
    t.step(torch.zeros(2, 12))
    assert torch.allclose(t.memory_t, m1 * math.exp(-t.cfg.dt / 0.5) + error(obs1) * t.cfg.dt, atol=1e-6)
    t.reset_envs(torch.tensor([True, False]))
    assert (t.memory_t[0] == 0).all() and (t.memory_t[1] != 0).any()
    with pytest.raises(ValueError, match="error_memory_s \\[s\\] must be a finite number >= 0 \\(0: no memory\\), got -1"):
        LocomotionTaskConfig(error_memory_s=-1.0)
    with pytest.raises(ValueError, match="error_memory_s must be a finite number >= 0, got nan"):
        LocomotionTrainConfig(error_memory_s=float("nan")).validate()


def test_a_policy_without_memory_starts_a_run_with_memory(trained, tmp_path):
    """--init-policy of a 48-input policy into a run with --error-memory-s: the memory's inputs get zero
    weights, so the actor gives the loaded policy's numbers whatever the memory holds; the trained
    memory policy exports 51 inputs and error_memory_s, runs inside the legged transport env (its memory
    moves, a reset zeroes it) and cannot start a run without memory."""
    from rl.locomotion import load_actor

    src, _ = trained
    data = np.load(src / "policy.npz")
    cfg = LocomotionTrainConfig(num_envs=4, total_steps=4 * 8 * 2, steps_per_env=8, mini_batches=2, epochs=2, hidden_dims="32,16",
                                init_policy=str(src / "policy.npz"), critic_warmup=0, error_memory_s=1.0,
                                out=str(tmp_path / "m"), progress=False)
    ppo = LocomotionPPO(cfg, LocomotionTask(LocomotionTaskConfig(num_envs=4, error_memory_s=1.0)))
    load_actor(ppo, cfg.init_policy)
    obs = torch.randn(6, 51, generator=torch.Generator().manual_seed(2))
    np.testing.assert_allclose(ppo.net.actor(obs).detach().numpy(), _numpy_mlp(data, obs[:, :48].numpy()), rtol=1e-5, atol=1e-5)
    train_locomotion(cfg)
    exported = np.load(tmp_path / "m" / "policy.npz")
    meta = json.loads(str(exported["meta"]))
    assert meta["obs_dim"] == 51 and meta["error_memory_s"] == 1.0 and exported["w0"].shape == (32, 51)
    assert np.abs(exported["w0"][:, 48:]).max() > 0  # training moved the memory's weights
    env = TransportEnv(EnvConfig(num_envs=2, robot="legged", scenario="one_goal", locomotion=str(tmp_path / "m" / "policy.npz"), seed=0))
    env.reset()
    commands = torch.zeros(2, 2, 3)
    commands[..., 0] = 0.4
    for _ in range(5):
        _, reward, *_ = env.step(commands)
        assert torch.isfinite(reward).all()
    policy = env.robot_model.policy
    memory = wp.to_torch(policy.memory)
    assert policy.obs.shape == (4, 51) and memory[:, 0].min() > 0.01  # forward command ahead of a standing start
    policy.reset(torch.tensor([True, False, False, False]))
    assert (memory[0] == 0).all() and (memory[1] != 0).any()
    plain = LocomotionPPO(LocomotionTrainConfig(num_envs=4, steps_per_env=8, mini_batches=2, hidden_dims="32,16"),
                          LocomotionTask(LocomotionTaskConfig(num_envs=4)))
    with pytest.raises(ValueError, match="observes the error memory \\(error_memory_s=1 s, 51 inputs\\); give --error-memory-s > 0"):
        load_actor(plain, tmp_path / "m" / "policy.npz")


def test_tracking_sigma_sets_the_width_of_the_tracking_rewards():
    """track_lin = w dt exp(-|c_xy - v_xy|^2 / sigma) and track_ang likewise on wz, with the configured
    sigma; bad widths are refused with the value, by the task and by the training options."""
    t = LocomotionTask(LocomotionTaskConfig(num_envs=2, seed=5, push_speed=0.0, tracking_sigma=0.05))
    t.reset()
    t.step(torch.zeros(2, 12))
    v, w, g = t.trunk_velocity()
    c = t.commands_t
    terms = t.reward_terms(t.last_action_t.clone(), (v, w, g))
    dt = t.cfg.dt
    err_lin = (c[:, :2] - v[:, :2]).square().sum(-1)
    assert err_lin.min() > 1e-3  # a command the robot does not yet follow, so sigma matters
    assert torch.allclose(terms["track_lin"], t.cfg.w_track_lin * dt * torch.exp(-err_lin / 0.05), rtol=1e-5)
    assert torch.allclose(terms["track_ang"], t.cfg.w_track_ang * dt * torch.exp(-(c[:, 2] - w[:, 2]).square() / 0.05), rtol=1e-5)
    assert not torch.allclose(terms["track_lin"], t.cfg.w_track_lin * dt * torch.exp(-err_lin / 0.25), rtol=1e-3)
    with pytest.raises(ValueError, match="tracking_sigma \\[\\(m/s\\)\\^2\\] must be a finite number > 0, got 0"):
        LocomotionTaskConfig(tracking_sigma=0.0)
    with pytest.raises(ValueError, match="tracking_sigma must be a finite number > 0, got -0.1"):
        LocomotionTrainConfig(tracking_sigma=-0.1).validate()


def test_the_shipped_learned_policy_meets_the_tracking_and_pushing_targets_at_small_size():
    """Issue 20's targets at small size on the CPU (MuJoCo's C library), with the shipped policy
    (``EnvConfig(locomotion="learned")``, trained on MuJoCo Warp): 2 environments per command held 5 s,
    mean velocity error under 15 % for every robot and no fall; robot 0 pushes the 11 kg box at
    0.3 m/s for 3 s in 2 environments, more than 0.6 m each, no fall."""
    from physics.locomotion_policy import SHIPPED_POLICIES
    from studies import legged

    assert SHIPPED_POLICIES["learned"].is_file()
    rows = legged.tracking(2, 5.0, locomotion="learned", log=lambda _: None)
    assert [r["command"] for r in rows] == ["forward 0.5 m/s", "sideways 0.3 m/s", "turning 0.8 rad/s"]
    for r in rows:
        assert r["worst_error"] < 0.15, r
        assert r["falls"] == 0, r
    push = legged.pushing(2, 3.0, locomotion="learned", log=lambda _: None)
    assert (push["moved_m"] > 0.6).all() and not push["fell"].any(), push["moved_m"]
