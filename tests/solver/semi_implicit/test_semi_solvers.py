"""Pressure solvers of mode A (solver/pressure_solvers.py): every variant solves an MPS
PPE matrix to its tolerance (true relative residual), warm starts cut the iterations,
CG agrees with BiCGSTAB on the symmetric matrix, and a solve that cannot converge raises
an error naming the step, the time and the residual."""
import pickle

import numpy as np
import pytest

from helpers import assert_close, lattice
from solver.pressure_solvers import PressureSolveError, PressureSolverRunner, is_symmetric
from solver.scene import PressureSolver
from test_semi_ppe import _assemble
from solver.kernels import ppe


def _system(variant=ppe.PPE_MEAN_DENSITY, cells=24):
    pos = lattice(2, 0.01, cells, jitter=0.05, seed=2)
    n = pos.shape[1]
    rng = np.random.default_rng(5)
    vel = np.vstack([rng.normal(scale=0.1, size=(2, n)), np.zeros(n)])
    rho = np.where(pos[1] < 0.1, 2650.0, 1000.0)
    dirichlet = pos[1] > (cells - 1.5) * 0.01  # top row: free surface
    matrix, rhs, _ = _assemble(pos, rho, vel=vel, dirichlet=dirichlet, c=2.0, variant=variant, scale=50.0)
    return matrix, rhs


@pytest.mark.parametrize("kind", [k for k in PressureSolver if k is not PressureSolver.AUTO])
def test_every_solver_meets_its_tolerance(kind):
    matrix, rhs = _system()
    assert is_symmetric(matrix)
    runner = PressureSolverRunner(kind, rtol=1e-8, max_iterations=2000)
    x, stats = runner.solve(matrix, rhs, np.zeros_like(rhs))
    residual = np.linalg.norm(rhs - matrix @ x) / np.linalg.norm(rhs)
    assert residual <= 1.01e-8
    assert_close(stats.residual, residual, rtol=1e-6, what="reported residual")
    exact = np.linalg.solve(matrix.toarray(), rhs)
    assert_close(x, exact, rtol=0.0, atol=1e-6 * np.abs(exact).max(), what=f"{kind.value} solution")
    # warm start from the solution: (almost) no work
    _, warm = runner.solve(matrix, rhs, x)
    assert warm.iterations <= 1 and not warm.preconditioner_built


@pytest.mark.parametrize("kind", [PressureSolver.BICGSTAB_ILU, PressureSolver.BICGSTAB_AMG])
def test_bicgstab_solves_the_non_symmetric_report_matrix(kind):
    matrix, rhs = _system(variant=ppe.PPE_REPORT)
    assert not is_symmetric(matrix)
    x, stats = PressureSolverRunner(kind, rtol=1e-8).solve(matrix, rhs, np.zeros_like(rhs))
    assert stats.residual <= 1.01e-8 and stats.iterations > 0


def test_non_convergence_raises_naming_step_time_and_residual():
    matrix, rhs = _system()
    runner = PressureSolverRunner(PressureSolver.CG, rtol=1e-12, max_iterations=2)
    with pytest.raises(PressureSolveError, match=r"step 17, t = 0\.25 s: relative residual [0-9.e+-]+ > rtol") as info:
        runner.solve(matrix, rhs, np.zeros_like(rhs), step=17, time_s=0.25)
    assert info.value.step == 17 and info.value.residual > 1e-12


@pytest.mark.parametrize("kind", [PressureSolver.BICGSTAB_ILU, PressureSolver.BICGSTAB_AMG])
def test_preconditioner_follows_a_renumbering_of_the_same_particles(kind):
    matrix, rhs = _system()
    n = matrix.shape[0]
    ids = np.arange(n) * 3 + 7
    runner = PressureSolverRunner(kind, rtol=1e-8)
    x, first = runner.solve(matrix, rhs, np.zeros(n), ids=ids)
    order = np.random.default_rng(1).permutation(n)  # new row r holds old row order[r]
    permuted = matrix[order][:, order]
    y, second = runner.solve(permuted.tocsr(), rhs[order], np.zeros(n), ids=ids[order])
    assert first.preconditioner_built and not second.preconditioner_built
    assert second.iterations <= first.iterations + 1
    assert_close(y, x[order], rtol=0.0, atol=1e-6 * np.abs(x).max(), what="solution after renumbering")
    # other particles: the preconditioner is rebuilt
    _, third = runner.solve(permuted.tocsr(), rhs[order], np.zeros(n), ids=ids[order] + 1)
    assert third.preconditioner_built


@pytest.mark.parametrize("kind", [k for k in PressureSolver if k is not PressureSolver.AUTO])
def test_a_runner_pickled_after_a_solve_solves_as_a_fresh_one(kind):
    """A runner holding a preconditioner pickles (a paused integrator can be saved) and,
    loaded, solves to the bit as the runner does once its preconditioner is dropped."""
    matrix, rhs = _system()
    runner = PressureSolverRunner(kind, rtol=1e-8, max_iterations=2000)
    runner.solve(matrix, rhs, np.zeros_like(rhs))
    loaded = pickle.loads(pickle.dumps(runner))
    runner.invalidate()
    start = 0.5 * np.linalg.solve(matrix.toarray(), rhs)
    x_loaded, stats_loaded = loaded.solve(matrix, rhs, start.copy())
    x_kept, stats_kept = runner.solve(matrix, rhs, start.copy())
    assert stats_loaded.preconditioner_built and stats_loaded.iterations == stats_kept.iterations
    assert np.array_equal(x_loaded, x_kept)
