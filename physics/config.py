"""Environment configuration: one dataclass, validated on construction.

Every field's docstring is its documentation (and the CLI's help text where a command exposes it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

SCENARIOS = ("train", "one_goal", "two_goal")
"""Built-in initial-state distributions (see :mod:`physics.scenarios`)."""

CONTACT_MODES = ("free", "attached")
"""``free``: the box is pushed only through contact. ``attached``: a robot that touches the box is
rigidly joined to it at that relative pose for the rest of the episode (rigid-contact assumption)."""

SOLVERS = ("semi_implicit", "xpbd")
"""Newton solvers that the scene supports; ``semi_implicit`` is the default (see README, "Solver choice")."""

MUJOCO_BACKENDS = ("auto", "c", "warp")
"""MuJoCo backends of ``robot='legged'`` (``EnvConfig.mujoco``)."""
MUJOCO_SOLVERS = ("newton", "cg")
"""MuJoCo constraint solvers of ``robot='legged'`` (``EnvConfig.mujoco_solver``)."""
MUJOCO_JACOBIANS = ("auto", "dense", "sparse")
"""MuJoCo constraint Jacobian layouts of ``robot='legged'`` (``EnvConfig.mujoco_jacobian``)."""
MUJOCO_INTEGRATORS = ("euler", "implicitfast")
"""MuJoCo integrators of ``robot='legged'`` (``EnvConfig.mujoco_integrator``)."""


AUTO_CONTACTS_PER_WORLD = 16
"""Rigid-contact slots per environment of ``EnvConfig.contacts_per_world = 0`` (see there)."""
AUTO_CONTACT_SPARE = 256
"""Spare slots of the automatic contact capacity, for the busiest worlds of a small batch."""


def check_choice(name: str, value: str, valid) -> None:
    """Raise ``ValueError`` naming the valid choices when ``value`` is not one of ``valid``."""
    if value not in valid:
        raise ValueError(f"unknown {name} {value!r}; valid choices: {', '.join(valid)}")


def check_number(name: str, value, low: float | None = None, high: float | None = None, *, low_open: bool = False,
                 high_open: bool = False, integer: bool = False, hint: str = "") -> None:
    """Raise ``ValueError`` ``"<name> must be <range>, got <value>[; <hint>]"`` unless ``value`` is a
    finite number (an integer if ``integer``) in the range from ``low`` to ``high`` (either may be
    None: unbounded; ``*_open``: the bound itself is excluded)."""
    kind = "an integer" if integer else "a finite number"
    if low is not None and high is not None:
        what = f"{kind} in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    elif low is not None:
        what = f"{kind} {'>' if low_open else '>='} {low:g}"
    elif high is not None:
        what = f"{kind} {'<' if high_open else '<='} {high:g}"
    else:
        what = kind
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and integer:
        ok = float(value).is_integer()
    if ok and low is not None:
        ok = value > low if low_open else value >= low
    if ok and high is not None:
        ok = value < high if high_open else value <= high
    if not ok:
        raise ValueError(f"{name} must be {what}, got {value!r}" + (f"; {hint}" if hint else ""))


def available_devices() -> list[str]:
    """The devices :func:`check_device` accepts on this machine: ``cpu``, then ``cuda:0`` ... (torch's count)."""
    import torch

    count = torch.cuda.device_count() if torch.cuda.is_available() else 0
    return ["cpu"] + [f"cuda:{i}" for i in range(count)]


def check_device(value, name: str = "device", hint: str = "use --device cpu") -> str:
    """Return ``value`` if it names a device of this machine: ``cpu``, ``cuda`` (a GPU must exist) or
    ``cuda:N`` with N below the number of CUDA GPUs; else raise ``ValueError`` naming the value, the
    available devices and ``hint`` (what to do)."""
    available = available_devices()
    gpus = len(available) - 1
    text = value if isinstance(value, str) else None
    ok = text == "cpu"
    if text is not None and (text == "cuda" or text.startswith("cuda:")):
        index = "0" if text == "cuda" else text[5:]
        ok = index.isdigit() and int(index) < gpus and str(int(index)) == index
    if not ok:
        have = f"{gpus} CUDA GPU{'s' if gpus != 1 else ''}" if gpus else "no CUDA GPU"
        raise ValueError(f"{name} must be cpu{', cuda or cuda:N with N < ' + str(gpus) if gpus else ''} "
                         f"(this machine has {have}; available: {', '.join(available)}), got {value!r}; {hint}")
    return value


def _positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")


@dataclass
class EnvConfig:
    """Configuration of :class:`physics.TransportEnv`."""

    num_envs: int = 1024
    """Number of parallel environments (one Newton world each)."""
    device: str = "cpu"
    """Warp/torch device: ``cpu`` or ``cuda:0``."""
    scenario: str = "train"
    """Initial-state distribution: one of ``physics.config.SCENARIOS`` or a scenario registered with
    :func:`physics.scenarios.register_scenario`."""
    contact: str = "free"
    """Robot-box contact mode: ``free`` or ``attached``."""
    robot: str = "base"
    """Robot fidelity level (see :mod:`physics.robots`)."""
    solver: str = "semi_implicit"
    """Newton solver: ``semi_implicit`` (default, chosen by measurement) or ``xpbd``."""
    mujoco: str = "auto"
    """MuJoCo behind Newton's SolverMuJoCo for ``robot='legged'``: ``auto`` (MuJoCo's C library on
    the CPU, MuJoCo Warp on CUDA, each the faster there), ``c`` (CPU only) or ``warp`` (MuJoCo Warp
    on any device: on the CPU it runs the GPU path's code, about 20x slower)."""
    mujoco_iterations: int = 0
    """MuJoCo's constraint-solver iterations per physics step for ``robot='legged'`` (``opt.iterations``);
    0: MuJoCo's default (100). MuJoCo Warp iterates until every world has converged or the cap, so
    the slowest of thousands of worlds sets the cost of all."""
    mujoco_ls_iterations: int = 0
    """MuJoCo's line-search iterations per solver iteration (``opt.ls_iterations``); 0: MuJoCo's default (50)."""
    mujoco_solver: str = "newton"
    """MuJoCo's constraint solver for ``robot='legged'`` (``opt.solver``): ``newton`` (MuJoCo's default:
    Newton's method, a Cholesky factorisation of the constraint Hessian per iteration) or ``cg``
    (conjugate gradient: cheaper iterations, more of them)."""
    mujoco_jacobian: str = "auto"
    """MuJoCo's constraint Jacobian layout for ``robot='legged'`` (``opt.jacobian``): ``auto``
    (MuJoCo's default: dense below its size threshold, sparse above), ``dense`` or ``sparse``."""
    mujoco_integrator: str = "euler"
    """MuJoCo's integrator for ``robot='legged'`` (``opt.integrator``): ``euler`` (MuJoCo's
    semi-implicit Euler, implicit in joint damping) or ``implicitfast`` (Newton's default: implicit
    in the velocity derivatives of the passive and actuator forces). The legged model's only
    velocity-dependent force is joint damping (no actuators, tendons, springs or fluid forces: the
    torques are computed by the locomotion controller), so both integrate the same equations and
    differ only in rounding; ``euler`` skips the derivative pass and is 2.2 % faster on MuJoCo Warp
    (H200, 16,384 environments, 2026-12-23; docs/performance.md). ``implicitfast`` until 2026-12-23."""
    locomotion: str = "trot"
    """Locomotion controller of ``robot='legged'``: ``trot`` (the model-based trot,
    :func:`physics.legged.trot_controller`), ``learned`` (the shipped learned policy,
    :data:`physics.locomotion_policy.SHIPPED_POLICIES`) or the path of a learned policy's ``policy.npz``
    (``colf-mb train-locomotion``; run by :mod:`physics.locomotion_policy`). ``base`` takes ``trot`` only."""
    command_shaping: str = "none"
    """How a ``base`` robot's command reaches its drive: ``none`` (clipped to the action limits and
    tracked with the drive's time constant) or ``trot`` (first the legged trot's command shaping:
    scaled onto its envelope (vx, vy, wz) = (0.8 m/s, 0.3 m/s, 0.8 rad/s), a 0.15 s first-order
    filter, rate bounds 2 m/s^2 and 4 rad/s^2; :class:`physics.legged.LeggedRobotParams`), so that a
    policy trained on ``base`` meets the legged robots' command response. ``robot='legged'`` has the
    trot itself: leave it at ``none`` there."""
    base_load_compensation: bool = True
    """Whether a ``base`` robot's drive cancels its load observer's estimate, keeping the commanded speed
    under a push up to the traction limit (True, the default model), or lets a push slow it as
    a force-per-velocity-error drive (False: the applied force is m (v_cmd - v) / tau, as the legged
    trot's stance force grows with its velocity error). The estimate is computed either way (the
    force-feedback follower's sensor). ``robot='legged'``: leave it at True."""
    leader_rob_weight: float = 2.5
    """Weight w_0 of the leader's robot-object reward r_rob (:mod:`physics.rewards`); the paper's 2.5."""
    follower_rob_weight: float = 3.0
    """Weight w_1 of the follower's robot-object reward r_rob (:mod:`physics.rewards`); the paper's 3.0."""
    box_mass: float = 11.0
    """Box mass [kg]."""
    box_friction: float = 0.5
    """Box-ground Coulomb friction coefficient [-]."""
    robot_box_friction: float = 0.5
    """Robot-box Coulomb friction coefficient [-]."""
    episode_length_s: float = 20.0
    """Time-out [s]; episodes that reach it are truncated, not terminated."""
    control_hz: float = 50.0
    """Control (environment step) rate [Hz]."""
    substeps: int = 4
    """Physics substeps per control step."""
    collision_interval: int = 4
    """Substeps per Newton collision detection, from 1 (every substep) to ``substeps`` (once per
    control step, the default). The contacts found at a detection (body-frame points, normals,
    margins) serve the following substeps of the interval, whose solver steps recompute each
    contact's depth and velocity from the moved bodies; PhysX likewise generates contacts once per
    step for all its substeps. Sound while shapes approach each other by less than their pair's
    contact gap (``physics.scene.CONTACT_GAP``) in one interval: planar approach is at most about
    4 cm in 20 ms here (robots and box at 1 m/s) against gaps of 6-20 cm between moving shapes, and
    a standing robot's envelope (3 cm gap to the ground) moves vertically only on its stiff stance
    spring, so no contact starts undetected. Contact flags and attachment latching are evaluated at detections. Collision
    detection was about two thirds of the GPU step (README, Performance); once per step instead of
    every substep moved a pushed box's trajectory by at most 4 mm over 1.5 s (tests)."""
    contacts_per_world: int = 0
    """Slots of Newton's rigid-contact buffer per environment; 0 (auto): ``AUTO_CONTACTS_PER_WORLD``
    per environment plus ``AUTO_CONTACT_SPARE`` slots in all. The buffer is shared by all
    environments, so it must hold their total, not each one's peak. A world holds 4 contacts at rest
    (box-ground) and about 14 while both robots push (each touching robot adds 4 with the box);
    Newton's own estimate from the shape pairs is 30 per world for ``train`` and 75 for
    ``two_goal``, and each solver substep runs one thread per slot, used or not. A detection that
    finds more contacts than the buffer holds drops the rest, and the next health check
    (``check_nan``) raises with the count found."""
    fall_tilt_rad: float = 0.8
    """A robot whose up axis tilts beyond this angle [rad] from vertical has fallen (terminates)."""
    cuda_graph: bool = True
    """On CUDA, capture the whole step (physics substeps, observations, rewards, masked resets) in one
    CUDA graph at the first step and replay it from then on."""
    cpu_graph: bool = True
    """On the CPU, record one control period of physics (the substeps' Warp launches and memsets) in a
    Warp CPU graph at the second step and replay it from then on: the same kernels on the same
    buffers, bit for bit the eager result, without Python's per-launch argument packing (64
    environments, AMD EPYC: 2.0 -> 0.2 ms per control period). Needs warp-lang 1.20+."""
    deterministic: bool = False
    """Run-to-run deterministic contact and solver atomics on the GPU (Warp's deterministic mode; slower;
    on CUDA it needs ``cuda_graph=False``). The CPU is deterministic either way."""
    check_nan: bool = True
    """Check actions and the physics state for NaN/inf (one host sync per check): every step, or with
    the CUDA-graph step every ``nan_check_interval`` steps."""
    nan_check_interval: int = 50
    """Steps between NaN checks of the CUDA-graph step (non-finite actions are replaced by zero
    commands inside the graph, so they never reach the state; the check reports them)."""
    seed: int = 0
    """Seed of the initial-state sampler."""

    def __post_init__(self) -> None:
        if not isinstance(self.num_envs, int) or self.num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {self.num_envs!r}")
        if not isinstance(self.nan_check_interval, int) or self.nan_check_interval < 1:
            raise ValueError(f"nan_check_interval must be a positive integer, got {self.nan_check_interval!r}")
        if not isinstance(self.substeps, int) or self.substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {self.substeps!r}")
        if not isinstance(self.contacts_per_world, int) or self.contacts_per_world < 0:
            raise ValueError(f"contacts_per_world must be a non-negative integer (0: automatic), got {self.contacts_per_world!r}")
        for name in ("mujoco_iterations", "mujoco_ls_iterations"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 0:
                raise ValueError(f"{name} must be a non-negative integer (0: MuJoCo's default), got {value!r}")
        if not isinstance(self.collision_interval, int) or not 1 <= self.collision_interval <= self.substeps:
            raise ValueError(f"collision_interval must be an integer from 1 to substeps={self.substeps}, got {self.collision_interval!r}")
        from physics.robots import COMMAND_SHAPINGS, ROBOT_MODELS
        from physics.scenarios import get_scenario

        get_scenario(self.scenario)  # "unknown scenario ...; valid choices: ..." otherwise
        check_choice("contact mode", self.contact, CONTACT_MODES)
        check_choice("robot model", self.robot, tuple(ROBOT_MODELS))
        check_choice("solver", self.solver, SOLVERS)
        check_choice("MuJoCo backend", self.mujoco, MUJOCO_BACKENDS)
        if not isinstance(self.locomotion, str) or not self.locomotion:
            raise ValueError(f"locomotion must be 'trot', 'learned' or the path of a policy.npz, got {self.locomotion!r}")
        if self.locomotion != "trot" and self.robot != "legged":
            raise ValueError(f"locomotion={self.locomotion!r} needs robot='legged' (robot={self.robot!r} has no legs); "
                             "leave locomotion at 'trot'")
        check_choice("command shaping", self.command_shaping, COMMAND_SHAPINGS)
        if self.command_shaping != "none" and self.robot != "base":
            raise ValueError(f"command_shaping={self.command_shaping!r} gives robot='base' the legged trot's command response; "
                             f"robot={self.robot!r} has the trot itself (leave command_shaping at 'none')")
        if not isinstance(self.base_load_compensation, bool):
            raise ValueError(f"base_load_compensation must be True or False, got {self.base_load_compensation!r}")
        if not self.base_load_compensation and self.robot != "base":
            raise ValueError(f"base_load_compensation=False sets the drive of robot='base'; robot={self.robot!r} walks on its "
                             "own legs (leave it at True)")
        if (self.mujoco_iterations or self.mujoco_ls_iterations) and self.robot != "legged":
            raise ValueError(f"mujoco_iterations / mujoco_ls_iterations set the MuJoCo solver of robot='legged'; robot={self.robot!r} "
                             "runs on Newton's own solver (leave them at 0)")
        check_choice("MuJoCo solver", self.mujoco_solver, MUJOCO_SOLVERS)
        check_choice("MuJoCo Jacobian", self.mujoco_jacobian, MUJOCO_JACOBIANS)
        check_choice("MuJoCo integrator", self.mujoco_integrator, MUJOCO_INTEGRATORS)
        legged_only = {f.name: f.default for f in fields(self) if f.name in ("mujoco_solver", "mujoco_jacobian", "mujoco_integrator")}
        if self.robot != "legged" and any(getattr(self, name) != default for name, default in legged_only.items()):
            raise ValueError(" / ".join(f"{name}={getattr(self, name)!r}" for name in legged_only) + " set the MuJoCo solver of "
                             f"robot='legged'; robot={self.robot!r} runs on Newton's own solver (leave them at "
                             + " / ".join(repr(default) for default in legged_only.values()) + ")")
        if self.mujoco == "c" and self.device.startswith("cuda"):
            raise ValueError(f"mujoco='c' runs on the CPU only, got device={self.device!r}; use mujoco='warp' or 'auto' on CUDA")
        for name in ("box_mass", "episode_length_s", "control_hz", "fall_tilt_rad"):
            _positive(name, getattr(self, name))
        for name in ("leader_rob_weight", "follower_rob_weight"):
            check_number(name, getattr(self, name), 0.0, hint="the paper's weights are 2.5 (leader) and 3.0 (follower)")
        for name in ("box_friction", "robot_box_friction"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a non-negative finite number, got {value!r}")
        check_number("fall_tilt_rad", self.fall_tilt_rad, 0.0, math.pi, low_open=True)
        check_device(self.device, hint="use device='cpu' (CLI: --device cpu)")
        if self.episode_length_s * self.control_hz < 1.0 - 1e-9:
            raise ValueError(f"episode_length_s must be at least one control step ({1.0 / self.control_hz:g} s at "
                             f"control_hz={self.control_hz:g}), got {self.episode_length_s!r}; use a longer episode")
        if self.deterministic and self.cuda_graph and self.device.startswith("cuda"):
            # Measured on an H200 (Warp 1.19, Newton 1.8): the deterministic contact path releases
            # sort scratch memory while the stream is capturing (CUDA error 900), which invalidates the graph.
            raise ValueError("deterministic=True cannot be captured in a CUDA graph on this Warp/Newton; set cuda_graph=False")

    @property
    def contact_capacity(self) -> int:
        """Slots of the rigid-contact buffer for all environments (see ``contacts_per_world``)."""
        if self.contacts_per_world:
            return self.num_envs * self.contacts_per_world
        return self.num_envs * AUTO_CONTACTS_PER_WORLD + AUTO_CONTACT_SPARE

    def detects_at(self, substep: int) -> bool:
        """Whether substep ``substep`` (0 to substeps - 1) of a control step runs collision detection
        (see ``collision_interval``)."""
        return substep % self.collision_interval == 0

    @property
    def dt(self) -> float:
        """Control period [s]."""
        return 1.0 / self.control_hz

    @property
    def max_episode_steps(self) -> int:
        return int(round(self.episode_length_s * self.control_hz))

    def to_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}
