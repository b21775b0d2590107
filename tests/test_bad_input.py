"""Every bad input is refused with one line naming the value, the valid range and what to do:
``ValueError`` from the Python API, a usage error (exit code 2, no traceback) from the CLI
(issue 18). CLI training runs on the torch stand-in environment (tests/rl_fakes.py), so this stays fast."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
import torch
from rl_fakes import PointTransportEnv
from typer.testing import CliRunner

from colf_mb.cli import app
from physics.config import EnvConfig, check_device
from rl import checkpoint as ckpt
from rl import runner as runner_module
from rl.config import TrainConfig
from rl.runner import Runner

cli = CliRunner()
WIDE = {"COLUMNS": "400"}  # rich wraps the error panel at the terminal width
NUM_ENVS, STEPS = 8, 4
SMALL = ["--num-envs", str(NUM_ENVS), "--num-steps-per-env", str(STEPS), "--num-mini-batches", "2",
         "--num-learning-epochs", "1", "--hidden-dims", "16,16", "--no-progress", "--save-interval", "1"]
NO_GPU = f"cuda:{torch.cuda.device_count()}"  # one past the last GPU: absent on every machine


def _cfg(tmp_path, iterations=2, **kw):
    base = dict(method="colf", num_envs=NUM_ENVS, num_steps_per_env=STEPS, num_mini_batches=2, num_learning_epochs=1,
                total_steps=NUM_ENVS * STEPS * iterations, out=str(tmp_path), run_name="run", progress=False,
                save_interval=1, hidden_dims=(16, 16))
    base.update(kw)
    return TrainConfig.from_flat(**base)


def _trained_run(tmp_path, iterations=2, **kw):
    runner = Runner(_cfg(tmp_path, iterations, **kw), env=PointTransportEnv(NUM_ENVS))
    runner.learn()
    return runner.run_dir


def _usage_error(result, *fragments):
    """Exit code 2, the fragments on the error line, no traceback."""
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output and "Invalid value" in result.output, result.output
    line = next(line for line in result.output.splitlines() if "Invalid value" in line)
    for fragment in fragments:
        assert fragment in line, (fragment, result.output)


@pytest.fixture
def fake_env(monkeypatch):
    """colf-mb train builds the stand-in environment."""
    monkeypatch.setattr(runner_module, "make_env", lambda cfg, seed: PointTransportEnv(cfg.num_envs, seed=seed))


# --- environment: reset_to --------------------------------------------------------------------
@pytest.fixture(scope="module")
def two_goal_env():
    from physics import TransportEnv

    return TransportEnv(EnvConfig(num_envs=2, scenario="two_goal"))


OBJ, ROBOTS, GOALS = [0.0, 0.0, 0.0], [[-0.6, 0.0, 0.0], [-3.0, 3.0, 0.0]], [[5.0, 5.0], [5.0, -5.0]]


def _poses(obj=OBJ, robots=ROBOTS, goals=GOALS, n=2):
    return (torch.tensor(obj).expand(n, 3), torch.tensor(robots).expand(n, 2, 3), torch.tensor(goals).expand(n, 2, 2))


@pytest.mark.parametrize("change, message", [
    ({"goal_index": 7}, r"goal_index must be in \[0, 2\) \(scenario 'two_goal' has 2 goals\), got \[7\]"),
    ({"goal_index": 1000000}, r"goal_index must be in \[0, 2\).*got \[1000000\]"),
    ({"goal_index": -1}, r"goal_index must be in \[0, 2\).*got \[-1\]"),
    ({"goal_index": 0.5}, r"goal_index must be integers in \[0, 2\)"),
    ({"goal_index": [0, 1, 1]}, r"goal_index must have shape \[2, 2\]"),
    ({"obj": [1e30, 0.0, 0.0]}, r"object_pose x and y must be within \+-100 m.*; place the bodies inside the arena"),
    ({"obj": [float("nan"), 0.0, 0.0]}, r"object_pose must be finite, got NaN or inf"),
    ({"robots": [[-0.6, 0.0, 0.0], [float("inf"), 3.0, 0.0]]}, r"robot_pose must be finite"),
    ({"goals": [[5.0, 5.0], [0.0, 500.0]]}, r"goal_pos x and y must be within \+-100 m"),
    ({"robots": [[0.0, 0.0, 0.0], [-3.0, 3.0, 0.0]]}, r"robot 0 \(leader\) and the box overlapping by 0\.445 m.*move the robots apart"),
    ({"robots": [[-3.0, 3.0, 0.0], [0.2, 0.3, 1.0]]}, r"robot 1 \(follower\) and the box overlapping"),
    ({"robots": [[-3.0, 3.0, 0.0], [-3.0, 3.2, 0.0]]}, r"the two robots overlapping by 0\.100 m"),
    ({"env_ids": [5]}, r"env_ids must be in \[0, 2\) \(num_envs=2\), got \[5\]"),
    ({"env_ids": [1, 1]}, r"env_ids must be distinct"),
])
def test_reset_to_refuses_bad_placements_and_indices_and_changes_nothing(two_goal_env, change, message):
    env = two_goal_env
    env.reset_to(*_poses())
    before = env.body_q.clone(), env.goal_index.clone()
    change = dict(change)
    ids = change.pop("env_ids", None)
    index = change.pop("goal_index", None)
    n = 2 if ids is None else len(ids)
    with pytest.raises(ValueError, match=message):
        env.reset_to(*_poses(n=n, **change), env_ids=ids, goal_index=index)
    assert torch.equal(env.body_q, before[0]) and torch.equal(env.goal_index, before[1])


def test_reset_to_accepts_touching_robots_and_valid_goal_indices(two_goal_env):
    env = two_goal_env
    env.reset_to(*_poses(robots=[[-0.6, 0.0, 0.0], [-0.6, 0.6, 0.0]]), goal_index=[[0, 0], [1, 1]])  # 5 mm gaps
    assert env.goal_index.tolist() == [[0, 0], [1, 1]]


# --- devices ---------------------------------------------------------------------------------
@pytest.mark.parametrize("device", ["cudafoo", "nonsense", NO_GPU, "cuda:", "cuda:-1", "CPU"])
def test_devices_are_checked_in_one_place(device):
    with pytest.raises(ValueError, match=rf"device must be cpu.*available: cpu.*got '{device}'; use"):
        check_device(device)
    with pytest.raises(ValueError, match=rf"device must be cpu.*got '{device}'"):
        EnvConfig(device=device)
    with pytest.raises(ValueError, match=rf"device must be cpu.*got '{device}'; use --device cpu"):
        TrainConfig(device=device).validate()
    assert check_device("cpu") == "cpu"


@pytest.mark.parametrize("command", [["train"], ["eval", "--checkpoint", "colf"], ["bench", "env"], ["bench", "train"],
                                     ["demo"], ["bench", "diff"], ["train-locomotion"]])
def test_every_command_checks_device_before_starting(command):
    result = cli.invoke(app, [*command, "--device", NO_GPU], env=WIDE)
    _usage_error(result, f"--device must be cpu", f"got '{NO_GPU}'", "use --device cpu")
    result = cli.invoke(app, [*command, "--device", "nonsense"], env=WIDE)
    _usage_error(result, "got 'nonsense'")


# --- training configuration ------------------------------------------------------------------
@pytest.mark.parametrize("field, value, message", [
    ("value_norm_beta", 5.0, r"value_norm_beta must be a finite number in \[0, 1\), got 5\.0"),
    ("entropy_coef", -0.1, r"entropy_coef must be a finite number >= 0, got -0\.1; use 0 for no entropy bonus"),
    ("max_wall_s", -1.0, r"max_wall_s must be a finite number >= 0, got -1\.0; use 0 for no wall-clock limit"),
    ("bound_loss_coef", -1.0, r"bound_loss_coef must be a finite number >= 0, got -1\.0; use 0 for no bound loss"),
    ("ce_target", "mean", r"unknown ce_target 'mean'; valid choices: sampled, clipped"),
    ("torch_threads", -1, r"torch_threads must be an integer >= 0, got -1; use 0 for torch's default"),
    ("value_loss_coef", 0.0, r"value_loss_coef must be a finite number > 0, got 0\.0"),
    ("clip_param", 1.5, r"clip_param must be a finite number in \(0, 1\], got 1\.5"),
    ("desired_kl", -0.01, r"desired_kl must be a finite number > 0"),
    ("max_grad_norm", float("nan"), r"max_grad_norm must be a finite number > 0, got nan"),
    ("learning_rate", float("inf"), r"learning_rate must be a finite number > 0, got inf"),
    ("ce_coef", float("nan"), r"ce_coef must be a finite number, got nan; use a negative value"),
    ("gamma", 0.0, r"gamma must be a finite number in \(0, 1\], got 0\.0"),
    ("gae_lambda", 1.5, r"gae_lambda must be a finite number in \[0, 1\], got 1\.5"),
    ("seed", -3, r"seed must be an integer >= 0, got -3"),
    ("num_envs", 0, r"num_envs must be a positive integer, got 0"),
    ("episode_length_s", 0.001, r"episode_length_s must be at least one control step \(0\.02 s at control_hz=50\), got 0\.001"),
    ("box_mass", -1.0, r"box_mass must be a positive finite number"),
    ("scenario", "moon", r"valid choices: train, one_goal"),
    ("run_name", "../../x", r"run_name must be a plain folder name \(no path separators, not \. or \.\.\), got '\.\./\.\./x'"),
    ("run_name", "..", r"run_name must be a plain folder name"),
    ("run_name", "a/b", r"run_name must be a plain folder name"),
])
def test_train_config_fields_are_range_checked(field, value, message):
    with pytest.raises(ValueError, match=message):
        TrainConfig.from_flat(**{field: value}).validate()


def test_positive_ce_coef_needs_a_colf_method():
    with pytest.raises(ValueError, match=r"ce_coef must be 0 or negative .* for method 'mappo', got 0\.5"):
        TrainConfig(method="mappo", ce_coef=0.5).validate()
    TrainConfig(method="mappo", ce_coef=-5.0).validate()  # any negative value: the method's default


@pytest.mark.parametrize("option, value, fragment", [
    ("--value-norm-beta", "5", "value_norm_beta must be a finite number in [0, 1), got 5.0"),
    ("--entropy-coef", "-1", "entropy_coef must be a finite number >= 0, got -1.0"),
    ("--max-wall-s", "-1", "max_wall_s must be a finite number >= 0, got -1.0"),
    ("--torch-threads", "-1", "torch_threads must be an integer >= 0, got -1"),
    ("--episode-length-s", "0.001", "episode_length_s must be at least one control step"),
    ("--run-name", "../../x", "run_name must be a plain folder name"),
])
def test_train_cli_refuses_bad_values_before_building_anything(tmp_path, option, value, fragment):
    result = cli.invoke(app, ["train", "--out", str(tmp_path), option, value, *SMALL], env=WIDE)
    _usage_error(result, fragment)
    assert not any(tmp_path.iterdir())  # nothing written, in --out or outside it


# --- run folders -----------------------------------------------------------------------------
def test_a_folder_holding_a_run_is_refused_unless_resume_or_overwrite(tmp_path):
    run_dir = _trained_run(tmp_path, iterations=3)
    before = sorted(p.name for p in (run_dir / "checkpoints").iterdir())
    with pytest.raises(ValueError, match=r"run folder .*run must not hold a run for a fresh start, got \d+ run files"
                                         r".*continue it with --resume .*--overwrite"):
        Runner(_cfg(tmp_path, iterations=1), env=PointTransportEnv(NUM_ENVS))
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == before

    fresh = Runner(_cfg(tmp_path, iterations=1, overwrite=True), env=PointTransportEnv(NUM_ENVS))
    assert not (run_dir / "checkpoints").exists() and not (run_dir / "scalars.jsonl").exists()
    fresh.learn()
    assert sorted(p.name for p in (run_dir / "checkpoints").iterdir()) == ["final.pt", "model_000001.pt"]
    lines = (run_dir / "scalars.jsonl").read_text().splitlines()
    assert [json.loads(line)["train/iteration"] for line in lines] == [1]
    assert ckpt.load(run_dir)["iteration"] == 1  # no stale checkpoint of the earlier run


def test_cli_train_refuses_an_existing_run_and_overwrite_starts_over(tmp_path, fake_env):
    args = ["train", "--out", str(tmp_path), "--run-name", "x", "--total-steps", str(2 * NUM_ENVS * STEPS), *SMALL]
    assert cli.invoke(app, args).exit_code == 0
    result = cli.invoke(app, args, env=WIDE)
    _usage_error(result, "must not hold a run", "--resume", "--overwrite")
    result = cli.invoke(app, [*args[:-len(SMALL)], "--total-steps", str(NUM_ENVS * STEPS), "--overwrite", *SMALL])
    assert result.exit_code == 0, result.output
    assert ckpt.load(tmp_path / "x")["iteration"] == 1
    assert "--overwrite" in cli.invoke(app, ["train", "--help"], env=WIDE).output
    result = cli.invoke(app, ["train", "--resume", str(tmp_path / "x"), "--overwrite"], env=WIDE)
    _usage_error(result, "--overwrite must be off with --resume")


# --- checkpoints -----------------------------------------------------------------------------
def _bad_checkpoint(tmp_path, kind: str):
    good = _trained_run(tmp_path / "src", iterations=1) / "checkpoints" / "model_000001.pt"
    path = tmp_path / f"{kind}.pt"
    data = good.read_bytes()
    if kind == "empty":
        path.write_bytes(b"")
    elif kind == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif kind == "random":
        path.write_bytes(os.urandom(4096))
    elif kind == "other_method":  # colf weights under a mappo config: the follower has no leader head
        payload = torch.load(good, weights_only=False)
        payload["config"]["method"] = payload["method"] = "mappo"
        payload["config"]["ce_coef"] = -1.0
        torch.save(payload, path)
    elif kind == "not_a_checkpoint":
        torch.save({"weights": torch.zeros(3)}, path)
    return path


CHECKPOINT_CASES = [
    ("empty", "must hold a saved run, got an empty file (0 bytes"),
    ("truncated", "must be a file written by torch.save, got"),
    ("random", "must be a file written by torch.save, got 4096 unreadable bytes"),
    ("other_method", "model must fit the 'mappo' network its config describes"),
    ("not_a_checkpoint", "must be a colf-mb training checkpoint, got a dict without format_version"),
]


@pytest.mark.parametrize("kind, fragment", CHECKPOINT_CASES)
def test_bad_checkpoints_name_the_file_and_the_problem(tmp_path, kind, fragment):
    from rl.policy import LearnedPolicy

    path = _bad_checkpoint(tmp_path, kind)
    with pytest.raises(ckpt.CheckpointError) as error:
        LearnedPolicy(path)
    assert str(path) in str(error.value) and fragment in str(error.value) and "\n" not in str(error.value)
    for command in (["eval", "--checkpoint", str(path), "--trials", "1"],
                    ["export", "policy", "--checkpoint", str(path), "--out", str(tmp_path / "exp")]):
        _usage_error(cli.invoke(app, command, env=WIDE), str(path), fragment)
    assert not (tmp_path / "exp").exists()


def test_missing_checkpoint_is_a_usage_error(tmp_path):
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", str(tmp_path / "nope.pt")], env=WIDE),
                 "no such file or folder", "check the path")
    (tmp_path / "empty_run").mkdir()
    _usage_error(cli.invoke(app, ["train", "--resume", str(tmp_path / "empty_run")], env=WIDE),
                 "must hold a model_<iteration>.pt, got none")


def test_resume_falls_back_to_the_last_good_checkpoint_and_says_so(tmp_path, fake_env):
    run_dir = _trained_run(tmp_path, iterations=3)
    latest = run_dir / "checkpoints" / "model_000003.pt"
    latest.write_bytes(latest.read_bytes()[:100])  # truncated
    with pytest.warns(ckpt.CheckpointFallbackWarning, match=r"model_000003\.pt must be a file written by torch\.save.*"
                                                            r"falling back to .*model_000002\.pt \(iteration 2\)"):
        resumed = Runner.resume(run_dir, env=PointTransportEnv(NUM_ENVS))
    assert resumed.iteration == 2
    with pytest.raises(ckpt.CheckpointError, match=r"model_000003\.pt must be a file written by torch\.save"):
        Runner.resume(latest, env=PointTransportEnv(NUM_ENVS))  # a named file: no fallback

    result = cli.invoke(app, ["train", "--resume", str(run_dir), "--no-progress"], env=WIDE)
    assert result.exit_code == 0, result.output
    warning = [line for line in result.output.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and "falling back to" in warning[0] and "model_000002.pt" in warning[0]
    assert ckpt.load(run_dir)["iteration"] == 3  # re-done, written atomically over the corrupt one

    for path in (run_dir / "checkpoints").glob("model_*.pt"):
        path.write_bytes(b"")
    with pytest.raises(ckpt.CheckpointError, match=r"must hold a readable checkpoint, got none of 3"):
        Runner.resume(run_dir, env=PointTransportEnv(NUM_ENVS))
    _usage_error(cli.invoke(app, ["train", "--resume", str(run_dir)], env=WIDE), "must hold a readable checkpoint")


def test_resume_keeps_one_log_line_per_iteration_and_removes_dead_temporaries(tmp_path):
    run_dir = _trained_run(tmp_path, iterations=3)
    (run_dir / "checkpoints" / "model_000003.pt").unlink()  # killed after iteration 3 was logged, before its checkpoint
    (run_dir / "checkpoints" / "final.pt").unlink()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = run_dir / "checkpoints" / f".model_000003.pt.tmp-{int(dead.stdout)}"
    stale.write_bytes(b"")
    live = run_dir / "checkpoints" / f".model_000003.pt.tmp-{os.getppid()}"  # a live writer's: kept
    live.write_bytes(b"")
    resumed = Runner.resume(run_dir, total_steps=4 * NUM_ENVS * STEPS, env=PointTransportEnv(NUM_ENVS))
    resumed.learn()
    iterations = [json.loads(line)["train/iteration"] for line in (run_dir / "scalars.jsonl").read_text().splitlines()]
    assert iterations == [1, 2, 3, 4]
    assert not stale.exists() and live.exists()
    live.unlink()


def test_a_failed_checkpoint_write_leaves_no_temporary(tmp_path, monkeypatch):
    def broken_save(payload, handle):
        handle.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(ckpt.torch, "save", broken_save)
    with pytest.raises(OSError, match="disk full"):
        ckpt.save_atomic({"x": 1}, tmp_path / "model_000001.pt")
    assert list(tmp_path.iterdir()) == []


# --- other commands ----------------------------------------------------------------------------
def test_eval_refuses_the_training_scenario(tmp_path):
    from colf_mb.evaluation import evaluate

    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--scenario", "train"], env=WIDE),
                 "scenario must be an evaluation scenario, one of one_goal, two_goal", "got 'train'", "use one_goal")
    with pytest.raises(ValueError, match="scenario must be an evaluation scenario.*got 'train'"):
        evaluate(None, scenario="train", trials=1)
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--trials", "0"], env=WIDE),
                 "--trials must be an integer >= 1, got 0")


def test_eval_refuses_a_locomotion_policy_without_legs_or_file(tmp_path):
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--locomotion", "p.npz"], env=WIDE),
                 "--locomotion 'p.npz' needs --robot legged", "leave it at trot")
    missing = str(tmp_path / "policy.npz")
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--robot", "legged", "--locomotion", missing], env=WIDE),
                 f"--locomotion: no policy file '{missing}'", "colf-mb train-locomotion run, learned or trot")


def test_command_shaping_is_for_the_base_robots_only():
    with pytest.raises(ValueError, match=r"unknown command shaping 'soft'; valid choices: none, trot"):
        EnvConfig(command_shaping="soft")
    with pytest.raises(ValueError, match=r"command_shaping='trot' gives robot='base' the legged trot's command response; "
                                         r"robot='legged' has the trot itself \(leave command_shaping at 'none'\)"):
        EnvConfig(command_shaping="trot", robot="legged")
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--robot", "legged", "--command-shaping", "trot"], env=WIDE),
                 "--command-shaping 'trot' gives --robot base the legged trot's command response", "leave it at none")
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--command-shaping", "soft"], env=WIDE),
                 "unknown command shaping 'soft'; valid choices: none, trot")


def test_base_load_compensation_is_for_the_base_robots_only():
    with pytest.raises(ValueError, match=r"base_load_compensation=False sets the drive of robot='base'; robot='legged' walks on its own legs"):
        EnvConfig(base_load_compensation=False, robot="legged")
    with pytest.raises(ValueError, match=r"base_load_compensation must be True or False, got 1"):
        EnvConfig(base_load_compensation=1)
    _usage_error(cli.invoke(app, ["eval", "--checkpoint", "colf", "--robot", "legged", "--no-base-load-compensation"], env=WIDE),
                 "--no-base-load-compensation sets the drive of --robot base; --robot legged walks on its own legs")


def test_export_mpc_refuses_a_non_empty_folder(tmp_path):
    from controllers.export import export_mpc

    (tmp_path / "keep.txt").write_text("mine")
    with pytest.raises(ValueError, match=r"out must be an empty or new folder, got .* holding 1 entries \(keep\.txt\); "
                                         r"pick another folder or pass overwrite=True"):
        export_mpc("lf_mpc", tmp_path)
    _usage_error(cli.invoke(app, ["export", "mpc", "--out", str(tmp_path)], env=WIDE),
                 "out must be an empty or new folder", "--overwrite")
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    assert "--overwrite" in cli.invoke(app, ["export", "mpc", "--help"], env=WIDE).output


def test_sysid_refuses_zero_iterations_and_a_missing_log(tmp_path):
    from colf_mb.sysid import SysIdLog, identify

    _usage_error(cli.invoke(app, ["sysid", "--synthetic", "--iterations", "0"], env=WIDE),
                 "--iterations must be an integer >= 1, got 0")
    with pytest.raises(ValueError, match="iterations must be an integer >= 1, got 0"):
        identify(None, iterations=0)
    _usage_error(cli.invoke(app, ["sysid", "--log", str(tmp_path / "none.npz")], env=WIDE),
                 "log must be a sysid log file (.npz)", "does not exist")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match="log must be a .npz sysid log"):
        SysIdLog.load(tmp_path / "bad.npz")


@pytest.mark.parametrize("command", [["bench", "env"], ["bench", "train"]])
def test_size_lists_must_be_integers(command):
    _usage_error(cli.invoke(app, [*command, "--num-envs", "4,x"], env=WIDE),
                 "--num-envs must be comma-separated integers >= 1, got '4,x'")


def test_project_validation_errors_are_usage_errors_in_every_command():
    # perceive: the environment's own check, formerly at the end of a traceback
    _usage_error(cli.invoke(app, ["perceive", "--scenario", "moon"], env=WIDE), "unknown scenario 'moon'; valid choices")
    from colf_mb.cli import GROUPS

    for group in GROUPS.values():
        for info in group.registered_commands:
            assert getattr(info.callback, "usage_errors", False), info.name


@pytest.mark.parametrize("command", [["eval", "--controller", "lf_mpc"], ["demo"], ["study", "paper", "--quick"]])
def test_robot_option_names_the_valid_models(command):
    result = cli.invoke(app, [*command, "--robot", "wheeled"], env=WIDE)
    _usage_error(result, "wheeled", "base", "legged")


def test_robot_option_is_refused_where_a_study_cannot_use_it():
    result = cli.invoke(app, ["study", "misalignment", "--quick", "--robot", "legged"], env=WIDE)
    _usage_error(result, "--robot applies to paper, real_scenarios and rigid_vs_free", "not misalignment")
    result = cli.invoke(app, ["study", "rigid_vs_free", "--quick", "--robot", "legged", "--batch", "group"], env=WIDE)
    _usage_error(result, "robot='legged' needs batch='cell'", "batch='group'")
    result = cli.invoke(app, ["study", "rigid_vs_free", "--quick", "--robot", "legged", "--controllers", "gradient_planner"], env=WIDE)
    _usage_error(result, "gradient_planner plans through physics.diff", "robot='base' only")
    result = cli.invoke(app, ["study", "paper", "--quick", "--legged-checkpoints", "runs/colf_legged"], env=WIDE)
    _usage_error(result, "--legged-checkpoints applies to transfer only, not paper")
    result = cli.invoke(app, ["study", "transfer", "--quick", "--legged-checkpoints", "no/such/run"], env=WIDE)
    _usage_error(result, "legged checkpoint 'no/such/run'", "no/such/run")


@pytest.mark.parametrize("args, fragments", [
    (["train-locomotion", "--num-envs", "0"], ["num_envs must be a positive integer, got 0"]),
    (["train-locomotion", "--gamma", "1.5"], ["gamma must be a number in (0, 1], got 1.5"]),
    (["train-locomotion", "--hidden-dims", "64,x"], ["hidden_dims must be comma-separated positive integers", "'64,x'"]),
    (["train-locomotion", "--num-envs", "6", "--mini-batches", "7"], ["(144) must divide into mini_batches=7"]),
    (["study", "paper", "--quick", "--locomotion", "policy.npz"], ["--locomotion applies to legged only, not paper"]),
])
def test_locomotion_options_are_checked_with_the_value(args, fragments):
    result = cli.invoke(app, args, env=WIDE)
    _usage_error(result, *fragments)


def test_a_missing_locomotion_policy_is_a_usage_error(tmp_path):
    missing = str(tmp_path / "nowhere" / "policy.npz")
    result = cli.invoke(app, ["study", "legged", "--quick", "--out", str(tmp_path), "--locomotion", missing], env=WIDE)
    _usage_error(result, "does not exist", "trot")


def test_bench_env_locomotion_needs_the_legged_robot():
    _usage_error(cli.invoke(app, ["bench", "env", "--locomotion", "learned"], env=WIDE),
                 "--locomotion 'learned' drives the legged robots; --robot 'base' has none (add legged)")
