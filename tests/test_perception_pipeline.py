"""The perception pipeline in the environment: misalignment, search, observation swap, evaluation, CLI."""

import json

import pytest
import torch
from typer.testing import CliRunner

from colf_mb.cli import app
from colf_mb.evaluation import evaluate
from colf_mb.perception.grounding import BuiltinGrounder
from colf_mb.perception.pipeline import Perception, PerceptionConfig, truth_in_robot_frame
from colf_mb.perception.wrapper import PerceivingController
from tests.helpers import ObservationRecorder
from physics import EnvConfig, TransportEnv


@pytest.fixture(scope="module")
def grounder():
    return BuiltinGrounder()


Recorder = ObservationRecorder


def _two_goal_env(robots):
    env = TransportEnv(EnvConfig(num_envs=1, scenario="two_goal"))
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]]), torch.tensor([robots]), torch.tensor([[[0.5, -1.5], [0.5, 1.5]]]), goal_index=0)
    return env


def test_two_robots_at_different_viewpoints_disagree_on_the_goal_by_more_than_1_m(grounder):
    """Each robot sees only the green cylinder on its side: same text, goal estimates 3 m apart."""
    env = _two_goal_env([[-1.5, -3.0, 0.2], [-1.5, 3.0, -0.2]])
    perception = Perception(env, PerceptionConfig(), grounder)
    perception.perceive()
    goal = perception.trackers["goal"]
    assert goal.seen.all()
    leader, follower = goal.world_xy[0]
    assert (leader - torch.tensor([0.5, -1.5])).norm() < 0.15
    assert (follower - torch.tensor([0.5, 1.5])).norm() < 0.15
    assert (leader - follower).norm() > 1.0


def test_wrapper_feeds_estimates_and_rotates_robots_that_have_not_seen_their_targets(grounder):
    """The leader faces the box and the landmark; the follower faces away: the leader's controller
    action goes through with perceived o_obj / o_goal, the follower spins in place."""
    env = TransportEnv(EnvConfig(num_envs=1, scenario="one_goal"))
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]]), torch.tensor([[[-3.0, -0.6, 0.15], [-2.5, 2.0, 1.57]]]), torch.tensor([[[0.5, 0.0]]]))
    inner = Recorder()
    wrapped = PerceivingController(inner, PerceptionConfig(search_rate=0.8), grounder)
    wrapped.reset(env)
    actions = wrapped.act(env, env.observe())
    assert actions[0, 0].tolist() == pytest.approx([0.1, 0.1, 0.1])
    assert actions[0, 1].tolist() == pytest.approx([0.0, 0.0, 0.8])
    o_obj, o_goal = truth_in_robot_frame(env)
    seen = inner.seen[0]
    assert (seen["leader"][0, 0:2] - o_obj[0, 0]).norm() < 0.15
    assert (seen["leader"][0, 2:4] - o_goal[0, 0]).norm() < 0.15
    assert seen["follower"][0, 0:2].tolist() == [0.0, 0.0]  # nothing seen yet
    stats = wrapped.stats()
    assert stats["object"]["detected"] == 0.5 and stats["object"]["searching"] == 0.5
    assert stats["object"]["leader"]["detected"] == 1.0 and stats["object"]["follower"]["searching"] == 1.0


def test_held_estimates_follow_the_robot_and_new_episodes_forget_them(grounder):
    env = TransportEnv(EnvConfig(num_envs=1, scenario="one_goal"))
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]]), torch.tensor([[[-3.0, -0.6, 0.15], [-2.5, 2.0, 1.57]]]), torch.tensor([[[0.5, 0.0]]]))
    wrapped = PerceivingController(Recorder(), PerceptionConfig(every=1000), grounder)  # perceives only at the first step
    wrapped.reset(env)
    obs = env.observe()
    for _ in range(25):
        obs, *_ = env.step(wrapped.act(env, obs))
    est, _ = wrapped.perception.estimates()
    o_obj, _ = truth_in_robot_frame(env)
    assert (est[0, 0] - o_obj[0, 0]).norm() < 0.15  # the held estimate moved with the leader
    moved = (env.robot_pose[0, 0, :2] - torch.tensor([-3.0, -0.6])).norm()
    assert moved > 0.05
    env.episode_step.zero_()
    actions = wrapped.act(env, obs)  # a new episode (no perception this step): the estimates are gone
    assert not wrapped.perception.trackers["object"].seen.any()
    assert actions[0, :, 2].tolist() == pytest.approx([0.8, 0.8])


def test_evaluation_with_perception_reports_detection_statistics():
    out = evaluate(Recorder(), scenario="one_goal", trials=2, seed=0, perception="builtin", episode_length_s=0.1)
    assert out["perception_mode"] == "builtin" and out["trials"] == 2
    stats = out["perception"]
    assert stats["perception_steps"] == 5
    for target in ("object", "goal"):
        assert sum(stats[target][k] for k in ("detected", "held", "searching")) == pytest.approx(1.0)
        assert stats[target]["steps"] == 5 * 2 * 2
    with pytest.raises(ValueError, match="valid choices: oracle, builtin, clipseg"):
        evaluate(Recorder(), scenario="one_goal", trials=1, perception="vlm")


def test_perceive_command_prints_per_robot_estimate_truth_and_error():
    result = CliRunner().invoke(app, ["perceive", "--scenario", "one_goal", "--text", "Red box", "--json", "--face-object"])
    assert result.exit_code == 0, result.output
    out = json.loads(result.output.strip().splitlines()[-1])
    assert [r["robot"] for r in out["robots"]] == [0, 1]
    for r in out["robots"]:
        assert r["found"] and r["truth_object"] == "box"
        assert r["error_m"] < 0.15
        assert ((r["estimate"][0] - r["truth"][0]) ** 2 + (r["estimate"][1] - r["truth"][1]) ** 2) ** 0.5 == pytest.approx(r["error_m"], abs=1e-3)


def test_render_command_writes_a_png(tmp_path):
    out = tmp_path / "views.png"
    result = CliRunner().invoke(app, ["render", "--scenario", "two_goal", "--face-goal", "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000


def test_object_touch_puts_the_box_estimate_at_the_contact_distance(grounder):
    """The leader sees the box from 1.2 m, walks into it and perceives again while touching it: with
    ``object_touch`` its estimate sits at the contact distance (0.30 + 0.295 m on ``base``) on its bearing,
    within 0.15 m of the true centre."""
    env = TransportEnv(EnvConfig(num_envs=1, scenario="one_goal"))
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]]), torch.tensor([[[-2.4, 0.0, 0.0], [-2.5, 2.0, 1.57]]]), torch.tensor([[[0.5, 0.0]]]))
    perception = Perception(env, PerceptionConfig(object_touch=True), grounder)
    perception.perceive()
    tracker = perception.trackers["object"]
    assert tracker.seen[0, 0] and tracker.touched.sum() == 0
    forward = torch.tensor([[[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    for _ in range(150):
        env.step(forward)
        if env.box_contact[0, 0]:
            break
    assert env.box_contact[0, 0] and not env.box_contact[0, 1]
    perception.perceive()
    estimate, robot = tracker.world_xy[0, 0], env.robot_pose[0, 0, :2]
    assert perception.object_range == pytest.approx(0.595)
    assert (estimate - robot).norm().item() == pytest.approx(0.595, abs=1e-5)
    assert (estimate - env.object_pose[0, :2]).norm() < 0.15
    stats = perception.stats()
    assert stats["object_touch"] and stats["object_range_m"] == pytest.approx(0.595)
    assert stats["object"]["leader"]["touched"] == pytest.approx(0.5) and stats["object"]["follower"]["touched"] == 0.0
