"""A :class:`~physics.controller.Controller` wrapper that runs any controller on perceived targets.

Every ``every`` steps the robots perceive (:class:`~colf_mb.perception.pipeline.Perception`);
the wrapped controller then sees o_obj / o_goal estimates instead of the truth. A robot that has not
yet seen what its policy conditions on (leader: object and goal; follower: the object, and the goal
where the follower's policy takes one, :func:`follower_observes_goal`) rotates in place at
``search_rate`` instead of following the controller. New episodes (``env.episode_step == 0``,
including the environment's automatic resets) start with no estimates.

The rule per method (shipped policies): MAPPO and MAPPO (AAC) read ``symmetric`` observations
(object and goal) for both robots, so both robots search for both targets; CoLF, CoLF w/o CE and
CoLF w/o AAC give the follower ``follower`` observations (no goal), so it searches for the object
only. Controllers that read the simulator's state (the model-based ones) declare nothing: their
follower searches for the object only, as before.
"""

from __future__ import annotations

import torch

from colf_mb.perception.pipeline import UNPERCEIVED, Perception, PerceptionConfig

GOAL_SOURCES = ("symmetric", "leader")
"""Observation groups that hold o_goal (:mod:`physics.observations`); ``follower`` does not."""


def follower_observes_goal(controller) -> bool:
    """Whether ``controller``'s follower conditions on a goal: its ``follower_observes_goal``
    attribute where it has one, else, for learned policies, whether the follower's observation
    source (``sources["follower"]``, e.g. ``symmetric:1``) is a group holding o_goal; False otherwise."""
    declared = getattr(controller, "follower_observes_goal", None)
    if declared is not None:
        return bool(declared)
    sources = getattr(controller, "sources", None)
    if isinstance(sources, dict) and "follower" in sources:
        return str(sources["follower"]).split(":")[0] in GOAL_SOURCES
    return False


class PerceivingController:
    def __init__(self, controller, cfg: PerceptionConfig | None = None, grounder=None):
        sources = getattr(controller, "sources", None)
        unperceived = [s for s in (sources.values() if isinstance(sources, dict) else ()) if str(s).split(":")[0] in UNPERCEIVED]
        if unperceived:
            raise ValueError(f"perception must feed every observation the controller reads, got a policy reading "
                             f"{unperceived[0]!r} (the box's velocity), which perception does not estimate; evaluate "
                             f"{getattr(controller, 'name', 'it')} on ground truth (perception oracle)")
        self.controller, self.cfg, self._grounder = controller, cfg or PerceptionConfig(), grounder
        self.perception: Perception | None = None
        self.name = f"{getattr(controller, 'name', type(controller).__name__)}+{self.cfg.grounder}"
        self._tick = 0

    def _bind(self, env) -> Perception:
        if self.perception is None or self.perception.env is not env:
            self.perception = Perception(env, self.cfg, self._grounder)
            if self.cfg.follower_searches_goal is None:
                self.perception.follower_searches_goal = follower_observes_goal(self.controller)
            self._grounder = self.perception.grounder  # reuse the loaded network for the next env
        return self.perception

    def reset(self, env, env_ids=None) -> None:
        perception = self._bind(env)
        mask = torch.ones(env.num_envs, dtype=torch.bool, device=env.device)
        if env_ids is not None:
            mask = torch.zeros(env.num_envs, dtype=torch.bool, device=env.device)
            mask[torch.as_tensor(env_ids, device=env.device)] = True
        perception.reset(mask)
        self._tick = 0
        self.controller.reset(env, env_ids)

    def act(self, env, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        perception = self._bind(env)
        perception.reset(env.episode_step == 0)
        if self._tick % self.cfg.every == 0:
            perception.perceive()
        self._tick += 1
        actions = self.controller.act(env, perception.observe(obs))
        search = perception.searching().to(actions.device)
        spin = torch.tensor([0.0, 0.0, self.cfg.search_rate], device=actions.device, dtype=actions.dtype)
        return torch.where(search[..., None], spin, actions)

    def stats(self) -> dict:
        return self.perception.stats() if self.perception is not None else {}
