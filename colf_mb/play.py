"""An episode as an animation: the top-down view of box, robots and landmarks (``colf-mb play``).

One trial of :func:`colf_mb.evaluation.evaluate` is recorded and drawn frame by frame: the box and
both robots as their footprints (box 0.59 x 0.59 m, robots 0.60 x 0.30 m with an arrow for their
heading), the landmarks (r = 0.3 m; the assigned goal solid, others hatched), the box's path so
far, and the time and distance to the goal. Written as a GIF (Pillow, which matplotlib brings) or,
for a ``.mp4`` path, through ffmpeg where it is installed. With a ``usd`` path the same episode is
also written as a time-sampled USD stage through Newton's ``ViewerUSD`` (the scene's own shapes in
3-D; needs ``usd-core``: ``pip install -e ".[usd]"``), for a 3-D look in usdview, Omniverse or Blender.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from physics.config import EnvConfig
from physics.robots import BaseRobotParams
from physics.scene import BOX_SIZE, LANDMARK_RADIUS

FORMATS = (".gif", ".mp4")
"""File types :func:`save_animation` writes."""


def frame_steps(steps: int, every: int) -> list[int]:
    """The control steps drawn from a recording of ``steps``: every ``every``-th and the last."""
    return list(range(0, steps, every)) + ([steps - 1] if (steps - 1) % every else [])


def _footprint(x: float, y: float, yaw: float, half_x: float, half_y: float) -> np.ndarray:
    """Closed outline [5, 2] of a rectangle of half sizes (half_x, half_y) [m] at (x, y, yaw)."""
    c, s = np.cos(yaw), np.sin(yaw)
    corners = np.array([[half_x, half_y], [-half_x, half_y], [-half_x, -half_y], [half_x, -half_y], [half_x, half_y]])
    return corners @ np.array([[c, s], [-s, c]]) + [x, y]


def save_animation(object_traj, robot_traj, goal_pos, goal_index: int, path: str | Path, dt: float,
                   trial: int = 0, every: int = 2, fps: int = 25, title: str = "", goal_estimates=None) -> Path:
    """Animate one trial: object_traj [T, N, 3], robot_traj [T, N, 2, 3] (x, y [m], yaw [rad]),
    goal_pos [N, G, 2] [m]; ``goal_index`` the leader's goal; a frame every ``every`` control steps
    of ``dt`` [s]. ``goal_estimates`` [T, N, 2, 2] (optional): each robot's perceived goal
    position [m], world frame, drawn as a cross in the robot's colour. Returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    path = Path(path)
    if path.suffix not in FORMATS:
        raise ValueError(f"animation path must end in {' or '.join(FORMATS)}, got {str(path)!r}; e.g. results/play/episode.gif")
    if every < 1 or fps < 1:
        raise ValueError(f"every and fps must be integers >= 1, got every={every}, fps={fps}")
    to_np = (lambda v: v.detach().cpu().numpy() if hasattr(v, "detach") else np.asarray(v))
    obj, rob, goals = to_np(object_traj)[:, trial], to_np(robot_traj)[:, trial], to_np(goal_pos)[trial]
    estimates = None if goal_estimates is None else to_np(goal_estimates)[:, trial]
    if estimates is not None and estimates.shape != (len(obj), 2, 2):
        raise ValueError(f"goal_estimates must be [T, N, 2, 2] with T = {len(obj)}, got {tuple(to_np(goal_estimates).shape)}")
    robot = BaseRobotParams()
    everything = np.concatenate([obj[:, :2], rob[:, :, :2].reshape(-1, 2), goals])
    lo, hi = everything.min(0) - 1.0, everything.max(0) + 1.0
    fig, ax = plt.subplots(figsize=(6, 6 * (hi[1] - lo[1]) / max(hi[0] - lo[0], 1e-6) + 0.6))
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    for g, xy in enumerate(goals):
        ax.add_patch(plt.Circle(xy, LANDMARK_RADIUS, color="tab:green", alpha=0.5 if g == goal_index else 0.15,
                                hatch=None if g == goal_index else "//", label="goal" if g == goal_index else None))
    path_line, = ax.plot([], [], color="tab:red", lw=1.5, alpha=0.6)
    box_line, = ax.plot([], [], color="tab:red", lw=2.5, label="box")
    robot_lines = [ax.plot([], [], color=c, lw=2, label=n)[0] for n, c in (("leader", "tab:blue"), ("follower", "tab:orange"))]
    heading_lines = [ax.plot([], [], color=line.get_color(), lw=1)[0] for line in robot_lines]
    estimate_marks = [ax.plot([], [], "x", color=line.get_color(), ms=9, mew=2,
                              label=f"{name}'s goal estimate" if estimates is not None else None)[0]
                      for line, name in zip(robot_lines, ("leader", "follower"))]
    text = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    frames = frame_steps(len(obj), every)

    def draw(k):
        path_line.set_data(obj[: k + 1, 0], obj[: k + 1, 1])
        box_line.set_data(*_footprint(*obj[k], 0.5 * BOX_SIZE[0], 0.5 * BOX_SIZE[1]).T)
        for i in range(2):
            x, y, yaw = rob[k, i]
            robot_lines[i].set_data(*_footprint(x, y, yaw, 0.5 * robot.length, 0.5 * robot.width).T)
            heading_lines[i].set_data([x, x + 0.45 * np.cos(yaw)], [y, y + 0.45 * np.sin(yaw)])
            if estimates is not None:
                estimate_marks[i].set_data([estimates[k, i, 0]], [estimates[k, i, 1]])
        distance = float(np.linalg.norm(obj[k, :2] - goals[goal_index]))
        text.set_text(f"t = {k * dt:5.2f} s   box to goal {distance:4.2f} m")
        return [path_line, box_line, *robot_lines, *heading_lines, *estimate_marks, text]

    movie = animation.FuncAnimation(fig, draw, frames=frames, blit=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    else:
        if not animation.FFMpegWriter.isAvailable():
            plt.close(fig)
            raise ValueError(f"an .mp4 needs ffmpeg on PATH, which is missing; write {path.with_suffix('.gif')} instead")
        writer = animation.FFMpegWriter(fps=fps)
    movie.save(str(path), writer=writer)
    plt.close(fig)
    return path


def _yaw_quat(yaw):
    import torch

    half = 0.5 * yaw
    zero = torch.zeros_like(half)
    return torch.stack([zero, zero, half.sin(), half.cos()], -1)


def check_usd_path(path: str | Path) -> Path:
    """``path`` as a Path if it ends in .usd, .usda or .usdc and usd-core is installed, else ``ValueError``."""
    path = Path(path)
    if path.suffix not in (".usd", ".usda", ".usdc"):
        raise ValueError(f"usd must be a .usd, .usda or .usdc path, got {str(path)!r}")
    try:
        import pxr  # noqa: F401
    except ImportError:
        raise ValueError(f"usd needs the usd-core package, which is not installed (got --usd {str(path)!r}); "
                         "install it with: pip install -e \".[usd]\"") from None
    return path


def save_usd(rollout, scenario: str, contact: str, seed: int, path: str | Path, dt: float, trial: int = 0,
             every: int = 2) -> Path:
    """Write trial ``trial`` of a recorded ``rollout`` as a USD stage at ``path`` through Newton's
    ``ViewerUSD``: the scenario's model (box, robots, landmarks, props, ground) posed at the frames
    of :func:`frame_steps` (every ``every``-th control step of ``dt`` [s] and the last), one time
    code each, played at 1 / (dt * every) frames per second. Box and robots move in the plane (x, y, yaw from the
    recording; their heights and roll/pitch stay those of the first frame). Returns the path."""
    from newton.viewer import ViewerUSD

    from physics import TransportEnv

    path = check_usd_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    env = TransportEnv(EnvConfig(num_envs=1, scenario=scenario, contact=contact, seed=seed, device="cpu"))
    t = slice(trial, trial + 1)
    env.reset_to(rollout.object_traj[0, t].cpu(), rollout.robot_traj[0, t].cpu(), rollout.goal_pos[t].cpu(),
                 goal_index=None if rollout.goal_index is None else rollout.goal_index[t].cpu()[:, None].expand(1, 2))
    steps = frame_steps(rollout.object_traj.shape[0], every)
    viewer = ViewerUSD(str(path), fps=max(1, round(1.0 / (dt * every))), num_frames=None)
    viewer.set_model(env.model)
    for frame, k in enumerate(steps):  # one USD time code per drawn frame (the last may be a partial interval)
        planar = [rollout.object_traj[k, trial].cpu()[None], rollout.robot_traj[k, trial].cpu()]
        for bodies, pose in zip((slice(0, 1), slice(1, 3)), planar):
            env.body_q[0, bodies, :2] = pose[:, :2]
            env.body_q[0, bodies, 3:7] = _yaw_quat(pose[:, 2])
        viewer.begin_frame(frame / viewer.fps)
        viewer.log_state(env.state_0)
        viewer.end_frame()
    viewer.close()
    return path


def _recording_perception(agent, perception: str):
    """``agent`` under onboard perception (grounder ``perception``), recording at every step each
    robot's goal estimate in the world frame (``.goal_estimates``: a list of [N, 2, 2] [m])."""
    from colf_mb.perception.pipeline import PerceptionConfig
    from colf_mb.perception.wrapper import PerceivingController
    from physics.observations import rotate_to_frame

    class Recording(PerceivingController):
        goal_estimates: list

        def act(self, env, obs):
            actions = super().act(env, obs)
            o_goal = self.perception.estimates()[1].to(env.device)  # [N, 2, 2] in each robot's base frame
            pose = env.robot_pose
            self.goal_estimates.append((pose[..., :2] + rotate_to_frame(o_goal, -pose[..., 2])).cpu())
            return actions

    recording = Recording(agent, PerceptionConfig(grounder=perception))
    recording.goal_estimates = []
    return recording


def play(agent, path: str | Path, scenario: str = "one_goal", contact: str = "free", seed: int = 0,
         episode_length_s: float = 20.0, device: str = "cpu", every: int = 2, fps: int = 25,
         usd: str | Path | None = None, perception: str | None = None) -> dict:
    """Run one recorded episode of ``agent`` (a :class:`physics.controller.Controller`) and write
    its animation to ``path`` (and, with ``usd``, a USD stage: :func:`save_usd`); returns the
    episode's metrics with ``animation`` (the path), ``frames`` and, with ``usd``, ``usd``. With
    ``perception`` (a grounder, e.g. ``builtin``) the robots find box and goal in their own camera
    images, as ``colf-mb eval --perception`` does, and the animation marks each robot's goal estimate."""
    if usd:
        check_usd_path(usd)  # before the episode runs
    from colf_mb.evaluation import evaluate

    if perception in (None, "", "oracle"):
        runner, perception = agent, None
    else:
        from colf_mb.perception.pipeline import PERCEPTION_MODES
        from physics.config import check_choice

        check_choice("perception", perception, PERCEPTION_MODES)
        runner = _recording_perception(agent, perception)
    result = evaluate(runner, scenario, 1, contact=contact, seed=seed, device=device, record=True,
                      episode_length_s=episode_length_s)
    rollout = result.pop("rollout")
    dt = EnvConfig().dt
    goal_index = int(rollout.goal_index[0])
    name = getattr(agent, "name", type(agent).__name__)
    title = f"{name}, {scenario}, {contact} contact, seed {seed}"
    estimates = None
    if perception is not None:
        import torch

        # one estimate per action; the recording's last state has none of its own: it keeps the last one
        steps = rollout.object_traj.shape[0]
        recorded = torch.stack(runner.goal_estimates)
        estimates = torch.cat([recorded, recorded[-1:].expand(max(steps - len(recorded), 0), -1, -1, -1)])[:steps]
        title += f", perception {perception}"
    out = save_animation(rollout.object_traj, rollout.robot_traj, rollout.goal_pos, goal_index, path, dt,
                         every=every, fps=fps, title=title, goal_estimates=estimates)
    extra = {"usd": str(save_usd(rollout, scenario, contact, seed, usd, dt, every=every))} if usd else {}
    return {**result, "animation": str(out), "frames": len(frame_steps(rollout.object_traj.shape[0], every)), **extra}
