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
    """Keep the largest 8-connected component of each mask [V, h, w] (bool); of equal sizes the one
    whose first pixel comes first in raster order. On the CPU scipy labels all views in one pass
    (:func:`_largest_component_scipy`); on a GPU the labels propagate on the device
    (:func:`_largest_component_propagate`, no copy to the host). Both give the same masks."""
    if mask.device.type == "cpu":
        return _largest_component_scipy(mask)
    return _largest_component_propagate(mask)


def _largest_component_scipy(mask: torch.Tensor) -> torch.Tensor:
    """:func:`largest_component` by one scipy labelling of all views at once (a 3D structure that
    does not connect neighbouring views)."""
    import numpy as np
    from scipy import ndimage  # scipy comes with osqp

    m = mask.cpu().numpy()
    structure = np.zeros((3, 3, 3), dtype=bool)
    structure[1] = True  # 8-connected within a view, never across views
    labels, count = ndimage.label(m, structure=structure)
    if count == 0:
        return torch.zeros_like(mask)
    sizes = np.bincount(labels[m], minlength=count + 1)  # over the mask only: a tenth of the time of all pixels
    ids = np.arange(1, count + 1)
    # labels are numbered in raster order, so each view's labels are one run: (last label before it, its last label]
    last = np.maximum.accumulate(labels.reshape(len(m), -1).max(1))
    view = np.searchsorted(last, ids, side="left")
    order = np.lexsort((-ids, sizes[1:], view))  # by view, then size, then the lower label
    ends = np.r_[np.flatnonzero(np.diff(view[order])), len(order) - 1]
    best = np.zeros(len(m), dtype=labels.dtype)
    best[view[order[ends]]] = ids[order[ends]]
    keep = (labels == best[:, None, None]) & (labels > 0)
    return torch.as_tensor(keep, device=mask.device)


def _largest_component_propagate(mask: torch.Tensor, check_every: int = 8) -> torch.Tensor:
    """:func:`largest_component` on the mask's device: each pixel starts with its raster index as
    its label and takes the smallest label in its 3 x 3 neighbourhood, then its label's label
    (pointer jumping), until nothing changes; a component ends labelled with its first pixel.
    Labels are float32 (exact below 2^24 pixels a view, checked)."""
    v, h, w = mask.shape
    if h * w >= 2**24:
        raise ValueError(f"masks of {h} x {w} pixels are too large for float32 labels (below 2^24 pixels a view)")
    none = float(h * w)  # the label of pixels outside the mask
    lab = torch.where(mask, torch.arange(h * w, device=mask.device, dtype=torch.float32).view(1, h, w), none)
    pad = torch.full((v, 1), none, device=mask.device)
    while True:
        before = lab
        for _ in range(check_every):
            lab = torch.where(mask, -F.max_pool2d(-lab[:, None], 3, stride=1, padding=1)[:, 0], none)
            flat = torch.cat([lab.flatten(1), pad], 1)  # index h * w: outside the mask
            lab = flat.gather(1, lab.flatten(1).long()).view(v, h, w)
        if torch.equal(lab, before):
            break
    ids = lab.flatten(1).long()
    sizes = torch.zeros(v, h * w + 1, device=mask.device).scatter_add_(1, ids, torch.ones_like(lab.flatten(1)))
    best = sizes[:, : h * w].argmax(1)  # the first of equal sizes: the lowest label, the earliest first pixel
    return mask & (ids == best[:, None]).view(v, h, w)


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
