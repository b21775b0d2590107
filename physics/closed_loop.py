"""The closed-loop episode: any :class:`physics.controller.Controller` driving a TransportEnv.

:func:`rollout` runs one episode per environment and returns each trial's outcome (final
object-goal distance, why it ended, contact losses) and, on request, the trajectories. The
metrics computed from it are :mod:`colf_mb.evaluation`'s; model-based controllers' benchmarks
(:mod:`controllers.bench`) run the same loop.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import torch
from tqdm import tqdm

from physics.env import TransportEnv


@dataclass
class Rollout:
    """Per-trial outcomes and, if recorded, trajectories [T, trials, ...].

    ``final_distance`` is the box's final distance to the *nearer* landmark (any landmark counts);
    :mod:`colf_mb.evaluation` scores success toward the leader's assigned landmark from
    ``final_object_xy`` and ``goal_index`` (:func:`assigned_goal_distance`)."""

    final_distance: torch.Tensor
    terminated: torch.Tensor
    fallen_by_robot: torch.Tensor
    """[trials, 2] which robot fell (leader, follower): tilted past ``EnvConfig.fall_tilt`` while the trial ran."""
    robots_collided: torch.Tensor
    contact_losses: torch.Tensor
    steps: int
    wall_s: float
    object_traj: torch.Tensor | None = None
    robot_traj: torch.Tensor | None = None
    goal_pos: torch.Tensor | None = None
    goal_index: torch.Tensor | None = None
    """[trials] the landmark assigned to the leader (``env.goal_index[:, 0]``) at the episode's start."""
    final_object_xy: torch.Tensor | None = None
    """[trials, 2] the box's final position [m] (where its episode ended)."""

    @property
    def fallen(self) -> torch.Tensor:
        """[trials] a robot fell while the trial ran (either of :attr:`fallen_by_robot`)."""
        return self.fallen_by_robot.any(-1)

    def select(self, trials: slice) -> "Rollout":
        """The rollout of trials ``trials`` only (every per-trial tensor sliced; the trajectories on their
        trial axis, the second); ``steps`` and ``wall_s`` stay the whole batch's."""
        return dataclasses.replace(self, **{
            f.name: value[:, trials] if f.name in ("object_traj", "robot_traj") else value[trials]
            for f in dataclasses.fields(self) if isinstance(value := getattr(self, f.name), torch.Tensor)})


def nearest_goal_distance(object_xy: torch.Tensor, goal_pos: torch.Tensor) -> torch.Tensor:
    """Distance [m] from object_xy [N, 2] to the nearest of goal_pos [N, G, 2]."""
    return (goal_pos - object_xy[:, None, :]).norm(dim=-1).min(dim=-1).values


def assigned_goal_distance(object_xy: torch.Tensor, goal_pos: torch.Tensor, goal_index: torch.Tensor) -> torch.Tensor:
    """Distance [m] from object_xy [N, 2] to landmark goal_index [N] of goal_pos [N, G, 2]."""
    goal = torch.gather(goal_pos, 1, goal_index.long().view(-1, 1, 1).expand(-1, 1, 2))[:, 0]
    return (goal - object_xy).norm(dim=-1)


def rollout(env: TransportEnv, controller, record: bool = False, progress: bool = False) -> Rollout:
    """Run one episode per environment from ``env``'s current state (call ``env.reset()`` first)."""
    n = env.num_envs
    obs = env.observe()
    controller.reset(env)
    active = torch.ones(n, dtype=torch.bool, device=env.device)
    final_distance = torch.zeros(n, device=env.device)
    final_xy = torch.zeros(n, 2, device=env.device)
    terminated_any = torch.zeros(n, dtype=torch.bool, device=env.device)
    fallen_each = torch.zeros(n, 2, dtype=torch.bool, device=env.device)
    collided_any = torch.zeros(n, dtype=torch.bool, device=env.device)
    losses = torch.zeros(n, device=env.device)
    was_touching = torch.zeros(n, 2, dtype=torch.bool, device=env.device)
    goal_pos = env.goal_pos.clone()
    goal_index = env.goal_index[:, 0].clone()
    obj_traj, robot_traj = [], []
    start = time.perf_counter()
    steps = 0
    bar = tqdm(total=env.max_episode_steps, desc=f"eval {getattr(controller, 'name', '?')}", disable=not progress, leave=False)
    while active.any() and steps < env.max_episode_steps:
        if record:
            obj_traj.append(env.object_pose.clone())
            robot_traj.append(env.robot_pose.clone())
        actions = controller.act(env, obs)
        obs, _, terminated, truncated, info = env.step(actions)
        steps += 1
        bar.update(1)
        touching = info["box_contact"]
        losses += (active[:, None] & was_touching & ~touching).sum(-1).float()
        was_touching = touching
        done = (terminated | truncated) & active
        final_distance = torch.where(done, nearest_goal_distance(info["object_pose"][:, :2], goal_pos), final_distance)
        final_xy = torch.where(done[:, None], info["object_pose"][:, :2], final_xy)
        terminated_any |= terminated & active
        fallen_each |= info["fallen"] & active[:, None]
        collided_any |= info["robots_collided"] & active
        active &= ~done
    bar.close()
    if active.any():  # episodes cut by the step budget end where they are
        final_distance = torch.where(active, nearest_goal_distance(env.object_pose[:, :2], goal_pos), final_distance)
        final_xy = torch.where(active[:, None], env.object_pose[:, :2], final_xy)
    return Rollout(
        final_distance=final_distance,
        terminated=terminated_any,
        fallen_by_robot=fallen_each,
        robots_collided=collided_any,
        contact_losses=losses,
        steps=steps,
        wall_s=time.perf_counter() - start,
        object_traj=torch.stack(obj_traj) if record else None,
        robot_traj=torch.stack(robot_traj) if record else None,
        goal_pos=goal_pos,
        goal_index=goal_index,
        final_object_xy=final_xy,
    )
