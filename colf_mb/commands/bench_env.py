"""``colf-mb bench env``: environment throughput."""

from __future__ import annotations

import typer

from colf_mb.cli_errors import parse_int_list
from colf_mb.jsonout import dumps


def register(groups: dict) -> None:
    _register_env(groups)
    _register_solver(groups)


def _register_env(groups: dict) -> None:
    @groups["bench"].command("env")
    def bench_env_cmd(
        num_envs: str = typer.Option("256", help="Number of parallel environments; a comma-separated list sweeps sizes."),
        steps: int = typer.Option(200, help="Timed environment steps (after warm-up)."),
        device: str = typer.Option("cpu", help="cpu or cuda:0."),
        contact: str = typer.Option("free", help="free or attached."),
        solver: str = typer.Option("semi_implicit", help="semi_implicit or xpbd."),
        robot: str = typer.Option("base", help="Robot model: base or legged; a comma-separated list (legged,base) times each at every size."),
        bare: bool = typer.Option(False, help="Time only the Newton substeps (no observations, rewards, resets)."),
        collision_interval: int = typer.Option(0, help="Substeps per collision detection, 1 (every substep) to 4 (once per step); 0: EnvConfig's default."),
        contacts_per_world: int = typer.Option(0, help="Rigid-contact buffer slots per environment; 0: automatic (EnvConfig.contacts_per_world)."),
        mujoco_iterations: int = typer.Option(0, help="robot legged: MuJoCo's solver iterations per physics step; 0: MuJoCo's default (100)."),
        mujoco_ls_iterations: int = typer.Option(0, help="robot legged: MuJoCo's line-search iterations; 0: MuJoCo's default (50)."),
        mujoco_solver: str = typer.Option("newton", help="robot legged: MuJoCo's constraint solver, newton (MuJoCo's default) or cg."),
        mujoco_jacobian: str = typer.Option("auto", help="robot legged: MuJoCo's constraint Jacobian, auto (MuJoCo's default), dense or sparse."),
        mujoco_integrator: str = typer.Option("euler", help="robot legged: MuJoCo's integrator, euler (the default: semi-implicit, implicit in joint damping) or implicitfast (Newton's default)."),
        locomotion: str = typer.Option("trot", help="robot legged: the locomotion controller inside the step, trot, learned (the shipped policy) or the path of a policy.npz."),
        cuda_graph: bool = typer.Option(True, help="On CUDA, replay the step (with --bare: the physics substeps) from a captured CUDA graph."),
        cpu_graph: bool = typer.Option(True, help="On the CPU, replay the physics substeps from a Warp CPU graph (EnvConfig.cpu_graph)."),
        peer: str = typer.Option("", help="Also time a peer simulator at each size: 'vmas' (its transport scenario)."),
        plot: str = typer.Option("", help="Write a PNG of env-steps/s against the number of environments here."),
        profile: bool = typer.Option(False, help="CUDA only: time each Warp kernel of the (uncaptured) step instead, per size and --robot; prints ms per step per kernel."),
        as_json: bool = typer.Option(False, "--json", help="Print one JSON object (a list when sweeping)."),
    ) -> None:
        """Env-steps per second of the full step: physics, observations, rewards and resets."""
        from physics.bench import bench_env, kernel_profile

        sizes = parse_int_list("--num-envs", num_envs)
        physics = {"contact": contact, "solver": solver, "contacts_per_world": contacts_per_world,
                   **({"collision_interval": collision_interval} if collision_interval else {})}
        robots = [r.strip() for r in robot.split(",") if r.strip()]

        def mujoco_opts(robot_name: str) -> dict:  # MuJoCo's solver settings belong to the legged robots only
            return {"mujoco_iterations": mujoco_iterations, "mujoco_ls_iterations": mujoco_ls_iterations,
                    "mujoco_solver": mujoco_solver, "mujoco_jacobian": mujoco_jacobian, "mujoco_integrator": mujoco_integrator,
                    "locomotion": locomotion} if robot_name == "legged" else {}

        if locomotion != "trot" and "legged" not in robots:
            raise typer.BadParameter(f"--locomotion {locomotion!r} drives the legged robots; --robot {robot!r} has none (add legged)")

        if peer not in ("", "vmas"):
            raise typer.BadParameter(f"unknown peer {peer!r}; valid choices: vmas")
        if profile:
            if not device.startswith("cuda"):
                raise typer.BadParameter(f"--profile needs a CUDA device (Warp's CUDA activity timing), got {device!r}")
            profiles = [kernel_profile(n, steps, device, robot=r, **physics, **mujoco_opts(r)) | {"robot": r} for n in sizes for r in robots]
            if as_json:
                typer.echo(dumps(profiles[0] if len(profiles) == 1 else profiles))
                return
            for p in profiles:
                typer.echo(f"{p['num_envs']} envs, robot {p['robot']}, {p['device_name']}: Warp kernels {p['warp_kernel_ms_per_step']:.3f} ms/step "
                           f"({p['warp_launches_per_step']:.0f} launches), uncaptured wall {p['wall_ms_per_step_uncaptured']:.3f} ms/step")
                for k in p["kernels"]:
                    typer.echo(f"  {k['ms_per_step']:8.4f} ms  {k['launches_per_step']:5.1f}x  {100 * k['share']:5.1f} %  {k['kernel']}")
            return
        results = []
        for n, robot_name in ((n, r) for n in sizes for r in robots):
            r = bench_env(n, steps, device=device, bare=bare, cuda_graph=cuda_graph, cpu_graph=cpu_graph, robot=robot_name, **physics,
                          **mujoco_opts(robot_name))
            r["robot"] = robot_name
            if robot_name == "legged":
                r["solver"] = "SolverMuJoCo (MuJoCo C on the CPU, MuJoCo Warp on CUDA)"
            results.append(r)
            if peer:
                from physics.peers import bench_vmas_transport

                v = bench_vmas_transport(n, steps, device=device)
                r["vmas_env_steps_per_s"] = v["env_steps_per_s"]
                r["vmas_sim_seconds_per_s"] = v["sim_seconds_per_s"]
                r["ratio_ours_over_vmas"] = r["env_steps_per_s"] / v["env_steps_per_s"]
            if not as_json:
                extra = f", VMAS transport {r['vmas_env_steps_per_s']:,.0f}" if peer else ""
                typer.echo(
                    f"{r['env_steps_per_s']:,.0f} env-steps/s ({r['mode']}, {n} envs, robot {robot_name}, {r['device_name']}, "
                    f"{'SolverMuJoCo' if robot_name == 'legged' else solver}, {r['substeps']} substeps){extra}"
                )
        if plot:
            from colf_mb.plots import save_scaling_plot

            save_scaling_plot(results, plot)
        if as_json:
            typer.echo(dumps(results[0] if len(results) == 1 else results))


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
            typer.echo(dumps(rows))
            return
        for r in rows:
            typer.echo(
                f"{r['solver']:>14}: slide stop {r['slide_stop_m']:.4f} m (closed form {r['slide_stop_expected_m']:.4f}), "
                f"push speed {r['push_box_speed_m_s']:.3f}/{r['push_command_m_s']} m/s, "
                f"spin after 1 s {r['spin_after_1s_rad_s']:.3f} rad/s, {r['env_steps_per_s']:,.0f} env-steps/s"
            )
