"""Approach phase of the model-based controllers: from far poses to pushing positions.

Shared by every model-based controller (so their push phases start from the same place).
Batched in torch over environments.

Pushing slots: both robots behind the box face that is furthest from the goal, facing the goal,
side by side at lateral offsets -+``lateral_offset`` [m] (robot 0 on the right of the push
direction, robot 1 on the left, unless the robots' order around the box is the other one; the
assignment is fixed per episode so the robots never swap). The push direction is the box-frame
axis (one of the four face normals) closest to the direction box -> goal, so the robots dock
flat on a face. A slot's centre lies the robot model's ``contact_reach`` (centre to the front of
the shapes whose box contact counts, :class:`physics.footprint.RobotFootprint`) behind the face:
0.30 m for ``base``, 0.275 m for the legged robot's head, read from the environment at ``reset``.

Slot order: seen from the box centre, each robot's bearing is measured from the back direction
(where the slots are); each robot travels round toward the back on its shorter side, so the robot
further round on the left gets the left slot. Neither then passes the other's slot on its way.
(The former rule, the assignment of least straight-line length, ignored the detour round the box:
on ``side_goal`` it sent the robot that goes round the box to the far slot, across the other's
path, in most episodes.)

Phases per robot:

1. ``STAGE``: go to a staging point ``standoff`` [m] behind the slot, facing the goal. The path
   avoids the box (a keep-out circle of radius ``keep_out`` [m] around its centre: when the straight
   line to the staging point crosses it, the robot heads for the tangent point on the side of the
   staging point) and the other robot:

   - Footprints: each robot is the capsule round its body axis (radius width / 2, segment length
     length - width: 0.6 x 0.3 m robots), so gaps are between oriented bodies, not centres.
   - Yield rule: each step, each robot's footprint is predicted ``yield_horizon_s`` [s] ahead
     along its command (no further than its waypoint). A robot is *closing* when that predicted
     footprint comes within the clearance of the other's (held, or also predicted) and nearer
     than now; the clearance is ``yield_clearance`` [m], capped at the gap between the two staging
     footprints less 2 cm (0.08 m by default), so that robots arriving side by side never wait on
     each other. When both are closing, the one with the longer remaining path (round the
     keep-out circle) yields; when one is closing, it yields. A yielding robot holds its place
     (zero planar velocity; it turns only if turning does not close the gap), except: if the
     other's predicted footprint reaches it where it stands, it steps aside (perpendicular to the
     other's motion, on its own side, at half ``max_speed``, while the other halves its speed);
     if the other is already staged (it will not move away), it slides past it (its velocity
     loses the component toward the other).
   - Repulsion: a velocity away from the other robot, 4 (m/s)/m times the amount by which the
     footprint gap is below ``robot_clearance`` [m] (a last resort; the yield rule acts first).

   ``yield_steps`` counts the environment-steps in which a robot yielded.
2. ``DOCK``: once *both* robots are staged (within ``stage_tolerance`` [m] and
   ``yaw_tolerance`` [rad]), both move straight to their slots at ``dock_speed`` [m/s] until they
   touch the box.
3. ``PUSH``: hand-over. The rule: the push controller takes over an environment when both robots
   touch the box (``attached``: ``env.latched``, i.e. joined; ``free``: Newton reports the contact,
   ``env.box_contact``) after docking, or when both already touch it at their slots (a docked
   start), or when ``handover_timeout_s`` [s] have passed since the episode start
   (then it pushes with the robots where they are: a failure of the approach is counted, not
   hidden: ``timeouts``).

Information: the approach planner uses global information for both robots (box pose, goal, both
robot poses). This is an explicit exception for the follower, whose push-phase law is goal-free;
it keeps the comparison of the push controllers fair (same start for all).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from controllers.options import StrictOptions

STAGE, DOCK, PUSH = 0, 1, 2


@dataclass(frozen=True)
class ApproachConfig(StrictOptions):
    """Geometry and gains of the approach (SI units), see the module docstring."""

    lateral_offset: float = 0.2
    standoff: float = 0.35
    keep_out: float = 0.85
    robot_clearance: float = 0.08
    yield_clearance: float = 0.25
    yield_horizon_s: float = 0.6
    stage_tolerance: float = 0.05
    yaw_tolerance: float = 0.08
    max_speed: float = 0.8
    position_gain: float = 2.0
    yaw_gain: float = 2.0
    dock_speed: float = 0.15
    handover_timeout_s: float = 12.0

    option_noun = "approach option"
    positive = "all"



def wrap(angle: torch.Tensor) -> torch.Tensor:
    return torch.remainder(angle + math.pi, 2 * math.pi) - math.pi


def to_body(vec: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
    """World planar vectors [..., 2] -> frames of heading yaw [...]."""
    c, s = yaw.cos(), yaw.sin()
    return torch.stack([c * vec[..., 0] + s * vec[..., 1], -s * vec[..., 0] + c * vec[..., 1]], -1)


def _closest_on_segment(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Closest point [..., 2] to p on the segment a-b (all [..., 2])."""
    d = b - a
    t = (((p - a) * d).sum(-1) / d.square().sum(-1).clamp_min(1e-12)).clamp(0.0, 1.0)
    return a + t[..., None] * d


def _segments_cross(a0, a1, b0, b1) -> torch.Tensor:
    """Whether the segments a0-a1 and b0-b1 ([..., 2]) properly intersect."""
    def cross(o, p, q):
        return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0])

    return (cross(a0, a1, b0) * cross(a0, a1, b1) < 0) & (cross(b0, b1, a0) * cross(b0, b1, a1) < 0)


def push_axis_yaw(box_yaw: torch.Tensor, box_xy: torch.Tensor, goal_xy: torch.Tensor) -> torch.Tensor:
    """World heading [N] of the box face normal closest to the direction box -> goal."""
    bearing = torch.atan2(goal_xy[:, 1] - box_xy[:, 1], goal_xy[:, 0] - box_xy[:, 0])
    quarter = torch.round(wrap(bearing - box_yaw) / (0.5 * math.pi))
    return box_yaw + quarter * 0.5 * math.pi


class ApproachPlanner:
    """Batched approach state machine. ``step(env)`` -> (commands [N, 2, 3], pushing [N] bool)."""

    def __init__(self, config: ApproachConfig | None = None, box_half_length: float | None = None, robot_length: float | None = None,
                 contact_reach: float | None = None):
        """Geometry [m] left None is read from the environment at ``reset`` (the robot model's
        :class:`physics.footprint.RobotFootprint`): ``robot_length`` (and width) for the footprint
        capsule, ``contact_reach`` (centre to the front of the shapes that touch the box) for the
        slots, ``box_half_length`` from the scene."""
        from physics.robots import BaseRobotParams

        self.config = config or ApproachConfig()
        for name, value in (("box_half_length", box_half_length), ("robot_length", robot_length), ("contact_reach", contact_reach)):
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be a positive length [m] or None (read from the environment), got {value!r}")
        self._given = (box_half_length, robot_length, contact_reach)
        self._set_geometry(BaseRobotParams(), box_half_length, robot_length, contact_reach)
        self.yielding: torch.Tensor | None = None
        self._remaining: torch.Tensor | None = None
        self.phase: torch.Tensor | None = None
        self.timeouts = 0
        self.yield_steps = 0

    def _set_geometry(self, params, box_half_length, robot_length, contact_reach) -> None:
        from physics.scene import BOX_SIZE

        self.box_half = 0.5 * BOX_SIZE[0] if box_half_length is None else box_half_length
        length = params.length if robot_length is None else robot_length
        width = min(params.width, length)
        # the slot's distance from the box face: a robot docks with the front of its flagged shapes
        if contact_reach is None:
            contact_reach = params.contact_reach if robot_length is None else 0.5 * length
        self.robot_half = contact_reach
        self.robot_radius = 0.5 * width  # footprint capsule (see footprint_gap)
        self.axis_half = 0.5 * (length - width)

    def reset(self, env, env_ids=None) -> None:
        n, device = env.num_envs, env.device
        model = getattr(env, "robot_model", None)
        if model is not None:
            self._set_geometry(model.params, *self._given)
        if self.phase is None or self.phase.shape[0] != n:
            self.phase = torch.zeros(n, 2, dtype=torch.long, device=device)
            self.swap = torch.zeros(n, dtype=torch.bool, device=device)
            self.assigned = torch.zeros(n, dtype=torch.bool, device=device)
            self.start_step = torch.zeros(n, dtype=torch.long, device=device)
            self.handover_by_timeout = torch.zeros(n, dtype=torch.bool, device=device)
        ids = slice(None) if env_ids is None else env_ids
        self.phase[ids] = STAGE
        self.assigned[ids] = False
        self.handover_by_timeout[ids] = False
        self.start_step[ids] = env.episode_step[ids]

    def slots(self, env) -> tuple[torch.Tensor, torch.Tensor]:
        """Slot poses [N, 2, 3] (x, y [m], yaw [rad]) and push heading [N]."""
        box = env.object_pose
        goal = env.goal_pos[torch.arange(env.num_envs, device=env.device), env.goal_index[:, 0]]
        heading = push_axis_yaw(box[:, 2], box[:, :2], goal)
        e = torch.stack([heading.cos(), heading.sin()], -1)
        left = torch.stack([-e[:, 1], e[:, 0]], -1)
        back = self.box_half + self.robot_half + 0.002  # 2 mm gap: the dock closes it
        centre = box[:, :2] - back * e
        lateral = torch.tensor([-self.config.lateral_offset, self.config.lateral_offset], device=env.device)
        lateral = torch.where(self.swap[:, None], lateral.flip(0), lateral)
        xy = centre[:, None, :] + lateral[..., None] * left[:, None, :]
        return torch.cat([xy, heading[:, None, None].expand(-1, 2, 1)], -1), heading

    def _assign(self, env) -> None:
        """Per new episode: slots in the robots' angular order around the box.

        Seen from the box centre, angles are measured from the direction of the back face (where
        the slots are); each robot travels round toward the back on its shorter side, so the
        robot further round on the left side takes the left slot (robot 1 by default, see
        ``slots``). The robots then keep their order: neither passes the other's slot on its way
        (an assignment by path length does not ensure that: the robot going round the box can
        brush past the other's staging point, which lies just outside the keep-out circle)."""
        todo = ~self.assigned
        if not todo.any():
            return
        _, heading = self.slots(env)
        rel = env.robot_pose[..., :2] - env.object_pose[:, None, :2]
        # angle from the back direction (heading + pi), positive toward the right of the push direction
        beta = wrap(torch.atan2(rel[..., 1], rel[..., 0]) - heading[:, None] - math.pi)
        self.swap = torch.where(todo, beta[:, 0] < beta[:, 1], self.swap)
        self.assigned |= todo

    def staging(self, env) -> torch.Tensor:
        """Staging poses [N, 2, 3]: ``standoff`` behind the slots (with the current assignment)."""
        slot, heading = self.slots(env)
        e = torch.stack([heading.cos(), heading.sin()], -1)[:, None, :]
        staging = slot.clone()
        staging[..., :2] = slot[..., :2] - self.config.standoff * e
        return staging

    def path_length(self, env, start_xy: torch.Tensor, end_xy: torch.Tensor) -> torch.Tensor:
        """Shortest path length [N, 2] from start_xy to end_xy [N, 2, 2] outside the keep-out circle
        (straight if the segment misses it, else tangent + arc + tangent; points inside count as
        on the circle)."""
        centre = env.object_pose[:, None, :2]
        r = self.config.keep_out
        length = (end_xy - start_xy).norm(dim=-1)
        blocked = (_closest_on_segment(centre, start_xy, end_xy) - centre).norm(dim=-1) < r
        a, b = start_xy - centre, end_xy - centre
        da, db = a.norm(dim=-1).clamp_min(r), b.norm(dim=-1).clamp_min(r)
        between = wrap(torch.atan2(b[..., 1], b[..., 0]) - torch.atan2(a[..., 1], a[..., 0])).abs()
        arc = (between - torch.acos(r / da) - torch.acos(r / db)).clamp_min(0.0)
        around = (da.square() - r * r).sqrt() + (db.square() - r * r).sqrt() + r * arc
        return torch.where(blocked, around, length)

    def _avoid_box(self, env, robot_xy, target_xy) -> torch.Tensor:
        """Waypoint [N, 2, 2]: target, or the tangent point of the keep-out circle toward it."""
        centre = env.object_pose[:, None, :2]
        radius = self.config.keep_out
        closest = _closest_on_segment(centre, robot_xy, target_xy)
        blocked = ((closest - centre).norm(dim=-1) < radius) & ((robot_xy - centre).norm(dim=-1) > 0.5 * radius)
        rel = robot_xy - centre
        dist = rel.norm(dim=-1).clamp_min(radius)
        angle_to_robot = torch.atan2(rel[..., 1], rel[..., 0])
        offset = torch.acos((radius / dist).clamp(max=1.0)) + 0.15  # a little beyond tangency
        rel_t = target_xy - centre
        side = torch.sign(wrap(torch.atan2(rel_t[..., 1], rel_t[..., 0]) - angle_to_robot))
        side = torch.where(side == 0, torch.ones_like(side), side)
        tangent_angle = angle_to_robot + side * offset
        tangent = centre + 1.1 * radius * torch.stack([tangent_angle.cos(), tangent_angle.sin()], -1)
        return torch.where(blocked[..., None], tangent, target_xy)

    def footprint_gap(self, pose_a: torch.Tensor, pose_b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Gap [...] [m] between two robots' footprints at poses [..., 3] and the unit vector [..., 2]
        from b toward a along it. Footprint: the capsule around the body axis (segment of half
        length (length - width) / 2, radius width / 2); it is exact side by side and end to end and
        cuts the 0.6 x 0.3 m body's corners by 6 cm at most, which the clearances cover. Negative
        gap: overlap."""
        sa, ea = self._axis(pose_a)
        sb, eb = self._axis(pose_b)
        candidates = [  # closest point pairs (p on a, q on b) of the four endpoint-segment tests
            (sa, _closest_on_segment(sa, sb, eb)), (ea, _closest_on_segment(ea, sb, eb)),
            (_closest_on_segment(sb, sa, ea), sb), (_closest_on_segment(eb, sa, ea), eb),
        ]
        diffs = torch.stack([p - q for p, q in candidates], 0)
        dist = diffs.norm(dim=-1)
        best = dist.argmin(0)
        diff = diffs.gather(0, best[None, ..., None].expand(1, *diffs.shape[1:])).squeeze(0)
        seg = dist.gather(0, best[None]).squeeze(0)
        crossing = _segments_cross(sa, ea, sb, eb)
        seg = torch.where(crossing, torch.zeros_like(seg), seg)
        centres = pose_a[..., :2] - pose_b[..., :2]
        fallback = centres / centres.norm(dim=-1, keepdim=True).clamp_min(1e-6)
        unit = torch.where((crossing | (seg < 1e-6))[..., None], fallback, diff / seg[..., None].clamp_min(1e-6))
        return seg - 2.0 * self.robot_radius, unit

    def _axis(self, pose: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        e = torch.stack([pose[..., 2].cos(), pose[..., 2].sin()], -1) * self.axis_half
        return pose[..., :2] - e, pose[..., :2] + e

    def _goto(self, env, target: torch.Tensor, speed_cap: float, avoid: torch.Tensor | None = None) -> torch.Tensor:
        """Holonomic P-control toward target poses [N, 2, 3]; commands [N, 2, 3] in base frames.

        ``avoid`` [N, 2] bool: robots that keep clear of the other one (footprint repulsion and
        the yield rule, see the module docstring)."""
        cfg = self.config
        pose = env.robot_pose
        error = target[..., :2] - pose[..., :2]
        v = cfg.position_gain * error
        v = v * (speed_cap / v.norm(dim=-1, keepdim=True).clamp_min(speed_cap))
        wz = (cfg.yaw_gain * wrap(target[..., 2] - pose[..., 2])).clamp(-1.0, 1.0)
        if avoid is not None:
            v, wz = self._keep_clear(pose, v, wz, avoid, error)
        return torch.cat([to_body(v, pose[..., 2]), wz[..., None]], -1)

    def _keep_clear(self, pose, v, wz, avoid, error):
        """Yield rule and footprint repulsion on planar velocities v [N, 2, 2] and yaw rates wz [N, 2]
        (error [N, 2, 2]: to the waypoint, which bounds the predicted motion)."""
        cfg = self.config
        step = cfg.yield_horizon_s * v
        step = step * (error.norm(dim=-1, keepdim=True) / step.norm(dim=-1, keepdim=True).clamp_min(1e-9)).clamp(max=1.0)
        other = pose.flip(1)
        gap, away = self.footprint_gap(pose, other)  # [N, 2], [N, 2, 2]; the same gap for both robots
        ahead = pose.clone()
        ahead[..., :2] = pose[..., :2] + step
        ahead[..., 2] = pose[..., 2] + cfg.yield_horizon_s * wz
        gap_ahead, _ = self.footprint_gap(ahead, other)  # robot i moved, the other held
        gap_both, _ = self.footprint_gap(ahead, ahead.flip(1))  # both moved
        closing = (torch.minimum(gap_ahead, gap_both) < self._clearance) & (gap_ahead < gap)
        conflict = (closing.any(-1) & avoid.all(-1))[:, None]
        # priority: the robot with the shorter remaining path goes on, the other waits
        remaining = self._remaining
        yields = conflict & closing & (
            (remaining > remaining.flip(1)) | ((remaining == remaining.flip(1)) & (torch.arange(2, device=v.device) == 1))
            | ~closing.flip(1)
        )
        # a robot that yields holds its place while the other one moves on. If the other one's
        # predicted footprint reaches it there (it waits on the other's path), it steps aside:
        # perpendicular to the other's motion, on its own side, at half speed, and the other one
        # halves its speed meanwhile. When the other one is staged (it will not move away) it
        # slides past instead: its velocity loses the component toward the other robot. A
        # yielding robot turns only while turning does not close the gap.
        other_step = step.flip(1)
        in_way = yields & (gap_ahead.flip(1) < self._clearance)
        rel = pose[..., :2] - other[..., :2]
        n = other_step / other_step.norm(dim=-1, keepdim=True).clamp_min(1e-9)
        side = rel - (rel * n).sum(-1, keepdim=True) * n
        side_norm = side.norm(dim=-1, keepdim=True)
        side = torch.where(side_norm > 1e-3, side / side_norm.clamp_min(1e-9), away)
        aside = 0.5 * cfg.max_speed * side
        other_staged = (self._remaining < cfg.stage_tolerance).flip(1)
        toward = (v * away).sum(-1, keepdim=True).clamp(max=0.0)
        slide = v - toward * away
        wait = torch.where(in_way[..., None], aside, torch.zeros_like(v))
        v = torch.where(yields[..., None], torch.where(other_staged[..., None], slide, wait), v)
        v = torch.where(in_way.flip(1)[..., None], 0.5 * v, v)
        self.yielding = yields
        self.yield_steps += int(yields.any(-1).sum())
        push = away * (cfg.robot_clearance - gap).clamp(min=0.0)[..., None] * 4.0
        v = v + torch.where(avoid[..., None], push, torch.zeros_like(push))
        return v, wz

    def step(self, env) -> tuple[torch.Tensor, torch.Tensor]:
        """Approach commands [N, 2, 3] and the hand-over mask [N] (True: the push controller acts)."""
        cfg = self.config
        self._assign(env)
        slot, heading = self.slots(env)
        staging = self.staging(env)
        pose = env.robot_pose
        waypoint = staging.clone()
        waypoint[..., :2] = self._avoid_box(env, pose[..., :2], staging[..., :2])
        staging_gap, _ = self.footprint_gap(staging, staging.flip(1))
        self._clearance = staging_gap.clamp(max=cfg.yield_clearance + 0.02) - 0.02
        self._remaining = self.path_length(env, pose[..., :2], staging[..., :2])
        commands = self._goto(env, waypoint, cfg.max_speed, avoid=self.phase == STAGE)

        staged = ((pose[..., :2] - staging[..., :2]).norm(dim=-1) < cfg.stage_tolerance) & (
            wrap(pose[..., 2] - staging[..., 2]).abs() < cfg.yaw_tolerance
        )
        self.phase = torch.where((self.phase == STAGE) & staged.all(-1, keepdim=True), DOCK, self.phase)
        touching = env.latched if env.cfg.contact == "attached" else env.box_contact
        docking = self.phase == DOCK
        dock_cmd = self._goto(env, slot, cfg.dock_speed)
        dock_cmd = torch.where(touching[..., None], torch.zeros_like(dock_cmd), dock_cmd)
        commands = torch.where(docking[..., None], dock_cmd, commands)

        elapsed = (env.episode_step - self.start_step).float() * env.dt
        timed_out = (elapsed > cfg.handover_timeout_s) & (self.phase < PUSH).any(-1)
        at_slot = ((pose[..., :2] - slot[..., :2]).norm(dim=-1) < cfg.stage_tolerance) & (
            wrap(pose[..., 2] - slot[..., 2]).abs() < cfg.yaw_tolerance
        )
        ready = ((docking | at_slot) & touching).all(-1) | timed_out
        new_timeouts = timed_out & ~self.handover_by_timeout
        self.timeouts += int(new_timeouts.sum())
        self.handover_by_timeout |= timed_out
        self.phase = torch.where(ready[:, None], PUSH, self.phase)
        pushing = (self.phase == PUSH).all(-1)
        return commands, pushing
