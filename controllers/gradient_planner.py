"""Gradient-based receding-horizon push planner through the differentiable simulator.

Every ``replan_every`` control steps the planner copies the environment's physics state into a
:class:`physics.diff.DiffSim` (the same scene, kernels and solver as the environment, with the
planner's own model parameters: box mass and friction, e.g. from ``colf-mb sysid``), and improves
both robots' command sequences over the next ``horizon`` steps with a few normalised gradient
steps on a planning cost, computed by back-propagation through the rollout (``wp.Tape``). The
plan is warm-started from the previous one, shifted; its first ``replan_every`` commands are
applied open loop.

Planning cost per environment (mean over the horizon's steps):

- ``w_goal`` x box-goal distance [m] (the goal is landmark ``goal_index[:, 0]``);
- ``w_push`` x squared distance [m^2] of each robot from its pushing pose: ``push_offset`` behind
  the box centre on the line from the goal through the box, ``lateral_offset`` to the robot's side
  (sides assigned at reset from where the robots stand), plus ``w_heading`` x (1 - cos) of the
  robot's heading error to the pushing direction;
  (in ``attached`` mode only for a robot not yet joined to the box);
- ``w_spacing`` x squared shortfall of the robots' distance below ``min_spacing`` [m] (touching
  robots terminate an episode);
- ``w_effort`` x squared commands (mean over the horizon).

What each robot uses: the full physics state (both robots, box, landmarks) and the leader's goal;
it is a centralised planner. The box-goal term has a gradient only once a robot touches the box
within the horizon; before that the pushing-pose term brings the robots there.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import torch


@dataclass
class GradientPlannerConfig:
    """Parameters of :class:`GradientPlanner` (SI units)."""

    horizon: int = 20
    """Planned control steps (0.4 s at 50 Hz)."""
    replan_every: int = 5
    """Control steps applied from each plan before replanning."""
    iterations: int = 3
    """Gradient steps per replanning."""
    step_size: float = 0.2
    """[m/s, rad/s] change of the most sensitive command per gradient step (the step is the
    gradient scaled so that its largest entry per environment is this; scale-free, so the
    steep gradients of stiff contacts do not blow the plan up)."""
    window: int | None = None
    """Truncated back-propagation window [control steps] (None: the exact gradient)."""
    box_mass: float = 11.0
    """Model box mass [kg] (the environment's nominal; pass a sysid estimate)."""
    box_friction: float = 0.5
    """Model box-ground friction [-]."""
    robot_box_friction: float = 0.5
    """Model robot-box friction [-]."""
    push_offset: float = 0.55
    """[m] pushing pose behind the box centre (box half-size 0.295 m + robot half-length 0.3 m,
    less 4.5 cm so that a robot there presses on the box)."""
    lateral_offset: float = 0.25
    """[m] each robot's pushing pose sideways from the pushing line."""
    min_spacing: float = 0.5
    """[m] robot centre distance below which the spacing term acts (robots are 0.3 m wide and
    0.6 m long: approaching robots that are not yet aligned need more than their width)."""
    w_goal: float = 1.0
    w_push: float = 1.0
    w_heading: float = 1.0
    w_spacing: float = 20.0
    w_effort: float = 0.01


class GradientPlanner:
    """Receding-horizon optimisation of both robots' commands through :mod:`physics.diff`."""

    name = "gradient_planner"

    def __init__(self, cfg: GradientPlannerConfig | None = None, device: str = "cpu"):
        """``device``: where the environment runs (the registry's factory signature); the planner's
        own model always runs on the CPU."""
        self.cfg = cfg or GradientPlannerConfig()
        if self.cfg.horizon < 1 or self.cfg.replan_every < 1 or self.cfg.replan_every > self.cfg.horizon:
            raise ValueError("need horizon >= replan_every >= 1")
        self.sim = None
        self.plan: torch.Tensor | None = None  # [N, horizon, 2, 3]
        self.side: torch.Tensor | None = None  # [N, 2]: -1 / +1, side of the pushing line per robot
        self.latched: torch.Tensor | None = None  # [N, 2]: 1 where a robot is joined to the box (attached mode)
        self._step = 0
        self.diverged_updates = 0  # gradient steps skipped because the model rollout diverged
        self.last_costs: list[torch.Tensor] = []  # planning cost [N] before each gradient step of the last replanning

    # ------------------------------------------------------------------ protocol
    def reset(self, env, env_ids: torch.Tensor | None = None) -> None:
        from physics.diff import DiffSim

        n = env.num_envs
        key = (n, env.cfg.scenario, env.cfg.contact, env.cfg.robot)
        if self.sim is None or self._key != key:
            # the planner's model: the environment's scene with SemiImplicit (differentiable), on the CPU
            self.sim = DiffSim(n, self.cfg.horizon, scenario=env.cfg.scenario, contact=env.cfg.contact, robot=env.cfg.robot)
            self._key = key
            self.plan = torch.zeros(n, self.cfg.horizon, 2, 3)
            self.side = torch.zeros(n, 2)
            self.latched = torch.zeros(n, 2)
        ids = torch.arange(n) if env_ids is None else torch.as_tensor(env_ids, dtype=torch.long).cpu()
        self.plan[ids] = 0.0
        self.side[ids] = self._sides(env)[ids]
        if env_ids is None:
            self._step = 0

    def act(self, env, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        if self.sim is None:
            self.reset(env)
        k = self._step % self.cfg.replan_every
        if k == 0:
            self._replan(env)
        self._step += 1
        return self.plan[:, k].to(env.device)

    # ------------------------------------------------------------------ planning
    def _goal(self, env) -> torch.Tensor:
        """Leader's goal landmark [N, 2]."""
        idx = env.goal_index[:, 0]
        return env.goal_pos[torch.arange(env.num_envs, device=env.device), idx].cpu()

    def _sides(self, env) -> torch.Tensor:
        """-1 / +1 per robot [N, 2]: the robot standing further to the right of the pushing direction takes the right slot."""
        box = env.object_pose[:, :2].cpu()
        u = _unit(self._goal(env) - box)
        perp = torch.stack([-u[:, 1], u[:, 0]], -1)
        lateral = ((env.robot_pose[..., :2].cpu() - box[:, None]) * perp[:, None]).sum(-1)
        right_is_0 = lateral[:, 0] <= lateral[:, 1]
        return torch.where(right_is_0[:, None], torch.tensor([-1.0, 1.0]), torch.tensor([1.0, -1.0]))

    def state_cost(self, traj, goal: torch.Tensor) -> torch.Tensor:
        """State part [N] of the planning cost of a :class:`physics.diff.Trajectory` (steps 1..H)."""
        c = self.cfg
        box = traj.object_pose[:, 1:, :2]
        robots = traj.robot_pose[:, 1:]
        to_goal = goal[:, None] - box
        goal_dist = (to_goal.square().sum(-1) + 1e-6).sqrt()
        u = to_goal / goal_dist[..., None]
        perp = torch.stack([-u[..., 1], u[..., 0]], -1)
        push = box[:, :, None] - c.push_offset * u[:, :, None] + c.lateral_offset * self.side[:, None, :, None] * perp[:, :, None]
        push_err = (robots[..., :2] - push).square().sum(-1)
        heading = torch.atan2(u[..., 1], u[..., 0])[..., None]
        heading_err = 1.0 - torch.cos(robots[..., 2] - heading)
        spacing = (robots[:, :, 0, :2] - robots[:, :, 1, :2]).square().sum(-1).add(1e-6).sqrt()
        crowding = torch.relu(c.min_spacing - spacing).square()
        free = 1.0 - self.latched  # a robot joined to the box (attached mode) has no pushing pose to reach
        per_step = (c.w_goal * goal_dist + c.w_push * (free[:, None] * push_err).sum(-1)
                    + c.w_heading * (free[:, None] * heading_err).sum(-1) + c.w_spacing * crowding)
        return per_step.mean(1)

    def _replan(self, env) -> None:
        from physics.diff import SimState, clip_commands, rollout

        c = self.cfg
        start = SimState.from_env(env).to("cpu")
        goal = self._goal(env)
        self.latched = env.latched.float().cpu()
        limit = env.action_limit.cpu()
        shift = c.replan_every if self._step > 0 else 0
        plan = torch.cat([self.plan[:, shift:], self.plan[:, -1:].expand(-1, shift, -1, -1)], 1)
        self.last_costs = []
        for _ in range(c.iterations):
            result = rollout(self.sim, plan, c.box_mass, c.box_friction, start, cost=lambda traj: self.state_cost(traj, goal),
                             window=c.window, robot_box_friction=c.robot_box_friction)
            self.last_costs.append(result.cost + self._effort(plan))
            grad = result.grads["commands"] + 2.0 * c.w_effort * plan / c.horizon
            finite = torch.isfinite(grad).flatten(1).all(1) & torch.isfinite(result.cost)
            if not finite.all():
                self._count_diverged(int((~finite).sum()))
            grad = torch.where(finite[:, None, None, None], grad, torch.zeros_like(grad))
            scale = grad.abs().flatten(1).max(1).values.clamp_min(1e-12)
            plan = clip_commands(plan - c.step_size * grad / scale[:, None, None, None], limit)
        self.plan = plan

    def _count_diverged(self, count: int) -> None:
        """A rollout of the planner's model diverged (NaN): that environment keeps its plan for this
        step. Counted in ``diverged_updates`` and reported once as a warning."""
        if self.diverged_updates == 0:
            warnings.warn("gradient_planner: the planner's model rollout diverged; keeping the previous plan "
                          "for that environment (see GradientPlanner.diverged_updates)", RuntimeWarning, stacklevel=3)
        self.diverged_updates += count

    def _effort(self, plan: torch.Tensor) -> torch.Tensor:
        return self.cfg.w_effort * plan.square().sum((-1, -2)).mean(1)

    def plan_cost(self, env, plan: torch.Tensor) -> torch.Tensor:
        """Planning cost [N] of commands ``plan`` [N, horizon, 2, 3] from ``env``'s current state."""
        from physics.diff import SimState, rollout

        c = self.cfg
        if self.sim is None:
            self.reset(env)
        goal = self._goal(env)
        self.latched = env.latched.float().cpu()
        start = SimState.from_env(env).to("cpu")
        result = rollout(self.sim, plan, c.box_mass, c.box_friction, start,
                         cost=lambda traj: self.state_cost(traj, goal), requires_grad=False, robot_box_friction=c.robot_box_friction)
        return result.cost + self._effort(plan)


def _unit(v: torch.Tensor) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(1e-6)


def register() -> None:
    """Register ``gradient_planner`` (default parameters) in :mod:`colf_mb.registry`."""
    from physics.controller import register_controller

    register_controller(GradientPlanner.name, lambda device: GradientPlanner(device=device),
                        "receding-horizon gradient steps through the differentiable Newton rollout (slow on the CPU)")


