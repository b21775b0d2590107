"""``colf-mb train-locomotion``: PPO for the legged robot's learned locomotion (:mod:`rl.locomotion`).

Options are generated from :class:`rl.locomotion.LocomotionTrainConfig` (one per field, the help
text its docstring). The run folder gets ``policy.npz`` (give it to
``EnvConfig(robot="legged", locomotion=...)`` or ``--locomotion`` of the studies), ``checkpoint.pt``,
``curves.jsonl``, ``curves.png`` and ``summary.json``.
"""

from __future__ import annotations

import dataclasses
import inspect

import typer

from colf_mb.jsonout import dumps


def train_locomotion(**options) -> None:
    """Train a velocity-tracking locomotion policy for the legged robot with PPO (every option: a
    LocomotionTrainConfig field); prints the run's summary as JSON."""
    from rl.locomotion import LocomotionTrainConfig, train_locomotion as run

    cfg = LocomotionTrainConfig(**options)
    try:
        cfg.validate()
    except ValueError as error:
        raise typer.BadParameter(str(error)) from None
    summary = run(cfg)
    print(dumps({k: summary[k] for k in ("env_steps", "iterations", "train_s", "env_steps_per_s", "device")}
                | {"out": summary["config"]["out"], "reward_per_step": summary["final"]["reward_per_step"],
                   "abs_velocity_error": summary["final"]["abs_velocity_error"]}))


def _signature() -> inspect.Signature:
    from colf_mb.commands.train import option_parameters
    from rl.locomotion import LocomotionTrainConfig

    return inspect.Signature(option_parameters((LocomotionTrainConfig, f) for f in dataclasses.fields(LocomotionTrainConfig)))


train_locomotion.__signature__ = _signature()
train_locomotion.device_default_empty = True  # LocomotionTrainConfig.device "" (see colf_mb.cli_errors.usage_errors)


def register(groups: dict) -> None:
    groups["root"].command("train-locomotion", context_settings={"show_default": True})(train_locomotion)
