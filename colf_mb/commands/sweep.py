"""``colf-mb sweep``: one training process per (method, seed) queued onto devices, then the paper
study's evaluation of all of them (:mod:`colf_mb.sweep`)."""

from __future__ import annotations

import shlex

import typer

from colf_mb.cli_errors import parse_int_list


def register(groups: dict) -> None:
    from studies.paper import EXECUTIONS, FULL, METHODS

    @groups["root"].command("sweep")
    def sweep_cmd(
        methods: str = typer.Option(",".join(METHODS), help=f"Comma-separated methods ({', '.join(METHODS)})."),
        seeds: str = typer.Option(",".join(map(str, FULL["seeds"])), help="Comma-separated training seeds."),
        devices: str = typer.Option("cpu", help="Comma-separated devices (cpu, cuda:N) the runs are queued onto, one run "
                                    "at a time each; list a device twice to run two at a time on it."),
        runs: str = typer.Option("runs/paper", help="Folder of the run folders <method>_seed<k> (the paper study's --runs)."),
        out: str = typer.Option("results", help="Parent folder of the evaluation's results folder (<out>/sweep)."),
        total_steps: int = typer.Option(FULL["train_steps"], help="Training budget of each run \\[env-steps] (default: the paper study's)."),
        num_envs: int = typer.Option(FULL["num_envs"], help="Environments of each run (default: the paper study's)."),
        train_args: str = typer.Option("", help="More colf-mb train options for every fresh run, e.g. \"--learning-rate 3e-4 "
                                       "--torch-threads 1\" (not the options the sweep sets; a resumed run keeps its own)."),
        trials: int = typer.Option(FULL["trials"], help="Evaluation episodes per seed and scenario."),
        execution: str = typer.Option("ground_truth", help=f"Evaluation: {', '.join(EXECUTIONS)}, a comma-separated list of them, all or both (perception and leader_oracle: onboard cameras, slow on the CPU)."),
        eval_device: str = typer.Option("", help="Device of the evaluation (default: the first of --devices)."),
        episode_length_s: float = typer.Option(0.0, help="Evaluation episode time-out \\[s]; 0: the protocol's 20 s."),
        evaluate: bool = typer.Option(True, help="Evaluate the runs once all are trained."),
        progress: bool = typer.Option(True, help="Show a progress bar over the runs (each run's console goes to its train.log)."),
    ) -> None:
        """Train every (method, seed) as its own colf-mb train process on the listed devices (finished runs are
        skipped, interrupted ones resumed), then evaluate them all with the paper study's protocol."""
        from colf_mb.sweep import sweep

        try:
            arguments = shlex.split(train_args)
        except ValueError as error:
            raise ValueError(f"--train-args must be a shell-quoted option list, got {train_args!r} ({error})") from None
        try:
            summary = sweep([m.strip() for m in methods.split(",") if m.strip()], parse_int_list("--seeds", seeds, 0),
                            [d.strip() for d in devices.split(",") if d.strip()], runs, out, total_steps, num_envs,
                            arguments, trials, execution, eval_device, episode_length_s or None, evaluate, progress)
        except RuntimeError as error:  # failed runs: one line, exit code 1
            typer.echo(str(error), err=True)
            raise typer.Exit(1) from None
        typer.echo(summary)
