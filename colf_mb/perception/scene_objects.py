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
    world0 = layout.world0_shapes()
    labels = [model.shape_label[s] for s in world0]
    shape_body = model.shape_body.numpy()[world0]
    shape_pos = model.shape_transform.numpy()[world0, :3]
    box, robots, marks = int(layout.box_bodies()[0]), [int(b) for b in layout.robot_bodies()[:2]], [int(b) for b in layout.landmark_bodies()[0]]
    out, seen = [], {}
    for s, label in enumerate(labels):
        name = object_name(label)
        seen.setdefault(name, []).append(s)
    for name, shapes in seen.items():
        look = looks[name]
        if look.category == "ground":
            continue
        body = int(shape_body[shapes[0]])  # a legged robot's first shape is its trunk's
        if body == box:
            xy = env.object_pose[:, :2]
        elif body in robots:
            xy = env.robot_pose[:, robots.index(body), :2]
        elif body in marks:
            xy = env.goal_pos[:, marks.index(body)]
        else:
            pts = shape_pos[shapes, :2]
            centre = 0.5 * (pts.min(0) + pts.max(0))
            xy = torch.as_tensor(np.asarray(centre, dtype=np.float32)).expand(env.num_envs, 2)
        out.append(SceneObject(name, look, xy.detach().cpu().clone()))
    # several landmarks share the default label "landmark": split them per body
    return _split_shared_landmarks(env, out, labels, shape_body)


def _split_shared_landmarks(env, objs, labels, shape_body):
    landmarks = [int(b) for b in env.layout.landmark_bodies()[0]]
    result = []
    for obj in objs:
        bodies = sorted({int(shape_body[s]) for s, lab in enumerate(labels) if object_name(lab) == obj.name})
        marks = [landmarks.index(b) for b in bodies if b in landmarks]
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
