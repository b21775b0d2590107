"""Simulated counterparts of the CoLF paper's five real-world scenarios, built from primitives.

Each is registered with :func:`physics.scenarios.register_scenario` (so ``EnvConfig(scenario=...)``
accepts it once this module is imported; :mod:`colf_mb.evaluation` and the perception layer import
it) together with its text instruction (:mod:`colf_mb.perception.tasks`). The robots and the box
start as in ``one_goal`` (leader in (-3, -2) x (-2.5, -1) m facing -y, follower in (-3, -2) x
(1, 2.5) m facing +y, box in (-1.5, -1.0) x (-0.3, 0.3) m); the furniture is fixed. The paper gives
the scenes only as photographs, so these layouts are ours:

| scenario | goal text | goal landmark(s) | distractors (static props) |
| --- | --- | --- | --- |
| ``multi_identical_chairs`` | "Chair" | three identical brown chairs (any counts) | - |
| ``multi_colored_chairs`` | "Blue chair" | blue chair | red and yellow chairs |
| ``different_height_boxes`` | "Tall box" | white box 1.2 m tall | white box 0.5 m tall |
| ``single_fridge`` | "Fridge" | white fridge | - |
| ``clustered_cases`` | "Orange case" | orange suitcase | five suitcases packed around it |

Success there (issue 5): final box-landmark distance at most :data:`SUCCESS_MARGIN` = 0.20 m above
the minimum achievable distance ``min_distance`` (box face flush with the landmark's collision
footprint on the side facing the start: footprint half-depth + 0.295 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from colf_mb.perception import objects as ob
from colf_mb.perception.tasks import Task, register_task
from physics.scenarios import Scenario, fixed_goals, get_scenario, register_scenario, scenario_names
from physics.scene import BOX_SIZE

SUCCESS_MARGIN = 0.20
"""[m] success: final object-landmark distance <= min_distance + SUCCESS_MARGIN."""
BOX_HALF = 0.5 * BOX_SIZE[0]


@dataclass(frozen=True)
class RealWorldScenario:
    name: str
    title: str
    goals: tuple[tuple[float, float], ...]
    landmark_shapes: tuple[tuple, ...]
    props: tuple
    task: Task
    min_distance: float
    """[m] smallest box-centre to landmark-centre distance the collision geometry allows."""


def _chair_row(names, xys, yaw=math.pi):
    return [ob.placed(ob.chair_shapes(nm), x, y, yaw) for nm, (x, y) in zip(names, xys)]


def _definitions() -> list[RealWorldScenario]:
    chairs = ((0.8, -1.6), (1.0, 0.0), (0.8, 1.6))
    identical = RealWorldScenario(
        "multi_identical_chairs", "Multi-Identical-Chairs", chairs,
        tuple(ob.placed(ob.chair_shapes(f"chair{k}"), 0.0, 0.0, math.pi) for k in range(3)), (),
        Task("Red box", "Chair", {f"chair{k}": ob.ObjectLook("chair", "brown") for k in range(3)},
             "three identical chairs: each robot may pick another one"),
        min_distance=0.23 + BOX_HALF,
    )
    colored = RealWorldScenario(
        "multi_colored_chairs", "Multi-Colored-Chairs", (chairs[2],),
        (ob.placed(ob.chair_shapes("chair_blue"), 0.0, 0.0, math.pi),),
        tuple(s for shapes in _chair_row(("chair_red", "chair_yellow"), chairs[:2]) for s in shapes),
        Task("Red box", "Blue chair", {"chair_blue": ob.ObjectLook("chair", "blue"), "chair_red": ob.ObjectLook("chair", "red"),
                                        "chair_yellow": ob.ObjectLook("chair", "yellow")}, "blue chair among red and yellow ones"),
        min_distance=0.23 + BOX_HALF,
    )
    heights = RealWorldScenario(
        "different_height_boxes", "Different-Height-Boxes", ((0.8, 1.2),),
        (ob.box_shapes("box_tall", ob.TALL_BOX_SIZE),), ob.placed(ob.box_shapes("box_short", ob.SHORT_BOX_SIZE), 0.8, -1.2),
        Task("Red box", "Tall box", {"box_tall": ob.ObjectLook("box", "white", "tall"), "box_short": ob.ObjectLook("box", "white", "short")},
             "a tall and a short white box; the pushed box is short too"),
        min_distance=0.5 * ob.TALL_BOX_SIZE[0] + BOX_HALF,
    )
    fridge = RealWorldScenario(
        "single_fridge", "Single-Fridge", ((1.0, 0.0),), (ob.placed(ob.fridge_shapes("fridge"), 0.0, 0.0, math.pi),), (),
        Task("Red box", "Fridge", {"fridge": ob.ObjectLook("fridge", "white")}, "one white fridge"),
        min_distance=0.35 + BOX_HALF,
    )
    cases = {"case_purple": (1.0, -0.58), "case_blue": (1.0, -0.29), "case_yellow": (1.0, 0.29),
             "case_white": (1.5, -0.15), "case_green": (1.5, 0.15)}
    clustered = RealWorldScenario(
        "clustered_cases", "Clustered-Cases", ((1.0, 0.0),), (ob.case_shapes("case_orange"),),
        tuple(s for nm, (x, y) in cases.items() for s in ob.placed(ob.case_shapes(nm), x, y)),
        Task("Red box", "Orange case", {nm: ob.ObjectLook("case", nm.split("_")[1]) for nm in (*cases, "case_orange")},
             "an orange suitcase packed among five others"),
        min_distance=0.225 + BOX_HALF,
    )
    return [identical, colored, heights, fridge, clustered]


REAL_WORLD: dict[str, RealWorldScenario] = {}


def _register() -> None:
    for sc in _definitions():
        if sc.name not in scenario_names():
            register_scenario(Scenario(sc.name, len(sc.goals), True, fixed_goals(sc.goals), sc.title,
                                       landmark_shapes=sc.landmark_shapes, props=sc.props))
        register_task(sc.name, sc.task)
        REAL_WORLD[sc.name] = sc


def success_rate(scenario: str, final_distance: torch.Tensor) -> float:
    """Fraction of episodes whose final distance [m] is within SUCCESS_MARGIN of the minimum."""
    sc = REAL_WORLD[scenario]
    return float((final_distance <= sc.min_distance + SUCCESS_MARGIN).float().mean())


_register()
