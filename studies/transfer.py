"""``transfer``: controllers and policies made on the ``base`` robot model, run on ``base`` and on
the ``legged`` robots (Go1-class quadrupeds on Newton's SolverMuJoCo under the model-based trot).

Every controller runs unchanged: the learned policies are the shipped checkpoints (trained on
``base``), the model-based controllers keep their ``base``-model prediction model. What differs on
legs is the plant: a trot that lags and saturates its commands (``LeggedRobotParams.envelope``,
``accel_limit``), a trunk that pitches and rolls when it shoves, feet that slip, robots that can
fall. Per cell (controller, robot, contact, scenario), from the same seeded initial states on both
robots: SR (delta < 0.65 m and < 0.75 m, toward the leader's landmark) with bootstrap 95 %
intervals over trials, OGD with its interval, falls, robot-robot collisions and contact-loss
events per trial. The figure shows SR per controller, base beside legged, one panel per contact
mode and scenario (and execution, when more than one ran).

Executions (``executions``, the ``paper`` study's names): ``ground_truth`` (the default: every
controller gets the true object and goal), ``perception`` (both robots find the object and the goal
in their own onboard camera images, the ``builtin`` grounder, every :data:`PERCEPTION_EVERY` control
steps, ``camera`` fast or paper; on legs the camera rides the pitching, rolling trunk) and
``leader_oracle`` (the leader gets the truth, the follower perceives). Perceiving rows add the
perception report's median object and goal errors and the share of steps each robot spent searching.

Not in the table: the gradient planner (it plans through ``physics.diff``, whose differentiable
rollout exists for ``base`` only: SolverMuJoCo has no adjoint), and policies trained on ``legged``
(none is shipped: training on the legged robots needs a GPU; ``colf-mb train --robot legged``
trains one). Each finished cell is appended to ``rows_done.jsonl`` at once.
"""

from __future__ import annotations

import json
import time

import numpy as np

from studies.common import ResultsFolder, bootstrap_ci, checked_subset

CONTROLLERS = ("colf", "colf_no_ce", "mappo_aac", "lf_mpc", "centralised_mpc", "linear_mpc", "ff_leader_follower")
ROBOTS = ("base", "legged")
FULL = {"contacts": ["attached", "free"], "scenarios": ["one_goal", "two_goal"], "trials": 100, "episode_length_s": 20.0}
QUICK = {"contacts": ["attached", "free"], "scenarios": ["one_goal"], "trials": 2, "episode_length_s": 4.0}
PERCEPTION_EVERY = 5
"""Control steps between perceptions in the perceiving executions (10 Hz at 50 Hz control, as the
``paper`` study)."""


def _row(name: str, robot: str, contact: str, scenario: str, result: dict, wall_s: float, execution: str = "ground_truth") -> dict:
    from colf_mb.evaluation import correct_goal_distance

    rollout = result["rollout"]
    d = correct_goal_distance(rollout).cpu().numpy()
    row = {"controller": name, "robot": robot, "contact": contact, "scenario": scenario, "execution": execution, "trials": int(d.size)}
    for t in (0.65, 0.75):
        key = f"sr_{int(round(100 * t)):03d}"
        lo, hi = bootstrap_ci(d < t)
        row.update({key: result[key], f"{key}_lo": lo, f"{key}_hi": hi})
    lo, hi = bootstrap_ci(d)
    row.update(ogd_mean=result["ogd_mean"], ogd_lo=lo, ogd_hi=hi, fallen=result["fallen"], robots_collided=result["robots_collided"],
               contact_losses_mean=result["contact_losses_mean"], wall_s=wall_s)
    if execution != "ground_truth":
        report = result["perception"]
        row.update(object_error_median_m=report["object_error_median_m"], goal_error_median_m=report["goal_error_median_m"],
                   object_searching=report["object"]["searching"], goal_searching=report["goal"]["searching"])
    return row


def plot(rows: list[dict], path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = lambda r: (r.get("execution", "ground_truth"), r["contact"], r["scenario"])  # noqa: E731
    panels = list(dict.fromkeys(key(r) for r in rows))
    several = len({p[0] for p in panels}) > 1
    names = list(dict.fromkeys(r["controller"] for r in rows))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 3.8), squeeze=False)
    for ax, panel in zip(axes[0], panels):
        execution, contact, scenario = panel
        for k, robot in enumerate(ROBOTS):
            cells = {r["controller"]: r for r in rows if r["robot"] == robot and key(r) == panel}
            x = np.arange(len(names)) + (k - 0.5) * 0.38
            sr = [cells[n]["sr_065"] if n in cells else np.nan for n in names]
            err = [[cells[n]["sr_065"] - cells[n]["sr_065_lo"] if n in cells else 0 for n in names],
                   [cells[n]["sr_065_hi"] - cells[n]["sr_065"] if n in cells else 0 for n in names]]
            ax.bar(x, sr, 0.38, yerr=err, capsize=2, label=f"run on {robot}")
        ax.set_xticks(np.arange(len(names)), names, rotation=45, ha="right", fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{contact}, {scenario}" + (f", {execution.replace('_', ' ')}" if several else ""), fontsize=9)
        ax.set_ylabel("SR (delta < 0.65 m)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("made on base: run on base vs on legged robots", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(out: str, quick: bool = False, device: str = "cpu", controllers=None, trials: int | None = None,
        execution: str = "ground_truth", camera: str = "fast") -> str:
    """``execution``: one of the ``paper`` study's executions (module docstring), a comma-separated
    list, ``all`` or ``both``; ``camera``: ``fast`` or ``paper`` for the perceiving ones."""
    from colf_mb.evaluation import evaluate
    from colf_mb.perception.camera import camera_spec
    from colf_mb.registry import make_agent
    from studies.paper import perception_config, parse_executions

    executions = parse_executions(execution)
    camera_spec(camera)  # an unknown name raises, listing the presets
    cfg = dict(QUICK if quick else FULL) | {"executions": executions}
    if any(e != "ground_truth" for e in executions):
        cfg |= {"camera": camera, "perception_every": PERCEPTION_EVERY}
    if trials is not None:
        if trials < 1:
            raise ValueError(f"trials must be at least 1, got {trials}")
        cfg["trials"] = trials
    names = checked_subset("controller", controllers or (["colf", "ff_leader_follower", "lf_mpc"] if quick else list(CONTROLLERS)), CONTROLLERS)
    folder = ResultsFolder.create(out, "transfer", cfg | {"controllers": names}, device)
    rows = []
    done = folder.path / "rows_done.jsonl"
    done.write_text("")
    cells = [(e, n, r, c, s) for e in executions for n in names for s in cfg["scenarios"] for c in cfg["contacts"] for r in ROBOTS]
    for k, (ex, name, robot, contact, scenario) in enumerate(cells):
        agent = make_agent("", name, device)
        perception = None if ex == "ground_truth" else perception_config(cfg, ex)
        t0 = time.perf_counter()
        result = evaluate(agent, scenario, cfg["trials"], contact=contact, seed=0, device=device, record=True,
                          episode_length_s=cfg["episode_length_s"], robot=robot, perception=perception)
        row = _row(name, robot, contact, scenario, result, time.perf_counter() - t0, ex)
        rows.append(row)
        with open(done, "a") as f:
            f.write(json.dumps(row) + "\n")
        print(f"[{k + 1}/{len(cells)}] {name} on {robot}, {contact}, {scenario}, {ex}: SR<0.65 {row['sr_065']:.2f}, "
              f"OGD {row['ogd_mean']:.2f} m, fallen {row['fallen']:.2f} ({row['wall_s']:.0f} s)", flush=True)
    folder.write_rows("transfer", rows)
    plot(rows, folder.path / "transfer.png")
    gap = []
    for ex in executions:
        for name in names:
            base = [r["sr_065"] for r in rows if (r["controller"], r["execution"], r["robot"]) == (name, ex, "base")]
            legged = [r["sr_065"] for r in rows if (r["controller"], r["execution"], r["robot"]) == (name, ex, "legged")]
            gap.append(f"{name}{'' if len(executions) == 1 else f' ({ex})'} {np.mean(base):.2f} -> {np.mean(legged):.2f}")
    return folder.write_summary(f"transfer ({device}, {cfg['trials']} trials per cell): mean SR<0.65 base -> legged: {'; '.join(gap)} -> {folder.path}")
