"""``colf-mb sysid``: box mass and friction from a logged push (see :mod:`colf_mb.sysid`)."""

from __future__ import annotations

import typer

from colf_mb.jsonout import dumps


def register(groups: dict) -> None:
    @groups["root"].command("sysid")
    def sysid_cmd(
        log: str = typer.Option(None, "--log", help="Log file (.npz, format in colf_mb.sysid)."),
        synthetic: bool = typer.Option(False, "--synthetic", help="Make a log with the environment first (self-check)."),
        true_mass: float = typer.Option(8.0, help="--synthetic: box mass of the log, kg."),
        true_friction: float = typer.Option(0.4, help="--synthetic: box-ground friction coefficient of the log."),
        duration: float = typer.Option(5.0, help="--synthetic: log length, s."),
        seed: int = typer.Option(0, help="--synthetic: 0 = standard excitation, else randomised push speeds."),
        save_log: str = typer.Option(None, help="--synthetic: also write the log here (.npz)."),
        iterations: int = typer.Option(40, help="Gradient-descent iterations."),
        window: int = typer.Option(2, help="Truncated back-propagation window, control steps."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    ) -> None:
        """Estimate the box mass (kg) and box-ground friction coefficient by gradient descent through the differentiable simulator."""
        from colf_mb.sysid import SysIdLog, identify, synthetic_log

        from physics.config import check_number

        if (log is None) == (not synthetic):
            raise typer.BadParameter("give exactly one of --log FILE or --synthetic")
        # before the (slow) synthetic log: what identify() would refuse after it
        check_number("--iterations", iterations, 1, integer=True, hint="the descent needs at least one step")
        check_number("--window", window, 1, integer=True, hint="gradients are truncated to this many control steps")
        if synthetic:
            check_number("--duration", duration, 0.0, low_open=True)
        data = synthetic_log(true_mass, true_friction, duration, seed) if synthetic else SysIdLog.load(log)
        if synthetic and save_log:
            data.save(save_log)
        result = identify(data, iterations=iterations, window=window, progress=not as_json)
        out = result.to_dict()
        out["log"] = "synthetic" if synthetic else log
        out["log_steps"] = data.steps
        if synthetic:
            out.update(true_mass=true_mass, true_friction=true_friction,
                       mass_error=abs(result.mass - true_mass) / true_mass,
                       friction_error=abs(result.friction - true_friction) / true_friction)
        if as_json:
            typer.echo(dumps(out))
            return
        typer.echo(f"mass {result.mass:.3f} kg, friction {result.friction:.4f} (trajectory error {result.initial_loss:.4g} -> "
                   f"{result.loss:.4g} after {result.iterations} iterations, {result.wall_s:.1f} s)")
        if synthetic:
            typer.echo(f"true: mass {true_mass} kg ({100 * out['mass_error']:.1f} % off), friction {true_friction} ({100 * out['friction_error']:.1f} % off)")
