"""Study infrastructure and the quick studies' outputs (files exist, numbers finite and in range)."""

import csv
import io
import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from helpers import assert_rows_close
from studies.common import bootstrap_ci, markdown_table


def test_bootstrap_ci_of_the_mean_matches_the_normal_approximation():
    rng = np.random.default_rng(1)
    x = rng.normal(2.0, 1.0, size=400)
    lo, hi = bootstrap_ci(x, n_boot=4000)
    half = 1.96 / math.sqrt(400)
    assert lo < 2.0 < hi or abs(x.mean() - 2.0) > half  # contains the truth unless the sample is unlucky
    assert (hi - lo) == pytest.approx(2 * half, rel=0.15)
    assert bootstrap_ci(np.ones(10)) == (1.0, 1.0)


def test_markdown_table_has_one_row_per_entry():
    table = markdown_table([{"a": 1, "b": 0.5}, {"a": 2, "b": 12345.0}])
    lines = table.strip().splitlines()
    assert lines[0] == "| a | b |" and len(lines) == 4 and "12,345" in lines[3]


def test_quick_scaling_study_writes_its_table_figure_and_provenance(tmp_path):
    from studies import scaling

    summary = scaling.run(str(tmp_path), quick=True)
    folder = tmp_path / "scaling"
    assert summary.startswith("scaling:") and (folder / "summary.txt").read_text().strip() == summary
    assert (folder / "env_scaling.png").stat().st_size > 1000
    rows = list(csv.DictReader(open(folder / "env_scaling.csv")))
    assert len(rows) == 2 * len(scaling.QUICK["sizes"])
    for r in rows:
        rate = float(r["env_steps_per_s"])
        assert math.isfinite(rate) and 10 < rate < 1e9
    prov = json.loads((folder / "provenance.json").read_text())
    assert prov["device"] == "cpu" and prov["code_version"]
    training = list(csv.DictReader(open(folder / "train_scaling.csv")))
    assert [int(r["num_envs"]) for r in training] == scaling.QUICK["train_sizes"]
    assert all(10 < float(r["env_steps_per_s"]) < 1e9 for r in training)
    horizon = list(csv.DictReader(open(folder / "mpc_horizon.csv")))
    assert [(r["controller"], int(r["horizon"])) for r in horizon] == [
        (c, h) for c in scaling.QUICK["mpc_controllers"] for h in scaling.QUICK["horizons"]]
    for r in horizon:
        assert 0 < float(r["median_ms"]) <= float(r["p95_ms"]) < 1e4 and int(r["solves"]) > 0 and int(r["failures"]) == 0
    assert (folder / "train_scaling.png").stat().st_size > 1000 and (folder / "mpc_horizon.png").stat().st_size > 1000


def test_quick_paper_study_writes_table_curves_and_trajectories(tmp_path):
    from studies import paper

    summary = paper.run(str(tmp_path), quick=True, runs=str(tmp_path / "no_runs"))
    folder = tmp_path / "paper"
    assert summary.startswith("paper: CoLF one_goal")
    for name in ("paper_table.csv", "paper_table.md", "paper_seeds.csv", "learning_curves.png", "trajectories.png",
                 "success_vs_collisions.png", "provenance.json"):
        assert (folder / name).stat().st_size > 100, name
    rows = list(csv.DictReader(open(folder / "paper_table.csv")))
    assert len(rows) == 2 * len(paper.METHODS)
    seed_rows = list(csv.DictReader(open(folder / "paper_seeds.csv")))
    assert len(seed_rows) == len(rows)  # one seed in the quick protocol
    for r, s in zip(rows, seed_rows):
        assert (s["method"], s["scenario"], s["seed"]) == (r["method"], r["scenario"], "0")
        assert float(s["sr_075"]) == pytest.approx(float(r["sr_075_mean"]))
        collided, fallen, terminated = (float(s[k]) for k in ("robots_collided", "fallen", "terminated"))
        assert max(collided, fallen) <= terminated + 1e-6 <= collided + fallen + 2e-6  # both may end one episode
    for r in rows:
        for key in ("sr_065_mean", "sr_075_mean"):
            assert 0.0 <= float(r[key]) <= 1.0
        assert float(r["sr_065_mean"]) <= float(r["sr_075_mean"])
        assert 0.55 < float(r["ogd_mean_mean"]) < 10.0  # the box centre cannot come nearer than ~0.6 m
        # the row names the budget behind it: the shipped seed-0 checkpoints, about 23.6 M steps at 4,096 envs
        assert 23_000_000 < int(r["env_steps_per_seed"]) < 24_000_000 and r["num_envs"] == "4096"
        assert float(r["sr_075_per_seed"]) == pytest.approx(float(r["sr_075_mean"]), abs=0.005)
        assert 0.0 <= float(r["robots_collided_mean"]) <= 1.0


def test_learning_curves_line_up_by_env_steps_across_logging_intervals():
    """Seeds logged every iteration and every 10 iterations average as the same curve, y = steps / 1e6
    (a row-by-row mean would pair the sparse run's 3.3 M steps with the dense run's 0.33 M)."""
    from studies.paper import on_common_steps

    dense = np.arange(1, 1343) * 24_576
    sparse = dense[9::10]
    x, y = on_common_steps([(dense, dense / 1e6), (sparse, sparse / 1e6)], points=50)
    assert x[0] == sparse[0] and x[-1] == sparse[-1]
    np.testing.assert_allclose(y, np.broadcast_to(x / 1e6, y.shape), rtol=1e-9)
    with pytest.raises(ValueError, match="share no range"):
        on_common_steps([(dense[:10], dense[:10]), (dense[20:], dense[20:])])


def test_paper_study_runs_a_subset_of_methods_and_rejects_unknown_ones(tmp_path):
    from studies import paper

    paper.run(str(tmp_path), quick=True, runs=str(tmp_path / "no_runs"), methods=("mappo", "colf"))
    rows = list(csv.DictReader(open(tmp_path / "paper" / "paper_table.csv")))
    assert sorted({r["method"] for r in rows}) == ["CoLF", "MAPPO"] and len(rows) == 4
    with pytest.raises(ValueError, match="valid choices: mappo"):
        paper.run(str(tmp_path / "bad"), quick=True, methods=("colf", "ippo"))


def test_quick_misalignment_study_finds_the_two_goal_ambiguity(tmp_path):
    """Leader and follower start on opposite sides of the two green cylinders: each grounds the
    nearer one, so their goal estimates disagree by about the landmarks' 3 m spacing."""
    from studies import misalignment

    misalignment.run(str(tmp_path), quick=True)
    folder = tmp_path / "misalignment"
    assert (folder / "misalignment.png").stat().st_size > 1000
    rows = list(csv.DictReader(open(folder / "misalignment.csv")))
    assert [r["method"] for r in rows] == list(misalignment.METHODS)
    for r in rows:
        assert 0.0 <= float(r["disagreement_rate"]) <= 1.0 and 0.0 <= float(r["sr_065"]) <= 1.0
        assert float(r["both_estimated"]) > 0.5
        assert 1.0 < float(r["first_estimate_distance_mean_m"]) < 4.0


def test_quick_real_scenarios_study_covers_the_five_scenarios(tmp_path):
    from colf_mb.scenarios import REAL_WORLD
    from studies import real_scenarios

    real_scenarios.run(str(tmp_path), quick=True)
    rows = list(csv.DictReader(open(tmp_path / "real_scenarios" / "real_scenarios.csv")))
    assert len(rows) == len(REAL_WORLD) * len(real_scenarios.METHODS) == 10
    for r in rows:
        assert 0 <= int(r["fixed_successes"]) <= int(r["fixed_trials"]) == real_scenarios.QUICK["fixed"]
    assert (tmp_path / "real_scenarios" / "real_scenarios.png").stat().st_size > 1000


def test_quick_rigid_vs_free_study_compares_every_controller_in_both_modes(tmp_path):
    from studies import rigid_vs_free

    rigid_vs_free.run(str(tmp_path), quick=True)
    folder = tmp_path / "rigid_vs_free"
    rows = list(csv.DictReader(open(folder / "rigid_vs_free.csv")))
    assert {r["controller"] for r in rows} == set(rigid_vs_free.CONTROLLERS)
    assert {r["contact"] for r in rows} == {"attached", "free"}
    for r in rows:
        lo, sr, hi = float(r["sr_065_lo"]), float(r["sr_065"]), float(r["sr_065_hi"])
        assert 0.0 <= lo <= sr <= hi <= 1.0
        assert float(r["ogd_lo"]) <= float(r["ogd_mean"]) <= float(r["ogd_hi"])
        assert float(r["contact_losses_mean"]) >= 0.0
    assert (folder / "rigid_vs_free.png").stat().st_size > 1000


def test_rigid_vs_free_runs_its_cells_in_parallel_processes_with_the_serial_rows(tmp_path):
    """--jobs 2 over the quick grid of one controller: the same CSV as the serial run (rows in the
    grid's order, same numbers), and the figure and provenance from the same writers."""
    from studies import rigid_vs_free

    for jobs in (1, 2):
        rigid_vs_free.run(str(tmp_path / f"jobs{jobs}"), quick=True, controllers=["ff_leader_follower"], trials=2, jobs=jobs)
    serial, parallel = ((tmp_path / f"jobs{j}" / "rigid_vs_free" / "rigid_vs_free.csv").read_text() for j in (1, 2))
    # pool processes run 1 torch thread: same rows up to rounding, not bit for bit (assert_rows_close)
    assert_rows_close(list(csv.DictReader(io.StringIO(parallel))), list(csv.DictReader(io.StringIO(serial))))
    assert len(serial.strip().splitlines()) == 1 + len(rigid_vs_free.QUICK["contacts"])
    folder = tmp_path / "jobs2" / "rigid_vs_free"
    assert json.loads((folder / "provenance.json").read_text())["config"]["jobs"] == 2
    assert (folder / "rigid_vs_free.png").stat().st_size > 1000 and (folder / "rigid_vs_free.md").exists()


def _rigid_rows(controller, contact, trials):
    return [{"controller": controller, "contact": contact, "friction": f, "mass": m, "scenario": sc, "trials": trials,
             "sr_065": 0.5, "sr_065_lo": 0.25, "sr_065_hi": 0.75, "ogd_mean": 0.7, "ogd_lo": 0.6, "ogd_hi": 0.8,
             "contact_losses_mean": 1.0, "terminated": 0.0}
            for sc in ("side_goal", "one_goal") for f in (0.8, 0.3) for m in (20.0, 5.0)]


def test_rigid_vs_free_merge_orders_the_rows_of_several_runs_and_refuses_a_cell_twice(tmp_path):
    from studies import rigid_vs_free

    for name, rows in (("mpc", _rigid_rows("lf_mpc", "free", 20)), ("learned", _rigid_rows("colf", "attached", 100))):
        folder = tmp_path / name / "rigid_vs_free"
        folder.mkdir(parents=True)
        (folder / "rows_done.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
        (folder / "provenance.json").write_text(json.dumps({"config": {"trials": rows[0]["trials"]}}))
    sources = [str(tmp_path / n / "rigid_vs_free") for n in ("mpc", "learned")]
    summary = rigid_vs_free.merge(sources, str(tmp_path / "merged"))
    merged = tmp_path / "merged" / "rigid_vs_free"
    rows = list(csv.DictReader(open(merged / "rigid_vs_free.csv")))
    # CONTROLLERS order (colf before lf_mpc), then contact, friction, mass and goal as the grid lists them
    assert [r["controller"] for r in rows] == ["colf"] * 8 + ["lf_mpc"] * 8
    assert [(float(r["friction"]), float(r["mass"]), r["scenario"]) for r in rows[:4]] == [
        (0.3, 5.0, "one_goal"), (0.3, 5.0, "side_goal"), (0.3, 20.0, "one_goal"), (0.3, 20.0, "side_goal")]
    assert {r["trials"] for r in rows[:8]} == {"100"} and {r["trials"] for r in rows[8:]} == {"20"}
    provenance = json.loads((merged / "provenance.json").read_text())
    assert [p["config"]["trials"] for p in provenance["config"]["merged_from"]] == [20, 100]
    assert summary.startswith("rigid_vs_free: colf/attached: SR 0.50") and (merged / "rigid_vs_free.png").stat().st_size > 1000
    with pytest.raises(ValueError, match="is in both"):
        rigid_vs_free.merge([sources[0], sources[0]], str(tmp_path / "twice"))
    with pytest.raises(FileNotFoundError, match="rows_done.jsonl"):
        rigid_vs_free.merge([str(tmp_path)], str(tmp_path / "none"))


def test_rigid_vs_free_batched_group_gives_each_condition_its_single_cell_rows():
    """Two conditions (friction and mass both differ) in one environment of 2 x trials envs: each
    condition's block starts from the single-cell run's initial states (exactly) and gets its own
    box parameters (exactly), so its row equals that condition's row evaluated alone, up to the
    rounding that a batch of another size may do differently once the robots touch the box
    (:func:`helpers.assert_rows_close`; the two conditions' distances differ by 0.3 m or more)."""
    import torch

    from colf_mb.registry import make_controller
    from physics import EnvConfig, TransportEnv
    from studies import rigid_vs_free

    conditions, trials = [(0.3, 5.0), (0.8, 20.0)], 2
    env = rigid_vs_free.batched_env("free", "one_goal", conditions, trials, 3.0, "cpu")
    single = TransportEnv(EnvConfig(num_envs=trials, scenario="one_goal", seed=0))
    single.reset()
    for block in (slice(0, trials), slice(trials, 2 * trials)):
        assert torch.equal(env.goal_pos[block], single.goal_pos)
        assert torch.allclose(env.object_pose[block], single.object_pose, atol=1e-6)
        assert torch.allclose(env.robot_pose[block], single.robot_pose, atol=1e-6)
    assert env.box_mass.tolist() == [5.0, 5.0, 20.0, 20.0] and env.box_friction.tolist() == pytest.approx([0.3, 0.3, 0.8, 0.8])
    colf = make_controller("colf", "cpu")
    batched = rigid_vs_free.evaluate_cells(colf, "colf", "free", "one_goal", conditions, trials, 3.0, "cpu")
    alone = [row for c in conditions for row in rigid_vs_free.evaluate_cells(colf, "colf", "free", "one_goal", [c], trials, 3.0, "cpu")]
    assert_rows_close(batched, alone)
    assert [r["mass"] for r in batched] == [5.0, 20.0]
    assert abs(batched[0]["ogd_mean"] - batched[1]["ogd_mean"]) > 0.2  # the conditions matter, far beyond the tolerance


def test_rigid_vs_free_batch_option_keeps_the_table(tmp_path, monkeypatch):
    """batch="group" writes the same CSV as batch="cell" (rows in the grid's order, which
    interleaves the groups' scenarios), records the batch; unknown values are refused."""
    from studies import rigid_vs_free

    grid = {"contacts": ["free"], "frictions": [0.3, 0.8], "masses": [11.0], "scenarios": ["one_goal", "side_goal"], "episode_length_s": 0.5}
    for key, value in grid.items():
        monkeypatch.setitem(rigid_vs_free.QUICK, key, value)
    for batch in rigid_vs_free.BATCHES:
        rigid_vs_free.run(str(tmp_path / batch), quick=True, controllers=["colf"], trials=2, batch=batch)
    cell, group = ((tmp_path / b / "rigid_vs_free" / "rigid_vs_free.csv").read_text() for b in ("cell", "group"))
    # the same rows in the same order; numbers up to a batch size's rounding (assert_rows_close)
    assert_rows_close(list(csv.DictReader(io.StringIO(group))), list(csv.DictReader(io.StringIO(cell))))
    assert len(cell.strip().splitlines()) == 1 + 4
    assert json.loads((tmp_path / "group" / "rigid_vs_free" / "provenance.json").read_text())["config"]["batch"] == "group"
    # each finished unit's rows were appended as it finished (2 groups of 2 cells): the same 4 rows
    done = [json.loads(line) for line in (tmp_path / "group" / "rigid_vs_free" / "rows_done.jsonl").read_text().splitlines()]
    assert len(done) == 4 and {(r["scenario"], r["friction"], r["sr_065"]) for r in done} == {
        (r["scenario"], float(r["friction"]), float(r["sr_065"])) for r in csv.DictReader(io.StringIO(group))}
    assert [len(u[3]) for u in rigid_vs_free.work_units(rigid_vs_free.cells(rigid_vs_free.QUICK, ["colf"]), "group")] == [2, 2]
    with pytest.raises(ValueError, match="cell, group"):
        rigid_vs_free.run(str(tmp_path / "bad"), quick=True, controllers=["colf"], batch="per_env")
    assert not (tmp_path / "bad").exists()


def test_study_cli_parallel_options_are_checked():
    from typer.testing import CliRunner

    from colf_mb.cli import app

    cli = CliRunner()
    assert cli.invoke(app, ["study", "scaling", "--jobs", "2"]).exit_code != 0
    assert cli.invoke(app, ["study", "rigid_vs_free", "--jobs", "0"]).exit_code != 0
    assert cli.invoke(app, ["study", "scaling", "--batch", "group"]).exit_code != 0
    # the studies' ValueErrors are usage errors (exit 2, one line; see colf_mb.cli_errors)
    out = cli.invoke(app, ["study", "rigid_vs_free", "--batch", "per_env"], env={"COLUMNS": "400"})
    assert out.exit_code == 2 and "cell, group" in out.output and "Traceback" not in out.output
    out = cli.invoke(app, ["study", "rigid_vs_free", "--controllers", "no_such_controller"], env={"COLUMNS": "400"})
    assert out.exit_code == 2 and "got no_such_controller; pick from the registered ones" in out.output
    assert cli.invoke(app, ["study", "scaling", "--merge", "a,b"]).exit_code != 0
    assert cli.invoke(app, ["study", "misalignment", "--scenarios", "single_fridge"]).exit_code != 0
    out = cli.invoke(app, ["study", "real_scenarios", "--methods", "ppo"])
    assert out.exit_code != 0 and "mappo_aac, colf" in out.output
    out = cli.invoke(app, ["study", "real_scenarios", "--scenarios", "garage"])
    assert out.exit_code != 0 and "single_fridge" in str(out.exception) + out.output


def test_paper_study_executions_and_their_perception():
    from studies import paper

    assert paper.parse_executions("all") == ["ground_truth", "perception", "leader_oracle"]
    assert paper.parse_executions("both") == ["ground_truth", "perception"]
    assert paper.parse_executions("leader_oracle,ground_truth") == ["leader_oracle", "ground_truth"]
    with pytest.raises(ValueError, match="valid choices: ground_truth, perception, leader_oracle"):
        paper.parse_executions("oracle")
    perceive = paper.perception_config({"perception_every": 5, "camera": "paper"}, "perception")
    oracle = paper.perception_config({"perception_every": 5}, "leader_oracle")
    assert (perceive.leader, perceive.every, perceive.camera.width, oracle.leader, oracle.camera.width) == ("perceive", 5, 1280, "oracle", 96)
    assert perceive.follower_searches_goal is None  # decided per method by the wrapper
    for bad, match in (({"checkpoints": "mine"}, "valid choices: runs, shipped"), ({"camera": "hd"}, "valid choices: fast, paper"),
                       ({"trials": 0}, "positive integer")):
        with pytest.raises(ValueError, match=match):
            paper.run("unused", quick=True, **bad)


def test_quick_legged_study_measures_tracking_and_pushing(tmp_path):
    pytest.importorskip("mujoco")
    from studies import legged

    summary = legged.run(str(tmp_path), quick=True)
    rows = list(csv.DictReader(open(tmp_path / "legged" / "tracking.csv")))
    assert [r["command"] for r in rows] == ["forward 0.5 m/s", "sideways 0.3 m/s", "turning 0.8 rad/s"]
    for r in rows:  # the targets, at the quick size: tracking error under 15 %, no falls
        assert 0.0 <= float(r["mean_error"]) < 0.15 and int(r["falls"]) == 0
    push = list(csv.DictReader(open(tmp_path / "legged" / "pushing_envs.csv")))
    assert len(push) == 2 and all(float(p["moved_m"]) > 0.6 and p["fell"] == "False" for p in push)
    assert (tmp_path / "legged" / "legged.png").stat().st_size > 0 and "2 of 2 above 0.6 m" in summary


def test_quick_transfer_study_runs_base_made_controllers_on_both_robots(tmp_path):
    pytest.importorskip("mujoco")
    from studies import transfer

    transfer.run(str(tmp_path), quick=True, controllers=["colf", "ff_leader_follower"])
    rows = list(csv.DictReader(open(tmp_path / "transfer" / "transfer.csv")))
    assert {(r["controller"], r["robot"], r["contact"]) for r in rows} == {
        (c, robot, contact) for c in ("colf", "ff_leader_follower") for robot in ("base", "legged") for contact in ("attached", "free")}
    for r in rows:
        values = [float(r[k]) for k in ("sr_065", "sr_075", "ogd_mean", "fallen", "robots_collided", "contact_losses_mean")]
        assert all(math.isfinite(v) for v in values)
        assert float(r["sr_065_lo"]) <= float(r["sr_065"]) <= float(r["sr_065_hi"])
        assert 0.0 < float(r["ogd_mean"]) < 5.0
    assert (tmp_path / "transfer" / "transfer.png").stat().st_size > 0


def test_quick_transfer_study_perceives_on_both_robots(tmp_path, monkeypatch):
    """Issue 21's perception cells: the same controller with both robots perceiving (builtin grounder,
    onboard cameras; on legs the camera rides the trunk) beside ground truth, one table; a bad
    execution or camera is refused with the valid choices."""
    pytest.importorskip("mujoco")
    from studies import transfer

    monkeypatch.setitem(transfer.QUICK, "contacts", ["attached"])
    summary = transfer.run(str(tmp_path), quick=True, controllers=["lf_mpc"], execution="ground_truth,perception")
    rows = list(csv.DictReader(open(tmp_path / "transfer" / "transfer.csv")))
    assert [(r["execution"], r["robot"]) for r in rows] == [
        ("ground_truth", "base"), ("ground_truth", "legged"), ("perception", "base"), ("perception", "legged")]
    for r in rows:
        assert 0.0 <= float(r["sr_065"]) <= 1.0 and 0.0 < float(r["ogd_mean"]) < 5.0
        if r["execution"] == "perception":  # the perception report's errors and search shares, finite
            errors = [float(r[k]) for k in ("object_error_median_m", "goal_error_median_m")]
            assert all(math.isfinite(e) and 0.0 <= e < 3.0 for e in errors)
            assert 0.0 <= float(r["object_searching"]) <= 1.0 and 0.0 <= float(r["goal_searching"]) <= 1.0
        else:  # ground truth has no perception columns: empty, not made up
            assert r["object_error_median_m"] == ""
    assert "lf_mpc (perception)" in summary and (tmp_path / "transfer" / "transfer.png").stat().st_size > 0
    with pytest.raises(ValueError, match="valid choices: ground_truth, perception, leader_oracle"):
        transfer.run(str(tmp_path / "bad"), quick=True, controllers=["lf_mpc"], execution="camera")
    with pytest.raises(ValueError, match="valid choices: fast, paper"):
        transfer.run(str(tmp_path / "bad"), quick=True, controllers=["lf_mpc"], execution="perception", camera="hd")


def test_quick_paper_and_real_scenarios_studies_run_on_the_legged_robots(tmp_path):
    """Issue 21: ``--robot legged``: the same checkpoints on the Go1-class quadrupeds, finite tables."""
    pytest.importorskip("mujoco")
    from studies import paper, real_scenarios

    paper.run(str(tmp_path), quick=True, runs=str(tmp_path / "no_runs"), methods=("colf",), figures=False, robot="legged")
    rows = list(csv.DictReader(open(tmp_path / "paper" / "paper_table.csv")))
    assert [r["scenario"] for r in rows] == ["one_goal", "two_goal"]
    assert all(math.isfinite(float(r["ogd_mean_mean"])) and 0 <= float(r["sr_075_mean"]) <= 1 for r in rows)
    assert json.loads((tmp_path / "paper" / "provenance.json").read_text())["config"]["robot"] == "legged"
    real_scenarios.run(str(tmp_path), quick=True, methods=("colf",), scenarios=("single_fridge",), robot="legged")
    rows = list(csv.DictReader(open(tmp_path / "real_scenarios" / "real_scenarios.csv")))
    assert len(rows) == 1 and 0 <= int(rows[0]["fixed_successes"]) <= int(rows[0]["fixed_trials"])
    with pytest.raises(ValueError, match="robot model"):
        paper.run(str(tmp_path / "bad"), quick=True, methods=("colf",), robot="wheeled")


@pytest.fixture(scope="module")
def tiny_legged_run(tmp_path_factory):
    """A CoLF run trained on the legged robots for one iteration of 4 x 4 env-steps (its numbers do not matter)."""
    pytest.importorskip("mujoco")
    from typer.testing import CliRunner

    from colf_mb.cli import app

    out = tmp_path_factory.mktemp("legged_runs")
    result = CliRunner().invoke(app, ["train", "--method", "colf", "--robot", "legged", "--num-envs", "4", "--num-steps-per-env", "4",
                                      "--total-steps", "16", "--hidden-dims", "16,16", "--no-progress", "--out", str(out), "--run-name", "colf_legged"])
    assert result.exit_code == 0, result.output
    return out / "colf_legged"


def test_quick_transfer_study_puts_policies_made_on_legs_beside_the_base_ones(tmp_path, monkeypatch, tiny_legged_run):
    """Issue 21's legged-on-legged column: a policy trained with --robot legged runs on legs only, in
    the same cells as the base-made one; a base-trained checkpoint is refused as a legged one."""
    from studies import transfer
    from studies.pack_runs import run_env

    monkeypatch.setitem(transfer.QUICK, "contacts", ["attached"])
    summary = transfer.run(str(tmp_path), quick=True, controllers=["colf"], legged_checkpoints=[str(tiny_legged_run)])
    rows = list(csv.DictReader(open(tmp_path / "transfer" / "transfer.csv")))
    assert [(r["controller"], r["made_on"], r["robot"]) for r in rows] == [
        ("colf", "base", "base"), ("colf", "base", "legged"), ("colf", "legged", "legged")]
    assert all(0.0 <= float(r["sr_065"]) <= 1.0 and 0.0 < float(r["ogd_mean"]) < 5.0 for r in rows)
    assert "colf made on legs" in summary
    config = json.loads((tmp_path / "transfer" / "provenance.json").read_text())["config"]
    assert "colf_legged" in config["legged_checkpoints"]["colf"]
    assert run_env(tiny_legged_run) == {"robot": "legged", "locomotion": "trot", "command_shaping": "none", "base_load_compensation": True}  # studies/pack_runs.py evaluates it on legs
    with pytest.raises(ValueError, match="trained on robot 'base'; give checkpoints of colf-mb train --robot legged"):
        transfer.run(str(tmp_path / "bad"), quick=True, controllers=["colf"], legged_checkpoints=["colf"])


def test_select_checkpoints_evaluates_a_run_under_the_locomotion_it_trained_under(tmp_path, tiny_legged_run):
    """A run trained with --locomotion learned is scored under that locomotion, not the trot: the
    selector's numbers are evaluate()'s with the run's robot and locomotion, and a run whose policy
    file is gone is refused with its path instead of being scored under the trot."""
    from colf_mb.evaluation import evaluate
    from rl.policy import LearnedPolicy
    from studies.pack_runs import run_env
    from studies.select_checkpoints import select

    def run_under(name: str, locomotion: str) -> Path:
        run = tmp_path / name / "runs" / "colf"
        shutil.copytree(tiny_legged_run, run)
        config = json.loads((run / "config.json").read_text())
        config["env"]["locomotion"] = locomotion
        (run / "config.json").write_text(json.dumps(config))
        return run

    run = run_under("learned", "learned")
    assert run_env(run) == {"robot": "legged", "locomotion": "learned", "command_shaping": "none", "base_load_compensation": True}
    picked = select(run.parent, every=1, trials=2, seed=3, episode_length_s=1.0, out=tmp_path / "sel")["runs"]["colf"]["evaluations"][0]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as in the selection's workers
    try:
        here = evaluate(LearnedPolicy(picked["checkpoint"]), trials=2, seed=3, episode_length_s=1.0, robot="legged", locomotion="learned")
    finally:
        torch.set_num_threads(threads)
    assert {k: picked[k] for k in ("sr_075", "ogd_mean", "fallen")} == {k: here[k] for k in ("sr_075", "ogd_mean", "fallen")}
    gone = run_under("gone", str(tmp_path / "deleted" / "policy.npz"))
    with pytest.raises(ValueError, match=r"locomotion policy '.*deleted/policy.npz' does not exist"):
        select(gone.parent, every=1, trials=2, seed=3, episode_length_s=1.0, out=tmp_path / "sel2")


def test_run_env_reads_the_base_drive_a_run_trained_under(tmp_path):
    from studies.pack_runs import run_env

    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"env": {"robot": "base", "command_shaping": "trot", "base_load_compensation": False}}))
    assert run_env(run) == {"robot": "base", "locomotion": "trot", "command_shaping": "trot", "base_load_compensation": False}
    (run / "config.json").write_text(json.dumps({"env": {"robot": "base"}}))  # a run from before the field
    assert run_env(run) == {"robot": "base", "locomotion": "trot", "command_shaping": "none", "base_load_compensation": True}


def test_a_policy_made_on_legs_evaluates_with_the_same_json_keys_as_a_base_one(tiny_legged_run):
    """colf-mb eval --robot legged of a legged-trained run gives the keys of the shipped base policy's
    evaluation (issue 21's shipped legged checkpoint will be read the same way)."""
    from typer.testing import CliRunner

    from colf_mb.cli import app

    common = ["--trials", "2", "--episode-length-s", "1", "--json"]
    legged = CliRunner().invoke(app, ["eval", "--checkpoint", str(tiny_legged_run), "--robot", "legged", *common])
    base = CliRunner().invoke(app, ["eval", "--checkpoint", "colf", *common])
    assert legged.exit_code == 0 and base.exit_code == 0, legged.output + base.output
    a, b = json.loads(legged.output.strip().splitlines()[-1]), json.loads(base.output.strip().splitlines()[-1])
    assert a.keys() == b.keys() and a["method"] == b["method"] == "colf"
    assert all(math.isfinite(a[k]) for k in ("sr_065", "sr_075", "ogd_mean"))


def test_quick_rigid_vs_free_runs_on_the_legged_robots(tmp_path):
    """Issue 21: rigid_vs_free --robot legged, one environment per cell with the box's mass and friction
    built into the scene; finite rows for both contact modes, the robot in the provenance."""
    pytest.importorskip("mujoco")
    from studies import rigid_vs_free

    summary = rigid_vs_free.run(str(tmp_path), quick=True, controllers=["colf"], trials=2, robot="legged")
    rows = list(csv.DictReader(open(tmp_path / "rigid_vs_free" / "rigid_vs_free.csv")))
    assert [(r["controller"], r["contact"]) for r in rows] == [("colf", "attached"), ("colf", "free")]
    assert all(0.0 <= float(r["sr_065"]) <= 1.0 and 0.0 < float(r["ogd_mean"]) < 5.0 for r in rows)
    assert json.loads((tmp_path / "rigid_vs_free" / "provenance.json").read_text())["config"]["robot"] == "legged"
    assert summary.startswith("rigid_vs_free: colf/attached")
    env = rigid_vs_free.batched_env("free", "one_goal", [(0.3, 5.0)], 2, 1.0, "cpu", robot="legged")
    assert torch.allclose(env.box_mass, torch.full((2,), 5.0), rtol=1e-4)  # the cell's mass, built in


def test_select_checkpoints_ranks_each_runs_checkpoints_on_the_selection_set_and_packs_the_picks(tmp_path):
    """studies/select_checkpoints.py: every checkpoint of a run evaluated on the selection trial set
    (in a worker process; the same numbers as evaluating it here), ranked by SR<0.75 then falls, the
    picks packed without optimiser state; bad arguments refused with the values."""
    import torch
    from typer.testing import CliRunner

    from colf_mb.cli import app
    from colf_mb.evaluation import evaluate
    from rl.policy import LearnedPolicy
    from studies.select_checkpoints import finished, ranking, select

    runs = tmp_path / "runs"
    result = CliRunner().invoke(app, ["train", "--method", "colf", "--num-envs", "4", "--num-steps-per-env", "4", "--total-steps", "48",
                                      "--hidden-dims", "16,16", "--save-interval", "1", "--no-progress", "--out", str(runs), "--run-name", "tiny"])
    assert result.exit_code == 0, result.output
    sel = select(runs, every=1, trials=3, seed=7, episode_length_s=0.5, top=2, pack=True, out=tmp_path / "sel",
                 report_seeds=(8, 9), report_trials=2)
    evals = sel["runs"]["tiny"]["evaluations"]
    assert [r["iteration"] for r in evals] == [1, 2, 3]
    assert sel["runs"]["tiny"]["best"] == ranking(evals)[:2]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as in the selection's workers: the same machine, batch and thread count
    try:
        here = evaluate(LearnedPolicy(evals[1]["checkpoint"]), scenario="one_goal", trials=3, seed=7, episode_length_s=0.5)
    finally:
        torch.set_num_threads(threads)
    assert {k: evals[1][k] for k in ("sr_075", "ogd_mean", "fallen")} == {k: here[k] for k in ("sr_075", "ogd_mean", "fallen")}
    # the pick reported on other trial sets: per seed as evaluate() gives it, and their mean
    report = sel["runs"]["tiny"]["report"]
    assert report["iteration"] == sel["runs"]["tiny"]["best"][0]["iteration"] and [r["seed"] for r in report["per_seed"]] == [8, 9]
    torch.set_num_threads(1)
    try:
        seed9 = evaluate(LearnedPolicy(report["checkpoint"]), scenario="one_goal", trials=2, seed=9, episode_length_s=0.5)
    finally:
        torch.set_num_threads(threads)
    assert report["per_seed"][1]["ogd_mean"] == seed9["ogd_mean"]
    assert report["ogd_mean"] == pytest.approx((report["per_seed"][0]["ogd_mean"] + seed9["ogd_mean"]) / 2)
    assert "Report sets" in (tmp_path / "sel" / "selection.md").read_text()
    assert json.loads((tmp_path / "sel" / "selection.json").read_text())["runs"]["tiny"]["report"]["per_seed"][1]["seed"] == 9
    with pytest.raises(ValueError, match=r"not the selection seed 7.*got seeds \[7, 8\], 2 trials"):
        select(runs, every=1, trials=3, seed=7, report_seeds=(7, 8), report_trials=2)
    for r in sel["runs"]["tiny"]["best"]:
        packed = torch.load(tmp_path / "sel" / "picked" / "tiny" / Path(r["checkpoint"]).name, map_location="cpu", weights_only=False)
        assert "optimizer" not in packed and packed["iteration"] == r["iteration"]
    assert (tmp_path / "sel" / "selection.md").read_text().count("| tiny |") == 3  # the top 2, then the report row
    # --watch on a finished run (its final.pt written) evaluates what is there and stops
    watched = select(runs, every=3, trials=3, seed=7, episode_length_s=0.5, watch=True, idle_s=60.0, out=tmp_path / "watch")
    assert [r["iteration"] for r in watched["runs"]["tiny"]["evaluations"]] == [3]
    assert watched["runs"]["tiny"]["evaluations"][0]["sr_075"] == evals[2]["sr_075"]
    # --watch started before the trainings made their output folder waits for it (up to --idle-s), then goes on
    import threading
    later = tmp_path / "later"
    timer = threading.Timer(3.0, lambda: os.rename(shutil.copytree(runs, tmp_path / "staging"), later))  # appears whole
    timer.start()
    try:
        waited = select(later, every=3, trials=3, seed=7, episode_length_s=0.5, watch=True, idle_s=60.0, out=tmp_path / "w2")
    finally:
        timer.join()
    assert waited["runs"]["tiny"]["evaluations"][0]["sr_075"] == evals[2]["sr_075"]
    with pytest.raises(FileNotFoundError, match=r"runs folder not found: .*never \(waited 1 s for it: --idle-s\)"):
        select(tmp_path / "never", every=3, trials=3, watch=True, idle_s=1.0)
    # a resumed run keeps its first segment's final.pt while it writes newer checkpoints: not finished until it ends again
    tiny = runs / "tiny" / "checkpoints"
    assert finished(runs / "tiny")
    shutil.copy(tiny / "model_000003.pt", tiny / "model_000004.pt")
    final_time = (tiny / "final.pt").stat().st_mtime
    os.utime(tiny / "model_000004.pt", (final_time + 10, final_time + 10))
    assert not finished(runs / "tiny")
    os.utime(tiny / "final.pt", (final_time + 20, final_time + 20))
    assert finished(runs / "tiny")
    # while a process trains it (resumed, before its first new checkpoint) it is not finished, whatever the file times
    from rl import run_folder
    assert not (runs / "tiny" / run_folder.TRAINING).exists()  # the training removed its marker when it ended
    run_folder.mark_training(runs / "tiny")
    assert run_folder.is_training(runs / "tiny") and not finished(runs / "tiny")
    run_folder.clear_training(runs / "tiny")
    assert finished(runs / "tiny")
    gone = subprocess.Popen([sys.executable, "-c", "import sys; from rl import run_folder; run_folder.mark_training(sys.argv[1])", str(runs / "tiny")])
    assert gone.wait() == 0
    assert (runs / "tiny" / run_folder.TRAINING).exists() and not run_folder.is_training(runs / "tiny")  # a dead trainer's marker
    assert finished(runs / "tiny")
    (runs / "tiny" / run_folder.TRAINING).unlink()
    # another host's marker is believed while it is refreshed (the trainer touches it every iteration), not when stale
    marker = runs / "tiny" / run_folder.TRAINING
    marker.write_text(json.dumps({"host": "another-host", "pid": 1}) + "\n")
    assert run_folder.is_training(runs / "tiny") and not finished(runs / "tiny")
    old = time.time() - run_folder.FOREIGN_MARKER_STALE_S - 60.0
    os.utime(marker, (old, old))
    assert not run_folder.is_training(runs / "tiny") and finished(runs / "tiny")
    run_folder.refresh_training(runs / "tiny")
    assert run_folder.is_training(runs / "tiny")
    marker.unlink()
    run_folder.refresh_training(runs / "tiny")  # a missing marker stays missing
    assert not marker.exists()
    rows = [dict(iteration=i, sr_075=s, fallen=f) for i, s, f in [(50, 0.2, 0.1), (100, 0.4, 0.3), (150, 0.4, 0.1), (200, 0.2, 0.1)]]
    assert [r["iteration"] for r in ranking(rows)] == [150, 100, 200, 50]
    with pytest.raises(ValueError, match="at least 1, got 0, 3, 1, 3"):
        select(runs, every=0, trials=3)
    with pytest.raises(FileNotFoundError, match="multiple of 1000"):
        select(runs, every=1000, trials=3, out=tmp_path / "none")


def test_batch_table_prints_each_arms_mean_and_spread_over_its_seeds(tmp_path, capsys):
    from studies.batch_table import print_batch

    def ev(sr):
        return {"sr_065": sr - 0.1, "sr_075": sr, "ogd_mean": 0.8, "fallen": 0.2, "fallen_leader": 0.05,
                "fallen_follower": 0.15, "robots_collided": 0.1}

    (tmp_path / "r").mkdir()
    (tmp_path / "evals100").mkdir()
    picks, report = {}, {"a_seed0": (0.7, 0.8, 0.9), "a_seed1": (0.5, 0.6, 0.7)}
    for run, srs in report.items():
        picks[run] = {"iteration": 100, "sr_075": 0.9, "fallen": 0.2}
        (tmp_path / "r" / f"train_{run}.log").write_text('run folder: x\n{"iteration": 120, "env_steps": 2949120}\n')
        for s, sr in zip((100, 101, 102), srs):
            (tmp_path / "evals100" / f"pick_{run}_it100_s{s}.json").write_text("warning line\n" + json.dumps(ev(sr)) + "\n")
        rows = [{"policy/std_leader": 0.4, "policy/std_follower": 0.5, "loss/cross_entropy": 6.0, "step/r_obj": 1.0,
                 "policy/approx_kl_leader": 0.01, "policy/approx_kl_follower": k} for k in (0.01, 0.02, 0.03)]
        (tmp_path / "runs" / run).mkdir(parents=True)
        (tmp_path / "runs" / run / "scalars.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (tmp_path / "picks.json").write_text(json.dumps(picks))
    print_batch(tmp_path, {0: 10e6, 1: 20e6}, samples=1000)
    out = capsys.readouterr().out
    # seed 0's pick at 10 M + 100 x 1000 env-steps, its report mean 0.80; no finals evaluated
    assert "| a_seed0 | 10.0 M | 100 (10.1 M) | 0.90 | 0.70 | 0.80 | 0.80 | 0.20 (0.05 / 0.15) | 0.10 | 0.70 / 0.80 / 0.90 | 120 (12.9 M) | - | - |" in out
    # the arm over its two seeds: mean(0.8, 0.6) = 0.70, std 0.14
    assert "pick, a: SR<0.75 0.70 +- 0.14 over 2 seed(s) (SR<0.65 0.60)" in out
    assert "approx-KL median leader 0.0100, follower 0.0200" in out
