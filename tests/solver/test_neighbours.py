"""Cell-list Verlet neighbour lists against the exact all-pairs answer."""
import numpy as np
import pytest

from helpers import lattice
from solver.kernels.neighbours import brute_force_neighbours, build_verlet, cell_sort, grid_for


def _build(pos, radius, dimension, width=256, period=None):
    n = pos.shape[1]
    origin, inv_cell, ncell = grid_for(pos, n, radius, dimension, period, np.zeros(3))
    cell_of = np.empty(n, np.int64)
    order = np.empty(n, np.int64)
    cell_start = np.zeros(int(np.prod(ncell)) + 1, np.int64)
    cell_sort(pos, n, origin, inv_cell, ncell, cell_of, order, cell_start)
    sorted_pos = np.ascontiguousarray(pos[:, order])
    table = np.zeros((n, width), np.int32)
    count = np.zeros(n, np.int32)
    needs = np.ones(n, np.uint8)
    worst = build_verlet(sorted_pos, n, needs, origin, inv_cell, ncell, cell_start, radius, table, count, period)
    lists = [set(order[table[i, : count[i]]].tolist()) for i in range(n)]
    assert all(len(lists[i]) == min(count[i], width) for i in range(n)), "a neighbour is listed twice"
    result = [set() for _ in range(n)]
    for s, original in enumerate(order):
        result[original] = lists[s]
    return result, worst, cell_start, order


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("seed", [0, 1])
def test_random_sets_match_brute_force(dimension, seed):
    rng = np.random.default_rng(seed)
    n = 400 if dimension == 2 else 700
    pos = np.zeros((3, n))
    pos[:dimension] = rng.uniform(0.0, 1.0, (dimension, n))
    radius = 0.13
    got, _, _, _ = _build(pos, radius, dimension)
    assert got == brute_force_neighbours(pos, n, radius)


@pytest.mark.parametrize("dimension", [2, 3])
def test_rows_of_partners_only_skip_cells_without_one_and_stay_the_same(dimension):
    """With ``partner`` a row lists partners only; with ``partner_prefix`` the runs of cells
    without a partner are skipped, and every row is the same, entry by entry."""
    rng = np.random.default_rng(3)
    n = 500 if dimension == 2 else 900
    pos = np.zeros((3, n))
    pos[:dimension] = rng.uniform(0.0, 1.0, (dimension, n))
    radius = 0.11
    origin, inv_cell, ncell = grid_for(pos, n, radius, dimension)
    cell_of, order = np.empty(n, np.int64), np.empty(n, np.int64)
    cell_start = np.zeros(int(np.prod(ncell)) + 1, np.int64)
    cell_sort(pos, n, origin, inv_cell, ncell, cell_of, order, cell_start)
    pos = np.ascontiguousarray(pos[:, order])
    partner = (pos[dimension - 1] > 0.6).astype(np.uint8)  # a layer of partners: many cells without one
    prefix = np.zeros(n + 1, np.int64)
    np.cumsum(partner, out=prefix[1:])
    needs = np.ones(n, np.uint8)
    rows = []
    for extra in ((partner,), (partner, prefix)):
        table, count = np.zeros((n, 256), np.int32), np.zeros(n, np.int32)
        build_verlet(pos, n, needs, origin, inv_cell, ncell, cell_start, radius, table, count, None, True, *extra)
        rows.append([table[i, : count[i]].tolist() for i in range(n)])
    assert rows[0] == rows[1]
    every = brute_force_neighbours(pos, n, radius)
    assert [set(r) for r in rows[1]] == [{j for j in every[i] if partner[j]} for i in range(n)]


def _brute_force_periodic(pos, radius, period):
    d = pos[:, None, :] - pos[:, :, None]  # d[:, i, j] = r_j - r_i
    for axis in np.nonzero(period)[0]:
        d[axis] -= period[axis] * np.rint(d[axis] / period[axis])
    d2 = (d * d).sum(0)
    np.fill_diagonal(d2, np.inf)
    return [set(np.nonzero(row <= radius * radius)[0].tolist()) for row in d2]


@pytest.mark.parametrize("dimension,periodic_axes", [(2, (0,)), (3, (0,)), (3, (0, 1))])
@pytest.mark.parametrize("length", [0.39, 0.5])  # 3 cells of 0.13 m exactly, and 3 cells of 0.167 m
def test_periodic_sets_match_minimum_image_brute_force(dimension, periodic_axes, length):
    """Across a periodic axis the cells wrap and the distance is the minimum image; pairs
    that are close only through the boundary are found, none is listed twice."""
    rng = np.random.default_rng(3)
    n = 300 if dimension == 2 else 600
    pos = np.zeros((3, n))
    pos[:dimension] = rng.uniform(0.0, 1.0, (dimension, n))
    period = np.zeros(3)
    for axis in periodic_axes:
        period[axis] = length
        pos[axis] *= length
    radius = 0.13
    got, _, _, _ = _build(pos, radius, dimension, period=period)
    expected = _brute_force_periodic(pos, radius, period)
    assert got == expected
    across = sum(1 for i, s in enumerate(got) for j in s
                 if any(abs(pos[a, i] - pos[a, j]) > radius for a in periodic_axes))
    assert across > 0  # the test does exercise pairs through the boundary


def test_periodic_axis_needs_three_cells():
    pos = np.random.default_rng(0).uniform(0.0, 0.3, (3, 50))
    with pytest.raises(ValueError, match="at least 3"):
        grid_for(pos, 50, 0.13, 3, np.array([0.3, 0.0, 0.0]), np.zeros(3))


@pytest.mark.parametrize("dimension", [2, 3])
def test_particles_on_cell_borders(dimension):
    """A lattice whose spacing divides the cell size puts particles exactly on cell
    borders and pairs at exactly the search radius (included: r <= radius)."""
    d0 = 0.125  # exact in binary, so pair distances of exactly 2 d0 are exact
    pos = lattice(dimension, d0, 7 if dimension == 3 else 12)
    radius = 2 * d0  # cell size 2 d0: every other lattice plane lies on a cell border
    got, _, _, _ = _build(pos, radius, dimension)
    expected = brute_force_neighbours(pos, pos.shape[1], radius)
    assert got == expected
    # an interior particle has its full lattice neighbourhood, including r = radius exactly
    full = 12 if dimension == 2 else 32
    assert max(len(s) for s in got) == full


def test_cell_sort_groups_particles_by_cell():
    rng = np.random.default_rng(3)
    pos = np.zeros((3, 300))
    pos[:2] = rng.uniform(0, 1, (2, 300))
    origin, inv_cell, ncell = grid_for(pos, 300, 0.1, 2)
    cell_of = np.empty(300, np.int64)
    order = np.empty(300, np.int64)
    cell_start = np.zeros(int(np.prod(ncell)) + 1, np.int64)
    cell_sort(pos, 300, origin, inv_cell, ncell, cell_of, order, cell_start)
    assert sorted(order.tolist()) == list(range(300))
    cells_in_order = cell_of[order]
    assert np.all(np.diff(cells_in_order) >= 0)
    for c in np.unique(cell_of):
        assert set(order[cell_start[c]:cell_start[c + 1]].tolist()) == set(np.nonzero(cell_of == c)[0].tolist())


def test_overflow_is_reported_not_silent():
    pos = lattice(2, 0.1, 10)
    _, worst, _, _ = _build(pos, 0.25, 2, width=4)
    assert worst > 4  # the caller sees that the table was too narrow


def test_the_parallel_gather_reorders_every_array_as_numpy_indexing_does():
    """ParticleState.permute through solver.kernels.neighbours.gather_*: the same arrays as
    numpy's fancy indexing (the slow reference) for every dtype the state holds, the
    inactive tail untouched."""
    from solver.kernels.neighbours import gather_in_place, gather_rows_in_place

    rng = np.random.default_rng(3)
    n, capacity = 997, 1200
    order = rng.permutation(n).astype(np.int64)
    for dtype in (np.float64, np.int64, np.int32, np.int16, np.int8, np.uint8, np.bool_):
        one = (rng.integers(0, 100, capacity) % 2 == 0) if dtype is np.bool_ else rng.integers(0, 100, capacity).astype(dtype)
        expected = one.copy()
        expected[:n] = one[:n][order]
        gather_in_place(one, order, n, np.empty(n, one.dtype))
        np.testing.assert_array_equal(one, expected)
    rows = rng.normal(size=(3, capacity))
    expected = rows.copy()
    expected[:, :n] = rows[:, :n][:, order]
    gather_rows_in_place(rows, order, n, np.empty(n))
    np.testing.assert_array_equal(rows, expected)
