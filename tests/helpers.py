"""Small helpers shared by the tests (placing bodies, stepping with constant commands)."""

from __future__ import annotations

import torch

from physics import EnvConfig, TransportEnv

FAR = 6.0  # [m] robots parked this far from the box do not interact with it


def make_env(**kw) -> TransportEnv:
    kw.setdefault("num_envs", 1)
    kw.setdefault("scenario", "train")
    return TransportEnv(EnvConfig(**kw))


def place(env: TransportEnv, obj, robots, goal=None):
    """Place every env identically: obj (x, y, yaw), robots [[x, y, yaw], [x, y, yaw]]."""
    n = env.num_envs
    g = env.scenario.num_landmarks
    goal = goal if goal is not None else [[5.0, 5.0]] * g
    return env.reset_to(
        torch.tensor(obj, dtype=torch.float32).expand(n, 3),
        torch.tensor(robots, dtype=torch.float32).expand(n, 2, 3),
        torch.tensor(goal, dtype=torch.float32).expand(n, g, 2),
    )


def run(env: TransportEnv, command, steps: int):
    """Step with a constant command [2, 3] (or [N, 2, 3]); return the box pose history [steps, N, 3]."""
    a = torch.as_tensor(command, dtype=torch.float32).expand(env.num_envs, 2, 3)
    poses = []
    for _ in range(steps):
        env.step(a)
        poses.append(env.object_pose.clone())
    return torch.stack(poses)
