"""QP building blocks shared by the linear MPC and the leader's SQP solver (both OSQP).

OSQP's infinity, the build-time Ruiz equilibration of a KKT system, CasADi sparsity to scipy,
balanced reduction trees for generated code, scaled bounds, and a CasADi function evaluated into
preallocated numpy arrays. Used by :mod:`controllers.linear_mpc` and :mod:`controllers.sqp_osqp`.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import scipy.sparse as sp

OSQP_INF = 1e30
"""OSQP's infinity: bounds at or beyond it are treated as absent."""

SCALING_ITERATIONS = 10
"""Ruiz iterations of the build-time equilibration (OSQP's default number of scaling iterations)."""
_SCALING_MIN, _SCALING_MAX = 1e-4, 1e4  # OSQP's MIN_SCALING and MAX_SCALING


def ruiz_equilibration(P: sp.spmatrix, A: sp.spmatrix, iterations: int = SCALING_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """Diagonal scalings (D [n], E [m]) that equilibrate the KKT matrix [[P, A^T], [A, 0]] (P: upper
    triangle of the Hessian) by modified Ruiz iteration, the algorithm of OSQP's ``scale_data``:
    each pass divides every column of the KKT matrix by the square root of its infinity norm
    (norms below 1e-4 count as 1, above 1e4 as 1e4). No cost normalisation (c = 1)."""
    P = sp.csc_matrix(P)
    full = abs(P + sp.triu(P, 1).T).tocsc()
    A = abs(sp.csc_matrix(A))
    D, E = np.ones(P.shape[0]), np.ones(A.shape[0])

    def limited(norms):
        return np.minimum(np.where(norms < _SCALING_MIN, 1.0, norms), _SCALING_MAX)

    for _ in range(iterations):
        scaled_p = sp.diags(D) @ full @ sp.diags(D)
        scaled_a = sp.diags(E) @ A @ sp.diags(D)
        col = np.maximum(scaled_p.max(axis=0).toarray().ravel(), scaled_a.max(axis=0).toarray().ravel())
        row = scaled_a.max(axis=1).toarray().ravel()
        D = D / np.sqrt(limited(col))
        E = E / np.sqrt(limited(row))
    return D, E


def csc(sparsity: ca.Sparsity, values) -> sp.csc_matrix:
    """scipy CSC matrix with CasADi's structural sparsity (zeros kept as explicit entries)."""
    rows, cols = sparsity.size1(), sparsity.size2()
    indptr = np.array(sparsity.colind(), dtype=np.int64)
    indices = np.array(sparsity.row(), dtype=np.int64)
    return sp.csc_matrix((np.asarray(values, dtype=float).ravel(), indices, indptr), shape=(rows, cols))


def balanced_tree(terms: list, op):
    """``op`` reduced over ``terms`` (SX scalars) as a balanced binary tree: depth log2(n), so the
    compiled code's operations are independent of each other, not one chain of n."""
    terms = list(terms) or [ca.SX(0.0)]
    while len(terms) > 1:
        pairs = [op(terms[i], terms[i + 1]) for i in range(0, len(terms) - 1, 2)]
        terms = pairs + ([terms[-1]] if len(terms) % 2 else [])
    return terms[0]


def scaled_bound(scale: np.ndarray, expr, infinite: np.ndarray, inf: float):
    """E * expr where the bound is finite, the constant +-1e30 where it is infinite."""
    return ca.DM(np.where(infinite, 0.0, scale)) * expr + ca.DM(np.where(infinite, inf, 0.0))


class EvaluationBuffer:
    """A CasADi function (one input) evaluated into preallocated numpy arrays (CasADi's
    ``Function.buffer``): about 0.05 ms per call here instead of 0.3 ms through DM outputs and their
    conversion. The outputs are consecutive views of one array, ``flat``; the input is ``arg``."""

    def __init__(self, function: ca.Function):
        self.arg = np.zeros(function.nnz_in(0))  # the input, read by every evaluation
        sizes = [function.nnz_out(i) for i in range(function.n_out())]
        self.flat = np.zeros(sum(sizes))
        ends = np.cumsum(sizes)
        self._res = {name: self.flat[end - size : end] for name, size, end in zip(function.name_out(), sizes, ends)}
        self._buf, self._eval = function.buffer()
        self._buf.set_arg(0, memoryview(self.arg))
        for i, out in enumerate(self._res.values()):
            self._buf.set_res(i, memoryview(out))

    def __call__(self, p: np.ndarray) -> dict:
        self.arg[:] = np.ravel(p)
        return self.evaluate()

    def evaluate(self) -> dict:
        """The outputs at the current ``arg`` (views of ``flat``, valid until the next evaluation)."""
        self._eval()
        return self._res
