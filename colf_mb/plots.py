"""Figures: top-down trajectories of the box and both robots."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from physics.scene import BOX_SIZE, LANDMARK_RADIUS  # noqa: E402


def save_figure(fig, path: str | Path, dpi: int = 120) -> Path:
    """Lay out, write (creating the folder) and close ``fig``; returns the path."""
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def _host(values) -> np.ndarray:
    """A numpy array of a tensor on any device (or of array-likes)."""
    return values.detach().cpu().numpy() if hasattr(values, "detach") else np.asarray(values)


def trajectory_panel(ax, object_traj, robot_traj, goal_pos, title: str, trial: int = 0, goal_index=None) -> None:
    """Draw one trial's paths: object_traj [T, N, 3], robot_traj [T, N, 2, 3], goal_pos [N, G, 2]
    (tensors on any device, or arrays); ``goal_index`` [N]: the leader's landmark, outlined."""
    obj = _host(object_traj)[:, trial]
    rob = _host(robot_traj)[:, trial]
    assigned = None if goal_index is None else int(_host(goal_index)[trial])
    for k, g in enumerate(_host(goal_pos)[trial]):
        ax.add_patch(plt.Circle(g, LANDMARK_RADIUS, color="tab:green", alpha=0.4))
        if k == assigned and len(_host(goal_pos)[trial]) > 1:
            ax.add_patch(plt.Circle(g, LANDMARK_RADIUS, fill=False, color="black", lw=1.5))
    ax.plot(obj[:, 0], obj[:, 1], color="tab:red", lw=2, label="box")
    half = 0.5 * BOX_SIZE[0]
    for k, alpha in ((0, 0.3), (-1, 0.9)):
        x, y, yaw = obj[k]
        c, s = np.cos(yaw), np.sin(yaw)
        corners = np.array([[half, half], [-half, half], [-half, -half], [half, -half], [half, half]])
        pts = corners @ np.array([[c, s], [-s, c]]) + [x, y]
        ax.plot(pts[:, 0], pts[:, 1], color="tab:red", alpha=alpha)
    for i, (name, color) in enumerate((("leader", "tab:blue"), ("follower", "tab:orange"))):
        ax.plot(rob[:, i, 0], rob[:, i, 1], color=color, lw=1.5, label=name)
        ax.plot(*rob[0, i, :2], "o", color=color)
        ax.plot(*rob[-1, i, :2], "s", color=color)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)


def save_trajectory_figure(panels: list[dict], path: str | Path, trial: int = 0, cols: int | None = None) -> Path:
    """One panel per entry (keys: title, object_traj, robot_traj, goal_pos, optional goal_index:
    the assigned landmark, outlined where there are several), ``cols`` per row (default up to 4);
    returns the path."""
    cols = min(cols or 4, len(panels))
    rows = (len(panels) + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 3.4 * rows), squeeze=False)
    for ax, p in zip(axes.flat, panels):
        trajectory_panel(ax, p["object_traj"], p["robot_traj"], p["goal_pos"], p["title"], trial, p.get("goal_index"))
    for ax in list(axes.flat)[len(panels):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=7, loc="best")
    return save_figure(fig, path)


def save_scaling_plot(results: list[dict], path: str | Path, key: str = "env_steps_per_s") -> Path:
    """env-steps/s against the number of environments (log-log) from ``bench env`` results; peer
    columns (``vmas_env_steps_per_s``) are drawn beside ours."""
    fig, ax = plt.subplots(figsize=(5.5, 4))
    sizes = [r["num_envs"] for r in results]
    label = f"colf-mb ({results[0]['mode']}, {results[0]['device_name']})"
    ax.loglog(sizes, [r[key] for r in results], "o-", label=label)
    if all("vmas_env_steps_per_s" in r for r in results):
        ax.loglog(sizes, [r["vmas_env_steps_per_s"] for r in results], "s--", label="VMAS transport (2-D)")
    ax.set_xlabel("number of environments")
    ax.set_ylabel("env-steps/s")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title(f"{results[0]['date']}", fontsize=8)
    return save_figure(fig, path)
