"""Closed-loop evaluation of any :class:`physics.controller.Controller` in the Newton scene.

``trials`` environments run in parallel, one episode each (until termination or time-out); the
metrics are those of the CoLF paper, measured from the box centre to the landmark centre:

- ``sr_065``, ``sr_075``: success rates at a final object-goal distance below 0.65 m / 0.75 m,
  toward the **correct** landmark, the one assigned to the leader (``goal_index``): pushing the box
  to another landmark is a failure (the paper's "transport toward the correct goal landmark");
- ``ogd_mean``, ``ogd_std``: final distance [m] to that landmark;
- ``sr_any_065``, ``sr_any_075``, ``ogd_any_mean``: the same toward the *nearer* landmark (any
  landmark counts). With one landmark both sets are equal;
- ``terminated``: fraction of episodes ended by a fall or a robot-robot collision, split into
  ``fallen`` (a robot tilted over) and ``robots_collided`` (the two robots touched); an episode
  can count in both when both happen in its last step; ``fallen_leader`` and ``fallen_follower``:
  the fraction of episodes in which that robot fell (both can fall in one step);
- ``contact_losses_mean``: robot-box contact losses per episode (a robot that touched the box
  stops touching it), the failure mode of the rigid-contact assumption.
"""

from __future__ import annotations

import torch

from physics import EnvConfig, TransportEnv
from physics.closed_loop import Rollout, assigned_goal_distance, nearest_goal_distance, rollout  # noqa: F401  (the loop the metrics read)

SUCCESS_THRESHOLDS = (0.65, 0.75)


def correct_goal_distance(result: Rollout) -> torch.Tensor:
    """Final distance [m] [trials] of the box to the landmark assigned to the leader."""
    if result.final_object_xy is None or result.goal_index is None or result.goal_pos is None:
        raise ValueError("the rollout has no final box position, goal positions or goal_index; "
                         "run it with physics.closed_loop.rollout")
    return assigned_goal_distance(result.final_object_xy, result.goal_pos, result.goal_index)


def metrics(result: Rollout) -> dict:
    """The paper's metrics (see module docstring) of a :class:`Rollout`."""
    d = correct_goal_distance(result).float()
    d_any = result.final_distance.float()
    out = {f"sr_{int(round(t * 100)):03d}": float((d < t).float().mean()) for t in SUCCESS_THRESHOLDS}
    out.update({f"sr_any_{int(round(t * 100)):03d}": float((d_any < t).float().mean()) for t in SUCCESS_THRESHOLDS})
    out.update(
        ogd_mean=float(d.mean()),
        ogd_std=float(d.std(unbiased=False)),
        ogd_any_mean=float(d_any.mean()),
        trials=int(d.numel()),
        terminated=float(result.terminated.float().mean()),
        fallen=float(result.fallen.float().mean()),
        fallen_leader=float(result.fallen_by_robot[:, 0].float().mean()),
        fallen_follower=float(result.fallen_by_robot[:, 1].float().mean()),
        robots_collided=float(result.robots_collided.float().mean()),
        contact_losses_mean=float(result.contact_losses.mean()),
        env_steps_per_s=float(d.numel() * result.steps / max(result.wall_s, 1e-9)),
    )
    return out


def check_evaluation_scenario(scenario: str) -> None:
    """Raise ``ValueError`` unless ``scenario`` is an evaluation scenario (physical landmarks)."""
    from colf_mb.scenarios import register_real_world
    from physics.scenarios import get_scenario, scenario_names

    register_real_world()  # the real-world counterparts are evaluation scenarios too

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
    out.update(_perception_report(perceiving))
    if scenario in REAL_WORLD:
        out["sr_min_plus_020"] = success_rate(scenario, result.final_distance.cpu())
    if record:
        out["rollout"] = result
    return out


def seeded_initial_states(scenario: str, trials: int, seed: int, device: str = "cpu") -> tuple:
    """Object poses [trials, 3], robot poses [trials, 2, 3], goals [trials, G, 2] and goal index
    [trials, 2] exactly as ``TransportEnv.reset()`` of ``trials`` environments seeded ``seed`` draws
    them (the scenario's sampler, then the leader's landmark, from one generator). Drawn here rather
    than read back from a reset environment, whose poses come back through quaternions (1e-8 m off,
    enough to change single contact-rich episodes); ``tests/test_evaluation.py`` checks both agree."""
    from physics.scenarios import get_scenario

    sc = get_scenario(scenario)
    gen = torch.Generator(device=device)
    gen.manual_seed(seed)
    obj, robots, goals = sc.sample(trials, gen, device)
    index = torch.randint(0, sc.num_landmarks, (trials, 1), generator=gen, device=device).expand(-1, 2)
    return obj, robots, goals, index


def evaluate_seeds(
    controller,
    scenario: str = "one_goal",
    trials: int = 100,
    seeds=(0,),
    contact: str = "free",
    device: str = "cpu",
    record: bool = False,
    progress: bool = False,
    perception=None,
    **env_kwargs,
) -> list[dict]:
    """:func:`evaluate` for each of ``seeds``, run as one batched environment of ``len(seeds) *
    trials`` envs: block k starts from the initial states that ``evaluate(..., seed=seeds[k])``
    starts from (:func:`seeded_initial_states`), and its metrics are computed from its own trials.
    The environments are independent, but a batch's size changes the rounding of the policy's
    matrix products (about 1e-7), which contact can grow into a different single episode: a block
    holds the same trials as the seed run alone statistically, not bit for bit. One batch keeps a
    GPU busy where one seed's ``trials`` would not. Perception statistics (``perception``) are the
    whole batch's; ``record`` adds each block's :class:`Rollout` under ``"rollout"``. Returns one
    result per seed, in order."""
    from colf_mb.scenarios import REAL_WORLD, success_rate

    seeds = [int(s) for s in seeds]
    if trials < 1:
        raise ValueError(f"trials must be at least 1, got {trials}")
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be a non-empty list of distinct integers, got {seeds}")
    check_evaluation_scenario(scenario)
    starts = [seeded_initial_states(scenario, trials, seed, device) for seed in seeds]
    perceiving = _with_perception(controller, perception)
    env = TransportEnv(EnvConfig(num_envs=trials * len(seeds), device=device, scenario=scenario, contact=contact, seed=seeds[0], **env_kwargs))
    env.reset()
    obj, robots, goals, index = (torch.cat(parts) for parts in zip(*starts))
    env.reset_to(obj, robots, goals, goal_index=index)
    result = rollout(env, perceiving, record=record, progress=progress)
    report = _perception_report(perceiving)
    name = getattr(controller, "name", type(controller).__name__)
    outs = []
    for k, seed in enumerate(seeds):
        block = result.select(slice(k * trials, (k + 1) * trials))
        out = metrics(block)
        out.update(scenario=scenario, contact=contact, seed=seed, controller=name, batch_trials=trials * len(seeds))
        out.update(report)
        if scenario in REAL_WORLD:
            out["sr_min_plus_020"] = success_rate(scenario, block.final_distance.cpu())
        if record:
            out["rollout"] = block
        outs.append(out)
    return outs


def _perception_report(perceiving) -> dict:
    """``perception_mode`` of the controller that ran (``oracle`` unless it perceives, whether
    :func:`_with_perception` or the caller wrapped it) and, under perception, ``perception``: its
    statistics."""
    from colf_mb.perception.wrapper import PerceivingController

    if not isinstance(perceiving, PerceivingController):
        return {"perception_mode": "oracle"}
    return {"perception_mode": perceiving.cfg.grounder, "perception": perceiving.stats()}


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
