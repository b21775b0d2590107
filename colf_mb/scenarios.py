"""Simulated counterparts of the CoLF paper's five real-world scenarios, built from primitives.

Each is one :class:`physics.scenarios.Scenario` (sampler, landmark and prop shapes, instruction
text, looks) with its success rule; :func:`register_real_world` registers them explicitly (the CLI
and :mod:`colf_mb.evaluation` call it; importing this module registers nothing). The robots and the box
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
from physics.scenarios import Scenario, fixed_goals, register_scenario
from physics.scene import BOX_SIZE

SUCCESS_MARGIN = 0.20
"""[m] success: final object-landmark distance <= min_distance + SUCCESS_MARGIN."""
BOX_HALF = 0.5 * BOX_SIZE[0]


@dataclass(frozen=True)
class RealWorldScenario:
    """One real-world counterpart: its scenario definition and its success rule."""

    scenario: Scenario
    """Sampler, landmark and prop shapes, instruction text and looks (registered by :func:`register_real_world`)."""
    title: str
    """The paper's name of the scenario, e.g. ``Single-Fridge``."""
    min_distance: float
    """[m] smallest box-centre to landmark-centre distance the collision geometry allows."""


def _scenario(name: str, title: str, detail: str, goals, landmark_shapes, props, goal_text: str, looks: dict,
              min_distance: float) -> RealWorldScenario:
    scenario = Scenario(name, len(goals), True, fixed_goals(goals), f"{title}: {detail}", landmark_shapes=tuple(landmark_shapes),
                        props=tuple(props), object_text="Red box", goal_text=goal_text, looks=looks)
    return RealWorldScenario(scenario, title, min_distance)


def _chair_row(names, xys, yaw=math.pi):
    return [ob.placed(ob.chair_shapes(nm), x, y, yaw) for nm, (x, y) in zip(names, xys)]


def _definitions() -> list[RealWorldScenario]:
    chairs = ((0.8, -1.6), (1.0, 0.0), (0.8, 1.6))
    identical = _scenario(
        "multi_identical_chairs", "Multi-Identical-Chairs", "three identical chairs: each robot may pick another one", chairs,
        (ob.placed(ob.chair_shapes(f"chair{k}"), 0.0, 0.0, math.pi) for k in range(3)), (),
        "Chair", {f"chair{k}": ob.ObjectLook("chair", "brown") for k in range(3)}, min_distance=0.23 + BOX_HALF)
    colored = _scenario(
        "multi_colored_chairs", "Multi-Colored-Chairs", "blue chair among red and yellow ones", (chairs[2],),
        (ob.placed(ob.chair_shapes("chair_blue"), 0.0, 0.0, math.pi),),
        (s for shapes in _chair_row(("chair_red", "chair_yellow"), chairs[:2]) for s in shapes),
        "Blue chair", {"chair_blue": ob.ObjectLook("chair", "blue"), "chair_red": ob.ObjectLook("chair", "red"),
                       "chair_yellow": ob.ObjectLook("chair", "yellow")}, min_distance=0.23 + BOX_HALF)
    heights = _scenario(
        "different_height_boxes", "Different-Height-Boxes", "a tall and a short white box; the pushed box is short too", ((0.8, 1.2),),
        (ob.box_shapes("box_tall", ob.TALL_BOX_SIZE),), ob.placed(ob.box_shapes("box_short", ob.SHORT_BOX_SIZE), 0.8, -1.2),
        "Tall box", {"box_tall": ob.ObjectLook("box", "white", "tall"), "box_short": ob.ObjectLook("box", "white", "short")},
        min_distance=0.5 * ob.TALL_BOX_SIZE[0] + BOX_HALF)
    fridge = _scenario(
        "single_fridge", "Single-Fridge", "one white fridge", ((1.0, 0.0),), (ob.placed(ob.fridge_shapes("fridge"), 0.0, 0.0, math.pi),), (),
        "Fridge", {"fridge": ob.ObjectLook("fridge", "white")}, min_distance=0.35 + BOX_HALF)
    cases = {"case_purple": (1.0, -0.58), "case_blue": (1.0, -0.29), "case_yellow": (1.0, 0.29),
             "case_white": (1.5, -0.15), "case_green": (1.5, 0.15)}
    clustered = _scenario(
        "clustered_cases", "Clustered-Cases", "an orange suitcase packed among five others", ((1.0, 0.0),), (ob.case_shapes("case_orange"),),
        (s for nm, (x, y) in cases.items() for s in ob.placed(ob.case_shapes(nm), x, y)),
        "Orange case", {nm: ob.ObjectLook("case", nm.split("_")[1]) for nm in (*cases, "case_orange")},
        min_distance=0.225 + BOX_HALF)
    return [identical, colored, heights, fridge, clustered]


REAL_WORLD: dict[str, RealWorldScenario] = {sc.scenario.name: sc for sc in _definitions()}
"""The five counterparts by scenario name (defined at import; usable by EnvConfig after :func:`register_real_world`)."""


def register_real_world() -> tuple[str, ...]:
    """Register the five counterparts with :func:`physics.scenarios.register_scenario` (again: no
    change) and return their names. The CLI and :func:`colf_mb.evaluation.evaluate` call it; Python
    code that builds ``EnvConfig(scenario="single_fridge")`` itself calls it first."""
    for sc in REAL_WORLD.values():
        register_scenario(sc.scenario)
    return tuple(REAL_WORLD)


def success_rate(scenario: str, final_distance: torch.Tensor) -> float:
    """Fraction of episodes whose final distance [m] is within SUCCESS_MARGIN of the minimum."""
    sc = REAL_WORLD[scenario]
    return float((final_distance <= sc.min_distance + SUCCESS_MARGIN).float().mean())

