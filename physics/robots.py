"""Robot models behind one interface.

A robot model adds its bodies and shapes to the per-world :class:`newton.ModelBuilder` and turns
the velocity command (vx, vy in the base frame [m/s], wz [rad/s]) into forces on its bodies each
physics substep. ``EnvConfig.robot`` picks the model from :data:`ROBOT_MODELS`.

``base``: the robot is one rigid floating body with a force-law locomotion layer (below).
``legged``: a Go1-class quadruped with 12 actuated joints that walks on its own feet under a
model-based trot controller (:mod:`physics.legged`; its scene and solver, Newton's SolverMuJoCo,
are in :mod:`physics.legged_env`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import newton
import warp as wp

from physics import kernels
from physics.footprint import RobotFootprint

GRAVITY = 9.81
"""Gravitational acceleration [m/s^2] (Newton's default, -z)."""

COMMAND_SHAPINGS = ("none", "trot")
"""How a ``base`` robot's command reaches its drive (``EnvConfig.command_shaping``)."""


@dataclass(frozen=True)
class BaseRobotParams(RobotFootprint):
    """Constants of the single-body quadruped, with their sources (footprint and command limits:
    :class:`RobotFootprint`)."""

    mass: float = 12.0
    """[kg] Unitree Go1 datasheet: 12 kg with battery."""
    stance_height: float = 0.30
    """[m] trunk centre above the ground while standing (Go1 nominal base height ~0.28-0.32 m)."""
    envelope_bottom: float = 0.05
    """[m] lowest point of the collision envelope above the ground while standing; the feet are
    not collision shapes, so the standing robot never rubs on the ground."""
    envelope_top: float = 0.40
    """[m] top of the collision envelope (trunk top plus hips) above the ground."""
    tau: float = 0.1
    """[s] time constant of the first-order velocity response of the locomotion layer (typical
    of learned Go1 velocity controllers, 0.05-0.15 s)."""
    observer_tau: float = 0.05
    """[s] time constant of the load (disturbance) observer that keeps the commanded speed under a
    push load; several substeps long so that contact jitter is filtered."""
    mu_feet: float = 0.8
    """[-] foot-ground friction bounding the traction force: rubber feet on concrete/linoleum."""
    yaw_lever: float = 0.20
    """[m] lever arm of the feet's traction about the vertical axis (half the stance diagonal)."""
    stance_frequency_hz: float = 4.0
    """[Hz] natural frequency of the height spring (stiff legged stance)."""
    stance_damping_ratio: float = 0.7
    """[-] damping ratio of the height and roll/pitch stance."""
    tilt_stiffness: float = 200.0
    """[N m/rad] roll/pitch restoring stiffness of the stance (about 5 Hz with the body's inertia)."""
    max_tilt_torque_factor: float = 0.15
    """[m] the stance's roll/pitch torque is at most m*g times this lever (the support polygon's
    half width): a shove beyond it tips the robot."""

    @property
    def traction_limit(self) -> float:
        """Largest horizontal force the feet can exert [N]."""
        return self.mu_feet * self.mass * GRAVITY

    @property
    def yaw_torque_limit(self) -> float:
        """Largest yaw torque the feet can exert [N m]."""
        return self.traction_limit * self.yaw_lever

    @property
    def inertia_diag(self) -> tuple[float, float, float]:
        """Principal inertia [kg m^2] of a uniform box of the body's envelope."""
        m, lx, ly = self.mass, self.length, self.width
        lz = self.envelope_top - self.envelope_bottom
        return (m * (ly**2 + lz**2) / 12, m * (lx**2 + lz**2) / 12, m * (lx**2 + ly**2) / 12)

    @property
    def height_stiffness(self) -> float:
        """[N/m]"""
        return self.mass * (2 * math.pi * self.stance_frequency_hz) ** 2

    @property
    def height_damping(self) -> float:
        """[N s/m]"""
        return 2 * self.stance_damping_ratio * math.sqrt(self.height_stiffness * self.mass)

    @property
    def tilt_damping(self) -> float:
        """[N m s/rad]"""
        return 2 * self.stance_damping_ratio * math.sqrt(self.tilt_stiffness * min(self.inertia_diag[:2]))


class RobotModel:
    """Interface of a robot fidelity level."""

    name: str = ""
    bodies_per_robot: int = 1

    def add_to_builder(self, builder: newton.ModelBuilder, x: float, y: float, label: str, shape_cfg) -> int:
        """Add the robot's bodies and shapes; return its root body index."""
        raise NotImplementedError

    def allocate(self, num_robots: int, device: str) -> None:
        """Allocate the locomotion layer's internal state for ``num_robots`` robots (``self.drive``)."""
        self.drive = self.new_drive_state(num_robots, device)
        self._drive_views = [wp.to_torch(a, requires_grad=False) for a in self.drive]

    def new_drive_state(self, num_robots: int, device: str, requires_grad: bool = False) -> tuple[wp.array, ...]:
        """A zeroed set of the locomotion layer's internal state arrays, [num_robots] each."""
        raise NotImplementedError

    def reset(self, robot_mask) -> None:
        """Clear the internal state of the robots in ``robot_mask`` (torch bool [N*2])."""
        for view in self._drive_views:
            view.masked_fill_(robot_mask.view(-1, *[1] * (view.dim() - 1)), 0.0)

    def apply_commands(
        self, model, state, commands: wp.array, robot_body: wp.array, fall_tilt: float, dt: float, drive_in=None, drive_out=None
    ) -> None:
        """Accumulate the locomotion forces for ``commands`` [N*2] (vec3) into ``state.body_f``.

        ``drive_in`` / ``drive_out``: the internal state before / after the substep (both default to
        ``self.drive``, updated in place; a differentiable rollout passes one set per substep)."""
        raise NotImplementedError


class BaseRobot(RobotModel):
    """One rigid floating body with a velocity-tracking locomotion layer and a spring-damper stance."""

    name = "base"

    def __init__(self, params: BaseRobotParams | None = None, command_shaping: str = "none", load_compensation: bool = True):
        """``command_shaping``: ``none`` (the drive tracks the clipped command) or ``trot`` (the command
        first passes the legged trot's envelope, filter and rate bounds, :class:`physics.legged.LeggedRobotParams`;
        ``EnvConfig.command_shaping``). ``load_compensation``: the drive cancels the load observer's
        estimate (True) or lets a push slow the robot (False; ``EnvConfig.base_load_compensation``)."""
        if command_shaping not in COMMAND_SHAPINGS:
            raise ValueError(f"command_shaping must be one of {', '.join(COMMAND_SHAPINGS)}, got {command_shaping!r}")
        self.params = params or BaseRobotParams()
        self.command_shaping = command_shaping
        self.load_compensation = bool(load_compensation)
        if command_shaping == "trot":
            from physics.legged import LeggedRobotParams  # the trot's own numbers, one source

            t = LeggedRobotParams()
            self._shaping = (1, wp.vec3(*t.envelope), t.command_tau, wp.vec2(t.accel_limit, t.yaw_accel_limit))
        else:
            self._shaping = (0, wp.vec3(1.0, 1.0, 1.0), 1.0, wp.vec2(0.0, 0.0))

    def add_to_builder(self, builder, x, y, label, shape_cfg):
        p = self.params
        ixx, iyy, izz = p.inertia_diag
        body = builder.add_link(
            xform=wp.transform((x, y, p.stance_height), wp.quat_identity()),
            mass=p.mass,
            inertia=wp.mat33(ixx, 0.0, 0.0, 0.0, iyy, 0.0, 0.0, 0.0, izz),
            lock_inertia=True,
            label=label,
        )
        half_height = 0.5 * (p.envelope_top - p.envelope_bottom)
        centre_z = 0.5 * (p.envelope_top + p.envelope_bottom) - p.stance_height
        builder.add_shape_box(
            body,
            xform=wp.transform((0.0, 0.0, centre_z), wp.quat_identity()),
            hx=0.5 * p.length,
            hy=0.5 * p.width,
            hz=half_height,
            cfg=shape_cfg,
            label=f"{label}_envelope",
        )
        return body

    @property
    def load(self) -> wp.array:
        """The load observer's current estimate (fx, fy [N] world frame, tz [N m]), vec3 [num_robots]:
        what each robot's legs feel from the box and the other robot (the force-feedback follower's sensor)."""
        return self.drive[2]

    def new_drive_state(self, num_robots, device, requires_grad=False):
        """Load observer state (previous planar velocity, previous effort, load estimate) and the shaped
        command (zero unless ``command_shaping`` is ``trot``), vec3 [num_robots] each."""
        return tuple(wp.zeros(num_robots, dtype=wp.vec3, device=device, requires_grad=requires_grad) for _ in range(4))

    def apply_commands(self, model, state, commands, robot_body, fall_tilt, dt, drive_in=None, drive_out=None):
        p = self.params
        drive_in = self.drive if drive_in is None else drive_in
        drive_out = drive_in if drive_out is None else drive_out
        wp.launch(
            kernels.base_robot_drive,
            dim=commands.shape[0],
            inputs=[
                state.body_q,
                state.body_qd,
                commands,
                robot_body,
                p.mass,
                wp.vec3(*p.inertia_diag),
                p.tau,
                p.traction_limit,
                p.yaw_torque_limit,
                p.stance_height,
                p.height_stiffness,
                p.height_damping,
                p.tilt_stiffness,
                p.tilt_damping,
                p.max_tilt_torque_factor * p.mass * GRAVITY,
                fall_tilt,
                GRAVITY,
                dt,
                p.observer_tau,
                1.0 if self.load_compensation else 0.0,
                *self._shaping,
                *drive_in,
            ],
            outputs=[state.body_f, *drive_out],
            device=model.device,
        )


def _legged_robot(locomotion: str = "trot") -> RobotModel:
    """The legged model with the trot, the shipped learned policy (``learned``), or the learned policy
    at the path ``locomotion``."""
    from physics.legged import LeggedRobot  # loaded on first use (MuJoCo and the description)

    if locomotion == "trot":
        return LeggedRobot()
    from physics.locomotion_policy import LocomotionPolicy, locomotion_policy_path

    return LeggedRobot(policy=LocomotionPolicy(locomotion_policy_path(locomotion)))


ROBOT_MODELS: dict[str, type[RobotModel]] = {"base": BaseRobot, "legged": _legged_robot}
"""Robot fidelity levels by name (``EnvConfig.robot``): a class or factory that makes the model."""
