"""Linear solvers of the semi-implicit pressure Poisson equation (mode A).

Variants (``PressureSolver`` in the scene):
- ``bicgstab-ilu``: BiCGSTAB preconditioned by an incomplete LU factorisation (scipy
  ``spilu``), the report's "Bi-ICCGstab" (van der Vorst 1992; Saad 2003 ch. 10);
- ``bicgstab-amg``: BiCGSTAB preconditioned by one V-cycle of smoothed-aggregation
  algebraic multigrid (pyamg; Vanek, Mandel & Brezina 1996);
- ``cg-amg`` and ``cg`` (Jacobi): conjugate gradient, only for a symmetric matrix (the
  mean-density Laplacian); the iteration (:func:`conjugate_gradient`) and the AMG V-cycle
  (:func:`v_cycle`) are this module's, on Numba kernels, because scipy's ``cg`` and
  pyamg's ``solve`` call threaded BLAS for every dot product and norm, and OpenBLAS'
  threads made each iteration wait on a loaded machine.

Every solve is warm-started from the previous pressure and returns :class:`SolveStats`
(iterations, true relative residual ``|b - A x| / |b|``, set-up and solve seconds). A
preconditioner is reused for up to ``reuse_steps`` solves; when the caller passes the
stable particle id of every row, a preconditioner survives a renumbering of the same
particles (the neighbour search sorts them) by permuting the vectors it is applied to. A solve
whose true relative residual exceeds ``rtol`` raises :class:`PressureSolveError` naming
the step, the time and the residual.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from solver.kernels import ppe
from solver.scene import PressureSolver


class PressureSolveError(RuntimeError):
    """The pressure Poisson equation did not converge (the run stops)."""

    def __init__(self, solver: str, step: int, time_s: float, residual: float, iterations: int, rtol: float):
        super().__init__(
            f"pressure solve ({solver}) did not converge at step {step}, t = {time_s:.6g} s: relative "
            f"residual {residual:.3e} > rtol {rtol:.1e} after {iterations} iterations"
        )
        self.step = step
        self.time_s = time_s
        self.residual = residual
        self.iterations = iterations


@dataclass
class SolveStats:
    iterations: int
    residual: float  # true relative residual |b - A x| / |b|
    setup_s: float  # preconditioner set-up time of this solve (0 when reused)
    solve_s: float
    preconditioner_built: bool


class PressureSolverRunner:
    """Stateful solver: holds the preconditioner between steps."""

    def __init__(self, kind: PressureSolver, rtol: float = 1e-8, max_iterations: int = 500,
                 reuse_steps: int = 10):
        self.kind = kind
        self.rtol = rtol
        self.max_iterations = max_iterations
        self.reuse_steps = reuse_steps
        self._preconditioner = None
        self._uses = 0
        self._size = -1
        self._fresh_iterations = max_iterations
        self._ids: np.ndarray | None = None

    @property
    def symmetric_only(self) -> bool:
        return self.kind in (PressureSolver.CG, PressureSolver.CG_AMG)

    def invalidate(self) -> None:
        """Drop the preconditioner (rebuilt at the next solve)."""
        self._preconditioner = None

    def __getstate__(self) -> dict:
        """Pickled without its preconditioner (an operator over closures, which pickle
        cannot take): the next solve after loading builds a fresh one, as after
        :meth:`invalidate`."""
        state = self.__dict__.copy()
        state.update(_preconditioner=None, _uses=0, _ids=None)
        return state

    def _build(self, matrix: sp.csr_matrix):
        if self.kind is PressureSolver.AUTO:
            raise ValueError("resolve 'auto' first (solver.semi_implicit.resolved_solver)")
        if self.kind is PressureSolver.BICGSTAB_ILU:
            ilu = spla.spilu(matrix.tocsc(), drop_tol=1e-4, fill_factor=4.0)
            return spla.LinearOperator(matrix.shape, ilu.solve)
        if self.kind in (PressureSolver.BICGSTAB_AMG, PressureSolver.CG_AMG):
            import pyamg

            symmetry = "symmetric" if self.kind is PressureSolver.CG_AMG else "nonsymmetric"
            # pyamg's smoother estimates the spectral radius from a random start vector of
            # numpy's global generator: without a fixed seed two runs of one scene build
            # different hierarchies and drift apart (docs/solver.md, "Facts behind the
            # code"); seeded here, the caller's generator state restored
            saved = np.random.get_state()
            np.random.seed(20240901)
            try:
                # a copy: the hierarchy keeps its fine matrix, and the caller reuses its CSR buffers
                ml = pyamg.smoothed_aggregation_solver(matrix.copy(), symmetry=symmetry, max_coarse=500,
                                                       coarse_solver="splu")  # no dense (threaded BLAS) pinv
            finally:
                np.random.set_state(saved)
            if self.kind is PressureSolver.CG_AMG:
                return spla.LinearOperator(matrix.shape, lambda v: v_cycle(ml, np.asarray(v, dtype=float).reshape(-1)),
                                           dtype=float)
            return ml.aspreconditioner(cycle="V")
        inverse_diagonal = 1.0 / matrix.diagonal()
        return spla.LinearOperator(matrix.shape, lambda v: inverse_diagonal * np.asarray(v).reshape(-1), dtype=float)

    def _reordered(self, ids: np.ndarray | None):
        """The held preconditioner for unknowns renumbered since it was built: with
        ``ids`` the stable particle id of each row, ``M_new v = P M_old P^T v``; None
        when the rows are not the same particles."""
        if ids is None or self._ids is None:
            return self._preconditioner if ids is None and self._ids is None else None
        if ids.shape == self._ids.shape and np.array_equal(ids, self._ids):
            return self._preconditioner
        if ids.shape != self._ids.shape:
            return None
        lookup = np.full(int(max(ids.max(), self._ids.max())) + 1, -1, np.int64)
        lookup[self._ids] = np.arange(self._ids.size)
        old_slot = lookup[ids]  # row r of the new matrix is row old_slot[r] of the old one
        if (old_slot < 0).any():
            return None
        held = self._preconditioner
        shape = (ids.size, ids.size)

        def apply(v):
            v = np.asarray(v).reshape(-1)
            old = np.empty_like(v)
            old[old_slot] = v
            return held.matvec(old)[old_slot]

        return spla.LinearOperator(shape, apply)

    def solve(self, matrix: sp.csr_matrix, rhs: np.ndarray, x0: np.ndarray, step: int = 0,
              time_s: float = 0.0, ids: np.ndarray | None = None) -> tuple[np.ndarray, SolveStats]:
        """Solve ``matrix x = rhs`` from ``x0``. ``ids`` (stable particle id per row) lets a
        preconditioner survive a renumbering of the same particles."""
        norm_b = float(np.sqrt(ppe.dot(rhs, rhs)))
        if norm_b == 0.0:
            return np.zeros_like(rhs), SolveStats(0, 0.0, 0.0, 0.0, False)
        setup = 0.0
        built = False
        current = None
        if self._preconditioner is not None and self._uses < self.reuse_steps and self._size == matrix.shape[0]:
            current = self._reordered(ids)
        if current is None:
            t0 = time.perf_counter()
            self._preconditioner = current = self._build(matrix)
            self._ids = None if ids is None else ids.copy()
            setup += time.perf_counter() - t0
            self._uses = 0
            self._size = matrix.shape[0]
            built = True
        self._uses += 1
        iterations = 0
        # a reused preconditioner gets a few times the iterations of its fresh solve, then
        # it is rebuilt (BiCGSTAB with a stale one may stall or break down)
        budget = self.max_iterations if built else min(self.max_iterations, 4 * self._fresh_iterations + 10)
        t1 = time.perf_counter()
        x, iterations = self._run(matrix, rhs, x0, budget, current)
        residual = true_residual(matrix, x, rhs) / norm_b
        solve = time.perf_counter() - t1
        # a reused preconditioner that no longer helps (BiCGSTAB may even break down):
        # rebuild it for this matrix and solve again from the warm start
        if not (residual <= self.rtol) and not built:  # (NaN included)
            t0 = time.perf_counter()
            self._preconditioner = self._build(matrix)
            self._ids = None if ids is None else ids.copy()
            setup += time.perf_counter() - t0
            self._uses = 1
            built = True
            t1 = time.perf_counter()
            x, more = self._run(matrix, rhs, x0, self.max_iterations, self._preconditioner)
            iterations += more
            residual = true_residual(matrix, x, rhs) / norm_b
            solve += time.perf_counter() - t1
        if built:
            self._fresh_iterations = iterations  # (after a failed reuse: both attempts, counted in full)
        if not np.isfinite(residual) or residual > self.rtol * 1.01:
            raise PressureSolveError(self.kind.value, step, time_s, residual, iterations, self.rtol)
        return x, SolveStats(iterations, residual, setup, solve, built)

    def _run(self, matrix, rhs, x0, budget, preconditioner) -> tuple[np.ndarray, int]:
        """One solve attempt from ``x0``: (solution, iterations)."""
        if self.symmetric_only:
            return conjugate_gradient(matrix, rhs, x0, self.rtol, budget, preconditioner.matvec)
        counter = [0]

        def count(_):
            counter[0] += 1

        x, _ = spla.bicgstab(matrix, rhs, x0=x0, rtol=self.rtol, atol=0.0, maxiter=budget, M=preconditioner,
                             callback=count)
        return x, counter[0]


def conjugate_gradient(matrix: sp.csr_matrix, rhs: np.ndarray, x0: np.ndarray, rtol: float, max_iterations: int,
                       precondition) -> tuple[np.ndarray, int]:
    """Preconditioned conjugate gradient (Saad 2003, alg. 9.1) on Numba kernels
    (:mod:`solver.kernels.ppe`): stops when the recursive residual is at most
    ``rtol |b|`` or after ``max_iterations``; returns ``(x, iterations)``. Same stopping
    rule as scipy's ``cg``, without its BLAS dot products (whose threads slowed every
    iteration on a loaded machine)."""
    indptr, indices, data = matrix.indptr, matrix.indices, matrix.data
    x = np.array(x0, dtype=float, copy=True)
    r = np.empty_like(x)
    ap = np.empty_like(x)
    target = (rtol * float(np.sqrt(ppe.dot(rhs, rhs)))) ** 2
    rr = ppe.residual(indptr, indices, data, x, rhs, r)
    if rr <= target:
        return x, 0
    z = precondition(r)
    p = np.array(z, dtype=float, copy=True)
    rz = ppe.dot(r, z)
    for iteration in range(1, max_iterations + 1):
        ppe.csr_matvec(indptr, indices, data, p, ap)
        pap = ppe.dot(p, ap)
        if not pap > 0.0:  # breakdown (or NaN): the caller's true residual decides
            return x, iteration
        alpha = rz / pap
        rr = ppe.cg_update(x, r, p, ap, alpha)
        if rr <= target or not np.isfinite(rr):
            return x, iteration
        z = precondition(r)
        rz_new = ppe.dot(r, z)
        ppe.cg_direction(p, z, rz_new / rz)
        rz = rz_new
    return x, max_iterations


def true_residual(matrix: sp.csr_matrix, x: np.ndarray, rhs: np.ndarray) -> float:
    """``|b - A x|`` (Numba, no BLAS)."""
    out = np.empty_like(rhs)
    return float(np.sqrt(ppe.residual(matrix.indptr, matrix.indices, matrix.data, x, rhs, out)))


def v_cycle(ml, b: np.ndarray) -> np.ndarray:
    """One V-cycle of a pyamg hierarchy from a zero guess (pyamg's own cycle, without
    the residual norms of its ``solve``, which call threaded BLAS)."""
    levels = ml.levels
    xs, bs = [], [b]
    for level in levels[:-1]:
        x = np.zeros_like(bs[-1])
        level.presmoother(level.A, x, bs[-1])
        xs.append(x)
        bs.append(level.R @ (bs[-1] - level.A @ x))
    coarse = np.asarray(ml.coarse_solver(levels[-1].A, bs[-1])).reshape(-1)
    for depth in range(len(levels) - 2, -1, -1):
        level = levels[depth]
        x = xs[depth]
        x += level.P @ coarse
        level.postsmoother(level.A, x, bs[depth])
        coarse = x
    return coarse


def is_symmetric(matrix: sp.csr_matrix, rtol: float = 1e-12) -> bool:
    """Whether ``matrix`` equals its transpose to ``rtol`` of its largest entry."""
    difference = abs(matrix - matrix.T)
    return difference.nnz == 0 or difference.max() <= rtol * abs(matrix).max()
