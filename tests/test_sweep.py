"""colf-mb sweep: two tiny runs queued onto two CPU slots, evaluated with the paper study's
evaluation; a rerun skips them; interrupted runs are resumed or started over; bad input is refused
before anything starts; a failed run is named with its log."""

import csv
import shutil

import pytest
from typer.testing import CliRunner

from colf_mb import sweep as sweep_module
from colf_mb.cli import app
from rl import checkpoint as ckpt

cli = CliRunner()
BUDGET = 8 * 24  # one iteration of 8 environments


def _sweep(runs, out, *extra):
    return cli.invoke(app, ["sweep", "--methods", "colf", "--seeds", "0,1", "--devices", "cpu,cpu", "--runs", str(runs),
                            "--out", str(out), "--total-steps", str(BUDGET), "--num-envs", "8", "--train-args",
                            "--hidden-dims 32,32 --torch-threads 1", "--trials", "2", "--episode-length-s", "2",
                            "--no-progress", *extra], env={"COLUMNS": "400"})


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    root = tmp_path_factory.mktemp("sweep")
    result = _sweep(root / "runs", root / "results")
    assert result.exit_code == 0, result.output
    return root, result


def test_sweep_trains_each_run_in_its_folder_and_evaluates_them(swept):
    root, result = swept
    for seed in (0, 1):
        final = ckpt.load(root / "runs" / f"colf_seed{seed}" / "checkpoints" / "final.pt")
        assert (final["env_steps"], final["config"]["seed"], final["config"]["hidden_dims"]) == (BUDGET, seed, [32, 32])
        assert "--run-name colf_seed" in (root / "runs" / f"colf_seed{seed}" / "train.log").read_text()
    with open(root / "results" / "sweep" / "paper_seeds.csv") as f:
        rows = list(csv.DictReader(f))
    # the sweep's own runs were evaluated (the shipped checkpoint has 23.6 M env-steps)
    assert {(r["scenario"], r["seed"], r["env_steps"]) for r in rows} == {
        (s, str(k), str(BUDGET)) for s in ("one_goal", "two_goal") for k in (0, 1)}
    assert "2 trained, 0 skipped" in result.output and "1 method(s) x 2 seed(s)" in result.output
    assert (root / "results" / "sweep" / "learning_curves.png").is_file()


def test_a_rerun_skips_finished_runs(swept):
    root, _ = swept
    finals = [root / "runs" / f"colf_seed{k}" / "checkpoints" / "final.pt" for k in (0, 1)]
    stamps = [p.stat().st_mtime_ns for p in finals]
    result = _sweep(root / "runs", root / "results", "--no-evaluate")
    assert result.exit_code == 0, result.output
    assert "skipping 2 finished run(s): colf_seed0, colf_seed1" in result.output
    assert "0 run(s) trained, 2 skipped" in result.output
    assert [p.stat().st_mtime_ns for p in finals] == stamps


def test_interrupted_runs_are_resumed_or_started_over(swept, tmp_path):
    root, _ = swept
    shutil.copytree(root / "runs" / "colf_seed0", tmp_path / "colf_seed0")  # finished
    shutil.copytree(root / "runs" / "colf_seed0", tmp_path / "colf_seed1")
    (tmp_path / "colf_seed1" / "checkpoints" / "final.pt").unlink()  # killed after a checkpoint
    (tmp_path / "colf_seed2").mkdir()
    (tmp_path / "colf_seed2" / "config.json").write_text("{}")  # killed before its first checkpoint
    plan = sweep_module.plan(["colf"], [0, 1, 2, 3], tmp_path, BUDGET)
    assert [r.action for r in plan] == ["done", "resume", "overwrite", "fresh"]
    assert [r.action for r in sweep_module.plan(["colf"], [0], tmp_path, BUDGET + 1)] == ["resume"]  # a larger budget
    resume = sweep_module.train_command(plan[1], "cuda:3", BUDGET, 8, ["--hidden-dims", "32,32"])
    assert resume[-2:] == ["--resume", str(tmp_path / "colf_seed1")] and "--method" not in resume
    assert resume[resume.index("--device") + 1] == "cuda:0"  # the process sees only GPU 3
    assert sweep_module._visible("cuda:3")["CUDA_VISIBLE_DEVICES"] == "3"
    assert sweep_module._visible("cpu")["CUDA_VISIBLE_DEVICES"] == ""
    over = sweep_module.train_command(plan[2], "cpu", BUDGET, 8, ["--hidden-dims", "32,32"])
    assert over[-1] == "--overwrite" and over[over.index("--run-name") + 1] == "colf_seed2" and "32,32" in over


@pytest.mark.parametrize("option, value, message", [
    ("--devices", "cuda", "--devices entries must be cpu or cuda:N"),
    ("--devices", "cuda:7", "--devices entry must be cpu"),
    ("--methods", "colf,ppo", "--methods must be a non-empty subset of mappo"),
    ("--seeds", "0,0", "--seeds must be distinct non-negative integers, got [0, 0]"),
    ("--train-args", "--seed 3", "--train-args must not set --seed"),
    ("--train-args", "--bogus 1", "--train-args must be colf-mb train options, got '--bogus 1': No such option: --bogus"),
    ("--train-args", "--num-mini-batches 7", "must be divisible by num_mini_batches (7)"),
    ("--execution", "camera", "--execution: unknown execution 'camera'; valid choices: ground_truth, perception, leader_oracle"),
])
def test_bad_input_is_refused_before_anything_runs(tmp_path, option, value, message):
    result = cli.invoke(app, ["sweep", "--methods", "colf", "--seeds", "0", "--runs", str(tmp_path / "runs"),
                              "--total-steps", str(BUDGET), "--num-envs", "8", option, value], env={"COLUMNS": "400"})
    assert result.exit_code == 2 and message in " ".join(result.output.split()), result.output
    assert not (tmp_path / "runs").exists()


def test_a_failed_run_is_named_with_its_log(tmp_path):
    broken = tmp_path / "runs" / "colf_seed5" / "checkpoints"
    broken.mkdir(parents=True)
    (broken / "model_000001.pt").write_bytes(b"not a checkpoint")
    result = cli.invoke(app, ["sweep", "--methods", "colf", "--seeds", "5", "--runs", str(tmp_path / "runs"),
                              "--total-steps", str(BUDGET), "--num-envs", "8", "--no-progress"])
    assert result.exit_code == 1
    assert "sweep: 1 of 1 run(s) failed: colf_seed5 (exit 2, log" in result.output
    assert "start a fresh run (--overwrite) or restore a checkpoint" in result.output  # the run's own error
