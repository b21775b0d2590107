"""The one interface that learned policies and model-based controllers share.

Every controller maps what its robots may know to commands for both robots, batched over
environments. Learned policies read ``obs`` (their observation groups); model-based controllers
may read the environment's state (``env.object_pose`` and friends) and must document which
quantities each robot uses.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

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
