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


def check_agent_choice(command: str, checkpoint: str, controller: str) -> None:
    """What ``colf-mb eval`` and ``colf-mb play`` run: exactly one of a checkpoint and a registered
    controller name; raises ``ValueError`` otherwise (before anything is loaded)."""
    if bool(checkpoint) == bool(controller):
        raise ValueError(f"{command} needs exactly one of --checkpoint and --controller, got "
                         f"{'both' if checkpoint else 'neither'}; e.g. --checkpoint colf or --controller lf_mpc (colf-mb eval --list)")
    if controller and controller not in CONTROLLERS:
        make_controller(controller)  # raises the registry's one-line error with the valid names


def make_agent(checkpoint: str, controller: str, device: str = "cpu"):
    """The checkpoint's :class:`rl.policy.LearnedPolicy`, or the registered controller (see
    :func:`check_agent_choice`)."""
    if checkpoint:
        from rl.policy import LearnedPolicy

        return LearnedPolicy(checkpoint, device=device)
    return make_controller(controller, device)


_register_defaults()

__all__ = ["CONTROLLERS", "DESCRIPTIONS", "check_agent_choice", "make_agent", "make_controller", "register_controller"]
