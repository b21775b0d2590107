"""Named controllers that the demo and the studies can build without arguments.

Each entry maps a name to a factory ``(device) -> Controller``. Learned policies load the
checkpoints shipped in ``colf_mb/assets/checkpoints``; model-based controllers are built from
their default parameters.
"""

from __future__ import annotations

from typing import Callable

CONTROLLERS: dict[str, Callable[[str], object]] = {}


def register_controller(name: str, factory: Callable[[str], object]) -> None:
    CONTROLLERS[name] = factory


def make_controller(name: str, device: str = "cpu"):
    if name not in CONTROLLERS:
        raise ValueError(f"unknown controller {name!r}; valid choices: {', '.join(CONTROLLERS) or '(none registered)'}")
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
