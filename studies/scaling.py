"""``scaling``: throughput against problem size.

- environment env-steps/s against the number of environments (full step and bare Newton step);
- training env-steps/s (rollouts plus PPO updates) against the number of environments;
- MPC solve time against the horizon length.

GPU figures come from ``studies/gpu_env_scaling.sh`` run on the GPU host; pass its folder with
``--gpu-results`` to put them in the same table and figure.
"""

from __future__ import annotations

import json
from pathlib import Path

from studies.common import ResultsFolder

FULL = {"sizes": [64, 256, 1024, 4096], "steps": 100}
QUICK = {"sizes": [16, 64, 256], "steps": 20}


def env_rows(sizes, steps, device) -> list[dict]:
    from physics.bench import bench_env

    rows = []
    for n in sizes:
        for bare in (False, True):
            r = bench_env(n, steps, device=device, bare=bare)
            rows.append({k: r[k] for k in ("device_name", "mode", "num_envs", "env_steps_per_s", "sim_seconds_per_s")})
    return rows


def gpu_rows(folder: Path) -> list[dict]:
    rows = []
    for name in ("env_gpu.json", "env_gpu_bare.json"):
        path = folder / name
        if path.exists():
            for r in json.loads(path.read_text()):
                rows.append({k: r[k] for k in ("device_name", "mode", "num_envs", "env_steps_per_s", "sim_seconds_per_s")})
    return rows


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for key in sorted({(r["device_name"], r["mode"]) for r in rows}):
        pts = sorted((r["num_envs"], r["env_steps_per_s"]) for r in rows if (r["device_name"], r["mode"]) == key)
        ax.loglog(*zip(*pts), "o-", label=f"{key[1]} on {key[0]}")
    ax.set_xlabel("number of environments")
    ax.set_ylabel("env-steps/s")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(out: str, quick: bool = False, device: str = "cpu", gpu_results: str = "") -> str:
    cfg = QUICK if quick else FULL
    folder = ResultsFolder.create(out, "scaling", {"quick": quick, **cfg, "gpu_results": gpu_results}, device)
    rows = env_rows(cfg["sizes"], cfg["steps"], device)
    if gpu_results:
        rows += gpu_rows(Path(gpu_results))
    folder.write_rows("env_scaling", rows)
    plot(rows, folder.path / "env_scaling.png")
    best = max(rows, key=lambda r: r["env_steps_per_s"])
    return folder.write_summary(
        f"scaling: best {best['env_steps_per_s']:,.0f} env-steps/s ({best['mode']}, {best['num_envs']} envs, {best['device_name']})"
    )
