"""Runner plumbing on a small torch stand-in env: time-out bootstrap, resume, NaN stops."""

import math

import pytest
import torch
from rl_fakes import PointTransportEnv

from rl import checkpoint as ckpt
from rl.checks import NonFiniteError
from rl.config import TrainConfig
from rl.runner import Runner

NUM_ENVS, STEPS = 8, 4


def _cfg(tmp_path, iterations=2, **kw):
    base = dict(method="colf", num_envs=NUM_ENVS, num_steps_per_env=STEPS, num_mini_batches=2, num_learning_epochs=2,
                total_steps=NUM_ENVS * STEPS * iterations, out=str(tmp_path), run_name="run", progress=False,
                save_interval=1, hidden_dims=(32, 32), seed=3)
    base.update(kw)
    return TrainConfig.from_flat(**base)


class RecordingEnv(PointTransportEnv):
    """Keeps what step() returned, to compare with what the runner stored."""

    def step(self, actions):
        out = super().step(actions)
        self.record.append(out)
        return out


def test_time_outs_bootstrap_from_final_observation_and_terminations_do_not(tmp_path):
    env = RecordingEnv(NUM_ENVS, max_episode_steps=3)
    env.record = []
    runner = Runner(_cfg(tmp_path), env=env)
    obs = env.reset()
    # Make env 0 end by success (terminated) at its 3rd step, when the others time out.
    env.goal[0] = env.box_pos[0] + torch.tensor([0.15, 0.0])
    env.robot_pos[0] = torch.tensor([[-5.0, -5.0], [5.0, 5.0]])
    runner.collect(obs)
    storage = runner.storage
    for t, (_, _, terminated, truncated, info) in enumerate(env.record):
        final_values = runner.model.value(info["final_obs"]["critic_aac"])
        expected = torch.where(truncated & ~terminated, final_values, 0.0)
        torch.testing.assert_close(storage.bootstrap_values[t], expected)
        assert torch.equal(storage.dones[t], terminated | truncated)
    assert storage.dones[0].sum() == 1 and bool(storage.dones[0, 0])  # env 0 terminated at step 1 of the rollout
    assert storage.dones[2].sum() == NUM_ENVS - 1  # the others time out at their 3rd step
    assert (storage.bootstrap_values[2, 1:] != 0).all() and storage.bootstrap_values[0, 0] == 0


def test_resume_continues_step_counter_optimiser_and_run_folder(tmp_path):
    first = Runner(_cfg(tmp_path, iterations=2), env=PointTransportEnv(NUM_ENVS))
    first.learn()
    run_dir = first.run_dir
    saved = ckpt.load(run_dir)
    assert saved["path"].endswith("model_000002.pt") and saved["env_steps"] == 2 * NUM_ENVS * STEPS

    resumed = Runner.resume(run_dir, total_steps=3 * NUM_ENVS * STEPS, env=PointTransportEnv(NUM_ENVS, seed=1))
    assert (resumed.iteration, resumed.env_steps) == (2, 2 * NUM_ENVS * STEPS)
    assert resumed.run_dir.resolve() == run_dir.resolve()
    restored = resumed.algorithm.optimizer.state_dict()
    for key, state in saved["optimizer"]["state"].items():
        for name in ("exp_avg", "exp_avg_sq", "step"):
            torch.testing.assert_close(restored["state"][key][name], state[name])
    for name, tensor in saved["model"].items():
        torch.testing.assert_close(resumed.model.state_dict()[name], tensor)
    assert resumed.algorithm.learning_rate == saved["learning_rate"]

    resumed.learn()
    updates_per_iteration = 2 * 2  # epochs * minibatches
    final = ckpt.load(run_dir / "checkpoints" / "final.pt")
    assert (final["iteration"], final["env_steps"]) == (3, 3 * NUM_ENVS * STEPS)
    adam_steps = {float(s["step"]) for s in final["optimizer"]["state"].values()}
    assert adam_steps == {3.0 * updates_per_iteration}
    assert (run_dir / "checkpoints" / "model_000003.pt").is_file()


def test_training_marker_is_there_and_refreshed_every_iteration_while_training(tmp_path, monkeypatch):
    from rl import run_folder

    runner = Runner(_cfg(tmp_path, iterations=3), env=PointTransportEnv(NUM_ENVS))
    seen = []
    monkeypatch.setattr(run_folder, "refresh_training", lambda run_dir: seen.append(run_folder.is_training(run_dir)))
    runner.learn()
    assert seen == [True, True, True]  # one refresh per iteration, each while the marker names this live process
    assert not (runner.run_dir / run_folder.TRAINING).exists()  # removed when the training ended


def test_nan_observation_stops_training_naming_the_group(tmp_path):
    env = PointTransportEnv(NUM_ENVS, nan_group="follower", nan_at_step=6)
    runner = Runner(_cfg(tmp_path, iterations=3), env=env)
    with pytest.raises(NonFiniteError, match=r"observation 'follower' \(follower input\) \(first at rollout step 2\)"):
        runner.learn()
    # Iteration 1 (steps 0-3) was fine; the NaN came in iteration 2 and nothing was saved after it.
    assert runner.iteration == 1
    assert not (runner.run_dir / "checkpoints" / "final.pt").exists()


def test_environment_health_is_read_after_each_rollout(tmp_path):
    """With the environment's per-step check off (the GPU default) the runner still reads its health
    record after each rollout: a contact-buffer overflow stops the first iteration, before an update."""
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=NUM_ENVS, check_nan=False, contacts_per_world=1))
    runner = Runner(_cfg(tmp_path), env=env)
    with pytest.raises(RuntimeError, match=r"contact buffer overflowed: \d+ contacts for a capacity of 8"):
        runner.learn()
    assert runner.iteration == 0


def test_nan_loss_stops_training_naming_the_loss(tmp_path):
    runner = Runner(_cfg(tmp_path), env=PointTransportEnv(NUM_ENVS))
    before = {k: v.clone() for k, v in runner.model.state_dict().items()}
    with torch.no_grad():
        runner.model.follower.aux_log_std.fill_(float("nan"))
    with pytest.raises(NonFiniteError, match="non-finite cross_entropy.*PPO update, minibatch 0"):
        runner.learn()
    # The optimiser never stepped on the bad loss: the leader is untouched.
    for name, value in runner.model.leader.state_dict().items():
        if not name.startswith("normalizer"):
            torch.testing.assert_close(value, before[f"leader.{name}"])


def test_bad_config_is_refused_with_choices():
    with pytest.raises(ValueError, match="valid choices: colf, colf_motion, colf_no_aac, colf_no_ce, mappo, mappo_aac"):
        TrainConfig(method="ppo").validate()
    with pytest.raises(ValueError, match="divisible"):
        TrainConfig.from_flat(num_envs=5, num_steps_per_env=3, num_mini_batches=4).validate()
    with pytest.raises(ValueError, match="unknown TrainConfig fields"):
        TrainConfig.from_dict({"method": "colf", "lr": 1.0})
    with pytest.raises(ValueError, match="update_precision.*valid choices: auto, float32, bfloat16"):
        TrainConfig(update_precision="half").validate()


def test_init_from_obs_stats_refit_replaces_the_checkpoints_statistics_after_the_first_rollout(tmp_path):
    """init_from_obs_stats (issue 21): refit keeps the checkpoint's observation statistics for the first
    rollout and then holds that rollout's alone; keep folds on; auto refits only onto another robot model."""
    first = Runner(_cfg(tmp_path, iterations=3), env=PointTransportEnv(NUM_ENVS))
    first.learn()
    source = str(tmp_path / "run" / "checkpoints" / "final.pt")
    saved = ckpt.load(source)["model"]
    roles = ("leader", "follower", "critic")
    assert all(float(saved[f"{role}.normalizer.count"]) == 3 * NUM_ENVS * STEPS for role in roles)

    def tuned(name, **kw):
        return Runner(_cfg(tmp_path, iterations=1, run_name=name, init_from=source, seed=5, **kw), env=PointTransportEnv(NUM_ENVS))

    refit = tuned("refit", init_from_obs_stats="refit")
    for role in roles:  # the checkpoint's mean and variance normalise the first rollout; the count restarts
        norm = getattr(refit.model, role).normalizer
        assert float(norm.count) == 0.0
        assert torch.equal(norm.mean, saved[f"{role}.normalizer.mean"]) and torch.equal(norm.var, saved[f"{role}.normalizer.var"])
    refit.learn()
    for role in roles:  # after the first update: exactly that rollout's moments
        norm, data = getattr(refit.model, role).normalizer, refit.storage.obs[role].flatten(0, 1)
        assert float(norm.count) == NUM_ENVS * STEPS
        torch.testing.assert_close(norm.mean, data.mean(0), rtol=1e-5, atol=1e-6)
        torch.testing.assert_close(norm.var, data.var(0, unbiased=False), rtol=1e-4, atol=1e-6)
    keep = tuned("keep", init_from_obs_stats="keep")
    assert all(float(getattr(keep.model, role).normalizer.count) == 3 * NUM_ENVS * STEPS for role in roles)
    # auto: the checkpoint was trained on robot=base; onto base it keeps, onto legged it refits
    assert float(tuned("auto_base").model.leader.normalizer.count) == 3 * NUM_ENVS * STEPS
    assert float(tuned("auto_legged", robot="legged").model.leader.normalizer.count) == 0.0
    with pytest.raises(ValueError, match="unknown init_from_obs_stats 'reset'; valid choices: auto, keep, refit"):
        _cfg(tmp_path, iterations=1, run_name="bad", init_from=source, init_from_obs_stats="reset").validate()


def test_init_from_starts_a_new_run_from_a_checkpoints_weights(tmp_path):
    """Fine-tuning (issue 21): the new run's networks start as the checkpoint's, its counters and
    optimiser fresh; a checkpoint of another method is refused."""
    first = Runner(_cfg(tmp_path, iterations=1), env=PointTransportEnv(NUM_ENVS))
    first.learn()
    source = tmp_path / "run" / "checkpoints" / "final.pt"
    tuned = Runner(_cfg(tmp_path, iterations=1, run_name="tuned", init_from=str(source), seed=4), env=PointTransportEnv(NUM_ENVS))
    saved = ckpt.load(source)["model"]
    assert all(torch.equal(tuned.model.state_dict()[k].cpu(), v.cpu()) for k, v in saved.items())
    assert tuned.iteration == 0 and tuned.env_steps == 0 and not tuned.algorithm.optimizer.state
    fresh = Runner(_cfg(tmp_path, iterations=1, run_name="fresh", seed=4), env=PointTransportEnv(NUM_ENVS))
    assert not all(torch.equal(fresh.model.state_dict()[k].cpu(), v.cpu()) for k, v in saved.items())
    # init_from_std: the actors' exploration std set, every other weight the checkpoint's
    widened = Runner(_cfg(tmp_path, iterations=1, run_name="std", init_from=str(source), init_from_std=0.3), env=PointTransportEnv(NUM_ENVS))
    for name, value in widened.model.state_dict().items():
        if name.endswith(".log_std") and name.split(".")[0] in ("leader", "follower"):
            assert torch.allclose(value.cpu(), torch.full_like(value.cpu(), math.log(0.3))) and not torch.equal(value.cpu(), saved[name].cpu())
        else:
            assert torch.equal(value.cpu(), saved[name].cpu()), name
    with pytest.raises(ValueError, match=r"init_from_std=0.3 sets the std of an init_from start; give init_from \(--init-from\)"):
        _cfg(tmp_path, iterations=1, run_name="nostd", init_from_std=0.3).validate()
    with pytest.raises(ValueError, match="init_from_std must be a finite number >= 0, got -1.0; use 0 to keep the checkpoint.s std"):
        _cfg(tmp_path, iterations=1, run_name="neg", init_from=str(source), init_from_std=-1.0).validate()
    with pytest.raises(ValueError, match="init_from must be a checkpoint of the run's method 'mappo', got a 'colf'"):
        Runner(_cfg(tmp_path, iterations=1, run_name="other", method="mappo", init_from=str(source)), env=PointTransportEnv(NUM_ENVS))
    with pytest.raises(ValueError, match=r"has hidden layers \[32, 32\], this run \[16, 16\]; fine-tuning keeps the network: give --hidden-dims 32,32"):
        Runner(_cfg(tmp_path, iterations=1, run_name="narrow", hidden_dims=(16, 16), init_from=str(source)), env=PointTransportEnv(NUM_ENVS))


def test_colf_checkpoint_starts_colf_motion_with_the_box_velocity_at_zero_weight(tmp_path):
    """colf_motion (issue 21): its follower reads follower_motion = [follower, box vx, vy]. Started
    from a colf checkpoint, the follower's extra inputs get zero weights and unit statistics, so each
    actor's output equals the checkpoint's for any box velocity; other methods are refused."""
    from rl.checkpoint import model_from_checkpoint

    first = Runner(_cfg(tmp_path, iterations=1), env=PointTransportEnv(NUM_ENVS))
    first.learn()
    source = tmp_path / "run" / "checkpoints" / "final.pt"
    motion = Runner(_cfg(tmp_path, iterations=1, run_name="motion", method="colf_motion", init_from=str(source)),
                    env=PointTransportEnv(NUM_ENVS))
    assert motion.input_dims["follower"] == 13 and motion.sources["follower"] == "follower_motion"
    colf, _ = model_from_checkpoint(ckpt.load(source))
    obs = PointTransportEnv(NUM_ENVS, seed=3).reset()
    box_v = torch.tensor([[0.4, -0.3]]).expand(NUM_ENVS, 2)
    with torch.no_grad():
        a_motion, aux_motion = motion.model.follower.heads(torch.cat([obs["follower"], box_v], -1))
        a_colf, aux_colf = colf.follower.heads(obs["follower"])
    assert torch.allclose(a_motion, a_colf, atol=1e-6) and torch.allclose(aux_motion, aux_colf, atol=1e-6)
    assert torch.equal(motion.model.follower.net[0].weight[:, 11:], torch.zeros(32, 2))
    assert torch.equal(motion.model.follower.normalizer.var[11:], torch.ones(2))
    motion.learn()
    assert motion.iteration == 1 and ckpt.load(motion.run_dir)["input_dims"]["follower"] == 13
    no_ce = Runner(_cfg(tmp_path, iterations=1, run_name="no_ce", method="colf_no_ce"), env=PointTransportEnv(NUM_ENVS))
    no_ce.save(final=True)
    with pytest.raises(ValueError, match="init_from must be a checkpoint of the run's method 'colf_motion', got a 'colf_no_ce'"):
        Runner(_cfg(tmp_path, iterations=1, run_name="m2", method="colf_motion", init_from=str(no_ce.run_dir / "checkpoints" / "final.pt")),
               env=PointTransportEnv(NUM_ENVS))
    no_aac = Runner(_cfg(tmp_path, iterations=1, run_name="no_aac", method="colf_no_aac"), env=PointTransportEnv(NUM_ENVS))
    no_aac.save(final=True)
    with pytest.raises(ValueError, match=r"has critic observations 'critic' \(12 inputs\), this run 'critic_aac' \(15\); a fine-tune "
                                         r"may only add inputs to a group it extends \(follower_motion extends follower\)"):
        Runner(_cfg(tmp_path, iterations=1, run_name="m3", method="colf_motion", init_from=str(no_aac.run_dir / "checkpoints" / "final.pt")),
               env=PointTransportEnv(NUM_ENVS))
