"""Nonlinear MPC on the rigid-contact model, shared by the leader and the centralised planner.

One transcription (direct multiple shooting, RK4, stage-interleaved decision vector so that
fatrop can detect the optimal-control structure), two modes:

- ``leader``: decision variables are the leader's command only; the follower's command is the
  force-feedback law of :mod:`controllers.follower_law` evaluated on the predicted state (the
  leader assumes its partner complies, it does not command it).
- ``centralised``: decision variables are both robots' commands.

Problem (horizon H intervals of dt):
    min  sum_k  w_pos |p_k - p*|^2 + w_yaw (1 - cos(theta_k - theta*)) + w_vel |nu_k|^2
              + w_u |u_k|^2 + w_du |u_k - u_{k-1}|^2
         + terminal (W_pos |p_H - p*|^2 + W_yaw (1 - cos) + W_vel |nu_H|^2)
    s.t. x_0 = x_init, x_{k+1} = F(x_k, u_k), |u_k| <= command limits,
         traction octagon for every commanded robot (model.traction_polygon),
         |vx_b|, |vy_b| <= v_max at nodes 1..H (box speed in its own frame).

Parameters (one vector, so the compiled solver serves any state, geometry and goal): x_init [6],
composite [36] (Pinocchio mass matrix and contact Jacobians), follower direction [2] (unit vector
follower -> box centre in the follower frame), target (x*, y* [m], theta* [rad]) [3], previous
command [n_u].
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field, fields

import casadi as ca
import numpy as np

from controllers.follower_law import FollowerGains, follower_command
from controllers.model import (
    COMMAND_DIM,
    COMPOSITE_PARAM_DIM,
    STATE_DIM,
    TransportParams,
    continuous_dynamics,
    rk4_step,
    traction_polygon,
    unpack_composite,
)

MODES = ("leader", "centralised")
SOLVERS = ("sqpmethod", "ipopt", "fatrop")
INTEGRATORS = ("trapezoidal", "rk4")
DEFAULT_SOLVER = "sqpmethod"  # picked by measurement, see controllers/README.md and the bench


@dataclass(frozen=True)
class NMPCOptions:
    """Options of the NMPC (SI units).

    horizon [intervals], dt [s] per interval, substeps (RK4 steps per interval), solver (one of
    ``SOLVERS``), max_iter, tol (KKT tolerance of the chosen solver), box_speed_limit [m/s]
    (bound on the box's planar speed at nodes 1..H), weights (see the module docstring).
    """

    horizon: int = 20
    dt: float = 0.1
    substeps: int = 1
    integrator: str = "trapezoidal"
    solver: str = DEFAULT_SOLVER
    max_iter: int = 50
    tol: float = 1e-6
    box_speed_limit: float = 1.0
    w_pos: float = 10.0
    w_yaw: float = 2.0
    w_vel: float = 0.1
    w_u: float = 0.1
    w_du: float = 1.0
    terminal_pos: float = 50.0
    terminal_yaw: float = 10.0
    terminal_vel: float = 5.0

    def __post_init__(self) -> None:
        if not (isinstance(self.horizon, int) and self.horizon >= 1):
            raise ValueError(f"horizon must be an int >= 1 (intervals of dt), got {self.horizon!r}")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"substeps must be an int >= 1, got {self.substeps!r}")
        if not (isinstance(self.max_iter, int) and self.max_iter >= 1):
            raise ValueError(f"max_iter must be an int >= 1, got {self.max_iter!r}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; valid: {list(INTEGRATORS)}")
        if self.solver not in SOLVERS:
            raise ValueError(f"unknown solver {self.solver!r}; valid: {list(SOLVERS)}")
        for f in fields(self):
            if f.name in ("horizon", "substeps", "max_iter", "solver", "integrator"):
                continue
            value = getattr(self, f.name)
            positive_only = f.name in ("dt", "tol", "box_speed_limit")
            if not math.isfinite(value) or value < 0 or (positive_only and value == 0):
                bound = "> 0" if positive_only else ">= 0"
                raise ValueError(f"{f.name} must be a finite number {bound}, got {value!r}")

    @classmethod
    def create(cls, **kwargs) -> "NMPCOptions":
        """Like the constructor, but unknown option names raise and list the valid ones."""
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise ValueError(f"unknown NMPC option(s) {unknown}; valid: {valid}")
        return cls(**kwargs)


@dataclass
class SolveResult:
    """One solve: command of the first interval, the plan, and the solver's verdict.

    u0 [n_u], controls [H, n_u], states [H+1, 6], success (converged and finite), status (the
    solver's return status string), solve_ms [ms] wall time, iterations.
    """

    u0: np.ndarray
    controls: np.ndarray
    states: np.ndarray
    success: bool
    status: str
    solve_ms: float
    iterations: int = -1
    raw: dict = field(default_factory=dict, repr=False)


def _solver_options(opts: NMPCOptions) -> tuple[str, dict]:
    """Plugin name and options for ``ca.nlpsol`` (quiet, tolerances from ``opts``)."""
    if opts.solver == "ipopt":
        return "ipopt", {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.max_iter": opts.max_iter,
            "ipopt.tol": opts.tol,
            "ipopt.sb": "yes",
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-3,
        }
    if opts.solver == "fatrop":
        return "fatrop", {
            "structure_detection": "auto",
            "print_time": False,
            "fatrop.print_level": 0,
            "fatrop.max_iter": opts.max_iter,
            "fatrop.tol": opts.tol,
            "fatrop.mu_init": 1e-3,
            "expand": True,
        }
    return "sqpmethod", {
        "qpsol": "qrqp",
        "qpsol_options": {"print_iter": False, "print_header": False, "print_info": False, "error_on_fail": False, "max_iter": 200},
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "max_iter": opts.max_iter,
        "tol_pr": opts.tol,
        "tol_du": opts.tol,
        "convexify_strategy": "regularize",
        "max_iter_ls": int(__import__("os").environ.get("LS", "3")),
        "error_on_fail": False,
    }


class RigidTransportNMPC:
    """NMPC on the rigid-contact model for one environment (one NLP per call).

    ``solve(x_init [6], composite [36], follower_dir [2], target [3], u_prev [n_u])`` returns a
    :class:`SolveResult`. The NLP is built once; successive calls warm-start from the previous
    solution shifted by one interval.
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
        self.params = params or TransportParams()
        self.options = options or NMPCOptions()
        self.follower_gains = follower_gains or FollowerGains(command_limit=self.params.command_limit)
        self.n_u = COMMAND_DIM if mode == "leader" else 2 * COMMAND_DIM
        self.n_p = STATE_DIM + COMPOSITE_PARAM_DIM + 2 + 3 + self.n_u
        self._build()
        self._warm: dict | None = None

    # ----- transcription -------------------------------------------------------------------
    def _robot_commands(self, x, u, p_comp, follower_dir):
        """Both robots' commands [6]: u itself (centralised) or (u, follower law) (leader)."""
        if self.mode == "centralised":
            return u
        _, _, jacobians = unpack_composite(p_comp)
        twist_f = ca.mtimes(jacobians[1], x[3:6])  # box motion seen at the follower's contact
        uf = follower_command(self.follower_gains, twist_f[0], twist_f[1], x[5], follower_dir[0], follower_dir[1], ca.tanh)
        return ca.vertcat(u, *uf)

    def _build(self) -> None:
        opts, prm = self.options, self.params
        H, nx, nu = opts.horizon, STATE_DIM, self.n_u
        P = ca.SX.sym("P", self.n_p)
        x_init = P[0:nx]
        p_comp = P[nx : nx + COMPOSITE_PARAM_DIM]
        offset = nx + COMPOSITE_PARAM_DIM
        follower_dir = P[offset : offset + 2]
        target = P[offset + 2 : offset + 5]
        u_prev = P[offset + 5 : offset + 5 + nu]

        xs = ca.SX.sym("x", nx, H + 1)
        us = ca.SX.sym("u", nu, H)
        xk, uk, pk = ca.SX.sym("xk", nx), ca.SX.sym("uk", 2 * COMMAND_DIM), ca.SX.sym("pk", COMPOSITE_PARAM_DIM)
        saturate = (False, self.mode == "leader")  # commanded robots stay inside the traction octagon
        f = ca.Function("f", [xk, uk, pk], [continuous_dynamics(prm, xk, uk, pk, saturate=saturate)])

        def state_residual(x, w_pos, w_yaw, w_vel):
            # 1 - cos(e) = 2 sin^2(e / 2): every cost term is a squared residual (Gauss-Newton)
            return ca.vertcat(
                math.sqrt(w_pos) * (x[0:2] - target[0:2]),
                math.sqrt(2.0 * w_yaw) * ca.sin(0.5 * (x[2] - target[2])),
                math.sqrt(w_vel) * x[3:6],
            )

        residuals = []
        w, lbw, ubw = [], [], []
        g, lbg, ubg = [xs[:, 0] - x_init], [0.0] * nx, [0.0] * nx
        limits = np.tile(prm.command_limit, nu // COMMAND_DIM)
        inf = np.full(nx, np.inf)
        speed_bound = np.array([np.inf] * 3 + [opts.box_speed_limit] * 2 + [np.inf])
        u_last = u_prev
        _, _, jacobians = unpack_composite(p_comp)
        for k in range(H):
            x, u = xs[:, k], us[:, k]
            w += [x, u]
            state_bound = inf if k == 0 else speed_bound  # x_0 is fixed: a bound could only make it infeasible
            lbw += list(-state_bound) + list(-limits)
            ubw += list(state_bound) + list(limits)
            g.append(self._defect(f, x, xs[:, k + 1], u, p_comp, follower_dir))
            lbg += [0.0] * nx
            ubg += [0.0] * nx
            if k > 0:
                residuals.append(state_residual(x, opts.w_pos, opts.w_yaw, opts.w_vel))
            for i in range(0 if os.environ.get("NO_TRAC") else nu // COMMAND_DIM):
                twist_i = ca.mtimes(jacobians[i], x[3:6])
                rows, bound = traction_polygon(prm, u[3 * i : 3 * i + 3], twist_i)
                g.append(rows)
                lbg += [-bound] * rows.shape[0]
                ubg += [bound] * rows.shape[0]
            residuals.append(ca.vertcat(math.sqrt(opts.w_u) * u, math.sqrt(opts.w_du) * (u - u_last)))
            u_last = u
        x_end = xs[:, H]
        w.append(x_end)
        lbw += list(-speed_bound)
        ubw += list(speed_bound)
        residuals.append(state_residual(x_end, opts.terminal_pos, opts.terminal_yaw, opts.terminal_vel))

        self._w = ca.vertcat(*w)
        self._g = ca.vertcat(*g)
        residual = ca.vertcat(*residuals)
        self._lbw, self._ubw = np.array(lbw), np.array(ubw)
        self._lbg, self._ubg = np.array(lbg), np.array(ubg)
        self._n_w, self._n_g = self._w.shape[0], self._g.shape[0]
        plugin, plugin_opts = _solver_options(opts)
        if os.environ.get("NMPC_QP"):
            plugin_opts["qpsol"] = os.environ["NMPC_QP"]
            plugin_opts["qpsol_options"] = {"error_on_fail": False}
        if os.environ.get("NMPC_QPPRINT"):
            plugin_opts["qpsol_options"]["print_iter"] = True
        if os.environ.get("NMPC_JIT"):
            plugin_opts.update({"jit": True, "compiler": "shell", "jit_options": {"flags": [os.environ["NMPC_JIT"]], "verbose": False}})
        if plugin == "sqpmethod" and not os.environ.get("NMPC_EXACT"):  # Gauss-Newton Hessian 2 J_r^T J_r: convex QPs for qrqp, cheap
            plugin_opts["hess_lag"] = self._gauss_newton_hessian(residual, P)
        if plugin == "fatrop":
            plugin_opts["equality"] = [bool(lo == hi) for lo, hi in zip(self._lbg, self._ubg)]
        nlp = {"x": self._w, "p": P, "f": ca.sumsqr(residual), "g": self._g}
        self.solver = ca.nlpsol(f"nmpc_{self.mode}", plugin, nlp, plugin_opts)
        stride = nx + nu
        self._x_index = np.array([[k * stride + i for i in range(nx)] for k in range(H + 1)])
        self._u_index = np.array([[k * stride + nx + i for i in range(nu)] for k in range(H)])

    def _defect(self, f, x, x_next, u, p_comp, follower_dir):
        """Shooting defect of one interval: explicit RK4 or the implicit trapezoidal rule.

        The trapezoidal rule (A-stable, second order) stays well behaved where the smoothed
        Coulomb friction makes the dynamics stiff near zero speed; RK4 at dt = 0.1 s does not.
        """
        opts = self.options
        commands = self._robot_commands(x, u, p_comp, follower_dir)
        if opts.integrator == "rk4":
            return x_next - rk4_step(f, x, commands, p_comp, opts.dt, opts.substeps)
        commands_next = self._robot_commands(x_next, u, p_comp, follower_dir)
        h = opts.dt / opts.substeps
        if opts.substeps != 1:
            raise ValueError("the trapezoidal rule takes substeps = 1 (refine with a smaller dt)")
        return x_next - x - 0.5 * h * (f(x, commands, p_comp) + f(x_next, commands_next, p_comp))

    def _gauss_newton_hessian(self, residual, P) -> ca.Function:
        """``(x, p, lam_f, lam_g) -> lam_f * 2 J_r^T J_r``: ignores the constraints' curvature."""
        lam_f = ca.SX.sym("lam_f")
        lam_g = ca.SX.sym("lam_g", self._g.shape[0])
        jac = ca.jacobian(residual, self._w)
        hess = 2.0 * lam_f * ca.mtimes(jac.T, jac)
        return ca.Function("nlp_hess_l", [self._w, P, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])

    # ----- solving ---------------------------------------------------------------------------
    def pack_parameters(self, x_init, composite_vec, follower_dir, target, u_prev) -> np.ndarray:
        """Parameter vector [n_p] (see the module docstring)."""
        parts = [x_init, composite_vec, follower_dir, target, u_prev]
        sizes = [STATE_DIM, COMPOSITE_PARAM_DIM, 2, 3, self.n_u]
        out = []
        for name, part, size in zip(("x_init", "composite", "follower_dir", "target", "u_prev"), parts, sizes):
            arr = np.asarray(part, dtype=float).ravel()
            if arr.shape != (size,):
                raise ValueError(f"{name} must have {size} entries, got shape {arr.shape}")
            out.append(arr)
        return np.concatenate(out)

    def initial_guess(self, x_init) -> np.ndarray:
        """Cold start: every node at x_init, zero commands."""
        w0 = np.zeros(self._n_w)
        w0[self._x_index] = np.asarray(x_init, dtype=float)
        return w0

    def reset(self) -> None:
        """Forget the warm start (a new episode)."""
        self._warm = None

    def solve(self, x_init, composite_vec, follower_dir, target, u_prev) -> SolveResult:
        """Solve once; success only when the solver converged and the result is finite."""
        p = self.pack_parameters(x_init, composite_vec, follower_dir, target, u_prev)
        args = {"p": p, "lbx": self._lbw, "ubx": self._ubw, "lbg": self._lbg, "ubg": self._ubg}
        if self._warm is not None:
            args.update(self._warm)
        else:
            args["x0"] = self.initial_guess(x_init)
        start = time.perf_counter()
        sol = self.solver(**args)
        solve_ms = 1e3 * (time.perf_counter() - start)
        stats = self.solver.stats()
        w = np.asarray(sol["x"]).ravel()
        controls, states = w[self._u_index], w[self._x_index]
        finite = bool(np.all(np.isfinite(w)))
        success = bool(stats.get("success", False)) and finite
        status = str(stats.get("return_status", "unknown"))
        if success:
            self._warm = self._shifted_warm_start(w, np.asarray(sol["lam_x"]).ravel(), np.asarray(sol["lam_g"]).ravel())
        else:
            self._warm = None
        return SolveResult(
            u0=controls[0].copy(),
            controls=controls,
            states=states,
            success=success,
            status=status,
            solve_ms=solve_ms,
            iterations=int(stats.get("iter_count", -1)),
        )

    def _shifted_warm_start(self, w, lam_x, lam_g) -> dict:
        """Primal guess shifted by one interval (last node repeated); duals kept as they are."""
        shifted = w.copy()
        stride = STATE_DIM + self.n_u
        shifted[: -STATE_DIM - stride] = w[stride:-STATE_DIM]
        shifted[-STATE_DIM - stride : -STATE_DIM] = w[-STATE_DIM - stride : -STATE_DIM]
        shifted[-STATE_DIM:] = w[-STATE_DIM:]
        return {"x0": shifted, "lam_x0": lam_x, "lam_g0": lam_g}

    # ----- export ----------------------------------------------------------------------------
    def policy_function(self) -> ca.Function:
        """``policy(p [n_p], w0 [n_w]) -> (u0 [n_u], w [n_w], success [1])`` as one CasADi Function.

        Wraps the NLP solver (bounds baked in) so that it can be saved and code-generated.
        """
        p = ca.MX.sym("p", self.n_p)
        w0 = ca.MX.sym("w0", self._n_w)
        sol = self.solver(x0=w0, p=p, lbx=self._lbw, ubx=self._ubw, lbg=self._lbg, ubg=self._ubg)
        u0 = sol["x"][self._u_index[0].tolist()]
        return ca.Function(f"{self.mode}_mpc_policy", [p, w0], [u0, sol["x"]], ["p", "w0"], ["u0", "w"])
