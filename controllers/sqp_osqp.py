"""Gauss-Newton SQP on the NMPC's NLP with OSQP as the QP solver (the ``osqp_sqp`` solver).

Why: on the 2-core AMD EPYC (AVX2 only) IPOPT took 4.5-8.9 ms per warm leader solve at horizon 20
although it converged in 2 iterations (median): most of it is IPOPT's and MUMPS's per-call set-up,
not the NLP. sqpmethod + proxqp took 1.7 ms median, 0.9 ms of it in proxqp, and its QPs in the
push phase's first second took 10-20 ms each (controllers/README.md, "Leader solver").

The same machinery as the linear MPC (:mod:`controllers.linear_mpc`), iterated: one CasADi function
``sqp_data([w; lam; p])``, compiled to C, gives the QP of a Gauss-Newton step at the iterate w

    min 1/2 dw^T (2 J_r^T J_r) dw + (2 J_r^T r)^T dw
    s.t. lbg - g(w) <= J_g dw <= ubg - g(w),  lbw - w <= dw <= ubw - w   (bounded variables only)

equilibrated by a constant Ruiz scaling (x = D^-1 dw, rows scaled by E; computed once at the
nominal parameters), with fixed sparsity, so one OSQP instance is set up once and only updated.
The function also returns the NLP's KKT residuals at (w, lam): the stationarity
``max |grad f + J_g^T lam_g + lam_x|`` and the constraint violation ``max(lbg - g, g - ubg,
lbw - w, w - ubw, 0)``, so checking convergence costs no separate evaluation.

Iteration (full steps, as sqpmethod's first iterations): evaluate at (w, lam); converged when the
violation <= ``tol`` and the stationarity <= ``dual_tol`` (sqpmethod's tol_pr, tol_du; checked
from the first QP's result on: the warm start alone is never accepted); otherwise solve the QP
(warm start: zero step, the multipliers lam), w += D x, lam = E y. A QP that OSQP does not solve,
non-finite data and ``max_iter`` QPs end the solve unconverged: the caller's retry (IPOPT,
``NMPCOptions.warm_retry``) or fallback takes over; nothing unconverged is returned as a success.

OSQP: eps_abs = eps_rel = 1e-3 in the scaled coordinates with solution polishing (the active set's
equality-constrained QP solved exactly, so the constraint violation after a step is the NLP's
curvature only, not ADMM's residual); rho starts at ``RHO`` every solve (restored only if the
previous solve's adaptive rho changed it, since setting it refactorises the KKT system), so a
solve depends on its inputs only, not on which environment solved before it.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from controllers.ccompile import compiled_function
from controllers.qp import OSQP_INF, EvaluationBuffer, balanced_tree, csc, ruiz_equilibration, scaled_bound

RHO = 0.01
"""OSQP's initial ADMM step size at every solve (0.1, OSQP's default, took 90 ADMM iterations per QP
instead of 30 on the recorded leader episode; rho kept from the previous solve: the same 30)."""

OSQP_SQP_SETTINGS = {"eps_abs": 1e-3, "eps_rel": 1e-3, "max_iter": 4000, "adaptive_rho_interval": 100, "polishing": True,
                     "check_termination": 10, "verbose": False, "warm_starting": True, "scaling": 0, "rho": RHO}


def build_sqp_data(nmpc) -> tuple[ca.Function, np.ndarray, np.ndarray, np.ndarray]:
    """``sqp_data(wlp = [w; lam; p]) -> (P, q, A, l, u, check)`` (module docstring), the scalings D,
    E and the indices of the bounded variables (the last rows of A). ``lam`` [m] holds the
    constraints' multipliers then the bounded variables'; ``check`` [4]: the sum of all
    non-constant QP entries (finite iff they all are), min(u - l), stationarity, violation."""

    P, w = nmpc._P, nmpc._w
    bounds = nmpc.bounds
    bounded = np.flatnonzero(np.isfinite(bounds["lbx"]) | np.isfinite(bounds["ubx"]))
    m = nmpc._g.shape[0] + bounded.size
    lam = ca.SX.sym("lam", m)
    jr = ca.jacobian(nmpc._residual, w)
    hess = ca.triu(2.0 * ca.mtimes(jr.T, jr))
    grad = 2.0 * ca.mtimes(jr.T, nmpc._residual)
    a_mat = ca.vertcat(ca.jacobian(nmpc._g, w), ca.DM.eye(w.shape[0])[bounded.tolist(), :])
    lower_bound = np.concatenate([bounds["lbg"], bounds["lbx"][bounded]])
    upper_bound = np.concatenate([bounds["ubg"], bounds["ubx"][bounded]])
    no_lower, no_upper = ~np.isfinite(lower_bound), ~np.isfinite(upper_bound)
    value = ca.vertcat(nmpc._g, w[bounded.tolist()])
    lower = ca.DM(np.where(no_lower, 0.0, lower_bound)) - value
    upper = ca.DM(np.where(no_upper, 0.0, upper_bound)) - value
    stationarity = balanced_tree([ca.fabs(e) for e in ca.vertsplit(grad + ca.mtimes(a_mat.T, lam))], ca.fmax)
    violation = ca.fmax(balanced_tree([lower[i] for i in np.flatnonzero(~no_lower)] + [-upper[i] for i in np.flatnonzero(~no_upper)], ca.fmax), 0.0)

    p_nominal = nmpc.nominal_parameters()
    w_nominal = ca.Function("w_nominal", [P], [nmpc.linearisation_point(P)])(p_nominal)
    nominal = ca.Function("sqp_matrices", [w, P], [hess, a_mat])(w_nominal, p_nominal)
    D, E = ruiz_equilibration(nominal[0].sparse(), nominal[1].sparse())
    d_mat, e_mat = ca.diag(ca.DM(D)), ca.diag(ca.DM(E))
    outs = [ca.mtimes(ca.mtimes(d_mat, hess), d_mat), ca.densify(ca.DM(D) * grad), ca.mtimes(ca.mtimes(e_mat, a_mat), d_mat),
            ca.densify(scaled_bound(E, lower, no_lower, -OSQP_INF)), ca.densify(scaled_bound(E, upper, no_upper, OSQP_INF))]
    entries = [e for o in outs for e in o.nonzeros() if not e.is_constant()]
    margin = [e for e in (outs[4] - outs[3]).nonzeros()]
    check = ca.vertcat(balanced_tree(entries, lambda a, b: a + b), balanced_tree(margin, ca.fmin), stationarity, violation)
    function = ca.Function("sqp_data", [ca.vertcat(w, lam, P)], [*outs, check], ["wlp"], ["P", "q", "A", "l", "u", "check"], {"cse": True})
    return function, D, E, bounded


class OSQPSQP:
    """The ``osqp_sqp`` solver of one :class:`controllers.nmpc.RigidTransportNMPC`, called like a
    CasADi nlpsol: ``solver(x0=, p=, lbx=, ubx=, lbg=, ubg=, lam_x0=, lam_g0=) -> {x, lam_x, lam_g}``
    and ``solver.stats() -> {success, return_status, iter_count}`` (iter_count: QPs solved).

    The bounds are those of the NMPC when this solver was built (they are constants of the compiled
    function); passing others raises. compiled: evaluate ``sqp_data`` as compiled C
    (:func:`controllers.ccompile.compiled_function`, cached), else with CasADi's SX VM.
    """

    def __init__(self, nmpc, compiled: bool = True):
        import osqp

        opts = nmpc.options
        self.max_iter, self.tol_pr, self.tol_du = opts.max_iter, opts.tol, opts.dual_tol
        function, self.D, self.E, self.bounded = build_sqp_data(nmpc)
        self._bounds = {k: v.copy() for k, v in nmpc.bounds.items()}
        self.n_w, self.n_g = nmpc._n_w, nmpc._lbg.size
        self.m = self.n_g + self.bounded.size
        self._buffer = EvaluationBuffer(compiled_function(function) if compiled else function)
        arg = self._buffer.arg
        self.w, self.lam, self.p = arg[: self.n_w], arg[self.n_w : self.n_w + self.m], arg[self.n_w + self.m :]
        p0 = nmpc.nominal_parameters()
        self.p[:], self.w[:] = p0, nmpc.initial_guess(p0[:6])
        data = {k: v.copy() for k, v in self._buffer.evaluate().items()}
        self.prob = osqp.OSQP()
        self.prob.setup(P=csc(function.sparsity_out("P"), data["P"]), q=data["q"], A=csc(function.sparsity_out("A"), data["A"]),
                        l=data["l"], u=data["u"], **OSQP_SQP_SETTINGS)
        self._qp = self.prob._solver
        self._solved = osqp.SolverStatus.OSQP_SOLVED
        self._zero_step = np.zeros(self.n_w)
        self._y = np.empty(self.m)
        self._rho_changed = False
        self._stats = {"success": False, "return_status": "not solved", "iter_count": 0}

    def stats(self) -> dict:
        return dict(self._stats)

    def __call__(self, x0, p, lbx, ubx, lbg, ubg, lam_x0=None, lam_g0=None) -> dict:
        for name, value in (("lbx", lbx), ("ubx", ubx), ("lbg", lbg), ("ubg", ubg)):
            if not np.array_equal(value, self._bounds[name]):
                raise ValueError(f"osqp_sqp: {name} differs from the bounds it was built with (rebuild the NMPC's solver)")
        w, lam, n_g = self.w, self.lam, self.n_g
        self.p[:] = p
        w[:] = x0
        if lam_g0 is None:
            lam[:] = 0.0
        else:
            lam[:n_g] = lam_g0
            np.take(lam_x0, self.bounded, out=lam[n_g:])
        qp = self._qp
        if self._rho_changed:  # the previous solve's adaptive rho moved it
            qp.update_rho(RHO)
            self._rho_changed = False
        iterations, status, success = 0, "Maximum_Iterations_Exceeded", False
        while True:
            data = self._buffer.evaluate()
            total, margin, stationarity, violation = data["check"].tolist()
            if not math.isfinite(total) or not margin >= 0.0:
                status = "non-finite QP data" if not math.isfinite(total) else "infeasible bounds (l > u)"
                break
            if iterations and violation <= self.tol_pr and stationarity <= self.tol_du:
                status, success = "Solve_Succeeded", True
                break
            if iterations >= self.max_iter:
                break
            qp.update_data_vec(q=data["q"], l=data["l"], u=data["u"])
            qp.update_data_mat(P_x=data["P"], P_i=None, A_x=data["A"], A_i=None)
            qp.warm_start(self._zero_step, np.divide(lam, self.E, out=self._y))
            qp.solve()
            iterations += 1
            info = qp.info
            self._rho_changed = self._rho_changed or info.rho_updates > 0
            if info.status_val != self._solved:
                status = f"QP {info.status}"
                break
            solution = qp.solution
            w += self.D * solution.x
            np.multiply(self.E, solution.y, out=lam)
        self._stats = {"success": success and bool(np.all(np.isfinite(w))), "return_status": status, "iter_count": iterations}
        lam_x = np.zeros(self.n_w)
        lam_x[self.bounded] = lam[n_g:]
        return {"x": w.copy(), "lam_g": lam[:n_g].copy(), "lam_x": lam_x}
