"""A small torch-only stand-in for physics.TransportEnv, for testing the learner's plumbing fast.

Point robots in the plane (no yaw, base frame = world frame) push a point box: the box moves with
the mean velocity of the robots within 0.5 m of it. Observation groups, shapes, reward terms,
time-outs, auto-reset and ``info["final_obs"]`` follow the TransportEnv API. Not a physics model:
the learning test runs on the real environment.
"""

from __future__ import annotations

import torch

OBS_DIMS = {"leader": 13, "follower": 11, "follower_motion": 13, "symmetric": 13, "critic": 12, "critic_aac": 15}


class PointTransportEnv:
    def __init__(self, num_envs: int = 8, device: str = "cpu", seed: int = 0, max_episode_steps: int = 20,
                 dt: float = 0.1, nan_group: str | None = None, nan_at_step: int = -1):
        self.num_envs, self.device, self.dt = num_envs, torch.device(device), dt
        self.max_episode_steps = max_episode_steps
        self.obs_dims = dict(OBS_DIMS)
        self.action_limit = torch.ones(3, device=self.device)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self.nan_group, self.nan_at_step, self.step_count = nan_group, nan_at_step, 0
        n = num_envs
        self.robot_pos = torch.zeros(n, 2, 2, device=self.device)
        self.robot_vel = torch.zeros(n, 2, 2, device=self.device)
        self.box_pos = torch.zeros(n, 2, device=self.device)
        self.box_vel = torch.zeros(n, 2, device=self.device)
        self.goal = torch.zeros(n, 2, device=self.device)
        self.episode_step = torch.zeros(n, dtype=torch.long, device=self.device)

    def _uniform(self, *shape, low=-1.0, high=1.0):
        return low + (high - low) * torch.rand(*shape, device=self.device, generator=self.generator)

    def _reset_rows(self, rows: torch.Tensor) -> None:
        k = int(rows.sum())
        if k == 0:
            return
        self.robot_pos[rows] = self._uniform(k, 2, 2, low=-2.0, high=-1.0)
        self.robot_pos[rows, 1, 1] += 2.0
        self.robot_vel[rows] = 0.0
        self.box_pos[rows] = self._uniform(k, 2, low=-0.5, high=0.5)
        self.box_vel[rows] = 0.0
        self.goal[rows] = self._uniform(k, 2, low=1.0, high=2.0)
        self.episode_step[rows] = 0

    def reset(self) -> dict[str, torch.Tensor]:
        self._reset_rows(torch.ones(self.num_envs, dtype=torch.bool, device=self.device))
        return self.observations()

    def place(self, robot_pos: torch.Tensor, box_pos: torch.Tensor, goal: torch.Tensor) -> dict:
        self.robot_pos[:], self.box_pos[:], self.goal[:] = robot_pos, box_pos, goal
        self.robot_vel.zero_(), self.box_vel.zero_()
        return self.observations()

    def observations(self) -> dict[str, torch.Tensor]:
        n = self.num_envs
        per_robot = []
        for i in range(2):
            o_obj = self.box_pos - self.robot_pos[:, i]
            o_goal = self.goal - self.robot_pos[:, i]
            velocity = torch.cat([self.robot_vel[:, i], torch.zeros(n, 1, device=self.device)], -1)
            gravity = torch.tensor([0.0, 0.0, -1.0], device=self.device).expand(n, 3)
            other = self.robot_pos[:, 1 - i] - self.robot_pos[:, i]
            per_robot.append(torch.cat([o_obj, o_goal, velocity, gravity, other,
                                        torch.zeros(n, 1, device=self.device)], -1))
        symmetric = torch.stack(per_robot, 1)
        critic = torch.cat([self.robot_pos.flatten(1), self.robot_vel.flatten(1), self.box_pos, self.goal], -1)
        follower = torch.cat([symmetric[:, 1, :2], symmetric[:, 1, 4:]], -1)
        obs = {"leader": symmetric[:, 0], "follower": follower, "follower_motion": torch.cat([follower, self.box_vel], -1),
               "symmetric": symmetric, "critic": critic,
               "critic_aac": torch.cat([critic, self.box_vel, torch.zeros(n, 1, device=self.device)], -1)}
        if self.nan_group is not None and self.step_count == self.nan_at_step:
            obs[self.nan_group] = obs[self.nan_group].clone()
            obs[self.nan_group][0, 0] = float("nan")
        return obs

    def step(self, actions: torch.Tensor):
        if actions.shape != (self.num_envs, 2, 3):
            raise ValueError(f"actions must be [{self.num_envs}, 2, 3], got {list(actions.shape)}")
        actions = torch.maximum(torch.minimum(actions, self.action_limit), -self.action_limit)
        self.robot_vel = actions[..., :2].clone()
        self.robot_pos += self.dt * self.robot_vel
        touching = ((self.robot_pos - self.box_pos[:, None]).norm(dim=-1) < 0.5).float()
        self.box_vel = (touching[..., None] * self.robot_vel).sum(1) / 2.0
        self.box_pos += self.dt * self.box_vel
        self.episode_step += 1
        self.step_count += 1
        distance = (self.box_pos - self.goal).norm(dim=-1)
        r_obj = 6.0 * torch.exp(-distance)
        r_rob = torch.tensor([2.5, 3.0], device=self.device) * torch.exp(
            -(self.robot_pos - self.box_pos[:, None]).norm(dim=-1))
        terminated = distance < 0.2
        truncated = self.episode_step >= self.max_episode_steps
        r_term = torch.zeros(self.num_envs, 2, device=self.device)
        reward = r_rob + r_obj[:, None] + r_term
        final_obs = self.observations()
        self._reset_rows(terminated | truncated)
        obs = self.observations()
        info = {"terms": {"r_rob": r_rob, "r_obj": r_obj, "r_term": r_term}, "final_obs": final_obs}
        return obs, reward, terminated, truncated, info
