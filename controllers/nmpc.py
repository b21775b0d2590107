"""Nonlinear MPC on the rigid-contact model, shared by the leader and the centralised planner.

The planner decides the composite's commanded twist nu_cmd (box frame, at the box centre; 3 per
interval) over the horizon, on the planning model of :mod:`controllers.model` (6 states: box pose
and twist; nu follows nu_cmd with the locomotion time constant). Robot i's command is then
u_i = J_i nu_cmd (Pinocchio contact Jacobian), consistent with the rigid attachment. The
rigid-body dynamics of the composite (Pinocchio mass matrix, smoothed Coulomb friction at the
box's corners) give the wrench the robots must apply; the traction limits bound it:

- ``centralised``: both robots commanded; their wrenches are the least-squares split of the
  required wrench (``Composite.wrench_split``), each inside its traction octagon and yaw limit;
  both robots' commands inside the command limits.
- ``leader``: only the leader is commanded (u_0 = J_0 nu_cmd). It assumes the follower complies
  as the force-feedback law of :mod:`controllers.follower_law` says: the follower applies the
  push F_1(nu) (along the box's motion at its contact), so the leader must supply
  J_0^-T (W_req - J_1^T F_1), which must be inside the leader's limits. The leader does not
  command the follower and receives nothing from it.

Problem (horizon H intervals of dt, direct multiple shooting, stage-interleaved variables):
    min  sum_k  w_pos |p_k - p*|^2 + w_yaw (1 - cos(theta_k - theta*)) + w_vel |nu_k|^2
              + w_u |c_k|^2 + w_du |c_k - c_{k-1}|^2       (c_k = nu_cmd at interval k)
              + w_slack s_k^2
         + terminal (W_pos |p_H - p*|^2 + W_yaw (1 - cos) + W_vel |nu_H|^2)
    s.t. x_0 = x_init, x_{k+1} = F(x_k, c_k) (RK4 or trapezoidal), command limits (hard),
         traction limits softened by one slack s_k >= 0 per interval (|row| <= bound + s_k: the
         plan stays defined when the box's state asks for more than the robots can give),
         |vx_b|, |vy_b| <= v_max at nodes 1..H (box speed in its own frame).
Every cost term is a squared residual (1 - cos e = 2 sin^2(e/2)); sqpmethod uses the
Gauss-Newton Hessian.

Parameters (one vector, so one solver serves any state, geometry and goal): x_init [6],
composite [63] (:meth:`Composite.as_vector`), follower push direction [2] (unit vector follower ->
box centre in the follower frame), target (x*, y* [m], theta* [rad]) [3], previous twist command [3].
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from controllers.follower_law import FollowerGains, follower_push_unclipped
from controllers.model import (
    COMPOSITE_PARAM_DIM,
    PLAN_STATE_DIM,
    TransportParams,
    planning_dynamics,
    required_wrench,
    rk4_step,
    unpack_composite,
    unpack_wrench_maps,
    wrench_bounds_rows,
)
from controllers.options import StrictOptions

MODES = ("leader", "centralised")
SOLVERS = ("sqpmethod", "ipopt", "fatrop", "osqp_sqp")  # osqp_sqp: controllers/sqp_osqp.py
QP_SOLVERS = ("qrqp", "proxqp", "qpoases")  # QP solvers of sqpmethod (qrqp: CasADi's own, active set)
INTEGRATORS = ("rk4", "trapezoidal")
DEFAULT_SOLVER = "sqpmethod"  # picked by measurement: see controllers/README.md (bench mpc)
DEFAULT_QP_SOLVER = "proxqp"
COLD_RETRY_SOLVERS = (*SOLVERS, "none")
DEFAULT_COLD_RETRY_SOLVER = "ipopt"  # picked by measurement: see controllers/README.md ("Cold solves")
DEFAULT_COLD_RETRY_MAX_ITER = 100
TWIST_DIM = 3


@dataclass(frozen=True)
class NMPCOptions(StrictOptions):
    """Options of the NMPC (SI units).

    horizon [intervals] of dt [s]; integrator (``rk4`` with ``substeps``, or ``trapezoidal``);
    solver (one of ``SOLVERS``); qp_solver (sqpmethod's QP solver, one of ``QP_SOLVERS``); max_iter;
    cold_retry_solver (one of ``COLD_RETRY_SOLVERS``) and cold_retry_max_iter: a cold solve (no
    warm start: an environment's first solve, and the solve after a failed one) that ``solver``
    does not converge within ``max_iter`` is solved again, from the same initial guess, by this
    solver with this iteration limit (``"none"``: no second attempt). Both attempts' statuses are
    checked and reported. IPOPT by default: from the cold guess sqpmethod's Gauss-Newton iteration
    can need more than 100 iterations (horizon 10) or stall on a QP that proxqp reports infeasible
    (controllers/README.md, "Cold solves"); warm_retry: warm solves that ``solver`` does not
    converge get the same second attempt, from the same warm start (the leader's default: its
    Gauss-Newton iteration converges slowly on a few percent of warm solves, controllers/README.md,
    "Leader solver");
    tol (convergence tolerance: IPOPT's and fatrop's overall tolerance, sqpmethod's primal one);
    dual_tol (sqpmethod's stationarity tolerance: the Gauss-Newton iteration converges linearly, so
    an absolute 1e-3 on a cost of order 10-100 is already converged to 5-6 digits);
    box_speed_limit [m/s] (bound on the box's speed components in its frame at nodes 1..H);
    weights of the cost (module docstring): w_pos [1/m^2], w_yaw, w_vel [s^2/m^2], w_u, w_du,
    terminal_pos, terminal_yaw, terminal_vel, and w_slack [1/N^2] on the traction limits' slack.
    """

    horizon: int = 20
    dt: float = 0.1
    integrator: str = "rk4"
    substeps: int = 1
    solver: str = DEFAULT_SOLVER
    qp_solver: str = DEFAULT_QP_SOLVER
    max_iter: int = 30
    cold_retry_solver: str = DEFAULT_COLD_RETRY_SOLVER
    cold_retry_max_iter: int = DEFAULT_COLD_RETRY_MAX_ITER
    warm_retry: bool = False
    tol: float = 1e-5
    dual_tol: float = 1e-3
    box_speed_limit: float = 0.8
    w_pos: float = 2.0
    w_yaw: float = 1.0
    w_vel: float = 0.1
    w_u: float = 0.05
    w_du: float = 0.5
    terminal_pos: float = 20.0
    terminal_yaw: float = 5.0
    terminal_vel: float = 2.0
    w_slack: float = 0.1

    option_noun = "NMPC option"
    positive = ("dt", "tol", "dual_tol", "box_speed_limit")

    def __post_init__(self) -> None:
        ints = {"horizon": self.horizon, "substeps": self.substeps, "max_iter": self.max_iter,
                "cold_retry_max_iter": self.cold_retry_max_iter}
        for name, value in ints.items():
            if not (isinstance(value, int) and not isinstance(value, bool) and value >= 1):
                raise ValueError(f"{name} must be an int >= 1, got {value!r}")
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}; valid: {list(SOLVERS)}")
        if self.cold_retry_solver not in COLD_RETRY_SOLVERS:
            raise ValueError(f"unknown cold_retry_solver {self.cold_retry_solver!r}; valid: {list(COLD_RETRY_SOLVERS)}")
        if self.cold_retry_solver == self.solver and self.cold_retry_max_iter <= self.max_iter:
            raise ValueError(f"cold_retry_max_iter must be > max_iter ({self.max_iter}) when cold_retry_solver is the solver "
                             f"itself ({self.solver!r}): the retry would repeat the first attempt; got {self.cold_retry_max_iter!r} "
                             f"(raise it, or set cold_retry_solver to another of {list(COLD_RETRY_SOLVERS)})")
        if self.qp_solver not in QP_SOLVERS:
            raise ValueError(f"unknown qp_solver {self.qp_solver!r} (used by sqpmethod); valid: {list(QP_SOLVERS)}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; valid: {list(INTEGRATORS)}")
        if "fatrop" in (self.solver, self.cold_retry_solver) and self.integrator != "rk4":
            raise ValueError("fatrop needs explicit dynamics: use integrator 'rk4' with solver 'fatrop'")
        if not isinstance(self.warm_retry, bool):
            raise ValueError(f"warm_retry must be a bool, got {self.warm_retry!r}")
        self.check_numbers()



@dataclass
class SolveResult:
    """One solve: the first interval's twist command, the plan, and the solver's verdict.

    twist0 [3] (vx, vy [m/s], wz [rad/s] in the box frame), twists [H, 3], states [H+1, 6],
    success (converged and finite), status (the solver's return status; after a cold retry both
    attempts', ``"<solver>: <status>; <retry solver>: <status>"``), solve_ms [ms] wall time (both
    attempts), iterations (both), warm_start (for the next solve of this environment), qp_ms [ms]
    (linear MPC: the OSQP solve alone), cold (NMPC: solved without a warm start), cold_retry (NMPC:
    the first, cold attempt did not converge and ``cold_retry_solver`` solved again), warm_retry
    (NMPC with ``warm_retry``: the same for a warm solve).
    """

    twist0: np.ndarray
    twists: np.ndarray
    states: np.ndarray
    success: bool
    status: str
    solve_ms: float
    iterations: int = -1
    warm_start: dict | None = field(default=None, repr=False)
    qp_ms: float = float("nan")
    cold: bool = False
    cold_retry: bool = False
    warm_retry: bool = False


def _solver_options(opts: NMPCOptions, retry: bool = False) -> tuple[str, dict]:
    """Plugin name and (quiet) options for ``ca.nlpsol``: ``solver``'s, or with ``retry`` those of
    the cold retry (``cold_retry_solver``, ``cold_retry_max_iter``)."""
    solver, max_iter = (opts.cold_retry_solver, opts.cold_retry_max_iter) if retry else (opts.solver, opts.max_iter)
    if solver == "osqp_sqp":  # not a CasADi plugin: controllers.sqp_osqp.OSQPSQP reads max_iter, tol, dual_tol itself
        return "osqp_sqp", {}
    if solver == "ipopt":
        return "ipopt", {
            "print_time": False,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter,
            "ipopt.max_cpu_time": 1.0,  # [s] a failing solve ends (and falls back) within a second
            "ipopt.tol": opts.tol,
            "ipopt.mu_init": 1e-3,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": 1e-6,
            "ipopt.warm_start_mult_bound_push": 1e-6,
            "ipopt.mu_strategy": "adaptive",
        }
    if solver == "fatrop":
        return "fatrop", {
            "structure_detection": "auto",
            "print_time": False,
            "fatrop.print_level": 0,
            "fatrop.max_iter": max_iter,
            "fatrop.tol": opts.tol,
            "fatrop.mu_init": 1e-2,
        }
    qp_options = {
        "qrqp": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False},
        "proxqp": {"error_on_fail": False, "proxqp": {"max_iter": 100}},  # bounded: infeasible QPs end fast
        "qpoases": {"printLevel": "none", "error_on_fail": False},
    }[opts.qp_solver]
    return "sqpmethod", {
        "qpsol": opts.qp_solver,
        "qpsol_options": qp_options,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "max_iter": max_iter,
        "tol_pr": opts.tol,
        "tol_du": opts.dual_tol,
        "error_on_fail": False,
    }


class RigidTransportNMPC:
    """NMPC on the rigid-contact planning model for one environment (one NLP per call).

    ``solve(x_init [6], composite [63], follower_dir [2], target [3], twist_prev [3], warm_start)``
    returns a :class:`SolveResult`. The NLP is built once and shared by all environments; each
    environment keeps its own warm start (the previous solution shifted by one interval).
    ``solver`` solves every problem first; ``retry_solver`` (the same NLP, ``cold_retry_solver``,
    built on first use) solves a cold problem again when ``solver`` did not converge on it.
    """

    def __init__(
        self,
        mode: str = "leader",
        params: TransportParams | None = None,
        options: NMPCOptions | None = None,
        follower_gains: FollowerGains | None = None,
    ):
        if mode not in MODES:
            raise ValueError(f"unknown NMPC mode {mode!r}; valid: {list(MODES)}")
        self.mode = mode
        self.params = params or TransportParams.from_physics()
        self.options = options or NMPCOptions()
        self.follower_gains = follower_gains or FollowerGains()
        self.n_p = PLAN_STATE_DIM + COMPOSITE_PARAM_DIM + 2 + 3 + TWIST_DIM
        self._build()

    # ----- transcription -------------------------------------------------------------------
    def _robot_limits(self, p_comp, twist_cmd, slack, x, follower_dir):
        """(rows, lower, upper) of the command limits (hard) and the traction limits (softened by
        ``slack`` [N or N m] >= 0: |row| <= bound + slack, as two one-sided rows) of one interval."""
        prm = self.params
        _, _, jacobians = unpack_composite(p_comp)
        split, leader_map = unpack_wrench_maps(p_comp)
        nu = x[3:6]
        wrench = required_wrench(prm, p_comp, nu, (twist_cmd - nu) / prm.tau)
        rows, lower, upper = [], [], []

        def add_hard(expr, bounds):
            rows.append(expr)
            lower.extend(-b for b in bounds)
            upper.extend(bounds)

        def add_soft(expr, bounds):
            rows.extend([expr - slack, expr + slack])
            upper.extend(list(bounds) + [np.inf] * len(bounds))
            lower.extend([-np.inf] * len(bounds) + [-b for b in bounds])

        commanded = (0, 1) if self.mode == "centralised" else (0,)
        for i in commanded:
            add_hard(ca.mtimes(jacobians[i], twist_cmd), list(prm.command_limit))
        if self.mode == "centralised":
            robot_wrenches = ca.mtimes(split, wrench)
            for i in (0, 1):
                add_soft(*wrench_bounds_rows(prm, robot_wrenches[3 * i : 3 * i + 3]))
        else:
            follower_wrench = self._follower_push(p_comp, nu, follower_dir)
            leader_wrench = ca.mtimes(leader_map, wrench - ca.mtimes(jacobians[1].T, follower_wrench))
            add_soft(*wrench_bounds_rows(prm, leader_wrench))
        return ca.vertcat(*rows), lower, upper

    def _follower_push(self, p_comp, nu, follower_dir):
        """The follower's push wrench [3] in its frame, from its law and the box motion at its contact."""
        _, _, jacobians = unpack_composite(p_comp)
        twist_f = ca.mtimes(jacobians[1], nu)
        return ca.vertcat(*follower_push_unclipped(self.follower_gains, twist_f[0], twist_f[1], twist_f[2], follower_dir[0], follower_dir[1]))

    def _build(self) -> None:
        opts, prm = self.options, self.params
        H, nx, nc = opts.horizon, PLAN_STATE_DIM, TWIST_DIM + 1  # per interval: twist command, slack
        P = ca.SX.sym("P", self.n_p)
        x_init = P[0:nx]
        p_comp = P[nx : nx + COMPOSITE_PARAM_DIM]
        offset = nx + COMPOSITE_PARAM_DIM
        follower_dir = P[offset : offset + 2]
        target = P[offset + 2 : offset + 5]
        twist_prev = P[offset + 5 : offset + 8]

        xs = ca.SX.sym("x", nx, H + 1)
        cs = ca.SX.sym("c", nc, H)
        xk, ck = ca.SX.sym("xk", nx), ca.SX.sym("ck", nc)
        dummy_p = ca.SX.sym("unused", 1)
        f = ca.Function("f", [xk, ck, dummy_p], [planning_dynamics(prm, xk, ck[0:TWIST_DIM])])

        def state_residual(x, w_pos, w_yaw, w_vel):
            return ca.vertcat(
                math.sqrt(w_pos) * (x[0:2] - target[0:2]),
                math.sqrt(2.0 * w_yaw) * ca.sin(0.5 * (x[2] - target[2])),
                math.sqrt(w_vel) * x[3:6],
            )

        speed_bound = np.full(nx, np.inf)
        speed_bound[3:5] = opts.box_speed_limit
        free = np.full(nx, np.inf)
        w, lbw, ubw, residuals = [], [], [], []
        g, lbg, ubg = [xs[:, 0] - x_init], [0.0] * nx, [0.0] * nx
        c_last = twist_prev
        for k in range(H):
            x, c = xs[:, k], cs[:, k]
            twist, slack = c[0:TWIST_DIM], c[TWIST_DIM]
            bound = free if k == 0 else speed_bound  # x_0 is fixed: a bound on it could only be infeasible
            w += [x, c]
            lbw += list(-bound) + [-np.inf] * TWIST_DIM + [0.0]
            ubw += list(bound) + [np.inf] * nc
            if opts.integrator == "rk4":
                x_next = rk4_step(f, x, c, dummy_p, opts.dt, opts.substeps)
                g.append(xs[:, k + 1] - x_next)
            else:
                g.append(xs[:, k + 1] - x - 0.5 * opts.dt * (f(x, c, dummy_p) + f(xs[:, k + 1], c, dummy_p)))
            lbg += [0.0] * nx
            ubg += [0.0] * nx
            rows, lower, upper = self._robot_limits(p_comp, twist, slack, x, follower_dir)
            g.append(rows)
            lbg += lower
            ubg += upper
            if k > 0:
                residuals.append(state_residual(x, opts.w_pos, opts.w_yaw, opts.w_vel))
            residuals.append(ca.vertcat(math.sqrt(opts.w_u) * twist, math.sqrt(opts.w_du) * (twist - c_last), math.sqrt(opts.w_slack) * slack))
            c_last = twist
        w.append(xs[:, H])
        lbw += list(-speed_bound)
        ubw += list(speed_bound)
        residuals.append(state_residual(xs[:, H], opts.terminal_pos, opts.terminal_yaw, opts.terminal_vel))

        self._w, self._g = ca.vertcat(*w), ca.vertcat(*g)
        self._P = P
        residual = self._residual = ca.vertcat(*residuals)
        self._lbw, self._ubw = np.array(lbw, dtype=float), np.array(ubw, dtype=float)
        self._lbg, self._ubg = np.array(lbg, dtype=float), np.array(ubg, dtype=float)
        self._n_w = self._w.shape[0]
        self.nlp = {"x": self._w, "p": P, "f": ca.sumsqr(residual), "g": self._g}
        stride = nx + nc
        self._x_index = np.array([[k * stride + i for i in range(nx)] for k in range(H + 1)])
        self._c_index = np.array([[k * stride + nx + i for i in range(TWIST_DIM)] for k in range(H)])
        self._slack_index = np.array([k * stride + nx + TWIST_DIM for k in range(H)])
        self._dual_shift = dual_shift_index(self)
        self.solver = self._nlpsol(retry=False)  # after the indices: osqp_sqp's set-up uses them
        self._retry_solver = None

    def _nlpsol(self, retry: bool):
        """The NLP's solver with the plugin and options of ``solver`` (or of the cold retry): a
        ``ca.nlpsol`` Function, or for ``osqp_sqp`` an :class:`controllers.sqp_osqp.OSQPSQP`, called
        the same way."""
        plugin, plugin_opts = _solver_options(self.options, retry)
        if plugin == "osqp_sqp":
            from controllers.sqp_osqp import OSQPSQP

            return OSQPSQP(self)
        if plugin == "sqpmethod":
            plugin_opts["hess_lag"] = self._gauss_newton_hessian(self._residual, self._P)
        if plugin == "fatrop":
            plugin_opts["equality"] = [bool(lo == hi) for lo, hi in zip(self._lbg, self._ubg)]
        return ca.nlpsol(f"nmpc_{self.mode}" + ("_cold_retry" if retry else ""), plugin, self.nlp, plugin_opts)

    @property
    def retry_solver(self) -> ca.Function | None:
        """The cold retry's solver (None with ``cold_retry_solver="none"``), built on first use."""
        if self._retry_solver is None and self.options.cold_retry_solver != "none":
            self._retry_solver = self._nlpsol(retry=True)
        return self._retry_solver

    def _gauss_newton_hessian(self, residual, P) -> ca.Function:
        """``(x, p, lam_f, lam_g) -> lam_f * 2 J_r^T J_r``: the constraints' curvature is ignored."""
        lam_f = ca.SX.sym("lam_f")
        lam_g = ca.SX.sym("lam_g", self._g.shape[0])
        jac = ca.jacobian(residual, self._w)
        hess = 2.0 * lam_f * ca.mtimes(jac.T, jac)
        return ca.Function("nlp_hess_l", [self._w, P, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])

    # ----- solving ---------------------------------------------------------------------------
    @property
    def bounds(self) -> dict:
        """Variable and constraint bounds (lbx, ubx, lbg, ubg) of the NLP."""
        return {"lbx": self._lbw, "ubx": self._ubw, "lbg": self._lbg, "ubg": self._ubg}

    def pack_parameters(self, x_init, composite_vec, follower_dir, target, twist_prev, out: np.ndarray | None = None) -> np.ndarray:
        """Parameter vector [n_p] (see the module docstring), written into ``out`` if given (the
        linear MPC's evaluation buffer); shapes are checked, and so is finiteness (one pass over the
        whole vector; the offending part is looked for only when it fails)."""
        parts = {"x_init": (x_init, PLAN_STATE_DIM), "composite": (composite_vec, COMPOSITE_PARAM_DIM),
                 "follower_dir": (follower_dir, 2), "target": (target, 3), "twist_prev": (twist_prev, TWIST_DIM)}
        arrays = []
        for name, (value, size) in parts.items():
            arr = np.asarray(value, dtype=float).ravel()
            if arr.shape != (size,):
                raise ValueError(f"{name} must have {size} entries, got shape {arr.shape}")
            arrays.append(arr)
        p = np.concatenate(arrays, out=out)
        if not np.isfinite(p).all():
            for name, arr in zip(parts, arrays):
                if not np.all(np.isfinite(arr)):
                    raise ValueError(f"{name} contains NaN or inf: {arr}")
        return p

    def nominal_parameters(self, x_init=None, target=(0.5, 0.0, 0.0)) -> np.ndarray:
        """A parameter vector for the nominal slots (robots side by side behind the box's -x face).

        x_init [6] defaults to a box at rest at (-1, 0.1) m with yaw 0.1 rad; target (x, y [m], yaw [rad]).
        """
        from controllers.model import build_composite, nominal_attach_poses

        slots = nominal_attach_poses(self.params, gap=0.002)
        composite = build_composite(self.params, slots)
        to_centre = -slots[1, :2] / np.linalg.norm(slots[1, :2])
        x_init = np.array([-1.0, 0.1, 0.1, 0.0, 0.0, 0.0]) if x_init is None else np.asarray(x_init, dtype=float)
        return self.pack_parameters(x_init, composite.as_vector(), to_centre, np.asarray(target, dtype=float), np.zeros(3))

    def initial_guess(self, x_init, twist=None) -> np.ndarray:
        """Every node at x_init, every interval's twist command at ``twist`` (None: zero), no slack."""
        w0 = np.zeros(self._n_w)
        w0[self._x_index] = np.asarray(x_init, dtype=float)
        if twist is not None:
            w0[self._c_index] = np.asarray(twist, dtype=float)
        return w0

    def linearisation_point(self, P):
        """Symbolic version of :meth:`initial_guess` (x_init and twist_prev taken from P)."""
        x_init = P[0:PLAN_STATE_DIM]
        twist_prev = P[self.n_p - TWIST_DIM : self.n_p]
        H = self.options.horizon
        blocks = []
        for _ in range(H):
            blocks += [x_init, twist_prev, ca.DM.zeros(1)]
        blocks.append(x_init)
        return ca.vertcat(*blocks)

    def solve(self, x_init, composite_vec, follower_dir, target, twist_prev, warm_start: dict | None = None) -> SolveResult:
        """Solve once from ``warm_start`` (a previous result's ``warm_start``; None: cold start from
        :meth:`initial_guess`, solved again by ``retry_solver`` if ``solver`` does not converge; so is
        a warm solve with ``options.warm_retry``).

        ``success`` only when the (last) solver reports convergence and the result is finite; the
        returned ``warm_start`` (the solution shifted by one interval) is None after a failure.
        """
        p = self.pack_parameters(x_init, composite_vec, follower_dir, target, twist_prev)
        args = {"p": p, **self.bounds}
        cold = warm_start is None
        if cold:
            args["x0"] = self.initial_guess(x_init)
        else:
            args.update(warm_start)
        sol, success, status, iterations, solve_ms = self._attempt(self.solver, args)
        retried = (cold or self.options.warm_retry) and not success and self.retry_solver is not None
        if retried:  # the retry solver is built (once) outside the timed attempts
            sol, success, retry_status, retry_iterations, retry_ms = self._attempt(self.retry_solver, args)
            status = f"{self.options.solver}: {status}; {self.options.cold_retry_solver}: {retry_status}"
            iterations += retry_iterations
            solve_ms += retry_ms
        w = np.asarray(sol["x"]).ravel()
        twists = w[self._c_index]
        return SolveResult(
            twist0=twists[0].copy(),
            twists=twists,
            states=w[self._x_index],
            success=success,
            status=status,
            solve_ms=solve_ms,
            iterations=iterations,
            warm_start=self._shifted_warm_start(w, sol) if success else None,
            cold=cold,
            cold_retry=retried and cold,
            warm_retry=retried and not cold,
        )

    @staticmethod
    def _attempt(solver, args) -> tuple[dict, bool, str, int, float]:
        """One call of ``solver``: (solution, success (converged and finite), status, iterations, ms)."""
        start = time.perf_counter()
        sol = solver(**args)
        solve_ms = 1e3 * (time.perf_counter() - start)
        stats = solver.stats()
        success = bool(stats.get("success", False)) and bool(np.all(np.isfinite(np.asarray(sol["x"]))))
        return sol, success, str(stats.get("return_status", "unknown")), int(stats.get("iter_count", -1)), solve_ms

    def _shifted_warm_start(self, w, sol) -> dict:
        """Primal guess shifted by one interval (last interval repeated); duals as they are, except
        for ``osqp_sqp``, whose ADMM iterations start from them: shifted like the primal guess
        (:func:`dual_shift_index`)."""
        stride = PLAN_STATE_DIM + TWIST_DIM + 1
        shifted = w.copy()
        shifted[:-stride] = w[stride:]
        lam_x, lam_g = np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel()
        if self.options.solver == "osqp_sqp":
            n_g = lam_g.size
            bounded = self._dual_shift_bounded
            rows = np.concatenate([lam_g, lam_x[bounded]])[self._dual_shift]
            lam_g = rows[:n_g]
            lam_x = np.zeros_like(lam_x)
            lam_x[bounded] = rows[n_g:]
        return {"x0": shifted, "lam_x0": lam_x, "lam_g0": lam_g}

    # ----- export ----------------------------------------------------------------------------
    def policy_function(self) -> ca.Function:
        """``policy(p [n_p], w0 [n_w]) -> (twist0 [3], w [n_w])``: the solver with its bounds baked in
        (a CasADi nlpsol only: ``osqp_sqp`` is not one)."""
        if not isinstance(self.solver, ca.Function):
            raise ValueError(f"policy_function needs a CasADi nlpsol; solver {self.options.solver!r} is not one")
        p = ca.MX.sym("p", self.n_p)
        w0 = ca.MX.sym("w0", self._n_w)
        sol = self.solver(x0=w0, p=p, **self.bounds)
        twist0 = sol["x"][self._c_index[0].tolist()]
        return ca.Function(f"{self.mode}_nmpc", [p, w0], [twist0, sol["x"]], ["p", "w0"], ["twist0", "w"])


def dual_shift_index(nmpc: RigidTransportNMPC) -> np.ndarray:
    """Row index [m] over the constraints' rows then the bounded variables' (the rows of the linear
    MPC's and of ``osqp_sqp``'s QP): row r of the next problem takes its dual warm start from row
    ``index[r]`` of this one, the same constraint one interval later (rows of the last interval, of
    x_0 = x_init and of variables without a successor keep their own), as the primal warm start is
    shifted. Also sets ``nmpc._dual_shift_bounded`` (the bounded variables' indices)."""
    n_g, horizon, nx = nmpc._lbg.size, nmpc.options.horizon, nmpc._x_index.shape[1]
    per = (n_g - nx) // horizon
    if nx + per * horizon != n_g:
        raise ValueError(f"constraints are not stage-interleaved: {n_g} rows for horizon {horizon}")
    bounds = nmpc.bounds
    bounded = np.flatnonzero(np.isfinite(bounds["lbx"]) | np.isfinite(bounds["ubx"]))
    nmpc._dual_shift_bounded = bounded
    index = np.arange(n_g + bounded.size)
    index[nx : n_g - per] += per
    stride = nmpc._c_index[1, 0] - nmpc._c_index[0, 0] if horizon > 1 else 0
    row_of = {int(v): n_g + j for j, v in enumerate(bounded)}
    for j, v in enumerate(bounded):
        index[n_g + j] = row_of.get(int(v) + stride, n_g + j)
    return index
