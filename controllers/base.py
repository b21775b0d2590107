"""Shared machinery of the model-based push controllers (NMPC leader, centralised, linear MPC).

A :class:`PushController` runs the approach phase (:mod:`controllers.approach`) and, per
environment, from hand-over on, a rigid-contact planner: every ``mpc_period_s`` it solves the
planning problem for the composite's twist command nu_cmd and holds it in between (zero-order
hold, as the planner's discretisation assumes). Robot i's command is u_i = J_i nu_cmd for every
robot the controller commands; in leader-follower mode robot 1 runs the force-feedback follower
every environment step instead.

Batching: the environments share one solver object, but each solve is one problem, so the
controller loops over the environments that are due for a solve (at 10 Hz by default); the
follower law and the approach are batched in torch.

Failures: every solve's status is checked. A failed or non-converged solve never sends its
output: the controller uses the previous successful plan shifted by the time since it was
computed, or a zero twist if that plan is exhausted, and counts the event (``stats()``). Commands
are checked for NaN/inf before they leave (replaced by zero and counted; the count stays zero
unless something is broken).

Model knowledge: the planners are given the box's true mass and friction per environment
(``env.box_mass``, ``env.box_friction``): model-based transport assumes a known object.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import torch

from controllers.approach import ApproachConfig, ApproachPlanner, wrap
from controllers.follower import ForceFeedbackFollower
from controllers.model import TransportParams, build_composite
from controllers.nmpc import SolveResult
from controllers.sensing import box_plan_state, robot_poses_in_box

GOAL_STANDOFF = 0.6
"""[m] distance from the landmark centre at which the planners aim the box centre: the landmark's
radius (0.3 m) plus half the box (0.295 m): the box stops touching the landmark face-on, inside the
0.65 m success radius."""


@dataclass
class SolveStats:
    """Counters of one controller: solves, failures (not converged or not finite), cold solves (NMPC
    solves without a warm start) and cold retries among them (the first attempt did not converge;
    ``NMPCOptions.cold_retry_solver`` solved again), warm retries (the same for warm solves, with
    ``NMPCOptions.warm_retry``), fallbacks to the shifted previous plan / to
    zero, non-finite commands replaced, solve times [ms]."""

    solves: int = 0
    failures: int = 0
    cold_solves: int = 0
    cold_retries: int = 0
    warm_retries: int = 0
    fallback_shifted: int = 0
    fallback_zero: int = 0
    nan_commands: int = 0
    solve_ms: list = field(default_factory=list)
    qp_ms: list = field(default_factory=list)
    statuses: dict = field(default_factory=dict)

    def summary(self) -> dict:
        times = np.asarray(self.solve_ms, dtype=float)
        out = {
            "solves": self.solves,
            "failures": self.failures,
            "cold_solves": self.cold_solves,
            "cold_retries": self.cold_retries,
            "warm_retries": self.warm_retries,
            "fallback_shifted": self.fallback_shifted,
            "fallback_zero": self.fallback_zero,
            "nan_commands": self.nan_commands,
            "median_ms": float(np.median(times)) if times.size else float("nan"),
            "p95_ms": float(np.percentile(times, 95)) if times.size else float("nan"),
            "failure_statuses": dict(self.statuses),
        }
        qp = np.asarray([t for t in self.qp_ms if np.isfinite(t)], dtype=float)
        if qp.size:
            out.update(qp_median_ms=float(np.median(qp)), qp_p95_ms=float(np.percentile(qp, 95)))
        return out


@dataclass
class _EnvPlan:
    """Per-environment state of the push phase."""

    composite: np.ndarray
    jacobians: np.ndarray
    follower_dir: np.ndarray
    push_axis: float
    twist: np.ndarray = field(default_factory=lambda: np.zeros(3))
    plan: np.ndarray | None = None
    plan_age: int = 0
    warm: object = None
    steps: int = 0
    target_yaw: float | None = None


class PushController:
    """Approach, then a rigid-contact planner per environment. Subclasses give ``make_planner``.

    mode: ``leader`` (robot 0 planned, robot 1 force-feedback follower) or ``centralised`` (both
    planned). mpc_period_s [s]: time between solves (a multiple of the env's 0.02 s step).
    """

    name = "push_controller"

    def __init__(self, mode: str, mpc_period_s: float = 0.1, approach: ApproachConfig | None = None, follower=None):
        from controllers.nmpc import MODES

        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; valid: {list(MODES)}")
        if not (isinstance(mpc_period_s, (int, float)) and math.isfinite(mpc_period_s) and mpc_period_s > 0):
            raise ValueError(f"mpc_period_s must be a finite number > 0, got {mpc_period_s!r}")
        self.mode = mode
        self.mpc_period_s = float(mpc_period_s)
        self.approach = ApproachPlanner(approach)
        self.follower = follower or ForceFeedbackFollower()
        self._planners: dict = {}
        self._plans: dict[int, _EnvPlan] = {}
        self.stats_ = SolveStats()

    # ----- to be provided by subclasses ---------------------------------------------------------
    def make_planner(self, params: TransportParams):
        """A planner with ``solve(...) -> SolveResult``, ``options.horizon`` and ``follower_gains``."""
        raise NotImplementedError

    # ----- Controller protocol ------------------------------------------------------------------
    def reset(self, env, env_ids=None) -> None:
        ids = range(env.num_envs) if env_ids is None else [int(i) for i in torch.as_tensor(env_ids).flatten()]
        for e in ids:
            self._plans.pop(e, None)
        self.approach.reset(env, None if env_ids is None else torch.as_tensor(env_ids, device=env.device))
        self.follower.reset(env)
        if env_ids is None:
            self.stats_ = SolveStats()

    def act(self, env, obs) -> torch.Tensor:
        fresh = (env.episode_step == 0).nonzero().flatten()
        if fresh.numel():  # auto-reset environments start a new episode: approach again
            self.reset(env, fresh)
        commands, pushing = self.approach.step(env)
        ids = pushing.nonzero().flatten().tolist()
        if ids:
            commands = commands.clone()
            twists = self._push_twists(env, ids)
            commands[ids] = self._robot_commands(env, ids, twists)
        return self._finite(commands)

    def stats(self) -> dict:
        """Solve counters and times (see :class:`SolveStats`) plus the approach's time-outs."""
        return {**self.stats_.summary(), "approach_timeouts": self.approach.timeouts, "approach_yield_steps": self.approach.yield_steps}

    # ----- push phase ---------------------------------------------------------------------------
    def planner_for(self, env, e: int):
        # the follower's gains are part of the key: the leader's model of its partner (per robot model)
        key = (round(float(env.box_mass[e]), 6), round(float(env.box_friction[e]), 6), self.follower.gains)
        if key not in self._planners:
            self._planners[key] = self.make_planner(TransportParams.from_physics(box_mass=key[0], box_friction=key[1]))
        return self._planners[key]

    def _start(self, env, e: int, rel: np.ndarray) -> _EnvPlan:
        """Attachment geometry at hand-over (rigid-contact assumption: it stays fixed)."""
        planner = self.planner_for(env, e)
        composite = build_composite(planner.params, rel)
        to_centre = -rel[1, :2]
        c, s = math.cos(rel[1, 2]), math.sin(rel[1, 2])
        follower_dir = np.array([c * to_centre[0] + s * to_centre[1], -s * to_centre[0] + c * to_centre[1]])
        follower_dir /= max(np.linalg.norm(follower_dir), 1e-9)
        push_axis = math.atan2(np.sin(rel[:, 2]).mean(), np.cos(rel[:, 2]).mean())
        return _EnvPlan(composite.as_vector(), composite.contact_jacobians, follower_dir, push_axis)

    def _target(self, plan: _EnvPlan, state: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """(x*, y* [m], theta* [rad]): GOAL_STANDOFF short of the goal, push axis toward the goal."""
        offset = state[:2] - goal
        dist = float(np.linalg.norm(offset))
        xy = goal + GOAL_STANDOFF * offset / dist if dist > GOAL_STANDOFF else state[:2].copy()
        if plan.target_yaw is None or dist > GOAL_STANDOFF + 0.3:  # keep the heading fixed close to the goal
            yaw = math.atan2(-offset[1], -offset[0]) - plan.push_axis
            plan.target_yaw = state[2] + float(wrap(torch.tensor(yaw - state[2])))
        return np.array([xy[0], xy[1], plan.target_yaw])

    def _push_twists(self, env, ids: list[int]) -> np.ndarray:
        """Twist commands [len(ids), 3] (box frame) for the pushing environments."""
        states = box_plan_state(env)[ids].double().cpu().numpy()
        rel_all = robot_poses_in_box(env)[ids].double().cpu().numpy()
        goal_all = env.goal_pos[torch.tensor(ids), env.goal_index[ids, 0]].double().cpu().numpy()
        every = max(1, int(round(self.mpc_period_s / env.dt)))
        out = np.zeros((len(ids), 3))
        for row, e in enumerate(ids):
            plan = self._plans.get(e)
            if plan is None:
                plan = self._plans[e] = self._start(env, e, rel_all[row])
            if plan.steps % every == 0:
                self._solve(env, e, plan, states[row], goal_all[row])
            plan.steps += 1
            out[row] = plan.twist
        return out

    def _solve(self, env, e: int, plan: _EnvPlan, state: np.ndarray, goal: np.ndarray) -> None:
        planner = self.planner_for(env, e)
        target = self._target(plan, state, goal)
        try:
            result = planner.solve(state, plan.composite, plan.follower_dir, target, plan.twist, plan.warm)
        except Exception as err:  # a solver that raises counts as a failed solve, like one that returns failure
            result = SolveResult(np.full(3, np.nan), np.full((1, 3), np.nan), state[None], False, f"exception: {str(err)[:80]}", 0.0,
                                 cold=plan.warm is None)
        st = self.stats_
        st.solves += 1
        st.solve_ms.append(result.solve_ms)
        st.qp_ms.append(result.qp_ms)
        st.cold_solves += result.cold
        st.cold_retries += result.cold_retry
        st.warm_retries += result.warm_retry
        plan.warm = result.warm_start
        if result.success:
            plan.twist, plan.plan, plan.plan_age = result.twist0, result.twists, 0
            return
        st.failures += 1
        st.statuses[result.status] = st.statuses.get(result.status, 0) + 1
        self.last_failure = {"env": e, "state": state, "target": target, "status": result.status}
        if plan.plan is not None and plan.plan_age + 1 < len(plan.plan):
            plan.plan_age += 1
            plan.twist = plan.plan[plan.plan_age]
            st.fallback_shifted += 1
        else:
            plan.plan = None
            plan.twist = np.zeros(3)
            st.fallback_zero += 1

    def _robot_commands(self, env, ids: list[int], twists: np.ndarray) -> torch.Tensor:
        """Robot commands [len(ids), 2, 3]: u_i = J_i nu_cmd; robot 1 = follower law in leader mode."""
        jac = np.stack([self._plans[e].jacobians for e in ids])  # [M, 2, 3, 3]
        u = np.einsum("mrij,mj->mri", jac, twists)
        commands = torch.as_tensor(u, dtype=torch.float32, device=env.device)
        if self.mode == "leader":
            commands[:, 1] = self.follower.command(env)[ids]
        limit = env.action_limit
        return torch.maximum(torch.minimum(commands, limit), -limit)

    def _finite(self, commands: torch.Tensor) -> torch.Tensor:
        bad = ~torch.isfinite(commands)
        if bad.any():
            self.stats_.nan_commands += int(bad.any(-1).sum())
            commands = torch.where(bad, torch.zeros_like(commands), commands)
        return commands
