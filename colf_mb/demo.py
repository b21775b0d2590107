"""``colf-mb demo``: the short tour of the project on the CPU.

1. Rigid versus free contact in miniature: one robot pushes the box for 1 s, then backs away for
   1 s, in ``free`` and in ``attached`` contact; the box stays behind in the first and follows in
   the second.
2. The shipped CoLF and MAPPO (AAC) policies and the leader-follower MPC (:data:`DEMO_CONTROLLERS`,
   from :mod:`colf_mb.registry`) evaluated on the one-goal and two-goal scenarios in both contact
   modes (SR and OGD table), with a trajectory figure.
"""

from __future__ import annotations

from pathlib import Path

import torch

from colf_mb.evaluation import evaluate
from colf_mb.jsonout import dumps
from colf_mb.plots import save_trajectory_figure
from physics import EnvConfig, TransportEnv

DEMO_CONTROLLERS = ("colf", "mappo_aac", "lf_mpc")
"""The shipped CoLF and MAPPO (AAC) policies and the leader-follower MPC."""
PUSH_S = 1.0
RETREAT_S = 1.0


def push_and_retreat(contact: str, robot: str = "base") -> dict:
    """Box displacement [m] while robot 0 pushes at 0.5 m/s and then backs away at 0.5 m/s."""
    env = TransportEnv(EnvConfig(num_envs=1, contact=contact, episode_length_s=10.0, robot=robot))
    env.reset_to(torch.tensor([[0.0, 0.0, 0.0]]), torch.tensor([[[-0.6, 0.0, 0.0], [-3.0, 3.0, 0.0]]]), torch.tensor([[[3.0, 0.0]]]))
    obj, rob = [], []

    def drive(vx: float, seconds: float) -> float:
        x0 = env.object_pose[0, 0].item()
        a = torch.tensor([[[vx, 0.0, 0.0], [0.0, 0.0, 0.0]]])
        for _ in range(int(round(seconds / env.dt))):
            env.step(a)
            obj.append(env.object_pose.clone())
            rob.append(env.robot_pose.clone())
        return env.object_pose[0, 0].item() - x0

    pushed = drive(0.5, PUSH_S)
    retreated = drive(-0.5, RETREAT_S)
    return {
        "contact": contact,
        "box_dx_push_m": pushed,
        "box_dx_retreat_m": retreated,
        "latched": bool(env.latched[0, 0]),
        "object_traj": torch.stack(obj),
        "robot_traj": torch.stack(rob),
        "goal_pos": env.goal_pos.clone(),
    }


def controller_table(names: list[str], trials: int, scenarios=("one_goal", "two_goal"), contacts=("free", "attached"), device="cpu",
                     robot: str = "base"):
    from colf_mb.registry import make_controller

    rows, panels = [], []
    for name in names:
        controller = make_controller(name, device)
        for scenario in scenarios:
            for contact in contacts:
                out = evaluate(controller, scenario=scenario, trials=trials, contact=contact, device=device, record=True, robot=robot)
                r = out.pop("rollout")
                rows.append(out)
                panels.append(
                    {"title": f"{name} / {scenario} / {contact}", "object_traj": r.object_traj, "robot_traj": r.robot_traj, "goal_pos": r.goal_pos}
                )
    return rows, panels


def format_table(rows: list[dict]) -> str:
    head = f"{'controller':<14} {'scenario':<9} {'contact':<9} {'SR<0.65':>7} {'SR<0.75':>7} {'OGD [m]':>13} {'term.':>6}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['controller']:<14} {r['scenario']:<9} {r['contact']:<9} {r['sr_065']:>7.2f} {r['sr_075']:>7.2f} "
            f"{r['ogd_mean']:>6.2f}+-{r['ogd_std']:<5.2f} {r['terminated']:>6.2f}"
        )
    lines.append("SR and OGD: final box distance to the leader's landmark (demo.json's sr_any_* count any landmark)")
    return "\n".join(lines)


def run_demo(out_dir: str | Path = "results/demo", trials: int = 10, controllers: list[str] | None = None, device: str = "cpu",
             robot: str = "base") -> dict:
    """``robot``: ``base`` or ``legged`` (the same demo on the Go1-class quadrupeds)."""
    from colf_mb.registry import CONTROLLERS
    from physics.config import check_choice
    from physics.robots import ROBOT_MODELS

    check_choice("robot model", robot, tuple(ROBOT_MODELS))

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    showcase = [push_and_retreat(c, robot) for c in ("free", "attached")]
    save_trajectory_figure(
        [{"title": f"push {PUSH_S:.0f} s, back away {RETREAT_S:.0f} s: {s['contact']}", **s} for s in showcase],
        out_dir / "push_and_retreat.png",
    )
    names = [c for c in DEMO_CONTROLLERS if c in CONTROLLERS] if controllers is None else controllers
    rows, panels = controller_table(names, trials, device=device, robot=robot) if names else ([], [])
    if panels:
        save_trajectory_figure(panels, out_dir / "trajectories.png")
    summary = {
        "robot": robot,
        "push_and_retreat": [{k: v for k, v in s.items() if not torch.is_tensor(v)} for s in showcase],
        "controllers": rows,
    }
    (out_dir / "demo.json").write_text(dumps(summary, indent=2))
    return summary
