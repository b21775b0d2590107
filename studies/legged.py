"""``legged``: the locomotion targets of the legged robots (``EnvConfig(robot="legged")``).

Two experiments on flat ground, each batched over ``trials`` environments:

- **Tracking**: every environment holds one command for ``hold_s`` seconds on both robots, which
  start about 8 m apart, far from the box, at seeded positions (+-0.5 m) and headings: forward 0.5 m/s, sideways 0.3 m/s, turning 0.8 rad/s.
  Per command: the mean base-frame velocity over the hold after its first second (the trot's
  start-up), the error of that mean against the command per robot (mean and worst), the largest
  trunk tilt and the falls (episodes terminated).
- **Pushing**: robot 0 starts 2.5-6.5 cm behind the 11 kg box's face (mu 0.5), up to 3 cm to the side
  and 0.02 rad off straight (seeded uniform draws), and is commanded 0.3 m/s forward for
  ``push_s`` seconds; robot 1 stands far away. Per environment: how far the box moved, its
  sideways drift, whether the robot fell. The target is more than 0.6 m in every environment.

Targets (issue 20): tracking error under 15 % with no falls; pushing more than 0.6 m without a fall
in 100 of 100 environments. Writes ``tracking`` and ``pushing`` tables (CSV and Markdown), the
per-environment pushing distances (``pushing_envs.csv``), a figure of both, and ``summary.txt``.
"""

from __future__ import annotations

import math
import time

import numpy as np

from studies.common import ResultsFolder

COMMANDS = (("forward", 0, 0.5, "m/s"), ("sideways", 1, 0.3, "m/s"), ("turning", 2, 0.8, "rad/s"))
FULL = {"trials": 100, "hold_s": 5.0, "push_s": 3.0, "push_target_m": 0.6, "tracking_target": 0.15}
QUICK = {"trials": 2, "hold_s": 2.0, "push_s": 3.0, "push_target_m": 0.6, "tracking_target": 0.15}


def _env(n: int, device: str, mujoco: str, seed: int, locomotion: str = "trot"):
    from physics import EnvConfig, TransportEnv

    return TransportEnv(EnvConfig(num_envs=n, device=device, robot="legged", scenario="train", episode_length_s=100.0,
                                  seed=seed, mujoco=mujoco, locomotion=locomotion))


def tracking(trials: int, hold_s: float, device: str = "cpu", mujoco: str = "auto", seed: int = 0, log=print,
             locomotion: str = "trot") -> list[dict]:
    """One environment per (command, trial): ``3 * trials`` environments in one batch."""
    import torch

    from controllers.sensing import robot_base_velocity

    n = len(COMMANDS) * trials
    env = _env(n, device, mujoco, seed=0, locomotion=locomotion)
    # robots 8 m apart (each walks at most 2.5 m), each at a seeded position jitter and heading
    gen = np.random.default_rng(seed)
    robots = np.zeros((n, 2, 3), dtype=np.float32)
    robots[:, :, 1] = [-4.0, 4.0]
    robots[:, :, :2] += gen.uniform(-0.5, 0.5, (n, 2, 2))
    robots[:, :, 2] = gen.uniform(-math.pi, math.pi, (n, 2))
    boxes = torch.tensor([[10.0, 0.0, 0.0]]).expand(n, 3)
    env.reset_to(boxes.to(device), torch.as_tensor(robots).to(device), torch.tensor([[[12.0, 0.0]]]).expand(n, 1, 2).to(device))
    command = torch.zeros(n, 2, 3, device=device)
    for c, (_, axis, value, _) in enumerate(COMMANDS):
        command[c * trials:(c + 1) * trials, :, axis] = value
    steps = round(hold_s * env.cfg.control_hz)
    skip = round(1.0 * env.cfg.control_hz)
    total = torch.zeros(n, 2, 3, device=device)
    falls = torch.zeros(n, dtype=torch.bool, device=device)
    tilt = torch.zeros(n, 2, device=device)
    t0 = time.perf_counter()
    for k in range(steps):
        _, _, terminated, _, _ = env.step(command)
        falls |= terminated
        tilt = torch.maximum(tilt, env.robot_tilt)
        if k >= skip:
            total += robot_base_velocity(env)
    log(f"tracking: {n} environments x {steps} steps in {time.perf_counter() - t0:.1f} s")
    mean = (total / (steps - skip)).cpu()
    rows = []
    for c, (name, axis, value, unit) in enumerate(COMMANDS):
        m = mean[c * trials:(c + 1) * trials, :, axis]  # trials x 2 robots
        err = (m - value).abs() / value
        rows.append({"command": f"{name} {value:g} {unit}", "robots": int(m.numel()), "mean_velocity": float(m.mean()),
                     "mean_error": float(err.mean()), "worst_error": float(err.max()),
                     "max_tilt_deg": math.degrees(float(tilt[c * trials:(c + 1) * trials].max())),
                     "falls": int(falls[c * trials:(c + 1) * trials].sum())})
    return rows


def pushing(trials: int, push_s: float, device: str = "cpu", mujoco: str = "auto", seed: int = 0, log=print,
            locomotion: str = "trot") -> dict:
    """``trials`` environments, robot 0 pushing the box (module docstring); per-environment arrays."""
    import torch

    gen = np.random.default_rng(seed)
    env = _env(trials, device, mujoco, seed=seed, locomotion=locomotion)
    behind = gen.uniform(0.025, 0.065, trials)
    side = gen.uniform(-0.03, 0.03, trials)
    yaw = gen.uniform(-0.02, 0.02, trials)
    # the head's front is 0.575 m behind the box's centre when the base point is at x = 0 - 0.575
    # (half the box plus the head's reach ahead of the base point): x = -(0.575 + behind)
    robots = torch.tensor([[[-0.575 - b, s, y], [-3.0, 4.0, 0.0]] for b, s, y in zip(behind, side, yaw)], dtype=torch.float32)
    env.reset_to(torch.zeros(trials, 3, device=device), robots.to(device), torch.tensor([[[5.0, 5.0]]]).expand(trials, 1, 2).to(device))
    command = torch.zeros(trials, 2, 3, device=device)
    command[:, 0, 0] = 0.3
    fell = torch.zeros(trials, dtype=torch.bool, device=device)
    tilt = torch.zeros(trials, device=device)
    t0 = time.perf_counter()
    for _ in range(round(push_s * env.cfg.control_hz)):
        _, _, terminated, _, _ = env.step(command)
        fell |= terminated
        tilt = torch.maximum(tilt, env.robot_tilt[:, 0])
    log(f"pushing: {trials} environments in {time.perf_counter() - t0:.1f} s")
    box = env.object_pose.cpu().numpy()
    return {"behind_m": behind, "side_m": side, "yaw_rad": yaw, "moved_m": np.hypot(box[:, 0], box[:, 1]),
            "box_x_m": box[:, 0], "box_y_m": box[:, 1], "box_yaw_rad": box[:, 2], "fell": fell.cpu().numpy(),
            "max_tilt_deg": np.degrees(tilt.cpu().numpy())}


def _figure(path, track_rows, push, target):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    names = [r["command"] for r in track_rows]
    a.bar(names, [100 * r["mean_error"] for r in track_rows], color="tab:blue", label="mean")
    a.scatter(names, [100 * r["worst_error"] for r in track_rows], color="k", zorder=3, label="worst robot")
    a.axhline(15, color="tab:red", ls="--", label="target 15 %")
    a.set_ylabel("velocity tracking error [%]")
    a.legend(fontsize=8)
    b.hist(push["moved_m"], bins=20, color="tab:green")
    b.axvline(target, color="tab:red", ls="--", label=f"target {target} m")
    b.set_xlabel("box moved in the push [m]")
    b.set_ylabel("environments")
    b.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def run(out: str, quick: bool = False, device: str = "cpu", trials: int | None = None, mujoco: str = "auto",
        locomotion: str = "trot") -> str:
    """``locomotion``: ``trot``, ``learned`` (the shipped policy) or the path of a learned policy (``EnvConfig.locomotion``)."""
    cfg = dict(QUICK if quick else FULL)
    if trials is not None:
        if trials < 1:
            raise ValueError(f"trials must be at least 1, got {trials}")
        cfg["trials"] = trials
    folder = ResultsFolder.create(out, "legged", cfg | {"mujoco": mujoco, "locomotion": locomotion}, device)
    track_rows = tracking(cfg["trials"], cfg["hold_s"], device, mujoco, locomotion=locomotion)
    push = pushing(cfg["trials"], cfg["push_s"], device, mujoco, locomotion=locomotion)
    target = cfg["push_target_m"]
    ok = (push["moved_m"] > target) & ~push["fell"]
    push_row = {"environments": int(ok.size), "moved_mean_m": float(push["moved_m"].mean()), "moved_min_m": float(push["moved_m"].min()),
                "moved_max_m": float(push["moved_m"].max()), f"above_{target:g}_m_no_fall": int(ok.sum()),
                "falls": int(push["fell"].sum()), "max_side_drift_m": float(np.abs(push["box_y_m"]).max()),
                "max_box_yaw_rad": float(np.abs(push["box_yaw_rad"]).max()), "max_tilt_deg": float(push["max_tilt_deg"].max())}
    folder.write_rows("tracking", track_rows)
    folder.write_rows("pushing", [push_row])
    folder.write_rows("pushing_envs", [{k: (bool(v[i]) if v.dtype == bool else float(v[i])) for k, v in push.items()} for i in range(ok.size)])
    _figure(folder.path / "legged.png", track_rows, push, target)
    worst = max(r["mean_error"] for r in track_rows)
    track_falls = sum(r["falls"] for r in track_rows)
    return folder.write_summary(
        f"legged ({device}, {locomotion}, {cfg['trials']} environments per experiment): tracking mean error at most {100 * worst:.1f} % "
        f"(target {100 * cfg['tracking_target']:.0f} %), {track_falls} falls; pushing moved the box {push_row['moved_min_m']:.2f}-"
        f"{push_row['moved_max_m']:.2f} m, {int(ok.sum())} of {ok.size} above {target:g} m without a fall -> {folder.path}")
