"""``colf-mb bench mpc`` and ``colf-mb export mpc``: the model-based (rigid-contact) controllers."""

from __future__ import annotations

import typer

from colf_mb.jsonout import dumps

KINDS_HELP = "lf_mpc (leader NMPC + force-feedback follower), centralised_mpc (one NMPC for both robots) or linear_mpc (OSQP linear MPC): the registry names (colf-mb eval --list)."


def register(groups: dict) -> None:
    @groups["bench"].command("mpc")
    def bench_mpc_cmd(
        controller: str = typer.Option("lf_mpc", help=KINDS_HELP),
        horizon: int = typer.Option(20, help="Horizon [intervals of 0.1 s]."),
        solver: str = typer.Option("", help="NMPC solver: osqp_sqp, ipopt, fatrop or sqpmethod (default: the controller's, chosen by measurement: lf_mpc osqp_sqp, centralised_mpc sqpmethod)."),
        qp_solver: str = typer.Option("", help="sqpmethod's QP solver: qrqp, proxqp or qpoases."),
        contact: str = typer.Option("attached", help="free or attached."),
        scenario: str = typer.Option("one_goal", help="Scenario of the episode."),
        episode_s: float = typer.Option(20.0, help="Episode length [s]."),
        seed: int = typer.Option(0, help="Seed of the episode's initial state."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    ) -> None:
        """Closed-loop episode; solve times (median, p95), solves, failures."""
        import torch

        from controllers.bench import bench_mpc

        torch.set_num_threads(1)
        options = {"qp_solver": qp_solver} if qp_solver else None
        try:
            result = bench_mpc(controller, horizon, solver or None, contact, scenario, episode_s, seed, options)
        except ValueError as err:
            raise typer.BadParameter(str(err)) from err
        if as_json:
            typer.echo(dumps(result))
        else:
            typer.echo(
                f"{controller} ({result['solver']}): median {result['median_ms']:.2f} ms, p95 {result['p95_ms']:.2f} ms, "
                f"{result['failures']} failures in {result['solves']} solves, final distance {result['final_distance_m']:.2f} m"
            )

    @groups["export"].command("mpc")
    def export_mpc_cmd(
        controller: str = typer.Option("lf_mpc", help=KINDS_HELP),
        out: str = typer.Option(..., help="Output folder of the artifact."),
        horizon: int = typer.Option(20, help="Horizon [intervals of 0.1 s]."),
        solver: str = typer.Option("", help="NMPC solver (default: the controller's)."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Export into a non-empty --out folder, replacing files of the same name (without it such a folder is refused)."),
    ) -> None:
        """Self-contained artifact: CasADi Function.save, generated C compiled to a shared library,
        OSQP generated C for the linear MPC, manifest and README."""
        from controllers.export import export_mpc

        try:
            manifest = export_mpc(controller, out, horizon=horizon, solver=solver or None, overwrite=overwrite)
        except ValueError as err:
            raise typer.BadParameter(str(err)) from err
        typer.echo(f"exported {manifest['kind']} {manifest['mode']} MPC to {out}")
