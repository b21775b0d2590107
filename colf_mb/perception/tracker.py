"""Per-robot target estimates over time.

Each robot keeps, per target (object, goal), its last detected position. It is stored in the world
frame and re-expressed in the robot's current base frame, i.e. moved with the robot's own odometry;
the odometry here is the simulator's base pose (ideal, no drift). Before a robot's first detection
there is no estimate (the wrapper rotates the robot in place meanwhile).

Counters per robot and target (perception steps only): ``detected``, ``held`` (nothing passed the
threshold, the last estimate was kept), ``searching`` (nothing seen yet). Given the control step of
each environment's episode, the tracker also counts first detections (``acquired``) and sums their
steps, so that :meth:`summary` reports the mean search time until a robot first saw the target.
"""

from __future__ import annotations

import torch

from physics.observations import rotate_to_frame


class TargetTracker:
    def __init__(self, num_envs: int, device: str = "cpu"):
        self.world_xy = torch.zeros(num_envs, 2, 2, device=device)
        self.seen = torch.zeros(num_envs, 2, dtype=torch.bool, device=device)
        self.counts = {k: torch.zeros(num_envs, 2, dtype=torch.long, device=device) for k in ("detected", "held", "searching")}
        self.acquired = torch.zeros(num_envs, 2, dtype=torch.long, device=device)
        self.acquired_step_sum = torch.zeros(num_envs, 2, dtype=torch.long, device=device)

    def reset(self, mask: torch.Tensor) -> None:
        """Forget the estimates of the environments in ``mask`` [N] (bool); counters are kept."""
        self.seen &= ~mask[:, None]
        self.world_xy.masked_fill_(mask[:, None, None], 0.0)

    def update(self, found: torch.Tensor, world_xy: torch.Tensor, active: torch.Tensor | None = None,
               step: torch.Tensor | None = None) -> None:
        """found [N, 2] bool, world_xy [N, 2, 2] [m]; ``active`` [N] bool selects the environments counted;
        ``step`` [N] the control step of each environment's episode (for the search time)."""
        act = torch.ones_like(found) if active is None else active[:, None].expand_as(found)
        self.counts["detected"] += (found & act).long()
        self.counts["held"] += (~found & self.seen & act).long()
        self.counts["searching"] += (~found & ~self.seen & act).long()
        if step is not None:
            first = found & ~self.seen & act
            self.acquired += first.long()
            self.acquired_step_sum += torch.where(first, step.to(self.acquired.device)[:, None], 0)
        self.world_xy = torch.where(found[..., None], world_xy, self.world_xy)
        self.seen |= found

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
            if dt is not None:
                out[role] |= {"acquired": int(self.acquired[:, i].sum()), "search_time_s": self.acquisition_steps(i) * dt}
        return out
