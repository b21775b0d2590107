"""Networks: per-robot Gaussian actors, the centralised critic, running normalisers.

Shapes: B is a batch of environments (or flattened rollout samples); actions have 3 components
(vx, vy [m/s], wz [rad/s]) in the robot's base frame.
"""

from __future__ import annotations

import math

import torch
from torch import nn

LOG_2PI = math.log(2.0 * math.pi)


def gaussian_log_prob(x: torch.Tensor, mean: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """log N(x; mean, diag(exp(log_std)^2)) summed over the last axis: [B, A] -> [B]."""
    z = (x - mean) * torch.exp(-log_std)
    return (-0.5 * z.square() - log_std - 0.5 * LOG_2PI).sum(-1)


def gaussian_entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of a diagonal Gaussian, summed over the last axis [nats]."""
    return (0.5 + 0.5 * LOG_2PI + log_std).sum(-1)


def mlp(in_dim: int, hidden_dims: tuple[int, ...], out_dim: int, activation: type[nn.Module] = nn.ReLU) -> nn.Sequential:
    """MLP with ``activation`` (default ReLU) between layers and a linear output layer."""
    layers: list[nn.Module] = []
    for width in hidden_dims:
        layers += [nn.Linear(in_dim, width), activation()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class RunningNormalizer(nn.Module):
    """Per-feature running mean/variance (Chan's parallel update); identity until updated.

    ``forward`` only reads the statistics, so exported modules carry them frozen.
    """

    def __init__(self, dim: int, enabled: bool = True, eps: float = 1e-5):
        super().__init__()
        self.enabled = enabled
        self.eps = eps
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.zeros(()))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.enabled:
            return x
        return (x - self.mean) / torch.sqrt(self.var + self.eps)

    @torch.no_grad()
    def update(self, x: torch.Tensor, moments=None) -> None:
        """Fold a batch [B, dim] into the statistics (no host sync). ``moments(x)`` -> (count, mean,
        biased variance) of the batch; default: this batch's own (with several ranks:
        :meth:`rl.distributed.ProcessGroup.moments`, all ranks' batches)."""
        if not self.enabled:
            return
        x = x.reshape(-1, self.mean.shape[0])
        if moments is None:
            n, batch_mean, batch_var = float(x.shape[0]), x.mean(0), x.var(0, unbiased=False)
        else:
            n, batch_mean, batch_var = moments(x)
        total = self.count + n
        delta = batch_mean - self.mean
        self.mean += delta * (n / total)
        self.var.copy_((self.var * self.count + batch_var * n + delta.square() * self.count * n / total) / total)
        self.count.copy_(total)


class ValueNormalizer(nn.Module):
    """Debiased exponential running mean/std of value targets (MAPPO's ValueNorm).

    The critic predicts ``normalize(V)``; GAE uses ``denormalize(critic output)``.
    """

    def __init__(self, beta: float = 0.99, eps: float = 1e-5):
        super().__init__()
        self.beta = beta
        self.eps = eps
        self.register_buffer("running_mean", torch.zeros(()))
        self.register_buffer("running_mean_sq", torch.zeros(()))
        self.register_buffer("debias", torch.zeros(()))

    def _stats(self) -> tuple[torch.Tensor, torch.Tensor]:
        debias = self.debias.clamp(min=self.eps)
        mean = self.running_mean / debias
        var = (self.running_mean_sq / debias - mean.square()).clamp(min=1e-4)
        # Before the first update the statistics are (0, 1): identity.
        started = self.debias > 0
        return torch.where(started, mean, 0.0), torch.where(started, var, 1.0)

    @torch.no_grad()
    def update(self, targets: torch.Tensor, average=None) -> None:
        """Fold the mean and mean square of ``targets`` into the statistics; ``average`` (e.g.
        :meth:`rl.distributed.ProcessGroup.mean`) turns this rank's two numbers into all ranks'."""
        moments = torch.stack([targets.mean(), targets.square().mean()])
        if average is not None:
            moments = average(moments)
        self.running_mean.mul_(self.beta).add_((1 - self.beta) * moments[0])
        self.running_mean_sq.mul_(self.beta).add_((1 - self.beta) * moments[1])
        self.debias.mul_(self.beta).add_(1 - self.beta)

    def normalize(self, values: torch.Tensor) -> torch.Tensor:
        mean, var = self._stats()
        return (values - mean) / torch.sqrt(var)

    def denormalize(self, values: torch.Tensor) -> torch.Tensor:
        mean, var = self._stats()
        return values * torch.sqrt(var) + mean


class GaussianActor(nn.Module):
    """One robot's policy: obs [B, D] -> N(mean(obs), diag(exp(log_std)^2)) over 3 actions.

    With ``aux_action_dim > 0`` (the CoLF follower) the same trunk also outputs the mean of an
    auxiliary Gaussian q(a_leader | o_follower) with its own state-independent log-std; it is
    trained by L_CE and never fed back into the policy.
    """

    def __init__(self, obs_dim: int, action_dim: int, hidden_dims: tuple[int, ...], init_std: float,
                 aux_action_dim: int = 0, normalize_observations: bool = True):
        super().__init__()
        self.obs_dim = obs_dim
        self.action_dim = action_dim
        self.aux_action_dim = aux_action_dim
        self.normalizer = RunningNormalizer(obs_dim, enabled=normalize_observations)
        self.net = mlp(obs_dim, hidden_dims, action_dim + aux_action_dim)
        self.log_std = nn.Parameter(torch.full((action_dim,), math.log(init_std)))
        if aux_action_dim:
            self.aux_log_std = nn.Parameter(torch.full((aux_action_dim,), math.log(init_std)))

    def heads(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """(action mean [B, 3], auxiliary leader-action mean [B, 3] or None)."""
        out = self.net(self.normalizer(obs))
        if not self.aux_action_dim:
            return out, None
        return out[:, : self.action_dim], out[:, self.action_dim:]

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Deterministic (mean) action [B, 3]."""
        return self.heads(obs)[0]


class Critic(nn.Module):
    """Centralised critic: global state [B, Dc] -> normalised value [B]."""

    def __init__(self, obs_dim: int, hidden_dims: tuple[int, ...], normalize_observations: bool = True):
        super().__init__()
        self.obs_dim = obs_dim
        self.normalizer = RunningNormalizer(obs_dim, enabled=normalize_observations)
        self.net = mlp(obs_dim, hidden_dims, 1)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.net(self.normalizer(obs)).squeeze(-1)


class ActorCritic(nn.Module):
    """Leader actor, follower actor (separate parameters) and the centralised critic."""

    ACTION_DIM = 3

    def __init__(self, leader_dim: int, follower_dim: int, critic_dim: int, hidden_dims: tuple[int, ...],
                 init_std: float, follower_predicts_leader: bool, value_norm_beta: float,
                 normalize_observations: bool = True):
        super().__init__()
        a = self.ACTION_DIM
        self.leader = GaussianActor(leader_dim, a, hidden_dims, init_std, 0, normalize_observations)
        self.follower = GaussianActor(follower_dim, a, hidden_dims, init_std,
                                      a if follower_predicts_leader else 0, normalize_observations)
        self.critic = Critic(critic_dim, hidden_dims, normalize_observations)
        self.value_normalizer = ValueNormalizer(value_norm_beta)

    @property
    def actors(self) -> tuple[GaussianActor, GaussianActor]:
        return self.leader, self.follower

    def value(self, critic_obs: torch.Tensor) -> torch.Tensor:
        """Value in reward units [B] (denormalised critic output)."""
        return self.value_normalizer.denormalize(self.critic(critic_obs))

    @torch.no_grad()
    def restart_normalizer_counts(self) -> None:
        """Set every observation normaliser's sample count to 0, keeping its mean and variance: they
        normalise until the next :meth:`update_normalizers`, which replaces them with that batch's."""
        for normalizer in (self.leader.normalizer, self.follower.normalizer, self.critic.normalizer):
            normalizer.count.zero_()

    @torch.no_grad()
    def update_normalizers(self, leader_obs: torch.Tensor, follower_obs: torch.Tensor,
                           critic_obs: torch.Tensor, moments=None) -> None:
        """Fold a rollout's inputs into the running observation statistics (``moments``: see
        :meth:`RunningNormalizer.update`)."""
        self.leader.normalizer.update(leader_obs, moments)
        self.follower.normalizer.update(follower_obs, moments)
        self.critic.normalizer.update(critic_obs, moments)
