"""Text instructions and object looks per scenario, as the perception layer uses them.

A :class:`Task` says what each robot must find: ``object_text`` (the object to push) and
``goal_text`` (the goal landmark), plus the looks of the scenario's own labelled shapes (the
environment's box, robots, landmarks and floor have :data:`~colf_mb.perception.objects.ENV_LOOKS`).
It is a view of the scenario's one definition (:class:`physics.scenarios.Scenario`: sampler,
shapes, instruction text, looks), read by :func:`get_task`; there is no second registry.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from colf_mb.perception.objects import ObjectLook


@dataclass(frozen=True)
class Task:
    object_text: str
    goal_text: str
    looks: dict[str, ObjectLook] = field(default_factory=dict)
    description: str = ""


def get_task(scenario: str) -> Task:
    """The instruction and looks of registered scenario ``scenario`` (``ValueError`` naming the
    registered ones otherwise; the real-world counterparts need
    :func:`colf_mb.scenarios.register_real_world` first, which the CLI and :mod:`colf_mb.evaluation` call)."""
    from physics.scenarios import get_scenario

    sc = get_scenario(scenario)
    return Task(sc.object_text, sc.goal_text, dict(sc.looks), sc.description)
