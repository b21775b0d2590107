"""``colf-mb demo``."""

from __future__ import annotations

import typer


def register(groups: dict) -> None:
    @groups["root"].command("demo")
    def demo_cmd(
        out: str = typer.Option("results/demo", help="Folder for demo.json and the figures."),
        trials: int = typer.Option(5, help="Trials per (controller, scenario, contact) cell."),
        controller: list[str] = typer.Option(None, help="Registered controllers to evaluate, repeatable (default: colf, mappo_aac and lf_mpc, colf_mb.demo.DEMO_CONTROLLERS; colf-mb eval --list names the others)."),
        device: str = typer.Option("cpu", help="cpu or cuda:0."),
        robot: str = typer.Option("base", help="Robot model: base, or legged (the Go1-class quadrupeds; about 3x the base demo's time on the CPU)."),
    ) -> None:
        """Rigid versus free contact in miniature, then a learned policy, its baseline and the leader-follower MPC side by side."""
        from colf_mb.demo import format_table, run_demo

        summary = run_demo(out, trials=trials, controllers=controller or None, device=device, robot=robot)
        typer.echo("Push 1 s at 0.5 m/s, then back away 1 s:")
        for s in summary["push_and_retreat"]:
            follows = "follows the robot" if s["box_dx_retreat_m"] < -0.1 else "stays behind"
            typer.echo(
                f"  {s['contact']:<9} box moved {s['box_dx_push_m']:+.2f} m while pushed, "
                f"{s['box_dx_retreat_m']:+.2f} m while the robot backed away ({follows})"
            )
        if summary["controllers"]:
            typer.echo("")
            typer.echo(format_table(summary["controllers"]))
        else:
            typer.echo("None of the demo's controllers is registered (colf-mb eval --list).")
        typer.echo(f"Figures and demo.json in {out}/")
