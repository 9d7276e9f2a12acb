"""Cell-linked-list neighbour search (cell size >= search radius), O(N) per build.

The build sorts particles by cell (a counting sort), which the state applies to all its
arrays so that neighbours are close in memory; the Verlet table then lists, for every
particle that needs one, all particles within the list radius (``re`` plus a skin), so
that it can be reused until any particle has moved half the skin.
"""
from __future__ import annotations

import numpy as np
from numba import prange

from solver.kernels import jit, jit_exact_parallel, jit_serial, minimum_image, neighbour, pair_offset


@jit
def cell_index(pos, n, origin, inv_cell, ncell, cell_of):
    """``cell_of[i]``: the flat index of the cell holding particle ``i`` (``0..n-1``),
    clamped to the grid; parallel over particles."""
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    for i in prange(n):
        ix = int((pos[0, i] - origin[0]) * inv_cell[0])
        iy = int((pos[1, i] - origin[1]) * inv_cell[1])
        iz = int((pos[2, i] - origin[2]) * inv_cell[2])
        ix = min(max(ix, 0), nx - 1)
        iy = min(max(iy, 0), ny - 1)
        iz = min(max(iz, 0), nz - 1)
        cell_of[i] = (iz * ny + iy) * nx + ix


@jit_serial
def _counting_sort(cell_of, n, n_cells, order, cell_start):
    cell_start[:] = 0
    for i in range(n):
        cell_start[cell_of[i] + 1] += 1
    for c in range(n_cells):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1


def cell_sort(pos, n, origin, inv_cell, ncell, cell_of, order, cell_start):
    """Counting sort of particles ``0..n-1`` by cell (``inv_cell``: 1/cell size per axis).

    Writes ``cell_of[i]`` (flat cell index), ``order`` (particle indices sorted by cell,
    stable) and ``cell_start`` (length ``ncell.prod() + 1``; the particles of cell ``c``
    are ``order[cell_start[c]:cell_start[c + 1]]``). The cell indices are computed in
    parallel, the counting and the stable fill serially.
    """
    cell_index(pos, n, origin, inv_cell, ncell, cell_of)
    _counting_sort(cell_of, n, int(ncell[0] * ncell[1] * ncell[2]), order, cell_start)


@jit_serial
def _cell_range(i, n_cells, periodic):
    """Neighbour cells ``i-1..i+1`` along one axis: first index and count, wrapping on a
    periodic axis (which has at least 3 cells, so no cell is visited twice)."""
    if periodic:
        return i - 1, 3
    lo = max(i - 1, 0)
    return lo, min(i + 2, n_cells) - lo


@jit
def build_verlet(pos, n, needs, origin, inv_cell, ncell, cell_start, radius, table, count, period=None, reset=True,
                 partner=None, partner_prefix=None):
    """Neighbour table of particles whose ``needs[i]`` is true, from cells sorted by
    :func:`cell_sort` *after* the particles themselves were put in that order (so the
    particles of cell ``c`` are ``cell_start[c]..cell_start[c+1]-1``). With ``period``
    (m per axis, 0 = not periodic) cells wrap on periodic axes and distances are minimum
    images; without it each row's neighbours are in ascending order.

    ``reset = False`` leaves the rows of the other particles as they are (a second pass
    over more particles), instead of emptying them; with ``partner`` a row lists only the
    particles ``j`` with ``partner[j]``. ``partner_prefix`` (``n + 1``: the number of
    partners among the sorted particles before each index) lets a run of cells without a
    partner be skipped whole; the rows are the same.

    Returns the largest neighbour count seen; if it exceeds ``table.shape[1]`` the table
    overflowed (entries past the width were dropped) and the caller must rebuild wider.
    Entries past a row's count hold candidates that were not neighbours.
    """
    nx, ny, nz = ncell[0], ncell[1], ncell[2]
    width = table.shape[1]
    r2max = radius * radius
    last = width - 1
    worst = 0
    px = False
    py = False
    pz = False
    if period is not None:
        px = period[0] > 0.0
        py = period[1] > 0.0
        pz = period[2] > 0.0
    # the rows to build, listed first so that the threads share them evenly (a mask's
    # set entries can all lie in one part of the index range: the walls near the flow
    # sit in the bottom cells, which the sort puts first)
    rows = np.empty(n, np.int64)
    n_rows = 0
    for i in range(n):
        if needs[i]:
            rows[n_rows] = i
            n_rows += 1
        elif reset:
            count[i] = 0
    for t in prange(n_rows):
        i = rows[t]
        ix = min(max(int((pos[0, i] - origin[0]) * inv_cell[0]), 0), nx - 1)
        iy = min(max(int((pos[1, i] - origin[1]) * inv_cell[1]), 0), ny - 1)
        iz = min(max(int((pos[2, i] - origin[2]) * inv_cell[2]), 0), nz - 1)
        z0, z_count = _cell_range(iz, nz, pz)
        y0, y_count = _cell_range(iy, ny, py)
        x0, x_count = _cell_range(ix, nx, px)
        own = np.uint64(i)
        k = 0
        for a in range(z_count):
            cz = (z0 + a) % nz
            for b in range(y_count):
                cy = (y0 + b) % ny
                row = (cz * ny + cy) * nx
                # a non-periodic x range is contiguous in memory: one run of particles
                runs = x_count if px else 1
                for c in range(runs):
                    if px:
                        cx = (x0 + c) % nx
                        start = cell_start[row + cx]
                        stop = cell_start[row + cx + 1]
                    else:
                        start = cell_start[row + x0]
                        stop = cell_start[row + x0 + x_count]
                    if partner_prefix is not None and partner_prefix[stop] == partner_prefix[start]:
                        continue
                    # without a branch on the distance (taken or not at random, its
                    # mispredictions cost more than the test): every candidate is
                    # written at the row's next free entry, which only a hit advances
                    # (past the width: the last entry, the overflow the caller sees)
                    # unsigned candidate indices: no negative-index wrap at each access
                    for j in range(np.uint64(start), np.uint64(stop)):
                        dx, dy, dz, r2 = pair_offset(pos, i, j, period)
                        hit = (r2 <= r2max) & (j != own)
                        if partner is not None:
                            hit = hit & (partner[j] != 0)
                        table[i, min(k, last)] = j
                        k += 1 if hit else 0
        count[i] = k
        worst = max(worst, k)  # a max reduction (an if-assignment would not be one in prange)
    return worst


@jit_exact_parallel
def largest_displacement_sq(pos, reference, n, period):
    """The largest ``|r_i - r_ref,i|^2`` (m^2) over particles ``0..n-1``, minimum image on
    the axes with ``period > 0``; NaN if any is NaN. The same bits as the numpy expression
    ``((d * d).sum(axis=0)).max()``: each ``d2`` in exact arithmetic in that order, without
    fastmath; the largest of them (and the count of NaNs) as parallel reductions, which
    do not depend on the order."""
    largest = 0.0
    nans = 0
    for i in prange(n):
        dx = minimum_image(pos[0, i] - reference[0, i], period[0])
        dy = minimum_image(pos[1, i] - reference[1, i], period[1])
        dz = minimum_image(pos[2, i] - reference[2, i], period[2])
        d2 = dx * dx + dy * dy + dz * dz
        nans += d2 != d2
        largest = max(largest, d2)
    if nans > 0:
        return np.nan
    return largest


@jit
def gather_in_place(values, order, n, scratch):
    """Reorder the first ``n`` entries of a 1D array: ``values[s] = values[order[s]]`` (as
    before), through ``scratch`` (at least ``n`` long, same dtype); parallel over ``s``."""
    for s in prange(n):
        scratch[s] = values[order[s]]
    for s in prange(n):
        values[s] = scratch[s]


@jit
def gather_rows_in_place(values, order, n, scratch):
    """The same for each row of a 2D ``(components, capacity)`` array."""
    for a in range(values.shape[0]):
        for s in prange(n):
            scratch[s] = values[a, order[s]]
        for s in prange(n):
            values[a, s] = scratch[s]


@jit
def mark_listed(n, rows, table, count, candidates, out):
    """``out[j] = 1`` for every candidate ``j`` listed in the row of a particle with
    ``rows[i]``, else 0. Parallel over rows: the rows that list the same candidate all
    write the same 1 to it, so the result does not depend on their order."""
    for j in prange(n):
        out[j] = 0
    for i in prange(n):
        if rows[i]:
            for k in range(count[i]):
                m = neighbour(table, i, k)
                if candidates[m]:
                    out[m] = 1


def grid_for(pos: np.ndarray, n: int, cell_size: float, dimension: int,
             period: np.ndarray | None = None, period_origin: np.ndarray | None = None):
    """Origin, inverse cell size per axis and cell counts covering particles ``0..n-1``.

    On a periodic axis (``period[axis] > 0``) the grid spans exactly one period from
    ``period_origin[axis]`` with cells at least ``cell_size`` wide.
    """
    lo = pos[:, :n].min(axis=1) - 1e-9
    hi = pos[:, :n].max(axis=1) + 1e-9
    ncell = np.maximum(np.ceil((hi - lo) / cell_size).astype(np.int64), 1)
    inv_cell = np.full(3, 1.0 / cell_size)
    if period is not None:
        for axis in np.nonzero(period > 0.0)[0]:
            cells = int(np.floor(period[axis] / cell_size * (1.0 + 1e-12)))
            if cells < 3:
                raise ValueError(
                    f"periodic length {period[axis]} m along axis {axis} holds {cells} neighbour "
                    f"cells of {cell_size} m; at least 3 are needed (period >= 3 (re + skin))")
            lo[axis] = period_origin[axis]
            ncell[axis] = cells
            inv_cell[axis] = cells / period[axis]
    if dimension == 2:
        ncell[2] = 1
    total = int(np.prod(ncell))
    if total > 200_000_000:
        raise MemoryError(
            f"neighbour grid of {total} cells (cell size {cell_size} m over extent "
            f"{(hi - lo).tolist()} m) is too large: particles spread too far; check the domain bounds"
        )
    return lo.astype(np.float64), inv_cell, ncell


def brute_force_neighbours(pos: np.ndarray, n: int, radius: float) -> list[set[int]]:
    """Reference all-pairs answer (tests only)."""
    p = pos[:, :n].T
    d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(-1)
    np.fill_diagonal(d2, np.inf)
    return [set(np.nonzero(row <= radius * radius)[0].tolist()) for row in d2]
