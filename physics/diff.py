"""Differentiable rollouts of the transport scene: gradients through Newton with ``wp.Tape``.

A :class:`DiffSim` owns a :class:`physics.TransportEnv` built with gradient buffers and unrolls its
:meth:`~physics.TransportEnv.substep` (the environment's own physics: Newton collision detection,
contact flags and latching, the robots' locomotion kernel, the attachment kernel, the solver step)
over one Newton ``State`` per substep, so that a ``wp.Tape`` can replay the whole rollout backwards.
Gradients reach the commands, the box mass and box-ground friction (through
:func:`physics.kernels.write_box_params`, the kernel that ``set_box_params`` uses) and the initial
state. :func:`rollout` wraps this as a ``torch.autograd.Function``: costs are written in torch.

What is differentiated and what is not (SemiImplicit, penalty contacts):

- contact forces are smooth in the bodies' poses and velocities while the set of touching pairs
  stays the same (penalty springs; friction is viscous below the slip speed, see
  ``physics.scene.FRICTION_GAIN_PER_KG``, and Coulomb above it); Newton's contact points are held
  fixed in the bodies' frames within a substep (collision detection is not differentiated);
- contacts that open or close, the traction limit and the stance's torque limit are switches: the
  gradient is that of the branch taken, so finite differences across a switch disagree with it;
- in ``attached`` mode the latched relative pose is held constant (latching is an event).

Only :data:`DIFFERENTIABLE_SOLVERS` give gradients: Newton's XPBD uses its input state as scratch
(ping-pong buffers) during its position iterations, so a tape cannot replay it; forward rollouts
with XPBD work (the states at the control steps are copied as they are produced).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import torch
import warp as wp

from physics import observations
from physics.config import EnvConfig
from physics.env import TransportEnv

DIFFERENTIABLE_SOLVERS = ("semi_implicit",)
"""Newton solvers whose rollouts this module can differentiate."""


def _view(array: wp.array) -> torch.Tensor:
    """Zero-copy torch view of a Warp array (or of its gradient), outside torch's autograd."""
    return wp.to_torch(array, requires_grad=False)


class NonDifferentiableSolverError(ValueError):
    """A gradient was asked of a rollout whose solver cannot give one."""


@dataclass
class SimState:
    """Physics state of N environments from which a rollout starts.

    body_q [N, B, 7]: positions [m] and quaternions (x, y, z, w); body_qd [N, B, 6]: linear [m/s]
    and angular [rad/s] velocities, world frame (bodies per world: box, robot 0, robot 1,
    landmarks); drive: the locomotion layer's internal state, tensors [N, 2, 3]; latched [N, 2]
    (int32) and rel_pose [N, 2, 7]: attachment state (``attached`` mode).
    """

    body_q: torch.Tensor
    body_qd: torch.Tensor
    drive: tuple[torch.Tensor, ...]
    latched: torch.Tensor
    rel_pose: torch.Tensor

    @classmethod
    def from_env(cls, env: TransportEnv) -> "SimState":
        """Snapshot (copies) of ``env``'s current physics state."""
        n = env.num_envs
        return cls(
            body_q=env.body_q.clone(),
            body_qd=env.body_qd.clone(),
            drive=tuple(_view(a).view(n, 2, -1).clone() for a in env.robot_model.drive),
            latched=env._latched_t.clone(),
            rel_pose=_view(env._rel_pose).view(n, 2, 7).clone(),
        )

    def to(self, device) -> "SimState":
        """This state's tensors on ``device``."""
        return SimState(self.body_q.to(device), self.body_qd.to(device), tuple(t.to(device) for t in self.drive),
                        self.latched.to(device), self.rel_pose.to(device))


@dataclass
class Trajectory:
    """States at the control steps 0..T of a rollout: body_q [N, T+1, B, 7], body_qd [N, T+1, B, 6]."""

    body_q: torch.Tensor
    body_qd: torch.Tensor

    @property
    def object_pose(self) -> torch.Tensor:
        """Box (x, y [m], yaw [rad]), shape [N, T+1, 3]."""
        q = self.body_q[:, :, 0]
        return torch.cat([q[..., :2], observations.yaw_from_quat(q[..., 3:7])[..., None]], -1)

    @property
    def object_velocity(self) -> torch.Tensor:
        """Box (vx, vy [m/s] world, wz [rad/s]), shape [N, T+1, 3]."""
        qd = self.body_qd[:, :, 0]
        return torch.stack([qd[..., 0], qd[..., 1], qd[..., 5]], -1)

    @property
    def robot_pose(self) -> torch.Tensor:
        """Robots (x, y [m], yaw [rad]), shape [N, T+1, 2, 3]."""
        q = self.body_q[:, :, 1:3]
        return torch.cat([q[..., :2], observations.yaw_from_quat(q[..., 3:7])[..., None]], -1)

    @property
    def robot_velocity(self) -> torch.Tensor:
        """Robots (vx, vy [m/s] world, wz [rad/s]), shape [N, T+1, 2, 3]."""
        qd = self.body_qd[:, :, 1:3]
        return torch.stack([qd[..., 0], qd[..., 1], qd[..., 5]], -1)


@dataclass
class RolloutResult:
    """``trajectory``; with a cost: ``cost`` [N] and ``grads`` (torch tensors, detached):
    ``commands`` [N, T, 2, 3], ``box_mass`` [N], ``box_friction`` [N], ``body_q`` [N, B, 7] and
    ``body_qd`` [N, B, 6] (of the initial state)."""

    trajectory: Trajectory
    cost: torch.Tensor | None = None
    grads: dict[str, torch.Tensor] | None = None


class DiffSim:
    """Buffers for differentiable rollouts of up to ``max_steps`` control steps of ``num_envs`` envs.

    The scene is the environment's (``scenario`` sets the landmarks, ``contact`` the contact mode);
    landmark positions come with the initial state. One DiffSim runs one rollout at a time: a
    rollout's gradient must be taken before the next rollout starts.
    """

    def __init__(
        self,
        num_envs: int,
        max_steps: int,
        scenario: str = "train",
        contact: str = "free",
        solver: str = "semi_implicit",
        device: str = "cpu",
        robot: str = "base",
    ):
        if not isinstance(max_steps, int) or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        cfg = EnvConfig(
            num_envs=num_envs, device=device, scenario=scenario, contact=contact, solver=solver, robot=robot,
            cuda_graph=False, check_nan=False,
        )
        self.differentiable = solver in DIFFERENTIABLE_SOLVERS
        self.env = env = TransportEnv(cfg, requires_grad=self.differentiable)
        self.num_envs, self.max_steps, self.substeps = num_envs, max_steps, cfg.substeps
        self.dt = env.dt
        self.bodies_per_world = env.layout.bodies_per_world
        grad = self.differentiable
        count = max_steps * cfg.substeps
        self.states = [env.model.state(requires_grad=grad) for _ in range(count + 1)]
        # one Contacts per detection; the substeps after it (EnvConfig.collision_interval) share its
        self.contacts = []
        for i in range(count):
            self.contacts.append(env.collision.contacts() if cfg.detects_at(i % cfg.substeps) else self.contacts[-1])
        self.drive = [env.robot_model.new_drive_state(num_envs * 2, device, requires_grad=grad) for _ in range(count + 1)]
        attached = contact == "attached"
        self.latched = [wp.zeros(num_envs * 2, dtype=wp.int32, device=device) for _ in range(count + 1)] if attached else None
        self.commands = wp.zeros((max_steps, num_envs * 2), dtype=wp.vec3, device=device, requires_grad=grad)
        self.box_mass = wp.zeros(num_envs, dtype=float, device=device, requires_grad=grad)
        self.box_friction = wp.zeros(num_envs, dtype=float, device=device, requires_grad=grad)
        self.robot_box_friction = wp.zeros(num_envs, dtype=float, device=device)
        self._tapes: list[tuple[int, int, wp.Tape]] = []
        self._steps = 0
        self._snapshots: dict[int, tuple[torch.Tensor, torch.Tensor]] = {}
        self.generation = 0  # counts rollouts; a backward for an older one is refused

    # ------------------------------------------------------------------ forward
    def load(self, commands: torch.Tensor, box_mass: torch.Tensor, box_friction: torch.Tensor, start: SimState,
             robot_box_friction: float | torch.Tensor = 0.5) -> None:
        """Copy a rollout's inputs into the Warp buffers (commands [N, T, 2, 3] already clipped)."""
        n, steps = commands.shape[:2]
        to = _view  # short alias: every line below copies into a Warp buffer
        to(self.commands)[:steps].copy_(commands.detach().transpose(0, 1).reshape(steps, n * 2, 3))
        to(self.box_mass).copy_(box_mass.detach())
        to(self.box_friction).copy_(box_friction.detach())
        to(self.robot_box_friction).copy_(torch.as_tensor(robot_box_friction, dtype=torch.float32).expand(n))
        s0 = self.states[0]
        to(s0.body_q).view(n, -1, 7).copy_(start.body_q.detach())
        to(s0.body_qd).view(n, -1, 6).copy_(start.body_qd.detach())
        for array, value in zip(self.drive[0], start.drive):
            to(array).view(n, 2, -1).copy_(value)
        if self.latched is not None:
            to(self.latched[0]).view(n, 2).copy_(start.latched)
            to(self.env._rel_pose).view(n, 2, 7).copy_(start.rel_pose)
        self._steps = steps

    def forward(self, requires_grad: bool, window: int | None = None) -> None:
        """Run the loaded rollout; record it on ``wp.Tape`` s when ``requires_grad``, one per
        ``window`` control steps (None: one tape, the exact gradient; see :meth:`backward`)."""
        if requires_grad and not self.differentiable:
            raise NonDifferentiableSolverError(
                f"solver {self.env.cfg.solver!r} cannot give gradients; differentiable solvers: {', '.join(DIFFERENTIABLE_SOLVERS)}"
            )
        if window is not None and (not isinstance(window, int) or window < 1):
            raise ValueError(f"window must be a positive integer number of control steps or None, got {window!r}")
        self.generation += 1
        self._tapes = []
        self._snapshots = {}
        window = window or self._steps
        for first in range(0, self._steps, window):
            last = min(first + window, self._steps)
            if not requires_grad:
                self._run(first, last)
                continue
            tape = wp.Tape()
            with tape:
                self._run(first, last)
            self._tapes.append((first, last, tape))

    def _run(self, first: int, last: int) -> None:
        """Control steps [first, last); the box parameters are (re)written first so that each
        tape carries their gradient."""
        env, s = self.env, self.substeps
        env.write_box_params(self.box_mass, self.box_friction, self.robot_box_friction)
        if not self.differentiable and first == 0:
            self._snapshots[0] = self._control_state(0)
        for t in range(first, last):
            env._flags.zero_()  # contact flags accumulate over one control period, as in env.simulate
            for k in range(s):
                i = t * s + k
                latched = None
                if self.latched is not None:
                    wp.copy(self.latched[i + 1], self.latched[i])
                    latched = self.latched[i + 1]
                env.substep(self.states[i], self.states[i + 1], self.commands[t], self.contacts[i],
                            self.drive[i], self.drive[i + 1], latched, detect=env.cfg.detects_at(k))
            if not self.differentiable:  # the next substep may overwrite its input state (XPBD)
                self._snapshots[t + 1] = self._control_state(t + 1)
    def _control_state(self, t: int) -> tuple[torch.Tensor, torch.Tensor]:
        st, n = self.states[t * self.substeps], self.num_envs
        return _view(st.body_q).view(n, -1, 7).clone(), _view(st.body_qd).view(n, -1, 6).clone()

    def trajectory(self) -> Trajectory:
        """States at the control steps of the last rollout (copies)."""
        states = [self._snapshots[t] if t in self._snapshots else self._control_state(t) for t in range(self._steps + 1)]
        return Trajectory(torch.stack([q for q, _ in states], 1), torch.stack([qd for _, qd in states], 1))

    # ------------------------------------------------------------------ backward
    def backward(self, grad_q: torch.Tensor, grad_qd: torch.Tensor, generation: int) -> dict[str, torch.Tensor]:
        """Gradients of a scalar whose gradients w.r.t. the trajectory's body_q [N, T+1, B, 7] and
        body_qd [N, T+1, B, 6] are given.

        With windows (``forward(window=K)``) the adjoint is cut at window boundaries (truncated
        back-propagation): each window contributes the gradient of its own states' terms with its
        start state held fixed, and the initial-state gradient comes from the first window only.
        Over a dissipative, chattering contact (where the exact gradient of a long rollout grows
        without bound) this keeps the gradient's sign and scale informative.
        """
        if not self._tapes or generation != self.generation:
            raise RuntimeError("this rollout's tape is gone: a DiffSim keeps only its latest rollout, run with requires_grad")
        n, s, steps = self.num_envs, self.substeps, self._steps
        to = _view
        device = grad_q.device
        commands = torch.zeros(steps, n, 2, 3, device=device)
        mass, friction = torch.zeros(n, device=device), torch.zeros(n, device=device)
        s0 = self.states[0]
        for first, last, tape in reversed(self._tapes):
            for t in range(first + 1, last + 1):  # a window's seeds: the states it produced
                st = self.states[t * s]
                to(st.body_q.grad).view(n, -1, 7).add_(grad_q[:, t])
                to(st.body_qd.grad).view(n, -1, 6).add_(grad_qd[:, t])
            tape.backward()
            commands[first:last] = to(self.commands.grad)[first:last].view(-1, n, 2, 3)
            mass += to(self.box_mass.grad)
            friction += to(self.box_friction.grad)
            if first == 0:
                body_q = to(s0.body_q.grad).view(n, -1, 7) + grad_q[:, 0]
                body_qd = to(s0.body_qd.grad).view(n, -1, 6) + grad_qd[:, 0]
            tape.zero()  # also cuts the adjoint at the window's start state
        self._tapes = []
        return {"commands": commands.transpose(0, 1).contiguous(), "box_mass": mass, "box_friction": friction,
                "body_q": body_q, "body_qd": body_qd}


class _Rollout(torch.autograd.Function):
    """torch view of a DiffSim rollout: (commands, mass, friction, body_q0, body_qd0) -> trajectory."""

    @staticmethod
    def forward(ctx, sim: DiffSim, start: SimState, robot_box_friction, requires_grad: bool, window,
                commands, box_mass, box_friction, body_q0, body_qd0):
        start = SimState(body_q0, body_qd0, start.drive, start.latched, start.rel_pose)
        sim.load(commands, box_mass, box_friction, start, robot_box_friction)
        sim.forward(requires_grad, window)
        ctx.sim, ctx.generation = sim, sim.generation
        traj = sim.trajectory()
        return traj.body_q, traj.body_qd

    @staticmethod
    def backward(ctx, grad_q, grad_qd):
        g = ctx.sim.backward(grad_q, grad_qd, ctx.generation)
        return None, None, None, None, None, g["commands"], g["box_mass"], g["box_friction"], g["body_q"], g["body_qd"]


def clip_commands(commands: torch.Tensor, limit: torch.Tensor) -> torch.Tensor:
    """Commands [..., 3] clipped to the symmetric limits [3], as ``TransportEnv.step`` clips actions."""
    return torch.maximum(torch.minimum(commands, limit), -limit)


def rollout(
    sim: DiffSim,
    commands: torch.Tensor,
    box_mass,
    box_friction,
    start: SimState,
    cost: Callable[[Trajectory], torch.Tensor] | None = None,
    requires_grad: bool = True,
    robot_box_friction=0.5,
    window: int | None = None,
) -> RolloutResult:
    """Roll the scene out from ``start`` under ``commands`` [N, T, 2, 3] (vx, vy [m/s] base frame,
    wz [rad/s] per robot and control step; clipped to the command limits as the environment does)
    with box mass [kg] and box-ground friction [-] (scalars or [N]).

    Without ``cost`` the returned trajectory is part of torch's autograd graph (when
    ``requires_grad``): any torch loss of it can be back-propagated into the inputs. With ``cost``
    (a function of the :class:`Trajectory` returning [N], one independent cost per environment)
    the result also holds ``cost`` and its ``grads`` w.r.t. commands, mass, friction and the
    initial body_q / body_qd. ``window`` (control steps) truncates the back-propagation, see
    :meth:`DiffSim.backward`; None gives the exact gradient. Raises
    :class:`NonDifferentiableSolverError` when a gradient is asked of a solver that cannot give one.
    """
    n = sim.num_envs
    if commands.dim() != 4 or commands.shape[0] != n or commands.shape[2:] != (2, 3) or not 1 <= commands.shape[1] <= sim.max_steps:
        raise ValueError(f"commands must have shape [{n}, T, 2, 3] with 1 <= T <= {sim.max_steps}, got {list(commands.shape)}")
    if requires_grad and not sim.differentiable:
        raise NonDifferentiableSolverError(
            f"solver {sim.env.cfg.solver!r} cannot give gradients; differentiable solvers: {', '.join(DIFFERENTIABLE_SOLVERS)} "
            "(or pass requires_grad=False for a forward rollout)"
        )
    mass = _per_env(box_mass, n, "box_mass", commands.device)
    friction = _per_env(box_friction, n, "box_friction", commands.device)
    if not bool((mass.detach() > 0).all()) or not bool((friction.detach() >= 0).all()):
        raise ValueError("box_mass must be positive and box_friction non-negative")
    inputs = [commands, mass, friction, start.body_q, start.body_qd]
    with_grads = cost is not None and requires_grad
    if with_grads:
        inputs = [t.detach().requires_grad_(True) for t in inputs]
    with torch.set_grad_enabled(requires_grad):
        clipped = clip_commands(inputs[0], sim.env.action_limit)
        body_q, body_qd = _Rollout.apply(sim, start, robot_box_friction, requires_grad, window, clipped, *inputs[1:])
        traj = Trajectory(body_q, body_qd)
        if cost is None:
            return RolloutResult(traj)
        value = cost(traj)
        if not with_grads:
            return RolloutResult(Trajectory(body_q.detach(), body_qd.detach()), value.detach())
        grads = torch.autograd.grad(value.sum(), inputs, allow_unused=True)
    names = ("commands", "box_mass", "box_friction", "body_q", "body_qd")
    grads = {k: (torch.zeros_like(x) if g is None else g) for k, g, x in zip(names, grads, inputs)}
    return RolloutResult(Trajectory(body_q.detach(), body_qd.detach()), value.detach(), grads)


def _per_env(value, n: int, name: str, device) -> torch.Tensor:
    t = torch.as_tensor(value, dtype=torch.float32, device=device)
    if t.dim() > 1 or (t.dim() == 1 and t.shape[0] != n):
        raise ValueError(f"{name} must be a scalar or have shape [{n}], got {list(t.shape)}")
    if not bool(torch.isfinite(t.detach()).all()):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return t.expand(n)


def bench_gradient(num_envs: int = 4, steps: int = 50, repeats: int = 3, device: str = "cpu", window: int | None = None) -> dict:
    """Cost of a gradient (taped forward + backward) relative to a plain forward rollout.

    ``num_envs`` environments, robot 0 pushing the box, ``steps`` control steps; each timing is
    the median of ``repeats`` rollouts after one warm-up. Also times the environment's own
    ``simulate`` (double-buffered, no tape) over the same steps. Returns a JSON-ready dict.
    """
    import statistics
    import time
    from datetime import datetime, timezone

    from physics.bench import _sync, device_name

    # eager like the taped rollout (no graph on either device), so the ratio compares the same launches
    env = TransportEnv(EnvConfig(num_envs=num_envs, device=device, scenario="train", cuda_graph=False, cpu_graph=False))
    env.reset_to(torch.zeros(num_envs, 3, device=device), torch.tensor([[[-0.6, 0.0, 0.0], [0.0, 3.0, 0.0]]], device=device).expand(num_envs, 2, 3),
                 torch.full((num_envs, 1, 2), 5.0, device=device))
    start = SimState.from_env(env)
    sim = DiffSim(num_envs, steps, device=device)
    commands = torch.zeros(num_envs, steps, 2, 3, device=device)
    commands[:, :, 0, 0] = 0.5

    def cost(traj):
        return traj.object_pose[:, -1, 0]

    def timed(fn) -> float:
        fn()
        walls = []
        for _ in range(repeats):
            _sync(device)
            t0 = time.perf_counter()
            fn()
            _sync(device)
            walls.append(time.perf_counter() - t0)
        return statistics.median(walls)

    def env_forward():
        env._commands_t.copy_(commands[:, 0])
        for _ in range(steps):
            env.simulate()

    forward = timed(lambda: rollout(sim, commands, 11.0, 0.5, start, requires_grad=False))
    taped = timed(lambda: rollout(sim, commands, 11.0, 0.5, start, requires_grad=True))
    gradient = timed(lambda: rollout(sim, commands, 11.0, 0.5, start, cost=cost, window=window))
    env_wall = timed(env_forward)
    return {
        "forward_s": forward,
        "taped_forward_s": taped,
        "forward_backward_s": gradient,
        "env_simulate_s": env_wall,
        "gradient_over_forward": gradient / forward,
        "gradient_over_env_simulate": gradient / env_wall,
        "num_envs": num_envs,
        "steps": steps,
        "substeps": sim.substeps,
        "window": window,
        "device": device,
        "device_name": device_name(device),
        "date": datetime.now(timezone.utc).strftime("%Y-%m-%d"),
    }
