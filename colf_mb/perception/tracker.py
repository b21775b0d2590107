"""Per-robot target estimates over time.

Each robot keeps, per target (object, goal), its last detected position. It is stored in the world
frame and re-expressed in the robot's current base frame, i.e. moved with the robot's own odometry;
the odometry here is the simulator's base pose (ideal, no drift). Before a robot's first detection
there is no estimate (the wrapper rotates the robot in place meanwhile).

A tracker of a target that stands still (the goal landmark) may be given ``keep_ratio`` r > 0: a
detection then replaces a robot's estimate only if its mask has at least r times the pixels of the
largest mask of that target the robot has seen this episode. A landmark half hidden behind the box
or cut by the image border gives a mask too narrow for the localiser's extent correction, so its
estimate falls up to the landmark's radius short; those detections are counted as ``rejected`` and
the estimate from the fuller view is kept. r = 0: every detection replaces it (the paper's rule).

A robot that touches the target knows its range better than its camera does (at contact the box's
near face is below the image): :meth:`set_range` puts the estimates of the robots given at a given
distance, keeping each one's bearing (the perception pipeline's ``object_touch``).

Counters per robot and target (perception steps only): ``detected``, ``held`` (nothing passed the
threshold, the last estimate was kept), ``searching`` (nothing seen yet), ``rejected`` (a detection
smaller than ``keep_ratio`` of the largest, the last estimate was kept); ``touched`` counts the
updates at which :meth:`set_range` set the estimate. Given the control step of
each environment's episode, the tracker also counts first detections (``acquired``) and sums their
steps, so that :meth:`summary` reports the mean search time until a robot first saw the target.
"""

from __future__ import annotations

import torch

from physics.observations import rotate_to_frame


class TargetTracker:
    def __init__(self, num_envs: int, device: str = "cpu", keep_ratio: float = 0.0):
        if not 0.0 <= keep_ratio <= 1.0:
            raise ValueError(f"keep_ratio must be in [0, 1] (a fraction of the largest mask seen), got {keep_ratio}")
        self.keep_ratio = keep_ratio
        self.world_xy = torch.zeros(num_envs, 2, 2, device=device)
        self.seen = torch.zeros(num_envs, 2, dtype=torch.bool, device=device)
        self.best_pixels = torch.zeros(num_envs, 2, device=device)
        """[N, 2] pixels of the largest mask each robot has seen this episode (with ``keep_ratio`` > 0)."""
        self.counts = {k: torch.zeros(num_envs, 2, dtype=torch.long, device=device) for k in ("detected", "held", "searching", "rejected")}
        self.touched = torch.zeros(num_envs, 2, dtype=torch.long, device=device)
        """[N, 2] updates at which :meth:`set_range` set the estimate."""
        self.acquired = torch.zeros(num_envs, 2, dtype=torch.long, device=device)
        self.acquired_step_sum = torch.zeros(num_envs, 2, dtype=torch.long, device=device)

    def reset(self, mask: torch.Tensor) -> None:
        """Forget the estimates of the environments in ``mask`` [N] (bool); counters are kept."""
        self.seen &= ~mask[:, None]
        self.world_xy.masked_fill_(mask[:, None, None], 0.0)
        self.best_pixels.masked_fill_(mask[:, None], 0.0)

    def update(self, found: torch.Tensor, world_xy: torch.Tensor, active: torch.Tensor | None = None,
               step: torch.Tensor | None = None, pixels: torch.Tensor | None = None) -> None:
        """found [N, 2] bool, world_xy [N, 2, 2] [m]; ``active`` [N] bool selects the environments counted;
        ``step`` [N] the control step of each environment's episode (for the search time); ``pixels``
        [N, 2] the detections' mask sizes (needed with ``keep_ratio`` > 0)."""
        act = torch.ones_like(found) if active is None else active[:, None].expand_as(found)
        rejected = torch.zeros_like(found)
        if self.keep_ratio > 0:
            if pixels is None:
                raise ValueError("a tracker with keep_ratio > 0 needs each detection's mask size (pixels)")
            pixels = pixels.to(self.best_pixels)
            rejected = found & (pixels < self.keep_ratio * self.best_pixels)  # only after a first detection (best > 0)
            found = found & ~rejected
            self.best_pixels = torch.where(found, torch.maximum(self.best_pixels, pixels), self.best_pixels)
        self.counts["detected"] += (found & act).long()
        self.counts["rejected"] += (rejected & act).long()
        self.counts["held"] += (~found & ~rejected & self.seen & act).long()
        self.counts["searching"] += (~found & ~self.seen & act).long()
        if step is not None:
            first = found & ~self.seen & act
            self.acquired += first.long()
            self.acquired_step_sum += torch.where(first, step.to(self.acquired.device)[:, None], 0)
        self.world_xy = torch.where(found[..., None], world_xy, self.world_xy)
        self.seen |= found

    def set_range(self, robot_xy: torch.Tensor, distance: float, where: torch.Tensor, active: torch.Tensor | None = None) -> None:
        """Put the estimates of the robots in ``where`` [N, 2] (bool) at ``distance`` [m] from them
        (robot_xy [N, 2, 2] [m]), on the line from the robot to its current estimate (its bearing is
        kept). Robots that have seen nothing yet, or whose estimate is at their own position, are left."""
        rel = self.world_xy - robot_xy
        dist = rel.norm(dim=-1, keepdim=True)
        on = (where.to(self.seen.device) & self.seen)[..., None] & (dist > 1e-6)
        self.world_xy = torch.where(on, robot_xy + rel / dist.clamp(min=1e-6) * distance, self.world_xy)
        act = torch.ones_like(self.seen) if active is None else active[:, None].expand_as(self.seen)
        self.touched += (on[..., 0] & act).long()

    def in_robot_frame(self, robot_xy: torch.Tensor, robot_yaw: torch.Tensor) -> torch.Tensor:
        """Estimates [N, 2, 2] [m] in each robot's base frame (zeros where nothing was seen yet)."""
        rel = rotate_to_frame(self.world_xy - robot_xy, robot_yaw)
        return torch.where(self.seen[..., None], rel, torch.zeros_like(rel))

    def acquisition_steps(self, robot: int) -> float:
        """Mean control step of the first detection by ``robot`` (0 leader, 1 follower), over the
        episodes in which it saw the target (nan: none did, or no steps were given)."""
        count = int(self.acquired[:, robot].sum())
        return float(self.acquired_step_sum[:, robot].sum()) / count if count else float("nan")

    def summary(self, dt: float | None = None) -> dict:
        """Fractions of perception steps per case, over all environments, for both robots together
        and per robot (``leader``, ``follower``); with the control period ``dt`` [s] each robot's
        ``acquired`` (first detections) and ``search_time_s`` (mean time to the first detection)."""
        def fractions(counts: dict[str, torch.Tensor]) -> dict:
            total = sum(c.sum() for c in counts.values()).clamp(min=1)
            return {k: float(c.sum() / total) for k, c in counts.items()} | {"steps": int(total)}

        out = fractions(self.counts)
        for i, role in enumerate(("leader", "follower")):
            out[role] = fractions({k: c[:, i] for k, c in self.counts.items()})
            out[role]["touched"] = float(self.touched[:, i].sum() / max(out[role]["steps"], 1))
            if dt is not None:
                out[role] |= {"acquired": int(self.acquired[:, i].sum()), "search_time_s": self.acquisition_steps(i) * dt}
        return out
