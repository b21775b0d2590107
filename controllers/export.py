"""Export the MPC baselines as self-contained artifacts (``colf-mb export mpc``).

NMPC (``leader``, ``centralised``), in the output folder:

- ``policy.casadi``: ``policy(p, w0) -> (twist0, w)``, the NLP solver with its bounds
  (``Function.save``; load with ``casadi.Function.load``);
- ``nlp.c`` / ``libnlp.so``: the NLP's functions (objective, constraints, their derivatives) as
  CasADi-generated C (``generate_dependencies``; for sqpmethod also its Gauss-Newton Hessian,
  ``hess_lag.c``) compiled with the system C compiler; ``casadi.nlpsol(name, plugin, "libnlp.so",
  options)`` builds the same solver from it (``manifest.json`` has the plugin, its options and
  the bounds);

linear MPC (``linear``):

- ``qp_data.casadi`` and ``qp_data.c`` (in ``liblinear_mpc.so``): p -> the QP's (equilibrated) data
  and its constant scalings D, E (the solution is w = w_bar + D x);
- ``osqp/``: OSQP's generated C for the QP (``codegen``, matrices mode: P and A values are
  updated each solve), compiled with ``lmpc_wrapper.c`` and ``qp_data.c`` into
  ``liblinear_mpc.so`` (a C entry point ``lmpc_solve``, see ``README.md``).

Both: ``manifest.json`` (layouts, sizes, options) and ``README.md`` (inputs and outputs).
:func:`load_artifact` loads either kind with casadi/numpy/ctypes only (no project code).
"""

from __future__ import annotations

import ctypes
import json
import shutil
import sys
from pathlib import Path

import numpy as np

from controllers.ccompile import compile_shared

CONTROLLERS = ("lf_mpc", "centralised_mpc", "linear_mpc")
"""The exportable controllers, by their registry names."""


def _jsonable_options(options: dict) -> dict:
    """Solver options without CasADi objects (hess_lag is rebuilt from the library)."""
    return {k: v for k, v in options.items() if k != "hess_lag"}


def _layout(nmpc) -> dict:
    from controllers.model import COMPOSITE_PARAM_DIM, PLAN_STATE_DIM

    offset = PLAN_STATE_DIM + COMPOSITE_PARAM_DIM
    return {
        "p": {"x_init": [0, 6], "composite": [6, offset], "follower_dir": [offset, offset + 2],
              "target": [offset + 2, offset + 5], "twist_prev": [offset + 5, offset + 8]},
        "composite": {"M": [0, 9], "M_inv": [9, 18], "J_0": [18, 27], "J_1": [27, 36], "wrench_split": [36, 54], "J_0_inv_T": [54, 63]},
        "n_p": nmpc.n_p,
        "n_w": int(nmpc._n_w),
        "twist0_index": nmpc._c_index[0].tolist(),
    }


def export_nmpc(nmpc, out: Path, live_solver: str | None = None) -> dict:
    """Write the NMPC artifact into ``out`` (see the module docstring); returns the manifest.
    ``live_solver``: the live controller's first solver, when it is not the artifact's (``osqp_sqp``)."""
    import casadi as ca

    from controllers.nmpc import _solver_options

    out.mkdir(parents=True, exist_ok=True)
    nmpc.policy_function().save(str(out / "policy.casadi"))
    plugin, options = _solver_options(nmpc.options)
    sources = [out / "nlp.c"]
    nmpc.solver.generate_dependencies("nlp.c", {"with_header": False})
    shutil.move("nlp.c", out / "nlp.c")
    if plugin == "sqpmethod":
        hess = nmpc._gauss_newton_hessian(nmpc._residual, nmpc._P)
        gen = ca.CodeGenerator("hess_lag.c", {"with_header": False})
        gen.add(hess)
        gen.generate(str(out) + "/")
        sources.append(out / "hess_lag.c")
    if plugin == "fatrop":
        options["equality"] = [bool(lo == hi) for lo, hi in zip(nmpc._lbg, nmpc._ubg)]
    compile_shared(sources, out / "libnlp.so")
    manifest = {
        "kind": "nmpc",
        "mode": nmpc.mode,
        "plugin": plugin,
        "options": _jsonable_options(options),
        "hess_lag_from_library": plugin == "sqpmethod",
        "live_solver": live_solver or nmpc.options.solver,
        "cold_retry": {"solver": nmpc.options.cold_retry_solver, "max_iter": nmpc.options.cold_retry_max_iter},
        "horizon": nmpc.options.horizon,
        "dt": nmpc.options.dt,
        "bounds": {k: [float(x) for x in v] for k, v in nmpc.bounds.items()},
        **_layout(nmpc),
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    (out / "README.md").write_text(NMPC_README.format(mode=nmpc.mode, plugin=plugin, **_layout(nmpc)))
    return manifest


WRAPPER_C = r"""
/* Entry point of the linear MPC artifact: update the generated OSQP problem and solve it. */
#include "osqp.h"
#include "lmpc_workspace.h"

#define LMPC_N {n}
#define LMPC_M {m}
#define LMPC_NNZ_P {nnz_p}
#define LMPC_NNZ_A {nnz_a}

int lmpc_dims(int* dims) {{
  dims[0] = LMPC_N; dims[1] = LMPC_M; dims[2] = LMPC_NNZ_P; dims[3] = LMPC_NNZ_A;
  return 0;
}}

/* Px, Ax: nonzeros of P (upper triangle) and A in CSC order; q [n]; l, u [m];
   rho: ADMM step size to start from (OSQP's default 0.1 for a cold start);
   x_warm [n], y_warm [m]: initial iterate (zeros for a cold start);
   x_out [n], y_out [m]: solution; info[0] = OSQP status value (1 = solved), info[1] = iterations. */
int lmpc_solve(const OSQPFloat* Px, const OSQPFloat* Ax, const OSQPFloat* q, const OSQPFloat* l,
               const OSQPFloat* u, OSQPFloat rho, const OSQPFloat* x_warm, const OSQPFloat* y_warm,
               OSQPFloat* x_out, OSQPFloat* y_out, OSQPInt* info) {{
  /* vectors first, then matrices (the matrix update rescales the data with the new q), as the
     Python interface's update() does: the live and the exported solver then take the same steps */
  OSQPInt flag = osqp_update_data_vec(&lmpc_solver, q, l, u);
  if (flag) return (int)flag;
  flag = osqp_update_data_mat(&lmpc_solver, Px, OSQP_NULL, LMPC_NNZ_P, Ax, OSQP_NULL, LMPC_NNZ_A);
  if (flag) return (int)flag;
  flag = osqp_update_rho(&lmpc_solver, rho);
  if (flag) return (int)flag;
  flag = osqp_warm_start(&lmpc_solver, x_warm, y_warm);
  if (flag) return (int)flag;
  flag = osqp_solve(&lmpc_solver);
  for (int i = 0; i < LMPC_N; ++i) x_out[i] = lmpc_solver.solution->x[i];
  for (int i = 0; i < LMPC_M; ++i) y_out[i] = lmpc_solver.solution->y[i];
  info[0] = lmpc_solver.info->status_val;
  info[1] = lmpc_solver.info->iter;
  return (int)flag;
}}
"""


def export_linear(lin, out: Path) -> dict:
    """Write the linear-MPC artifact into ``out`` (see the module docstring); returns the manifest."""
    out.mkdir(parents=True, exist_ok=True)
    nmpc = lin.nmpc
    lin.qp_data.save(str(out / "qp_data.casadi"))
    lin.qp_data.generate("qp_data.c", {"with_header": False})
    shutil.move("qp_data.c", out / "qp_data.c")
    data = lin.nominal_data()
    prob = lin.new_problem(data)
    osqp_dir = out / "osqp"
    if osqp_dir.exists():
        shutil.rmtree(osqp_dir)
    prob.codegen(str(osqp_dir), parameters="matrices", extension_name=None, force_rewrite=True, prefix="lmpc_")
    dims = {"n": data["q"].size, "m": data["l"].size, "nnz_p": data["P"].size, "nnz_a": data["A"].size}
    (out / "lmpc_wrapper.c").write_text(WRAPPER_C.format(**dims))
    sources = sorted((osqp_dir / "src").glob("*.c")) + [osqp_dir / "lmpc_workspace.c", out / "lmpc_wrapper.c", out / "qp_data.c"]
    compile_shared(sources, out / "liblinear_mpc.so", includes=[osqp_dir / "inc" / "public", osqp_dir / "inc" / "private", osqp_dir])
    manifest = {
        "kind": "linear",
        "mode": nmpc.mode,
        "horizon": nmpc.options.horizon,
        "dt": nmpc.options.dt,
        "osqp_settings": lin.settings.as_dict(),
        "rho_cold": lin.RHO_COLD,
        "dims": dims,
        **_layout(nmpc),
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    (out / "README.md").write_text(LINEAR_README.format(mode=nmpc.mode, **dims, **_layout(nmpc)))
    return manifest


def export_mpc(controller: str, out, horizon: int = 20, solver: str | None = None, params=None, overwrite: bool = False) -> dict:
    """Build the named controller's planner (nominal box) and export it into folder ``out``.

    ``out`` must be empty or new unless ``overwrite`` (then files of the same name are replaced)."""
    from controllers.centralised_mpc import DEFAULT_CENTRALISED_SOLVER
    from controllers.lf_mpc import DEFAULT_LEADER_SOLVER, nmpc_options
    from controllers.linear_mpc import LinearMPCSolver
    from controllers.model import TransportParams
    from controllers.nmpc import NMPCOptions, RigidTransportNMPC

    if controller not in CONTROLLERS:
        raise ValueError(f"unknown controller {controller!r}; valid: {list(CONTROLLERS)}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out must be a folder, got the file {str(out)!r}; pick a folder path")
    if out.is_dir() and any(out.iterdir()) and not overwrite:
        held = sorted(p.name for p in out.iterdir())
        raise ValueError(f"out must be an empty or new folder, got {str(out)!r} holding {len(held)} entries "
                         f"({', '.join(held[:4])}{' ...' if len(held) > 4 else ''}); pick another folder or pass "
                         f"overwrite=True (CLI: --overwrite)")
    params = params or TransportParams.from_physics()
    if controller == "linear_mpc":
        nmpc = RigidTransportNMPC("centralised", params, nmpc_options("sqpmethod", horizon, 0.1, None))
        return export_linear(LinearMPCSolver(nmpc), out)
    default = DEFAULT_LEADER_SOLVER if controller == "lf_mpc" else DEFAULT_CENTRALISED_SOLVER
    live = solver or default
    # osqp_sqp (controllers/sqp_osqp.py) is not a CasADi nlpsol: the artifact holds the NLP with the
    # live controller's retry solver (IPOPT), which solves the same NLP (to its own tolerance)
    artifact_solver = NMPCOptions().cold_retry_solver if live == "osqp_sqp" else live
    mode = {"lf_mpc": "leader", "centralised_mpc": "centralised"}[controller]  # which robots the NMPC plans
    nmpc = RigidTransportNMPC(mode, params, nmpc_options(artifact_solver, horizon, 0.1, None))
    return export_nmpc(nmpc, out, live_solver=live)


# ----- loading (casadi, numpy and ctypes only) ---------------------------------------------------
class ExportedNMPC:
    """An NMPC artifact: ``solve(p, w0) -> (twist0 [3], w [n_w], success)`` from the compiled library."""

    def __init__(self, folder: Path, manifest: dict):
        import casadi as ca

        self.manifest = manifest
        options = dict(manifest["options"])
        library = str(folder / "libnlp.so")
        if manifest["hess_lag_from_library"]:
            options["hess_lag"] = ca.external("nlp_hess_l", library)
        self.solver = ca.nlpsol("exported_nmpc", manifest["plugin"], library, options)
        self.bounds = {k: np.asarray(v) for k, v in manifest["bounds"].items()}
        self.policy = ca.Function.load(str(folder / "policy.casadi"))

    def solve(self, p, w0):
        sol = self.solver(x0=w0, p=p, **self.bounds)
        w = np.asarray(sol["x"]).ravel()
        success = bool(self.solver.stats()["success"]) and bool(np.all(np.isfinite(w)))
        return w[self.manifest["twist0_index"]], w, success


class ExportedLinearMPC:
    """A linear-MPC artifact: ``solve(p) -> (twist0 [3], w [n_w], success)`` (cold start)."""

    def __init__(self, folder: Path, manifest: dict):
        import casadi as ca

        self.manifest = manifest
        self.qp_data = ca.external("qp_data", str(folder / "liblinear_mpc.so"))
        self.lib = ctypes.CDLL(str(folder / "liblinear_mpc.so"))
        dbl = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        self.lib.lmpc_solve.argtypes = [dbl, dbl, dbl, dbl, dbl, ctypes.c_double, dbl, dbl, dbl, dbl,
                                        np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")]
        self.lib.lmpc_solve.restype = ctypes.c_int
        self.dims = manifest["dims"]

    def solve(self, p):
        out = self.qp_data(p)
        w_bar, px, q, ax, lo, hi, scale, _, _ = (np.asarray(v.nonzeros() if i in (1, 3) else v, dtype=np.float64).ravel() for i, v in enumerate(out))
        n, m = self.dims["n"], self.dims["m"]
        x, y, info = np.zeros(n), np.zeros(m), np.zeros(2, dtype=np.int32)
        flag = self.lib.lmpc_solve(px, ax, q, lo, hi, self.manifest["rho_cold"], np.zeros(n), np.zeros(m), x, y, info)
        w = w_bar + scale * x  # the QP is in the scaled step x = D^-1 dw
        success = flag == 0 and int(info[0]) == 1 and bool(np.all(np.isfinite(w)))
        return w[self.manifest["twist0_index"]], w, success


def load_artifact(folder):
    """Load an exported MPC artifact (either kind) from ``folder``."""
    folder = Path(folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    return (ExportedLinearMPC if manifest["kind"] == "linear" else ExportedNMPC)(folder, manifest)


def robot_commands(p, twist, manifest) -> np.ndarray:
    """Robot commands [k, 3] (u_i = J_i twist) from the parameter vector's Jacobians."""
    start = manifest["p"]["composite"][0]
    comp = manifest["composite"]
    rows = []
    for name in ("J_0", "J_1") if manifest["mode"] == "centralised" else ("J_0",):
        a, b = comp[name]
        rows.append(np.asarray(p[start + a : start + b]).reshape(3, 3) @ np.asarray(twist))
    return np.stack(rows)


NMPC_README = """# Exported {mode} NMPC ({plugin})

Rigid-contact NMPC of colf-mb (controllers/nmpc.py): plans the composite's twist command over the
horizon; robot i's command is u_i = J_i twist0 (leader mode: robot 0 only; the follower runs its own
force-feedback law).

## Files
- `policy.casadi`: `policy(p[{n_p}], w0[{n_w}]) -> (twist0[3], w[{n_w}])` (`casadi.Function.load`); the
  solver and its bounds inside.
- `nlp.c` (+ `hess_lag.c` for sqpmethod): the NLP's functions as generated C; `libnlp.so`: compiled.
  `casadi.nlpsol("s", manifest["plugin"], "libnlp.so", manifest["options"])` (for sqpmethod add
  `hess_lag=casadi.external("nlp_hess_l", "libnlp.so")`), called with `x0=w0, p=p` and
  `manifest["bounds"]` (lbx, ubx, lbg, ubg), gives the same solution.
- `manifest.json`: plugin, options, bounds, the layouts below.

## Inputs
p = [x_init (6): box x, y [m], yaw [rad], box twist in the box frame vx, vy [m/s], wz [rad/s];
composite (63): M, M^-1, J_0, J_1 (3x3 row-major each), wrench split (6x3), J_0^-T (3x3), from
Pinocchio; follower_dir (2): unit vector follower -> box centre in the follower frame; target (3):
x*, y* [m], theta* [rad]; twist_prev (3)]. Index ranges: {p}.
w0: initial guess [{n_w}] (cold start: every state node at x_init, zero twists and slacks).

## Outputs
twist0 (3) = w[{twist0_index}]: (vx, vy [m/s], wz [rad/s]) command of the composite, box frame.
Check the solver's `stats()["success"]` before using it; on failure fall back (previous plan
shifted, else zero), as controllers/base.py does. The artifact holds this one solver. The live
controller solves a cold problem (no warm start) that this solver does not converge on once more,
from the same w0, with `manifest["cold_retry"]` (solver, iteration limit; controllers/nmpc.py,
`cold_retry_solver`); that second solver is not exported. Where `manifest["live_solver"]` is
`osqp_sqp` (the leader's default: Gauss-Newton SQP with OSQP, controllers/sqp_osqp.py, not a
CasADi plugin), the live controller solves first with it and retries with this solver.
"""

LINEAR_README = """# Exported {mode} linear MPC (OSQP)

The NMPC's problem linearised about the current state (controllers/linear_mpc.py), as a sparse QP
in the scaled step x from w_bar (dw = D x, D a constant diagonal scaling; the constraint rows are
scaled by the constant E): min 1/2 x'P x + q'x s.t. l <= A x <= u; n = {n}, m = {m}. The data is
already equilibrated, so OSQP runs with scaling 0.

## Files
- `qp_data.casadi` / `qp_data.c`: `qp_data(p[{n_p}]) -> (w_bar[{n}], P, q, A, l, u, D[{n}], E[{m}])` (P upper
  triangular with {nnz_p} structural nonzeros, A with {nnz_a}, CSC order; D and E constant).
- `osqp/`: OSQP's generated C (matrices mode) of this QP.
- `lmpc_wrapper.c`: `int lmpc_solve(Px, Ax, q, l, u, rho, x_warm, y_warm, x_out, y_out, info)`:
  updates the generated problem, starts from (x_warm, y_warm) with step size rho, solves;
  info[0] = OSQP status (1 = solved), info[1] = iterations; returns 0 when no error.
- `liblinear_mpc.so`: `osqp/src/*.c`, the workspace, the wrapper and `qp_data.c` compiled
  (both `lmpc_solve` and the CasADi function `qp_data` are exported; load `qp_data` with
  `casadi.external("qp_data", "liblinear_mpc.so")`).
- `manifest.json`: sizes, OSQP settings, layouts.

## Inputs and outputs
p: as the NMPC's ({p}). Solution w = w_bar + D * x_out (elementwise); twist0 = w[{twist0_index}] (vx, vy [m/s],
wz [rad/s]) in the box frame; robot i's command u_i = J_i twist0. Use it only if info[0] == 1.
"""


def main(argv=None) -> int:  # pragma: no cover - convenience for `python -m controllers.export`
    argv = sys.argv[1:] if argv is None else argv
    export_mpc(argv[0], argv[1])
    return 0
