"""colf-mb train / eval / export policy: options from TrainConfig, errors, an end-to-end run."""

import json

import pytest
from typer.testing import CliRunner

from colf_mb.cli import app
from rl import checkpoint as ckpt
from physics.config import EnvConfig
from rl.config import RUN_OWNED_ENV_FIELDS, TrainConfig, field_docs, option_fields

cli = CliRunner()
SMALL = ["--num-envs", "4", "--num-steps-per-env", "4", "--num-mini-batches", "2", "--num-learning-epochs", "1",
         "--hidden-dims", "32,32", "--no-progress"]


def test_every_config_field_is_an_option_with_its_docstring():
    import typer.main

    train = typer.main.get_command(app).commands["train"]
    options = {p.name: p for p in train.params if p.name != "ctx"}
    docs = {f.name: field_docs(owner)[f.name] for owner, f in option_fields()}
    env_fields = set(EnvConfig.__dataclass_fields__) - set(RUN_OWNED_ENV_FIELDS)
    run_fields = set(TrainConfig.__dataclass_fields__) - {"env"}
    assert not env_fields & run_fields  # one option name, one field
    assert set(docs) == run_fields | env_fields == set(options) - {"help"}
    for name, doc in docs.items():
        assert "--" + name.replace("_", "-") in options[name].opts
        # help text is the docstring ("[" escaped for rich markup; tuples get a format hint)
        assert options[name].help.replace("\\[", "[").startswith(doc)
    result = cli.invoke(app, ["train", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0 and "Box mass [kg]." in result.output and "--collision-interval" in result.output


def test_environment_options_reach_the_environment_config():
    cfg = TrainConfig.from_flat(num_envs=64, scenario="one_goal", substeps=2, collision_interval=2, seed=4, device="cpu")
    cfg.validate()
    assert (cfg.num_envs, cfg.env.scenario, cfg.env.substeps, cfg.env.seed, cfg.env.device) == (64, "one_goal", 2, 4, "cpu")
    assert "device" not in cfg.to_dict()["env"] and cfg.to_dict()["env"]["substeps"] == 2
    assert TrainConfig.from_dict(cfg.to_dict()) == cfg
    with pytest.raises(ValueError, match="unknown TrainConfig options"):
        TrainConfig.from_flat(num_env=64)
    with pytest.raises(ValueError, match=r"env.seed must equal the run's seed \(0\) or be left at its default, got 5"):
        TrainConfig(env=EnvConfig(seed=5))


def test_a_config_saved_before_the_nested_environment_loads():
    # config.json as runs wrote it before TrainConfig held an EnvConfig: environment fields at the top.
    flat = dict(method="colf", seed=2, num_envs=512, scenario="train", contact="attached", robot="base", box_mass=9.0,
                box_friction=0.4, episode_length_s=12.0, cuda_graph=False, hidden_dims=[64, 64])
    cfg = TrainConfig.from_dict(flat)
    assert (cfg.num_envs, cfg.env.contact, cfg.env.box_mass, cfg.env.box_friction, cfg.env.episode_length_s,
            cfg.env.cuda_graph, cfg.env.seed, cfg.hidden_dims) == (512, "attached", 9.0, 0.4, 12.0, False, 2, (64, 64))
    with pytest.raises(ValueError, match=r"unknown TrainConfig fields \['env.gravity'\]"):
        TrainConfig.from_dict({"method": "colf", "env": {"gravity": 1.0}})


def test_unknown_option_and_bad_values_are_errors():
    result = cli.invoke(app, ["train", "--learning-rat", "1e-3"])
    assert result.exit_code == 2 and "No such option" in result.output
    result = cli.invoke(app, ["train", "--method", "ppo"], env={"COLUMNS": "200"})
    assert result.exit_code == 2 and "valid choices: colf, colf_motion, colf_no_aac, colf_no_ce, mappo, mappo_aac" in result.output
    result = cli.invoke(app, ["train", "--hidden-dims", "64,x"], env={"COLUMNS": "200"})
    assert result.exit_code == 2 and "comma-separated integers" in result.output


def test_train_resume_and_export_end_to_end(tmp_path):
    pytest.importorskip("physics")
    out = str(tmp_path)
    result = cli.invoke(app, ["train", "--method", "colf_no_ce", "--total-steps", "32", "--out", out,
                              "--run-name", "cli", *SMALL])
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output.strip().splitlines()[-1])
    assert summary["env_steps"] == 32 and summary["iteration"] == 2
    from rl.config import resolve_update_precision

    resolved = resolve_update_precision("auto", "cpu")  # bfloat16 or float32, by this machine's processor
    assert summary["update_precision"] == resolved and f"; PPO update in {resolved})" in result.output
    run_dir = tmp_path / "cli"
    assert ckpt.load(run_dir)["update_precision"] == resolved
    assert json.loads((run_dir / "config.json").read_text())["method"] == "colf_no_ce"
    assert list(run_dir.glob("events.out.tfevents.*"))

    refused = cli.invoke(app, ["train", "--resume", str(run_dir), "--num-envs", "8"], env={"COLUMNS": "200"})
    assert refused.exit_code == 2 and "cannot change --num-envs" in refused.output
    result = cli.invoke(app, ["train", "--resume", str(run_dir), "--total-steps", "48", "--no-progress"])
    assert result.exit_code == 0, result.output
    assert ckpt.load(run_dir)["env_steps"] == 48

    result = cli.invoke(app, ["export", "policy", "--checkpoint", str(run_dir), "--out", str(tmp_path / "exp"),
                              "--onnx", "off"])
    assert result.exit_code == 0, result.output
    written = json.loads(result.output)
    meta = json.loads(open(written["meta"]).read())
    assert meta["actors"]["follower"] == {"observation": "follower", "obs_dim": 11,
                                          "action": "vx, vy [m/s], wz [rad/s] in the robot's base frame",
                                          "action_limit": [1.0, 1.0, 1.0], "command_scale": None}


def test_eval_prints_the_metrics_as_json(tmp_path):
    pytest.importorskip("colf_mb.evaluation")
    result = cli.invoke(app, ["train", "--total-steps", "16", "--out", str(tmp_path), "--run-name", "e", *SMALL])
    assert result.exit_code == 0, result.output
    result = cli.invoke(app, ["eval", "--checkpoint", str(tmp_path / "e"), "--scenario", "one_goal", "--trials", "4",
                              "--json"])
    assert result.exit_code == 0, result.output
    metrics = json.loads(result.output.strip().splitlines()[-1])
    assert metrics["trials"] == 4 and metrics["method"] == "colf"
    for key in ("sr_065", "sr_075"):
        assert 0.0 <= metrics[key] <= 1.0
    assert metrics["sr_065"] <= metrics["sr_075"] and metrics["ogd_mean"] > 0


def test_bench_train_sweeps_sizes_and_plots(tmp_path):
    png = tmp_path / "train_scaling.png"
    result = cli.invoke(app, ["bench", "train", "--num-envs", "8,16", "--iterations", "1", "--num-mini-batches", "2",
                              "--num-learning-epochs", "1", "--json", "--plot", str(png)])
    assert result.exit_code == 0, result.output
    rows = json.loads(result.output.strip().splitlines()[-1])
    assert [r["num_envs"] for r in rows] == [8, 16]
    for r in rows:
        assert 0 < r["env_steps_per_s"] < 1e7 and r["wall_s"] > 0 and r["device"] == "cpu"
    assert png.stat().st_size > 1000


def test_eval_runs_a_registered_controller_as_the_python_api_does():
    """`colf-mb eval --controller NAME` evaluates any registered controller (here the force-feedback
    pair, which needs no solver): the JSON is what colf_mb.evaluation.evaluate returns for it."""
    from colf_mb.evaluation import evaluate
    from colf_mb.registry import make_controller

    args = ["--scenario", "one_goal", "--trials", "2", "--contact", "attached", "--episode-length-s", "2.0"]
    result = cli.invoke(app, ["eval", "--controller", "ff_leader_follower", *args, "--json"])
    assert result.exit_code == 0, result.output
    metrics = json.loads(result.output.strip().splitlines()[-1])
    expected = evaluate(make_controller("ff_leader_follower"), "one_goal", 2, contact="attached", episode_length_s=2.0)
    assert metrics["controller"] == "ff_leader_follower" and metrics["trials"] == 2 and "checkpoint" not in metrics
    for key in ("sr_065", "sr_075", "terminated", "contact_losses_mean"):
        assert metrics[key] == expected[key], key
    assert metrics["ogd_mean"] == pytest.approx(expected["ogd_mean"], abs=1e-3)


def test_eval_lists_the_registered_controllers_and_needs_exactly_one_source():
    from colf_mb.registry import CONTROLLERS

    listed = cli.invoke(app, ["eval", "--list"])
    assert listed.exit_code == 0
    lines = listed.output.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(CONTROLLERS)
    assert all(len(line.split()) > 3 for line in lines)  # a description on every line
    for extra in ([], ["--checkpoint", "colf", "--controller", "lf_mpc"]):
        out = cli.invoke(app, ["eval", *extra])
        assert out.exit_code == 2 and "exactly one of --checkpoint and --controller" in out.output
    out = cli.invoke(app, ["eval", "--controller", "no_such"])
    assert out.exit_code == 2 and "lf_mpc" in out.output
