"""Looks of the scene's objects (colour, category, height class) and primitive-built furniture.

The camera renders Newton shapes with display colours; this module decides them. A shape's label
(``model.shape_label``) is ``<object>`` or ``<object>/<part>``; the object's :class:`ObjectLook`
gives its colour and what the grounding vocabulary calls it. The environment's own shapes are
labelled ``ground``, ``box``, ``robot0_envelope``, ``robot1_envelope`` and ``landmark``
(see :mod:`physics.scene`); scenarios add their own labelled shapes (:class:`physics.scene.ShapeSpec`).

Furniture builders return :class:`~physics.scene.ShapeSpec` tuples whose positions are relative to
the object's ground point (z up from the ground) [m].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from physics.scene import BOX_SIZE, LANDMARK_HEIGHT, LANDMARK_RADIUS, ShapeSpec

PALETTE: dict[str, tuple[float, float, float]] = {
    "red": (0.80, 0.08, 0.08),
    "green": (0.10, 0.62, 0.15),
    "blue": (0.12, 0.25, 0.85),
    "yellow": (0.95, 0.85, 0.10),
    "white": (0.93, 0.93, 0.93),
    "orange": (0.97, 0.48, 0.05),
    "purple": (0.52, 0.14, 0.68),
    "brown": (0.42, 0.25, 0.10),
    "grey": (0.50, 0.50, 0.52),
}
"""Named display colours (sRGB in [0, 1]) that the grounding vocabulary knows."""

NEUTRAL: dict[str, tuple[float, float, float]] = {
    "ground": (0.66, 0.63, 0.58),
    "robot": (0.20, 0.20, 0.23),
    "trim": (0.15, 0.15, 0.15),
}
"""Colours of things no instruction names (the floor, the robots, handles)."""
TRIM_PARTS = ("gap", "handle", "post", "grip")
"""Parts drawn in the trim colour whatever the object's colour (a fridge's handle, a case's grip)."""

CATEGORIES = ("box", "cylinder", "chair", "fridge", "case")
"""Object categories of the grounding vocabulary."""
HEIGHT_CLASSES = ("tall", "short")
"""Height words; only boxes carry one (short: at most 0.6 m, tall: at least 0.9 m)."""


@dataclass(frozen=True)
class ObjectLook:
    """What an object looks like and what it is called: ``category`` (one of :data:`CATEGORIES`, or
    ``robot``/``ground``), ``color`` (a key of :data:`PALETTE`, or of :data:`NEUTRAL` for robot and
    ground), ``height_class`` (``tall``/``short``/None)."""

    category: str
    color: str
    height_class: str | None = None

    def __post_init__(self) -> None:
        valid = (*CATEGORIES, "robot", "ground")
        if self.category not in valid:
            raise ValueError(f"unknown category {self.category!r}; valid choices: {', '.join(valid)}")
        if self.color not in PALETTE and self.color not in NEUTRAL:
            raise ValueError(f"unknown colour {self.color!r}; valid choices: {', '.join((*PALETTE, *NEUTRAL))}")
        if self.height_class not in (None, *HEIGHT_CLASSES):
            raise ValueError(f"height_class must be None or one of {HEIGHT_CLASSES}, got {self.height_class!r}")

    @property
    def rgb(self) -> tuple[float, float, float]:
        return PALETTE.get(self.color) or NEUTRAL[self.color]

    @property
    def nameable(self) -> bool:
        """Can an instruction refer to it (robots and the floor cannot)."""
        return self.category in CATEGORIES


GROUND = ObjectLook("ground", "ground")
ROBOT = ObjectLook("robot", "robot")

ENV_LOOKS: dict[str, ObjectLook] = {
    "ground": GROUND,
    "box": ObjectLook("box", "red", "short"),
    "robot0_envelope": ROBOT,
    "robot1_envelope": ROBOT,
    "robot0": ROBOT,  # the legged robots' parts: robot0/trunk, robot0/FR_calf, ...
    "robot1": ROBOT,
    "landmark": ObjectLook("cylinder", "green"),
}
"""Looks of the environment's own shapes (the pushed box is red, landmark cylinders green)."""


def object_name(label: str) -> str:
    """Object part of a shape label: ``chair0/seat`` -> ``chair0``."""
    return label.split("/", 1)[0]


def is_trim(label: str) -> bool:
    """Is the shape ``label`` a trim part (see :data:`TRIM_PARTS`)."""
    return "/" in label and label.split("/", 1)[1].startswith(TRIM_PARTS)


def shape_rgb(label: str, look: ObjectLook) -> tuple[float, float, float]:
    """Display colour of the shape ``label`` of an object that looks like ``look``."""
    return NEUTRAL["trim"] if is_trim(label) else look.rgb


def _box(name: str, part: str, hx: float, hy: float, hz: float, x: float = 0.0, y: float = 0.0, z: float | None = None,
         collide: bool = False) -> ShapeSpec:
    """A box part standing on the ground unless ``z`` (its centre height [m]) is given."""
    return ShapeSpec("box", (hx, hy, hz), (x, y, hz if z is None else z), label=f"{name}/{part}", collide=collide)


def collision_core(name: str, half_x: float, half_y: float, height: float) -> ShapeSpec:
    """An invisible box footprint that carries an object's collision (visual parts do not collide:
    the box then stops at the furniture's footprint instead of sliding under a seat)."""
    return ShapeSpec("box", (half_x, half_y, 0.5 * height), (0.0, 0.0, 0.5 * height), label=f"{name}/core", visible=False)


def chair_shapes(name: str) -> tuple[ShapeSpec, ...]:
    """A chair: seat 0.46 x 0.46 m at 0.45 m, four legs, a backrest to 0.90 m on its -x side."""
    s, t, seat_z, back_top = 0.23, 0.025, 0.45, 0.90
    legs = tuple(
        _box(name, f"leg{i}", 0.02, 0.02, 0.5 * (seat_z - t), x=sx * (s - 0.02), y=sy * (s - 0.02))
        for i, (sx, sy) in enumerate(((1, 1), (1, -1), (-1, 1), (-1, -1)))
    )
    seat = _box(name, "seat", s, s, t, z=seat_z)
    back_h = 0.5 * (back_top - seat_z - t)
    back = _box(name, "back", 0.02, s, back_h, x=-(s - 0.02), z=seat_z + t + back_h)
    return (*legs, seat, back, collision_core(name, s, s, back_top))


def fridge_shapes(name: str) -> tuple[ShapeSpec, ...]:
    """A fridge: 0.70 x 0.70 x 1.80 m cabinet with a door gap and a handle on its +x face."""
    cabinet = _box(name, "cabinet", 0.35, 0.35, 0.90, collide=True)
    gap = _box(name, "gap", 0.005, 0.34, 0.008, x=0.352, z=1.15)
    handle = _box(name, "handle", 0.02, 0.02, 0.25, x=0.37, y=0.25, z=1.05)
    return cabinet, gap, handle


def case_shapes(name: str) -> tuple[ShapeSpec, ...]:
    """A suitcase standing upright: 0.45 x 0.26 x 0.66 m shell with a pull handle on top."""
    shell = _box(name, "shell", 0.225, 0.13, 0.33, collide=True)
    posts = tuple(_box(name, f"post{i}", 0.012, 0.012, 0.06, y=sy * 0.08, z=0.72) for i, sy in enumerate((1, -1)))
    grip = _box(name, "grip", 0.015, 0.10, 0.012, z=0.79)
    return (shell, *posts, grip)


def cylinder_shapes(name: str, radius: float = LANDMARK_RADIUS, height: float = LANDMARK_HEIGHT) -> tuple[ShapeSpec, ...]:
    """A standing cylinder (the environment's landmark by default: r 0.3 m, h 0.8 m)."""
    return (ShapeSpec("cylinder", (radius, 0.5 * height), (0.0, 0.0, 0.5 * height), label=f"{name}/body"),)


def box_shapes(name: str, size: tuple[float, float, float] = BOX_SIZE) -> tuple[ShapeSpec, ...]:
    """A box of extents ``size`` [m] standing on the ground (the pushed box by default)."""
    return (_box(name, "body", 0.5 * size[0], 0.5 * size[1], 0.5 * size[2], collide=True),)


TALL_BOX_SIZE = (0.60, 0.60, 1.20)
SHORT_BOX_SIZE = (0.60, 0.60, 0.50)


def placed(shapes: tuple[ShapeSpec, ...], x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> tuple[ShapeSpec, ...]:
    """The object ``shapes`` turned by ``yaw`` [rad] about its ground point and moved to (x, y) [m]."""
    c, s = math.cos(yaw), math.sin(yaw)
    return tuple(
        replace(sh, pos=(x + c * sh.pos[0] - s * sh.pos[1], y + s * sh.pos[0] + c * sh.pos[1], sh.pos[2]), yaw=sh.yaw + yaw)
        for sh in shapes
    )
