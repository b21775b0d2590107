"""Perception benchmarks: position error at a given range, and perception-based evaluation throughput."""

from __future__ import annotations

import math
import time

import torch

from colf_mb.perception.localize import LocalizeConfig


def place_at_range(env, target: str, distance: float, gen: torch.Generator, yaw_jitter: float = 0.3) -> None:
    """Put both robots ``distance`` [m] from the target (``object``: the box, ``goal``: robot i's goal
    landmark), on the start side (bearings from the target within +-60 deg of -x, at least 0.6 rad
    apart), facing it up to ``yaw_jitter`` [rad] off. The box is parked behind the robots when the
    goal is the target, so it never hides the landmark."""
    n = env.num_envs
    obj = env.object_pose.clone()
    centre = obj[:, :2] if target == "object" else env._goal_xy()[:, 0]
    b0 = math.pi + (torch.rand(n, generator=gen) * 2 - 1) * (math.pi / 3)
    sep = (0.6 + torch.rand(n, generator=gen) * 0.6) * torch.where(torch.rand(n, generator=gen) < 0.5, -1.0, 1.0)
    jitter = (torch.rand(n, 2, generator=gen) * 2 - 1) * yaw_jitter  # drawn on the host: the same on every device
    b0, sep, jitter = (t.to(env.device) for t in (b0, sep, jitter))
    bearings = torch.stack([b0, b0 + sep], -1)
    xy = centre[:, None] + distance * torch.stack([bearings.cos(), bearings.sin()], -1)
    aim = centre[:, None] - xy
    yaw = torch.atan2(aim[..., 1], aim[..., 0]) + jitter
    if target == "goal":  # box well behind the robots, out of their view
        obj[:, :2] = centre + (distance + 2.5) * torch.stack([b0.cos(), b0.sin()], -1)
    env.reset_to(obj, torch.cat([xy, yaw[..., None]], -1), env.goal_pos.clone(), goal_index=env.goal_index.clone())


def range_error(distance: float = 3.0, trials: int = 64, target: str = "object", scenario: str = "one_goal", seed: int = 0,
                grounder=None, cfg: LocalizeConfig = LocalizeConfig(), spec=None, device: str = "cpu") -> dict:
    """Position error [m] of single-frame estimates of the target at ``distance`` [m] (target in view).

    Returns the median, 90th percentile and mean error over the robots that detected the target
    (error against the nearest object the text names: for ambiguous texts this is the localisation
    error, not the misalignment), and the detection rate."""
    from colf_mb.perception.debug import make_scene, perceive_once
    from colf_mb.perception.grounding import make_grounder
    from colf_mb.perception.scene_objects import named_objects
    from colf_mb.perception.tasks import get_task

    if target not in ("object", "goal"):
        raise ValueError(f"unknown target {target!r}; valid choices: object, goal")
    from colf_mb.perception.camera import camera_spec

    spec = camera_spec(spec) if spec is not None else None
    env = make_scene(scenario, seed=seed, num_envs=trials, device=device)
    gen = torch.Generator().manual_seed(seed)
    place_at_range(env, target, distance, gen)
    task = get_task(scenario)
    text = task.object_text if target == "object" else task.goal_text
    grounder = grounder or make_grounder("builtin", device)
    res = perceive_once(env, text, grounder, spec, cfg)
    det = res["detection"]
    looks = res["cameras"].looks
    candidates = torch.stack([o.xy for o in named_objects(env, looks, text)], 1)  # [N, M, 2]
    est = det.point[:, :2].cpu().view(trials, 2, 2)
    err = (est[:, :, None] - candidates[:, None]).norm(dim=-1).min(-1).values.flatten()
    found = det.found.cpu()
    e = err[found]
    return {
        "scenario": scenario, "target": target, "text": text, "distance_m": distance, "views": int(found.numel()),
        "detection_rate": float(found.float().mean()),
        "median_error_m": float(e.median()) if e.numel() else float("nan"),
        "p90_error_m": float(e.quantile(0.9)) if e.numel() else float("nan"),
        "mean_error_m": float(e.mean()) if e.numel() else float("nan"),
        "localize": cfg.__dict__, "camera": res["cameras"].spec.label, "device": device,
    }


def perception_throughput(num_envs: int = 8, steps: int = 100, scenario: str = "one_goal", every: int = 1,
                          grounder: str = "builtin", seed: int = 0, device: str = "cpu", camera: str = "fast") -> dict:
    """Env-steps/s of a perception-based rollout (scripted observation-driven pusher wrapped by
    :class:`~colf_mb.perception.wrapper.PerceivingController`) and of the same rollout on ground truth."""
    from colf_mb.evaluation import rollout
    from colf_mb.perception.pipeline import PerceptionConfig
    from colf_mb.perception.scripted import ObservationPusher
    from colf_mb.perception.wrapper import PerceivingController
    from physics import EnvConfig, TransportEnv

    from physics.bench import device_name

    out = {"num_envs": num_envs, "steps": steps, "scenario": scenario, "every": every, "grounder": grounder, "camera": camera,
           "torch_threads": torch.get_num_threads(), "device": device, "device_name": device_name(device)}
    for mode in ("oracle", "perception"):
        env = TransportEnv(EnvConfig(num_envs=num_envs, scenario=scenario, seed=seed, episode_length_s=steps * 0.02, device=device))
        env.reset()
        controller = ObservationPusher()
        if mode == "perception":
            controller = PerceivingController(controller, PerceptionConfig(grounder=grounder, every=every, camera=camera))
            controller.reset(env)  # builds cameras and loads the network outside the timed loop
            controller.act(env, env.observe())
            env.reset()
        start = time.perf_counter()
        result = rollout(env, controller)
        wall = time.perf_counter() - start
        out[f"{mode}_env_steps_per_s"] = num_envs * result.steps / wall
        if mode == "perception":
            out["perception"] = controller.stats()
    return out
