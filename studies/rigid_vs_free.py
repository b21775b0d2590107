"""``rigid_vs_free``: where the rigid-contact assumption holds and where it breaks.

Controllers (from :mod:`colf_mb.registry`) are evaluated in ``attached`` and ``free`` contact,
over box-ground friction, box mass and goal direction (``one_goal`` straight ahead, ``side_goal``
requiring a turn). Per cell: SR (delta < 0.65 m) with a bootstrap 95 % interval over trials, OGD
with its interval, contact-loss events per trial, terminations. The figure shows SR per controller
against the condition, one panel per contact mode.

Parallel runs: the grid is split into work units, each evaluated in one environment.
``batch="cell"`` (``--batch cell``, the default) gives each cell its own ``trials`` envs: on the
CPU, where the per-env controller work dominates, the pool parallelises the cells.
``batch="group"`` runs all frictions and masses of a (controller, contact, scenario) in one
environment of ``conditions x trials`` envs (per-env box parameters): on a GPU a step of 900 envs
costs about as much as one of 20. Either way every condition starts from the same ``trials``
seeded initial states (paired cells), so the rows do not depend on ``batch``. ``jobs`` > 1
(``--jobs N``) evaluates the units in a pool of N processes (spawned, 1 torch thread each; one
controller per name per process); the rows come back in the grid's order and go to the same CSV,
Markdown and figure writers as a serial run, so the outputs do not depend on N either.
``controllers`` (``--controllers a,b``) runs a subset. Each finished unit's rows are appended to
``rows_done.jsonl`` at once (and its progress printed), so a run cut short keeps what it finished.
:func:`merge` (``--merge A,B``) writes one table and figure from the rows of several runs (say,
controllers run with different trials), each source's provenance kept beside them.

Expected run time of the full grid on the 2-core CPU with ``--batch group --jobs 2`` (measured
2026-12-13): CoLF, MAPPO (AAC) and the gradient planner at 100 trials about 24 min; the three
MPCs (which solve per environment) 32 min at 20 trials, so about 2.7 h at the default 100.
"""

from __future__ import annotations

import itertools
import os
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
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
BATCHES = ("cell", "group")
"""Work units: one environment per cell, or per (controller, contact, scenario) (module docstring)."""


def initial_states(scenario: str, trials: int, device: str, seed: int = 0) -> tuple:
    """Object pose [trials, 3], robot poses [trials, 2, 3], goals [trials, G, 2] and goal index
    [trials, 2] of a reset of ``trials`` environments seeded ``seed``. Every condition of a batch
    starts from these, so that the cells stay paired comparisons and a batch starts where a single
    cell with the same seed does (read from a small environment, so they follow the env's sampler,
    which draws them independently of contact mode and box parameters)."""
    from physics import EnvConfig, TransportEnv

    env = TransportEnv(EnvConfig(num_envs=trials, device=device, scenario=scenario, seed=seed))
    env.reset()
    return env.object_pose, env.robot_pose, env.goal_pos, env.goal_index


def robot_box_friction(friction: float) -> float:
    """Robot-box friction [-] of a cell with box-ground friction ``friction``: the default 0.5, raised to
    ``friction / 2`` where that is larger (``set_box_params`` requires at least half the box-ground
    friction, since Newton averages a contact pair's friction)."""
    return max(0.5, friction / 2)


def batched_env(contact: str, scenario: str, conditions: list[tuple], trials: int, episode_length_s: float, device: str, seed: int = 0,
                robot: str = "base"):
    """One environment of ``len(conditions) * trials`` envs: condition i = (friction, mass) in envs
    ``[i * trials, (i + 1) * trials)``, each block at the same :func:`initial_states`.

    ``robot="legged"``: one condition, built into the scene (``EnvConfig.box_mass`` / ``box_friction``
    / ``robot_box_friction``; SolverMuJoCo takes no per-environment box parameters after the build,
    see ``LeggedTransportEnv.set_box_params``), so ``batch="group"`` is refused there.

    Built at EnvConfig's default mass and friction, then every env gets its condition's through
    ``set_box_params`` (which also sets the landmarks' friction to the box-ground friction, as a
    build does), whether it holds one condition or many, so a cell's numbers do not depend on the
    batch it ran in: a build stores the mass as density x volume (10.999999 kg for 11 kg), which
    alone moves single trials' outcomes."""
    import torch

    from physics import EnvConfig, TransportEnv

    n = len(conditions) * trials
    if robot == "legged":
        if len(conditions) != 1:
            raise ValueError(f"robot='legged' runs one (friction, mass) condition per environment (--batch cell), got {len(conditions)}")
        (friction, mass), = conditions
        env = TransportEnv(EnvConfig(num_envs=n, device=device, scenario=scenario, contact=contact, episode_length_s=episode_length_s, seed=seed,
                                     robot="legged", box_mass=mass, box_friction=friction, robot_box_friction=robot_box_friction(friction)))
        obj, robots, goals, index = initial_states(scenario, trials, device, seed)
        env.reset_to(obj, robots, goals, goal_index=index)
        return env
    env = TransportEnv(EnvConfig(num_envs=n, device=device, scenario=scenario, contact=contact, episode_length_s=episode_length_s, seed=seed))

    def per_env(values):
        return torch.tensor(values, dtype=torch.float32, device=device).repeat_interleave(trials)

    env.set_box_params(mass=per_env([m for _, m in conditions]), friction=per_env([f for f, _ in conditions]),
                       robot_box_friction=per_env([robot_box_friction(f) for f, _ in conditions]))
    tiled = [s.repeat(len(conditions), *[1] * (s.dim() - 1)) for s in initial_states(scenario, trials, device, seed)]
    env.reset_to(*tiled[:3], goal_index=tiled[3])  # also zeroes episode steps, latches and contact flags
    return env


def _row(name: str, contact: str, friction: float, mass: float, scenario: str, trials: int, result) -> dict:
    from colf_mb.evaluation import metrics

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


def evaluate_cells(controller, name: str, contact: str, scenario: str, conditions: list[tuple], trials: int, episode_length_s: float,
                   device: str, seed: int = 0, robot: str = "base") -> list[dict]:
    """Rows of the cells (name, contact, friction, mass, scenario), one per (friction, mass) of
    ``conditions``, from one rollout of :func:`batched_env` (one condition: a single cell)."""
    from colf_mb.evaluation import rollout

    result = rollout(batched_env(contact, scenario, conditions, trials, episode_length_s, device, seed, robot), controller)
    return [_row(name, contact, f, m, scenario, trials, result.select(slice(i * trials, (i + 1) * trials))) for i, (f, m) in enumerate(conditions)]


def plot(rows: list[dict], path) -> None:
    """Heatmap per contact mode: controllers (rows) x conditions (columns: goal, friction, mass),
    each cell coloured and labelled with SR (delta < 0.65 m) and its bootstrap 95 % interval;
    a cell the table lacks is grey."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from colf_mb.plots import save_figure

    contacts = sorted({r["contact"] for r in rows})
    conditions = sorted({(r["scenario"], r["friction"], r["mass"]) for r in rows})
    names = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    names += sorted({r["controller"] for r in rows} - set(names))
    by_cell = {(r["controller"], r["contact"], r["scenario"], r["friction"], r["mass"]): r for r in rows}
    width = max(5.0, 1.05 * len(conditions) + 2.0)
    fig, axes = plt.subplots(len(contacts), 1, figsize=(width, 0.55 * len(names) * len(contacts) + 1.6 * len(contacts)),
                             squeeze=False)
    cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.85")
    for ax, contact in zip(axes[:, 0], contacts):
        sr = np.full((len(names), len(conditions)), np.nan)
        for i, name in enumerate(names):
            for j, condition in enumerate(conditions):
                row = by_cell.get((name, contact, *condition))
                if row is None:
                    continue
                sr[i, j] = row["sr_065"]
                ax.text(j, i, f"{row['sr_065']:.2f}\n[{row['sr_065_lo']:.2f}, {row['sr_065_hi']:.2f}]",
                        ha="center", va="center", fontsize=7)
        image = ax.imshow(np.ma.masked_invalid(sr), cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
        ax.set_xticks(range(len(conditions)), [f"{s}\nmu {f:g}, {m:g} kg" for s, f, m in conditions], fontsize=8)
        ax.set_yticks(range(len(names)), names, fontsize=9)
        ax.set_title(f"contact: {contact}  (SR, delta < 0.65 m, and 95 % interval)", fontsize=10)
        fig.colorbar(image, ax=ax, fraction=0.03, pad=0.01, label="SR")
    save_figure(fig, path)


def cells(cfg: dict, names: list[str]) -> list[tuple]:
    """The grid's cells (controller, contact, friction, mass, scenario), in the table's order."""
    return [(name, *cell) for name in names for cell in itertools.product(cfg["contacts"], cfg["frictions"], cfg["masses"], cfg["scenarios"])]


_WORKER_CONTROLLERS: dict = {}


def _init_worker() -> None:
    """Pool process: 1 torch/OpenMP thread (the pool gives the parallelism)."""
    os.environ["OMP_NUM_THREADS"] = "1"
    import torch

    torch.set_num_threads(1)


def work_units(grid: list[tuple], batch: str) -> list[tuple]:
    """(controller, contact, scenario, conditions [(friction, mass)]) covering ``grid``: one per cell
    (``batch="cell"``) or one per (controller, contact, scenario) (``"group"``)."""
    if batch not in BATCHES:
        raise ValueError(f"unknown batch {batch!r}; valid choices: {', '.join(BATCHES)}")
    units: dict = {}
    for name, contact, friction, mass, scenario in grid:
        key = (name, contact, scenario) if batch == "group" else (name, contact, friction, mass, scenario)
        units.setdefault(key, (name, contact, scenario, []))[3].append((friction, mass))
    return list(units.values())


def _evaluate_with(built: dict, unit: tuple, trials: int, episode_length_s: float, device: str, robot: str = "base") -> list[dict]:
    """Rows of work ``unit`` with its controller, built once per name into ``built``."""
    from colf_mb.registry import make_controller

    name = unit[0]
    if name not in built:
        built[name] = make_controller(name, device)
    return evaluate_cells(built[name], *unit, trials, episode_length_s, device, robot=robot)


def _evaluate_in_worker(unit: tuple, trials: int, episode_length_s: float, device: str, robot: str = "base") -> list[dict]:
    return _evaluate_with(_WORKER_CONTROLLERS, unit, trials, episode_length_s, device, robot)


class _UnitLog:
    """Appends each finished work unit's rows to ``path`` (JSON lines) and prints its progress to
    stderr, so that a run cut short (a device's time limit) keeps what it finished."""

    def __init__(self, path, total: int):
        self.path, self.total, self.count, self.start = path, total, 0, time.perf_counter()
        self.path.write_text("")

    def done(self, rows: list[dict]) -> list[dict]:
        self.count += 1
        with open(self.path, "a") as f:
            f.writelines(json.dumps(r) + "\n" for r in rows)
        first = rows[0]
        print(f"rigid_vs_free: unit {self.count}/{self.total} ({first['controller']}, {first['contact']}, "
              f"{first['scenario']}, {len(rows)} cells) done at {time.perf_counter() - self.start:.0f} s", file=sys.stderr, flush=True)
        return rows


def _summary(rows: list[dict]) -> str:
    by = {(r["controller"], r["contact"]): [] for r in rows}
    for r in rows:
        by[(r["controller"], r["contact"])].append(r["sr_065"])
    return "rigid_vs_free: " + "; ".join(f"{c}/{k}: SR {np.mean(v):.2f}" for (c, k), v in by.items())


def _table_order(rows: list[dict]) -> list[dict]:
    """Rows sorted as the grid lists them: controllers in ``CONTROLLERS`` order (others after),
    then contact, friction, mass and goal as :func:`cells` enumerates them."""
    names = [c for c in CONTROLLERS if any(r["controller"] == c for r in rows)]
    names += sorted({r["controller"] for r in rows} - set(names))
    axes = {"contact": "contacts", "friction": "frictions", "mass": "masses", "scenario": "scenarios"}

    def rank(axis: str, value):
        known = FULL[axes[axis]]
        return (known.index(value) if value in known else len(known), value)

    grid = cells({plural: sorted({r[axis] for r in rows}, key=lambda v, a=axis: rank(a, v)) for axis, plural in axes.items()}, names)
    order = {cell: i for i, cell in enumerate(grid)}
    return sorted(rows, key=lambda r: order[(r["controller"], r["contact"], r["friction"], r["mass"], r["scenario"])])


def merge(sources: list[str], out: str) -> str:
    """One ``rigid_vs_free`` results folder in ``out`` from the ``rows_done.jsonl`` of the study
    folders ``sources``: the table, the figure and a provenance that lists each source's. A cell
    present in two sources is an error (which one to keep is the caller's decision)."""
    from pathlib import Path

    rows, provenances, seen = [], [], {}
    for source in sources:
        path = Path(source)
        done = path / "rows_done.jsonl"
        if not done.is_file():
            raise FileNotFoundError(f"{done} not found: merge reads the rows_done.jsonl of rigid_vs_free folders")
        for line in done.read_text().splitlines():
            row = json.loads(line)
            cell = (row["controller"], row["contact"], row["friction"], row["mass"], row["scenario"])
            if cell in seen:
                raise ValueError(f"cell {cell} is in both {seen[cell]} and {source}")
            seen[cell] = source
            rows.append(row)
        provenance = path / "provenance.json"
        provenances.append({"source": str(source), **(json.loads(provenance.read_text()) if provenance.is_file() else {})})
    if not rows:
        raise ValueError(f"no rows in {sources}")
    rows = _table_order(rows)
    folder = ResultsFolder.create(out, "rigid_vs_free", {"merged_from": provenances}, "cpu")
    (folder.path / "rows_done.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    folder.write_rows("rigid_vs_free", rows)
    plot(rows, folder.path / "rigid_vs_free.png")
    return folder.write_summary(_summary(rows))


def run(out: str, quick: bool = False, device: str = "cpu", controllers=None, trials: int | None = None, jobs: int = 1,
        batch: str = "cell", robot: str = "base") -> str:
    """``controllers``: names in :mod:`colf_mb.registry` (default ``CONTROLLERS``, without the gradient
    planner on legs); ``trials`` overrides the protocol's trials per cell (recorded in the provenance);
    ``jobs``: processes evaluating work units in parallel (1: in this process); ``batch``: ``BATCHES``
    (module docstring); ``robot``: ``base`` or ``legged`` (one environment per cell, ``batch="cell"``)."""
    from colf_mb.registry import CONTROLLERS as REGISTERED
    from physics.config import check_choice
    from physics.robots import ROBOT_MODELS

    check_choice("robot model", robot, tuple(ROBOT_MODELS))
    if robot == "legged" and batch != "cell":
        raise ValueError(f"robot='legged' needs batch='cell' (its box parameters are built into the scene), got batch={batch!r}")
    if robot == "legged" and "gradient_planner" in (controllers or ()):
        raise ValueError("gradient_planner plans through physics.diff, whose differentiable rollout exists for robot='base' only; "
                         "leave it out with robot='legged'")

    cfg = dict(QUICK if quick else FULL)
    if trials is not None:
        if trials < 1:
            raise ValueError(f"trials must be at least 1, got {trials}")
        cfg["trials"] = trials
    if not (isinstance(jobs, int) and jobs >= 1):
        raise ValueError(f"jobs must be an integer >= 1, got {jobs!r}")
    names = list(controllers) if controllers else [c for c in CONTROLLERS if robot == "base" or c != "gradient_planner"]
    missing = [c for c in names if c not in REGISTERED]
    if missing and controllers:  # the caller's names: a bad input
        raise ValueError(f"controllers must be registered controllers ({', '.join(sorted(REGISTERED))}), got "
                         f"{', '.join(missing)}; pick from the registered ones")
    if missing:
        raise RuntimeError(f"rigid_vs_free needs controllers that are not registered: {', '.join(missing)}")
    grid = cells(cfg, names)
    units = work_units(grid, batch)
    folder = ResultsFolder.create(out, "rigid_vs_free", {"quick": quick, "controllers": names, "jobs": jobs, "batch": batch, "robot": robot, **cfg},
                                  device)
    args = (cfg["trials"], cfg["episode_length_s"], device, robot)
    log = _UnitLog(folder.path / "rows_done.jsonl", len(units))
    if jobs == 1:
        built: dict = {}
        per_unit = [log.done(_evaluate_with(built, unit, *args)) for unit in units]
    else:
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(jobs, len(units)), mp_context=context, initializer=_init_worker) as pool:
            futures = [pool.submit(_evaluate_in_worker, unit, *args) for unit in units]
            per_unit = [log.done(f.result()) for f in as_completed(futures)]
    order = {cell: i for i, cell in enumerate(grid)}
    rows = sorted((r for unit_rows in per_unit for r in unit_rows),
                  key=lambda r: order[(r["controller"], r["contact"], r["friction"], r["mass"], r["scenario"])])
    folder.write_rows("rigid_vs_free", rows)
    plot(rows, folder.path / "rigid_vs_free.png")
    return folder.write_summary(_summary(rows))
