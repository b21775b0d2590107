"""Onboard RGB-D cameras rendered by Newton's raytraced :class:`newton.sensors.SensorCamera`.

One camera per robot per environment, rigidly mounted ``mount_height`` = 0.40 m above the robot's
base (its body origin), looking along the base's x axis (forward). Pinhole model with horizontal and
vertical fields of view 1.5 rad and 1.0 rad. Two presets (:data:`CAMERAS`, ``--camera``):

- ``fast``: 96 x 56 px with the same fields of view (square pixels to 0.5 %), grounded as rendered;
- ``paper``: the CoLF paper's 1280 x 720 px, the RGB image resized to 224 x 224 (bilinear,
  antialiased) before grounding, as the paper does for CLIPSeg; depth stays at 1280 x 720.

Conventions (all tensors torch, SI units):

- pixel (row i, column j) has its centre at image coordinates (u, v) = (j + 0.5, i + 0.5) [px];
  principal point (cx, cy) = (W / 2, H / 2); fx = cx / tan(hfov / 2), fy = cy / tan(vfov / 2);
- camera frame "cv": x right, y down, z forward (OpenCV); ``depth`` is the forward (z) distance [m],
  ``inf`` where the ray hits nothing (sky);
- views are ordered ``[N, 2]`` (environment, robot 0 = leader / 1 = follower).

Newton's camera frame looks along -z with +y up (OpenGL); :func:`camera_transforms` converts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from colf_mb.perception.objects import ENV_LOOKS, ObjectLook, object_name, shape_rgb

MOUNT_HEIGHT = 0.40
"""Camera height above the robot's base origin [m]."""
HFOV, VFOV = 1.5, 1.0
"""Horizontal and vertical fields of view [rad]."""
SKY_RGB = (178, 196, 214)
"""Colour [0-255] of pixels whose ray hits nothing."""
AMBIENT_SKY, AMBIENT_GROUND = (0.40, 0.40, 0.43), (0.22, 0.22, 0.22)
"""Hemispheric ambient light (linear RGB): an indoor hall, so faces turned away from the key light
stay recognisable (Newton's default ambient is 0.2 / 0.05)."""

# Rotation from the camera "cv" frame (x right, y down, z forward) to the robot base (x forward,
# y left, z up): columns are the cv axes in base coordinates.
R_BASE_FROM_CV = torch.tensor([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
# cv -> Newton/OpenGL camera axes (x right, y up, z backward).
R_CV_TO_GL = torch.diag(torch.tensor([1.0, -1.0, -1.0]))


@dataclass(frozen=True)
class CameraSpec:
    """Pinhole camera: image size [px], fields of view [rad], mount height above the base [m]."""

    width: int = 96
    height: int = 56
    hfov: float = HFOV
    vfov: float = VFOV
    mount_height: float = MOUNT_HEIGHT
    grounding_size: tuple[int, int] | None = None
    """(height, width) [px] the RGB image is resized to before grounding; None: as rendered."""

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int) and self.width >= 8 and self.height >= 8):
            raise ValueError(f"camera width and height must be integers >= 8 px, got {self.width} x {self.height}")
        g = self.grounding_size
        if g is not None and not (len(g) == 2 and all(isinstance(x, int) and x >= 8 for x in g)):
            raise ValueError(f"grounding_size must be None or (height, width) integers >= 8 px, got {g!r}")
        for name in ("hfov", "vfov"):
            if not 0.0 < getattr(self, name) < math.pi:
                raise ValueError(f"{name} must be in (0, pi) rad, got {getattr(self, name)}")

    @property
    def fx(self) -> float:
        return 0.5 * self.width / math.tan(0.5 * self.hfov)

    @property
    def fy(self) -> float:
        return 0.5 * self.height / math.tan(0.5 * self.vfov)

    @property
    def cx(self) -> float:
        return 0.5 * self.width

    @property
    def cy(self) -> float:
        return 0.5 * self.height

    def intrinsics(self) -> torch.Tensor:
        """K [3, 3] [px]."""
        return torch.tensor([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def pixel_rays_cv(self) -> torch.Tensor:
        """Unnormalised ray directions [H, W, 3] (z = 1) of the pixel centres, cv frame."""
        u = torch.arange(self.width, dtype=torch.float32) + 0.5
        v = torch.arange(self.height, dtype=torch.float32) + 0.5
        vv, uu = torch.meshgrid(v, u, indexing="ij")
        return torch.stack([(uu - self.cx) / self.fx, (vv - self.cy) / self.fy, torch.ones_like(uu)], -1)


    @property
    def label(self) -> str:
        """``W x H`` (and ``-> h x w`` where the image is resized before grounding)."""
        size = f"{self.width}x{self.height}"
        return size if self.grounding_size is None else f"{size}->{self.grounding_size[1]}x{self.grounding_size[0]}"


FAST_CAMERA = CameraSpec()
"""96 x 56 px, grounded as rendered (``--camera fast``)."""
PAPER_CAMERA = CameraSpec(width=1280, height=720, grounding_size=(224, 224))
"""The paper's 1280 x 720 px, resized to 224 x 224 before grounding (``--camera paper``)."""
CAMERAS = {"fast": FAST_CAMERA, "paper": PAPER_CAMERA}


def camera_spec(camera: "str | CameraSpec") -> CameraSpec:
    """A :class:`CameraSpec` from a preset name of :data:`CAMERAS` (or a spec, returned as is)."""
    if isinstance(camera, CameraSpec):
        return camera
    if camera not in CAMERAS:
        raise ValueError(f"unknown camera {camera!r}; valid choices: {', '.join(CAMERAS)}")
    return CAMERAS[camera]


def grounding_images(rgb: torch.Tensor, spec: CameraSpec) -> torch.Tensor:
    """uint8 images [V, H, W, 3] as rendered -> the images the grounder sees: resized to
    ``spec.grounding_size`` (bilinear, antialiased) where it is set, else unchanged."""
    if spec.grounding_size is None:
        return rgb
    from torch.nn import functional as F

    x = rgb.permute(0, 3, 1, 2).float()
    x = F.interpolate(x, size=spec.grounding_size, mode="bilinear", align_corners=False, antialias=True)
    return x.round().clamp(0, 255).to(torch.uint8).permute(0, 2, 3, 1).contiguous()


@dataclass
class CameraPose:
    """World pose of the cv camera frame: position [..., 3] [m], rotation [..., 3, 3] (columns: cv axes)."""

    position: torch.Tensor
    rotation: torch.Tensor


def quat_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """Rotation matrices [..., 3, 3] of quaternions [..., 4] (x, y, z, w)."""
    x, y, z, w = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        -1,
    ).reshape(*q.shape[:-1], 3, 3)


def matrix_to_quat(r: torch.Tensor) -> torch.Tensor:
    """Quaternions [..., 4] (x, y, z, w) of rotation matrices [..., 3, 3] (Shepperd's method, w >= 0)."""
    m = r.reshape(-1, 3, 3)
    tr = m[:, 0, 0] + m[:, 1, 1] + m[:, 2, 2]
    cand = torch.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], -1)
    k = cand.argmax(-1)
    out = torch.empty(m.shape[0], 4, dtype=r.dtype, device=r.device)
    for case in range(4):
        sel = k == case
        if not sel.any():
            continue
        a = m[sel]
        if case == 0:
            s = 2 * torch.sqrt(1 + tr[sel])
            q = [(a[:, 2, 1] - a[:, 1, 2]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s, (a[:, 1, 0] - a[:, 0, 1]) / s, 0.25 * s]
        elif case == 1:
            s = 2 * torch.sqrt(1 + a[:, 0, 0] - a[:, 1, 1] - a[:, 2, 2])
            q = [0.25 * s, (a[:, 0, 1] + a[:, 1, 0]) / s, (a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 2, 1] - a[:, 1, 2]) / s]
        elif case == 2:
            s = 2 * torch.sqrt(1 - a[:, 0, 0] + a[:, 1, 1] - a[:, 2, 2])
            q = [(a[:, 0, 1] + a[:, 1, 0]) / s, 0.25 * s, (a[:, 1, 2] + a[:, 2, 1]) / s, (a[:, 0, 2] - a[:, 2, 0]) / s]
        else:
            s = 2 * torch.sqrt(1 - a[:, 0, 0] - a[:, 1, 1] + a[:, 2, 2])
            q = [(a[:, 0, 2] + a[:, 2, 0]) / s, (a[:, 1, 2] + a[:, 2, 1]) / s, 0.25 * s, (a[:, 1, 0] - a[:, 0, 1]) / s]
        out[sel] = torch.stack(q, -1)
    out = torch.where(out[:, 3:4] < 0, -out, out)
    return out.reshape(*r.shape[:-2], 4)


def mounted_camera_pose(body_q: torch.Tensor, mount_height: float = MOUNT_HEIGHT) -> CameraPose:
    """Cv camera pose of robots whose base poses are body_q [..., 7] (position, quaternion x y z w)."""
    r_body = quat_to_matrix(body_q[..., 3:7])
    offset = torch.tensor([0.0, 0.0, mount_height], dtype=body_q.dtype, device=body_q.device)
    position = body_q[..., :3] + r_body @ offset
    return CameraPose(position, r_body @ R_BASE_FROM_CV.to(body_q))


def camera_transforms(pose: CameraPose) -> torch.Tensor:
    """Newton camera transforms [..., 7] (position, quaternion x y z w of the OpenGL camera frame)."""
    r_gl = pose.rotation @ R_CV_TO_GL.to(pose.rotation)
    return torch.cat([pose.position, matrix_to_quat(r_gl)], -1)


def project(points: torch.Tensor, pose: CameraPose, spec: CameraSpec) -> tuple[torch.Tensor, torch.Tensor]:
    """World points [..., 3] [m] -> image coordinates (u, v) [..., 2] [px] and forward depth [...] [m].

    ``pose`` broadcasts against the points' leading dimensions (add a point axis with unsqueeze)."""
    p_cam = ((points - pose.position)[..., None, :] @ pose.rotation)[..., 0, :]
    z = p_cam[..., 2]
    uv = torch.stack([spec.fx * p_cam[..., 0] / z + spec.cx, spec.fy * p_cam[..., 1] / z + spec.cy], -1)
    return uv, z


def backproject(uv: torch.Tensor, depth: torch.Tensor, pose: CameraPose, spec: CameraSpec) -> torch.Tensor:
    """Image coordinates (u, v) [..., 2] [px] with forward depth [...] [m] -> world points [..., 3] [m]."""
    x = (uv[..., 0] - spec.cx) / spec.fx * depth
    y = (uv[..., 1] - spec.cy) / spec.fy * depth
    p_cam = torch.stack([x, y, depth], -1)
    return pose.position + (pose.rotation @ p_cam[..., None])[..., 0]


@dataclass
class Frame:
    """One rendered frame of every onboard camera.

    rgb uint8 [N, 2, H, W, 3]; depth [N, 2, H, W] forward depth [m] (inf: no hit); pose: cv camera
    poses [N, 2, ...]; shape_index int64 [N, 2, H, W] (Newton shape per pixel, -1: none; only when
    requested, for training labels and tests, never used by the estimator)."""

    rgb: torch.Tensor
    depth: torch.Tensor
    pose: CameraPose
    shape_index: torch.Tensor | None = None


def apply_looks(model, looks: dict[str, ObjectLook]) -> None:
    """Set ``model.shape_color`` from the looks of each shape's object (see :mod:`objects`)."""
    labels = model.shape_label
    missing = sorted({object_name(lab) for lab in labels} - set(looks))
    if missing:
        raise ValueError(f"no look for the scene objects {missing}; known: {', '.join(sorted(looks))}")
    colors = np.array([shape_rgb(lab, looks[object_name(lab)]) for lab in labels], dtype=np.float32)
    model.shape_color.assign(colors)


def pack_rgba(rgb: tuple[int, int, int]) -> int:
    r, g, b = rgb
    return int(r) | int(g) << 8 | int(b) << 16 | 255 << 24


class NewtonRenderer:
    """Renders views of a finalized Newton model (RGB, forward depth, optionally the shape index).

    ``render(state, pose, world_indices)`` takes cv camera poses [V, ...] (see :class:`CameraPose`)
    and the world each view renders [V]; it refits the model's shape BVH to ``state`` first.
    """

    def __init__(self, model, spec: CameraSpec, num_views: int):
        import warp as wp
        from newton.sensors import SensorCamera

        self.model, self.spec, self.num_views = model, spec, num_views
        self.device = str(model.device)
        self.sensor = SensorCamera(
            model,
            default_clear_data=SensorCamera.ClearData(clear_color=pack_rgba(SKY_RGB), clear_depth=0.0),
            load_textures=False,
        )
        self.sensor.create_default_light(enable_shadows=False)
        self.sensor.set_ambient_light(AMBIENT_SKY, AMBIENT_GROUND)
        rays_gl = spec.pixel_rays_cv() @ R_CV_TO_GL.T
        rays_gl = rays_gl / rays_gl.norm(dim=-1, keepdim=True)
        bundle = torch.zeros(spec.height, spec.width, 1, 2, 3)
        bundle[:, :, 0, 1] = rays_gl
        self._rays = wp.array(bundle.numpy(), dtype=wp.vec3f, device=self.device)
        self._color = self.sensor.allocate_image_color(num_views, spec.width, spec.height)
        self._depth = self.sensor.allocate_image_depth_forward(num_views, spec.width, spec.height)
        self._shape = self.sensor.allocate_image_shape_index(num_views, spec.width, spec.height)
        self._wp = wp

    def render(self, state, pose: CameraPose, world_indices: torch.Tensor, shape_index: bool = False):
        """Returns rgb uint8 [V, H, W, 3], depth [V, H, W] [m] (inf: no hit), shape index [V, H, W] or None."""
        wp = self._wp
        v = pose.position.shape[0]
        if v != self.num_views:
            raise ValueError(f"renderer was built for {self.num_views} views, got {v}")
        self.model.bvh_refit_shapes(state)
        transforms = wp.array(camera_transforms(pose).float().cpu().numpy(), dtype=wp.transformf, device=self.device)
        worlds = wp.array(world_indices.to(torch.int32).cpu().numpy(), dtype=wp.int32, device=self.device)
        self.sensor.update(
            state, transforms, self._rays, color_image=self._color, forward_depth_image=self._depth,
            shape_index_image=self._shape if shape_index else None, world_indices=worlds,
        )
        rgba = wp.to_torch(self._color).view(torch.uint8).reshape(v, self.spec.height, self.spec.width, 4)
        depth = wp.to_torch(self._depth).clone()
        depth = torch.where(depth > 0, depth, torch.full_like(depth, math.inf))
        shapes = None
        if shape_index:
            raw = wp.to_torch(self._shape).view(torch.int32).to(torch.int64)
            shapes = torch.where(raw < 0, torch.full_like(raw, -1), raw)  # 0xFFFFFFFF (no hit) -> -1
        return rgba[..., :3].clone(), depth, shapes


class OnboardCameras:
    """The two robots' cameras of every environment of a :class:`physics.TransportEnv`.

    ``looks`` colour the scene's objects (default: the environment's own objects, box red and
    landmarks green, plus those of the scenario's task, see :mod:`colf_mb.perception.tasks`).
    """

    def __init__(self, env, spec: CameraSpec | None = None, looks: dict[str, ObjectLook] | None = None):
        from colf_mb.perception.tasks import get_task

        self.env, self.spec = env, spec or CameraSpec()
        self.looks = looks if looks is not None else {**ENV_LOOKS, **get_task(env.cfg.scenario).looks}
        apply_looks(env.model, self.looks)
        self.renderer = NewtonRenderer(env.model, self.spec, env.num_envs * 2)
        # each view renders its own environment: its Newton world where each environment has one, and
        # where all share one world (the tiled legged scene on the CPU), world 0 from a camera shifted
        # by the environment's origin (env.env_origins)
        if env.model.world_count not in (1, env.num_envs):
            raise ValueError(f"the scene has {env.model.world_count} Newton worlds for {env.num_envs} environments; "
                             "the cameras render one world per environment or all in one")
        worlds = torch.arange(env.num_envs) if env.model.world_count == env.num_envs else torch.zeros(env.num_envs, dtype=torch.long)
        self._worlds = worlds.repeat_interleave(2)
        self._origins = env.env_origins[:, None].expand(env.num_envs, 2, 3)  # fixed when the scene is built

    def pose(self) -> CameraPose:
        """Current cv camera poses [N, 2, ...] from the robots' base poses."""
        return mounted_camera_pose(self.env.body_q[:, 1:3], self.spec.mount_height)

    def render(self, shape_index: bool = False) -> Frame:
        """Render all cameras from the environment's current state. The frame's poses are in each
        environment's own frame (as ``env.body_q``); the renderer gets them shifted by
        ``env.env_origins`` into the simulated state's frame."""
        n, s = self.env.num_envs, self.spec
        pose = self.pose()
        flat = CameraPose((pose.position + self._origins.to(pose.position)).reshape(-1, 3), pose.rotation.reshape(-1, 3, 3))
        rgb, depth, shapes = self.renderer.render(self.env.state_0, flat, self._worlds, shape_index)
        view = (n, 2, s.height, s.width)
        return Frame(
            rgb=rgb.reshape(*view, 3), depth=depth.reshape(view), pose=pose,
            shape_index=None if shapes is None else shapes.reshape(view),
        )
