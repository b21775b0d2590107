"""The Newton scene: per world a ground plane, the box, two robots and the goal landmarks.

One world is built with :class:`newton.ModelBuilder` and replicated ``num_envs`` times. Body order
inside each world (see :class:`SceneLayout`): box, robot 0 (leader), robot 1 (follower), landmarks.
SI units, z up.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import newton
import numpy as np
import warp as wp

from physics import kernels
from physics.robots import RobotModel

BOX_SIZE = (0.59, 0.59, 0.35)
"""Box extents [m] (x, y, z)."""
LANDMARK_RADIUS = 0.3
"""Goal landmark (cylinder) radius [m]."""
LANDMARK_HEIGHT = 0.8
"""Goal landmark height [m]."""
PARKED_Z = -20.0
"""z [m] of a landmark that is only a point goal: parked below the ground, far from every shape."""


CONTACT_STIFFNESS_PER_KG = 5.0e4 / 11.0
"""[N/(m kg)] normal stiffness ke of the box's and ground's shapes per kg of box mass: the box's
contact and rocking frequencies, and so omega*dt of the explicit update, stay those of the 11 kg box
(ke = 5e4) for every mass; a fixed ke made a 5 kg box chatter on its corners when pushed."""
CONTACT_DAMPING_PER_KG = 150.0 / 11.0
"""[N s/(m kg)] normal damping kd of the box's and ground's shapes per kg of box mass (same reason)."""

FRICTION_GAIN_PER_KG = 20.0
"""[N s/(m kg)] viscous friction gain kf of the box's and ground's shapes per kg of box mass.

SemiImplicit regularises Coulomb friction: below the slip speed mu F_n / kf friction is viscous
(F = kf v per contact). With the box on its four corner contacts the yaw mode has effective mass
m/3, so the explicit update is stable only for kf < m / (6 dt) = 33 m at dt = 5 ms; kf = 20 m keeps
a margin for every box mass and makes the slip speed mass-independent (mu g / 80 = 6 cm/s at
mu = 0.5). Known limitation: a push below the Coulomb limit creeps the box at F / (4 kf)
instead of not moving it."""


CONTACT_GAP = {"ground": 0.0, "box": 0.1, "robot": 0.03, "landmark": 0.1, "prop": 0.1}
"""[m] Newton contact-detection gap per shape kind; a pair's gap is the sum of its two shapes' gaps
(box-ground 0.1, robot-box 0.13, robot-robot 0.06, robot-ground 0.03, landmark-box 0.2). A contact
found within the gap but not touching carries no force (SemiImplicit returns for a positive
separation), so the gaps only decide which pairs are detected early enough: with detection once per
control step (``EnvConfig.collision_interval``) each pair's gap exceeds how far its shapes can
approach in 20 ms (robots and box at most 1 m/s each: 4 cm). Newton's default, 0.1 per shape, made
each standing robot, whose envelope floats 5 cm above the ground, keep four inert contacts with the
ground in every world and step: 8 of a resting world's 12 contacts, each evaluated at every substep."""


@dataclass(frozen=True)
class ContactMaterial:
    """Penalty-contact constants of Newton's SemiImplicit contact model (per shape; Newton averages
    the two shapes' values for a pair). Chosen for stability at dt = 5 ms:

    - ke: the resting 11 kg box sinks 0.54 mm; the box's rocking mode (about 230 rad/s on its
      corners) keeps omega*dt near 1 at 4 substeps of 50 Hz.
    - kd: damping ratio ~0.2 on the box's four corner contacts; explicit damping bounds it
      (kd r^2 dt / I < 1 for the rocking mode).
    - kf: robots' shapes; the box's and the ground's scale with the box mass (see
      :data:`FRICTION_GAIN_PER_KG`).
    """

    ke: float = 5.0e4
    kd: float = 150.0
    kf: float = 200.0


@dataclass(frozen=True)
class ShapeSpec:
    """A primitive of a scenario's landmark appearance or of a static prop (see
    :class:`physics.scenarios.Scenario`).

    ``kind`` is ``box`` (``size`` = half extents hx, hy, hz [m]) or ``cylinder`` (``size`` = radius,
    half height [m], axis z). ``pos`` [m] is the shape's centre: for a landmark's shape relative to
    the landmark's ground point (z up from the ground), for a prop in the world frame. ``yaw`` [rad]
    about z. ``label`` names the shape in ``model.shape_label`` (the perception layer colours and
    groups shapes by label). ``collide``/``visible``: Newton collision and camera visibility.
    """

    kind: str
    size: tuple[float, ...]
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float = 0.0
    label: str = "prop"
    collide: bool = True
    visible: bool = True

    def __post_init__(self) -> None:
        expected = {"box": 3, "cylinder": 2}
        if self.kind not in expected:
            raise ValueError(f"unknown shape kind {self.kind!r}; valid choices: {', '.join(expected)}")
        if len(self.size) != expected[self.kind] or min(self.size) <= 0:
            raise ValueError(f"{self.kind} size must be {expected[self.kind]} positive numbers [m], got {self.size!r}")


def add_shape_spec(builder: newton.ModelBuilder, body: int, spec: ShapeSpec, cfg: newton.ModelBuilder.ShapeConfig,
                   z_offset: float = 0.0) -> int:
    """Add ``spec`` to ``body`` (-1: static) with a copy of ``cfg`` that carries its collision and
    visibility flags; ``z_offset`` [m] is added to ``spec.pos`` z. Returns the shape index."""
    cfg = cfg.copy()
    cfg.has_shape_collision = spec.collide
    cfg.has_particle_collision = spec.collide
    cfg.is_visible = spec.visible
    x, y, z = spec.pos
    q = wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), float(spec.yaw))
    xform = wp.transform((x, y, z + z_offset), q)
    if spec.kind == "box":
        hx, hy, hz = spec.size
        return builder.add_shape_box(body, xform=xform, hx=hx, hy=hy, hz=hz, cfg=cfg, label=spec.label)
    radius, half_height = spec.size
    return builder.add_shape_cylinder(body, xform=xform, radius=radius, half_height=half_height, cfg=cfg, label=spec.label)


@dataclass(frozen=True)
class SceneLayout:
    """Where each entity sits in Newton's arrays."""

    num_envs: int
    num_landmarks: int
    extra_shapes: int = 0
    """Shapes per world beyond the default one cylinder per landmark (scenario landmark shapes and
    props); they follow the robots' shapes, so the indices of ground, box and robots do not move."""

    @property
    def bodies_per_world(self) -> int:
        return 3 + self.num_landmarks

    def box_bodies(self) -> np.ndarray:
        return np.arange(self.num_envs) * self.bodies_per_world

    def robot_bodies(self) -> np.ndarray:
        """Robot body index for robot ``env * 2 + i``."""
        return (self.box_bodies()[:, None] + np.array([1, 2])[None, :]).reshape(-1)

    def landmark_bodies(self) -> np.ndarray:
        """[num_envs, num_landmarks] landmark body indices."""
        return self.box_bodies()[:, None] + 3 + np.arange(self.num_landmarks)[None, :]

    def world0_shapes(self) -> np.ndarray:
        """Shape indices of the first environment's scene, ground included."""
        return np.arange(self.shapes_per_world)

    @property
    def shapes_per_world(self) -> int:
        return len(self.CORE_SHAPES) + self.num_landmarks + self.extra_shapes

    CORE_SHAPES = ("ground", "box", "robot0", "robot1")
    """The first shapes of every world, in build order; the scenery (landmarks' shapes, props) follows."""

    def shape_index(self, name: str) -> np.ndarray:
        """Shape indices [num_envs] of ``ground``, ``box``, ``robot0`` or ``robot1`` (build order)."""
        return np.arange(self.num_envs) * self.shapes_per_world + self.CORE_SHAPES.index(name)

    def scenery_shapes(self) -> tuple[np.ndarray, int]:
        """First scenery shape index [num_envs] of each world and the scenery shapes per world."""
        core = len(self.CORE_SHAPES)
        return np.arange(self.num_envs) * self.shapes_per_world + core, self.shapes_per_world - core

    def landmark_bodies(self) -> np.ndarray:
        """[num_envs, num_landmarks]"""
        return self.box_bodies()[:, None] + 3 + np.arange(self.num_landmarks)[None, :]


def robot_shape_mu(box_friction: float, robot_box_friction: float) -> float:
    """Per-shape friction of the robots so that Newton's pair average with the box is ``robot_box_friction``."""
    mu = 2.0 * robot_box_friction - box_friction
    if mu < 0.0:
        raise ValueError(
            f"robot_box_friction={robot_box_friction} with box_friction={box_friction} is not representable: "
            "Newton averages the two shapes' friction, so robot_box_friction must be at least box_friction / 2"
        )
    return mu


def build_scene(
    num_envs: int,
    num_landmarks: int,
    robot: RobotModel,
    box_mass: float,
    box_friction: float,
    robot_box_friction: float,
    device: str,
    material: ContactMaterial = ContactMaterial(),
    requires_grad: bool = False,
    landmark_shapes: Sequence[Sequence[ShapeSpec]] = (),
    props: Sequence[ShapeSpec] = (),
    landmarks_collide: bool = True,
) -> tuple[newton.Model, SceneLayout, np.ndarray, np.ndarray]:
    """Build and finalize the replicated scene.

    ``landmark_shapes`` (one non-empty sequence per landmark, or empty for the default cylinders)
    replaces each landmark's cylinder by the given shapes on the landmark's kinematic body;
    ``props`` adds static shapes in every world (see :class:`ShapeSpec`). ``landmarks_collide``
    False builds the landmarks' shapes without collision: a point-goal scenario parks them below the
    ground, where each would otherwise keep three contacts with the ground plane in every substep.

    Returns the model, its layout, and per-shape ``role`` (see :mod:`physics.kernels`) and ``env``
    arrays used to interpret Newton's contacts. ``requires_grad`` gives the model's and its states'
    float arrays gradient buffers (differentiable rollouts, :mod:`physics.diff`).
    """
    def shape_cfg(mu: float, kind: str, density: float = 0.0, kf: float = material.kf, ke: float = material.ke,
                  kd: float = material.kd) -> newton.ModelBuilder.ShapeConfig:
        return newton.ModelBuilder.ShapeConfig(ke=ke, kd=kd, kf=kf, mu=mu, density=density, gap=CONTACT_GAP[kind])

    box_contact = {"kf": FRICTION_GAIN_PER_KG * box_mass, "ke": CONTACT_STIFFNESS_PER_KG * box_mass,
                   "kd": CONTACT_DAMPING_PER_KG * box_mass}
    world = newton.ModelBuilder()
    world.add_ground_plane(cfg=shape_cfg(box_friction, "ground", **box_contact), label="ground")
    hx, hy, hz = (0.5 * s for s in BOX_SIZE)
    box = world.add_link(xform=wp.transform((0.0, 0.0, hz), wp.quat_identity()), label="box")
    world.add_shape_box(
        box, hx=hx, hy=hy, hz=hz, cfg=shape_cfg(box_friction, "box", density=float(box_mass / np.prod(BOX_SIZE)), **box_contact), label="box"
    )
    mu_robot = robot_shape_mu(box_friction, robot_box_friction)
    for i, y in enumerate((-1.5, 1.5)):
        robot.add_to_builder(world, -2.0, y, f"robot{i}", shape_cfg(mu_robot, "robot"))
    if landmark_shapes and (len(landmark_shapes) != num_landmarks or not all(landmark_shapes)):
        raise ValueError(f"landmark_shapes must give at least one shape for each of the {num_landmarks} landmarks")
    for k in range(num_landmarks):
        mark = world.add_link(
            xform=wp.transform((3.0, 2.0 * k, PARKED_Z), wp.quat_identity()), is_kinematic=True, label=f"landmark{k}"
        )
        default = (ShapeSpec("cylinder", (LANDMARK_RADIUS, 0.5 * LANDMARK_HEIGHT), (0.0, 0.0, 0.5 * LANDMARK_HEIGHT), label="landmark"),)
        for spec in landmark_shapes[k] if landmark_shapes else default:
            # the landmark's body origin sits LANDMARK_HEIGHT / 2 above the ground (see TransportEnv._write_state)
            spec = dataclasses.replace(spec, collide=spec.collide and landmarks_collide)
            add_shape_spec(world, mark, spec, shape_cfg(box_friction, "landmark"), z_offset=-0.5 * LANDMARK_HEIGHT)
    for spec in props:
        add_shape_spec(world, -1, spec, shape_cfg(box_friction, "prop"))

    builder = newton.ModelBuilder()
    builder.replicate(world, num_envs)
    model = builder.finalize(device=device, requires_grad=requires_grad)
    extra = sum(len(shapes) for shapes in landmark_shapes) - (num_landmarks if landmark_shapes else 0) + len(props)
    layout = SceneLayout(num_envs, num_landmarks, extra)
    role, env = _shape_roles(model, layout)
    _check_layout(model, layout)
    return model, layout, role, env


def movable_contact_pairs(model: newton.Model) -> wp.array:
    """The model's candidate shape pairs [P] (vec2i) less those in which neither shape is on a
    dynamic body (ground, props and kinematic landmarks against each other). Such a contact moves
    nothing, yet Newton's explicit broad phase keeps it (``include_static_kinematic_pairs``
    filters only inside the kernel), so each standing landmark would keep contacts with the
    ground in every substep."""
    pairs = model.shape_contact_pairs.numpy().reshape(-1, 2)
    body = model.shape_body.numpy()
    dynamic_body = (model.body_flags.numpy() & int(newton.BodyFlags.DYNAMIC)) != 0
    dynamic_shape = np.where(body >= 0, dynamic_body[np.maximum(body, 0)], False)
    keep = dynamic_shape[pairs[:, 0]] | dynamic_shape[pairs[:, 1]]
    return wp.array(pairs[keep], dtype=wp.vec2i, device=model.device)


def _check_layout(model: newton.Model, layout: SceneLayout) -> None:
    """The index arithmetic of :class:`SceneLayout` must match what replicate() built."""
    shape_body = model.shape_body.numpy()
    ok = (
        model.body_count == layout.num_envs * layout.bodies_per_world
        and model.shape_count == layout.num_envs * layout.shapes_per_world
        and (shape_body[layout.shape_index("ground")] == -1).all()
        and (shape_body[layout.shape_index("box")] == layout.box_bodies()).all()
        and (shape_body[layout.shape_index("robot1")] == layout.robot_bodies()[1::2]).all()
    )
    if not ok:
        raise RuntimeError("Newton's replicated body/shape order differs from SceneLayout; the scene cannot be indexed")


def _shape_roles(model: newton.Model, layout: SceneLayout) -> tuple[np.ndarray, np.ndarray]:
    shape_body = model.shape_body.numpy()
    per_world = layout.bodies_per_world
    local = np.where(shape_body >= 0, shape_body % per_world, -1)
    role = np.full(model.shape_count, int(kernels.ROLE_OTHER), dtype=np.int32)
    role[local == 0] = int(kernels.ROLE_BOX)
    role[local == 1] = int(kernels.ROLE_ROBOT0)
    role[local == 2] = int(kernels.ROLE_ROBOT1)
    env = np.where(shape_body >= 0, shape_body // per_world, 0).astype(np.int32)
    return role, env
