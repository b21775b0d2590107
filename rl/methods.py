"""The five learning methods of the CoLF paper, and one variant of CoLF, as configuration of one trainer.

A method fixes what each actor and the centralised critic observe, and the weight of the
follower's cross-entropy loss. Observation sources name an observation group of
:class:`physics.TransportEnv`; ``"symmetric:<i>"`` selects robot i's row of ``obs["symmetric"]``
([N, 2, 13] -> [N, 13]).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

#: CoLF's lambda (paper value).
COLF_CE_COEF = 0.03


@dataclass(frozen=True)
class MethodSpec:
    """What a method's networks observe and how the follower is trained."""

    name: str
    leader_obs: str
    """Observation source of the leader's actor."""
    follower_obs: str
    """Observation source of the follower's actor; for CoLF it carries no goal information."""
    critic_obs: str
    """Observation group of the centralised critic (critic, or critic_aac with object velocity)."""
    ce_coef: float
    """Default lambda of L_CE = -E[log q(a_leader | o_follower)]; 0 disables the auxiliary head."""
    description: str


METHODS: dict[str, MethodSpec] = {
    "mappo": MethodSpec("mappo", "symmetric:0", "symmetric:1", "critic", 0.0,
                        "both robots see object and goal; critic without object velocity"),
    "mappo_aac": MethodSpec("mappo_aac", "symmetric:0", "symmetric:1", "critic_aac", 0.0,
                            "as mappo, critic also gets object velocity (asymmetric actor-critic)"),
    "colf": MethodSpec("colf", "leader", "follower", "critic_aac", COLF_CE_COEF,
                       "leader sees object and goal, follower object only and predicts the leader's action"),
    "colf_no_aac": MethodSpec("colf_no_aac", "leader", "follower", "critic", COLF_CE_COEF,
                              "as colf, critic without object velocity"),
    "colf_no_ce": MethodSpec("colf_no_ce", "leader", "follower", "critic_aac", 0.0,
                             "as colf without the cross-entropy loss (lambda = 0)"),
    "colf_motion": MethodSpec("colf_motion", "leader", "follower_motion", "critic_aac", COLF_CE_COEF,
                              "as colf, the follower also sees the box's planar velocity in its frame (not in the paper; "
                              "still no goal)"),
}


def get_method(name: str) -> MethodSpec:
    try:
        return METHODS[name]
    except KeyError:
        raise ValueError(f"unknown method {name!r}; valid choices: {', '.join(METHODS)}") from None


def resolve_ce_coef(spec: MethodSpec, override: float) -> float:
    """The lambda a run uses: the method's default when ``override`` is negative.

    A positive lambda for a method whose follower sees the goal (MAPPO) is refused: predicting the
    leader from the goal-seeing observation is not the CoLF construction.
    """
    if override < 0:
        return spec.ce_coef
    if override > 0 and not spec.name.startswith("colf"):
        raise ValueError(f"ce_coef must be 0 or negative (the method's default) for method {spec.name!r}, got {override!r}; "
                         f"ce_coef > 0 needs a colf method")
    return float(override)


def source_dim(obs_dims: dict[str, int], source: str) -> int:
    """Feature width of an observation source, from ``env.obs_dims``."""
    group = source.split(":")[0]
    if group not in obs_dims:
        raise KeyError(f"observation group {group!r} not in the environment's groups {sorted(obs_dims)}")
    return int(obs_dims[group])


def select(obs: dict[str, torch.Tensor], source: str) -> torch.Tensor:
    """The [N, D] tensor of ``source`` from an observation dict."""
    group, _, index = source.partition(":")
    tensor = obs[group]
    return tensor[:, int(index)] if index else tensor
