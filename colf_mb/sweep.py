"""``colf-mb sweep``: train every (method, seed) as its own process, queued onto a list of devices,
then evaluate them all with the ``paper`` study's evaluation.

Each run is a plain ``python -m colf_mb train`` subprocess writing ``<runs>/<method>_seed<k>/``
(the folder name :func:`studies.paper.checkpoint_for` reads), with its console in ``train.log``
there. A device ``cuda:K`` runs its processes with ``CUDA_VISIBLE_DEVICES=K`` and ``--device
cuda:0``; ``cpu`` with no GPU visible. A device listed twice takes two runs at a time.

Resumable: a run whose ``final.pt`` has reached the budget is skipped; one with checkpoints is
continued (``--resume``); one with run files but no checkpoint (killed before its first) starts
over (``--overwrite``). Evaluation starts only when every run has finished.
"""

from __future__ import annotations

import os
import shlex
import subprocess
import sys
import time
from collections import deque
from dataclasses import dataclass
from pathlib import Path

from physics.config import check_device, check_number

SET_BY_SWEEP = ("--method", "--seed", "--device", "--out", "--run-name", "--total-steps", "--num-envs", "--resume",
                "--overwrite", "--distributed", "--no-distributed", "--progress", "--no-progress")
"""``colf-mb train`` options the sweep sets itself (not allowed in ``train_args``)."""
LOG = "train.log"


@dataclass
class Run:
    """One (method, seed) of the sweep and what it needs: ``done``, ``resume``, ``overwrite`` or ``fresh``."""

    method: str
    seed: int
    folder: Path
    action: str = "fresh"

    @property
    def name(self) -> str:
        return self.folder.name


def run_folder_name(method: str, seed: int) -> str:
    """``<method>_seed<seed>``: the folder that the paper study's evaluation reads."""
    return f"{method}_seed{seed}"


def check_devices(devices: list[str]) -> list[str]:
    """Each entry ``cpu`` or ``cuda:N`` of this machine; else a ValueError naming it."""
    if not devices:
        raise ValueError("--devices must name at least one device (cpu or cuda:N), got none; e.g. --devices cuda:0,cuda:1")
    for device in devices:
        if device != "cpu" and not device.startswith("cuda:"):
            raise ValueError(f"--devices entries must be cpu or cuda:N (the sweep sets CUDA_VISIBLE_DEVICES=N), got {device!r}")
        check_device(device, name="--devices entry", hint="list only this machine's devices")
    return devices


def check_train_args(train_args: list[str], methods, total_steps: int, num_envs: int) -> None:
    """``train_args`` must be valid ``colf-mb train`` options other than :data:`SET_BY_SWEEP`;
    parsed and validated as ``colf-mb train`` would, with each method and the sweep's budget and
    environment count, before any run starts."""
    import typer.main

    from colf_mb.cli import app
    from colf_mb.commands.train import _config_from_options

    fixed = sorted({arg.split("=")[0] for arg in train_args} & set(SET_BY_SWEEP))
    if fixed:
        raise ValueError(f"--train-args must not set {', '.join(fixed)}, got {shlex.join(train_args)!r}; "
                         f"the sweep sets them (use its own options)")
    command = typer.main.get_command(app).commands["train"]
    try:
        for method in methods:
            context = command.make_context("train", ["--method", method, "--total-steps", str(total_steps),
                                                     "--num-envs", str(num_envs), *train_args])
            _config_from_options(context.params)
    except Exception as error:
        message = getattr(error, "format_message", None)
        if message is None:
            raise
        raise ValueError(f"--train-args must be colf-mb train options, got {shlex.join(train_args)!r}: {message()}") from None


def plan(methods, seeds, runs: Path, total_steps: int) -> list[Run]:
    """The sweep's runs, each with what it needs (see :class:`Run`)."""
    from rl import checkpoint as ckpt
    from rl import run_folder

    out = []
    for method in methods:
        for seed in seeds:
            run = Run(method, seed, runs / run_folder_name(method, seed))
            final = run.folder / "checkpoints" / "final.pt"
            try:
                finished = final.is_file() and ckpt.read(final)["env_steps"] >= total_steps
            except ckpt.CheckpointError:
                finished = False  # an unreadable final.pt: continue from the newest readable checkpoint
            if finished:
                run.action = "done"
            elif (run.folder / "checkpoints").is_dir() and any((run.folder / "checkpoints").glob("model_*.pt")):
                run.action = "resume"
            elif run_folder.run_files(run.folder):
                run.action = "overwrite"
            out.append(run)
    return out


def train_command(run: Run, device: str, total_steps: int, num_envs: int, train_args: list[str]) -> list[str]:
    """The ``colf-mb train`` command line of ``run`` inside a process that sees only ``device``."""
    command = [sys.executable, "-m", "colf_mb", "train", "--no-progress", "--total-steps", str(total_steps),
               "--device", "cuda:0" if device.startswith("cuda") else "cpu"]
    if run.action == "resume":
        return command + ["--resume", str(run.folder)]
    command += ["--method", run.method, "--seed", str(run.seed), "--num-envs", str(num_envs),
                "--out", str(run.folder.parent), "--run-name", run.name, *train_args]
    return command + (["--overwrite"] if run.action == "overwrite" else [])


def log_tail(path: Path, chars: int = 300) -> str:
    """The end of a run's last attempt in its log, on one line: the error a failed run printed
    (typer's boxed usage error or a traceback's last lines), without the box drawing."""
    text = path.read_text(errors="replace").rsplit("\n# ", 1)[-1].split("\n", 1)[-1]
    text = " ".join(text.translate({ord(c): " " for c in "╭╮╰╯│─"}).split())
    return text[-chars:] if text else "(empty)"


def _visible(device: str) -> dict[str, str]:
    # COLUMNS: a wide console, so that an error message reaches train.log on one line
    return {**os.environ, "CUDA_VISIBLE_DEVICES": device.split(":")[1] if device.startswith("cuda") else "",
            "COLUMNS": "1000"}


def train_all(runs: list[Run], devices: list[str], total_steps: int, num_envs: int, train_args: list[str],
              progress: bool = True, poll_s: float = 0.5) -> list[str]:
    """Train the runs that are not done, at most one per entry of ``devices`` at a time; returns
    one line per failed run (exit code, log file, its last line)."""
    from tqdm import tqdm

    queue = deque(r for r in runs if r.action != "done")
    free, running, failed = list(devices), {}, []
    bar = tqdm(total=len(queue), unit="run", desc="sweep", disable=not progress)
    try:
        while queue or running:
            while queue and free:
                run, device = queue.popleft(), free.pop(0)
                run.folder.mkdir(parents=True, exist_ok=True)
                log = open(run.folder / LOG, "a")
                command = train_command(run, device, total_steps, num_envs, train_args)
                log.write(f"# {time.strftime('%Y-%m-%d %H:%M:%S')} on {device}: {shlex.join(command)}\n")
                log.flush()
                process = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=_visible(device))
                running[process] = (run, device, log, time.perf_counter())
            time.sleep(poll_s)
            for process in [p for p in running if p.poll() is not None]:
                run, device, log, start = running.pop(process)
                log.close()
                free.append(device)
                bar.update(1)
                if process.returncode == 0:
                    bar.write(f"{run.name}: trained on {device} in {time.perf_counter() - start:.0f} s")
                    run.action = "done"
                else:
                    failed.append(f"{run.name} (exit {process.returncode}, log {run.folder / LOG}: "
                                  f"...{log_tail(run.folder / LOG)})")
                    bar.write(f"{run.name}: failed on {device} (exit {process.returncode}), see {run.folder / LOG}")
    finally:
        for process, (_, _, log, _) in running.items():  # interrupted: stop the runs this sweep started
            process.terminate()
            process.wait()
            log.close()
        bar.close()
    return failed


def evaluate(methods, seeds, runs: Path, out: str, device: str, trials: int, execution: str,
             episode_length_s: float | None = None) -> str:
    """The paper study's evaluation (:func:`studies.paper.evaluate_table`: its table and figures) of the
    sweep's runs, written to ``<out>/sweep/``; returns the summary line."""
    from studies import paper
    from studies.common import ResultsFolder

    cfg = {"seeds": list(seeds), "trials": trials, "train_steps": 0, "num_envs": 0,
           "perception_every": paper.FULL["perception_every"]}
    if episode_length_s is not None:
        cfg["episode_length_s"] = episode_length_s
    executions = paper.parse_executions(execution)
    if set(executions) - {"ground_truth"} and not paper.perception_available():
        raise ValueError(f"execution {execution!r} needs the perception layer (colf_mb.perception), got none installed; "
                         f"use --execution ground_truth")
    folder = ResultsFolder.create(out, "sweep", {**cfg, "methods": list(methods), "runs": str(runs),
                                                 "executions": executions}, device)
    rows = paper.evaluate_table(folder, methods, runs, cfg, device, executions)
    best = max((r for r in rows if r["scenario"] == "one_goal"), key=lambda r: r["sr_075_mean"])
    return folder.write_summary(
        f"sweep: {len(methods)} method(s) x {len(seeds)} seed(s) in {runs}; best one_goal ({best['execution']}) "
        f"{best['method']} SR<0.75 {best['sr_075_mean']:.2f}+-{best['sr_075_std']:.2f}; {len(rows)} rows in {folder.path}")


def sweep(methods, seeds, devices, runs: str, out: str, total_steps: int, num_envs: int, train_args: list[str],
          trials: int, execution: str, eval_device: str = "", episode_length_s: float | None = None,
          run_evaluation: bool = True, progress: bool = True) -> str:
    """Check every input, train what is missing, evaluate; returns the summary (or raises naming
    the failed runs)."""
    from studies import paper
    from studies.common import checked_subset

    methods = checked_subset("--methods", methods, paper.METHODS)
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0:
        raise ValueError(f"--seeds must be distinct non-negative integers, got {seeds}")
    devices = check_devices(list(devices))
    check_number("--total-steps", total_steps, 1, integer=True)
    check_number("--num-envs", num_envs, 1, integer=True)
    check_number("--trials", trials, 1, integer=True)
    try:
        paper.parse_executions(execution)
    except ValueError as error:
        raise ValueError(f"--execution: {error}") from None
    eval_device = check_device(eval_device or devices[0], name="--eval-device")
    check_train_args(train_args, methods, total_steps, num_envs)
    runs_path = Path(runs)
    planned = plan(methods, seeds, runs_path, total_steps)
    done = [r.name for r in planned if r.action == "done"]
    if done:
        print(f"sweep: skipping {len(done)} finished run(s): {', '.join(done)}", flush=True)
    failed = train_all(planned, devices, total_steps, num_envs, train_args, progress)
    if failed:
        raise RuntimeError(f"sweep: {len(failed)} of {len(planned)} run(s) failed: {'; '.join(failed)}; rerun the same "
                           f"command to retry them (finished runs are skipped)")
    trained = len(planned) - len(done)
    if not run_evaluation:
        return f"sweep: {trained} run(s) trained, {len(done)} skipped, in {runs_path}; evaluation off"
    summary = evaluate(methods, seeds, runs_path, out, eval_device, trials, execution, episode_length_s)
    return f"{summary} ({trained} trained, {len(done)} skipped)"
