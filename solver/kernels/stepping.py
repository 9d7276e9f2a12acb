"""Kernels of the step both integrators share (:mod:`solver.stepping`): the predictor
``u* = u + dt (a + g)``, ``r* = r + dt u*``; the corrector ``u = u* - dt grad p / rho``,
``r = r* + dt (u - u*)``; the pair collision model; the largest speed and accelerations
for the time step; the inflow particles' move (:mod:`solver.inflow`).
"""
from __future__ import annotations

import math

from numba import prange

from solver.kernels import jit, jit_exact, jit_exact_parallel, neighbour, pair_offset


@jit
def predict(vel, pos, acc, gx, gy, gz, dt, n, moving):
    """``u* = u + dt (a + g)``, ``r* = r + dt u*`` for moving particles."""
    for i in prange(n):
        if not moving[i]:
            continue
        vel[0, i] += dt * (acc[0, i] + gx)
        vel[1, i] += dt * (acc[1, i] + gy)
        vel[2, i] += dt * (acc[2, i] + gz)
        pos[0, i] += dt * vel[0, i]
        pos[1, i] += dt * vel[1, i]
        pos[2, i] += dt * vel[2, i]

@jit
def correct(vel, pos, grad, rho, dt, n, moving):
    """``u = u* - dt grad p / rho``; ``r += dt (u - u*)``."""
    for i in prange(n):
        if not moving[i]:
            continue
        f = dt / rho[i]
        dux = -f * grad[0, i]
        duy = -f * grad[1, i]
        duz = -f * grad[2, i]
        vel[0, i] += dux
        vel[1, i] += duy
        vel[2, i] += duz
        pos[0, i] += dt * dux
        pos[1, i] += dt * duy
        pos[2, i] += dt * duz

@jit
def collision_impulses(vel, pos, density, n, table, count, distance, wall_distance, restitution, lookahead_s,
                       moving, solid, out, period=None):
    """Pair collision model (Koshizuka-type): for an approaching pair closer than
    ``distance`` (two moving particles) or ``wall_distance`` (a moving particle and a wall
    particle), or one that would come that close within ``lookahead_s`` at its present
    approach speed (0: the distance now only), remove the approaching normal velocity with
    restitution ``e``; between two moving particles particle i takes the share
    ``rho_j / (rho_i + rho_j)`` of the pair's velocity change (particles of one volume:
    mass-weighted, so momentum is conserved; a half for equal densities), against a wall
    particle (infinite mass) the moving one takes all. Velocity changes are written to
    ``out`` (3, N), not applied (Jacobi style)."""
    for i in prange(n):
        out[0, i] = 0.0
        out[1, i] = 0.0
        out[2, i] = 0.0
        if not moving[i]:
            continue
        for k in range(count[i]):
            j = neighbour(table, i, k)
            # the partner's kind picks the distance by selects, not branches (moving and
            # wall partners alternate at random along a row); 0: not a partner
            limit = distance if moving[j] else (wall_distance if solid[j] else 0.0)
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            if r2 <= 0.0 or limit <= 0.0 or (lookahead_s == 0.0 and r2 >= limit * limit):
                continue
            closing = (vel[0, i] - vel[0, j]) * dx + (vel[1, i] - vel[1, j]) * dy + (vel[2, i] - vel[2, j]) * dz
            if closing <= 0.0:
                continue
            r = math.sqrt(r2)
            approach = closing / r
            if r - lookahead_s * approach >= limit:
                continue
            ex = dx / r
            ey = dy / r
            ez = dz / r
            share = density[j] / (density[i] + density[j]) if moving[j] else 1.0
            impulse = (1.0 + restitution) * share * approach
            out[0, i] -= impulse * ex
            out[1, i] -= impulse * ey
            out[2, i] -= impulse * ez

@jit
def apply_velocity_change(vel, pos, dvel, dt, n, moving):
    for i in prange(n):
        if not moving[i]:
            continue
        vel[0, i] += dvel[0, i]
        vel[1, i] += dvel[1, i]
        vel[2, i] += dvel[2, i]
        pos[0, i] += dt * dvel[0, i]
        pos[1, i] += dt * dvel[1, i]
        pos[2, i] += dt * dvel[2, i]

@jit
def max_speed_and_acceleration(vel, acc, n, moving):
    """Largest |u| and |a| over moving particles (for the adaptive time step)."""
    best_v = 0.0
    best_a = 0.0
    for i in prange(n):
        if moving[i]:
            v = vel[0, i] ** 2 + vel[1, i] ** 2 + vel[2, i] ** 2
            a = acc[0, i] ** 2 + acc[1, i] ** 2 + acc[2, i] ** 2
            best_v = max(best_v, v)
            best_a = max(best_a, a)
    return math.sqrt(best_v), math.sqrt(best_a)

@jit
def max_pressure_acceleration(grad, rho, n, moving):
    """Largest ``|grad p| / rho`` over moving particles."""
    best = 0.0
    for i in prange(n):
        if moving[i]:
            a = math.sqrt(grad[0, i] ** 2 + grad[1, i] ** 2 + grad[2, i] ** 2) / rho[i]
            best = max(best, a)
    return best


@jit_exact_parallel
def copy_values(source, n, out):
    """``out[i] = source[i]`` for ``i < n``."""
    for i in prange(n):
        out[i] = source[i]


@jit_exact_parallel
def advance_values(values, rate, dt, n, targets):
    """``values[i] += dt * rate[i]`` where ``targets[i] == 1`` (the product rounded, then
    the sum: the bits of the numpy expression, no fused multiply-add)."""
    for i in prange(n):
        if targets[i] == 1:
            values[i] = values[i] + dt * rate[i]


@jit_exact_parallel
def scale_and_add(values, factor, other, n):
    """``values[:, i] = values[:, i] * factor + other[:, i]`` (3, N), rounded after each
    operation as numpy's ``values *= factor; values += other``."""
    for i in prange(n):
        for a in range(3):
            values[a, i] = values[a, i] * factor + other[a, i]


@jit_exact_parallel
def below_in(values, threshold, members, n, out):
    """``out[i] = 1`` where ``values[i] < threshold`` and ``members[i] == 1``, else 0."""
    for i in prange(n):
        out[i] = 1 if (values[i] < threshold) & (members[i] == 1) else 0


@jit
def count_outside(pos, lo, hi, members, n):
    """How many particles ``i < n`` with ``members[i] == 1`` lie outside the box
    ``lo``-``hi`` (m, per axis) on some axis (a NaN coordinate is not outside). The bounds
    are read into scalars and the six tests combined without branches, so that the loop
    compiles to vector code (eight times faster than a loop over the axes)."""
    lo0, lo1, lo2 = lo[0], lo[1], lo[2]
    hi0, hi1, hi2 = hi[0], hi[1], hi[2]
    outside = 0
    for i in prange(n):
        x = pos[0, i]
        y = pos[1, i]
        z = pos[2, i]
        out = (x < lo0) | (x > hi0) | (y < lo1) | (y > hi1) | (z < lo2) | (z > hi2)
        outside += 1 if out & (members[i] == 1) else 0
    return outside


@jit_exact
def advance_inflow(pos, vel, kind, n, inflow_kind, fluid_kind, lo, hi, dimension, step_x, velocity_x, threshold_x):
    """The inflow particles of one inflow region (``kind == inflow_kind`` with their
    cross-stream coordinates, axes 1 to ``dimension - 1``, within ``lo``-``hi`` to 1e-9 m)
    move by ``step_x`` along x at ``velocity_x``; those whose x then reaches ``threshold_x``
    become ``fluid_kind``. Returns how many did. One pass, the arithmetic of the numpy
    expressions it replaces (``x += step_x``)."""
    converted = 0
    for i in range(n):
        if kind[i] != inflow_kind:
            continue
        inside = True
        for axis in range(1, dimension):
            c = pos[axis, i]
            inside &= (c >= lo[axis] - 1e-9) & (c <= hi[axis] + 1e-9)
        if not inside:
            continue
        pos[0, i] += step_x
        vel[0, i] = velocity_x
        vel[1, i] = 0.0
        vel[2, i] = 0.0
        if pos[0, i] >= threshold_x:
            kind[i] = fluid_kind
            converted += 1
    return converted
