"""``real_scenarios``: the simulated counterparts of the CoLF paper's five real-world scenarios.

MAPPO (AAC) versus CoLF with onboard perception (built-in grounder), success = final
object-landmark distance at most 0.20 m above the minimum achievable, over the paper's five fixed
initial configurations per scenario and over ``random_trials`` random ones. Both come from one
seeded reset (seed 0) of ``fixed + random_trials`` environments, evaluated side by side: the fixed
configurations are its first ``fixed`` starts, the random ones the rest. ``methods`` (``--methods``)
runs a subset of ``METHODS``. Full protocol: 2 methods x 5 scenarios x 105 perceiving episodes of
20 s: measured 2026-12-13, about 33 min on the 2-core CPU with one process per method (1 torch
thread each); on an H200, two processes side by side covered 2 of the 5 scenarios in 255 s.
"""

from __future__ import annotations

from studies.common import ResultsFolder, checked_subset

METHODS = ("mappo_aac", "colf")
FULL = {"fixed": 5, "random_trials": 100, "every": 5, "episode_length_s": 20.0}
QUICK = {"fixed": 2, "random_trials": 0, "every": 10, "episode_length_s": 4.0}


def run(out: str, quick: bool = False, device: str = "cpu", methods: tuple[str, ...] = METHODS,
        scenarios: tuple[str, ...] | None = None, robot: str = "base") -> str:
    """``scenarios``: names of a subset of :data:`colf_mb.scenarios.REAL_WORLD` (default: all five);
    ``robot``: the robot model the policies run on (``base`` or ``legged``)."""
    from colf_mb.evaluation import evaluate
    from colf_mb.perception.pipeline import PerceptionConfig
    from colf_mb.registry import make_controller
    from colf_mb.scenarios import REAL_WORLD, success_rate

    methods = checked_subset("methods", methods, METHODS)
    chosen = checked_subset("scenarios", REAL_WORLD if scenarios is None else scenarios, REAL_WORLD)
    cfg = dict(QUICK if quick else FULL)
    folder = ResultsFolder.create(out, "real_scenarios", {"quick": quick, "methods": methods, "scenarios": chosen, "robot": robot, **cfg}, device)
    perception = PerceptionConfig(grounder="builtin", every=cfg["every"])
    fixed = cfg["fixed"]
    rows = []
    for scenario in chosen:
        sc = REAL_WORLD[scenario]
        for method in methods:
            controller = make_controller(method, device)
            result = evaluate(controller, scenario=scenario, trials=fixed + cfg["random_trials"], seed=0, device=device,
                              perception=perception, episode_length_s=cfg["episode_length_s"], record=True, robot=robot)
            distance = result["rollout"].final_distance.cpu()
            row = {"scenario": sc.title, "method": method, "fixed_trials": fixed,
                   "fixed_successes": int(round(success_rate(scenario, distance[:fixed]) * fixed))}
            if cfg["random_trials"]:
                row.update(random_sr=success_rate(scenario, distance[fixed:]), random_trials=cfg["random_trials"])
            rows.append(row)
            folder.write_rows("real_scenarios", rows)  # after each evaluation: a run cut short keeps its rows
    plot(rows, folder.path / "real_scenarios.png")
    parts = [f"{m}: {sum(r['fixed_successes'] for r in rows if r['method'] == m)}/{sum(r['fixed_trials'] for r in rows if r['method'] == m)} fixed"
             for m in methods]
    return folder.write_summary("real_scenarios: " + "; ".join(parts))


def plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    x = np.arange(len(scenarios))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    width = 0.7 / len(methods)
    for k, method in enumerate(methods):
        vals = [next(r["fixed_successes"] / r["fixed_trials"] for r in rows if r["scenario"] == s and r["method"] == method) for s in scenarios]
        ax.bar(x + (k - 0.5 * (len(methods) - 1)) * width, vals, width, label=method)
    ax.set_xticks(x, scenarios, fontsize=7, rotation=15)
    ax.set_ylabel("success (fixed starts)")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
