"""MAPPO with the CoLF follower loss: one PPO update over a stored rollout.

Loss per minibatch (robots i = leader, follower; one centralised critic):
    sum_i [ L_clip_i - c_H * H_i + c_B * L_B_i ] + lambda * L_CE + c_V * L_V
with L_CE = -E[log q(a_leader | o_follower)] on the leader's sampled action, or on that action clipped
to the action bound (``TrainConfig.ce_target``; the target comes from the buffer, so its gradient
reaches only follower parameters), L_B_i the squared excess of robot i's mean action over the action
bound (rl_games' bounds loss; c_B = ``TrainConfig.bound_loss_coef``, 0 by default), and L_V the
clipped squared error of the normalised value against the normalised target R_hat.
"""

from __future__ import annotations

import contextlib

import torch
from torch import nn

from rl.checks import raise_if_nonfinite
from rl.config import TrainConfig, resolve_update_precision
from rl.distributed import Local
from rl.networks import ActorCritic, gaussian_entropy, gaussian_log_prob
from rl.policy import clip_to_bound
from rl.storage import RolloutStorage

ROBOTS = ("leader", "follower")


def clipped_surrogate_loss(log_probs: torch.Tensor, old_log_probs: torch.Tensor, advantages: torch.Tensor,
                           clip: float) -> torch.Tensor:
    """PPO's clipped policy loss (to minimise), mean over the batch [B] -> []."""
    ratio = torch.exp(log_probs - old_log_probs)
    unclipped = ratio * advantages
    clipped = ratio.clamp(1.0 - clip, 1.0 + clip) * advantages
    return -torch.min(unclipped, clipped).mean()


def clipped_value_loss(values: torch.Tensor, old_values: torch.Tensor, targets: torch.Tensor,
                       clip: float) -> torch.Tensor:
    """max of the squared errors of the new value and of the change-clipped value, mean [B] -> []."""
    clipped = old_values + (values - old_values).clamp(-clip, clip)
    return torch.max((values - targets).square(), (clipped - targets).square()).mean()


def cross_entropy_loss(aux_mean: torch.Tensor, aux_log_std: torch.Tensor,
                       leader_actions: torch.Tensor) -> torch.Tensor:
    """L_CE = -E[log q(a_leader | o_follower)], q = N(aux_mean, diag(exp(aux_log_std)^2)): [B, 3] -> []."""
    return -gaussian_log_prob(leader_actions.detach(), aux_mean, aux_log_std).mean()


def bound_loss(mean: torch.Tensor, bound: torch.Tensor) -> torch.Tensor:
    """L_B = E[sum_axes max(|mean| - bound, 0)^2]: the squared excess of the mean action [B, 3] over the action
    bound [3] (past it the command is clipped, so the excess changes nothing the robot does), batch mean -> []."""
    return torch.relu(mean.abs() - bound).square().sum(-1).mean()


def _as_float32(x: torch.Tensor | None) -> torch.Tensor | None:
    """Network outputs back to float32, so that log-probabilities, ratios and losses are computed
    in float32 whatever precision the network pass ran in."""
    return None if x is None else x.float()


class MAPPO:
    """PPO trainer of an :class:`ActorCritic`; ``ce_coef`` is the method's lambda. ``group``
    (:mod:`rl.distributed`) makes the update data-parallel: gradients, loss statistics, advantage
    and value statistics over all ranks; default: one process. ``action_bound`` [3] is where the
    action map clips each action axis (:func:`rl.policy.command_bounds`); with it every update also
    reports each actor's bound loss L_B (``bound_<robot>``), and ``TrainConfig.ce_target='clipped'``
    and ``bound_loss_coef > 0`` need it."""

    def __init__(self, model: ActorCritic, cfg: TrainConfig, ce_coef: float, group: Local | None = None,
                 action_bound: torch.Tensor | None = None):
        if ce_coef > 0 and not model.follower.aux_action_dim:
            raise ValueError("ce_coef > 0 needs a follower with the auxiliary leader-action head")
        if action_bound is None and (cfg.ce_target == "clipped" or cfg.bound_loss_coef > 0):
            raise ValueError(f"ce_target={cfg.ce_target!r} and bound_loss_coef={cfg.bound_loss_coef} need the action bound "
                             "(MAPPO(..., action_bound=...); the runner passes the action map's)")
        self.model, self.cfg, self.ce_coef = model, cfg, ce_coef
        self.action_bound = None if action_bound is None else torch.as_tensor(action_bound, dtype=torch.float32).to(
            next(model.parameters()).device)
        self.group = group if group is not None else Local()
        self.learning_rate = cfg.learning_rate
        # the precision the update's network passes run in (``auto`` resolved for this device)
        self.update_precision = resolve_update_precision(cfg.update_precision, str(next(model.parameters()).device))
        # fused: one kernel over all parameters (on the CPU the default per-parameter loop costs
        # about 1 ms a minibatch, 5 % of a 256-environment iteration)
        self.optimizer = torch.optim.Adam(model.parameters(), lr=cfg.learning_rate, fused=True)

    # --- acting --------------------------------------------------------------------------------
    @torch.no_grad()
    def act(self, leader_obs: torch.Tensor, follower_obs: torch.Tensor, generator: torch.Generator | None = None
            ) -> tuple[torch.Tensor, torch.Tensor]:
        """Sampled actions [N, 2, 3] and their log-probabilities [N, 2]."""
        actions, log_probs = [], []
        for actor, obs in zip(self.model.actors, (leader_obs, follower_obs)):
            mean, _ = actor.heads(obs)
            noise = torch.randn(mean.shape, device=mean.device, generator=generator)
            action = mean + noise * torch.exp(actor.log_std)
            actions.append(action)
            log_probs.append(gaussian_log_prob(action, mean, actor.log_std))
        return torch.stack(actions, 1), torch.stack(log_probs, 1)

    @torch.no_grad()
    def values(self, critic_obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(V in reward units [N], normalised critic output [N])."""
        normalized = self.model.critic(critic_obs)
        return self.model.value_normalizer.denormalize(normalized), normalized

    # --- losses --------------------------------------------------------------------------------
    def compute_losses(self, batch: dict[str, torch.Tensor], advantages: torch.Tensor
                       ) -> dict[str, torch.Tensor]:
        """Every loss term and diagnostic of one minibatch (graph attached to the loss terms).

        ``advantages`` [B, 2] are already normalised; ``batch`` comes from
        :meth:`RolloutStorage.mini_batches` (inputs stored by role: obs/leader, obs/follower,
        obs/critic).
        """
        cfg = self.cfg
        obs = {"leader": batch["obs/leader"], "follower": batch["obs/follower"]}
        with self._network_precision():  # one autocast region: each weight is cast once per minibatch
            heads = [actor.heads(obs[robot]) for robot, actor in zip(ROBOTS, self.model.actors)]
            values = self.model.critic(batch["obs/critic"])
        values = _as_float32(values)
        out: dict[str, torch.Tensor] = {}
        for i, (robot, actor) in enumerate(zip(ROBOTS, self.model.actors)):
            mean, aux_mean = (_as_float32(h) for h in heads[i])
            log_probs = gaussian_log_prob(batch["actions"][:, i], mean, actor.log_std)
            log_ratio = log_probs - batch["log_probs"][:, i]
            out[f"surrogate_{robot}"] = clipped_surrogate_loss(log_probs, batch["log_probs"][:, i],
                                                               advantages[:, i], cfg.clip_param)
            out[f"entropy_{robot}"] = gaussian_entropy(actor.log_std)
            with torch.no_grad():
                out[f"approx_kl_{robot}"] = ((torch.exp(log_ratio) - 1.0) - log_ratio).mean()
                out[f"clip_fraction_{robot}"] = ((torch.exp(log_ratio) - 1.0).abs() > cfg.clip_param).float().mean()
            if self.action_bound is not None:
                out[f"bound_{robot}"] = bound_loss(mean, self.action_bound)
            if aux_mean is not None:
                target = batch["actions"][:, 0]
                if cfg.ce_target == "clipped":
                    target = clip_to_bound(target, self.action_bound)
                out["cross_entropy"] = cross_entropy_loss(aux_mean, actor.aux_log_std, target)
        targets = self.model.value_normalizer.normalize(batch["returns"])
        out["value"] = clipped_value_loss(values, batch["values_normalized"], targets, cfg.clip_param)
        return out

    def _network_precision(self):
        """Autocast context of the update's network passes (``TrainConfig.update_precision``)."""
        if self.update_precision == "float32":
            return contextlib.nullcontext()
        device_type = next(self.model.parameters()).device.type
        return torch.autocast(device_type, dtype=torch.bfloat16)

    def total_loss(self, losses: dict[str, torch.Tensor]) -> torch.Tensor:
        cfg = self.cfg
        total = cfg.value_loss_coef * losses["value"]
        for robot in ROBOTS:
            total = total + losses[f"surrogate_{robot}"] - cfg.entropy_coef * losses[f"entropy_{robot}"]
            if cfg.bound_loss_coef > 0:
                total = total + cfg.bound_loss_coef * losses[f"bound_{robot}"]
        if self.ce_coef > 0:
            total = total + self.ce_coef * losses["cross_entropy"]
        return total

    # --- update --------------------------------------------------------------------------------
    def update(self, storage: RolloutStorage, generator: torch.Generator | None = None) -> dict[str, float]:
        """Run the PPO epochs on a rollout whose returns are computed; mean losses and diagnostics.

        One host sync per minibatch: the NaN check of the losses and gradient norms (before the
        optimiser step) and the adaptive learning rate read the same small tensor. With several
        ranks, one all-reduce per minibatch averages the gradients and the loss statistics.
        """
        cfg, group = self.cfg, self.group
        self.model.value_normalizer.update(storage.returns, average=group.mean)
        advantages = storage.advantages.flatten(0, 1)
        adv_mean, adv_std = group.mean_std(advantages)
        groups = {"leader": self.model.leader, "follower": self.model.follower, "critic": self.model.critic}
        sums: dict[str, float] = {}
        count = 0
        for batch in storage.mini_batches(cfg.num_mini_batches, cfg.num_learning_epochs, generator):
            losses = self.compute_losses(batch, (batch["advantages"] - adv_mean) / (adv_std + 1e-8))
            total = self.total_loss(losses)
            self.optimizer.zero_grad(set_to_none=True)
            total.backward()
            loss_stats = group.average_gradients(self.model.parameters(),
                                                 torch.stack([value.detach() for value in losses.values()]))
            grad_norms = {f"grad_norm_{name}": nn.utils.clip_grad_norm_(module.parameters(), cfg.max_grad_norm)
                          for name, module in groups.items()}
            stats = dict(zip(losses, loss_stats.unbind())) | grad_norms
            values = dict(zip(stats, torch.stack(list(stats.values())).tolist()))
            raise_if_nonfinite(values, f"PPO update, minibatch {count} of this iteration")
            self.optimizer.step()
            self._adapt_learning_rate(max(values["approx_kl_leader"], values["approx_kl_follower"]))
            for name, value in values.items():
                sums[name] = sums.get(name, 0.0) + value
            count += 1
        result = {name: value / count for name, value in sums.items()}
        result["learning_rate"] = self.learning_rate
        return result

    def _adapt_learning_rate(self, kl: float) -> None:
        """rsl_rl's adaptive schedule: shrink the step when KL overshoots, grow it when it undershoots."""
        if self.cfg.schedule != "adaptive":
            return
        if kl > 2.0 * self.cfg.desired_kl:
            self.learning_rate = max(1e-5, self.learning_rate / 1.5)
        elif 0.0 < kl < 0.5 * self.cfg.desired_kl:
            self.learning_rate = min(1e-2, self.learning_rate * 1.5)
        for group in self.optimizer.param_groups:
            group["lr"] = self.learning_rate
