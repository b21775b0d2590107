"""``scaling``: throughput against problem size.

- environment env-steps/s against the number of environments (full step and bare Newton step);
- training env-steps/s (rollouts plus PPO updates) against the number of environments;
- MPC solve time against the horizon length.

GPU figures come from the GPU host (``studies/gpu_env_scaling.sh`` writes ``env_gpu.json`` and
``env_gpu_bare.json``; ``colf-mb bench train --json`` there gives ``train_gpu.json``); pass that
folder with ``--gpu-results`` to put them in the same tables and figures. Outputs:
``env_scaling``, ``train_scaling`` and ``mpc_horizon`` (CSV, Markdown, PNG each). The full protocol
takes about 10 min on the 2-core CPU.
"""

from __future__ import annotations

import json
from pathlib import Path

from studies.common import ResultsFolder

FULL = {"sizes": [64, 256, 1024, 4096], "steps": 100, "train_sizes": [64, 256, 1024], "train_iterations": 3,
        "mpc_controllers": ["linear_mpc", "lf_mpc", "centralised_mpc"], "horizons": [10, 20, 40], "mpc_episode_s": 20.0}
QUICK = {"sizes": [16, 64, 256], "steps": 20, "train_sizes": [16, 64], "train_iterations": 1,
         "mpc_controllers": ["linear_mpc", "lf_mpc"], "horizons": [10, 20], "mpc_episode_s": 8.0}
ROW_KEYS = ("device_name", "mode", "num_envs", "env_steps_per_s")
ENV_KEYS = ROW_KEYS + ("sim_seconds_per_s",)


def env_rows(sizes, steps, device) -> list[dict]:
    from physics.bench import bench_env

    rows = []
    for n in sizes:
        for bare in (False, True):
            r = bench_env(n, steps, device=device, bare=bare)
            rows.append({k: r[k] for k in ENV_KEYS})
    return rows


def train_rows(sizes, iterations, device) -> list[dict]:
    """Training env-steps/s (rollouts plus PPO updates, method ``colf``) per number of environments."""
    from rl.bench import bench_training

    return [{k: r[k] for k in ROW_KEYS} for r in (bench_training("colf", n, iterations, device) for n in sizes)]


def mpc_rows(controllers, horizons, episode_s) -> list[dict]:
    """Closed-loop solve time of each model-based controller per horizon (one seeded one-goal
    episode, attached contact, 1 torch thread): median and p95 [ms], solves and failures. The
    episode's first seconds are the approach (no solves), so ``episode_s`` must exceed about 5 s."""
    from controllers.bench import bench_mpc

    rows = []
    for kind in controllers:
        for horizon in horizons:
            r = bench_mpc(kind, horizon, episode_s=episode_s)
            rows.append({"controller": kind, "solver": r["solver"], "horizon": horizon, "horizon_s": horizon * r["dt"],
                         "median_ms": r["median_ms"], "p95_ms": r["p95_ms"], "solves": r["solves"], "failures": r["failures"],
                         "machine": r["machine"]})
    return rows


def gpu_rows(folder: Path, names=("env_gpu.json", "env_gpu_bare.json"), keys=ENV_KEYS) -> list[dict]:
    rows = []
    for name in names:
        path = folder / name
        if path.exists():
            data = json.loads(path.read_text())
            rows += [{k: r[k] for k in keys} for r in (data if isinstance(data, list) else [data])]
    return rows


def _log_axes_figure(draw, xlabel: str, ylabel: str, path: Path, figsize=(5.5, 4)) -> None:
    """One log-scale figure: ``draw(ax)`` plots the series, then labels, grid, legend and
    :func:`colf_mb.plots.save_figure`."""
    from colf_mb.plots import plt, save_figure

    fig, ax = plt.subplots(figsize=figsize)
    draw(ax)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    save_figure(fig, path)


def plot_horizon(rows: list[dict], path: Path) -> None:
    def draw(ax):
        for kind in dict.fromkeys(r["controller"] for r in rows):
            pts = [(r["horizon"], r["median_ms"], r["p95_ms"]) for r in rows if r["controller"] == kind]
            h, med, p95 = zip(*pts)
            ax.semilogy(h, med, "o-", label=f"{kind} ({next(r['solver'] for r in rows if r['controller'] == kind)}), median")
            ax.semilogy(h, p95, "x:", color=ax.lines[-1].get_color(), label=f"{kind}, p95")

    _log_axes_figure(draw, "horizon [intervals of 0.1 s]", "solve time [ms]", path)


def plot(rows: list[dict], path: Path) -> None:
    def draw(ax):
        for key in sorted({(r["device_name"], r["mode"]) for r in rows}):
            pts = sorted((r["num_envs"], r["env_steps_per_s"]) for r in rows if (r["device_name"], r["mode"]) == key)
            ax.loglog(*zip(*pts), "o-", label=f"{key[1]} on {key[0]}")

    _log_axes_figure(draw, "number of environments", "env-steps/s", path, figsize=(6, 4))


def run(out: str, quick: bool = False, device: str = "cpu", gpu_results: str = "") -> str:
    cfg = QUICK if quick else FULL
    folder = ResultsFolder.create(out, "scaling", {"quick": quick, **cfg, "gpu_results": gpu_results}, device)
    rows = env_rows(cfg["sizes"], cfg["steps"], device)
    if gpu_results:
        rows += gpu_rows(Path(gpu_results))
    folder.write_rows("env_scaling", rows)
    plot(rows, folder.path / "env_scaling.png")
    training = train_rows(cfg["train_sizes"], cfg["train_iterations"], device)
    if gpu_results:
        training += gpu_rows(Path(gpu_results), ("train_gpu.json",), ROW_KEYS)
    folder.write_rows("train_scaling", training)
    plot(training, folder.path / "train_scaling.png")
    horizon = mpc_rows(cfg["mpc_controllers"], cfg["horizons"], cfg["mpc_episode_s"])
    folder.write_rows("mpc_horizon", horizon)
    plot_horizon(horizon, folder.path / "mpc_horizon.png")
    best = max(rows, key=lambda r: r["env_steps_per_s"])
    best_train = max(training, key=lambda r: r["env_steps_per_s"])
    longest = max(horizon, key=lambda r: (r["horizon"], r["median_ms"]))
    return folder.write_summary(
        f"scaling: best {best['env_steps_per_s']:,.0f} env-steps/s ({best['mode']}, {best['num_envs']} envs, {best['device_name']}); "
        f"training {best_train['env_steps_per_s']:,.0f} ({best_train['num_envs']} envs, {best_train['device_name']}); "
        f"MPC at horizon {longest['horizon']}: {longest['controller']} median {longest['median_ms']:.2f} ms"
    )
