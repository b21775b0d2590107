"""One-frame perception runs for debugging and pictures (``colf-mb perceive`` and ``colf-mb render``)."""

from __future__ import annotations

import math

import torch

from colf_mb.perception.camera import CameraPose, CameraSpec, OnboardCameras, grounding_images
from colf_mb.perception.localize import LocalizeConfig, localize


def make_scene(scenario: str, seed: int = 0, face: str | None = None, num_envs: int = 1, device: str = "cpu"):
    """A reset environment of ``scenario``; ``face`` = ``object`` / ``goal`` turns each robot toward
    the box / its goal landmark first."""
    from colf_mb.scenarios import register_real_world
    from physics import EnvConfig, TransportEnv

    register_real_world()  # the real-world counterparts are evaluation scenarios too

    env = TransportEnv(EnvConfig(num_envs=num_envs, scenario=scenario, seed=seed, device=device))
    env.reset()
    if face is not None:
        face_toward(env, face)
    return env


def face_toward(env, what: str) -> None:
    """Turn every robot in place toward the box (``object``) or its goal landmark (``goal``)."""
    if what not in ("object", "goal"):
        raise ValueError(f"unknown face target {what!r}; valid choices: object, goal")
    robots = env.robot_pose.clone()
    target = env.object_pose[:, None, :2] if what == "object" else env._goal_xy()
    d = target - robots[..., :2]
    robots[..., 2] = torch.atan2(d[..., 1], d[..., 0])
    env.reset_to(env.object_pose.clone(), robots, env.goal_pos.clone(), goal_index=env.goal_index.clone())


def perceive_once(env, text: str, grounder, spec: CameraSpec | None = None, cfg: LocalizeConfig = LocalizeConfig(),
                  cameras: OnboardCameras | None = None) -> dict:
    """Render every camera, ground ``text`` and localise. Returns frame, similarity maps [N, 2, S, S]
    and the detection (views flattened to [N * 2])."""
    cameras = cameras or OnboardCameras(env, spec)
    frame = cameras.render()
    n, s = env.num_envs, cameras.spec
    maps = grounder.similarity(grounding_images(frame.rgb.reshape(n * 2, s.height, s.width, 3), s), text)
    pose = CameraPose(frame.pose.position.reshape(-1, 3), frame.pose.rotation.reshape(-1, 3, 3))
    det = localize(maps, frame.depth.reshape(n * 2, s.height, s.width), pose, s, cfg)
    return {"frame": frame, "maps": maps.view(n, 2, *maps.shape[-2:]), "detection": det, "cameras": cameras}


def report(env, text: str, result: dict, looks) -> dict:
    """JSON-ready per-robot estimate (world x, y [m]), truth (the nearest object the text names) and error [m]."""
    from colf_mb.perception.scene_objects import named_objects

    det = _detection_on_cpu(result["detection"])
    try:
        named = named_objects(env, looks, text)
    except ValueError:
        named = []  # words outside the built-in vocabulary (e.g. for CLIPSeg): no ground truth
    robots = []
    for i in range(2):
        est = det.point[i, :2]
        entry = {"robot": i, "role": ("leader", "follower")[i], "found": bool(det.found[i]), "pixels": int(det.pixels[i])}
        entry["estimate"] = [round(float(v), 4) for v in est] if det.found[i] else None
        anchor = est if det.found[i] else env.robot_pose[0, i, :2].cpu()
        if named:
            dists = torch.stack([(o.xy[0] - anchor).norm() for o in named])
            best = named[int(dists.argmin())]
            entry["truth"] = [round(float(v), 4) for v in best.xy[0]]
            entry["truth_object"] = best.name
            entry["error_m"] = round(float((best.xy[0] - est).norm()), 4) if det.found[i] else None
        else:
            entry["truth"] = entry["truth_object"] = entry["error_m"] = None
        robots.append(entry)
    return {"text": text, "named_objects": [o.name for o in named], "robots": robots}


def _detection_on_cpu(det):
    from colf_mb.perception.localize import Detection

    return Detection(*(t.cpu() for t in (det.found, det.point, det.uv, det.depth, det.pixels)))


def save_figure(env, texts: list[str], results: list[dict], path: str, looks) -> None:
    """PNG: per robot, the RGB view, and per text its similarity map over the view with the 2D
    location; plus a top-down plot of the estimated versus true positions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from colf_mb.perception.scene_objects import named_objects, scene_objects

    spec = results[0]["cameras"].spec
    frame = results[0]["frame"]
    cols = 1 + len(texts)
    fig = plt.figure(figsize=(3.2 * cols + 5.0, 5.2))
    grid = fig.add_gridspec(2, cols + 2)
    colours = ("tab:red", "tab:green", "tab:blue", "tab:orange")
    for i in range(2):
        ax = fig.add_subplot(grid[i, 0])
        ax.imshow(frame.rgb[0, i].cpu().numpy(), extent=(0, spec.width, spec.height, 0))
        ax.set_title(f"robot {i} ({('leader', 'follower')[i]}) camera", fontsize=8)
        for k, (text, res) in enumerate(zip(texts, results)):
            det = _detection_on_cpu(res["detection"])
            axm = fig.add_subplot(grid[i, 1 + k])
            axm.imshow(frame.rgb[0, i].cpu().numpy(), extent=(0, spec.width, spec.height, 0))
            axm.imshow(res["maps"][0, i].cpu().numpy(), extent=(0, spec.width, spec.height, 0), alpha=0.55, cmap="magma", vmin=0, vmax=1)
            if det.found[i]:
                axm.plot(*det.uv[i].numpy(), "x", color="cyan", ms=9, mew=2)
            axm.set_title(f"'{text}' similarity", fontsize=8)
        for a in fig.axes[-(1 + len(texts)):]:
            a.set_xticks([])
            a.set_yticks([])
    ax = fig.add_subplot(grid[:, cols:])
    for obj in scene_objects(env, looks):
        x, y = obj.xy[0].tolist()
        ax.plot(x, y, "s" if obj.look.category != "robot" else "^", color=obj.look.rgb, ms=10, mec="k")
    pose = env.robot_pose[0].cpu()
    for i in range(2):
        x, y, yaw = pose[i].tolist()
        for s in (-1, 1):
            ax.plot([x, x + 4 * math.cos(yaw + s * 0.5 * spec.hfov)], [y, y + 4 * math.sin(yaw + s * 0.5 * spec.hfov)], ":", color="grey", lw=0.8)
        ax.annotate(f"robot {i}", (x, y), fontsize=8)
    for k, (text, res) in enumerate(zip(texts, results)):
        det = _detection_on_cpu(res["detection"])
        for i in range(2):
            if det.found[i]:
                ex, ey = det.point[i, :2].tolist()
                ax.plot(ex, ey, "x", color=colours[k], ms=10, mew=2, label=f"estimate '{text}'" if i == 0 else None)
                ax.annotate(str(i), (ex, ey), fontsize=7, color=colours[k])
        try:
            for obj in named_objects(env, looks, text):
                ax.plot(*obj.xy[0].tolist(), "o", mfc="none", mec=colours[k], ms=16, mew=1.5, label=f"truth '{text}'")
        except ValueError:
            pass
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title("top-down: estimates (x) vs truth (o) [m]", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
