"""Text instructions and object looks per scenario.

A :class:`Task` says what each robot must find: ``object_text`` (the object to push) and
``goal_text`` (the goal landmark), plus the looks of the scenario's own labelled shapes (the
environment's box, robots, landmarks and floor have :data:`~colf_mb.perception.objects.ENV_LOOKS`).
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


_TASKS: dict[str, Task] = {}


def register_task(scenario: str, task: Task) -> None:
    _TASKS[scenario] = task


def get_task(scenario: str) -> Task:
    if scenario not in _TASKS:
        _load_real_world()
        if scenario not in _TASKS:
            raise ValueError(f"no perception task for scenario {scenario!r}; valid choices: {', '.join(_TASKS)}")
    return _TASKS[scenario]


def task_names() -> tuple[str, ...]:
    _load_real_world()
    return tuple(_TASKS)


def _load_real_world() -> None:
    import colf_mb.scenarios  # noqa: F401  (registers the real-world counterparts and their tasks)


register_task("train", Task("Red box", "Green cylinder", description="point goal (the landmark is not rendered)"))
register_task("one_goal", Task("Red box", "Green cylinder", description="one green landmark cylinder"))
register_task(
    "two_goal", Task("Red box", "Green cylinder", description="two identical green cylinders: the text is ambiguous")
)
