"""A trained checkpoint as a :class:`physics.controller.Controller` (deterministic mean actions)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import torch

from rl import checkpoint as ckpt
from rl.methods import select

#: Where the shipped checkpoints live: this package's own resources, ``<method>.pt`` (with the
#: commands that made them and their evaluation: ``rl/assets/checkpoints/README.md``)
SHIPPED_DIR = Path(str(resources.files("rl") / "assets" / "checkpoints"))


def resolve_checkpoint(name_or_path: str | Path) -> Path:
    """A checkpoint file, a run folder (its latest checkpoint) or the name of a shipped policy."""
    path = Path(name_or_path)
    if path.exists():
        return ckpt.latest_checkpoint(path)
    shipped = SHIPPED_DIR / f"{name_or_path}.pt"
    if shipped.is_file():
        return shipped
    available = sorted(p.stem for p in SHIPPED_DIR.glob("*.pt")) if SHIPPED_DIR.is_dir() else []
    raise ckpt.CheckpointNotFoundError(
        f"checkpoint must be a checkpoint file, a run folder or a shipped policy name, got {str(name_or_path)!r}: no such "
        f"file or folder, and no shipped policy of that name (shipped: {', '.join(available) or 'none'}); check the path")


def command_scale(action_map: str, env) -> list[float] | None:
    """Per-axis command of a unit action under ``TrainConfig.action_map`` (None for ``clip``): for
    ``envelope``, the trot's command envelope of ``env``'s robot model [m/s, m/s, rad/s]."""
    if action_map == "clip":
        return None
    envelope = getattr(env.robot_model.params, "envelope", None)
    if action_map != "envelope" or envelope is None:
        raise ValueError(f"action_map must be 'clip', or 'envelope' on a robot model with a command envelope (robot='legged'), "
                         f"got {action_map!r} on robot model {env.robot_model.name!r}")
    return [float(e) for e in envelope]


def command_bounds(action_limit: torch.Tensor, scale: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
    """(bound, factor) [3] of the map command = clamp(action, -bound, bound) * factor: the action limit and 1
    (``scale`` None: ``action_map='clip'``), or 1 and ``scale`` (``action_map='envelope'``)."""
    if scale is None:
        return action_limit, torch.ones_like(action_limit)
    return torch.ones_like(scale), scale


def clip_to_bound(actions: torch.Tensor, bound: torch.Tensor) -> torch.Tensor:
    """Actions [..., 3] clipped to +-bound [3] per axis (the clip of :func:`to_commands`, before its factor)."""
    return torch.maximum(torch.minimum(actions, bound), -bound)


def to_commands(actions: torch.Tensor, action_limit: torch.Tensor, scale: torch.Tensor | None = None) -> torch.Tensor:
    """Robot commands [..., 3] (vx, vy [m/s], wz [rad/s]) from policy actions [..., 3] (:func:`command_bounds`):
    clipped to +-action_limit (``scale`` None), or clipped to [-1, 1] and multiplied by ``scale``."""
    bound, factor = command_bounds(action_limit, scale)
    return clip_to_bound(actions, bound) * factor


class LearnedPolicy:
    """Leader and follower actors of a checkpoint; ``act`` returns their mean actions as commands
    (:func:`to_commands`: clipped, or clipped and scaled, as in training).

    Each actor reads only its own observation source (CoLF's follower: obs["follower"], which has
    no goal information). The policies are memoryless, so ``reset`` has nothing to clear.
    """

    def __init__(self, checkpoint: str | Path, device: str | torch.device = "cpu"):
        payload = ckpt.load(resolve_checkpoint(checkpoint), device=device)
        self.model, self.cfg = ckpt.model_from_checkpoint(payload, device)
        self.sources = payload["sources"]
        self.action_limit = torch.tensor(payload["action_limit"], dtype=torch.float32, device=device)
        scale = payload.get("command_scale")  # TrainConfig.action_map='envelope'; absent from checkpoints before it
        #: per-axis command of a unit action, or None: actions are commands, clipped (:func:`to_commands`)
        self.command_scale = None if scale is None else torch.tensor(scale, dtype=torch.float32, device=device)
        self.checkpoint_path = payload["path"]
        self.name = self.cfg.method
        #: training budget behind these weights: env-steps taken, at cfg.num_envs environments
        self.env_steps = int(payload.get("env_steps", 0))

    def reset(self, env, env_ids: torch.Tensor | None = None) -> None:
        """Stateless policies: nothing to reset."""

    @torch.no_grad()
    def role_commands(self, obs: dict[str, torch.Tensor], role: str) -> torch.Tensor:
        """Mean commands [N, 3] (vx, vy [m/s], wz [rad/s]) of one actor, ``role`` 'leader' or 'follower', from
        its own observation source, through this checkpoint's action map (:func:`to_commands`)."""
        if role not in ("leader", "follower"):
            raise ValueError(f"role must be 'leader' or 'follower', got {role!r}")
        actor = self.model.leader if role == "leader" else self.model.follower
        return to_commands(actor(select(obs, self.sources[role])), self.action_limit, self.command_scale)

    def act(self, env, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Mean commands [N, 2, 3] (vx, vy [m/s], wz [rad/s]) in each robot's base frame."""
        return torch.stack([self.role_commands(obs, "leader"), self.role_commands(obs, "follower")], 1)


class ActorPair:
    """Cross-play: the leader actor of one :class:`LearnedPolicy` with the follower actor of another, each
    reading its own observation source through its own checkpoint's action map. The two were not trained
    together, so a pair also pays for the partner mismatch; ``ActorPair(p, p)`` acts as ``p``."""

    def __init__(self, leader: LearnedPolicy, follower: LearnedPolicy):
        self.leader, self.follower = leader, follower
        self.name = f"{leader.name}_leader+{follower.name}_follower"

    def reset(self, env, env_ids: torch.Tensor | None = None) -> None:
        """Stateless policies: nothing to reset."""

    def act(self, env, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Mean commands [N, 2, 3]: the leader's from ``leader``, the follower's from ``follower``."""
        return torch.stack([self.leader.role_commands(obs, "leader"), self.follower.role_commands(obs, "follower")], 1)


def register_shipped_policies() -> list[str]:
    """Register each shipped checkpoint ``<name>.pt`` as controller ``<name>`` (:mod:`physics.controller`)."""
    from physics.controller import register_controller

    names = sorted(p.stem for p in SHIPPED_DIR.glob("*.pt")) if SHIPPED_DIR.is_dir() else []
    from rl.methods import METHODS

    for name in names:
        legged = name.endswith("_legged")  # <method>_legged.pt: trained on robot="legged" (run it there: --robot legged)
        method = METHODS.get(name.removesuffix("_legged"))
        made = "trained on the legged robots, run with --robot legged" if legged else "seed 0"
        description = f"learned policy {name} (shipped checkpoint, {made}): {method.description}" if method else "learned policy (shipped checkpoint)"
        register_controller(name, lambda device, path=SHIPPED_DIR / f"{name}.pt": LearnedPolicy(path, device), description)
    return names
