"""The inflow particles' move (:func:`solver.kernels.stepping.advance_inflow`) against the
numpy expressions it replaces, to the bit."""
import numpy as np
import pytest

from solver.geometry import KIND_FLUID, KIND_INFLOW, KIND_WALL
from solver.kernels.stepping import advance_inflow


def _numpy_reference(pos, vel, kind, n, lo, hi, dimension, step_x, velocity_x, threshold_x):
    members = kind[:n] == KIND_INFLOW
    for axis in range(1, dimension):
        c = pos[axis, :n]
        members &= (c >= lo[axis] - 1e-9) & (c <= hi[axis] + 1e-9)
    pos[0, :n][members] += step_x
    vel[0, :n][members] = velocity_x
    vel[1:, :n][:, members] = 0.0
    passed = members & (pos[0, :n] >= threshold_x)
    kind[:n][passed] = KIND_FLUID
    return int(passed.sum())


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_inflow_move_is_the_numpy_expressions_to_the_bit(dimension):
    rng = np.random.default_rng(7)
    n, capacity = 500, 520
    pos = rng.uniform(-0.1, 0.1, (3, capacity))
    if dimension == 2:
        pos[2] = 0.0
    vel = rng.normal(size=(3, capacity))
    kind = rng.choice([KIND_FLUID, KIND_INFLOW, KIND_WALL], size=capacity).astype(np.int8)
    lo, hi = np.array([-0.1, -0.05, -0.05]), np.array([0.0, 0.05, 0.05])
    args = (n, lo, hi, dimension, 1.3e-4, 1.1, 0.02)
    ref = [a.copy() for a in (pos, vel, kind)]
    expected = _numpy_reference(*ref, *args)
    got = advance_inflow(pos, vel, kind, n, KIND_INFLOW, KIND_FLUID, lo, hi, dimension, 1.3e-4, 1.1, 0.02)
    assert got == expected > 0
    for a, b in zip((pos, vel, kind), ref):
        assert np.array_equal(a, b)
