"""The transport environment with legged robots (``EnvConfig(robot="legged")``).

Same interface as :class:`physics.env.TransportEnv` (``TransportEnv(EnvConfig(robot="legged"))``
returns this subclass): actions (vx, vy, wz) per robot, the same observation groups (computed from
the trunks), rewards, contact modes and resets. What differs:

- Scene: per environment the box (free joint), two Go1-class robots (:mod:`physics.legged`, 13
  bodies each) and the landmarks (kinematic bodies); one shared ground plane.
- Solver: Newton's ``SolverMuJoCo``. On the CPU MuJoCo's C library (``use_mujoco_cpu=True``),
  which simulates one MuJoCo world: the environments are placed in one Newton world on a grid
  ``physics.legged.TILE_SPACING`` apart, and every position the environment reports or accepts is in
  its own environment's frame; MuJoCo's contype/conaffinity masks pair only what can touch (no
  self-collision, see ``_set_collision_masks``). On CUDA, MuJoCo Warp with one world per environment.
- The task kernels see a compact copy of the task-level bodies (box, trunk 0, trunk 1, landmarks)
  that is gathered after the physics of each step and written back (free joints and bodies) before
  it, so ``env.body_q`` / ``env.body_qd`` stay writable views as with ``base``.
- The locomotion controller (:func:`physics.legged.trot_controller`) runs at every physics substep
  and writes the leg torques into ``control.joint_f``.
- A fall: trunk tilt beyond ``fall_tilt_rad``, or the trunk box or a hip sphere touching the ground
  (checked at the end of each control step), terminates with r_term.
- Contact flags (box contact, ``attached`` latching, robot-robot termination) come from Newton's
  collision pipeline run on the trunk and hip shapes only (feet and shins touching the box or the
  other robot are not flagged). ``attached`` latches the trunk to the box (``hold_attachment``, as
  for ``base``).

Not supported (clear errors): ``requires_grad`` / :mod:`physics.diff` (MuJoCo is not
differentiated), ``solver`` other than the default, ``set_box_params`` (see there).
"""

from __future__ import annotations

import numpy as np
import newton
import torch
import warp as wp
from newton._src.solvers.mujoco import kernels as _mujoco_kernels  # the coordinate conversion of _SolverMuJoCo's pull

from physics import kernels, legged
from physics.env import TransportEnv, _wp
from physics.legged import BODIES_PER_ROBOT, LeggedRobot
from physics.scene import BOX_SIZE, LANDMARK_HEIGHT, LANDMARK_RADIUS, PARKED_Z, ShapeSpec, add_shape_spec

GROUND_TOUCH_TOLERANCE = 0.005
"""[m] a trunk corner or hip sphere this close to the ground counts as touching it (a fall)."""
FLAG_GAP = 0.05
"""[m] Newton collision gap of the trunk, hip and box shapes for the contact flags (Newton's
pipeline only; MuJoCo's contacts do not use it)."""


class _SolverMuJoCo(newton.solvers.SolverMuJoCo):
    """Newton's ``SolverMuJoCo`` with a faster search for the MuJoCo body-pair excludes.

    Newton 1.8 tests every pair of bodies (a Python loop over B^2 / 2 pairs) and also excludes a
    body with no colliding shape from every other body ("vacuously"); it then adds each exclude
    with ``spec.bodies[i]``, which lists all bodies per call. On the tiled CPU scene (all
    environments in one MuJoCo world, landmarks without colliding shapes) that made building the
    solver grow about as (num_envs)^3: 9 s at 8 environments, 90 s at 16, past 18 min at 64.
    Newton's shape filter is its explicit filter-pair set (``Model.shape_collision_filter_mask``);
    a body pair can be fully filtered only if it appears in that set, and a body without colliding
    shapes has no MuJoCo geom, so excluding it changes nothing. This override gives the same
    excludes for every body pair that has geoms on both sides, found from the filter pairs.
    """

    def __init__(self, model, *, own_masks: bool = False, **kwargs):
        self.own_masks = own_masks
        """The caller writes MuJoCo's contype / conaffinity masks after construction
        (:meth:`LeggedTransportEnv._set_collision_masks`): no body excludes are made (the masks
        forbid every pair they would)."""
        super().__init__(model, **kwargs)

    roots_only: tuple | None = None
    """When set, ``(slot_body, slot_q_start, slot_dof_start)`` (int32 arrays): the pull after a step
    writes joint_q / joint_qd in full but body_q / body_qd only for these free-root bodies
    (:func:`physics.legged.root_bodies_from_joints`) instead of running Newton's forward kinematics
    over every body. :meth:`LeggedTransportEnv._simulate` sets it for the substeps after which
    nothing reads a leg body's pose (Newton's forward kinematics was about 7 % of the legged step's
    kernel time on an H100 at 16,384 environments)."""

    def _update_newton_state(self, model, state, mj_data, state_prev, observables=None):
        if self.roots_only is None or observables is not None or getattr(state, "mujoco", None) is not None:
            return super()._update_newton_state(model, state, mj_data, state_prev, observables)
        # Newton 1.8's SolverMuJoCo._update_newton_state up to its eval_fk (the coordinate
        # conversion); the observables and the actuator-force export it does after are not asked for
        if self._data_is_mjwarp(mj_data):
            qpos, qvel, nworld, single_world_template = mj_data.qpos, mj_data.qvel, mj_data.nworld, False
        else:
            single_world_template = self.mj_q_start.shape[0] < model.joint_count
            qpos = wp.array([mj_data.qpos], dtype=wp.float32, device=model.device)
            qvel = wp.array([mj_data.qvel], dtype=wp.float32, device=model.device)
            nworld = 1
        joints_per_world = model.joint_count // model.world_count if single_world_template else model.joint_count // nworld
        mujoco_attrs = getattr(model, "mujoco", None)
        dof_ref = getattr(mujoco_attrs, "dof_ref", None) if mujoco_attrs is not None else None
        wp.launch(
            _mujoco_kernels.convert_mj_coords_to_warp_kernel, dim=(nworld, joints_per_world),
            inputs=[qpos, qvel, joints_per_world, model.joint_type, model.joint_q_start, model.joint_qd_start,
                    model.joint_dof_dim, model.joint_child, model.joint_X_p, model.joint_X_c, model.body_com, dof_ref,
                    model.body_flags, state_prev.joint_q, state_prev.joint_qd, self.mj_q_start, self.mj_qd_start],
            outputs=[state.joint_q, state.joint_qd], device=model.device,
        )
        slot_body, slot_q, slot_dof = self.roots_only
        wp.launch(legged.root_bodies_from_joints, dim=slot_body.shape[0], device=model.device,
                  inputs=[state.joint_q, state.joint_qd, slot_body, slot_q, slot_dof], outputs=[state.body_q, state.body_qd])

    def _find_body_collision_filter_pairs(self, model, selected_bodies, colliding_shapes):
        if self.own_masks:
            return []
        groups = model.shape_collision_group.numpy()[colliding_shapes]
        worlds = model.shape_world.numpy()[colliding_shapes]
        if len(colliding_shapes) == 0 or (groups != groups[0]).any() or groups[0] <= 0 or (worlds != worlds[0]).any():
            # collision groups or worlds also filter: Newton's own search
            return newton.solvers.SolverMuJoCo._find_body_collision_filter_pairs(model, selected_bodies, colliding_shapes)
        shape_body = model.shape_body.numpy()
        colliding = np.zeros(model.shape_count, dtype=bool)
        colliding[colliding_shapes] = True
        selected = np.zeros(model.body_count + 1, dtype=bool)
        selected[np.asarray(selected_bodies)] = True
        per_body = np.bincount(shape_body[colliding_shapes] + 1, minlength=model.body_count + 1)  # index body + 1
        pairs = model.shape_collision_filter_pairs_array()
        pairs = pairs[colliding[pairs[:, 0]] & colliding[pairs[:, 1]]]
        a, b = shape_body[pairs[:, 0]], shape_body[pairs[:, 1]]
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        keep = (lo != hi) & selected[lo] & selected[hi]
        lo, hi = lo[keep], hi[keep]
        if lo.size == 0:
            return []
        body_pairs, filtered = np.unique(np.stack([lo, hi], 1), axis=0, return_counts=True)
        full = filtered == per_body[body_pairs[:, 0] + 1] * per_body[body_pairs[:, 1] + 1]
        order = {int(body): k for k, body in enumerate(selected_bodies)}
        out = []
        for x, y in body_pairs[full]:
            x, y = int(x), int(y)
            out.append((x, y) if order[x] < order[y] else (y, x))
        return out


class LeggedLayout:
    """Where each entity of the legged scene sits in Newton's arrays. Per world, bodies: box, robot 0
    (trunk, then FR/FL/RR/RL hip, thigh, calf), robot 1, landmarks; shapes: box, robot 0's, robot
    1's, landmark shapes, props. The ground is shape 0, shared by all worlds."""

    CORE_SHAPES = ("ground", "box", "robot0", "robot1")

    def __init__(self, num_envs: int, num_landmarks: int, shapes_per_robot: int, scenery_per_world: int):
        self.num_envs, self.num_landmarks = num_envs, num_landmarks
        self.shapes_per_robot = shapes_per_robot
        self.bodies_per_world = 1 + 2 * BODIES_PER_ROBOT + num_landmarks
        self.shapes_per_world = 1 + 2 * shapes_per_robot + scenery_per_world
        self.scenery_per_world = scenery_per_world

    def box_bodies(self) -> np.ndarray:
        return np.arange(self.num_envs) * self.bodies_per_world

    def robot_bodies(self) -> np.ndarray:
        """Trunk body index for robot ``env * 2 + i``."""
        return (self.box_bodies()[:, None] + np.array([1, 1 + BODIES_PER_ROBOT])[None, :]).reshape(-1)

    def landmark_bodies(self) -> np.ndarray:
        return self.box_bodies()[:, None] + 1 + 2 * BODIES_PER_ROBOT + np.arange(self.num_landmarks)[None, :]

    def world0_shapes(self) -> np.ndarray:
        """Shape indices of the first environment's scene: the shared ground (shape 0), then its own."""
        return np.arange(1 + self.shapes_per_world)

    def shape_index(self, name: str) -> np.ndarray:
        """Shape indices [num_envs]: the (shared) ground, the box, each robot's trunk box."""
        first = 1 + np.arange(self.num_envs) * self.shapes_per_world
        return {"ground": np.zeros(self.num_envs, dtype=np.int64), "box": first, "robot0": first + 1,
                "robot1": first + 1 + self.shapes_per_robot}[name]

    def robot_shapes(self, robot: int) -> np.ndarray:
        """[num_envs, shapes_per_robot] shape indices of robot ``robot``."""
        start = self.shape_index("robot0" if robot == 0 else "robot1")
        return start[:, None] + np.arange(self.shapes_per_robot)[None, :]

    def scenery_shapes(self) -> tuple[np.ndarray, int]:
        first = 1 + np.arange(self.num_envs) * self.shapes_per_world + 1 + 2 * self.shapes_per_robot
        return first, self.scenery_per_world


MJW_CONTACTS_PER_WORLD = 64
"""MuJoCo Warp's contact capacity per environment (``nconmax``); a standing pair of robots with the
box on the ground has 12 contacts, two robots shoving the box about 30."""


class LeggedTransportEnv(TransportEnv):
    """:class:`physics.env.TransportEnv` with the legged robots (module docstring)."""

    def __init__(self, cfg=None, requires_grad: bool = False):
        if requires_grad:
            raise ValueError("robot='legged' is not differentiable (Newton's SolverMuJoCo has no adjoint); "
                             "use robot='base' for physics.diff")
        if cfg is not None and cfg.solver != "semi_implicit":
            raise ValueError(f"robot='legged' runs on Newton's SolverMuJoCo; solver={cfg.solver!r} is not supported "
                             "(leave EnvConfig.solver at its default)")
        super().__init__(cfg, requires_grad=False)
        if self.robot_model.policy is not None:
            self.robot_model.policy.check_rate(self.sim_dt)
        # MuJoCo's C library steps from Python: nothing to record in a Warp CPU graph
        self._period.enabled = self._period.enabled and self._streams.cuda

    # ------------------------------------------------------------------ set-up
    def _build_physics(self, requires_grad: bool):
        cfg, n, device = self.cfg, self.num_envs, self.cfg.device
        robot: LeggedRobot = self.robot_model
        scenario = self.scenario
        g = scenario.num_landmarks
        # MuJoCo's C library (tiled, one world) or MuJoCo Warp (one world per environment)
        use_c = cfg.mujoco == "c" or (cfg.mujoco == "auto" and not device.startswith("cuda"))
        cfg_shape = newton.ModelBuilder.ShapeConfig

        world = newton.ModelBuilder()
        hx, hy, hz = (0.5 * s for s in BOX_SIZE)
        box = world.add_body(xform=wp.transform((0.0, 0.0, hz), wp.quat_identity()), label="box")
        world.add_shape_box(box, hx=hx, hy=hy, hz=hz, label="box",
                            cfg=cfg_shape(mu=cfg.box_friction, density=float(cfg.box_mass / np.prod(BOX_SIZE))))
        shapes_before = world.shape_count
        for i, y in enumerate((-1.5, 1.5)):
            robot.add_to_builder(world, -2.0, y, f"robot{i}")
        shapes_per_robot = (world.shape_count - shapes_before) // 2
        # MuJoCo combines a pair's friction by the larger value: the robot's non-foot shapes get
        # robot_box_friction, so a robot-box pair has max(robot_box_friction, box_friction)
        mu = world.shape_material_mu
        for s in range(shapes_before, world.shape_count):
            if not world.shape_label[s].endswith("_foot"):
                mu[s] = cfg.robot_box_friction
        scenery_start = world.shape_count
        for k in range(g):
            mark = world.add_body(xform=wp.transform((3.0, 2.0 * k, PARKED_Z), wp.quat_identity()), is_kinematic=True,
                                  label=f"landmark{k}")
            default = (ShapeSpec("cylinder", (LANDMARK_RADIUS, 0.5 * LANDMARK_HEIGHT), (0.0, 0.0, 0.5 * LANDMARK_HEIGHT), label="landmark"),)
            for spec in scenario.landmark_shapes[k] if scenario.landmark_shapes else default:
                spec = ShapeSpec(spec.kind, spec.size, spec.pos, spec.yaw, spec.label, spec.collide and scenario.landmarks_collide, spec.visible)
                add_shape_spec(world, mark, spec, cfg_shape(mu=cfg.box_friction, density=0.0), z_offset=-0.5 * LANDMARK_HEIGHT)
        for spec in scenario.props:
            add_shape_spec(world, -1, spec, cfg_shape(mu=cfg.box_friction))
        scenery = world.shape_count - scenery_start

        self._offsets = legged.env_offsets(n, tiled=use_c)
        builder = newton.ModelBuilder()
        builder.add_ground_plane(cfg=cfg_shape(mu=cfg.box_friction), label="ground")
        builder.replicate(world, n, separate_worlds=not use_c,
                          xforms=[wp.transform((float(x), float(y), 0.0), wp.quat_identity()) for x, y in self._offsets])
        self.model = model = builder.finalize(device=device)
        self.layout = layout = LeggedLayout(n, g, shapes_per_robot, scenery)
        if model.body_count != n * layout.bodies_per_world or model.shape_count != 1 + n * layout.shapes_per_world:
            raise RuntimeError("Newton's replicated legged scene differs from LeggedLayout; the scene cannot be indexed")
        # no contact gap in MuJoCo (either library): Newton's default shape gap (0.1 m) becomes
        # MuJoCo's geom_gap, under which MuJoCo finds contacts up to 0.1 m apart only to exclude
        # them from the constraints (5x the contacts of a standing robot, about 20 % of mj_step;
        # on MuJoCo Warp they overflowed its default 48 contacts per world); the contact-flag
        # shapes get their own gap below
        model.shape_gap.zero_()
        if use_c:
            # MuJoCo's C library steps; Newton still sizes MuJoCo Warp's sparse Jacobian, by a Python
            # loop over all body pairs (num_envs^2) unless njmax_nnz is given: an ample fixed size
            sizes = {"njmax_nnz": 4096 * n}
        else:
            # per world: 8 feet and the box on the ground (up to 8), robot-box and robot-robot
            # touches; 4 constraint rows per contact (pyramidal cone, condim 3) and joint limits
            sizes = {"nconmax": MJW_CONTACTS_PER_WORLD, "njmax": 4 * MJW_CONTACTS_PER_WORLD + 64}
        opts = {k: v for k, v in (("iterations", cfg.mujoco_iterations), ("ls_iterations", cfg.mujoco_ls_iterations)) if v}
        opts |= {"solver": cfg.mujoco_solver, "jacobian": cfg.mujoco_jacobian, "integrator": cfg.mujoco_integrator}
        if use_c and cfg.mujoco_jacobian == "dense" and n > 1:
            raise ValueError(f"mujoco_jacobian='dense' with MuJoCo's C library needs num_envs=1, got {n}: it holds all environments "
                             "in one world, and a dense Jacobian of that world's size is refused (MuJoCo Warp: nv at most 60); "
                             "use 'auto' or 'sparse', or mujoco='warp'")
        # kinematic_switchable_roots=False: no inactive weld per free root (box, trunks); the landmarks
        # are massless kinematic roots, so MuJoCo drives them as mocap bodies (no degrees of freedom,
        # no weld constraint): 42 degrees of freedom per world instead of 48, no equality constraints
        self.solver = _SolverMuJoCo(model, use_mujoco_cpu=use_c, own_masks=use_c, kinematic_switchable_roots=False, **sizes, **opts)
        if use_c:
            self._set_collision_masks(layout)
        self.state_0, self.state_1 = model.state(), model.state()
        self.control = model.control()

        # Newton's collision pipeline serves only the contact flags: trunk and hip shapes against the
        # box and against the other robot's
        gap = model.shape_gap.numpy()
        r0, r1 = layout.robot_shapes(0), layout.robot_shapes(1)
        box_shapes = layout.shape_index("box")
        label = np.array(model.shape_label)
        upper = np.array([not (lbl.endswith("_foot") or lbl.endswith("_calf") or lbl.endswith("_thigh")) for lbl in label])
        pairs = []
        for e in range(n):
            a0 = [s for s in r0[e] if upper[s]]
            a1 = [s for s in r1[e] if upper[s]]
            pairs += [(min(s, box_shapes[e]), max(s, box_shapes[e])) for s in a0 + a1]
            pairs += [(min(s, t), max(s, t)) for s in a0 for t in a1]
            gap[a0 + a1 + [box_shapes[e]]] = FLAG_GAP
        model.shape_gap.assign(gap)  # after the solver is built: MuJoCo keeps its own margins
        self.collision = newton.CollisionPipeline(
            model, broad_phase="explicit", shape_pairs_filtered=wp.array(np.array(pairs, dtype=np.int32), dtype=wp.vec2i, device=device),
            requires_grad=False, rigid_contact_max=max(cfg.contact_capacity, 8 * len(pairs) + 256),
        )
        self.contacts = self.collision.contacts()

        role = np.full(model.shape_count, int(kernels.ROLE_OTHER), dtype=np.int32)
        role[box_shapes] = int(kernels.ROLE_BOX)
        role[r0[upper[r0]]] = int(kernels.ROLE_ROBOT0)
        role[r1[upper[r1]]] = int(kernels.ROLE_ROBOT1)
        shape_env = np.zeros(model.shape_count, dtype=np.int32)
        shape_env[1:] = np.arange(model.shape_count - 1) // layout.shapes_per_world

        # the task-level bodies and their free joints
        slots = np.concatenate([layout.box_bodies()[:, None], layout.robot_bodies().reshape(n, 2), layout.landmark_bodies()], 1)
        body_joint = np.full(model.body_count, -1)
        body_joint[model.joint_child.numpy()] = np.arange(model.joint_count)
        joints = body_joint[slots.reshape(-1)]
        ints = lambda v: wp.array(np.asarray(v, dtype=np.int32), dtype=wp.int32, device=device)  # noqa: E731
        self._slot_body = ints(slots.reshape(-1))
        self._slot_q = ints(model.joint_q_start.numpy()[joints])
        self._slot_dof = ints(model.joint_qd_start.numpy()[joints])
        offset3 = np.concatenate([self._offsets, np.zeros((n, 1), np.float32)], 1)
        self._slot_offset = wp.array(np.repeat(offset3, slots.shape[1], 0), dtype=wp.vec3, device=device)
        self._slots_per_env = slots.shape[1]
        self._roots = (self._slot_body, self._slot_q, self._slot_dof)
        # the environment of each articulation (box, robots, landmarks), for the resets' forward kinematics
        first_body = model.joint_child.numpy()[model.articulation_start.numpy()[:-1]]
        self._articulation_env = ints(first_body // layout.bodies_per_world)
        self._articulation_mask = wp.zeros(model.articulation_count, dtype=wp.bool, device=device)
        self._task_q = wp.zeros(slots.size, dtype=wp.transform, device=device)
        self._task_qd = wp.zeros(slots.size, dtype=wp.spatial_vector, device=device)
        self._all_envs = wp.ones(n, dtype=wp.bool, device=device)
        self._no_envs = wp.zeros(n, dtype=wp.bool, device=device)
        trunks = layout.robot_bodies()
        trunk_joints = body_joint[trunks]
        robot.bind(self.control, ints(trunks), ints(model.joint_q_start.numpy()[trunk_joints] + 7),
                   ints(model.joint_qd_start.numpy()[trunk_joints] + 6))
        # stand every robot on its feet (the first reset places them in the environments' scenes)
        self._gather()
        self._scatter(self._all_envs)
        newton.eval_fk(model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0)
        self._gather()
        return role, shape_env

    @property
    def env_origins(self) -> torch.Tensor:
        """[N, 3] [m] origin of each environment in ``state_0``: the tile grid (``physics.legged.TILE_SPACING``
        apart) on the CPU, where all environments share one Newton world; zero on CUDA."""
        offsets = torch.as_tensor(self._offsets, device=self.device)
        return torch.cat([offsets, torch.zeros(self.num_envs, 1, device=self.device)], 1)

    # bits of MuJoCo's contype / conaffinity (a pair collides when contype1 & conaffinity2 or
    # contype2 & conaffinity1 is nonzero)
    MASK_GROUND, MASK_BOX, MASK_ROBOT0, MASK_ROBOT1, MASK_SCENERY = 1, 2, 4, 8, 16

    def _set_collision_masks(self, layout: "LeggedLayout") -> None:
        """MuJoCo's collision masks on the tiled CPU scene: ground with box, robots and nothing else;
        box with ground, robots and scenery (landmarks, props); robot 0 with ground, box, scenery and
        robot 1 (no self-collision: a robot's bodies never collide with each other, as Newton's
        ``enable_self_collisions=False`` had it); robot 1 alike. These replace Newton's body-pair
        excludes (about 60 per robot, each one a linear search at build time). Environments are
        TILE_SPACING apart, so MuJoCo's broadphase never pairs shapes of different environments."""
        m = self.solver.mj_model
        G, B, R0, R1, S = self.MASK_GROUND, self.MASK_BOX, self.MASK_ROBOT0, self.MASK_ROBOT1, self.MASK_SCENERY
        kind = np.full(self.model.shape_count, S, dtype=np.int64)
        kind[0] = G
        kind[layout.shape_index("box")] = B
        kind[layout.robot_shapes(0).reshape(-1)] = R0
        kind[layout.robot_shapes(1).reshape(-1)] = R1
        affinity = {G: B | R0 | R1, B: G | R0 | R1 | S, R0: G | B | R1 | S, R1: G | B | R0 | S, S: B | R0 | R1}
        geom_shape = self.solver.mjc_geom_to_newton_shape.numpy()[0]
        for g in range(m.ngeom):
            if m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0:
                continue  # a geom that collides with nothing stays so
            k = int(kind[geom_shape[g]])
            m.geom_contype[g], m.geom_conaffinity[g] = k, affinity[k]

    def _task_state(self):
        return self._task_q, self._task_qd

    # ------------------------------------------------------------------ gather / scatter
    def _gather(self) -> None:
        wp.launch(legged.gather_task_bodies, dim=self._task_q.shape[0], device=self.device,
                  inputs=[self.state_0.body_q, self.state_0.body_qd, self._slot_body, self._slot_offset],
                  outputs=[self._task_q, self._task_qd])

    def _scatter(self, env_mask: wp.array) -> None:
        s = self.state_0
        wp.launch(legged.scatter_task_bodies, dim=self._task_q.shape[0], device=self.device,
                  inputs=[self._task_q, self._task_qd, self._slot_body, self._slot_offset, self._slot_q, self._slot_dof,
                          env_mask, self._slots_per_env, wp.vec3(*self.robot_model.params.standing_pose)],
                  outputs=[s.body_q, s.body_qd, s.joint_q, s.joint_qd])

    # ------------------------------------------------------------------ physics
    # TransportEnv.substep: clear forces, contact flags (and latching), the trot controller's leg
    # torques and the attachment forces, then SolverMuJoCo, which detects its own contacts:
    solver_contacts = None

    full_kinematics_every_substep = False
    """True: Newton's forward kinematics of every body after every substep (the reference for the
    test that the cheaper pull of ``_SolverMuJoCo.roots_only`` changes nothing)."""

    def _simulate(self) -> None:
        """One control step: write the task-level bodies into the state, ``substeps`` solver steps,
        the ground-touch check, and read the task-level bodies back."""
        self._scatter(self._no_envs)
        self._flags.zero_()
        s0, s1 = self.state_0, self.state_1
        last = self.cfg.substeps - 1
        for k in range(self.cfg.substeps):
            # the legs' body poses are read only by the contact flags' detection and at the end of
            # the step (ground touch, the caller): forward kinematics of every body only before those
            full = self.full_kinematics_every_substep or k == last or self.cfg.detects_at(k + 1)
            self.solver.roots_only = None if full else self._roots
            self.substep(s0, s1, detect=self.cfg.detects_at(k))
            s0, s1 = s1, s0
        self.solver.roots_only = None
        if s0 is not self.state_0:
            self.state_0.assign(s0)
        p = self.robot_model.params
        wp.launch(legged.ground_touch, dim=self.num_envs * 2, device=self.device,
                  inputs=[self.state_0.body_q, self._robot_body, wp.vec3(*p.trunk_half_extents), p.hip_radius, GROUND_TOUCH_TOLERANCE],
                  outputs=[self._downed])
        self._gather()

    def _write_state(self, mask: torch.Tensor, object_pose, robot_pose, goal_pos, goal_index) -> None:
        """As for ``base``, then the placed bodies go into the full state with both robots' legs at
        the standing pose at rest, and the bodies' poses follow by forward kinematics."""
        super()._write_state(mask, object_pose, robot_pose, goal_pos, goal_index)
        mask_wp = _wp(mask.contiguous())
        self._scatter(mask_wp)
        wp.launch(legged.articulation_mask_from_envs, dim=self._articulation_env.shape[0], device=self.device,
                  inputs=[mask_wp, self._articulation_env], outputs=[self._articulation_mask])
        newton.eval_fk(self.model, self.state_0.joint_q, self.state_0.joint_qd, self.state_0, mask=self._articulation_mask)
        self._downed.zero_()

    def set_box_params(self, mass=None, friction=None, robot_box_friction=None) -> None:
        """Not supported for ``robot='legged'`` yet: MuJoCo shares one ground geom among the
        environments on the CPU, and its contact constants follow Newton's per-shape values only
        through ``notify_model_changed``. Set ``EnvConfig.box_mass`` / ``box_friction`` instead."""
        raise NotImplementedError("set_box_params is not supported for robot='legged'; set EnvConfig.box_mass, "
                                  "box_friction and robot_box_friction when building the environment")


