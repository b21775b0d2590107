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
    out = evaluate(StandStill(), scenario="two_goal", trials=6, seed=4, episode_length_s=0.2)
    assert out["trials"] == 6
    assert out["ogd_mean"] == pytest.approx(start.mean().item(), abs=2e-3)
    assert out["ogd_std"] == pytest.approx(start.std(unbiased=False).item(), abs=2e-3)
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
