"""Closed-loop evaluation of any :class:`colf_mb.controller.Controller` in the Newton scene.

``trials`` environments run in parallel, one episode each (until termination or time-out); the
metrics are those of the CoLF paper, measured from the box centre to the landmark centre (with two
landmarks, to the nearer one):

- ``sr_065``, ``sr_075``: success rates at a final object-goal distance below 0.65 m / 0.75 m;
- ``ogd_mean``, ``ogd_std``: final object-goal distance [m];
- ``terminated``: fraction of episodes ended by a fall or a robot-robot collision, split into
  ``fallen`` (a robot tilted over) and ``robots_collided`` (the two robots touched); an episode
  can count in both when both happen in its last step;
- ``contact_losses_mean``: robot-box contact losses per episode (a robot that touched the box
  stops touching it), the failure mode of the rigid-contact assumption.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import torch
from tqdm import tqdm

from physics import EnvConfig, TransportEnv

SUCCESS_THRESHOLDS = (0.65, 0.75)


@dataclass
class Rollout:
    """Per-trial outcomes and, if recorded, trajectories [T, trials, ...]."""

    final_distance: torch.Tensor
    terminated: torch.Tensor
    fallen: torch.Tensor
    robots_collided: torch.Tensor
    contact_losses: torch.Tensor
    steps: int
    wall_s: float
    object_traj: torch.Tensor | None = None
    robot_traj: torch.Tensor | None = None
    goal_pos: torch.Tensor | None = None


def nearest_goal_distance(object_xy: torch.Tensor, goal_pos: torch.Tensor) -> torch.Tensor:
    """Distance [m] from object_xy [N, 2] to the nearest of goal_pos [N, G, 2]."""
    return (goal_pos - object_xy[:, None, :]).norm(dim=-1).min(dim=-1).values


def rollout(env: TransportEnv, controller, record: bool = False, progress: bool = False) -> Rollout:
    """Run one episode per environment from ``env``'s current state (call ``env.reset()`` first)."""
    n = env.num_envs
    obs = env.observe()
    controller.reset(env)
    active = torch.ones(n, dtype=torch.bool, device=env.device)
    final_distance = torch.zeros(n, device=env.device)
    terminated_any = torch.zeros(n, dtype=torch.bool, device=env.device)
    fallen_any = torch.zeros(n, dtype=torch.bool, device=env.device)
    collided_any = torch.zeros(n, dtype=torch.bool, device=env.device)
    losses = torch.zeros(n, device=env.device)
    was_touching = torch.zeros(n, 2, dtype=torch.bool, device=env.device)
    goal_pos = env.goal_pos.clone()
    obj_traj, robot_traj = [], []
    start = time.perf_counter()
    steps = 0
    bar = tqdm(total=env.max_episode_steps, desc=f"eval {getattr(controller, 'name', '?')}", disable=not progress, leave=False)
    while active.any() and steps < env.max_episode_steps:
        if record:
            obj_traj.append(env.object_pose.clone())
            robot_traj.append(env.robot_pose.clone())
        actions = controller.act(env, obs)
        obs, _, terminated, truncated, info = env.step(actions)
        steps += 1
        bar.update(1)
        touching = info["box_contact"]
        losses += (active[:, None] & was_touching & ~touching).sum(-1).float()
        was_touching = touching
        done = (terminated | truncated) & active
        final_distance = torch.where(done, nearest_goal_distance(info["object_pose"][:, :2], goal_pos), final_distance)
        terminated_any |= terminated & active
        fallen_any |= info["fallen"].any(-1) & active
        collided_any |= info["robots_collided"] & active
        active &= ~done
    bar.close()
    if active.any():  # episodes cut by the step budget end where they are
        final_distance = torch.where(active, nearest_goal_distance(env.object_pose[:, :2], goal_pos), final_distance)
    return Rollout(
        final_distance=final_distance,
        terminated=terminated_any,
        fallen=fallen_any,
        robots_collided=collided_any,
        contact_losses=losses,
        steps=steps,
        wall_s=time.perf_counter() - start,
        object_traj=torch.stack(obj_traj) if record else None,
        robot_traj=torch.stack(robot_traj) if record else None,
        goal_pos=goal_pos,
    )


def metrics(result: Rollout) -> dict:
    """The paper's metrics (see module docstring) of a :class:`Rollout`."""
    d = result.final_distance.float()
    out = {f"sr_{int(round(t * 100)):03d}": float((d < t).float().mean()) for t in SUCCESS_THRESHOLDS}
    out.update(
        ogd_mean=float(d.mean()),
        ogd_std=float(d.std(unbiased=False)),
        trials=int(d.numel()),
        terminated=float(result.terminated.float().mean()),
        fallen=float(result.fallen.float().mean()),
        robots_collided=float(result.robots_collided.float().mean()),
        contact_losses_mean=float(result.contact_losses.mean()),
        env_steps_per_s=float(d.numel() * result.steps / max(result.wall_s, 1e-9)),
    )
    return out


def check_evaluation_scenario(scenario: str) -> None:
    """Raise ``ValueError`` unless ``scenario`` is an evaluation scenario (physical landmarks)."""
    import colf_mb.scenarios  # noqa: F401  (registers the real-world counterparts)
    from physics.scenarios import get_scenario, scenario_names

    valid = [name for name in scenario_names() if get_scenario(name).landmarks_collide]
    if scenario not in valid:
        why = " (a training distribution with a point goal)" if scenario in scenario_names() else ""
        raise ValueError(f"scenario must be an evaluation scenario, one of {', '.join(valid)}, got {scenario!r}{why}; "
                         f"use one_goal or two_goal")


def evaluate(
    controller,
    scenario: str = "one_goal",
    trials: int = 100,
    contact: str = "free",
    seed: int = 0,
    device: str = "cpu",
    record: bool = False,
    progress: bool = False,
    perception=None,
    **env_kwargs,
) -> dict:
    """Evaluate ``controller`` on ``trials`` seeded episodes of ``scenario``; returns the metrics
    (and the :class:`Rollout` under ``"rollout"`` when ``record``).

    ``perception``: None or ``"oracle"`` (ground-truth o_obj / o_goal), ``"builtin"`` / ``"clipseg"``
    (onboard cameras and that grounder) or a :class:`colf_mb.perception.pipeline.PerceptionConfig`;
    with perception the result holds ``"perception"`` (detection / hold / search fractions, errors).
    Scenarios of :mod:`colf_mb.scenarios` also report ``sr_min_plus_020`` (final distance at most
    0.20 m above the minimum achievable)."""
    from colf_mb.scenarios import REAL_WORLD, success_rate

    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    check_evaluation_scenario(scenario)
    perceiving = _with_perception(controller, perception)
    env = TransportEnv(EnvConfig(num_envs=trials, device=device, scenario=scenario, contact=contact, seed=seed, **env_kwargs))
    env.reset()
    result = rollout(env, perceiving, record=record, progress=progress)
    out = metrics(result)
    out.update(scenario=scenario, contact=contact, seed=seed, controller=getattr(controller, "name", type(controller).__name__))
    out["perception_mode"] = perceiving.cfg.grounder if perceiving is not controller else "oracle"
    if scenario in REAL_WORLD:
        out["sr_min_plus_020"] = success_rate(scenario, result.final_distance.cpu())
    if perceiving is not controller:
        out["perception"] = perceiving.stats()
    if record:
        out["rollout"] = result
    return out


def _with_perception(controller, perception):
    """``controller`` wrapped so that it sees perceived targets (see :func:`evaluate`)."""
    if perception is None or perception == "oracle":
        return controller
    from colf_mb.perception.pipeline import PERCEPTION_MODES, PerceptionConfig
    from colf_mb.perception.wrapper import PerceivingController

    if isinstance(perception, str):
        if perception not in PERCEPTION_MODES:
            raise ValueError(f"unknown perception {perception!r}; valid choices: {', '.join(PERCEPTION_MODES)}")
        perception = PerceptionConfig(grounder=perception)
    if not isinstance(perception, PerceptionConfig):
        raise TypeError(f"perception must be None, a name ({', '.join(PERCEPTION_MODES)}) or a PerceptionConfig, got {perception!r}")
    return PerceivingController(controller, perception)
