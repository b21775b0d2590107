"""Linear MPC: the NMPC's problem linearised about the current state, solved by OSQP.

The QP is one Gauss-Newton step of :class:`controllers.nmpc.RigidTransportNMPC`'s NLP taken from
the linearisation point "every node at the current state, every interval at the previous twist
command, no slack" (``RigidTransportNMPC.linearisation_point``): dynamics, command and traction
limits linearised there (so the dynamics are LTI over the horizon), cost Hessian 2 J_r^T J_r and
gradient 2 J_r^T r. In the step dw:

    min 1/2 dw^T P dw + q^T dw   s.t.  lbg - g(w_bar) <= J_g dw <= ubg - g(w_bar),
                                       lbw - w_bar <= dw <= ubw - w_bar   (bounded variables only)

The QP's matrices come from one CasADi function ``qp_data(p)`` (the same parameter vector as the
NMPC), with a fixed sparsity, so OSQP is set up once and then only updated (``update`` of the
values of P and A, q, l, u) and warm-started from the previous primal and dual solution shifted by
one interval. The same split is what :mod:`controllers.export` ships: ``qp_data`` as CasADi C code
and the OSQP problem as OSQP's generated C.

Scaling: OSQP's own (Ruiz) equilibration is recomputed from scratch at every matrix update, which
was two thirds of the update's cost (10 passes over P and A, about 0.13 ms of 0.18 ms here). The QP
is instead equilibrated once, when ``qp_data`` is built, by OSQP's Ruiz iteration (without its cost
normalisation) on the QP at the nominal parameters (:func:`ruiz_equilibration`), and ``qp_data`` returns the scaled QP in
x = D^-1 dw: ``P_s = D P D``, ``q_s = D q``, ``A_s = E A D``, ``l_s = E l``, ``u_s = E u`` (infinite
bounds stay +-1e30), with OSQP's scaling off. The cost is not normalised (OSQP's c = 1), so OSQP's
dual tolerance stays in the cost's units; dw = D x and the duals are y = E y_s.

Per-solve path (``LinearMPCSolver.solve``; 2026-12-13, 2-core CPU shared with other jobs): from
the QP data's evaluation to OSQP's solve a warm solve allocates nothing of 1 KB or more. The warm start
(``(w - w_bar) / D``), the shifted primal and dual solutions and the recovery of w are numpy
ufuncs with ``out=`` into work arrays of the environment's state. This matters because of glibc's
malloc. The torch work of ``act()`` before the solve (approach step, sensing) frees about 5,300
small chunks into the fastbins, and the first allocation of 1 KB or more consolidates them. Before
this change that allocation was the warm start's temporaries, inside the timed region (0.15-0.19
ms). Now it is the copies of OSQP's solution that the Python wrapper makes (``solution.x``,
``solution.y``, after the timer; 0.06-0.07 ms at low load). So that part of the gain is
relocation: the cost is still paid inside ``solve()`` (controllers/README.md has the
whole-``solve()``, ``act()`` and ``env.step`` times). ``check_termination`` is 10: the solves
converge at about 20 ADMM iterations, and checking every 5 costs two extra residual evaluations
(0.29-0.30 -> 0.26 ms median QP in the bench, with the same error against the exact QP solution).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, fields

import casadi as ca
import numpy as np

from controllers.approach import ApproachConfig
from controllers.base import PushController
from controllers.ccompile import compiled_function
from controllers.nmpc import RigidTransportNMPC, SolveResult, dual_shift_index
from controllers.options import StrictOptions
from controllers.qp import OSQP_INF, SCALING_ITERATIONS, EvaluationBuffer, balanced_tree, csc, ruiz_equilibration, scaled_bound

@dataclass(frozen=True)
class OSQPSettings(StrictOptions):
    """OSQP settings used by the linear MPC (see OSQP's documentation). ``adaptive_rho_interval``
    is fixed (not time-based) so that solves are reproducible and match the generated code."""

    eps_abs: float = 1e-3
    eps_rel: float = 1e-3
    max_iter: int = 4000
    adaptive_rho_interval: int = 100  # each rho update refactorises the KKT system: 25 gave a 0.46 ms median QP, 100 0.27 ms
    polishing: bool = False
    check_termination: int = 10  # convergence checked every 10 ADMM iterations: 5 gave a 0.29-0.30 ms median QP, 10 0.26 ms (module docstring)
    option_noun = "OSQP setting"

    def as_dict(self) -> dict:
        """Settings passed to OSQP. ``scaling`` is 0: the QP from :func:`build_qp_data` is already
        equilibrated (module docstring), and OSQP would otherwise redo it at every update."""
        return {f.name: getattr(self, f.name) for f in fields(self)} | {"verbose": False, "warm_starting": True, "scaling": 0}


def _unscaled_qp(nmpc: RigidTransportNMPC) -> tuple[list, np.ndarray, np.ndarray, np.ndarray]:
    """SX expressions (w_bar, P, q, A, lower, upper) of the unscaled QP in p, and the masks of the
    rows of A whose lower / upper bound is infinite, and the bounded variables' indices."""
    P = nmpc._P
    w = nmpc._w
    w_bar = nmpc.linearisation_point(P)
    residual, g = nmpc._residual, nmpc._g
    jr = ca.jacobian(residual, w)
    hess = ca.triu(2.0 * ca.mtimes(jr.T, jr))
    grad = 2.0 * ca.mtimes(jr.T, residual)
    jg = ca.jacobian(g, w)
    bounds = nmpc.bounds
    bounded = np.flatnonzero(np.isfinite(bounds["lbx"]) | np.isfinite(bounds["ubx"]))  # variable bounds worth a row
    a_mat = ca.vertcat(jg, ca.DM.eye(w.shape[0])[bounded.tolist(), :])
    lower_bound = np.concatenate([bounds["lbg"], bounds["lbx"][bounded]])
    upper_bound = np.concatenate([bounds["ubg"], bounds["ubx"][bounded]])
    no_lower, no_upper = ~np.isfinite(lower_bound), ~np.isfinite(upper_bound)
    value = ca.vertcat(g, w[bounded.tolist()])
    lower = ca.DM(np.where(no_lower, 0.0, lower_bound)) - value
    upper = ca.DM(np.where(no_upper, 0.0, upper_bound)) - value
    outs = ca.substitute([w, hess, grad, a_mat, lower, upper], [w], [w_bar])
    return outs, no_lower, no_upper, bounded


def build_qp_data(nmpc: RigidTransportNMPC, scaling_iterations: int = SCALING_ITERATIONS) -> ca.Function:
    """``qp_data(p) -> (w_bar, P, q, A, l, u, D, E, check)``: the linearised, equilibrated QP's data
    (see the module docstring); the step is dw = D x for the QP's solution x. ``check`` [2]: the
    sum of all entries of w_bar, P, q, A, l, u (finite iff they all are) and min(u - l).

    P is upper triangular; A = E [J_g; rows of I for the variables with a finite bound] D; the
    nonzeros are in CasADi's (column-major) order of the sparsities ``qp_data.sparsity_out("P")``
    and ``("A")``. Infinite bounds are -+1e30. D [n] and E [m] are constants (the Ruiz scaling of
    the QP at :meth:`controllers.nmpc.RigidTransportNMPC.nominal_parameters`, ``scaling_iterations`` passes; 0: none).
    """

    (w_bar, hess, grad, a_mat, lower, upper), no_lower, no_upper, _ = _unscaled_qp(nmpc)
    nominal = ca.Function("qp_matrices", [nmpc._P], [hess, a_mat])(nmpc.nominal_parameters())
    D, E = ruiz_equilibration(nominal[0].sparse(), nominal[1].sparse(), scaling_iterations)
    d_mat, e_mat = ca.diag(ca.DM(D)), ca.diag(ca.DM(E))
    hess = ca.mtimes(ca.mtimes(d_mat, hess), d_mat)
    a_mat = ca.mtimes(ca.mtimes(e_mat, a_mat), d_mat)
    grad = ca.DM(D) * grad
    lower = scaled_bound(E, lower, no_lower, -OSQP_INF)
    upper = scaled_bound(E, upper, no_upper, OSQP_INF)
    outs = [w_bar, hess, grad, a_mat, lower, upper]
    outs = [o if i in (1, 3) else ca.densify(o) for i, o in enumerate(outs)]  # vectors dense
    # evaluated with the data, so that checking it costs no separate pass: a NaN or inf entry makes
    # the sum non-finite (so would entries near the float limit, which OSQP could not use either).
    # Constant entries are left out (finite by construction), and both reductions are pairwise
    # trees: CasADi's sum1 / mmin are chains of dependent operations. The chain of 5,900 dependent
    # additions was most of the compiled qp_data's time: 7.6 us warm (22 us after a 32 MB cache
    # sweep) before, 2.5 us (15 us) with the trees, 14,763 -> 8,829 instructions (CSE shares the
    # trees' identical subtrees across the stages), 2026-12-13
    entries = [e for o in outs for e in o.nonzeros() if not e.is_constant()]
    margin = [e for e in (upper - lower).nonzeros()]
    check = ca.vertcat(balanced_tree(entries, lambda a, b: a + b), balanced_tree(margin, ca.fmin))
    outs += [ca.SX(ca.DM(D)), ca.SX(ca.DM(E)), check]
    # cse: the stages, linearised at the same point, share most of their expressions (38k -> 15k
    # instructions for horizon 20, the same values)
    return ca.Function("qp_data", [nmpc._P], outs, ["p"], ["w_bar", "P", "q", "A", "l", "u", "D", "E", "check"], {"cse": True})


class LinearMPCSolver:
    """The linear MPC for one problem size; one OSQP instance per environment (warm starts).

    ``solve(x_init, composite_vec, follower_dir, target, twist_prev, warm_start)`` has the same
    signature and result type as :meth:`RigidTransportNMPC.solve`; ``warm_start`` here is the
    OSQP instance of the environment (created on first use) with its previous solution.
    """

    def __init__(self, nmpc: RigidTransportNMPC, settings: OSQPSettings | None = None, compiled: bool = True):
        self.nmpc = nmpc
        self.mode = nmpc.mode
        self.params = nmpc.params
        self.follower_gains = nmpc.follower_gains
        self.settings = settings or OSQPSettings()
        self.compiled = compiled
        self.qp_data = build_qp_data(nmpc)
        self.p_sparsity = self.qp_data.sparsity_out("P")
        self.a_sparsity = self.qp_data.sparsity_out("A")
        self.n_w = nmpc._n_w
        import osqp

        self._solved = osqp.SolverStatus.OSQP_SOLVED

    @property
    def qp_data(self) -> ca.Function:
        """``qp_data(p)`` (the SX function), see :func:`build_qp_data`; setting it (e.g. after
        changing the NMPC's bounds) also rebuilds the evaluation buffer, on the compiled function
        (:func:`controllers.ccompile.compiled_function`) if ``compiled``."""
        return self._qp_data

    @qp_data.setter
    def qp_data(self, function: ca.Function) -> None:
        self._qp_data = function
        self._buffer = EvaluationBuffer(compiled_function(function) if self.compiled else function)
        self._dual_shift = self._dual_shift_index()
        row_scale = self.evaluate(np.zeros(function.nnz_in(0)))["E"]  # a constant of the function
        if row_scale.shape != self._dual_shift.shape:
            raise ValueError(f"qp_data has {row_scale.size} constraint rows, the NMPC's bounds give {self._dual_shift.size}")
        self._dual_ratio = row_scale[self._dual_shift] / row_scale  # scaled duals moved between rows
        self._zero_x, self._zero_y = np.zeros(function.nnz_out("w_bar")), np.zeros(row_scale.size)  # cold start (OSQP copies them)

    def _dual_shift_index(self) -> np.ndarray:
        """Row index [m]: row r of the next QP takes its dual warm start from row ``index[r]`` of
        this one (:func:`controllers.nmpc.dual_shift_index`), as the primal warm start is shifted."""
        return dual_shift_index(self.nmpc)

    def evaluate(self, p: np.ndarray) -> dict:
        """The QP's data (numpy copies; P and A as nonzeros) for parameter vector p [n_p]."""
        return {k: v.copy() for k, v in self._buffer(p).items()}

    RHO_COLD = 0.1
    """OSQP's default ADMM step size: every cold solve restarts from it (so do exported solves)."""

    def nominal_data(self) -> dict:
        """QP data at the nominal parameters (:meth:`controllers.nmpc.RigidTransportNMPC.nominal_parameters`)."""

        return self.evaluate(self.nmpc.nominal_parameters())

    def new_problem(self, data: dict | None = None):
        """An OSQP instance set up on ``data`` (default: the nominal data; what the code generator exports)."""
        data = self.nominal_data() if data is None else data
        import osqp

        prob = osqp.OSQP()
        prob.setup(
            P=csc(self.p_sparsity, data["P"]),
            q=data["q"],
            A=csc(self.a_sparsity, data["A"]),
            l=data["l"],
            u=data["u"],
            **self.settings.as_dict(),
        )
        return prob

    def _new_state(self) -> dict:
        """A fresh OSQP instance and no previous solution. ``solver`` is the instance's compiled
        solver (``OSQP._solver``), whose update/warm_start/solve the live controller calls directly."""
        prob = self.new_problem()
        solver = getattr(prob, "_solver", None)
        if solver is None or not all(hasattr(solver, name) for name in ("update_data_vec", "update_data_mat", "warm_start", "solve")):
            raise RuntimeError(f"osqp {getattr(__import__('osqp'), '__version__', '?')}: OSQP._solver lacks the update/solve "
                               "methods of osqp 1.x that the linear MPC calls")
        # work arrays of the warm start (w, y: the shifted previous solution; x_warm: its scaled
        # step), written in place by every solve: see ``solve``
        return {"prob": prob, "solver": solver, "w": None, "y": None,
                "w_buf": np.empty(self.n_w), "y_buf": np.empty(self._dual_shift.size), "x_warm": np.empty(self.n_w)}

    def solve(self, x_init, composite_vec, follower_dir, target, twist_prev, warm_start=None) -> SolveResult:
        """Linearise, update OSQP, warm-start, solve, check the status.

        A cold solve (``warm_start`` None, or after a failure) updates a fresh instance, resets rho
        to ``RHO_COLD`` and starts from zero: the exact sequence of the exported ``lmpc_solve``.
        The returned ``warm_start`` is the environment's state, whose arrays ``w`` and ``y`` are
        overwritten in place by its next solve (copy them to keep them).
        """
        buffer = self._buffer
        p = self.nmpc.pack_parameters(x_init, composite_vec, follower_dir, target, twist_prev, out=buffer.arg)
        start = time.perf_counter()
        if warm_start is None:  # setting a new problem up evaluates the nominal data in the same buffer
            p = p.copy()
            state = self._new_state()
            buffer.arg[:] = p
        else:
            state = warm_start
        data = buffer.evaluate()  # views of the buffer, valid until the next evaluation
        invalid = self._invalid(data)
        if invalid:  # OSQP's update would reject the data, print an error and keep the old problem
            nan = np.full(self.nmpc._c_index.shape, np.nan)
            return SolveResult(nan[0], nan, np.full(self.nmpc._x_index.shape, np.nan), False, invalid,
                               1e3 * (time.perf_counter() - start), 0, None)
        solver = state["solver"]
        # the C calls that OSQP.update makes, in its order (vectors, then matrices), without its
        # bookkeeping for derivatives (0.05 ms of the step in the bench); l, u are within +-1e30
        solver.update_data_vec(q=data["q"], l=data["l"], u=data["u"])
        solver.update_data_mat(P_x=data["P"], P_i=None, A_x=data["A"], A_i=None)
        if state["w"] is None:
            solver.update_rho(self.RHO_COLD)
            solver.warm_start(self._zero_x, self._zero_y)
        else:  # previous solution, shifted, as a (scaled) step from the new w_bar, into a work array
            x_warm = np.subtract(state["w"], data["w_bar"], out=state["x_warm"])
            solver.warm_start(np.divide(x_warm, data["D"], out=x_warm), state["y"])
        qp_start = time.perf_counter()
        solver.solve()
        end = time.perf_counter()
        info, solution = solver.info, solver.solution
        w = solution.x  # a fresh copy of OSQP's solution (the wrapper allocates it): becomes w in place
        w = np.add(data["w_bar"], np.multiply(data["D"], w, out=w), out=w)
        success = info.status_val == self._solved and bool(np.all(np.isfinite(w)))
        if success:
            state["w"] = self._shift(w, state["w_buf"])
            y = np.take(solution.y, self._dual_shift, out=state["y_buf"], mode="clip")  # "raise" would buffer
            state["y"] = np.multiply(y, self._dual_ratio, out=y)
        else:
            state["w"] = state["y"] = None
        twists = w[self.nmpc._c_index]
        return SolveResult(
            twist0=twists[0].copy(),
            twists=twists,
            states=w[self.nmpc._x_index],
            success=success,
            status=str(info.status),
            solve_ms=1e3 * (end - start),
            iterations=int(info.iter),
            warm_start=state,
            qp_ms=1e3 * (end - qp_start),
        )

    @staticmethod
    def _invalid(data: dict) -> str:
        """Why the QP data cannot be solved ('' when it can): non-finite entries or l > u (from
        ``data["check"]``, computed by ``qp_data`` itself)."""
        total, margin = data["check"].tolist()
        if not math.isfinite(total):
            return "non-finite QP data"
        if not margin >= 0.0:
            return "infeasible bounds (l > u)"
        return ""

    def _shift(self, w: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The solution shifted by one interval (nodes move one step earlier, the last repeated),
        into ``out`` (default: a new array)."""
        stride = self.nmpc._c_index[1, 0] - self.nmpc._c_index[0, 0]
        shifted = np.empty_like(w) if out is None else out
        shifted[:-stride] = w[stride:]
        shifted[-stride:] = w[-stride:]
        return shifted


class LinearMPC(PushController):
    """OSQP linear MPC as a controller. mode ``centralised`` (default: both robots planned) or
    ``leader`` (robot 0 planned, robot 1 force-feedback follower); horizon, dt, options as for
    the NMPC controllers (the linearised problem is the NMPC's); osqp: :class:`OSQPSettings`;
    compiled: evaluate the QP data with compiled C (:func:`controllers.ccompile.compiled_function`, needs a C compiler)
    rather than CasADi's SX virtual machine.

    Information used: as :class:`controllers.centralised_mpc.CentralisedMPC` or
    :class:`controllers.lf_mpc.LfMPC` for the chosen mode.
    """

    name = "linear_mpc"

    def __init__(self, mode: str = "centralised", horizon: int = 20, dt: float = 0.1, options: dict | None = None,
                 osqp: OSQPSettings | None = None, approach: ApproachConfig | None = None, compiled: bool = True):
        from controllers.lf_mpc import nmpc_options

        self.options = nmpc_options("sqpmethod", horizon, dt, options)
        self.osqp_settings = osqp or OSQPSettings()
        self.compiled = compiled
        super().__init__(mode, self.options.dt, approach)

    def make_planner(self, params):
        nmpc = RigidTransportNMPC(self.mode, params, self.options, self.follower.gains)
        return LinearMPCSolver(nmpc, self.osqp_settings, self.compiled)
