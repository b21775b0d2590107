"""``colf-mb bench env``: environment throughput."""

from __future__ import annotations

import json

import typer


def register(groups: dict) -> None:
    _register_env(groups)
    _register_solver(groups)


def _register_env(groups: dict) -> None:
    @groups["bench"].command("env")
    def bench_env_cmd(
        num_envs: int = typer.Option(256, help="Number of parallel environments."),
        steps: int = typer.Option(200, help="Timed environment steps (after warm-up)."),
        device: str = typer.Option("cpu", help="cpu or cuda:0."),
        contact: str = typer.Option("free", help="free or attached."),
        solver: str = typer.Option("semi_implicit", help="semi_implicit or xpbd."),
        bare: bool = typer.Option(False, help="Time only the Newton substeps (no observations, rewards, resets)."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object."),
    ) -> None:
        """Env-steps per second of the full step: physics, observations, rewards and resets."""
        from physics.bench import bench_env

        result = bench_env(num_envs, steps, device=device, bare=bare, contact=contact, solver=solver)
        if as_json:
            typer.echo(json.dumps(result))
        else:
            typer.echo(
                f"{result['env_steps_per_s']:,.0f} env-steps/s ({result['mode']}, {num_envs} envs, "
                f"{result['device_name']}, {solver}, {result['substeps']} substeps)"
            )


def _register_solver(groups: dict) -> None:
    @groups["bench"].command("solver")
    def bench_solver_cmd(
        num_envs: int = typer.Option(256, help="Environments for the throughput column."),
        as_json: bool = typer.Option(False, "--json", help="Print a JSON list."),
    ) -> None:
        """Compare the supported Newton solvers on sliding accuracy, pushing, spin stability and speed."""
        from physics.bench import solver_comparison

        rows = solver_comparison(num_envs=num_envs)
        if as_json:
            typer.echo(json.dumps(rows))
            return
        for r in rows:
            typer.echo(
                f"{r['solver']:>14}: slide stop {r['slide_stop_m']:.4f} m (closed form {r['slide_stop_expected_m']:.4f}), "
                f"push speed {r['push_box_speed_m_s']:.3f}/{r['push_command_m_s']} m/s, "
                f"spin after 1 s {r['spin_after_1s_rad_s']:.3f} rad/s, {r['env_steps_per_s']:,.0f} env-steps/s"
            )
