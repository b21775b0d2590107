"""The deployed follower is blind to the goal; the checkpoint Controller and the export agree."""

import json
import math

import pytest
import torch

from rl.config import TrainConfig
from rl.export import export_policy
from rl.policy import LearnedPolicy
from rl.runner import Runner

physics = pytest.importorskip("physics")
from physics import EnvConfig, TransportEnv  # noqa: E402

NUM_ENVS = 4


def _checkpoint(tmp_path, method, env=None, iterations=0):
    env = env or TransportEnv(EnvConfig(num_envs=NUM_ENVS, seed=0))
    cfg = TrainConfig.from_flat(method=method, num_envs=NUM_ENVS, num_steps_per_env=8, num_mini_batches=2, num_learning_epochs=1,
                      total_steps=max(iterations, 1) * NUM_ENVS * 8, out=str(tmp_path), run_name=method,
                      progress=False, seed=1)
    runner = Runner(cfg, env=env)
    if iterations:
        runner.learn()  # moves the input normalisers off identity, so the export must carry them
        return runner.run_dir / "checkpoints" / "final.pt", env
    return runner.save(), env


def _two_goals(env):
    """Observations of the same robots and box with two different goal positions."""
    obj = torch.tensor([[0.0, 0.0, 0.3]]).expand(NUM_ENVS, 3)
    robots = torch.tensor([[[-1.0, -0.5, 0.2], [-1.0, 0.8, -0.4]]]).expand(NUM_ENVS, 2, 3)
    goal_a = torch.tensor([[[2.0, 0.5]]]).expand(NUM_ENVS, 1, 2)
    goal_b = torch.tensor([[[-0.5, 2.5]]]).expand(NUM_ENVS, 1, 2)
    return env.reset_to(obj, robots, goal_a), env.reset_to(obj, robots, goal_b)


def test_colf_follower_action_does_not_depend_on_the_goal(tmp_path):
    path, env = _checkpoint(tmp_path, "colf", iterations=2)
    policy = LearnedPolicy(path)
    obs_a, obs_b = _two_goals(env)
    act_a, act_b = policy.act(env, obs_a), policy.act(env, obs_b)
    torch.testing.assert_close(act_a[:, 1], act_b[:, 1], rtol=0, atol=0)
    assert (act_a[:, 0] - act_b[:, 0]).abs().max() > 1e-4  # the leader does see the goal


def test_mappo_follower_sees_the_goal(tmp_path):
    # The same check fails for MAPPO, whose follower observes the goal: the test can tell.
    path, env = _checkpoint(tmp_path, "mappo")
    policy = LearnedPolicy(path)
    obs_a, obs_b = _two_goals(env)
    assert (policy.act(env, obs_a)[:, 1] - policy.act(env, obs_b)[:, 1]).abs().max() > 1e-4


def test_torchscript_export_gives_the_live_actions(tmp_path):
    path, env = _checkpoint(tmp_path, "colf", iterations=2)
    policy = LearnedPolicy(path)
    written = export_policy(path, tmp_path / "export", onnx=False)
    leader, follower = torch.jit.load(written["leader_torchscript"]), torch.jit.load(written["follower_torchscript"])
    obs = env.reset()
    g = torch.Generator().manual_seed(0)
    for scale in (1.0, 30.0):  # 30: far-off inputs that drive the commands into the clip
        noisy = {k: v + scale * torch.randn(v.shape, generator=g) for k, v in obs.items()}
        live = policy.act(env, noisy)
        torch.testing.assert_close(leader(noisy["leader"]), live[:, 0], rtol=1e-6, atol=1e-6)
        torch.testing.assert_close(follower(noisy["follower"]), live[:, 1], rtol=1e-6, atol=1e-6)
    assert live.abs().max() == pytest.approx(1.0)  # the clip was exercised
    assert policy.model.follower.normalizer.count > 0


def test_onnx_export_gives_the_live_actions(tmp_path):
    pytest.importorskip("onnx")
    ort = pytest.importorskip("onnxruntime")
    path, env = _checkpoint(tmp_path, "colf", iterations=1)
    written = export_policy(path, tmp_path / "export", onnx=True)
    obs = env.reset()
    live = LearnedPolicy(path).act(env, obs)
    session = ort.InferenceSession(written["follower_onnx"])
    (out,) = session.run(None, {"obs": obs["follower"].numpy()})
    torch.testing.assert_close(torch.from_numpy(out), live[:, 1], rtol=1e-5, atol=1e-5)


def test_unknown_checkpoint_names_what_is_shipped(tmp_path):
    with pytest.raises(FileNotFoundError, match="no shipped policy"):
        LearnedPolicy(tmp_path / "missing.pt")


@pytest.mark.parametrize("method", ["colf", "colf_no_ce", "mappo_aac"])
def test_shipped_legged_policy_evaluates_on_legs_with_the_base_policys_keys(method):
    """Issue 21: the shipped ``<method>_legged`` checkpoint (trained on robot='legged') is registered,
    says it was trained on legs, and evaluates on the CPU on the legged robots with the same JSON keys
    as the shipped ``base`` checkpoint on ``base``."""
    pytest.importorskip("mujoco")
    from typer.testing import CliRunner

    from colf_mb.cli import app
    from colf_mb.registry import DESCRIPTIONS
    from rl import checkpoint as ckpt
    from rl.policy import resolve_checkpoint

    name = f"{method}_legged"
    assert ckpt.load(resolve_checkpoint(name), device="cpu")["config"]["env"]["robot"] == "legged"
    assert "trained on the legged robots" in DESCRIPTIONS[name]
    runner = CliRunner()

    def evaluate(*args):
        res = runner.invoke(app, ["eval", *args, "--trials", "2", "--episode-length-s", "1.0", "--json"])
        assert res.exit_code == 0, res.output
        return json.loads(res.stdout.strip().splitlines()[-1])

    base = evaluate("--checkpoint", method)
    legged = evaluate("--checkpoint", name, "--robot", "legged")
    assert set(legged) == set(base)
    assert legged["trials"] == 2 and legged["controller"] == method
    assert 0.0 <= legged["sr_065"] <= 1.0 and math.isfinite(legged["ogd_mean"]) and legged["ogd_mean"] > 0.0


def test_to_commands_clips_or_scales():
    """action_map (issue 21): 'clip' passes actions on clipped to the action limit (the policies before it);
    'envelope' clips each axis to [-1, 1] and scales it by the trot's envelope."""
    from rl.policy import to_commands

    actions = torch.tensor([[2.0, -0.5, 0.25], [-3.0, 1.5, -1.0]])
    limit, envelope = torch.ones(3), torch.tensor([0.8, 0.3, 0.8])
    torch.testing.assert_close(to_commands(actions, limit), torch.tensor([[1.0, -0.5, 0.25], [-1.0, 1.0, -1.0]]))
    torch.testing.assert_close(to_commands(actions, limit, envelope), torch.tensor([[0.8, -0.15, 0.2], [-0.8, 0.3, -0.8]]))


def test_envelope_action_map_needs_the_legged_trot():
    with pytest.raises(ValueError, match="action_map='envelope' .* needs robot='legged' with locomotion='trot', got robot='base'"):
        TrainConfig.from_flat(action_map="envelope").validate()
    with pytest.raises(ValueError, match="unknown action_map 'tanh'; valid choices: clip, envelope"):
        TrainConfig.from_flat(action_map="tanh").validate()
    TrainConfig.from_flat(action_map="envelope", robot="legged").validate()


def test_envelope_checkpoint_commands_within_the_trots_envelope_live_and_exported(tmp_path):
    """A run with action_map='envelope' on the legged robots saves the trot's envelope with its checkpoint;
    the checkpoint's controller and its TorchScript export give the same commands, each axis within
    (0.8 m/s, 0.3 m/s, 0.8 rad/s) and reaching it on far-off inputs."""
    pytest.importorskip("mujoco")
    env = TransportEnv(EnvConfig(num_envs=2, seed=0, robot="legged"))
    cfg = TrainConfig.from_flat(method="colf", num_envs=2, num_steps_per_env=4, num_mini_batches=1, num_learning_epochs=1,
                                total_steps=8, out=str(tmp_path), run_name="env", progress=False, robot="legged",
                                action_map="envelope")
    runner = Runner(cfg, env=env)
    envelope = torch.tensor([0.8, 0.3, 0.8])
    torch.testing.assert_close(runner.commands(torch.full((2, 2, 3), -5.0)), -envelope.expand(2, 2, 3))
    runner.learn()
    path = runner.run_dir / "checkpoints" / "final.pt"
    policy = LearnedPolicy(path)
    assert policy.cfg.action_map == "envelope" and policy.command_scale.tolist() == pytest.approx([0.8, 0.3, 0.8])
    written = export_policy(path, tmp_path / "export", onnx=False)
    leader = torch.jit.load(written["leader_torchscript"])
    obs = env.reset()
    g = torch.Generator().manual_seed(0)
    noisy = {k: v + 30.0 * torch.randn(v.shape, generator=g) for k, v in obs.items()}
    live = policy.act(env, noisy)
    torch.testing.assert_close(leader(noisy["leader"]), live[:, 0], rtol=1e-6, atol=1e-6)
    assert bool((live.abs() <= envelope + 1e-6).all())
    assert live[..., 1].abs().max() == pytest.approx(0.3)  # the sideways axis hit its 0.3 m/s
    meta = json.loads((tmp_path / "export" / "export.json").read_text())
    assert meta["actors"]["leader"]["command_scale"] == pytest.approx([0.8, 0.3, 0.8])


def test_actor_pair_takes_each_role_from_its_own_checkpoint(tmp_path):
    """Cross-play (rl.policy.ActorPair): the leader's commands come from the first checkpoint, the follower's
    from the second, each as that checkpoint alone would give them; a pair of one checkpoint is that checkpoint."""
    from rl.policy import ActorPair

    colf_path, env = _checkpoint(tmp_path / "a", "colf", iterations=1)
    mappo_path, _ = _checkpoint(tmp_path / "b", "mappo", env=env)
    colf, mappo = LearnedPolicy(colf_path), LearnedPolicy(mappo_path)
    obs = env.reset()
    own_colf, own_mappo = colf.act(env, obs), mappo.act(env, obs)
    assert (own_colf[:, 1] - own_mappo[:, 1]).abs().max() > 1e-4  # the two followers differ, so the test can tell
    cross = ActorPair(colf, mappo).act(env, obs)
    torch.testing.assert_close(cross[:, 0], own_colf[:, 0], rtol=0, atol=0)
    torch.testing.assert_close(cross[:, 1], own_mappo[:, 1], rtol=0, atol=0)
    torch.testing.assert_close(ActorPair(colf, colf).act(env, obs), own_colf, rtol=0, atol=0)
    with pytest.raises(ValueError, match="role must be 'leader' or 'follower', got 'critic'"):
        colf.role_commands(obs, "critic")
