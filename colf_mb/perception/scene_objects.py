"""Ground truth about the environment's nameable objects (for checks, pictures and error reports).

Never used by the estimator: it reads the simulator's state and the scene's labels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from colf_mb.perception.objects import ObjectLook, object_name


@dataclass
class SceneObject:
    name: str
    look: ObjectLook
    xy: torch.Tensor
    """Ground-point position [N, 2] [m] per environment."""


def scene_objects(env, looks: dict[str, ObjectLook]) -> list[SceneObject]:
    """Every object of world 0's labels with its current position in every environment: the box
    and robots from their bodies, landmark objects from ``env.goal_pos``, static props from the
    centre of their shapes' bounding box."""
    model, layout = env.model, env.layout
    labels = model.shape_label[: layout.shapes_per_world]
    shape_body = model.shape_body.numpy()[: layout.shapes_per_world]
    shape_pos = model.shape_transform.numpy()[: layout.shapes_per_world, :3]
    per_world = layout.bodies_per_world
    out, seen = [], {}
    for s, label in enumerate(labels):
        name = object_name(label)
        seen.setdefault(name, []).append(s)
    for name, shapes in seen.items():
        look = looks[name]
        if look.category == "ground":
            continue
        body = int(shape_body[shapes[0]])
        local = body % per_world if body >= 0 else -1
        if local == 0:
            xy = env.object_pose[:, :2]
        elif local in (1, 2):
            xy = env.robot_pose[:, local - 1, :2]
        elif local >= 3:
            xy = env.goal_pos[:, local - 3]
        else:
            pts = shape_pos[shapes, :2]
            centre = 0.5 * (pts.min(0) + pts.max(0))
            xy = torch.as_tensor(np.asarray(centre, dtype=np.float32)).expand(env.num_envs, 2)
        out.append(SceneObject(name, look, xy.detach().cpu().clone()))
    # several landmarks share the default label "landmark": split them per body
    return _split_shared_landmarks(env, out, labels, shape_body)


def _split_shared_landmarks(env, objs, labels, shape_body):
    per_world = env.layout.bodies_per_world
    result = []
    for obj in objs:
        bodies = sorted({int(shape_body[s]) for s, lab in enumerate(labels) if object_name(lab) == obj.name})
        marks = [b % per_world - 3 for b in bodies if b >= 0 and b % per_world >= 3]
        if len(marks) > 1:
            result += [SceneObject(f"{obj.name}{k}", obj.look, env.goal_pos[:, k].cpu().clone()) for k in marks]
        else:
            result.append(obj)
    return result


def look_matches(look: ObjectLook, words: list[str]) -> bool:
    """Does an object of ``look`` fit all the instruction's attribute words."""
    from colf_mb.perception.objects import CATEGORIES, HEIGHT_CLASSES, PALETTE

    if not look.nameable:
        return False
    for w in words:
        if w in PALETTE and look.color != w:
            return False
        if w in CATEGORIES and look.category != w:
            return False
        if w in HEIGHT_CLASSES and look.height_class != w:
            return False
    return True


def named_objects(env, looks: dict[str, ObjectLook], text: str) -> list[SceneObject]:
    """The scene objects that ``text`` describes (vocabulary words; see :mod:`vocabulary`)."""
    from colf_mb.perception.vocabulary import tokenize

    words = tokenize(text)
    return [o for o in scene_objects(env, looks) if look_matches(o.look, words)]
