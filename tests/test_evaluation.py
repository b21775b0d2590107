"""Evaluation metrics and the env benchmark's JSON."""

import json
import math
import subprocess
import sys

import pytest
import torch

from colf_mb.evaluation import evaluate, metrics, nearest_goal_distance, rollout


class StandStill:
    name = "stand_still"

    def reset(self, env, env_ids=None):
        pass

    def act(self, env, obs):
        return torch.zeros(env.num_envs, 2, 3, device=env.device)


def test_evaluation_of_a_robot_pair_that_never_moves_reports_the_start_distance():
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=6, scenario="two_goal", seed=4))
    env.reset()
    start = nearest_goal_distance(env.object_pose[:, :2], env.goal_pos)
    assigned = (env.goal_pos[torch.arange(6), env.goal_index[:, 0]] - env.object_pose[:, :2]).norm(dim=-1)
    out = evaluate(StandStill(), scenario="two_goal", trials=6, seed=4, episode_length_s=0.2)
    assert out["trials"] == 6
    assert out["ogd_mean"] == pytest.approx(assigned.mean().item(), abs=2e-3)
    assert out["ogd_std"] == pytest.approx(assigned.std(unbiased=False).item(), abs=2e-3)
    assert out["ogd_any_mean"] == pytest.approx(start.mean().item(), abs=2e-3)
    assert out["sr_065"] == float((start < 0.65).float().mean()) == 0.0
    assert out["terminated"] == 0.0


class DriveTogether:
    """Environment 0's robots walk into each other (they face each other along x); the rest stand."""

    name = "drive_together"

    def reset(self, env, env_ids=None):
        pass

    def act(self, env, obs):
        actions = torch.zeros(env.num_envs, 2, 3, device=env.device)
        actions[0, :, 0] = 0.5
        return actions


def test_evaluation_splits_terminations_into_falls_and_robot_collisions():
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=2, scenario="train", episode_length_s=0.4))
    env.reset()
    # env 0: robots 0.603 m apart, facing each other (collide within a step); env 1: 12 m apart
    robots = torch.tensor([[[0.0, 0.0, 0.0], [0.603, 0.0, math.pi]], [[0.0, 0.0, 0.0], [12.0, 0.0, 0.0]]])
    env.reset_to(torch.tensor([[6.0, 6.0, 0.0]] * 2), robots, torch.tensor([[[5.0, 5.0]]] * 2))
    out = metrics(rollout(env, DriveTogether()))
    assert out["terminated"] == 0.5
    assert out["robots_collided"] == 0.5
    assert out["fallen"] == 0.0


def test_evaluation_says_which_robot_fell():
    """fallen_leader / fallen_follower (issue 21 diagnostic): a hard roll shove on the follower of environment 1
    only (body 2; body 0 is the box, body 1 the leader) is counted as the follower's fall, in that trial alone."""
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=2, scenario="train", episode_length_s=1.0))
    env.reset()
    robots = torch.tensor([[[0.0, 0.0, 0.0], [-12.0, 0.0, 0.0]]] * 2)
    env.reset_to(torch.tensor([[12.0, 12.0, 0.0]] * 2), robots, torch.tensor([[[5.0, 5.0]]] * 2))
    env.body_qd[1, 2, 3] = 12.0  # the shove of test_tipping_terminates, about the roll axis [rad/s]
    result = rollout(env, StandStill())
    assert result.fallen_by_robot.tolist() == [[False, False], [False, True]]
    out = metrics(result)
    assert (out["fallen"], out["fallen_leader"], out["fallen_follower"]) == (0.5, 0.0, 0.5)
    alone = result.select(slice(1, 2))  # the per-trial slice that evaluate_seeds and rigid_vs_free take
    assert alone.fallen_by_robot.tolist() == [[False, True]] and alone.fallen.tolist() == [True]
    assert metrics(alone)["fallen_follower"] == 1.0 and alone.steps == result.steps


def test_nearest_goal_distance_picks_the_nearer_landmark():
    d = nearest_goal_distance(torch.tensor([[0.0, 1.0]]), torch.tensor([[[0.0, -2.0], [0.0, 1.5]]]))
    assert d.item() == pytest.approx(0.5)


def test_bench_env_prints_json_with_the_rate():
    out = subprocess.run(
        [sys.executable, "-m", "colf_mb", "bench", "env", "--num-envs", "8", "--steps", "5", "--json"],
        capture_output=True, text=True, check=True,
    )
    result = json.loads(out.stdout)
    assert result["num_envs"] == 8 and result["device"] == "cpu"
    assert result["env_steps_per_s"] > 0


def _two_goal_episode_ending_beside(landmark: int, assigned: int) -> dict:
    """One two_goal trial whose box rests 0.62 m from landmark ``landmark`` (at the cylinder; the box
    centre cannot come nearer than about 0.6 m) while the leader's goal is landmark ``assigned``."""
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=1, scenario="two_goal", seed=0, episode_length_s=0.2))
    env.reset()
    goal = env.goal_pos[0, landmark]
    box = torch.tensor([[float(goal[0]) - 0.62, float(goal[1]), 0.0]])
    robots = torch.tensor([[[-3.0, -2.0, 0.0], [-3.0, 2.0, 0.0]]])
    env.reset_to(box, robots, env.goal_pos.clone(), goal_index=assigned)
    return metrics(rollout(env, StandStill()))


def test_a_two_goal_episode_ending_at_the_wrong_cylinder_fails_toward_the_correct_landmark():
    wrong = _two_goal_episode_ending_beside(landmark=1, assigned=0)
    assert wrong["sr_075"] == wrong["sr_065"] == 0.0  # the paper's metric: toward the leader's landmark
    assert wrong["sr_any_075"] == wrong["sr_any_065"] == 1.0  # any landmark counts
    assert wrong["ogd_mean"] == pytest.approx(math.hypot(0.62, 3.0), abs=0.02)
    assert wrong["ogd_any_mean"] == pytest.approx(0.62, abs=0.02)
    right = _two_goal_episode_ending_beside(landmark=1, assigned=1)
    assert right["sr_075"] == right["sr_any_075"] == 1.0 and right["ogd_mean"] == pytest.approx(right["ogd_any_mean"])


def test_on_one_goal_success_toward_the_correct_and_the_nearer_landmark_are_equal():
    from rl.policy import LearnedPolicy

    out = evaluate(LearnedPolicy("colf"), scenario="one_goal", trials=8, seed=3)
    for t in ("065", "075"):
        assert out[f"sr_{t}"] == out[f"sr_any_{t}"]
    assert out["ogd_mean"] == out["ogd_any_mean"]
    assert 0.0 < out["sr_075"]  # some trials succeed, so the equality is not between two zeros


def test_several_seeds_batched_in_one_environment_start_as_each_seed_alone():
    """Each block starts from its seed's initial states; over a short episode its metrics are the
    seed's run alone (later, the batch size's rounding in the policy's matrix products, 1e-7, can
    grow in contact into different single episodes: the same trials statistically, not bitwise)."""
    from colf_mb.evaluation import evaluate_seeds, seeded_initial_states
    from rl.policy import LearnedPolicy

    policy = LearnedPolicy("mappo")
    batched = evaluate_seeds(policy, "two_goal", trials=3, seeds=[5, 6], episode_length_s=0.6, record=True)
    assert [b["seed"] for b in batched] == [5, 6] and all(b["batch_trials"] == 6 for b in batched)
    for b in batched:
        obj, robots, goals, index = seeded_initial_states("two_goal", 3, b["seed"])
        r = b["rollout"]
        assert torch.allclose(r.object_traj[0][:, :2], obj[:, :2], atol=1e-6) and torch.equal(r.goal_index, index[:, 0])
        assert torch.allclose(r.robot_traj[0][..., :2], robots[..., :2], atol=1e-6)
        alone = evaluate(policy, "two_goal", trials=3, seed=b["seed"], episode_length_s=0.6)
        for key in ("ogd_mean", "ogd_any_mean", "sr_075", "sr_any_075", "terminated"):
            assert b[key] == pytest.approx(alone[key], abs=1e-3), key
    with pytest.raises(ValueError, match="distinct"):
        evaluate_seeds(policy, "two_goal", trials=3, seeds=[5, 5])


def test_seeded_initial_states_are_those_of_a_seeded_reset():
    from colf_mb.evaluation import seeded_initial_states
    from physics import EnvConfig, TransportEnv

    for scenario in ("one_goal", "two_goal"):
        env = TransportEnv(EnvConfig(num_envs=5, scenario=scenario, seed=11))
        env.reset()
        obj, robots, goals, index = seeded_initial_states(scenario, 5, 11)
        assert torch.equal(index, env.goal_index) and torch.equal(goals, env.goal_pos)
        assert torch.allclose(obj, env.object_pose, atol=1e-6) and torch.allclose(robots, env.robot_pose, atol=1e-6)
        body_q = env.body_q.clone()
        env.reset_to(obj, robots, goals, goal_index=index)
        assert torch.equal(env.body_q, body_q)  # the very state a reset writes, bit for bit
