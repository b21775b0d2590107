"""Choose each run's checkpoint on a selection trial set, so that the figures reported for it come from
other trial sets.

For each run folder in RUNS (``colf-mb train`` output): evaluate every ``--every``-th checkpoint
(``model_<iteration>.pt``, iteration a multiple of it) with ground-truth positions on the robot model
and under the locomotion the run trained on, ``--trials`` episodes of ``--scenario`` / ``--contact`` from evaluation seed
``--seed``, in ``--workers`` processes; rank them by SR<0.75, then fewer falls, then the later
iteration; write ``selection.json`` (every evaluation and each run's ranking) and ``selection.md``
(the best ``--top`` per run). ``--pack`` adds weights-only copies of those (``<run>/model_<it>.pt``:
no optimiser or RNG state) for evaluation elsewhere. ``--watch`` keeps going while the runs train:
it waits for RUNS to appear, evaluates checkpoints as they appear and stops when no run is being trained
(``training.json``, kept by the training process) and every run has written ``checkpoints/final.pt`` after
its last numbered checkpoint (or nothing new appeared for ``--idle-s`` seconds).
``--report-seeds`` then evaluates each run's pick on other trial sets (``--report-trials`` each) and adds
those figures, per seed and averaged, to both files. Every evaluation runs under the robot model and
locomotion controller the run trained under (its ``config.json``).

Seed 200 is the selection set here because the legged runs report on seeds 100-102
(docs/results.md, "`transfer`: base to legged"). Example, beside four GPU runs on one host::

    python3 studies/select_checkpoints.py /tmp/colf-gpu/runs --every 50 --trials 50 --seed 200 --workers 8 --watch --pack \
        --report-seeds 100,101,102
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import Future, ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from rl.checkpoint import numbered_checkpoints
from rl.run_folder import is_training

REPORTED = ("sr_065", "sr_075", "ogd_mean", "ogd_std", "fallen", "fallen_leader", "fallen_follower", "robots_collided", "terminated")
"""The evaluation's metrics kept per checkpoint (those of :func:`colf_mb.evaluation.evaluate`)."""


def checkpoints(run: Path, every: int) -> list[tuple[int, Path]]:
    """A run's (iteration, ``model_<iteration>.pt``) whose iteration is a positive multiple of ``every``, oldest first."""
    return [(it, p) for it, p in numbered_checkpoints(run / "checkpoints") if it > 0 and it % every == 0]


def ranking(rows: list[dict]) -> list[dict]:
    """Best first: higher SR<0.75, then fewer falls, then the later iteration."""
    return sorted(rows, key=lambda r: (-r["sr_075"], r["fallen"], -r["iteration"]))


def _init_worker() -> None:
    import torch

    torch.set_num_threads(1)


def _evaluate(checkpoint: str, env: dict, scenario: str, contact: str, trials: int, seed: int, device: str,
              episode_length_s: float) -> dict:
    from colf_mb.evaluation import evaluate
    from rl.policy import LearnedPolicy

    out = evaluate(LearnedPolicy(checkpoint, device=device), scenario=scenario, trials=trials, contact=contact, seed=seed,
                   device=device, episode_length_s=episode_length_s, **env)
    return {k: out[k] for k in REPORTED}


def finished(run: Path) -> bool:
    """Whether a run has stopped: no process is training it (:func:`rl.run_folder.is_training`),
    its ``final.pt`` exists and is no older than its newest numbered checkpoint (a resumed run keeps
    the first segment's ``final.pt`` until it ends again; runs from before the marker existed are
    judged by those times alone)."""
    final = run / "checkpoints" / "final.pt"
    if is_training(run) or not final.exists():
        return False
    numbered = numbered_checkpoints(run / "checkpoints")
    return not numbered or final.stat().st_mtime >= numbered[-1][1].stat().st_mtime


def select(runs_dir: str | Path, every: int = 50, scenario: str = "one_goal", contact: str = "free", trials: int = 50,
           seed: int = 200, workers: int = 1, device: str = "cpu", episode_length_s: float = 20.0, top: int = 3,
           watch: bool = False, idle_s: float = 600.0, pack: bool = False, out: str | Path | None = None,
           report_seeds: tuple[int, ...] = (), report_trials: int = 100) -> dict:
    """Evaluate and rank the runs' checkpoints (see the module docstring); returns ``selection.json``'s content.

    ``report_seeds``: evaluate each run's rank-1 pick on these evaluation seeds too (``report_trials``
    episodes each, the same scenario, contact and environment), so that the figures quoted for it come
    from trial sets it was not chosen on; stored under each run's ``report``."""
    from studies.pack_runs import run_env, weights_only

    if every < 1 or trials < 1 or workers < 1 or top < 1:
        raise ValueError(f"every, trials, workers and top must be at least 1, got {every}, {trials}, {workers}, {top}")
    report_seeds = tuple(int(s) for s in report_seeds)
    if seed in report_seeds or len(set(report_seeds)) != len(report_seeds) or (report_seeds and report_trials < 1):
        raise ValueError(f"report seeds must be distinct and not the selection seed {seed}, with at least 1 trial; "
                         f"got seeds {list(report_seeds)}, {report_trials} trials")
    runs_dir = Path(runs_dir)
    if watch:  # started beside trainings that have not made their output folder yet
        since = time.monotonic()
        while not runs_dir.is_dir() and time.monotonic() - since < idle_s:
            time.sleep(2.0)
    if not runs_dir.is_dir():
        waited = f" (waited {idle_s:g} s for it: --idle-s)" if watch else ""
        raise FileNotFoundError(f"runs folder not found: {runs_dir}{waited}")
    out = Path(out) if out is not None else runs_dir
    out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[dict]] = {}
    pending: dict[Future, tuple[str, int, Path]] = {}
    queued: set[tuple[str, int]] = set()
    last_new = time.monotonic()
    with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"), initializer=_init_worker) as pool:
        while True:
            runs = sorted(p for p in runs_dir.iterdir() if (p / "checkpoints").is_dir())
            # before the glob: a run's checkpoints are all on disk once its final.pt is
            all_finished = bool(runs) and all(finished(run) for run in runs)
            for run in runs:
                env = run_env(run)
                for it, path in checkpoints(run, every):
                    if (run.name, it) in queued:
                        continue
                    queued.add((run.name, it))
                    last_new = time.monotonic()
                    pending[pool.submit(_evaluate, str(path), env, scenario, contact, trials, seed, device,
                                        episode_length_s)] = (run.name, it, path)
            for fut in [f for f in pending if f.done()]:
                name, it, path = pending.pop(fut)
                rows.setdefault(name, []).append({"iteration": it, "checkpoint": str(path), **fut.result()})
                r = rows[name][-1]
                print(f"{name} {it}: SR<0.75 {r['sr_075']:.2f}, falls {r['fallen']:.2f}", flush=True)
            if not watch or all_finished or time.monotonic() - last_new > idle_s:
                if not pending:
                    break
            time.sleep(0.5 if not watch else 5.0)
        if not rows:
            raise FileNotFoundError(f"no checkpoint with an iteration that is a multiple of {every} under {runs_dir}/*/checkpoints")
        result = {"protocol": {"scenario": scenario, "contact": contact, "trials": trials, "seed": seed, "every": every,
                               "device": device, "episode_length_s": episode_length_s,
                               "report_seeds": list(report_seeds), "report_trials": report_trials if report_seeds else 0},
                  "runs": {name: {"evaluations": sorted(r, key=lambda x: x["iteration"]), "best": ranking(r)[:top]}
                           for name, r in sorted(rows.items())}}
        (out / "selection.json").write_text(json.dumps(result, indent=2))  # the selection is kept if a report fails
        reports = {(name, s): pool.submit(_evaluate, entry["best"][0]["checkpoint"], run_env(runs_dir / name), scenario, contact,
                                          report_trials, s, device, episode_length_s)
                   for name, entry in result["runs"].items() for s in report_seeds}
        for name, entry in result["runs"].items():
            if report_seeds:
                per_seed = [{"seed": s, **reports[name, s].result()} for s in report_seeds]
                entry["report"] = {"iteration": entry["best"][0]["iteration"], "checkpoint": entry["best"][0]["checkpoint"],
                                   "per_seed": per_seed, **{k: sum(r[k] for r in per_seed) / len(per_seed) for k in REPORTED}}
    (out / "selection.json").write_text(json.dumps(result, indent=2))
    lines = [f"Selection set: {scenario}, {contact} contact, {trials} trials from seed {seed}, every {every}th checkpoint.", "",
             "| run | rank | iteration | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, entry in result["runs"].items():
        for k, r in enumerate(entry["best"], 1):
            lines.append(f"| {name} | {k} | {r['iteration']} | {r['sr_065']:.2f} | {r['sr_075']:.2f} | {r['ogd_mean']:.2f} | "
                         f"{r['fallen']:.2f} | {r['robots_collided']:.2f} |")
    if report_seeds:
        lines += ["", f"Report sets: the rank-1 pick, {report_trials} trials from each of seeds {', '.join(map(str, report_seeds))} "
                  "(means over the seeds; SR<0.75 per seed last).", "",
                  "| run | iteration | SR<0.65 | SR<0.75 | OGD [m] | falls | robot collisions | SR<0.75 per seed |",
                  "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for name, entry in result["runs"].items():
            r = entry["report"]
            per_seed = " / ".join(f"{x['sr_075']:.2f}" for x in r["per_seed"])
            lines.append(f"| {name} | {r['iteration']} | {r['sr_065']:.2f} | {r['sr_075']:.2f} | {r['ogd_mean']:.2f} | {r['fallen']:.2f} | "
                         f"{r['robots_collided']:.2f} | {per_seed} |")
    (out / "selection.md").write_text("\n".join(lines) + "\n")
    if pack:
        for name, entry in result["runs"].items():
            (out / "picked" / name).mkdir(parents=True, exist_ok=True)
            for r in entry["best"]:
                weights_only(Path(r["checkpoint"]), out / "picked" / name / Path(r["checkpoint"]).name)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("runs", help="folder of colf-mb train run folders")
    parser.add_argument("--every", type=int, default=50, help="evaluate checkpoints whose iteration is a multiple of this")
    parser.add_argument("--scenario", default="one_goal")
    parser.add_argument("--contact", default="free")
    parser.add_argument("--trials", type=int, default=50)
    parser.add_argument("--seed", type=int, default=200, help="evaluation seed of the selection set")
    parser.add_argument("--workers", type=int, default=1, help="evaluation processes (one torch thread each)")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--episode-length-s", type=float, default=20.0)
    parser.add_argument("--top", type=int, default=3, help="checkpoints kept per run")
    parser.add_argument("--watch", action="store_true", help="evaluate checkpoints as the runs write them")
    parser.add_argument("--idle-s", type=float, default=600.0, help="with --watch: stop after this long without a new checkpoint")
    parser.add_argument("--pack", action="store_true", help="write weights-only copies of the picks under OUT/picked/")
    parser.add_argument("--out", default=None, help="output folder (default: RUNS)")
    parser.add_argument("--report-seeds", default="", help="comma-separated evaluation seeds on which each run's pick is then reported, e.g. 100,101,102")
    parser.add_argument("--report-trials", type=int, default=100, help="trials per report seed")
    args = parser.parse_args()
    try:
        report_seeds = tuple(int(x) for x in args.report_seeds.split(",") if x.strip())
    except ValueError:
        parser.error(f"--report-seeds must be comma-separated integers, got {args.report_seeds!r}")
    select(args.runs, every=args.every, scenario=args.scenario, contact=args.contact, trials=args.trials, seed=args.seed,
           workers=args.workers, device=args.device, episode_length_s=args.episode_length_s, top=args.top,
           watch=args.watch, idle_s=args.idle_s, pack=args.pack, out=args.out,
           report_seeds=report_seeds, report_trials=args.report_trials)
    print((Path(args.out or args.runs) / "selection.md").read_text())


if __name__ == "__main__":
    main()
