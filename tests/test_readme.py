"""The README's commands are the CLI's: every ``colf-mb`` line in a bash block of README.md parses
with the real command-line parser (sub-command names, option names, option values and their
types), and the instant ones run."""

import shlex
from pathlib import Path

import pytest
import typer
from typer._click.exceptions import UsageError  # typer's own click, which its commands use
from typer.testing import CliRunner

from colf_mb.cli import app

README = Path(__file__).resolve().parent.parent / "README.md"


def _readme_commands() -> list[str]:
    """``colf-mb ...`` commands of the README's bash blocks (after ``&&`` too, comments dropped; of a
    ``torchrun ... -m colf_mb ...`` line the part after ``-m colf_mb``)."""
    commands, in_bash = [], False
    for line in README.read_text().splitlines():
        if line.startswith("```"):
            in_bash = line.strip() == "```bash"
            continue
        if in_bash:
            for part in line.split("&&"):
                part = part.split(" #")[0].strip()
                if part.startswith("torchrun") and " -m colf_mb " in part:  # torchrun's own options aside
                    part = "colf-mb " + part.split(" -m colf_mb ", 1)[1]
                if part.startswith("colf-mb"):
                    commands.append(part)
    return commands


COMMANDS = _readme_commands()


def test_the_readme_has_the_tour():
    assert len(COMMANDS) >= 12
    assert any(c.startswith("colf-mb train ") for c in COMMANDS) and any("eval --controller" in c for c in COMMANDS)


def _parse(args: list[str]):
    """Resolve the sub-command chain of ``args`` and parse its options without running it; the
    context of the last command."""
    ctx = typer.main.get_command(app).make_context("colf-mb", list(args), resilient_parsing=False)
    while hasattr(ctx.command, "resolve_command"):  # a group: descend into the named sub-command
        words = list(getattr(ctx, "_protected_args", None) or getattr(ctx, "protected_args", [])) + ctx.args
        name, command, rest = ctx.command.resolve_command(ctx, words)
        ctx = command.make_context(name, rest, parent=ctx, resilient_parsing=False)
    return ctx


@pytest.mark.parametrize("command", COMMANDS)
def test_readme_command_parses(command):
    ctx = _parse(shlex.split(command)[1:])
    assert ctx.args == [] and ctx.params  # every word was an option or value the command knows


def test_parser_refuses_what_the_cli_refuses():
    with pytest.raises(UsageError):
        _parse(["eval", "--controller", "lf_mpc", "--no-such-option", "1"])
    with pytest.raises(UsageError):
        _parse(["bench", "mpc", "--horizon", "twenty"])


def test_instant_readme_commands_run():
    for command in [c for c in COMMANDS if c in ("colf-mb eval --list",)]:
        result = CliRunner().invoke(app, shlex.split(command)[1:])
        assert result.exit_code == 0 and "lf_mpc" in result.output, command
