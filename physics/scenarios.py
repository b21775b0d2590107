"""Named initial-state distributions.

A scenario samples, for ``n`` environments, the object pose [n, 3] (x, y [m], yaw [rad]), the
robots' poses [n, 2, 3] and the landmarks' positions [n, G, 2] [m]. ``landmarks_collide`` says
whether the landmarks are physical cylinders (evaluation scenarios) or point goals (training).

Built-in scenarios (CoLF paper, Sec. V):

- ``train``: randomised. Object uniform in [-1, 1]^2 m with uniform yaw; goal 1.5-3.0 m from the
  object in a uniform direction; each robot 1.0-2.5 m from the object, the follower's bearing
  within +-90 deg of the opposite of the leader's (so they never start on top of each other), yaws
  uniform. Point goal (no collision).
- ``train_landmark``: ``train`` with the goal a physical landmark cylinder (radius 0.3 m, height
  0.8 m), as in the evaluation scenarios; a goal drawn within ``LANDMARK_CLEARANCE`` of a robot is
  redrawn in direction (up to ``LANDMARK_REDRAWS`` times, then put on the bisector of the robots'
  bearings from the object, at least 45 deg from both). On legs, robots trained on point goals walk
  into the landmark and fall (docs/results.md, "Where the legged robots fall").
- ``one_goal``: leader in (-3, -2) x (-2.5, -1) m with yaw -1.5 rad, follower in (-3, -2) x
  (1, 2.5) m with yaw 1.5 rad, landmark at (0.5, 0). The paper does not give the object's start;
  here it is uniform in (-1.5, -1.0) x (-0.3, 0.3) m with yaw in (-0.3, 0.3) rad: between the robots
  and the goal, 1.5-2.0 m from the landmark, so the robots must go around it to push.
- ``two_goal``: the same robots and object, landmarks at (0.5, -1.5) and (0.5, 1.5).
- ``side_goal``: the same robots and object, landmark at (0, 2.5): the box must travel about
  65 deg away from the robots' approach direction (the rigid-vs-free study's "goal requiring a turn").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Callable

import torch

from physics.observations import device_constant
from physics.scene import LANDMARK_RADIUS, ShapeSpec

ARENA_HALF_SIZE = 100.0
"""[m] Half size of the square arena centred on the origin: every position (object, robots, goals)
given to :meth:`physics.TransportEnv.reset_to` must have |x| and |y| within it. The built-in
scenarios place everything within 4 m of the origin (parked robots at 6 m); the ground plane is
infinite, but float32 positions lose resolution far out (about 8 um at 100 m, 0.1 m at 1e6 m), so
a pose beyond this bound is an error in the caller, not a place to simulate."""

Sampler = Callable[[int, torch.Generator, str], tuple[torch.Tensor, torch.Tensor, torch.Tensor]]


@dataclass(frozen=True)
class Scenario:
    """Everything that defines a scenario, in one place: the initial-state sampler, the landmarks'
    and props' shapes, and the text instruction with the looks that the perception layer renders
    and grounds (``colf_mb.perception.tasks.get_task`` reads them from here)."""

    name: str
    num_landmarks: int
    landmarks_collide: bool
    sample: Sampler
    description: str = ""
    landmark_shapes: tuple[tuple[ShapeSpec, ...], ...] = ()
    """Per landmark, the shapes that replace its default cylinder (r 0.3 m, h 0.8 m); empty: cylinders."""
    props: tuple[ShapeSpec, ...] = ()
    """Static shapes (distractors, furniture) in every world, world frame."""
    object_text: str = "Red box"
    """Instruction text naming the object to push."""
    goal_text: str = "Green cylinder"
    """Instruction text naming the goal landmark."""
    looks: Mapping[str, object] = field(default_factory=dict)
    """Shape label -> look (category, colour, height class: ``colf_mb.perception.objects.ObjectLook``)
    of the scenario's own labelled shapes; the box, robots, default landmarks and the floor have the
    perception layer's ``ENV_LOOKS``. Physics does not read it."""


_REGISTRY: dict[str, Scenario] = {}
_ELSEWHERE = "the real-world counterparts are registered by colf_mb.scenarios.register_real_world()"


def register_scenario(scenario: Scenario) -> None:
    """Add ``scenario`` under its name (``colf_mb.scenarios.register_real_world`` adds the real-world
    counterparts this way). A name registered already with a different definition is an error."""
    current = _REGISTRY.get(scenario.name)
    if current is not None and current != scenario:
        raise ValueError(f"scenario {scenario.name!r} is registered already with another definition; pick another name")
    _REGISTRY[scenario.name] = scenario


def scenario_names() -> tuple[str, ...]:
    return tuple(_REGISTRY)


def get_scenario(name: str) -> Scenario:
    if name not in _REGISTRY:
        raise ValueError(f"unknown scenario {name!r}; valid choices: {', '.join(_REGISTRY)} ({_ELSEWHERE})")
    return _REGISTRY[name]


def uniform(lo: float, hi: float, shape: tuple[int, ...], gen: torch.Generator, device: str) -> torch.Tensor:
    return lo + (hi - lo) * torch.rand(shape, generator=gen, device=device)


def _goal_at(obj_xy, goal_dist, direction):
    """Goal [n, 2] [m] ``goal_dist`` [n] [m] from ``obj_xy`` [n, 2] in ``direction`` [n] [rad]."""
    return obj_xy + goal_dist[:, None] * torch.stack([direction.cos(), direction.sin()], -1)


def _sample_train(n, gen, device):
    obj_xy = uniform(-1.0, 1.0, (n, 2), gen, device)
    obj_yaw = uniform(-math.pi, math.pi, (n, 1), gen, device)
    goal_dir = uniform(-math.pi, math.pi, (n,), gen, device)
    goal_dist = uniform(1.5, 3.0, (n,), gen, device)
    goal = _goal_at(obj_xy, goal_dist, goal_dir)
    bearing0 = uniform(-math.pi, math.pi, (n,), gen, device)
    bearing1 = bearing0 + math.pi + uniform(-0.5 * math.pi, 0.5 * math.pi, (n,), gen, device)
    bearings = torch.stack([bearing0, bearing1], -1)
    dist = uniform(1.0, 2.5, (n, 2), gen, device)
    robot_xy = obj_xy[:, None, :] + dist[..., None] * torch.stack([bearings.cos(), bearings.sin()], -1)
    robot_yaw = uniform(-math.pi, math.pi, (n, 2, 1), gen, device)
    return torch.cat([obj_xy, obj_yaw], -1), torch.cat([robot_xy, robot_yaw], -1), goal[:, None, :]


LANDMARK_CLEARANCE = LANDMARK_RADIUS + 0.5
"""[m] Least start distance of a robot's centre from the landmark's in ``train_landmark``: the 0.3 m radius
plus 0.5 m, beyond the robots' footprint half-diagonal (0.34 m, :class:`physics.footprint.RobotFootprint`), so no robot
starts in the cylinder."""
LANDMARK_REDRAWS = 8
"""Redraws of a ``train_landmark`` goal direction that came within ``LANDMARK_CLEARANCE`` of a robot."""


def _sample_train_landmark(n, gen, device):
    """``train`` with the goal kept ``LANDMARK_CLEARANCE`` away from both robots (fixed work: no host sync,
    so it can run inside the step's CUDA graph)."""
    obj, robots, goal = _sample_train(n, gen, device)
    obj_xy, goal = obj[:, :2], goal[:, 0]
    goal_dist = (goal - obj_xy).norm(dim=-1)

    def too_close(g):
        return ((robots[..., :2] - g[:, None, :]).norm(dim=-1) < LANDMARK_CLEARANCE).any(-1)

    for _ in range(LANDMARK_REDRAWS):
        redraw = _goal_at(obj_xy, goal_dist, uniform(-math.pi, math.pi, (n,), gen, device))
        goal = torch.where(too_close(goal)[:, None], redraw, goal)
    # what is left: the bisector of the robots' bearings from the object, which differ by 90-270 deg,
    # so it is 45-135 deg from each, and the goal (>= 1.5 m out) at least 1.06 m from either robot.
    b = torch.atan2(robots[..., 1] - obj_xy[:, None, 1], robots[..., 0] - obj_xy[:, None, 0])
    gap = torch.remainder(b[:, 1] - b[:, 0], 2 * math.pi)
    fallback = _goal_at(obj_xy, goal_dist, b[:, 0] + 0.5 * gap)
    goal = torch.where(too_close(goal)[:, None], fallback, goal)
    return obj, robots, goal[:, None, :]


def _sample_paper_start(n, gen, device):
    """Robots' and object's start of the paper's one- and two-goal scenarios."""
    leader = torch.stack(
        [uniform(-3, -2, (n,), gen, device), uniform(-2.5, -1, (n,), gen, device), torch.full((n,), -1.5, device=device)], -1
    )
    follower = torch.stack(
        [uniform(-3, -2, (n,), gen, device), uniform(1, 2.5, (n,), gen, device), torch.full((n,), 1.5, device=device)], -1
    )
    obj = torch.stack(
        [uniform(-1.5, -1.0, (n,), gen, device), uniform(-0.3, 0.3, (n,), gen, device), uniform(-0.3, 0.3, (n,), gen, device)], -1
    )
    return obj, torch.stack([leader, follower], 1)


def fixed_goals(points) -> Sampler:
    """Sampler of the paper's one- and two-goal start with the landmarks at ``points`` [(x, y) m].
    The goals are a cached device constant: a fresh host tensor in the step would be a blocking
    copy (and cannot be captured in the step's CUDA graph)."""

    def sample(n, gen, device):
        obj, robots = _sample_paper_start(n, gen, device)
        goals = device_constant(tuple(map(tuple, points)), str(device)).expand(n, -1, -1).clone()
        return obj, robots, goals

    return sample


# The built-in scenarios' instruction is the default one ("Red box", "Green cylinder"); their
# landmarks are the default green cylinders.
register_scenario(Scenario("train", 1, False, _sample_train, "randomised robots, object and point goal (the landmark is not rendered)"))
register_scenario(Scenario("one_goal", 1, True, fixed_goals([(0.5, 0.0)]), "paper's one-goal scenario: one green landmark cylinder"))
register_scenario(
    Scenario("two_goal", 2, True, fixed_goals([(0.5, -1.5), (0.5, 1.5)]),
             "paper's two-goal scenario: two identical green cylinders, the text is ambiguous")
)
register_scenario(
    Scenario(
        "side_goal",
        1,
        True,
        fixed_goals([(0.0, 2.5)]),
        "one-goal start with the landmark at (0, 2.5): the box must travel about 65 deg off the robots' approach (a turn)",
    )
)
register_scenario(Scenario("train_landmark", 1, True, _sample_train_landmark,
                           "train's randomised starts with the goal a physical landmark cylinder, clear of both robots"))
