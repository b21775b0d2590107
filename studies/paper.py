"""``paper``: the CoLF paper's simulation results with the same protocol.

Five methods (MAPPO, MAPPO (AAC), CoLF w/o AAC, CoLF w/o CE, CoLF), several training seeds each,
``trials`` episodes per seed on the one-goal and two-goal scenarios, in three executions:

- ``ground_truth``: both robots get the true object and goal positions;
- ``perception``: each robot grounds the texts in its own onboard images (built-in grounder) and
  acts on its own estimates; every robot searches for what its policy conditions on (the MAPPO
  followers for the goal too, see :mod:`colf_mb.perception.wrapper`);
- ``leader_oracle``: the paper's stated assumption, the leader gets the true object and goal while
  the follower perceives.

Table columns as in the paper: SR (delta < 0.65 m), SR (delta < 0.75 m), OGD [m] toward the
**correct** landmark (the leader's assigned one; :mod:`colf_mb.evaluation`), mean and std over
seeds; ``sr_any_075_mean`` beside them counts any landmark. Learning curves of r_obj per method
(mean and band over seeds) and trajectory figures from identical initial states, one panel per
method and scenario. ``paper_seeds`` holds each seed's evaluation with the reasons episodes ended
(robot-robot collision, fall), the budget of its checkpoint and, under perception, each robot's
mean search time for the goal; ``success_vs_collisions.png`` plots each seed's SR against its
collision rate. All seeds of one (method, scenario, execution) run as one batched environment
(:func:`colf_mb.evaluation.evaluate_seeds`; trial seed 100 + training seed).

``checkpoints="shipped"`` evaluates the shipped seed-0 checkpoint of every method on every seed's
trials instead of each seed's own run: one training seed, three sets of trials (its std is the
trials' spread, not the training seeds').

Checkpoints: a run folder ``<runs>/<method>_seed<k>`` that exists is reused, never retrained; a
missing one is trained with ``train_steps`` at ``num_envs`` (the budget of the shipped seed-0
checkpoints: 23.6 M env-steps, 240 iterations of 4,096 x 24; about 3 min per run on one H200 with
five runs side by side, about 1.5 h per run on the 2-core CPU; ``--quick`` trains nothing and uses
the shipped seed-0 checkpoints). Train on a GPU with ``studies/gpu_train.sh``, then point ``--runs``
at its runs folder.

Perception-based execution perceives every ``perception_every`` control steps (5: 10 Hz, our
choice; a text-image grounder on the robot runs well below the 50 Hz control rate). Expected run time
of the full protocol: ground truth about 10 min on the 2-core CPU; perception about 10 min on one
H200 and many hours on the CPU (the two executions can run apart, ``--execution``).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from studies.common import ResultsFolder

METHODS = ("mappo", "mappo_aac", "colf_no_aac", "colf_no_ce", "colf")
LABELS = {"mappo": "MAPPO", "mappo_aac": "MAPPO (AAC)", "colf_no_aac": "CoLF w/o AAC", "colf_no_ce": "CoLF w/o CE", "colf": "CoLF"}
PAPER_SR075_ONE_GOAL_COLF = 0.76
"""The paper's CoLF figure on the one-goal scenario, SR(delta < 0.75 m) (quoted, not measured here)."""
EXECUTIONS = ("ground_truth", "perception", "leader_oracle")
"""See the module docstring; ``--execution`` takes one, a comma-separated list, ``all`` or ``both``
(ground_truth and perception)."""
FULL = {"seeds": [0, 1, 2], "trials": 100, "train_steps": 23_592_960, "num_envs": 4096, "executions": list(EXECUTIONS),
        "perception_every": 5}
QUICK = {"seeds": [0], "trials": 4, "train_steps": 0, "num_envs": 0, "executions": ["ground_truth"], "episode_length_s": 8.0}
CHECKPOINTS = ("runs", "shipped")
SHIPPED_CURVES = Path(__file__).resolve().parent.parent / "colf_mb" / "assets" / "curves"
SEED_KEYS = ("sr_065", "sr_075", "ogd_mean", "ogd_std", "sr_any_065", "sr_any_075", "ogd_any_mean",
             "terminated", "robots_collided", "fallen")
"""What ``paper_seeds`` keeps of each seed's evaluation (see colf_mb.evaluation.evaluate)."""
TRAJECTORY_SEED = 7
"""Seed of the trajectory figure's initial states (the same for every method)."""


def parse_executions(execution: str) -> list[str]:
    """``execution`` (a name of :data:`EXECUTIONS`, a comma-separated list, ``all`` or ``both``) as a list."""
    if execution == "all":
        return list(EXECUTIONS)
    if execution == "both":
        return ["ground_truth", "perception"]
    chosen = [e.strip() for e in execution.split(",") if e.strip()]
    if not chosen or any(e not in EXECUTIONS for e in chosen):
        raise ValueError(f"unknown execution {execution!r}; valid choices: {', '.join(EXECUTIONS)}, a comma-separated list of them, all or both")
    return chosen


def checkpoint_for(method: str, seed: int, runs: Path, train_steps: int, num_envs: int, device: str, checkpoints: str = "runs"):
    """A run folder or shipped checkpoint for (method, seed); trains it when allowed and missing.
    ``checkpoints="shipped"``: the shipped seed-0 checkpoint whatever the seed."""
    from rl.policy import SHIPPED_DIR

    if checkpoints == "shipped":
        return SHIPPED_DIR / f"{method}.pt"
    run = runs / f"{method}_seed{seed}"
    if (run / "checkpoints").is_dir():
        return run
    if train_steps <= 0:
        shipped = SHIPPED_DIR / f"{method}.pt"
        if seed == 0 and shipped.is_file():
            return shipped
        raise FileNotFoundError(f"no checkpoint for {method} seed {seed} in {runs} and training is off (--quick)")
    from physics.config import EnvConfig
    from rl.config import TrainConfig
    from rl.runner import Runner

    # overwrite: a folder without checkpoints holds at most a run killed before its first one
    Runner(TrainConfig(method=method, seed=seed, device=device, total_steps=train_steps, env=EnvConfig(num_envs=num_envs),
                       out=str(runs), run_name=run.name, overwrite=True)).learn()
    return run


def curve(method: str, seed: int, runs: Path):
    """(env_steps, r_obj per step) of a run's scalars.jsonl (run folder, else the shipped seed-0 curve)."""
    path = runs / f"{method}_seed{seed}" / "scalars.jsonl"
    if not path.exists():
        path = SHIPPED_CURVES / f"{method}_seed{seed}.jsonl"
    if not path.exists():
        return None
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    return np.array([r["env_steps"] for r in rows]), np.array([r.get("step/r_obj", np.nan) for r in rows])


def evaluate_method(method, seeds, runs, cfg, device, execution, scenario) -> tuple[dict, list[dict]]:
    """The table row of one method (mean and std over seeds) and one row per seed; all seeds run
    in one batched environment where they share a checkpoint (``checkpoints="shipped"``), else one
    environment per seed (each its own checkpoint)."""
    from colf_mb.evaluation import evaluate_seeds
    from rl.policy import LearnedPolicy

    checkpoints = cfg.get("checkpoints", "runs")
    kwargs = {} if execution == "ground_truth" else {"perception": perception_config(cfg, execution)}
    extra = {"episode_length_s": cfg["episode_length_s"]} if "episode_length_s" in cfg else {}
    extra["robot"] = cfg.get("robot", "base")
    trial_seeds = [100 + seed for seed in seeds]
    if checkpoints == "shipped":
        policy = LearnedPolicy(checkpoint_for(method, seeds[0], runs, 0, 0, device, checkpoints), device)
        results = [(policy, r) for r in evaluate_seeds(policy, scenario, cfg["trials"], trial_seeds, device=device, **kwargs, **extra)]
    else:
        results = []
        for seed, trial_seed in zip(seeds, trial_seeds):
            policy = LearnedPolicy(checkpoint_for(method, seed, runs, cfg["train_steps"], cfg["num_envs"], device), device)
            results.append((policy, evaluate_seeds(policy, scenario, cfg["trials"], [trial_seed], device=device, **kwargs, **extra)[0]))
    seed_rows = []
    for seed, (policy, r) in zip(seeds, results):
        row = {"method": LABELS[method], "scenario": scenario, "execution": execution, "seed": seed,
               **{key: float(r[key]) for key in SEED_KEYS},
               "env_steps": policy.env_steps, "num_envs": policy.cfg.num_envs, "checkpoint": checkpoints}
        if "perception" in r:  # the batch's: mean time to the first goal detection per robot
            goal = r["perception"]["goal"]
            row["leader_goal_search_s"] = goal["leader"]["search_time_s"]
            row["follower_goal_search_s"] = goal["follower"]["search_time_s"]
            row["camera"] = r["perception"]["camera"]
        seed_rows.append(row)
    row = {"method": LABELS[method], "scenario": scenario, "execution": execution, "seeds": len(seeds)}
    for key in ("sr_065", "sr_075", "ogd_mean", "sr_any_075"):
        values = np.array([r[key] for r in seed_rows])
        row[f"{key}_mean"], row[f"{key}_std"] = float(values.mean()), float(values.std())
    # the spread between seeds and why trials failed are the findings here, so each row carries them
    row["sr_075_per_seed"] = "/".join(f"{r['sr_075']:.2f}" for r in seed_rows)
    row["robots_collided_mean"] = float(np.mean([r["robots_collided"] for r in seed_rows]))
    row["env_steps_per_seed"] = "/".join(str(r["env_steps"]) for r in seed_rows)
    row["num_envs"] = "/".join(sorted({str(r["num_envs"]) for r in seed_rows}))
    row["checkpoint"] = checkpoints
    return row, seed_rows


def perception_config(cfg: dict, execution: str = "perception"):
    """The perceiving executions' :class:`PerceptionConfig` (builtin grounder, ``cfg``'s camera and
    ``perception_every``; the leader perceives, or gets the truth under ``leader_oracle``); the
    ``transfer`` study uses it too."""
    from colf_mb.perception.pipeline import PerceptionConfig

    return PerceptionConfig(grounder="builtin", every=cfg.get("perception_every", 1), camera=cfg.get("camera", "fast"),
                            leader="oracle" if execution == "leader_oracle" else "perceive")


def perception_available() -> bool:
    try:
        import colf_mb.perception  # noqa: F401
    except ImportError:
        return False
    return True


def on_common_steps(curves: list[tuple[np.ndarray, np.ndarray]], points: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Curves (env_steps, value) resampled by linear interpolation onto ``points`` env-steps spanning
    the range that all of them cover: runs logged at different intervals, or stopped at different
    steps, line up by env-steps rather than by row. Returns x [points] and y [len(curves), points]."""
    lo, hi = max(c[0][0] for c in curves), min(c[0][-1] for c in curves)
    if hi < lo:
        raise ValueError(f"the curves share no range of env-steps (latest start {lo}, earliest end {hi})")
    x = np.linspace(lo, hi, points)
    return x, np.stack([np.interp(x, steps, values) for steps, values in curves])


def plot_curves(runs: Path, seeds, path: Path, methods=METHODS) -> None:
    from colf_mb.plots import plt, save_figure

    fig, ax = plt.subplots(figsize=(6, 4))
    for method in methods:
        curves = [c for c in (curve(method, s, runs) for s in seeds) if c is not None]
        if not curves:
            continue
        x, y = on_common_steps(curves)
        ax.plot(x, y.mean(0), label=LABELS[method])
        if len(curves) > 1:
            ax.fill_between(x, y.min(0), y.max(0), alpha=0.2)
    ax.set_xlabel("env-steps")
    ax.set_ylabel("r_obj per step")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    save_figure(fig, path)


def plot_failures(seed_rows: list[dict], path: Path) -> None:
    """SR(delta < 0.75 m) against the robot-robot collision rate, one point per seed and scenario:
    points on the diagonal SR = 1 - collisions are runs whose every failure was a collision."""
    from colf_mb.plots import plt, save_figure

    labels = sorted({r["method"] for r in seed_rows}, key=list(LABELS.values()).index)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4), sharey=True)
    for ax, scenario in zip(axes, ("one_goal", "two_goal")):
        ax.plot([0, 1], [1, 0], color="0.6", lw=1, ls="--", label="SR = 1 - collisions")
        for i, label in enumerate(labels):
            for execution, marker in (("ground_truth", "o"), ("perception", "^"), ("leader_oracle", "s")):
                pts = [(r["robots_collided"], r["sr_075"]) for r in seed_rows
                       if r["method"] == label and r["scenario"] == scenario and r["execution"] == execution]
                if pts:
                    ax.scatter(*zip(*pts), marker=marker, s=30, alpha=0.8, color=f"C{i}",
                               label=f"{label} ({execution.replace('_', ' ')})")
        ax.set_title(scenario)
        ax.set_xlabel("robot-robot collision rate")
        ax.set_xlim(-0.03, 1.03)
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("SR (delta < 0.75 m)")
    axes[1].legend(fontsize=6, loc="upper right")
    save_figure(fig, path)


def trajectory_figure(seeds, runs, cfg, device, path: Path, methods=METHODS) -> None:
    """One panel per method and scenario (one_goal, two_goal), ground-truth execution: every method
    starts from the same initial state of each scenario (seed :data:`TRAJECTORY_SEED`, trial 0)."""
    from colf_mb.evaluation import evaluate_seeds
    from colf_mb.plots import save_trajectory_figure
    from rl.policy import LearnedPolicy

    panels = []
    for scenario in ("one_goal", "two_goal"):
        for method in methods:
            policy = LearnedPolicy(checkpoint_for(method, seeds[0], runs, cfg["train_steps"], cfg["num_envs"], device,
                                                  cfg.get("checkpoints", "runs")), device)
            r = evaluate_seeds(policy, scenario, 1, [TRAJECTORY_SEED], device=device, record=True,
                               episode_length_s=cfg.get("episode_length_s", 20.0), robot=cfg.get("robot", "base"))[0]
            roll = r["rollout"]
            panels.append({"title": f"{LABELS[method]}, {scenario} (d = {r['ogd_mean']:.2f} m)", "object_traj": roll.object_traj,
                           "robot_traj": roll.robot_traj, "goal_pos": roll.goal_pos, "goal_index": roll.goal_index})
    save_trajectory_figure(panels, path, cols=len(methods))


def evaluate_table(folder, methods, runs: Path, cfg: dict, device: str, executions, figures: bool = True) -> list[dict]:
    """The study's table: every method of ``methods`` on one and two goals under each of
    ``executions`` (:func:`evaluate_method` over ``cfg["seeds"]``), written to ``folder`` (a
    :class:`studies.common.ResultsFolder`) as ``paper_table`` and ``paper_seeds`` with the
    success-vs-collisions figure and, with ``figures``, the learning curves and trajectories.
    Returns the table's rows."""
    rows, seed_rows = [], []
    for execution in executions:
        for scenario in ("one_goal", "two_goal"):
            for m in methods:
                row, per_seed = evaluate_method(m, cfg["seeds"], runs, cfg, device, execution, scenario)
                rows.append(row)
                seed_rows += per_seed
    folder.write_rows("paper_table", rows)
    folder.write_rows("paper_seeds", seed_rows)
    plot_failures(seed_rows, folder.path / "success_vs_collisions.png")
    if figures:
        plot_curves(runs, cfg["seeds"], folder.path / "learning_curves.png", tuple(methods))
        trajectory_figure(cfg["seeds"], runs, cfg, device, folder.path / "trajectories.png", tuple(methods))
    return rows


def run(out: str, quick: bool = False, device: str = "cpu", runs: str = "runs/paper", execution: str = "all",
        methods: tuple[str, ...] = METHODS, checkpoints: str = "runs", camera: str = "fast", trials: int | None = None,
        figures: bool = True, robot: str = "base") -> str:
    """``execution``: see :func:`parse_executions` (of those the protocol runs; ``all``: every one);
    ``methods``: a subset of :data:`METHODS` (e.g. the three that the paper's ordering compares);
    ``checkpoints``: ``runs`` (each seed's run in ``runs``) or ``shipped`` (the shipped seed-0
    checkpoints on every seed's trials); ``camera``: ``fast`` or ``paper`` (perception only, see
    :data:`colf_mb.perception.camera.CAMERAS`); ``trials``: per seed instead of the protocol's;
    ``figures``: False skips the learning-curve and trajectory figures (a split run's other parts);
    ``robot``: the robot model the policies run on (``base``, or ``legged``: the same checkpoints on
    the Go1-class quadrupeds)."""
    from colf_mb.perception.camera import camera_spec

    wanted = parse_executions(execution)
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise ValueError(f"unknown or no methods {unknown or list(methods)}; valid choices: {', '.join(METHODS)}")
    if checkpoints not in CHECKPOINTS:
        raise ValueError(f"unknown checkpoints {checkpoints!r}; valid choices: {', '.join(CHECKPOINTS)}")
    camera_spec(camera)  # an unknown name raises, listing the presets
    if trials is not None and (not isinstance(trials, int) or trials < 1):
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    from physics.config import check_choice
    from physics.robots import ROBOT_MODELS

    check_choice("robot model", robot, tuple(ROBOT_MODELS))
    cfg = dict(QUICK if quick else FULL) | {"checkpoints": checkpoints, "camera": camera, "robot": robot}
    if trials is not None:
        cfg["trials"] = trials
    executions = [e for e in cfg["executions"] if (e == "ground_truth" or perception_available()) and e in wanted]
    if not executions:
        raise ValueError(f"execution {execution!r}: this protocol runs only {', '.join(cfg['executions'])}")
    folder = ResultsFolder.create(out, "paper", {"quick": quick, **cfg, "executions": executions, "runs": runs, "methods": list(methods)}, device)
    rows = evaluate_table(folder, methods, Path(runs), cfg, device, executions, figures)
    first = next(r for r in rows if r["scenario"] == "one_goal")
    colf = next((r for r in rows if r["method"] == "CoLF" and r["scenario"] == "one_goal"), first)
    return folder.write_summary(
        f"paper: {colf['method']} one_goal ({colf['execution']}) SR<0.75 {colf['sr_075_mean']:.2f}+-{colf['sr_075_std']:.2f} over {colf['seeds']} "
        f"seed(s) (paper, CoLF: {PAPER_SR075_ONE_GOAL_COLF}); {len(rows)} rows"
    )
