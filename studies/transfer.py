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

Policies made on ``legged`` (``legged_checkpoints``: checkpoints or run folders of ``colf-mb train
--robot legged``, e.g. fine-tuned from the shipped ones with ``--init-from``) run on ``legged`` only,
in the same cells: the rows' ``made_on`` column is ``legged`` for them and ``base`` for the rest, so
the table holds base-on-base, base-on-legged and legged-on-legged side by side.

Not in the table: the gradient planner (it plans through ``physics.diff``, whose differentiable
rollout exists for ``base`` only: SolverMuJoCo has no adjoint). Each finished cell is appended to
``rows_done.jsonl`` at once.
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


SERIES = (("base", "base"), ("base", "legged"), ("legged", "legged"))
"""(made_on, run on) pairs of the table and figure."""


def _row(name: str, robot: str, contact: str, scenario: str, result: dict, wall_s: float, execution: str = "ground_truth",
         made_on: str = "base") -> dict:
    from colf_mb.evaluation import correct_goal_distance

    rollout = result["rollout"]
    d = correct_goal_distance(rollout).cpu().numpy()
    row = {"controller": name, "made_on": made_on, "robot": robot, "contact": contact, "scenario": scenario, "execution": execution,
           "trials": int(d.size)}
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
        series = [p for p in SERIES if any((r.get("made_on", "base"), r["robot"]) == p for r in rows)]
        width = 0.8 / len(series)
        for k, (made_on, robot) in enumerate(series):
            cells = {r["controller"]: r for r in rows if (r.get("made_on", "base"), r["robot"]) == (made_on, robot) and key(r) == panel}
            x = np.arange(len(names)) + (k - (len(series) - 1) / 2) * width
            sr = [cells[n]["sr_065"] if n in cells else np.nan for n in names]
            err = [[cells[n]["sr_065"] - cells[n]["sr_065_lo"] if n in cells else 0 for n in names],
                   [cells[n]["sr_065_hi"] - cells[n]["sr_065"] if n in cells else 0 for n in names]]
            ax.bar(x, sr, width, yerr=err, capsize=2, label=f"made on {made_on}, run on {robot}")
        ax.set_xticks(np.arange(len(names)), names, rotation=45, ha="right", fontsize=8)
        ax.set_ylim(0, 1.05)
        ax.set_title(f"{contact}, {scenario}" + (f", {execution.replace('_', ' ')}" if several else ""), fontsize=9)
        ax.set_ylabel("SR (delta < 0.65 m)")
    axes[0][0].legend(fontsize=8)
    fig.suptitle("made on base or on legs, run on base or on legged robots", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def legged_policies(paths, device: str = "cpu") -> list:
    """Load each checkpoint or run folder in ``paths`` as a :class:`rl.policy.LearnedPolicy`; each must
    have trained on ``robot="legged"``, and two of one method are refused (the table's rows are named
    by method)."""
    from rl.policy import LearnedPolicy

    policies = []
    for path in paths:
        try:
            policy = LearnedPolicy(path, device=device)
        except (FileNotFoundError, ValueError) as error:
            raise ValueError(f"legged checkpoint {str(path)!r}: {error}") from None
        robot = policy.cfg.env.robot
        if robot != "legged":
            raise ValueError(f"legged checkpoint {str(path)!r} trained on robot {robot!r}; give checkpoints of "
                             "colf-mb train --robot legged (the shipped base policies already run on legs)")
        if policy.name in [p.name for p in policies]:
            raise ValueError(f"two legged checkpoints of method {policy.name!r}; give one per method")
        policies.append(policy)
    return policies


def run(out: str, quick: bool = False, device: str = "cpu", controllers=None, trials: int | None = None,
        execution: str = "ground_truth", camera: str = "fast", legged_checkpoints=None) -> str:
    """``execution``: one of the ``paper`` study's executions (module docstring), a comma-separated
    list, ``all`` or ``both``; ``camera``: ``fast`` or ``paper`` for the perceiving ones;
    ``legged_checkpoints``: policies made on ``legged`` (module docstring), run on ``legged``."""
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
    made_on_legs = legged_policies(legged_checkpoints or [], device)
    if made_on_legs:
        cfg["legged_checkpoints"] = {p.name: str(p.checkpoint_path) for p in made_on_legs}
    folder = ResultsFolder.create(out, "transfer", cfg | {"controllers": names}, device)
    rows = []
    done = folder.path / "rows_done.jsonl"
    done.write_text("")
    cells = [(e, n, "base", r, c, s) for e in executions for n in names for s in cfg["scenarios"] for c in cfg["contacts"] for r in ROBOTS]
    cells += [(e, p.name, "legged", "legged", c, s) for e in executions for p in made_on_legs for s in cfg["scenarios"] for c in cfg["contacts"]]
    legs = {p.name: p for p in made_on_legs}
    for k, (ex, name, made_on, robot, contact, scenario) in enumerate(cells):
        agent = legs[name] if made_on == "legged" else make_agent("", name, device)
        perception = None if ex == "ground_truth" else perception_config(cfg, ex)
        t0 = time.perf_counter()
        result = evaluate(agent, scenario, cfg["trials"], contact=contact, seed=0, device=device, record=True,
                          episode_length_s=cfg["episode_length_s"], robot=robot, perception=perception)
        row = _row(name, robot, contact, scenario, result, time.perf_counter() - t0, ex, made_on)
        rows.append(row)
        with open(done, "a") as f:
            f.write(json.dumps(row) + "\n")
        print(f"[{k + 1}/{len(cells)}] {name} made on {made_on}, run on {robot}, {contact}, {scenario}, {ex}: SR<0.65 {row['sr_065']:.2f}, "
              f"OGD {row['ogd_mean']:.2f} m, fallen {row['fallen']:.2f} ({row['wall_s']:.0f} s)", flush=True)
    folder.write_rows("transfer", rows)
    plot(rows, folder.path / "transfer.png")
    def mean_sr(name, ex, made_on, robot):
        return np.mean([r["sr_065"] for r in rows if (r["controller"], r["execution"], r["made_on"], r["robot"]) == (name, ex, made_on, robot)])

    gap = []
    for ex in executions:
        label = "" if len(executions) == 1 else f" ({ex})"
        gap += [f"{name}{label} {mean_sr(name, ex, 'base', 'base'):.2f} -> {mean_sr(name, ex, 'base', 'legged'):.2f}" for name in names]
        gap += [f"{name} made on legs{label} {mean_sr(name, ex, 'legged', 'legged'):.2f}" for name in legs]
    return folder.write_summary(f"transfer ({device}, {cfg['trials']} trials per cell): mean SR<0.65 base -> legged: {'; '.join(gap)} -> {folder.path}")
