"""Leader-follower MPC: the leader plans with a CasADi NMPC, the follower runs the force-feedback law.

Robot 0 (leader) solves :class:`controllers.nmpc.RigidTransportNMPC` in ``leader`` mode: it plans
the composite's twist over the horizon assuming the follower complies as its law says, and sends
itself u_0 = J_0 nu_cmd. Robot 1 runs :class:`controllers.follower.ForceFeedbackFollower` every
step (no goal, no communication).

Information used by the leader: box pose and velocity, the goal landmark's position, its own and
the follower's pose relative to the box at hand-over (the follower's is in the leader's o_rest),
the box's mass and friction (model knowledge), and the follower's law and gains (a design-time
assumption, not a message). The follower: see :mod:`controllers.follower`.
"""

from __future__ import annotations

from controllers.approach import ApproachConfig
from controllers.base import PushController
from controllers.follower import ForceFeedbackFollower
from controllers.follower_law import FollowerGains
from controllers.nmpc import NMPCOptions, RigidTransportNMPC

DEFAULT_LEADER_SOLVER = "osqp_sqp"
"""Picked by measurement (``colf-mb bench mpc --controller lf_mpc``, controllers/README.md, "Leader
solver"): Gauss-Newton SQP with OSQP (:mod:`controllers.sqp_osqp`), compiled QP data. IPOPT (the
default until 2026-12-17) converges in 2 iterations (median) but its per-call set-up made it
4.5-8.9 ms per solve on the 2-core AMD EPYC; sqpmethod + proxqp spends 0.9 ms per QP in proxqp
and 10-20 ms per QP in the push's first second; fatrop does not converge."""

OSQP_SQP_LEADER_DEFAULTS = {"max_iter": 10, "warm_retry": True}
"""NMPC options the leader uses with ``osqp_sqp`` unless given: the Gauss-Newton iteration converges
in 1-3 QPs on 90 % of warm solves, but slowly (linearly) on a few in the push's first second;
after 10 QPs the solve is retried by ``cold_retry_solver`` (IPOPT) from the same warm start, and
both statuses are reported (``warm_retries`` in ``stats()``)."""


LEGGED_LEADER_WEIGHTS = {"w_yaw": 4.0, "terminal_yaw": 20.0}
"""The leader NMPC's yaw weights on the legged robot (``EnvConfig(robot="legged")``), in place of
:class:`controllers.nmpc.NMPCOptions`' 1 and 5. Chosen by measurement (2026-12-18, AMD EPYC, legged,
attached, one_goal, seed 2; docs/results.md, "transfer", and
docs/results/transfer_cpu_2026-12-18_lf_mpc_yaw/). On legs the follower has no yaw-torque term
(:data:`controllers.follower_law.LEGGED_FOLLOWER_GAINS`) and the leader pushes at its lateral
offset, so the composite turned away from the line to the goal (counter-clockwise in 87 of 100
trials); a box face more than acos(0.595 / 0.65) = 23.7 deg off that line touches the 0.3 m landmark
before its centre is within 0.65 m, and 8 of the 14 failures stopped against it there (within 3 mm
of that contact distance). Median final misalignment, 40 trials: 12.8 deg with 1 and 5, 3.4 deg with
4 and 20 (SR<0.65 0.975 -> 1.00, falls 0 -> 1), 6.5 deg with 10 and 50 (11 falls: the twist tips
the latched robots)."""

ROBOT_LEADER_WEIGHTS = {"base": {}, "legged": LEGGED_LEADER_WEIGHTS}
"""NMPC options per robot model (``EnvConfig.robot``) that the leader uses unless given in ``options``."""


def nmpc_options(solver: str, horizon: int, dt: float, extra: dict | None) -> NMPCOptions:
    """NMPCOptions from the common arguments; unknown or bad values raise listing valid ones."""
    return NMPCOptions.create(solver=solver, horizon=horizon, dt=dt, **(extra or {}))


class LfMPC(PushController):
    """Leader NMPC + force-feedback follower, batched over environments (a solve per env at 1/dt).

    solver: ``osqp_sqp`` (default; with ``OSQP_SQP_LEADER_DEFAULTS``) | ``ipopt`` | ``fatrop`` |
    ``sqpmethod`` (``options={"qp_solver": "qrqp"}`` for qrqp);
    horizon [intervals] of dt [s]; options: further :class:`NMPCOptions` fields;
    follower_gains: :class:`FollowerGains` (the same object is the leader's model of the follower).
    """

    name = "lf_mpc"

    def __init__(self, solver: str = DEFAULT_LEADER_SOLVER, horizon: int = 20, dt: float = 0.1, options: dict | None = None,
                 follower_gains: FollowerGains | None = None, approach: ApproachConfig | None = None):
        if solver == "osqp_sqp":
            options = {**OSQP_SQP_LEADER_DEFAULTS, **(options or {})}
        self._given = (solver, horizon, dt, dict(options or {}))
        self.options = nmpc_options(solver, horizon, dt, options)
        super().__init__("leader", self.options.dt, approach, ForceFeedbackFollower(follower_gains))

    def reset(self, env, env_ids=None) -> None:
        """Bind the robot model's leader weights (:data:`ROBOT_LEADER_WEIGHTS`, under any given in
        ``options``), then reset as every push controller does."""
        robot = env.cfg.robot
        if robot not in ROBOT_LEADER_WEIGHTS:
            raise ValueError(f"no leader NMPC weights for robot model {robot!r}; valid: {sorted(ROBOT_LEADER_WEIGHTS)}")
        solver, horizon, dt, given = self._given
        options = nmpc_options(solver, horizon, dt, {**ROBOT_LEADER_WEIGHTS[robot], **given})
        if options != self.options:
            self.options = options
            self._planners.clear()  # planners are built with the options
        super().reset(env, env_ids)

    def make_planner(self, params):
        return RigidTransportNMPC("leader", params, self.options, self.follower.gains)
