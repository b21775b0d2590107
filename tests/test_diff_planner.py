"""The gradient-based receding-horizon planner (controllers.gradient_planner)."""

from __future__ import annotations

import torch

from physics.controller import Controller
from controllers.gradient_planner import GradientPlanner, GradientPlannerConfig
from physics import EnvConfig, TransportEnv


def _env(num_envs=1, scenario="train"):
    return TransportEnv(EnvConfig(num_envs=num_envs, scenario=scenario, seed=0))


def test_replanning_lowers_the_planning_cost():
    env = _env(2, "one_goal")
    obs = env.reset()
    planner = GradientPlanner(GradientPlannerConfig(iterations=4))
    assert isinstance(planner, Controller)
    planner.reset(env)
    zero_cost = planner.plan_cost(env, torch.zeros_like(planner.plan))
    actions = planner.act(env, obs)
    assert actions.shape == (2, 2, 3) and bool((actions.abs() <= env.action_limit + 1e-6).all())
    assert torch.equal(actions, planner.plan[:, 0])
    planned_cost = planner.plan_cost(env, planner.plan)
    # the robots start 1-2.5 m from their pushing poses: the plan must bring them closer
    assert bool((planned_cost < zero_cost - 0.05).all()), (zero_cost, planned_cost)


def test_planner_pushes_the_box_to_a_goal():
    """Robots behind a box 1.5 m from a point goal: within 1.5 s the planner pushes it > 0.4 m closer."""
    env = _env()
    obs = env.reset_to(torch.tensor([[0.0, 0.0, 0.0]]), torch.tensor([[[-0.65, -0.25, 0.0], [-0.65, 0.25, 0.0]]]),
                       torch.tensor([[[1.5, 0.0]]]))
    planner = GradientPlanner()
    planner.reset(env)
    start = (env.object_pose[0, :2] - env.goal_pos[0, 0]).norm()
    for _ in range(75):
        obs, _, terminated, truncated, info = env.step(planner.act(env, obs))
        assert not bool(terminated.any())
    end = (env.object_pose[0, :2] - env.goal_pos[0, 0]).norm()
    assert start - end > 0.4, (start, end)
    assert abs(env.object_pose[0, 1].item()) < 0.3  # pushed toward the goal, not sideways
