"""``rigid_vs_free``: where the rigid-contact assumption holds and where it breaks.

Controllers (from :mod:`colf_mb.registry`) are evaluated in ``attached`` and ``free`` contact,
over box-ground friction, box mass and goal direction (``one_goal`` straight ahead, ``side_goal``
requiring a turn). Per cell: SR (delta < 0.65 m) with a bootstrap 95 % interval over trials, OGD
with its interval, contact-loss events per trial, terminations. The figure shows SR per controller
against the condition, one panel per contact mode.

Parallel runs: ``jobs`` > 1 (``colf-mb study rigid_vs_free --jobs N``) evaluates the cells in a
pool of N processes (spawned, 1 torch thread each; one controller per name per process); the rows
come back in the grid's order and go to the same CSV, Markdown and figure writers as a serial
run, so the outputs do not depend on N. ``controllers`` (``--controllers a,b``) runs a subset.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ProcessPoolExecutor
import multiprocessing

import numpy as np

from studies.common import ResultsFolder, bootstrap_ci

CONTROLLERS = ("colf", "mappo_aac", "lf_mpc", "ff_leader_follower", "centralised_mpc", "gradient_planner")
FULL = {
    "contacts": ["attached", "free"],
    "frictions": [0.3, 0.5, 0.8],
    "masses": [5.0, 11.0, 20.0],
    "scenarios": ["one_goal", "side_goal"],
    "trials": 100,
    "episode_length_s": 20.0,
}
QUICK = {
    "contacts": ["attached", "free"],
    "frictions": [0.5],
    "masses": [11.0],
    "scenarios": ["one_goal"],
    "trials": 4,
    "episode_length_s": 8.0,
}


def evaluate_cell(controller, name: str, contact: str, friction: float, mass: float, scenario: str, trials: int, episode_length_s: float, device: str, seed: int = 0) -> dict:
    from colf_mb.evaluation import metrics, rollout
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(
        EnvConfig(num_envs=trials, device=device, scenario=scenario, contact=contact, box_mass=mass, box_friction=friction,
                  robot_box_friction=max(0.5, friction / 2), episode_length_s=episode_length_s, seed=seed)
    )
    env.reset()
    result = rollout(env, controller)
    m = metrics(result)
    d = result.final_distance.cpu().numpy()
    sr_lo, sr_hi = bootstrap_ci(d < 0.65)
    ogd_lo, ogd_hi = bootstrap_ci(d)
    return {
        "controller": name, "contact": contact, "friction": friction, "mass": mass, "scenario": scenario,
        "trials": trials, "sr_065": m["sr_065"], "sr_065_lo": sr_lo, "sr_065_hi": sr_hi,
        "ogd_mean": m["ogd_mean"], "ogd_lo": ogd_lo, "ogd_hi": ogd_hi,
        "contact_losses_mean": m["contact_losses_mean"], "terminated": m["terminated"],
    }


def plot(rows: list[dict], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    contacts = sorted({r["contact"] for r in rows})
    conditions = sorted({(r["scenario"], r["friction"], r["mass"]) for r in rows})
    labels = [f"{s}\nmu={f} m={m:g}" for s, f, m in conditions]
    fig, axes = plt.subplots(1, len(contacts), figsize=(max(6, 0.9 * len(conditions)) * len(contacts) / 1.5, 4), squeeze=False)
    for ax, contact in zip(axes[0], contacts):
        for name in sorted({r["controller"] for r in rows}):
            pts = [next((r for r in rows if r["controller"] == name and r["contact"] == contact and (r["scenario"], r["friction"], r["mass"]) == c), None) for c in conditions]
            x = np.arange(len(conditions))
            sr = np.array([p["sr_065"] if p else np.nan for p in pts])
            lo = np.array([p["sr_065_lo"] if p else np.nan for p in pts])
            hi = np.array([p["sr_065_hi"] if p else np.nan for p in pts])
            ax.errorbar(x, sr, yerr=[sr - lo, hi - sr], marker="o", capsize=3, label=name)
        ax.set_xticks(range(len(conditions)), labels, fontsize=6)
        ax.set_ylim(-0.05, 1.05)
        ax.set_ylabel("SR (delta < 0.65 m)")
        ax.set_title(f"contact: {contact}")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def cells(cfg: dict, names: list[str]) -> list[tuple]:
    """The grid's cells (controller, contact, friction, mass, scenario), in the table's order."""
    return [(name, *cell) for name in names for cell in itertools.product(cfg["contacts"], cfg["frictions"], cfg["masses"], cfg["scenarios"])]


_WORKER_CONTROLLERS: dict = {}


def _init_worker() -> None:
    """Pool process: 1 torch/OpenMP thread (the pool gives the parallelism)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)


def _evaluate_with(built: dict, cell: tuple, trials: int, episode_length_s: float, device: str) -> dict:
    """Evaluate ``cell`` with its controller, built once per name into ``built``."""
    from colf_mb.registry import make_controller

    name = cell[0]
    if name not in built:
        built[name] = make_controller(name, device)
    return evaluate_cell(built[name], *cell, trials, episode_length_s, device)


def _evaluate_in_worker(cell: tuple, trials: int, episode_length_s: float, device: str) -> dict:
    return _evaluate_with(_WORKER_CONTROLLERS, cell, trials, episode_length_s, device)


def run(out: str, quick: bool = False, device: str = "cpu", controllers=None, trials: int | None = None, jobs: int = 1) -> str:
    """``controllers``: names in :mod:`colf_mb.registry` (default ``CONTROLLERS``); ``trials``
    overrides the protocol's trials per cell (recorded in the provenance); ``jobs``: processes
    evaluating cells in parallel (1: in this process)."""
    from colf_mb.registry import CONTROLLERS as REGISTERED

    cfg = dict(QUICK if quick else FULL)
    if trials is not None:
        if trials < 1:
            raise ValueError(f"trials must be at least 1, got {trials}")
        cfg["trials"] = trials
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    names = [c for c in (controllers or CONTROLLERS)]
    missing = [c for c in names if c not in REGISTERED]
    if missing:
        raise RuntimeError(f"rigid_vs_free needs controllers that are not registered: {', '.join(missing)}")
    folder = ResultsFolder.create(out, "rigid_vs_free", {"quick": quick, "controllers": names, "jobs": jobs, **cfg}, device)
    grid = cells(cfg, names)
    if jobs == 1:
        built: dict = {}
        rows = [_evaluate_with(built, cell, cfg["trials"], cfg["episode_length_s"], device) for cell in grid]
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(jobs, len(grid)), mp_context=context, initializer=_init_worker) as pool:
            futures = [pool.submit(_evaluate_in_worker, cell, cfg["trials"], cfg["episode_length_s"], device) for cell in grid]
            rows = [f.result() for f in futures]
    folder.write_rows("rigid_vs_free", rows)
    plot(rows, folder.path / "rigid_vs_free.png")
    by = {(r["controller"], r["contact"]): [] for r in rows}
    for r in rows:
        by[(r["controller"], r["contact"])].append(r["sr_065"])
    parts = [f"{c}/{k}: SR {np.mean(v):.2f}" for (c, k), v in by.items()]
    return folder.write_summary("rigid_vs_free: " + "; ".join(parts))
