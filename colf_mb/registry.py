"""The registered controllers, with the project's defaults registered.

The registry itself (``CONTROLLERS``, ``register_controller``, ``make_controller``) is
:mod:`physics.controller`, the bottom layer; importing this module adds the defaults: the learned
policies shipped with :mod:`rl` (``rl/assets/checkpoints``, one per method), the model-based
controllers of :mod:`controllers` at their default parameters and the gradient planner.
"""

from __future__ import annotations

from physics.controller import CONTROLLERS, DESCRIPTIONS, make_controller, register_controller


def _register_defaults() -> None:
    """The shipped learned policies (one per method, seed 0) and the model-based controllers."""
    from controllers import register_model_based_controllers
    from controllers.gradient_planner import register as register_gradient_planner
    from rl.policy import register_shipped_policies

    register_shipped_policies()
    register_model_based_controllers()
    register_gradient_planner()


_register_defaults()

__all__ = ["CONTROLLERS", "DESCRIPTIONS", "make_controller", "register_controller"]
