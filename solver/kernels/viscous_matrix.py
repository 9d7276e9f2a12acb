"""The matrix of the implicit (backward Euler) viscous step ``(I - dt L_nu) u = u*``.

``L_nu`` is the standard MPS Laplacian with the pairwise mean viscosity of
:func:`solver.kernels.operators.viscous_acceleration`: row ``i`` of a moving particle holds
``1 + dt c sum_j nu_ij w_ij`` on the diagonal and ``-dt c nu_ij w_ij`` for each moving
partner ``j`` (``c`` the Laplacian coefficient, ``nu_ij = (nu_i + nu_j)/2``, ``nu_i`` for a
partner without a viscosity of its own, :func:`solver.kernels.operators.pair_viscosity`). A partner that does not move (a wall) enters with
its known velocity: its term goes to the diagonal and, times that velocity, to the right-hand
side. The matrix is symmetric and diagonally dominant (an M-matrix), so conjugate gradients
solve it.

Optionally each pair weight is corrected by a per-particle tensor from the fourth moments of
the neighbourhood (:func:`laplacian_tensors`), which makes the Laplacian exact for quadratic
fields on an anisotropic arrangement (the standard one is exact on a lattice only); the
pair's weight takes the mean of its two rows' corrections, so the matrix stays symmetric.
"""
from __future__ import annotations

import math

import numpy as np

from numba import prange

from solver.kernels import jit, jit_exact, jit_exact_parallel, jit_inline, jit_serial, neighbour, pair_offset
from solver.kernels.operators import pair_viscosity
from solver.kernels.weight import weight

#: the 15 fourth moments ``sum w x^a y^b z^c / r^2`` (a + b + c = 4) of
#: :func:`fourth_moments`, in this order of exponents (a, b); c = 4 - a - b
_MOMENT_EXPONENTS = ((4, 0), (0, 4), (0, 0), (3, 1), (3, 0), (1, 3), (0, 3), (1, 0), (0, 1),
                     (2, 2), (2, 0), (0, 2), (2, 1), (1, 2), (1, 1))
#: index of the moment of exponents (a, b) in :data:`_MOMENT_EXPONENTS`, -1 where a + b > 4
MOMENT_INDEX = np.full((5, 5), -1, np.int64)
for _k, (_a, _b) in enumerate(_MOMENT_EXPONENTS):
    MOMENT_INDEX[_a, _b] = _k
#: the components of a symmetric tensor, as its (axis, axis) pairs: xx, yy, zz, xy, xz, yz
TENSOR_PAIRS = np.array([[0, 0], [1, 1], [2, 2], [0, 1], [0, 2], [1, 2]], np.int64)


@jit_exact_parallel
def fourth_moments(pos, n, table, count, re, partner, rows, moments, weight_sum, period=None):
    """Per particle ``i`` with ``rows[i]``: ``moments[i, k] = sum_j w_ij x^a y^b z^c / r^2``
    over the ``partner``s within ``re`` (``x, y, z`` the components of ``r_ij``, the
    exponents of :data:`_MOMENT_EXPONENTS` entry ``k``) and ``weight_sum[i] = sum_j w_ij``.
    Without fastmath: the tensor solved from them must not depend on how the sums were
    compiled."""
    for i in prange(n):
        if not rows[i]:
            continue
        s = 0.0
        m0 = m1 = m2 = m3 = m4 = m5 = m6 = m7 = m8 = m9 = m10 = m11 = m12 = m13 = m14 = 0.0
        for k in range(count[i]):
            j = neighbour(table, i, k)
            if not partner[j]:
                continue
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            if r2 <= 0.0 or r2 >= re * re:
                continue
            w = re / math.sqrt(r2) - 1.0
            s += w
            f = w / r2
            xx = dx * dx
            yy = dy * dy
            zz = dz * dz
            m0 += f * xx * xx
            m1 += f * yy * yy
            m2 += f * zz * zz
            m3 += f * xx * dx * dy
            m4 += f * xx * dx * dz
            m5 += f * dx * yy * dy
            m6 += f * yy * dy * dz
            m7 += f * dx * zz * dz
            m8 += f * dy * zz * dz
            m9 += f * xx * yy
            m10 += f * xx * zz
            m11 += f * yy * zz
            m12 += f * xx * dy * dz
            m13 += f * dx * yy * dz
            m14 += f * dx * dy * zz
        moments[i, 0] = m0
        moments[i, 1] = m1
        moments[i, 2] = m2
        moments[i, 3] = m3
        moments[i, 4] = m4
        moments[i, 5] = m5
        moments[i, 6] = m6
        moments[i, 7] = m7
        moments[i, 8] = m8
        moments[i, 9] = m9
        moments[i, 10] = m10
        moments[i, 11] = m11
        moments[i, 12] = m12
        moments[i, 13] = m13
        moments[i, 14] = m14
        weight_sum[i] = s


@jit_exact
def laplacian_tensors(moments, weight_sum, n, rows, full_density, target, dimension, tensor):
    """The correction ``A_i`` (symmetric; ``tensor[:, i]`` = xx, yy, zz, xy, xz, yz) of the
    Laplacian's pair weights, ``w_ij -> w_ij e_ij^T A_i e_ij`` (``e_ij`` the unit pair
    vector), such that ``sum_j w_ij (e^T A_i e) r_ij r_ij^T = target I``: with ``target =
    2 / c`` (``c`` the Laplacian coefficient) the Laplacian is then exact for every
    quadratic field's second derivatives on the particle's own arrangement, as the
    standard one is on a lattice, where ``A = I``. Solved from the fourth moments of
    :func:`fourth_moments` (3 unknowns in 2D, 6 in 3D, Gaussian elimination with partial
    pivoting). ``A = I`` (the standard Laplacian) at a particle without ``rows[i]``, with
    ``weight_sum`` below ``full_density`` (a free surface), or whose solution has an
    eigenvalue outside ``[0.5, 2]`` (a neighbourhood too sparse for the fourth moments to
    be trusted; inside, every pair weight stays positive and the matrix an M-matrix)."""
    m = 3 if dimension == 2 else 6
    slots = np.array([0, 1, 3]) if dimension == 2 else np.arange(6)
    k_mat = np.empty((6, 7))
    solution = np.empty(6)
    candidate = np.empty(6)
    # the fourth moment of each entry (component r's axes with component c's) and the
    # weight 2 of an off-diagonal component of A, which appears twice in e^T A e
    moment_of = np.empty((m, m), np.int64)
    multiplicity = np.empty(m)
    for r in range(m):
        a, b = TENSOR_PAIRS[slots[r]]
        for c in range(m):
            cc, d = TENSOR_PAIRS[slots[c]]
            ex = (a == 0) + (b == 0) + (cc == 0) + (d == 0)
            ey = (a == 1) + (b == 1) + (cc == 1) + (d == 1)
            moment_of[r, c] = MOMENT_INDEX[ex, ey]
        multiplicity[r] = 1.0 if a == b else 2.0
    for i in range(n):
        tensor[0, i] = 1.0
        tensor[1, i] = 1.0
        tensor[2, i] = 1.0
        tensor[3, i] = 0.0
        tensor[4, i] = 0.0
        tensor[5, i] = 0.0
        if not rows[i] or weight_sum[i] < full_density:
            continue
        for r in range(m):
            for c in range(m):
                k_mat[r, c] = moments[i, moment_of[r, c]] * multiplicity[c]
            k_mat[r, m] = target if r < dimension else 0.0  # the diagonal components come first
        singular = False
        for col in range(m):
            pivot = col
            for r in range(col + 1, m):
                if abs(k_mat[r, col]) > abs(k_mat[pivot, col]):
                    pivot = r
            if not abs(k_mat[pivot, col]) > 1e-12 * target:
                singular = True
                break
            if pivot != col:
                for c in range(m + 1):
                    t = k_mat[col, c]
                    k_mat[col, c] = k_mat[pivot, c]
                    k_mat[pivot, c] = t
            for r in range(col + 1, m):
                f = k_mat[r, col] / k_mat[col, col]
                for c in range(col, m + 1):
                    k_mat[r, c] -= f * k_mat[col, c]
        if singular:
            continue
        for r in range(m - 1, -1, -1):
            t = k_mat[r, m]
            for c in range(r + 1, m):
                t -= k_mat[r, c] * solution[c]
            solution[r] = t / k_mat[r, r]
        candidate[:] = 0.0
        candidate[2] = 1.0  # 2D: zz is not solved for
        for r in range(m):
            candidate[slots[r]] = solution[r]
        if _eigenvalues_within(candidate, 0.5, 2.0):
            for r in range(m):
                tensor[slots[r], i] = solution[r]


@jit_exact
def _eigenvalues_within(t, lo, hi):
    """Whether the symmetric tensor ``t`` (xx, yy, zz, xy, xz, yz) has every eigenvalue in
    ``(lo, hi)``: ``t - lo I`` and ``hi I - t`` positive definite (leading minors)."""
    for sign, shift in ((1.0, lo), (-1.0, hi)):
        a = sign * (t[0] - shift)
        b = sign * (t[1] - shift)
        c = sign * (t[2] - shift)
        d = sign * t[3]
        e = sign * t[4]
        f = sign * t[5]
        if not (a > 0.0 and a * b - d * d > 0.0 and a * (b * c - f * f) - d * (d * c - f * e) + e * (d * f - b * e) > 0.0):
            return False
    return True


@jit_inline
def pair_tensor_weight(tensor, i, dx, dy, dz, r2):
    """``e^T A_i e`` for the pair offset ``(dx, dy, dz)`` of squared length ``r2``."""
    return (tensor[0, i] * dx * dx + tensor[1, i] * dy * dy + tensor[2, i] * dz * dz
            + 2.0 * (tensor[3, i] * dx * dy + tensor[4, i] * dx * dz + tensor[5, i] * dy * dz)) / r2


@jit
def assemble(vel, wall_vel, nu, own_nu, pos, n, table, count, re, coefficient, dt, partner, row_of, indptr,
             row_end, indices, data, rhs, period=None, tensor=None):
    """Rows of ``I - dt L_nu`` for the particles with a row (row ``row_of[i] >= 0``) and the
    right-hand sides ``rhs`` (3, rows): ``u*`` plus the terms of the partners that do not
    move, at their velocity ``wall_vel``. Row ``r`` may take ``indptr[r + 1] - indptr[r]``
    entries (room for the diagonal and every listed neighbour, so that no counting pass is
    needed); it fills ``indptr[r]`` to ``row_end[r]`` (exclusive), the diagonal first.
    With ``tensor`` (:func:`laplacian_tensors`) each pair's weight is corrected by the mean
    of the two rows' ``e^T A e`` (so that the matrix stays symmetric), by ``e^T A_i e``
    alone for a partner without a row."""
    for i in prange(n):
        r_i = row_of[i]
        if r_i < 0:
            continue
        start = indptr[r_i]
        slot = start + 1
        diagonal = 1.0
        bx = vel[0, i]
        by = vel[1, i]
        bz = vel[2, i]
        nui = nu[i]
        for k in range(count[i]):
            j = neighbour(table, i, k)
            if not partner[j]:
                continue
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            if r2 <= 0.0 or r2 >= re * re:
                continue
            a = dt * coefficient * pair_viscosity(nui, nu[j], own_nu[j]) * weight(math.sqrt(r2), re)
            if tensor is not None:
                g = pair_tensor_weight(tensor, i, dx, dy, dz, r2)
                if row_of[j] >= 0:
                    g = 0.5 * (g + pair_tensor_weight(tensor, j, dx, dy, dz, r2))
                a *= g
            diagonal += a
            if row_of[j] >= 0:
                indices[slot] = row_of[j]
                data[slot] = -a
                slot += 1
            else:
                bx += a * wall_vel[0, j]
                by += a * wall_vel[1, j]
                bz += a * wall_vel[2, j]
        row_end[r_i] = slot
        indices[start] = r_i
        data[start] = diagonal
        rhs[0, r_i] = bx
        rhs[1, r_i] = by
        rhs[2, r_i] = bz


@jit_serial
def jacobi_cg(indptr, row_end, indices, data, b, x, components, rtol, max_iterations, r, z, p, ap, taken):
    """Conjugate gradients with the diagonal (Jacobi) preconditioner on ``A x_c = b_c`` for
    the first ``components`` rows of ``b`` and ``x`` (shape (3, m)), from the ``x`` given
    (overwritten), all in one compiled loop that reads the matrix once per iteration for
    every component; component ``c`` stops at ``|r_c| <= rtol |b_c|``. ``A``'s row ``i``
    holds ``indptr[i]`` to ``row_end[i]``, its diagonal first. ``taken[c]``: the
    iterations of component ``c`` (``max_iterations + 1`` when it did not converge).
    ``r, z, p, ap`` are work arrays of ``b``'s shape."""
    m = b.shape[1]
    target = np.zeros(3)
    rr = np.zeros(3)
    rz = np.zeros(3)
    pap = np.zeros(3)
    active = np.zeros(3, np.bool_)
    for c in range(components):
        bb = 0.0
        for i in range(m):
            bb += b[c, i] * b[c, i]
        target[c] = rtol * rtol * bb
        s = 0.0
        for i in range(m):
            t = b[c, i]
            for k in range(indptr[i], row_end[i]):
                t -= data[k] * x[c, indices[k]]
            r[c, i] = t
            s += t * t
        rr[c] = s
        taken[c] = 0
        if s > target[c]:
            active[c] = True
            q = 0.0
            for i in range(m):
                z[c, i] = r[c, i] / data[indptr[i]]  # the diagonal is each row's first entry
                p[c, i] = z[c, i]
                q += r[c, i] * z[c, i]
            rz[c] = q
    for iteration in range(1, max_iterations + 1):
        running = 0
        for c in range(components):
            if active[c]:
                running += 1
                pap[c] = 0.0
        if running == 0:
            return
        for i in range(m):
            for c in range(components):
                if active[c]:
                    t = 0.0
                    for k in range(indptr[i], row_end[i]):
                        t += data[k] * p[c, indices[k]]
                    ap[c, i] = t
                    pap[c] += p[c, i] * t
        for c in range(components):
            if not active[c]:
                continue
            if not pap[c] > 0.0:
                taken[c] = max_iterations + 1
                active[c] = False
                continue
            alpha = rz[c] / pap[c]
            s = 0.0
            for i in range(m):
                x[c, i] += alpha * p[c, i]
                r[c, i] -= alpha * ap[c, i]
                s += r[c, i] * r[c, i]
            if s <= target[c]:
                taken[c] = iteration
                active[c] = False
                continue
            q = 0.0
            for i in range(m):
                z[c, i] = r[c, i] / data[indptr[i]]
                q += r[c, i] * z[c, i]
            beta = q / rz[c]
            rz[c] = q
            for i in range(m):
                p[c, i] = z[c, i] + beta * p[c, i]
    for c in range(components):
        if active[c]:
            taken[c] = max_iterations + 1


@jit
def compact_rows(indptr, row_end, indices, data, out_indptr, out_indices, out_data):
    """The rows of a padded matrix (:func:`assemble`) as plain CSR: ``out_indptr`` (m + 1,
    holding the cumulative row lengths) given, ``out_indices``/``out_data`` filled."""
    for i in prange(row_end.size):
        start = out_indptr[i]
        for k in range(indptr[i], row_end[i]):
            out_indices[start + k - indptr[i]] = indices[k]
            out_data[start + k - indptr[i]] = data[k]


@jit_serial
def select_rows(is_fluid, is_moving, nu, n, count, row_of, selected, indptr):
    """The rows of the implicit step: the moving fluid particles. Fills ``row_of`` (n; -1
    for a particle without a row), ``selected`` (the particle of each row) and ``indptr``
    (each row's room: the diagonal and every listed neighbour, :func:`assemble`). Returns
    the number of rows and their largest viscosity (m^2/s)."""
    rows = 0
    largest = 0.0
    indptr[0] = 0
    for i in range(n):
        if is_fluid[i] and is_moving[i]:
            row_of[i] = rows
            selected[rows] = i
            indptr[rows + 1] = indptr[rows] + count[i] + 1
            if nu[i] > largest:
                largest = nu[i]
            rows += 1
        else:
            row_of[i] = -1
    return rows, largest


@jit_serial
def gather_rows(vel, gradient, rho, dt, selected, ids, increment, rows, held, before, guess):
    """Per row: ``held = -dt grad p / rho`` (0 without ``gradient``, an empty array) added to
    the particle's velocity, ``before`` the velocity then, and the solve's first guess
    ``before`` plus the particle's last increment (``increment[:, ids]``)."""
    with_gradient = gradient.shape[1] > 0
    for r in range(rows):
        i = selected[r]
        for c in range(3):
            h = -dt * gradient[c, i] / rho[i] if with_gradient else 0.0
            held[c, r] = h
            vel[c, i] += h
            before[c, r] = vel[c, i]
            guess[c, r] = vel[c, i] + increment[c, ids[r]]


@jit_serial
def scatter_rows(vel, pos, dt, selected, ids, rows, dimension, held, before, solution, increment):
    """The solve's result back to the particles: velocity ``solution - held``, positions
    moved by ``dt`` times the change, and the change kept per id for the next first guess."""
    for r in range(rows):
        i = selected[r]
        for c in range(dimension):
            change = solution[c, r] - before[c, r]
            increment[c, ids[r]] = change
            vel[c, i] = solution[c, r] - held[c, r]
            pos[c, i] += dt * change
