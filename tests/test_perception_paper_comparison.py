"""Issue 19's perception pieces: who searches for the goal, the leader's oracle, the paper camera."""

import math

import pytest
import torch
from typer.testing import CliRunner

from colf_mb.cli import app
from colf_mb.evaluation import evaluate
from colf_mb.perception.camera import CAMERAS, PAPER_CAMERA, OnboardCameras, camera_spec, grounding_images
from colf_mb.perception.grounding import BuiltinGrounder
from colf_mb.perception.pipeline import PerceptionConfig, truth_in_robot_frame
from colf_mb.perception.wrapper import PerceivingController, follower_observes_goal
from tests.helpers import ObservationRecorder
from physics import EnvConfig, TransportEnv
from rl.policy import LearnedPolicy


@pytest.fixture(scope="module")
def grounder():
    return BuiltinGrounder()


Recorder = ObservationRecorder


def test_the_follower_searches_for_the_goal_exactly_where_its_policy_takes_one():
    takes_goal = {m: follower_observes_goal(LearnedPolicy(m)) for m in ("mappo", "mappo_aac", "colf", "colf_no_ce", "colf_no_aac")}
    assert takes_goal == {"mappo": True, "mappo_aac": True, "colf": False, "colf_no_ce": False, "colf_no_aac": False}
    assert follower_observes_goal(Recorder()) is False  # declares nothing: the object only, as before


def test_perception_refuses_a_follower_that_reads_the_box_velocity():
    """colf_motion's follower reads follower_motion, whose last two entries are the box's velocity:
    perception estimates positions only, so the wrapper refuses it and replace_targets never passes
    that group's ground truth on."""
    from types import SimpleNamespace

    from colf_mb.perception.pipeline import replace_targets

    motion = SimpleNamespace(name="colf_motion", sources={"leader": "leader", "follower": "follower_motion", "critic": "critic_aac"})
    with pytest.raises(ValueError, match="got a policy reading 'follower_motion' .the box's velocity., which perception does not "
                                         "estimate; evaluate colf_motion on ground truth .perception oracle."):
        PerceivingController(motion)
    env = TransportEnv(EnvConfig(num_envs=2))
    obs = env.reset()
    o_obj, o_goal = truth_in_robot_frame(env)
    swapped = replace_targets(obs, o_obj + 0.5, o_goal)
    assert "follower_motion" not in swapped and torch.allclose(swapped["follower"][:, :2], o_obj[:, 1] + 0.5)


def test_a_perceiving_mappo_follower_acquires_the_goal_within_the_same_search_time_as_the_leader(grounder):
    """one_goal, both robots facing 1.6 rad to the left of the landmark (mirror-image positions):
    each turns at 0.8 rad/s until it has seen everything its policy takes. The MAPPO follower takes
    the goal, so it searches for it as the leader does and first sees it when the leader does."""
    from colf_mb.evaluation import rollout

    trials = 3
    env = TransportEnv(EnvConfig(num_envs=trials, scenario="one_goal", episode_length_s=6.0))
    env.reset()
    xy = torch.tensor([[[-2.5 - 0.2 * k, -1.5 - 0.3 * k], [-2.5 - 0.2 * k, 1.5 + 0.3 * k]] for k in range(trials)])
    to_goal = torch.tensor([0.5, 0.0]) - xy
    yaw = torch.atan2(to_goal[..., 1], to_goal[..., 0]) + 1.6
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]] * trials), torch.cat([xy, yaw[..., None]], -1), env.goal_pos.clone())
    policy = PerceivingController(LearnedPolicy("mappo"), PerceptionConfig(every=5), grounder)
    rollout(env, policy)
    perception = policy.perception
    assert perception.follower_searches_goal
    goal = perception.stats()["goal"]
    for role in ("leader", "follower"):
        assert goal[role]["acquired"] == trials, role  # in every episode
        # about (2 pi - 1.6 - hfov / 2) / 0.8 rad/s = 4.9 s of turning
        assert 3.5 < goal[role]["search_time_s"] < 2 * math.pi / 0.8, role
    assert goal["follower"]["search_time_s"] == pytest.approx(goal["leader"]["search_time_s"], abs=0.21)  # two perception steps
    colf = PerceivingController(LearnedPolicy("colf"), PerceptionConfig(every=5), grounder)
    env.reset()
    colf.act(env, env.observe())
    assert colf.perception.follower_searches_goal is False  # the CoLF follower never observes the goal


def test_the_oracle_leader_gets_the_true_targets_while_the_follower_perceives(grounder):
    """Both robots face away from box and landmark: the oracle leader acts on the truth at once,
    the follower, which has seen nothing, spins."""
    env = TransportEnv(EnvConfig(num_envs=1, scenario="one_goal"))
    env.reset_to(torch.tensor([[-1.2, 0.0, 0.0]]), torch.tensor([[[-3.0, -0.6, math.pi], [-2.5, 2.0, 1.57]]]), torch.tensor([[[0.5, 0.0]]]))
    inner = Recorder()
    wrapped = PerceivingController(inner, PerceptionConfig(leader="oracle"), grounder)
    wrapped.reset(env)
    actions = wrapped.act(env, env.observe())
    assert actions[0, 0].tolist() == pytest.approx([0.1, 0.1, 0.1])  # no search
    assert actions[0, 1].tolist() == pytest.approx([0.0, 0.0, 0.8])
    o_obj, o_goal = truth_in_robot_frame(env)
    seen = inner.seen[0]
    assert torch.allclose(seen["leader"][0, 0:2], o_obj[0, 0], atol=1e-5) and torch.allclose(seen["leader"][0, 2:4], o_goal[0, 0], atol=1e-5)
    assert seen["follower"][0, 0:2].tolist() == [0.0, 0.0]
    assert wrapped.stats()["leader"] == "oracle"
    with pytest.raises(ValueError, match="valid choices: perceive, oracle"):
        PerceptionConfig(leader="truth")


def test_paper_camera_images_are_1280_x_720_before_resizing_and_224_x_224_after():
    env = TransportEnv(EnvConfig(num_envs=1, scenario="one_goal"))
    env.reset()
    cameras = OnboardCameras(env, camera_spec("paper"))
    frame = cameras.render()
    assert tuple(frame.rgb.shape) == (1, 2, 720, 1280, 3) and tuple(frame.depth.shape) == (1, 2, 720, 1280)
    assert (cameras.spec.hfov, cameras.spec.vfov, cameras.spec.mount_height) == (1.5, 1.0, 0.40)
    resized = grounding_images(frame.rgb.reshape(2, 720, 1280, 3), cameras.spec)
    assert resized.dtype == torch.uint8 and tuple(resized.shape) == (2, 224, 224, 3)
    assert (resized.float().mean() - frame.rgb.float().mean()).abs() < 2.0  # the same image, resampled
    fast = CAMERAS["fast"]
    assert (fast.width, fast.height, fast.grounding_size) == (96, 56, None) and PAPER_CAMERA.grounding_size == (224, 224)
    small = torch.zeros(3, 56, 96, 3, dtype=torch.uint8)
    assert grounding_images(small, fast) is small  # the fast camera is grounded as rendered
    with pytest.raises(ValueError, match="valid choices: fast, paper"):
        camera_spec("hd")


def test_paper_camera_perceives_the_box_as_the_fast_one_does(grounder):
    from colf_mb.perception.debug import make_scene, perceive_once

    env = make_scene("one_goal", face="object")
    truth = env.object_pose[0, :2]
    for camera in ("fast", "paper"):
        det = perceive_once(env, "Red box", grounder, camera_spec(camera))["detection"]
        assert det.found.all(), camera
        assert (det.point[:, :2] - truth).norm(dim=-1).max() < 0.15, camera


def test_eval_cli_rejects_camera_and_leader_options_without_perception_and_bad_values():
    runner = CliRunner()

    def message(args):
        res = runner.invoke(app, ["eval", "--checkpoint", "colf", "--trials", "1", *args])
        assert res.exit_code != 0
        return " ".join(res.output.replace("│", " ").split())  # the error box wraps long lines

    assert "apply with --perception builtin or clipseg" in message(["--camera", "paper"])
    assert "apply with --perception builtin or clipseg" in message(["--leader-perception", "oracle"])
    assert "valid choices: perceive, oracle" in message(["--perception", "builtin", "--leader-perception", "truth"])
    assert "valid choices: fast, paper" in message(["--perception", "builtin", "--camera", "hd"])
    assert "apply with --perception builtin or clipseg" in message(["--goal-keep-ratio", "0.5"])
    assert "--goal-keep-ratio must be a finite number in [0, 1], got 1.5" in message(["--perception", "builtin", "--goal-keep-ratio", "1.5"])
    assert "apply with --perception builtin or clipseg" in message(["--localize-component", "largest"])
    assert "'biggest'; valid choices: all, largest" in message(["--perception", "builtin", "--localize-component", "biggest"])
    assert "apply with --perception builtin or clipseg" in message(["--object-touch"])
