"""Rollout buffer and generalised advantage estimation (GAE).

Shapes: T rollout steps, N environments, R = 2 robots, A = 3 action components. The one
centralised critic estimates R_hat, the mean over robots of their returns; each robot's advantage
uses its own reward with that shared baseline, so mean_i(A_i) + V is the value target.
"""

from __future__ import annotations

from collections.abc import Iterator

import torch


def compute_gae(rewards: torch.Tensor, values: torch.Tensor, dones: torch.Tensor,
                bootstrap_values: torch.Tensor, last_values: torch.Tensor, gamma: float,
                lam: float) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-robot GAE advantages and the shared value target.

    Args:
        rewards: [T, N, R] reward of each robot at each step.
        values: [T, N] V(s_t) in reward units.
        dones: [T, N] bool, the episode ended at step t (terminated or truncated); no value flows
            across it.
        bootstrap_values: [T, N] V(final observation) where step t was a time-out and not a
            termination, else 0: a time-out is not terminal, so its step still earns
            gamma * V(s_{t+1}) of the state before the automatic reset.
        last_values: [N] V(s_T) of the observation after the last step.
        gamma, lam: discount and GAE lambda.

    Returns:
        advantages [T, N, R] and returns [T, N] = V + mean over robots of the advantages.
    """
    steps = rewards.shape[0]
    not_done = (~dones).to(rewards.dtype)
    advantages = torch.zeros_like(rewards)
    running = torch.zeros_like(rewards[0])
    next_values = last_values
    for t in reversed(range(steps)):
        target = rewards[t] + (gamma * (not_done[t] * next_values + bootstrap_values[t])).unsqueeze(-1)
        delta = target - values[t].unsqueeze(-1)
        running = delta + gamma * lam * not_done[t].unsqueeze(-1) * running
        advantages[t] = running
        next_values = values[t]
    returns = values + advantages.mean(-1)
    return advantages, returns


class RolloutStorage:
    """Preallocated on-device buffer of one rollout of T steps from N environments."""

    def __init__(self, num_steps: int, num_envs: int, obs_dims: dict[str, int], num_robots: int = 2,
                 action_dim: int = 3, device: str | torch.device = "cpu"):
        self.num_steps, self.num_envs = num_steps, num_envs
        self.device = torch.device(device)
        shape = (num_steps, num_envs)
        zeros = lambda *tail, dtype=torch.float32: torch.zeros(*shape, *tail, dtype=dtype, device=self.device)
        self.obs = {name: zeros(dim) for name, dim in obs_dims.items()}
        self.actions = zeros(num_robots, action_dim)
        self.log_probs = zeros(num_robots)
        self.rewards = zeros(num_robots)
        self.dones = zeros(dtype=torch.bool)
        self.bootstrap_values = zeros()
        self.values = zeros()
        self.values_normalized = zeros()
        self.advantages = zeros(num_robots)
        self.returns = zeros()
        self.step = 0

    def add(self, obs: dict[str, torch.Tensor], actions: torch.Tensor, log_probs: torch.Tensor,
            values: torch.Tensor, values_normalized: torch.Tensor, rewards: torch.Tensor,
            dones: torch.Tensor, bootstrap_values: torch.Tensor) -> None:
        if self.step >= self.num_steps:
            raise RuntimeError(f"rollout storage is full ({self.num_steps} steps); call clear() first")
        t = self.step
        for name, buffer in self.obs.items():
            buffer[t].copy_(obs[name])
        self.actions[t].copy_(actions)
        self.log_probs[t].copy_(log_probs)
        self.values[t].copy_(values)
        self.values_normalized[t].copy_(values_normalized)
        self.rewards[t].copy_(rewards)
        self.dones[t].copy_(dones)
        self.bootstrap_values[t].copy_(bootstrap_values)
        self.step += 1

    def clear(self) -> None:
        self.step = 0

    def compute_returns(self, last_values: torch.Tensor, gamma: float, lam: float) -> None:
        if self.step != self.num_steps:
            raise RuntimeError(f"rollout incomplete: {self.step} of {self.num_steps} steps stored")
        self.advantages, self.returns = compute_gae(self.rewards, self.values, self.dones,
                                                    self.bootstrap_values, last_values, gamma, lam)

    def mini_batches(self, num_mini_batches: int, num_epochs: int,
                     generator: torch.Generator | None = None) -> Iterator[dict[str, torch.Tensor]]:
        """Shuffled minibatches of flattened samples; each epoch visits every sample once."""
        total = self.num_steps * self.num_envs
        size = total // num_mini_batches
        flat = {f"obs/{name}": buf.flatten(0, 1) for name, buf in self.obs.items()}
        for name in ("actions", "log_probs", "values", "values_normalized", "advantages", "returns"):
            flat[name] = getattr(self, name).flatten(0, 1)
        for _ in range(num_epochs):
            order = torch.randperm(total, device=self.device, generator=generator)
            for i in range(num_mini_batches):
                index = order[i * size:(i + 1) * size]
                yield {name: tensor[index] for name, tensor in flat.items()}
