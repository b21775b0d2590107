"""``colf-mb study NAME``: run a study from ``studies/``."""

from __future__ import annotations

import importlib

import typer

STUDIES = ("paper", "rigid_vs_free", "misalignment", "real_scenarios", "scaling", "legged", "transfer")


def register(groups: dict) -> None:
    @groups["root"].command("study")
    def study_cmd(
        name: str = typer.Argument(..., help=f"Study: {', '.join(STUDIES)}."),
        quick: bool = typer.Option(False, help="Small budgets and few trials (minutes on the CPU); what CI runs."),
        out: str = typer.Option("results", help="Parent folder of the study's results folder."),
        device: str = typer.Option("cpu", help="cpu or cuda:0."),
        robot: str = typer.Option("base", help="paper, real_scenarios and rigid_vs_free: the robot model the controllers run on, base or "
                                  "legged (transfer runs both; rigid_vs_free on legged: one environment per cell, no gradient planner)."),
        locomotion: str = typer.Option("trot", help="legged only: the legged robots' locomotion controller, trot, learned (the shipped policy) or the path of a "
                                       "learned policy.npz (colf-mb train-locomotion)."),
        gpu_results: str = typer.Option("", help="scaling only: folder written by studies/gpu_env_scaling.sh."),
        runs: str = typer.Option("runs/paper", help="paper only: folder of trained runs <method>_seed<k> (reused, never retrained)."),
        execution: str = typer.Option("", help="paper and transfer: ground_truth, perception (both robots perceive), leader_oracle (the leader "
                                      "gets the true object and goal, the follower perceives), a comma-separated list, all, or both "
                                      "(ground_truth,perception); default: the study's protocol (paper: all, transfer: ground_truth)."),
        checkpoints: str = typer.Option("runs", help="paper only: runs (each seed's run in --runs) or shipped (the shipped seed-0 checkpoints on every seed's trials)."),
        camera: str = typer.Option("fast", help="paper and transfer, perception executions: fast (96 x 56) or paper (1280 x 720 resized to 224 x 224 before grounding)."),
        figures: bool = typer.Option(True, help="paper only: draw the learning-curve and trajectory figures."),
        methods: str = typer.Option("", help="paper, real_scenarios and misalignment: comma-separated subset of the study's methods "
                                    "(paper: mappo, mappo_aac, colf_no_aac, colf_no_ce, colf; default: all)."),
        controllers: str = typer.Option("", help="rigid_vs_free and transfer: comma-separated registry names (default: the study's list)."),
        legged_checkpoints: str = typer.Option("", help="transfer only: comma-separated checkpoints or run folders of colf-mb train "
                                               "--robot legged (one per method), run on legged beside the policies made on base."),
        jobs: int = typer.Option(1, help="rigid_vs_free only: processes evaluating the grid's work units (cells or groups, see --batch) in parallel (1 torch thread each)."),
        trials: int = typer.Option(0, help="rigid_vs_free, paper, transfer and legged: trials per cell (paper: per seed; legged: environments per "
                                   "experiment) instead of the protocol's (0: the protocol's)."),
        scenarios: str = typer.Option("", help="real_scenarios only: comma-separated subset of the five counterpart scenarios (default: all)."),
        merge: str = typer.Option("", help="rigid_vs_free only: comma-separated rigid_vs_free folders whose rows_done.jsonl "
                                  "to merge into one table and figure in --out (runs nothing)."),
        batch: str = typer.Option("cell", help="rigid_vs_free only: cell (one environment per cell; CPU) or group (one environment "
                                  "per controller, contact and scenario, all frictions and masses batched; GPU)."),
    ) -> None:
        """Run a study; writes CSV, Markdown tables, PNG figures and provenance, prints a one-line summary."""
        if name not in STUDIES:
            raise typer.BadParameter(f"unknown study {name!r}; valid choices: {', '.join(STUDIES)}")
        try:
            module = importlib.import_module(f"studies.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"studies.{name}":
                raise
            raise typer.BadParameter(f"study {name!r} is not implemented yet") from err
        paper = {"runs": runs, "execution": execution or "all", "checkpoints": checkpoints, "camera": camera, "trials": trials or None,
                 "figures": figures}
        if name not in ("paper", "transfer") and (execution or camera != "fast"):
            raise typer.BadParameter(f"--execution and --camera apply to paper and transfer only, not {name}")
        if name != "paper" and (checkpoints != "runs" or not figures):
            raise typer.BadParameter(f"--checkpoints and --no-figures apply to paper only, not {name}")
        subset = {}
        if methods:
            if name not in ("paper", "real_scenarios", "misalignment"):
                raise typer.BadParameter("--methods applies to paper, real_scenarios and misalignment only")
            subset["methods"] = tuple(m.strip() for m in methods.split(",") if m.strip())
            unknown = [m for m in subset["methods"] if m not in module.METHODS]
            if unknown or not subset["methods"]:
                raise typer.BadParameter(f"unknown methods {unknown}; valid choices: {', '.join(module.METHODS)}")
        if merge:
            if name != "rigid_vs_free":
                raise typer.BadParameter("--merge applies to rigid_vs_free only")
            typer.echo(module.merge([m.strip() for m in merge.split(",") if m.strip()], out))
            return
        if scenarios:
            if name != "real_scenarios":
                raise typer.BadParameter("--scenarios applies to real_scenarios only")
            subset["scenarios"] = tuple(x.strip() for x in scenarios.split(",") if x.strip())
        rigid = {"controllers": [c.strip() for c in controllers.split(",") if c.strip()] or None, "jobs": jobs, "trials": trials or None, "batch": batch}
        if name != "rigid_vs_free" and (jobs != 1 or batch != "cell"):
            raise typer.BadParameter("--jobs and --batch apply to rigid_vs_free only")
        if name != "transfer" and legged_checkpoints:
            raise typer.BadParameter(f"--legged-checkpoints applies to transfer only, not {name}")
        if name not in ("rigid_vs_free", "transfer") and controllers:
            raise typer.BadParameter("--controllers applies to rigid_vs_free and transfer only")
        if name not in ("rigid_vs_free", "paper", "legged", "transfer") and trials:
            raise typer.BadParameter("--trials applies to rigid_vs_free, paper, transfer and legged only")
        if trials < 0:
            raise typer.BadParameter(f"--trials must be at least 1 (0: the protocol's), got {trials}")
        if jobs < 1:
            raise typer.BadParameter(f"--jobs must be at least 1, got {jobs}")
        if robot != "base":
            if name not in ("paper", "real_scenarios", "rigid_vs_free"):
                raise typer.BadParameter(f"--robot applies to paper, real_scenarios and rigid_vs_free (transfer runs base and legged), not {name}")
            from physics.config import check_choice
            from physics.robots import ROBOT_MODELS

            check_choice("robot model", robot, tuple(ROBOT_MODELS))
        if locomotion != "trot" and name != "legged":
            raise typer.BadParameter(f"--locomotion applies to legged only, not {name}")
        kwargs = {"scaling": {"gpu_results": gpu_results}, "paper": paper, "rigid_vs_free": rigid,
                  "legged": {"trials": trials or None, "locomotion": locomotion},
                  "transfer": {"trials": trials or None, "controllers": rigid["controllers"], "execution": execution or "ground_truth",
                               "camera": camera, "legged_checkpoints": [c.strip() for c in legged_checkpoints.split(",") if c.strip()]}}.get(name, {}) | subset
        if robot != "base":
            kwargs["robot"] = robot
        typer.echo(module.run(out, quick=quick, device=device, **kwargs))
