"""`colf-mb play`: an episode's top-down animation."""

import json

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from colf_mb.cli import app
from colf_mb.play import save_animation


def test_animation_has_a_frame_per_every_steps_and_the_last_state(tmp_path):
    steps = 23
    obj = np.zeros((steps, 1, 3))
    obj[:, 0, 0] = np.linspace(-1.0, 0.0, steps)  # the box slides 1 m towards the goal
    robots = np.zeros((steps, 1, 2, 3))
    robots[:, 0, :, 0] = obj[:, :, 0] - 0.7
    robots[:, 0, 1, 1] = 0.6
    path = save_animation(obj, robots, np.array([[[0.5, 0.0]]]), 0, tmp_path / "a.gif", dt=0.02, every=5, fps=10)
    image = Image.open(path)
    assert image.n_frames == 6  # steps 0, 5, 10, 15, 20 and the last one, 22
    image.seek(image.n_frames - 1)
    last = np.asarray(image.convert("RGB"))
    image.seek(0)
    assert np.abs(np.asarray(image.convert("RGB")).astype(int) - last.astype(int)).sum() > 0  # the scene moved
    with pytest.raises(ValueError, match=r"\.gif or \.mp4"):
        save_animation(obj, robots, np.array([[[0.5, 0.0]]]), 0, tmp_path / "a.png", dt=0.02)


def test_cli_play_writes_the_animation_and_prints_the_metrics(tmp_path):
    out = tmp_path / "ff.gif"
    result = CliRunner().invoke(app, ["play", "--controller", "ff_leader_follower", "--contact", "attached",
                                      "--episode-length-s", "0.5", "--every", "5", "--out", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output.strip().splitlines()[-1])
    assert report["animation"] == str(out) and report["trials"] == 1 and report["frames"] == 6  # 25 steps: 0, 5, ..., 20, 24
    assert Image.open(out).n_frames == report["frames"]
    bad = CliRunner().invoke(app, ["play"])
    assert bad.exit_code == 2 and "exactly one of --checkpoint and --controller" in bad.output


def test_play_writes_a_usd_stage_with_a_time_sample_per_frame(tmp_path):
    from pxr import Usd, UsdGeom

    from colf_mb.play import play
    from colf_mb.registry import make_agent

    agent = make_agent("", "ff_leader_follower", "cpu")
    report = play(agent, tmp_path / "ff.gif", contact="attached", episode_length_s=0.5, every=5, usd=tmp_path / "ff.usda")
    stage = Usd.Stage.Open(report["usd"])
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0, report["frames"] - 1)
    last = report["frames"] - 1
    ends, moved = [], 0  # every posed shape's final planar position; how many shapes moved
    for prim in stage.Traverse():
        translate = prim.GetAttribute("xformOp:translate")
        if translate and translate.GetNumTimeSamples() == report["frames"]:
            first, end = translate.Get(0), translate.Get(last)
            ends.append((end[0], end[1]))
            moved += (end - first).GetLength() > 1e-3
    from colf_mb.evaluation import evaluate

    rollout = evaluate(agent, "one_goal", 1, contact="attached", episode_length_s=0.5, record=True)["rollout"]
    # The stage ends where the recorded episode ends: the box and both robots (which walked towards it).
    for x_end, y_end in [rollout.object_traj[-1, 0, :2].tolist(), *rollout.robot_traj[-1, 0, :, :2].tolist()]:
        assert min(abs(x - x_end) + abs(y - y_end) for x, y in ends) < 1e-4
    assert moved >= 2
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.z
    with pytest.raises(ValueError, match=r"usd must be a \.usd, \.usda or \.usdc path, got"):
        play(agent, tmp_path / "x.gif", usd=tmp_path / "x.obj")


def test_goal_estimates_are_drawn_and_perceived_play_reports_its_perception(tmp_path):
    steps = 6
    obj = np.zeros((steps, 1, 3))
    robots = np.zeros((steps, 1, 2, 3))
    robots[:, 0, 1, 1] = 0.6
    goals = np.array([[[1.5, 0.0]]])
    plain = save_animation(obj, robots, goals, 0, tmp_path / "plain.gif", dt=0.02, every=5)
    estimates = np.zeros((steps, 1, 2, 2))
    estimates[:, 0, :, 0] = 1.0  # both robots place the goal at (1, 0)
    marked = save_animation(obj, robots, goals, 0, tmp_path / "marked.gif", dt=0.02, every=5, goal_estimates=estimates)
    a, b = (np.asarray(Image.open(p).convert("RGB")).astype(int) for p in (plain, marked))
    assert np.abs(a - b).sum() > 0  # the crosses are drawn
    with pytest.raises(ValueError, match=r"goal_estimates must be \[T, N, 2, 2\] with T = 6, got \(5, 1, 2, 2\)"):
        save_animation(obj, robots, goals, 0, tmp_path / "bad.gif", dt=0.02, goal_estimates=estimates[:5])

    out = tmp_path / "seen.gif"
    result = CliRunner().invoke(app, ["play", "--controller", "ff_leader_follower", "--perception", "builtin",
                                      "--episode-length-s", "0.2", "--every", "5", "--out", str(out)])
    assert result.exit_code == 0, result.output
    report = json.loads(result.output.strip().splitlines()[-1])
    assert report["perception_mode"] == "builtin" and report["controller"] == "ff_leader_follower+builtin"
    assert report["perception"]["grounder"] == "builtin" and report["perception"]["perception_steps"] == 10
    assert Image.open(out).n_frames == report["frames"]
    bad = CliRunner().invoke(app, ["play", "--controller", "ff_leader_follower", "--perception", "eyes"], env={"COLUMNS": "200"})
    assert bad.exit_code == 2 and "valid choices: oracle, builtin, clipseg" in bad.output
