"""Bad input on the command line: every ``colf-mb`` command reports it the same way.

:func:`usage_errors` wraps a command (``colf_mb.cli`` wraps every registered one): a ``ValueError``
from the command, the project's way to refuse an input (``"<name> must be <range>, got <value>;
<what to do>"``), becomes typer's usage error, exit code 2 and that one line, no traceback. A
``--device`` option is checked against this machine's devices before the command starts.
"""

from __future__ import annotations

import functools

import typer


def one_line(error: BaseException) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def usage_errors(command):
    """``command`` with ``ValueError`` turned into ``typer.BadParameter`` (exit 2, one line)."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            device = kwargs.get("device")
            # an empty --device is the command's own default where it declares one (train-locomotion:
            # cpu for a new run, the run's device on --resume)
            if isinstance(device, str) and not (device == "" and getattr(command, "device_default_empty", False)):
                from physics.config import check_device

                check_device(device, name="--device")
            return command(*args, **kwargs)
        except ValueError as error:
            raise typer.BadParameter(one_line(error)) from None

    wrapper.usage_errors = True
    return wrapper


def parse_int_list(option: str, text: str, minimum: int = 1) -> list[int]:
    """``"256,1024"`` -> [256, 1024]; else a ``ValueError`` naming ``option`` and the text."""
    parts = [part.strip() for part in str(text).split(",") if part.strip()]
    try:
        values = [int(part) for part in parts]
    except ValueError:
        values = []
    if not values or min(values) < minimum:
        raise ValueError(f"{option} must be comma-separated integers >= {minimum}, got {text!r}; e.g. {option} 256,1024")
    return values
