"""Training renders for the built-in grounder: random layouts of the scenarios' objects.

A separate Newton model ("studio") holds, in each of ``views`` worlds, the ground and a pool of the
objects that the scenarios use (the pushed box, taller and shorter boxes, landmark cylinders,
chairs, a fridge, suitcases, two robots), built from the same :mod:`objects` builders and coloured
by the same rules. Each sample activates a random subset, places it in front of a camera with the
onboard camera's height and intrinsics (clustered sometimes), gives every object a random palette
colour and renders RGB with the same :class:`~colf_mb.perception.camera.NewtonRenderer`. The
renderer's shape index gives the per-pixel object (training labels only).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from colf_mb.perception import objects as ob
from colf_mb.perception.camera import MOUNT_HEIGHT, R_BASE_FROM_CV, CameraPose, CameraSpec, NewtonRenderer
from colf_mb.perception.vocabulary import COLORS
from physics.robots import BaseRobotParams
from physics.scene import ShapeSpec, add_shape_spec

PARKED_Z = -20.0
CAMERA_Z = BaseRobotParams().stance_height + MOUNT_HEIGHT
"""Camera height above the ground [m] of a standing robot."""


@dataclass(frozen=True)
class PoolObject:
    name: str
    category: str
    shapes: tuple[ShapeSpec, ...]
    radius: float
    """Footprint radius [m] used to keep objects apart."""
    height_class: str | None = None
    favourite: str | None = None
    """Colour drawn with extra probability (the scenarios' usual one)."""


def _robot_shapes(name: str) -> tuple[ShapeSpec, ...]:
    p = BaseRobotParams()
    hz = 0.5 * (p.envelope_top - p.envelope_bottom)
    return (ShapeSpec("box", (0.5 * p.length, 0.5 * p.width, hz), (0.0, 0.0, p.envelope_bottom + hz), label=f"{name}/body"),)


def default_pool() -> tuple[PoolObject, ...]:
    pool = [
        PoolObject("pbox", "box", ob.box_shapes("pbox"), 0.42, "short", "red"),
        PoolObject("sbox", "box", ob.box_shapes("sbox", ob.SHORT_BOX_SIZE), 0.43, "short"),
        PoolObject("tbox", "box", ob.box_shapes("tbox", ob.TALL_BOX_SIZE), 0.43, "tall"),
        PoolObject("mbox", "box", ob.box_shapes("mbox", (0.5, 0.5, 0.95)), 0.36, "tall"),
        PoolObject("fridge", "fridge", ob.fridge_shapes("fridge"), 0.5, None, "white"),
        PoolObject("robot0", "robot", _robot_shapes("robot0"), 0.34),
        PoolObject("robot1", "robot", _robot_shapes("robot1"), 0.34),
    ]
    pool += [PoolObject(f"cyl{i}", "cylinder", ob.cylinder_shapes(f"cyl{i}"), 0.31, None, "green") for i in range(3)]
    pool += [PoolObject(f"chair{i}", "chair", ob.chair_shapes(f"chair{i}"), 0.33) for i in range(3)]
    pool += [PoolObject(f"case{i}", "case", ob.case_shapes(f"case{i}"), 0.26) for i in range(3)]
    return tuple(pool)


class Studio:
    """Renders ``views`` random layouts per :meth:`sample` call (one Newton world each)."""

    def __init__(self, views: int = 32, spec: CameraSpec | None = None, pool: tuple[PoolObject, ...] | None = None,
                 seed: int = 0, device: str = "cpu"):
        import newton
        import warp as wp

        self.views, self.spec, self.pool = views, spec or CameraSpec(), pool or default_pool()
        self.rng = np.random.default_rng(seed)
        world = newton.ModelBuilder()
        cfg = newton.ModelBuilder.ShapeConfig()
        world.add_ground_plane(cfg=cfg, label="ground")
        for obj in self.pool:
            body = world.add_link(xform=_xform((0.0, 0.0, PARKED_Z), 0.0), is_kinematic=True, label=obj.name)
            for shape in obj.shapes:
                add_shape_spec(world, body, shape, cfg)
        builder = newton.ModelBuilder()
        builder.replicate(world, views)
        self.model = builder.finalize(device=device)
        self.state = self.model.state()
        self._body_q = wp.to_torch(self.state.body_q).view(views, len(self.pool), 7)
        names = [o.name for o in self.pool]
        labels = self.model.shape_label
        self.shape_object = np.array([names.index(ob.object_name(lab)) if ob.object_name(lab) in names else -1 for lab in labels])
        self.shape_world = self.model.shape_world.numpy()
        self.shape_trim = np.array([ob.is_trim(lab) for lab in labels])
        self.category = [o.category for o in self.pool]
        self.height_class = [o.height_class for o in self.pool]
        self.renderer = NewtonRenderer(self.model, self.spec, views)
        self._palette = np.array([ob.PALETTE[c] for c in COLORS], dtype=np.float32)

    # ----------------------------------------------------------------- layouts
    def _colours(self) -> np.ndarray:
        """Colour index [views, P] per object (robots get the robot colour at render time)."""
        col = self.rng.integers(0, len(COLORS), (self.views, len(self.pool)))
        for p, obj in enumerate(self.pool):
            if obj.favourite is not None:
                fav = self.rng.random(self.views) < 0.35
                col[fav, p] = COLORS.index(obj.favourite)
        return col

    def _layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Active mask [P], object positions [P, 2] and yaws [P] in the camera's frame (camera at the
        origin looking along +x)."""
        p = len(self.pool)
        rng = self.rng
        active = rng.random(p) < rng.uniform(0.2, 0.6)
        order = rng.permutation(p)
        pos = np.zeros((p, 2))
        placed: list[int] = []
        clustered = rng.random() < 0.3
        centre = _polar(rng.uniform(1.5, 4.5), rng.uniform(-0.5, 0.5))
        for k in order:
            if not active[k]:
                continue
            r = self.pool[k].radius
            gap = rng.uniform(0.02, 0.15) if clustered else rng.uniform(0.1, 0.8)
            for _ in range(40):
                cand = centre + _polar(rng.uniform(0, 1.4), rng.uniform(-math.pi, math.pi)) if clustered and rng.random() < 0.7 \
                    else _polar(rng.uniform(0.8, 6.5), rng.uniform(-1.0, 1.0))
                if np.hypot(*cand) < r + 0.45:  # in front of the camera body
                    continue
                if all(np.hypot(*(cand - pos[j])) > r + self.pool[j].radius + gap for j in placed):
                    pos[k] = cand
                    placed.append(k)
                    break
            else:
                active[k] = False
        return active, pos, rng.uniform(-math.pi, math.pi, p)

    def sample(self) -> dict:
        """Render one batch. Returns rgb uint8 [V, H, W, 3], objects int64 [V, H, W] (pool index per
        pixel, -1: floor or sky) and colour int64 [V, P] (index into ``COLORS``)."""
        v, p = self.views, len(self.pool)
        colours = self._colours()
        body_q = torch.zeros(v, p, 7)
        body_q[..., 2] = PARKED_Z
        body_q[..., 6] = 1.0
        cam_yaw = self.rng.uniform(-math.pi, math.pi, v)
        for w in range(v):
            active, pos, yaw = self._layout()
            c, s = math.cos(cam_yaw[w]), math.sin(cam_yaw[w])
            world_xy = pos @ np.array([[c, s], [-s, c]])
            body_q[w, active, 0] = torch.as_tensor(world_xy[active, 0], dtype=torch.float32)
            body_q[w, active, 1] = torch.as_tensor(world_xy[active, 1], dtype=torch.float32)
            body_q[w, active, 2] = 0.0
            yaw_t = torch.as_tensor(yaw[active], dtype=torch.float32)
            body_q[w, active, 5] = (0.5 * yaw_t).sin()
            body_q[w, active, 6] = (0.5 * yaw_t).cos()
        self._body_q.copy_(body_q)
        self._apply_colours(colours)
        pose = self._camera_pose(cam_yaw)
        rgb, _, shapes = self.renderer.render(self.state, pose, torch.arange(v), shape_index=True)
        objects = torch.full_like(shapes, -1)
        hit = shapes >= 0
        objects[hit] = torch.as_tensor(self.shape_object)[shapes[hit]]
        return {"rgb": rgb, "objects": objects, "colour": torch.as_tensor(colours)}

    def _apply_colours(self, colours: np.ndarray) -> None:
        obj = self.shape_object
        rgb = np.tile(np.array(ob.NEUTRAL["ground"], dtype=np.float32), (len(obj), 1))
        named = obj >= 0
        rgb[named] = self._palette[colours[self.shape_world[named], obj[named]]]
        robots = np.isin(obj, [i for i, c in enumerate(self.category) if c == "robot"])
        rgb[robots] = ob.NEUTRAL["robot"]
        rgb[self.shape_trim & named] = ob.NEUTRAL["trim"]
        self.model.shape_color.assign(rgb)

    def _camera_pose(self, yaw: np.ndarray) -> CameraPose:
        """Onboard-camera poses: height of a standing robot (+-2 cm), small pitch and roll (+-2.5 deg)."""
        v = self.views
        z = CAMERA_Z + self.rng.uniform(-0.02, 0.02, v)
        pitch, roll = self.rng.uniform(-0.045, 0.045, (2, v))
        rot = torch.as_tensor(np.stack([_rot_z(a) @ _rot_y(b) @ _rot_x(c) for a, b, c in zip(yaw, pitch, roll)]), dtype=torch.float32)
        position = torch.zeros(v, 3)
        position[:, 2] = torch.as_tensor(z, dtype=torch.float32)
        return CameraPose(position, rot @ R_BASE_FROM_CV)


def _xform(pos, yaw):
    import warp as wp

    return wp.transform(pos, wp.quat_from_axis_angle(wp.vec3(0.0, 0.0, 1.0), float(yaw)))


def _polar(r: float, a: float) -> np.ndarray:
    return np.array([r * math.cos(a), r * math.sin(a)])


def _rot_z(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rot_y(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_x(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
