"""``real_scenarios``: the simulated counterparts of the CoLF paper's five real-world scenarios.

MAPPO (AAC) versus CoLF with onboard perception (built-in grounder), success = final
object-landmark distance at most 0.20 m above the minimum achievable, over the paper's five fixed
initial configurations per scenario (the first five starts of seed 0) and over ``random_trials``
random ones.
"""

from __future__ import annotations

from studies.common import ResultsFolder

METHODS = ("mappo_aac", "colf")
FULL = {"fixed": 5, "random_trials": 100, "every": 5, "episode_length_s": 20.0}
QUICK = {"fixed": 2, "random_trials": 0, "every": 10, "episode_length_s": 4.0}


def run(out: str, quick: bool = False, device: str = "cpu") -> str:
    from colf_mb.evaluation import evaluate
    from colf_mb.perception.pipeline import PerceptionConfig
    from colf_mb.registry import make_controller
    from colf_mb.scenarios import REAL_WORLD

    cfg = dict(QUICK if quick else FULL)
    folder = ResultsFolder.create(out, "real_scenarios", {"quick": quick, "methods": METHODS, **cfg}, device)
    perception = PerceptionConfig(grounder="builtin", every=cfg["every"])
    rows = []
    for scenario, sc in REAL_WORLD.items():
        for method in METHODS:
            controller = make_controller(method, device)
            # the fixed configurations: the first ``fixed`` starts of seed 0, run side by side
            fixed = evaluate(controller, scenario=scenario, trials=cfg["fixed"], seed=0, device=device, perception=perception,
                             episode_length_s=cfg["episode_length_s"])["sr_min_plus_020"]
            row = {"scenario": sc.title, "method": method, "fixed_successes": int(round(fixed * cfg["fixed"])), "fixed_trials": cfg["fixed"]}
            if cfg["random_trials"]:
                out_random = evaluate(controller, scenario=scenario, trials=cfg["random_trials"], seed=1000, device=device,
                                      perception=perception, episode_length_s=cfg["episode_length_s"])
                row.update(random_sr=out_random["sr_min_plus_020"], random_trials=cfg["random_trials"])
            rows.append(row)
    folder.write_rows("real_scenarios", rows)
    plot(rows, folder.path / "real_scenarios.png")
    parts = [f"{m}: {sum(r['fixed_successes'] for r in rows if r['method'] == m)}/{sum(r['fixed_trials'] for r in rows if r['method'] == m)} fixed" for m in METHODS]
    return folder.write_summary("real_scenarios: " + "; ".join(parts))


def plot(rows, path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    x = np.arange(len(scenarios))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for k, method in enumerate(METHODS):
        vals = [next(r["fixed_successes"] / r["fixed_trials"] for r in rows if r["scenario"] == s and r["method"] == method) for s in scenarios]
        ax.bar(x + (k - 0.5) * 0.35, vals, 0.35, label=method)
    ax.set_xticks(x, scenarios, fontsize=7, rotation=15)
    ax.set_ylabel("success (fixed starts)")
    ax.set_ylim(0, 1.05)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
