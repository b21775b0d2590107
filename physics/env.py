"""Vectorised two-quadruped box-transport environment on Newton.

Spec (CoLF paper, Sec. IV; SI units, z up, robot 0 = leader, robot 1 = follower):

Action: tensor [N, 2, 3], per robot (vx [m/s], vy [m/s]) in its base frame and wz [rad/s],
clipped to ``action_limit`` = (1.0, 1.0, 1.0). Non-finite actions raise ``ValueError`` (with the
CUDA-graph step: are replaced by zero commands and raise at the next check, see ``check_health``).

Observations: a dict of tensors, see :mod:`physics.observations` (``leader`` 13, ``follower`` 11,
``symmetric`` [N, 2, 13], ``critic`` 20, ``critic_aac`` 23).

Reward [N, 2]: r_rob_i + r_obj + r_term_i (see :mod:`physics.rewards`); the terms are returned
separately in ``info["terms"]``.

Episode end: ``terminated`` [N] when a robot tilts beyond ``fall_tilt_rad`` or the robots touch each
other; ``truncated`` [N] at the time-out only (never both). Ended environments are reset inside
``step`` by mask; ``info["final_obs"]`` holds the observations before that reset.

Each step runs ``substeps`` physics substeps of Newton: collision detection, contact flags and (in
``attached`` mode) latching, every ``collision_interval`` substeps (default: once per step); then,
every substep, the 6-DoF attachment constraint, the robots' locomotion forces and the solver step.
The task layer around the physics is five Warp kernels, one thread per environment
(``kernels.prepare_commands``, ``kernels.evaluate_step``, ``observations.observe_envs`` twice,
``kernels.write_reset_state``), plus the scenario's torch sampler for the masked resets.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import newton
import numpy as np
import torch
import warp as wp

from physics import kernels, observations
from physics.observations import GROUP_SHAPES
from physics.config import EnvConfig
from physics.graphs import PeriodGraph, Streams, capture_step
from physics.robots import ROBOT_MODELS
from physics.scenarios import ARENA_HALF_SIZE, get_scenario
from physics.scene import BOX_SIZE, CONTACT_DAMPING_PER_KG, CONTACT_STIFFNESS_PER_KG, FRICTION_GAIN_PER_KG, LANDMARK_HEIGHT, PARKED_Z, build_scene, movable_contact_pairs

TOUCH_DISTANCE = 0.01
"""[m] a robot-box or robot-robot pair whose contact gap is below this counts as touching."""


class AttachmentGains:
    """Gains of the planar attachment constraint (``attached`` mode, see ``kernels.hold_attachment``),
    per kg of box mass.

    The constraint acts at the robot's centre of mass, 0.6 m from the box's: there the box's
    effective mass for sideways motion (translation plus yaw, 1 / (1/m + r^2/I_zz)) is only about
    m / 7 (1.5 kg at 11 kg), and about half of that per robot when both robots hold the box. The
    explicit integrator bounds the gains by that mass, so they scale with it: at 11 kg k_lin =
    1.5e4 N/m gives omega*dt = 0.7 and d_lin = 60 N s/m keeps d*dt/m_eff below 0.4 at dt = 5 ms with
    both robots latched, for every box mass. Under a robot's full traction (94 N) the joint stretches
    6.3 mm at 11 kg (14 mm at 5 kg, 3.5 mm at 20 kg).
    """

    k_lin_per_kg = 1.5e4 / 11.0
    d_lin_per_kg = 60.0 / 11.0
    k_rot_per_kg = 2.0e3 / 11.0
    d_rot_per_kg = 20.0 / 11.0


ROBOT_ENVS: dict[str, type] = {}
"""TransportEnv subclasses by ``EnvConfig.robot`` for robot models that bring their own scene and
solver; ``physics/__init__`` adds ``legged`` (:class:`physics.legged_env.LeggedTransportEnv`)."""

FOOTPRINT_TOLERANCE = 1e-4
"""[m] overlap of two footprints that ``reset_to`` still accepts (touching placements, rounding)."""


def _rectangle_overlap(a: torch.Tensor, ha: torch.Tensor, b: torch.Tensor, hb: torch.Tensor) -> torch.Tensor:
    """Penetration depth [M] [m] of rectangles at poses a, b [M, 3] (x, y, yaw) with half extents
    ha, hb [2]; zero or negative where they are apart (separating-axis test over the 4 edge normals)."""
    def axes(yaw):
        c, s = yaw.cos(), yaw.sin()
        return torch.stack([torch.stack([c, s], -1), torch.stack([-s, c], -1)], 1)  # [M, 2 axes, 2]

    ua, ub = axes(a[:, 2]), axes(b[:, 2])
    normals = torch.cat([ua, ub], 1)  # [M, 4, 2]
    d = (b[:, None, :2] - a[:, None, :2]).mul(normals).sum(-1).abs()
    ra = (normals[:, :, None, :] * ua[:, None]).sum(-1).abs().mul(ha).sum(-1)
    rb = (normals[:, :, None, :] * ub[:, None]).sum(-1).abs().mul(hb).sum(-1)
    return (ra + rb - d).amin(-1)


def _wp(t: torch.Tensor, dtype=None) -> wp.array:
    """A Warp view of a torch tensor (shared memory, no gradient)."""
    return wp.from_torch(t, dtype=dtype, requires_grad=False)


def _carve(n: int, device: str, dtype: torch.dtype, shapes: dict[str, tuple[int, ...]]) -> dict[str, torch.Tensor]:
    """Contiguous tensors [n, *shape] of ``shapes``, all views of one fresh buffer."""
    sizes = [n * math.prod(shape) for shape in shapes.values()]
    flat = torch.empty(sum(sizes), dtype=dtype, device=device)
    return {name: chunk.view(n, *shape) for (name, shape), chunk in zip(shapes.items(), flat.split(sizes))}


_STEP_FLOATS = {
    **{"final_" + k: v for k, v in GROUP_SHAPES.items()}, **GROUP_SHAPES,
    "reward": (2,), "r_rob": (2,), "r_obj": (), "r_term": (2,), "object_pose": (3,), "goal_xy": (2,),
}
"""The step's float outputs, per environment (one buffer, see ``_carve``)."""
_STEP_BOOLS = {"terminated": (), "truncated": (), "fallen": (2,), "robots_collided": (), "box_contact": (2,), "done": ()}
"""The step's bool outputs, per environment."""


@dataclass(frozen=True)
class _TaskArrays:
    """Warp views, per environment, of the state that the task kernels read and write."""

    body_q: wp.array  # [N, B] transform
    body_qd: wp.array  # [N, B] spatial_vector
    flags: wp.array  # [N, 3] int32
    latched: wp.array  # [N, 2] int32
    goal_pos: wp.array  # [N, G] vec2
    goal_index: wp.array  # [N, 2] int64
    episode_step: wp.array  # [N] int64
    bad_actions: wp.array  # [N] bool
    bad_state: wp.array  # [N] bool


class TransportEnv:
    """Two quadrupeds push a loose box to a goal landmark; ``num_envs`` copies stepped together."""

    def __new__(cls, cfg: EnvConfig | None = None, requires_grad: bool = False):
        if cls is TransportEnv and cfg is not None and cfg.robot in ROBOT_ENVS:
            return super().__new__(ROBOT_ENVS[cfg.robot])  # a robot model with its own scene and solver
        return super().__new__(cls)

    def __init__(self, cfg: EnvConfig | None = None, requires_grad: bool = False):
        """``requires_grad``: build the model with gradient buffers, for :mod:`physics.diff` (which
        unrolls :meth:`substep` under a ``wp.Tape``); the environment's own stepping ignores them."""
        self.cfg = cfg = cfg or EnvConfig()
        self.device = cfg.device
        self.num_envs = n = cfg.num_envs
        self.scenario = get_scenario(cfg.scenario)
        if cfg.robot == "base":
            self.robot_model = ROBOT_MODELS["base"](command_shaping=cfg.command_shaping, load_compensation=cfg.base_load_compensation)
        else:
            self.robot_model = ROBOT_MODELS[cfg.robot]() if cfg.locomotion == "trot" else ROBOT_MODELS[cfg.robot](locomotion=cfg.locomotion)
        self.dt = cfg.dt
        self.sim_dt = cfg.dt / cfg.substeps
        self.max_episode_steps = cfg.max_episode_steps
        params = self.robot_model.params
        self.action_limit = torch.tensor([params.max_speed, params.max_speed, params.max_yaw_rate], device=self.device)
        self._action_limit_wp = wp.vec3(params.max_speed, params.max_speed, params.max_yaw_rate)
        self._robot_weights_wp = wp.vec2(cfg.leader_rob_weight, cfg.follower_rob_weight)
        self.obs_dims = dict(observations.OBS_DIMS)

        role, shape_env = self._build_physics(requires_grad)

        def ints(values):
            return wp.array(np.asarray(values, dtype=np.int32), dtype=wp.int32, device=self.device)

        self._shape_role = ints(role)
        self._shape_env = ints(shape_env)
        self._robot_body = ints(self.layout.robot_bodies())
        self._robot_box_body = ints(np.repeat(self.layout.box_bodies(), 2))
        self._box_body = ints(self.layout.box_bodies())
        self._param_shapes = [ints(self.layout.shape_index(name)) for name in self.layout.CORE_SHAPES]
        first_scenery, scenery_count = self.layout.scenery_shapes()
        self._scenery_shapes = (ints(first_scenery), scenery_count)
        box0 = int(self.layout.box_bodies()[0])
        self._box_inertia_per_kg = wp.mat33(self.model.body_inertia.numpy()[box0] / self.model.body_mass.numpy()[box0])
        self._commands = wp.zeros(n * 2, dtype=wp.vec3, device=self.device)
        self._flags = wp.zeros(n * 3, dtype=wp.int32, device=self.device)
        self._contact_overflow = wp.zeros(1, dtype=wp.int32, device=self.device)
        self._contact_overflow_t = wp.to_torch(self._contact_overflow)
        self._latched = wp.zeros(n * 2, dtype=wp.int32, device=self.device)
        self._rel_pose = wp.zeros(n * 2, dtype=wp.transform, device=self.device)
        self.robot_model.allocate(n * 2, self.device)

        task_q, task_qd = self._task_state()
        b = task_q.shape[0] // n
        if b != observations.LANDMARK0 + self.scenario.num_landmarks:
            raise AssertionError(f"scene has {b} bodies per world, the task kernels expect box, 2 robots and {self.scenario.num_landmarks} landmarks")
        self._body_q = wp.to_torch(task_q, requires_grad=False).view(n, b, 7)
        self._body_qd = wp.to_torch(task_qd, requires_grad=False).view(n, b, 6)
        self._downed = wp.zeros(n * 2, dtype=wp.int32, device=self.device)
        """Robots whose trunk or hips touch the ground (legged model; always 0 for ``base``), int32 [N*2]."""
        self._commands_t = wp.to_torch(self._commands).view(n, 2, 3)
        self._flags_t = wp.to_torch(self._flags).view(n, 3)
        self._latched_t = wp.to_torch(self._latched).view(n, 2)

        self.box_friction = torch.full((n,), cfg.box_friction, device=self.device)
        self.robot_box_friction = torch.full((n,), cfg.robot_box_friction, device=self.device)
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(cfg.seed)
        self.episode_step = torch.zeros(n, dtype=torch.long, device=self.device)
        self.goal_pos = torch.zeros(n, self.scenario.num_landmarks, 2, device=self.device)
        self.goal_index = torch.zeros(n, 2, dtype=torch.long, device=self.device)
        self._streams = Streams(self.device)
        # One control period of physics replayed from a graph (see simulate); a taped environment
        # (physics.diff) must run its launches eagerly.
        self._period = PeriodGraph(self.device, self._streams.physics, self._simulate,
                                   enabled=(cfg.cuda_graph if self._streams.cuda else cfg.cpu_graph) and not requires_grad)
        self._graph_step = None  # the whole step captured (see step)
        self._steps_since_check = 0
        self._bad_actions = torch.zeros(n, dtype=torch.bool, device=self.device)
        self._bad_state = torch.zeros(n, dtype=torch.bool, device=self.device)
        # Warp views of the state that the task kernels read and write ([N, ...] per environment)
        self._task = _TaskArrays(
            body_q=task_q.reshape((n, b)), body_qd=task_qd.reshape((n, b)),
            flags=self._flags.reshape((n, 3)), latched=self._latched.reshape((n, 2)),
            goal_pos=_wp(self.goal_pos, wp.vec2), goal_index=_wp(self.goal_index), episode_step=_wp(self.episode_step),
            bad_actions=_wp(self._bad_actions), bad_state=_wp(self._bad_state),
        )

    # ------------------------------------------------------------------ set-up
    def _build_physics(self, requires_grad: bool) -> tuple[np.ndarray, np.ndarray]:
        """Build the Newton model, solver, states, control and collision pipeline; return the per-shape
        role and environment arrays (see :func:`physics.scene.build_scene`). The legged model
        overrides it (:mod:`physics.legged_env`)."""
        cfg, n = self.cfg, self.num_envs
        self.model, self.layout, role, shape_env = build_scene(
            n, self.scenario.num_landmarks, self.robot_model, cfg.box_mass, cfg.box_friction, cfg.robot_box_friction, cfg.device,
            requires_grad=requires_grad, landmark_shapes=self.scenario.landmark_shapes, props=self.scenario.props,
            landmarks_collide=self.scenario.landmarks_collide,
        )
        self.solver = self._make_solver()
        self.state_0, self.state_1 = self.model.state(), self.model.state()
        self.control = self.model.control()
        # Contact geometry is not differentiated: gradients flow through body_q in the solver's
        # contact forces (local contact points held fixed within a substep).
        self.collision = newton.CollisionPipeline(
            self.model, broad_phase="explicit", shape_pairs_filtered=movable_contact_pairs(self.model),
            deterministic=cfg.deterministic, requires_grad=False,
            rigid_contact_max=cfg.contact_capacity,
        )
        self.contacts = self.collision.contacts()
        return role, shape_env

    def _task_state(self) -> tuple[wp.array, wp.array]:
        """The body poses and velocities [N * B] that the task kernels and ``body_q`` / ``body_qd`` see
        (per world: box, robot 0, robot 1, landmarks): here Newton's own state."""
        return self.state_0.body_q, self.state_0.body_qd

    def _make_solver(self):
        if self.cfg.solver == "semi_implicit":
            # No artificial angular damping: the closed-form tests compare against undamped physics.
            mode = wp.config.DeterministicMode.RUN_TO_RUN if self.cfg.deterministic else None
            return newton.solvers.SolverSemiImplicit(self.model, angular_damping=0.0, deterministic=mode)
        return newton.solvers.SolverXPBD(self.model, iterations=2, angular_damping=0.0)

    # ------------------------------------------------------------------ state views
    @property
    def body_q(self) -> torch.Tensor:
        """Newton body poses, writable view [N, B, 7]: position [m] (3), quaternion (x, y, z, w).
        Bodies per world: box, robot 0, robot 1, landmarks."""
        return self._body_q

    @property
    def body_qd(self) -> torch.Tensor:
        """Newton body velocities, writable view [N, B, 6]: linear [m/s] (3), angular [rad/s] (3), world frame."""
        return self._body_qd

    @property
    def env_origins(self) -> torch.Tensor:
        """[N, 3] [m] origin of each environment in the simulated Newton state (``state_0``), in which
        every pose the environment reports is expressed: zero, one Newton world per environment (the
        legged robots on the CPU tile the environments in one world instead, see
        :class:`physics.legged_env.LeggedTransportEnv`). What renders ``state_0`` (the onboard cameras)
        adds it to the poses it takes from ``body_q``."""
        return torch.zeros(self.num_envs, 3, device=self.device)

    @property
    def object_pose(self) -> torch.Tensor:
        """Box (x, y [m], yaw [rad]), shape [N, 3]."""
        q = self._body_q[:, 0]
        return torch.cat([q[:, :2], observations.yaw_from_quat(q[:, 3:7])[:, None]], -1)

    @property
    def object_velocity(self) -> torch.Tensor:
        """Box (vx, vy [m/s] world, wz [rad/s]), shape [N, 3]."""
        qd = self._body_qd[:, 0]
        return torch.stack([qd[:, 0], qd[:, 1], qd[:, 5]], -1)

    @property
    def robot_pose(self) -> torch.Tensor:
        """Robots (x, y [m], yaw [rad]), shape [N, 2, 3]."""
        q = self._body_q[:, 1:3]
        return torch.cat([q[..., :2], observations.yaw_from_quat(q[..., 3:7])[..., None]], -1)

    @property
    def robot_velocity(self) -> torch.Tensor:
        """Robots (vx, vy [m/s] world, wz [rad/s]), shape [N, 2, 3]."""
        qd = self._body_qd[:, 1:3]
        return torch.stack([qd[..., 0], qd[..., 1], qd[..., 5]], -1)

    @property
    def robot_tilt(self) -> torch.Tensor:
        """Angle [rad] between each robot's up axis and the vertical, shape [N, 2]."""
        q = self._body_q[:, 1:3, 3:7]
        up_z = 1.0 - 2.0 * (q[..., 0] ** 2 + q[..., 1] ** 2)
        return torch.acos(up_z.clamp(-1.0, 1.0))

    @property
    def latched(self) -> torch.Tensor:
        """Attached mode: robot i is joined to the box, bool [N, 2]."""
        return self._latched_t.bool()

    @property
    def box_contact(self) -> torch.Tensor:
        """Robot i touched the box during the last step or is joined to it, bool [N, 2]."""
        return self._flags_t[:, :2].bool() | self._latched_t.bool()

    # ------------------------------------------------------------------ parameters
    def set_box_params(self, mass=None, friction=None, robot_box_friction=None) -> None:
        """Set the box mass [kg] and the box-ground and robot-box friction [-] per environment.

        Each argument is a scalar or a tensor [N]; None keeps the current value. The box's inertia
        scales with its mass (uniform density). The box-ground friction is also the landmarks' and
        props' friction, as when the scene is built. Takes effect at the next step.
        """
        mass = self.box_mass if mass is None else self._per_env("mass", mass, positive=True)
        friction = self.box_friction if friction is None else self._per_env("friction", friction)
        robot_mu = self.robot_box_friction if robot_box_friction is None else self._per_env("robot_box_friction", robot_box_friction)
        if (2.0 * robot_mu - friction < 0).any():
            raise ValueError("robot_box_friction must be at least box_friction / 2 (Newton averages the pair's friction)")
        self.box_friction, self.robot_box_friction = friction, robot_mu
        self.write_box_params(*(wp.from_torch(t.contiguous()) for t in (mass, friction, robot_mu)))
        self.solver.notify_model_changed(newton.ModelFlags.BODY_INERTIAL_PROPERTIES | newton.ModelFlags.SHAPE_PROPERTIES)

    def write_box_params(self, mass: wp.array, friction: wp.array, robot_box_friction: wp.array) -> None:
        """Launch :func:`physics.kernels.write_box_params` with per-environment mass [kg] and friction
        [-], float arrays [N] (unchecked; :meth:`set_box_params` validates)."""
        m = self.model
        wp.launch(
            kernels.write_box_params,
            dim=self.num_envs,
            inputs=[mass, friction, robot_box_friction, self._box_body, *self._param_shapes, *self._scenery_shapes, self._box_inertia_per_kg,
                    FRICTION_GAIN_PER_KG, CONTACT_STIFFNESS_PER_KG, CONTACT_DAMPING_PER_KG],
            outputs=[m.body_mass, m.body_inv_mass, m.body_inertia, m.body_inv_inertia, m.shape_material_kf,
                     m.shape_material_mu, m.shape_material_ke, m.shape_material_kd],
            device=self.device,
        )

    @property
    def box_mass(self) -> torch.Tensor:
        """Box mass per environment [kg], shape [N]."""
        return wp.to_torch(self.model.body_mass, requires_grad=False)[self.layout.box_bodies()].clone()

    def _per_env(self, name: str, value, positive: bool = False) -> torch.Tensor:
        t = torch.as_tensor(value, dtype=torch.float32, device=self.device).expand(self.num_envs).clone()
        out_of_range = (t <= 0).any() if positive else (t < 0).any()
        if not torch.isfinite(t).all() or out_of_range:
            raise ValueError(f"{name} must be {'positive' if positive else 'non-negative'} and finite, got {value!r}")
        return t

    # ------------------------------------------------------------------ physics
    def _detect_contacts(self, state, contacts, latched) -> None:
        self.collision.collide(state, contacts)
        c = contacts
        wp.launch(
            kernels.contact_flags,
            dim=c.rigid_contact_max,
            inputs=[
                c.rigid_contact_count, c.rigid_contact_shape0, c.rigid_contact_shape1, c.rigid_contact_point0,
                c.rigid_contact_point1, c.rigid_contact_normal, c.rigid_contact_margin0, c.rigid_contact_margin1,
                state.body_q, self.model.shape_body, self._shape_role, self._shape_env, TOUCH_DISTANCE, c.rigid_contact_max,
            ],
            outputs=[self._flags, self._contact_overflow],
            device=self.device,
            record_tape=False,  # integer flags: nothing to differentiate
        )
        if self.cfg.contact == "attached":
            wp.launch(
                kernels.latch_on_contact,
                dim=self.num_envs * 2,
                inputs=[self._flags, state.body_q, self._robot_box_body, self._robot_body],
                outputs=[latched, self._rel_pose],
                device=self.device,
                record_tape=False,  # the latched relative pose is a switching event, held constant
            )

    def _apply_forces(self, state, commands, drive_in, drive_out, latched) -> None:
        self.robot_model.apply_commands(
            self.model, state, commands, self._robot_body, self.cfg.fall_tilt_rad, self.sim_dt, drive_in, drive_out
        )
        if self.cfg.contact == "attached":
            g = AttachmentGains
            wp.launch(
                kernels.hold_attachment,
                dim=self.num_envs * 2,
                inputs=[state.body_q, state.body_qd, latched, self._rel_pose, self._robot_box_body,
                        self._robot_body, self.model.body_mass, g.k_lin_per_kg, g.d_lin_per_kg, g.k_rot_per_kg,
                        g.d_rot_per_kg],
                outputs=[state.body_f],
                device=self.device,
            )

    def substep(self, state_in, state_out, commands=None, contacts=None, drive_in=None, drive_out=None, latched=None,
                detect: bool = True) -> None:
        """One physics substep (``sim_dt``) from ``state_in`` to ``state_out``: clear forces, Newton
        collision detection, contact flags (and latching), locomotion and attachment forces, solver step.

        The other arguments default to the environment's own buffers: ``commands`` [N*2] (vec3),
        ``contacts``, the locomotion layer's state ``drive_in`` / ``drive_out`` (updated in place) and
        ``latched`` [N*2] (int32). :mod:`physics.diff` passes one set per substep so that a
        ``wp.Tape`` can replay the rollout. Contact flags accumulate until ``_flags`` is zeroed
        (once per control period). ``detect`` False skips collision detection, flags and latching:
        ``contacts`` then holds the last detection's (``EnvConfig.collision_interval``).
        """
        contacts = self.contacts if contacts is None else contacts
        latched = self._latched if latched is None else latched
        state_in.clear_forces()
        if detect:
            self._detect_contacts(state_in, contacts, latched)
        self._apply_forces(state_in, self._commands if commands is None else commands, drive_in, drive_out, latched)
        self.solver.step(state_in, state_out, self.control, contacts if self.solver_contacts else None, self.sim_dt)

    solver_contacts = True
    """Whether the solver takes Newton's contacts (False: it detects its own, as SolverMuJoCo does)."""

    def _simulate(self) -> None:
        """One control step of physics: ``substeps`` Newton steps; the result is in ``state_0``."""
        self._flags.zero_()
        s0, s1 = self.state_0, self.state_1
        for k in range(self.cfg.substeps):
            self.substep(s0, s1, detect=self.cfg.detects_at(k))
            s0, s1 = s1, s0
        if s0 is not self.state_0:  # odd substep count: bring the result into the viewed buffers
            self.state_0.assign(s0)

    def simulate(self) -> None:
        """Advance the physics by one control period with the current commands (no rewards, no resets).

        On CUDA the physics runs on its own Warp stream, ordered after torch's current stream and
        before torch's next work by stream waits (no host synchronisation). With ``cuda_graph`` (on
        CUDA) or ``cpu_graph`` (on the CPU) the substeps are captured in a graph at the second call
        (the first loads the kernels) and replayed from then on. A capture records without running,
        on either device, so the replay right after it runs the captured period.
        """
        with self._streams.on_physics():
            self._period()

    # ------------------------------------------------------------------ resets
    def _write_state(self, mask: torch.Tensor, object_pose, robot_pose, goal_pos, goal_index) -> None:
        """Place object [N, 3], robots [N, 2, 3] and landmarks [N, G, 2] of the environments in ``mask``
        [N] (bool) at rest, with their goal_index [N, 2] (see ``kernels.write_reset_state``)."""
        t = self._task
        mark_z = 0.5 * LANDMARK_HEIGHT if self.scenario.landmarks_collide else PARKED_Z
        self._streams.launch(kernels.write_reset_state, self.num_envs, [
            _wp(mask), _wp(object_pose.contiguous()), _wp(robot_pose.contiguous()), _wp(goal_pos.contiguous()),
            _wp(goal_index.contiguous()), 0.5 * BOX_SIZE[2], self.robot_model.params.stance_height, mark_z,
            t.body_q, t.body_qd, t.goal_pos, t.goal_index, t.latched, t.episode_step,
        ])
        self.robot_model.reset(mask.repeat_interleave(2))

    def _reset_masked(self, mask: torch.Tensor) -> None:
        obj, robots, goals = self.scenario.sample(self.num_envs, self.generator, self.device)
        g = self.scenario.num_landmarks
        index = torch.randint(0, g, (self.num_envs, 1), generator=self.generator, device=self.device).expand(-1, 2)
        self._write_state(mask, obj, robots, goals, index)

    def reset(self, mask: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        """Reset the environments in ``mask`` [N] (bool; all when None) from the scenario; the others
        are untouched. Returns the observations of all environments."""
        if mask is None:
            mask = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        mask = torch.as_tensor(mask, dtype=torch.bool, device=self.device)
        if tuple(mask.shape) != (self.num_envs,):
            raise ValueError(f"mask must have shape [{self.num_envs}], got {list(mask.shape)}")
        self._reset_masked(mask)
        self._flags_t.masked_fill_(mask[:, None], 0)
        return self.observe()

    def reset_to(self, object_pose, robot_pose, goal_pos, env_ids=None, goal_index=None) -> dict[str, torch.Tensor]:
        """Place object [M, 3], robots [M, 2, 3] (x, y [m], yaw [rad]) and goals [M, G, 2] exactly.

        ``env_ids`` [M] selects environments (all when None, M = N). In ``attached`` mode a robot placed
        touching the box (gap below 1 cm) starts joined to it. Returns the observations of all envs.

        Raises ``ValueError`` (and changes nothing) for: wrong shapes, NaN/inf, x or y beyond
        ``physics.scenarios.ARENA_HALF_SIZE``, a robot footprint overlapping the box or the other robot
        (touching is fine), ``env_ids`` outside [0, N) or repeated, and ``goal_index`` (scalar, [2] or
        [M, 2]) outside [0, G) of the scenario's G goals.
        """
        ids = torch.arange(self.num_envs, device=self.device) if env_ids is None else self._checked_ids(env_ids)
        m = ids.shape[0]
        g = self.scenario.num_landmarks
        object_pose = self._checked("object_pose", object_pose, (m, 3))
        robot_pose = self._checked("robot_pose", robot_pose, (m, 2, 3))
        goal_pos = self._checked("goal_pos", goal_pos, (m, g, 2))
        goal_index = None if goal_index is None else self._checked_goal_index(goal_index, m)
        self._check_footprints(object_pose, robot_pose)
        mask = torch.zeros(self.num_envs, dtype=torch.bool, device=self.device)
        mask[ids] = True

        def scatter(values, current):
            full = current.clone()
            full[ids] = values
            return full

        index = self.goal_index if goal_index is None else scatter(goal_index, self.goal_index)
        self._write_state(mask, scatter(object_pose, self.object_pose), scatter(robot_pose, self.robot_pose), scatter(goal_pos, self.goal_pos), index)
        with self._streams.on_physics():
            self._flags.zero_()
            self._detect_contacts(self.state_0, self.contacts, self._latched)
        return self.observe()

    def _checked(self, name: str, value, shape: tuple[int, ...]) -> torch.Tensor:
        """``value`` as float32 [shape] of finite poses (x, y, yaw) or points (x, y) inside the arena."""
        t = torch.as_tensor(value, dtype=torch.float32, device=self.device)
        if tuple(t.shape) != shape:
            raise ValueError(f"{name} must have shape {list(shape)}, got {list(t.shape)}")
        finite = torch.isfinite(t).all(-1)
        if not finite.all():
            bad = (~finite).nonzero()[:5].tolist()
            raise ValueError(f"{name} must be finite, got NaN or inf at index {bad}; pass finite positions [m] and yaws [rad]")
        xy = t[..., :2].abs().amax(-1)
        if (xy > ARENA_HALF_SIZE).any():
            worst = int(xy.flatten().argmax())
            raise ValueError(f"{name} x and y must be within +-{ARENA_HALF_SIZE:g} m (physics.scenarios.ARENA_HALF_SIZE), "
                             f"got {t[..., :2].reshape(-1, 2)[worst].tolist()}; place the bodies inside the arena")
        return t

    def _checked_ids(self, env_ids) -> torch.Tensor:
        """``env_ids`` as distinct integer indices [M] in [0, num_envs)."""
        ids = torch.as_tensor(env_ids, device=self.device)
        n = self.num_envs
        if ids.dim() != 1 or ids.dtype.is_floating_point or ids.dtype == torch.bool or ids.dtype.is_complex:
            raise ValueError(f"env_ids must be a 1-D list of integer environment indices, got {ids.dtype} of shape {list(ids.shape)}; "
                             f"pass indices in [0, {n})")
        ids = ids.long()
        if ids.numel() and (ids.min() < 0 or ids.max() >= n):
            bad = ids[(ids < 0) | (ids >= n)].unique()[:5].tolist()
            raise ValueError(f"env_ids must be in [0, {n}) (num_envs={n}), got {bad}; pass indices of existing environments")
        if ids.unique().numel() != ids.numel():
            raise ValueError(f"env_ids must be distinct, got repeated indices in {ids[:10].tolist()}; pass each environment once")
        return ids

    def _checked_goal_index(self, goal_index, m: int) -> torch.Tensor:
        """``goal_index`` (scalar, [2], [M, 1] or [M, 2]) as long [M, 2] of landmark indices in [0, G)."""
        g = self.scenario.num_landmarks
        raw = torch.as_tensor(goal_index, device=self.device)
        if raw.dtype == torch.bool or raw.dtype.is_complex or (raw.dtype.is_floating_point and not (
                torch.isfinite(raw).all() and (raw == raw.round()).all())):
            raise ValueError(f"goal_index must be integers in [0, {g}) (scenario {self.scenario.name!r} has {g} goal"
                             f"{'s' if g != 1 else ''}), got {raw.flatten()[:5].tolist()}; pass landmark indices")
        try:
            index = raw.long().expand(m, 2)
        except RuntimeError:
            raise ValueError(f"goal_index must have shape [{m}, 2] (or broadcast to it), got {list(raw.shape)}; "
                             f"pass one landmark index per robot and environment") from None
        if index.numel() and (index.min() < 0 or index.max() >= g):
            bad = index[(index < 0) | (index >= g)].unique()[:5].tolist()
            raise ValueError(f"goal_index must be in [0, {g}) (scenario {self.scenario.name!r} has {g} goal"
                             f"{'s' if g != 1 else ''}), got {bad}; use an index below {g}")
        return index

    def _check_footprints(self, object_pose: torch.Tensor, robot_pose: torch.Tensor) -> None:
        """Refuse robots [M, 2, 3] whose footprint overlaps the box's (object_pose [M, 3]) or the other
        robot's: the penalty contact would fling them apart at the first step. Touching is allowed."""
        p = self.robot_model.params
        robot_half = torch.tensor([0.5 * p.length, 0.5 * p.width], device=self.device)
        box_half = torch.tensor([0.5 * BOX_SIZE[0], 0.5 * BOX_SIZE[1]], device=self.device)
        pairs = [("robot 0 (leader) and the box", robot_pose[:, 0], robot_half, object_pose, box_half),
                 ("robot 1 (follower) and the box", robot_pose[:, 1], robot_half, object_pose, box_half),
                 ("the two robots", robot_pose[:, 0], robot_half, robot_pose[:, 1], robot_half)]
        for what, a, ha, b, hb in pairs:
            depth = _rectangle_overlap(a, ha, b, hb)
            bad = depth > FOOTPRINT_TOLERANCE
            if bad.any():
                raise ValueError(
                    f"robot_pose must place each robot's {2 * robot_half[0]:.2f} x {2 * robot_half[1]:.2f} m footprint outside "
                    f"the box ({BOX_SIZE[0]:.2f} x {BOX_SIZE[1]:.2f} m) and the other robot, got {what} overlapping by "
                    f"{float(depth.max()):.3f} m in environments {bad.nonzero().flatten()[:10].tolist()}; move the robots apart")

    # ------------------------------------------------------------------ observations and step
    def _goal_xy(self) -> torch.Tensor:
        """Landmark position [N, 2, 2] that each robot's o_goal refers to."""
        idx = self.goal_index[..., None].expand(-1, -1, 2)
        return torch.gather(self.goal_pos, 1, idx)

    def observe(self, buffers: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
        """The observation groups of all environments (:mod:`physics.observations`), written by one
        kernel into ``buffers`` (a dict of the ``GROUP_SHAPES`` tensors; fresh ones when None)."""
        buffers = buffers if buffers is not None else _carve(self.num_envs, self.device, torch.float32, GROUP_SHAPES)
        t = self._task
        self._streams.launch(observations.observe_envs, (self.num_envs, 2),
                     [t.body_q, t.body_qd, t.goal_pos, t.goal_index, *(_wp(buffers[k]) for k in GROUP_SHAPES)])
        return observations.groups_from_buffers(buffers)

    def _shaped_actions(self, actions) -> torch.Tensor:
        actions = torch.as_tensor(actions, dtype=torch.float32, device=self.device)
        if tuple(actions.shape) != (self.num_envs, 2, 3):
            raise ValueError(f"actions must have shape [{self.num_envs}, 2, 3] (num_envs, robots, (vx, vy, wz)), got {list(actions.shape)}")
        return actions

    def _reject_nonfinite(self, actions: torch.Tensor) -> None:
        bad = ~torch.isfinite(actions).all(-1).all(-1)
        if bad.any():
            raise ValueError(f"non-finite actions in environments {bad.nonzero().flatten()[:10].tolist()}; the state was not changed")

    def check_health(self) -> None:
        """Raise if a non-finite action or physics state was seen since the last check (one host sync).

        The step records both on the device without a host sync: a non-finite action is replaced by
        a zero command (it never reaches the state), a non-finite state is recorded before the
        environment is reset. With ``check_nan`` the step calls this every step, or with the CUDA-graph
        step every ``nan_check_interval`` steps."""
        bad_actions, bad_state = self._bad_actions.clone(), self._bad_state.clone()
        overflow = int(self._contact_overflow_t[0])
        self._bad_actions.zero_()
        self._bad_state.zero_()
        if overflow:
            self._contact_overflow_t.zero_()
            capacity = self.contacts.rigid_contact_max
            raise RuntimeError(
                f"Newton's contact buffer overflowed: {overflow} contacts for a capacity of {capacity} "
                f"({capacity / self.num_envs:g} per environment); the contacts beyond it were dropped. "
                f"Raise EnvConfig.contacts_per_world (now {self.cfg.contacts_per_world}; 0 is automatic)"
            )
        if bad_state.any():
            raise FloatingPointError(
                f"physics produced NaN/inf in environments {bad_state.nonzero().flatten()[:10].tolist()} (Newton {self.cfg.solver} state)"
            )
        if bad_actions.any():
            raise ValueError(
                f"non-finite actions in environments {bad_actions.nonzero().flatten()[:10].tolist()}; they were replaced by zero commands"
            )

    def _step_tensors(self, actions: torch.Tensor, physics) -> tuple:
        """The whole step on the device, no host sync: the code that the CUDA graph captures, and that
        runs eagerly on the CPU. ``physics`` advances the Newton state by one control period.

        Five kernels (commands, outcome, two observations, reset placement) plus the scenario's
        sampler; every output lives in one float and one bool buffer (see ``_StaticOutputs``)."""
        n, t = self.num_envs, self._task
        f = _carve(n, self.device, torch.float32, _STEP_FLOATS)
        b = _carve(n, self.device, torch.bool, _STEP_BOOLS)
        self._streams.launch(kernels.prepare_commands, (n, 2), [_wp(actions.contiguous()), self._action_limit_wp,
                                                         self._commands, t.bad_actions])
        physics()
        self._streams.launch(kernels.evaluate_step, n, [
            t.body_q, t.body_qd, t.goal_pos, t.goal_index, t.flags, t.latched, self._downed.reshape((n, 2)), self.max_episode_steps,
            self.cfg.fall_tilt_rad,
            self._robot_weights_wp, t.episode_step, t.bad_state,
            *(_wp(f[k]) for k in ("reward", "r_rob", "r_obj", "r_term")),
            *(_wp(b[k]) for k in ("terminated", "truncated", "fallen", "robots_collided", "box_contact")),
            _wp(f["object_pose"]), _wp(f["goal_xy"]), _wp(b["done"]),
        ])
        final_obs = self.observe({k: f["final_" + k] for k in GROUP_SHAPES})
        self._reset_masked(b["done"])
        obs = self.observe({k: f[k] for k in GROUP_SHAPES})
        info = {
            "terms": {"r_rob": f["r_rob"], "r_obj": f["r_obj"], "r_term": f["r_term"]},
            "final_obs": final_obs,
            **{k: b[k] for k in ("fallen", "robots_collided", "box_contact")},
            "object_pose": f["object_pose"],
            "goal_xy": f["goal_xy"],
        }
        return obs, f["reward"], b["terminated"], b["truncated"], info

    def step(self, actions):
        """Apply commands [N, 2, 3] for one control period; returns (obs, reward, terminated, truncated, info).

        On CUDA with ``cuda_graph`` the whole step (physics substeps, observations, rewards, masked
        resets) is one CUDA graph, captured at the first step and replayed from then on; the
        returned tensors are fresh copies (two device copies per step), not views of its buffers.
        """
        actions = self._shaped_actions(actions)
        if self._graph_step is not None:
            out = self._graph_step.replay(actions)
            self._steps_since_check += 1
            if self.cfg.check_nan and self._steps_since_check >= self.cfg.nan_check_interval:
                self._steps_since_check = 0
                self.check_health()
            return out
        if self.cfg.check_nan:
            self._reject_nonfinite(actions)
        if self._streams.cuda and self.cfg.cuda_graph:
            first, self._graph_step = capture_step(self._streams, self.generator,
                                                   lambda inputs: self._step_tensors(inputs, self._simulate), actions)
            return first
        out = self._step_tensors(actions, self.simulate)
        if self.cfg.check_nan:
            self.check_health()
        return out
