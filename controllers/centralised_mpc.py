"""Centralised MPC (the upper bound): one NMPC with global information commands both robots.

:class:`controllers.nmpc.RigidTransportNMPC` in ``centralised`` mode plans the composite's twist;
both robots get u_i = J_i nu_cmd, consistent with the rigid attachment, and the required wrench is
split between them (least squares) inside both robots' traction limits.

Information used (by the one planner, for both robots): box pose and velocity, the goal, both
robots' poses relative to the box at hand-over, the box's mass and friction.
"""

from __future__ import annotations

from controllers.approach import ApproachConfig
from controllers.base import PushController
from controllers.lf_mpc import nmpc_options
from controllers.nmpc import RigidTransportNMPC

DEFAULT_CENTRALISED_SOLVER = "sqpmethod"
"""Picked by measurement (``colf-mb bench mpc --controller centralised_mpc``, controllers/README.md):
sqpmethod with the Gauss-Newton Hessian and proxqp converges in one or two iterations when warm;
qrqp is selectable (``options={"qp_solver": "qrqp"}``) but its active-set iterations are slow on
this QP size."""


class CentralisedMPC(PushController):
    """One NMPC for both robots; solver, horizon, dt, options as for :class:`LfMPC`."""

    name = "centralised_mpc"

    def __init__(self, solver: str = DEFAULT_CENTRALISED_SOLVER, horizon: int = 20, dt: float = 0.1, options: dict | None = None,
                 approach: ApproachConfig | None = None):
        self.options = nmpc_options(solver, horizon, dt, options)
        super().__init__("centralised", self.options.dt, approach)

    def make_planner(self, params):
        return RigidTransportNMPC("centralised", params, self.options, self.follower.gains)
