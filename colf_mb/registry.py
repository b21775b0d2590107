"""Named controllers that the demo and the studies can build without arguments.

Each entry maps a name to a factory ``(device) -> Controller``. Learned policies load the
checkpoints shipped in ``colf_mb/assets/checkpoints``; model-based controllers are built from
their default parameters.
"""

from __future__ import annotations

from typing import Callable

CONTROLLERS: dict[str, Callable[[str], object]] = {}
DESCRIPTIONS: dict[str, str] = {}
"""One line per registered controller (what ``colf-mb eval --list`` prints)."""


def register_controller(name: str, factory: Callable[[str], object], description: str = "") -> None:
    CONTROLLERS[name] = factory
    DESCRIPTIONS[name] = description


def make_controller(name: str, device: str = "cpu"):
    if name not in CONTROLLERS:
        raise ValueError(f"controller must be a registered name, one of {', '.join(CONTROLLERS) or '(none registered)'}, "
                         f"got {name!r}; colf-mb eval --list describes them")
    return CONTROLLERS[name](device)


def _register_defaults() -> None:
    """The shipped learned policies (one per method, seed 0) and the model-based controllers."""
    from controllers import register_model_based_controllers
    from controllers.gradient_planner import register as register_gradient_planner
    from rl.policy import register_shipped_policies

    register_shipped_policies()
    register_model_based_controllers()
    register_gradient_planner()


_register_defaults()
