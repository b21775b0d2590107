"""The one interface that learned policies and model-based controllers share, and their registry.

Every controller maps what its robots may know to commands for both robots, batched over
environments. Learned policies read ``obs`` (their observation groups); model-based controllers
may read the environment's state (``env.object_pose`` and friends) and must document which
quantities each robot uses.
"""

from __future__ import annotations

from typing import Callable, Protocol, runtime_checkable

import torch


@runtime_checkable
class Controller(Protocol):
    """Batched two-robot controller.

    ``act`` returns commands [N, 2, 3]: (vx [m/s], vy [m/s], wz [rad/s]) per robot in that robot's
    base frame; robot 0 is the leader, robot 1 the follower.
    """

    name: str

    def reset(self, env, env_ids: torch.Tensor | None = None) -> None:
        """Clear internal state (plans, filters) for ``env_ids`` (all when None)."""

    def act(self, env, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        """Commands [N, 2, 3] for the current step."""


# --- registry ---------------------------------------------------------------------------------
# Named controllers that the demo, ``colf-mb eval --controller`` and the studies build without
# arguments: name -> factory ``(device) -> Controller``, and one line of description. It lives in
# the bottom layer so that ``rl`` and ``controllers`` register their controllers without importing
# the application; ``colf_mb.registry`` registers the defaults.

CONTROLLERS: dict[str, Callable[[str], Controller]] = {}
DESCRIPTIONS: dict[str, str] = {}
"""One line per registered controller (what ``colf-mb eval --list`` prints)."""


def register_controller(name: str, factory: Callable[[str], Controller], description: str = "") -> None:
    CONTROLLERS[name] = factory
    DESCRIPTIONS[name] = description


def make_controller(name: str, device: str = "cpu") -> Controller:
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be a registered name, one of {', '.join(CONTROLLERS) or '(none registered)'}, "
                         f"got {name!r}; colf-mb eval --list describes them")
    return CONTROLLERS[name](device)
