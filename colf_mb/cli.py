"""The `colf-mb` command line.

Sub-commands live in :mod:`colf_mb.commands`, one module per topic; each module defines
``register(groups)`` and adds its commands to the typer apps in ``groups`` (keys: ``root``,
``bench``, ``export``). Modules are discovered at start-up, so adding a command never edits
this file. Every registered command reports bad input alike (:mod:`colf_mb.cli_errors`): a
``ValueError`` becomes a one-line usage error with exit code 2, and ``--device`` is checked first.
Before any command runs, the real-world counterpart scenarios are registered
(:func:`colf_mb.scenarios.register_real_world`), so every ``--scenario`` accepts them.
"""

from __future__ import annotations

import importlib
import pkgutil

import typer

from colf_mb import commands
from colf_mb.cli_errors import usage_errors

app = typer.Typer(
    name="colf-mb",
    help="Two-quadruped cooperative box transport: learned (CoLF, MAPPO) and model-based control in Newton.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_show_locals=False,
)
bench_app = typer.Typer(help="Benchmarks: each prints a JSON object with --json.", no_args_is_help=True)
export_app = typer.Typer(help="Export policies and controllers for deployment.", no_args_is_help=True)
app.add_typer(bench_app, name="bench")
app.add_typer(export_app, name="export")

GROUPS = {"root": app, "bench": bench_app, "export": export_app}


@app.callback()
def _before_every_command() -> None:
    # Every --scenario of every command accepts the real-world counterparts: register them here,
    # explicitly, once (colf_mb.scenarios; importing a module registers nothing).
    from colf_mb.scenarios import register_real_world

    register_real_world()


def _register_commands() -> None:
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(GROUPS)
    for group in GROUPS.values():
        for info in group.registered_commands:
            if not getattr(info.callback, "usage_errors", False):
                info.callback = usage_errors(info.callback)


_register_commands()


def main() -> None:
    app()


if __name__ == "__main__":
    main()
