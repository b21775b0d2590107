"""From a similarity map to a 3D point: threshold, 2D location, depth, back-projection (CoLF paper).

1. ``mask = similarity > threshold`` (0.5) on the 224 x 224 map;
2. 2D location: the centroid of the mask's pixels (the paper's rule, ``component="all"``) or of its
   largest 8-connected component (``component="largest"``);
3. depth: the depth image at the 2D location (the paper's rule, ``depth="pixel"``), the median
   depth over the mask (``depth="median"``) or its 10th percentile, the target's nearest surface
   (``depth="near"``); clipped to [0.1, 10] m (no hit counts as 10 m);
4. back-projection through the pinhole intrinsics and the camera's extrinsics to a world point;
5. optionally (``centre="extent"``) the point is moved away from the camera, horizontally, by half
   the mask's visible width at that depth: the camera sees the target's surface, while o_obj /
   o_goal refer to its centre (for a 0.59 m box face-on the surface is 0.30 m short). With the
   nearest surface this is exact for a box seen face-on or corner-on and for a cylinder.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional as F

from colf_mb.perception.camera import CameraPose, CameraSpec, backproject

DEPTH_RANGE = (0.1, 10.0)
"""Depth clip [m]."""
COMPONENTS = ("all", "largest")
DEPTHS = ("pixel", "median", "near")
NEAR_QUANTILE = 0.1
CENTRES = ("surface", "extent")


@dataclass(frozen=True)
class LocalizeConfig:
    threshold: float = 0.5
    component: str = "all"
    """``all``: the paper's centroid of every pixel above the threshold; ``largest``: of the largest component."""
    depth: str = "near"
    """Default ``near`` (chosen by measurement, see the README); ``pixel`` is the paper's rule."""
    centre: str = "extent"
    min_pixels: int = 1
    """A map with fewer pixels [224 x 224 grid] above the threshold counts as no detection."""

    def __post_init__(self) -> None:
        for name, valid in (("component", COMPONENTS), ("depth", DEPTHS), ("centre", CENTRES)):
            if getattr(self, name) not in valid:
                raise ValueError(f"unknown {name} {getattr(self, name)!r}; valid choices: {', '.join(valid)}")
        if not 0.0 < self.threshold < 1.0:
            raise ValueError(f"threshold must be in (0, 1), got {self.threshold}")


@dataclass
class Detection:
    """Per view: ``found`` [V] bool, ``point`` [V, 3] world [m] (undefined where not found),
    ``uv`` [V, 2] image coordinates [px], ``depth`` [V] [m], ``pixels`` [V] mask size (224 grid)."""

    found: torch.Tensor
    point: torch.Tensor
    uv: torch.Tensor
    depth: torch.Tensor
    pixels: torch.Tensor


def largest_component(mask: torch.Tensor) -> torch.Tensor:
    """Keep the largest 8-connected component of each mask [V, h, w] (bool)."""
    from scipy import ndimage  # scipy comes with osqp

    out = torch.zeros_like(mask)
    for v, m in enumerate(mask.cpu().numpy()):
        labels, count = ndimage.label(m, structure=[[1, 1, 1], [1, 1, 1], [1, 1, 1]])
        if count:
            sizes = ndimage.sum_labels(m, labels, index=range(1, count + 1))
            out[v] = torch.as_tensor(labels == 1 + int(sizes.argmax()), device=mask.device)
    return out


def masked_quantile(values: torch.Tensor, mask: torch.Tensor, q: float, empty: float) -> torch.Tensor:
    """Per view, the ``q`` quantile [V] of ``values`` [V, h, w] where ``mask`` [V, h, w] holds (linear
    interpolation, as :func:`torch.quantile`), ``empty`` where the mask is empty; one batched sort
    instead of one call per view (no host synchronisation per view on a GPU)."""
    flat = torch.where(mask, values, torch.full_like(values, float("inf"))).flatten(1)
    ordered = flat.sort(-1).values
    count = mask.flatten(1).sum(-1)
    pos = q * (count - 1).clamp(min=0).to(values.dtype)
    lo = pos.floor().long()
    hi = torch.minimum(lo + 1, (count - 1).clamp(min=0))
    a, b = ordered.gather(1, lo[:, None])[:, 0], ordered.gather(1, hi[:, None])[:, 0]
    z = a + (b - a) * (pos - lo.to(values.dtype))
    return torch.where(count > 0, z, torch.full_like(z, empty))


def _map_to_image(index: torch.Tensor, size: int, image: int) -> torch.Tensor:
    """Map-grid coordinate (pixel index or fractional centroid) -> image coordinate [px]."""
    return (index + 0.5) * image / size


def localize(similarity: torch.Tensor, depth: torch.Tensor, pose: CameraPose, spec: CameraSpec,
             cfg: LocalizeConfig = LocalizeConfig()) -> Detection:
    """similarity [V, S, S] in [0, 1], depth [V, H, W] forward depth [m] (inf: no hit), pose: cv
    camera poses [V, ...] -> :class:`Detection`."""
    v, s = similarity.shape[0], similarity.shape[-1]
    if depth.shape != (v, spec.height, spec.width):
        raise ValueError(f"depth must have shape [{v}, {spec.height}, {spec.width}], got {list(depth.shape)}")
    mask = similarity > cfg.threshold
    if cfg.component == "largest":
        mask = largest_component(mask)
    pixels = mask.flatten(1).sum(-1)
    found = pixels >= cfg.min_pixels
    grid = torch.arange(s, dtype=torch.float32, device=similarity.device)
    w = mask.float()
    total = w.sum((-2, -1)).clamp(min=1.0)
    row = (w.sum(-1) * grid).sum(-1) / total
    col = (w.sum(-2) * grid).sum(-1) / total
    uv = torch.stack([_map_to_image(col, s, spec.width), _map_to_image(row, s, spec.height)], -1)
    d = depth.clamp(*DEPTH_RANGE).nan_to_num(DEPTH_RANGE[1])
    if cfg.depth == "pixel":
        px = uv[:, 0].long().clamp(0, spec.width - 1)
        py = uv[:, 1].long().clamp(0, spec.height - 1)
        z = d[torch.arange(v, device=d.device), py, px]
    else:
        d_map = F.interpolate(d[:, None], size=(s, s), mode="nearest")[:, 0]
        q = 0.5 if cfg.depth == "median" else NEAR_QUANTILE
        z = masked_quantile(d_map, mask, q, DEPTH_RANGE[1])
    point = backproject(uv, z, pose, spec)
    if cfg.centre == "extent":
        point = _push_to_centre(point, mask, z, pose, spec)
    return Detection(found, point, uv, z, pixels)


def _push_to_centre(point: torch.Tensor, mask: torch.Tensor, z: torch.Tensor, pose: CameraPose, spec: CameraSpec) -> torch.Tensor:
    """Move points [V, 3] horizontally away from the camera by half the mask's visible width."""
    s = mask.shape[-1]
    cols = mask.any(-2)
    grid = torch.arange(s, device=mask.device)
    lo = torch.where(cols, grid, s).min(-1).values
    hi = torch.where(cols, grid, -1).max(-1).values
    width_px = ((hi - lo + 1).clamp(min=0).float()) * spec.width / s
    half_width = 0.5 * width_px / spec.fx * z
    ray = point[:, :2] - pose.position[:, :2]
    ray = ray / ray.norm(dim=-1, keepdim=True).clamp(min=1e-6)
    out = point.clone()
    out[:, :2] = point[:, :2] + half_width[:, None] * ray
    return out
