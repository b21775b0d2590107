"""System identification of the box: mass and box-ground friction from a logged push.

The estimator rolls the scene out through the differentiable simulator (:mod:`physics.diff`)
under the logged commands, from the logged initial state, and descends the trajectory error in
(log mass, friction) with Adam, from several starting points at once (one environment each).

Trajectory error: the squared difference of the planar velocities (box vx, vy [m/s] and
0.3 m x wz [rad/s]; each robot's vx, vy) at every control step, summed. Velocities rather than
positions because a pushed light box chatters on its corners (see README, "Differentiable
physics"): position errors integrate that chatter and past mismatches, velocity errors stay local
in time, which is what the truncated gradient (``window`` control steps) measures.

What makes both parameters observable: box kinematics under a velocity-controlled push do not
depend on the mass (friction, its viscous gain and inertia all scale with it), so the mass shows
only where the pushing robot is at its traction limit (hard accelerations) and the friction where
the box slides alone. :func:`excitation_commands` alternates the two: robot 0 accelerates the box
from rest at full command, pushes, stops so that the box slides away, and approaches again slowly.

Log format (``.npz``, SI units, world frame, z up; T control steps of ``dt`` seconds):

=================== ============== ==============================================================
key                 shape          content
=================== ============== ==============================================================
``dt``              []             control period [s] (the environment's, 0.02)
``substeps``        []             physics substeps per control period (4)
``commands``        [T, 2, 3]      per robot (vx, vy [m/s] base frame, wz [rad/s]), as applied
``object_pose``     [T+1, 7]       box position [m] (3) and quaternion (x, y, z, w)
``object_velocity`` [T+1, 6]       box linear [m/s] (3) and angular [rad/s] (3) velocity
``robot_pose``      [T+1, 2, 7]    robots' positions [m] and quaternions
``robot_velocity``  [T+1, 2, 6]    robots' linear and angular velocities
``robot_box_friction`` []          robot-box friction coefficient [-], assumed known
``contact``         []             contact mode of the log (``free`` or ``attached``)
=================== ============== ==============================================================

The log starts with the robots standing (the locomotion layer's load observer starts at zero).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

YAW_LEVER = 0.3
"""[m] yaw-rate errors are weighted as the speed of a point this far from the box centre."""
MASS_RANGE = (0.5, 100.0)
"""[kg] the estimate is kept inside this range."""
MIN_FRICTION = 0.02
"""[-] lower bound of the friction estimate; the upper bound is 2 x robot_box_friction (Newton
averages the robot-box pair, so larger box friction is not representable)."""
DEFAULT_STARTS = ((11.0, 0.5), (6.0, 0.3), (16.0, 0.7), (6.0, 0.7))
"""(mass [kg], friction [-]) starting points of the descent, one environment each."""


@dataclass
class SysIdLog:
    """A logged push (see the module docstring for the fields and units)."""

    dt: float
    substeps: int
    commands: np.ndarray
    object_pose: np.ndarray
    object_velocity: np.ndarray
    robot_pose: np.ndarray
    robot_velocity: np.ndarray
    robot_box_friction: float = 0.5
    contact: str = "free"

    def __post_init__(self) -> None:
        t = len(self.commands)
        shapes = {
            "commands": (t, 2, 3), "object_pose": (t + 1, 7), "object_velocity": (t + 1, 6),
            "robot_pose": (t + 1, 2, 7), "robot_velocity": (t + 1, 2, 6),
        }
        for name, shape in shapes.items():
            value = np.asarray(getattr(self, name), dtype=np.float32)
            if value.shape != shape:
                raise ValueError(f"log field {name} must have shape {list(shape)} for {t} commands, got {list(value.shape)}")
            if not np.isfinite(value).all():
                raise ValueError(f"log field {name} contains NaN or inf")
            setattr(self, name, value)
        if t < 1:
            raise ValueError("the log holds no control step")

    @property
    def steps(self) -> int:
        return len(self.commands)

    def save(self, path: str | Path) -> None:
        np.savez(path, **{k: np.asarray(v) for k, v in asdict(self).items()})

    @classmethod
    def load(cls, path: str | Path) -> "SysIdLog":
        if not Path(path).is_file():
            raise ValueError(f"log must be a sysid log file (.npz), got {str(path)!r}, which does not exist; check the path "
                             f"(or use --synthetic)")
        try:
            opened = np.load(path, allow_pickle=False)
        except (OSError, ValueError, EOFError) as error:
            raise ValueError(f"log must be a .npz sysid log (see colf_mb.sysid), got unreadable {str(path)!r} "
                             f"({type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}); "
                             f"write it with SysIdLog.save") from None
        if not hasattr(opened, "files"):
            raise ValueError(f"log must be a .npz sysid log (see colf_mb.sysid), got a single array in {str(path)!r}; "
                             f"write it with SysIdLog.save")
        with opened as data:
            missing = [k for k in ("dt", "commands", "object_pose", "object_velocity", "robot_pose", "robot_velocity") if k not in data]
            if missing:
                raise ValueError(f"{path} is not a sysid log: missing {', '.join(missing)} (see colf_mb.sysid for the format)")
            return cls(
                dt=float(data["dt"]), substeps=int(data["substeps"]) if "substeps" in data else 4,
                commands=data["commands"], object_pose=data["object_pose"], object_velocity=data["object_velocity"],
                robot_pose=data["robot_pose"], robot_velocity=data["robot_velocity"],
                robot_box_friction=float(data["robot_box_friction"]) if "robot_box_friction" in data else 0.5,
                contact=str(data["contact"]) if "contact" in data else "free",
            )


@dataclass
class SysIdResult:
    """Estimates and the descent's record."""

    mass: float
    friction: float
    loss: float
    initial_loss: float
    iterations: int
    starts: list[tuple[float, float]]
    start_results: list[dict] = field(default_factory=list)
    loss_history: list[float] = field(default_factory=list)
    wall_s: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)


# ---------------------------------------------------------------------------- logs
PUSH_S, STAND_S, APPROACH_S = 0.6, 0.36, 0.3
"""[s] phases of one excitation cycle (whole control periods at 50 Hz)."""
APPROACH_SPEED = 0.3
"""[m/s] robot 0's speed when it walks back to the box after a release (a gentle re-contact)."""


def excitation_commands(duration_s: float = 5.0, dt: float = 0.02, speeds=(1.0, 0.8, 1.0, 0.9)) -> torch.Tensor:
    """Commands [T, 2, 3] of the push-and-release excitation: per cycle, robot 0 (placed touching
    the box, facing it) commands ``speed`` forward for PUSH_S (a traction-limited start, then
    pushing), stands for STAND_S (the box slides away and stops), then walks back at
    APPROACH_SPEED for APPROACH_S; robot 1 stands. Cycles use ``speeds`` in turn."""
    steps = int(round(duration_s / dt))
    push, stand, approach = (int(round(x / dt)) for x in (PUSH_S, STAND_S, APPROACH_S))
    k = torch.arange(steps)
    phase, cycle = k % (push + stand + approach), k // (push + stand + approach)
    speed = torch.tensor(speeds, dtype=torch.float32)[cycle % len(speeds)]
    commands = torch.zeros(steps, 2, 3)
    commands[:, 0, 0] = torch.where(phase < push, speed, torch.where(phase >= push + stand, APPROACH_SPEED, 0.0))
    return commands


def record_log(env, commands: torch.Tensor) -> SysIdLog:
    """Step environment 0 of ``env`` (already placed, at rest) through ``commands`` [T, 2, 3] and
    log it. Every environment gets the same commands; time-outs must not occur within the log."""
    n = env.num_envs
    q, qd = [env.body_q[0].clone()], [env.body_qd[0].clone()]
    for command in commands:
        _, _, terminated, truncated, _ = env.step(command.expand(n, 2, 3))
        if bool(terminated[0] | truncated[0]):
            raise RuntimeError("the logged episode ended (fall, robot collision or time-out) before the log was complete")
        q.append(env.body_q[0].clone())
        qd.append(env.body_qd[0].clone())
    q, qd = torch.stack(q).cpu().numpy(), torch.stack(qd).cpu().numpy()
    return SysIdLog(
        dt=env.dt, substeps=env.cfg.substeps, commands=commands.cpu().numpy(),
        object_pose=q[:, 0], object_velocity=qd[:, 0], robot_pose=q[:, 1:3], robot_velocity=qd[:, 1:3],
        robot_box_friction=float(env.robot_box_friction[0]), contact=env.cfg.contact,
    )


def synthetic_log(true_mass: float, true_friction: float, duration_s: float = 5.0, seed: int = 0, solver: str = "semi_implicit") -> SysIdLog:
    """A log of the excitation made by the environment (its default solver unless ``solver``)
    with the given box mass [kg] and friction [-]. ``seed`` varies the cycles' push speeds."""
    from physics import EnvConfig, TransportEnv

    gen = torch.Generator().manual_seed(seed)
    speeds = tuple((0.8 + 0.2 * torch.rand(4, generator=gen)).tolist()) if seed else (1.0, 0.8, 1.0, 0.9)
    env = TransportEnv(EnvConfig(num_envs=1, scenario="train", solver=solver, box_mass=true_mass, box_friction=true_friction,
                                 episode_length_s=duration_s + 1.0, seed=seed))
    env.reset_to(torch.zeros(1, 3), torch.tensor([[[-0.60, 0.0, 0.0], [-2.0, 3.0, 0.0]]]), torch.tensor([[[5.0, 5.0]]]))
    return record_log(env, excitation_commands(duration_s, env.dt, speeds))


# ---------------------------------------------------------------------------- estimation
def _reference(log: SysIdLog, n: int):
    from physics.diff import Trajectory

    def rep(a):
        return torch.as_tensor(a)[None].expand(n, *a.shape)

    q = torch.cat([rep(log.object_pose)[:, :, None], rep(log.robot_pose)], 2)
    qd = torch.cat([rep(log.object_velocity)[:, :, None], rep(log.robot_velocity)], 2)
    return Trajectory(q, qd)


def planar_velocities(traj) -> torch.Tensor:
    """[N, T+1, 7]: box vx, vy [m/s], YAW_LEVER * wz [m/s]; robots' vx, vy [m/s]."""
    box = traj.object_velocity
    robots = traj.robot_velocity[..., :2].flatten(-2)
    return torch.cat([box[..., :2], YAW_LEVER * box[..., 2:], robots], -1)


def trajectory_error(traj, reference) -> torch.Tensor:
    """Sum over control steps of the squared planar-velocity errors [m^2/s^2], shape [N]."""
    return ((planar_velocities(traj) - planar_velocities(reference)) ** 2).sum((-1, -2))


def _start_state(sim, log: SysIdLog):
    """SimState [N] from the log's first entry: bodies placed as logged, landmarks parked."""
    from physics.diff import SimState
    from physics.observations import yaw_from_quat

    n = sim.num_envs
    env = sim.env
    obj = torch.as_tensor(log.object_pose[0])
    rob = torch.as_tensor(log.robot_pose[0])

    def planar(pose):  # x, y [m], yaw [rad] from position + quaternion (x, y, z, w)
        return torch.cat([pose[..., :2], yaw_from_quat(pose[..., 3:7])[..., None]], -1)

    goal = torch.full((n, env.scenario.num_landmarks, 2), 50.0)
    env.reset_to(planar(obj).expand(n, 3), planar(rob).expand(n, 2, 3), goal)
    state = SimState.from_env(env)
    state.body_q[:, 0] = obj
    state.body_q[:, 1:3] = rob
    state.body_qd[:, 0] = torch.as_tensor(log.object_velocity[0])
    state.body_qd[:, 1:3] = torch.as_tensor(log.robot_velocity[0])
    return state


def identify(
    log: SysIdLog,
    starts=DEFAULT_STARTS,
    iterations: int = 40,
    lr: float = 0.08,
    window: int = 2,
    progress: bool = True,
) -> SysIdResult:
    """Estimate box mass [kg] and box-ground friction [-] from ``log`` by gradient descent.

    ``starts``: (mass, friction) starting points, descended in parallel; the estimate is the
    iterate with the lowest trajectory error over all starts and iterations. Adam on
    (ln mass, friction / 0.1) with step ``lr`` (cosine-decayed to lr / 10); gradients truncated to
    ``window`` control steps (:meth:`physics.diff.DiffSim.backward`).
    """
    from physics.config import EnvConfig
    from physics.diff import DiffSim, rollout

    from physics.config import check_number

    check_number("iterations", iterations, 1, integer=True, hint="the descent needs at least one step")
    check_number("window", window, 1, integer=True, hint="gradients are truncated to this many control steps")
    check_number("lr", lr, 0.0, low_open=True)
    cfg = EnvConfig()
    if abs(log.dt - cfg.dt) > 1e-9 or log.substeps != cfg.substeps:
        raise ValueError(f"the log was made at dt={log.dt} s with {log.substeps} substeps; the simulator runs {cfg.dt} s with {cfg.substeps}")
    if not starts:
        raise ValueError("starts must hold at least one (mass, friction) pair")
    started = time.perf_counter()
    n = len(starts)
    sim = DiffSim(n, log.steps, scenario="train", contact=log.contact)
    start_state = _start_state(sim, log)
    reference = _reference(log, n)
    commands = torch.as_tensor(log.commands)[None].expand(n, -1, -1, -1)
    max_friction = 2.0 * log.robot_box_friction
    friction_unit = 0.1
    theta = torch.tensor([[math.log(m), f / friction_unit] for m, f in starts], dtype=torch.float32, requires_grad=True)
    opt = torch.optim.Adam([theta], lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iterations, eta_min=lr / 10)
    best_loss = torch.full((n,), math.inf)
    best_theta = theta.detach().clone()
    history, initial = [], None

    def error(traj):
        return trajectory_error(traj, reference)

    for _ in tqdm(range(iterations), desc="sysid", disable=not progress):
        mass = theta[:, 0].detach().exp()
        friction = theta[:, 1].detach() * friction_unit
        result = rollout(sim, commands, mass, friction, start_state, cost=error, window=window,
                         robot_box_friction=log.robot_box_friction)
        loss = result.cost
        initial = loss.clone() if initial is None else initial
        better = loss < best_loss
        best_loss = torch.where(better, loss, best_loss)
        best_theta[better] = theta.detach()[better]
        history.append(float(loss.min()))
        opt.zero_grad()
        theta.grad = torch.stack([result.grads["box_mass"] * mass, result.grads["box_friction"] * friction_unit], -1)
        opt.step()
        sched.step()
        with torch.no_grad():
            theta[:, 0].clamp_(math.log(MASS_RANGE[0]), math.log(MASS_RANGE[1]))
            theta[:, 1].clamp_(MIN_FRICTION / friction_unit, max_friction / friction_unit)
    k = int(best_loss.argmin())
    per_start = [
        {"start_mass": m0, "start_friction": f0, "mass": float(best_theta[i, 0].exp()), "friction": float(best_theta[i, 1] * friction_unit),
         "loss": float(best_loss[i]), "initial_loss": float(initial[i])}
        for i, (m0, f0) in enumerate(starts)
    ]
    return SysIdResult(
        mass=float(best_theta[k, 0].exp()), friction=float(best_theta[k, 1] * friction_unit), loss=float(best_loss[k]),
        initial_loss=float(initial[k]), iterations=iterations, starts=[tuple(s) for s in starts], start_results=per_start,
        loss_history=history, wall_s=time.perf_counter() - started,
    )
