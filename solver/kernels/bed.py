"""Movable-bed entrainment (solver/bed.py): the grain-scale Coulomb criterion per held
particle."""
from __future__ import annotations

import math

from numba import prange

from solver.kernels import jit, jit_inline


@jit_inline
def _resistance(density, i, b, gravity_normal, tan_friction, cohesion_over_d0, pore_density):
    """Coulomb resistance per unit d0 (Pa/m) of particle ``i`` of bed ``b``:
    ``tan(phi) rho' g_n + cohesion / d0``."""
    return tan_friction[b] * (density[i] - pore_density[b]) * gravity_normal + cohesion_over_d0[b]


@jit_inline
def _drive_and_resist(acceleration, density, i, b, dimension, gravity_parallel_x, gravity_parallel_y,
                      gravity_normal, tan_friction, cohesion_over_d0, pore_density):
    """Driving bed-parallel stress and Coulomb resistance per unit d0 (Pa/m) of particle
    ``i`` of bed ``b`` (see :func:`coulomb_entrainment`)."""
    rho = density[i]
    submerged = rho - pore_density[b]
    fx = submerged * gravity_parallel_x + rho * acceleration[0, i]
    fy = 0.0
    if dimension == 3:
        fy = submerged * gravity_parallel_y + rho * acceleration[1, i]
    return math.sqrt(fx * fx + fy * fy), _resistance(density, i, b, gravity_normal, tan_friction, cohesion_over_d0,
                                                     pore_density)


@jit
def coulomb_redeposition(velocity, acceleration, density, held, bed_of, n, dimension, gravity_parallel_x,
                         gravity_parallel_y, gravity_normal, tan_friction, cohesion_over_d0, pore_density,
                         redeposit_speed, deposited):
    """Hold again the free particles of a bed (``bed_of[i] = 1 +`` its index) that are
    slower than the bed's ``redeposit_speed`` (m/s; 0: never) and that the criterion of
    :func:`coulomb_entrainment` would hold: velocity 0, ``held[i] = bed_of[i]``,
    ``deposited[i] = 1``."""
    for i in prange(n):
        deposited[i] = 0
        b = bed_of[i]
        if b == 0 or held[i] != 0:
            continue
        b -= 1
        limit = redeposit_speed[b]
        if limit <= 0.0:
            continue
        speed2 = velocity[0, i] ** 2 + velocity[1, i] ** 2 + velocity[2, i] ** 2
        if speed2 >= limit * limit:
            continue
        drive, resist = _drive_and_resist(acceleration, density, i, b, dimension, gravity_parallel_x,
                                          gravity_parallel_y, gravity_normal, tan_friction, cohesion_over_d0,
                                          pore_density)
        if drive <= resist:
            held[i] = bed_of[i]
            velocity[0, i] = 0.0
            velocity[1, i] = 0.0
            velocity[2, i] = 0.0
            deposited[i] = 1


@jit
def coulomb_entrainment(acceleration, density, held, n, dimension, gravity_parallel_x, gravity_parallel_y,
                        gravity_normal, tan_friction, cohesion_over_d0, pore_density, erodible, released):
    """Release the held particles whose driving bed-parallel stress exceeds their Coulomb
    resistance (both per unit ``d0``, Pa/m):

    ``|rho' g_par + rho a_par| > tan(phi) rho' g_n + cohesion / d0``,

    ``rho' = rho - rho_pore`` the submerged density, ``g_par`` the bed-parallel gravity
    (flume axes: all but the last), ``g_n`` its bed-normal part (into the bed, m/s^2),
    ``a`` the particle's viscous/collisional (and interphase) acceleration, m/s^2.
    ``held[i]`` is 1 + the bed's index (0: free): per-bed parameters are arrays; a bed
    with ``erodible[b] = 0`` releases nothing (a fixed bed). Sets
    ``held[i] = 0`` and ``released[i] = 1`` for each released particle."""
    for i in prange(n):
        released[i] = 0
        b = held[i]
        if b == 0:
            continue
        b -= 1
        if erodible[b] == 0:
            continue
        drive, resist = _drive_and_resist(acceleration, density, i, b, dimension, gravity_parallel_x,
                                          gravity_parallel_y, gravity_normal, tan_friction, cohesion_over_d0,
                                          pore_density)
        if drive > resist:
            held[i] = 0
            released[i] = 1


@jit
def coulomb_sliding_friction(velocity, acceleration, density, held, bed_of, concentration, max_concentration, n,
                             dimension, gravity_parallel_x, gravity_parallel_y, gravity_normal, tan_friction,
                             cohesion_over_d0, pore_density, sliding, dt):
    """Coulomb friction of the free (released) particles of a bed whose ``sliding[b]``
    is set, added to ``acceleration`` (m/s^2; the predictor acceleration without gravity
    and pressure): the resistance of :func:`coulomb_entrainment`, ``R = tan(phi) rho' g_n
    + cohesion/d0`` (Pa/m), times the contact share ``min(C_i / C*, 1)`` of the
    particle's neighbourhood that is granular (``max_concentration`` C* > 0, mode A's
    ``concentration``; 1 when C* = 0, mode B, where ``concentration`` is not read), opposes the bed-parallel velocity the particle would
    have at the end of the step under its submerged weight and ``acceleration``,
    ``v* = v_par + dt (a_par + (rho'/rho) g_par)`` (the pressure supplies the buoyancy),
    and never more than stops it: ``a_f = -min(contact R / rho, |v*|/dt) v*/|v*|``. A grain
    at rest whose drive is below the resistance therefore stays at rest (static friction),
    one that slides is decelerated by ``R/rho`` (kinetic friction, the same coefficient)."""
    for i in prange(n):
        b = bed_of[i]
        if b == 0 or held[i] != 0:
            continue
        b -= 1
        if sliding[b] == 0:
            continue
        contact = 1.0
        if max_concentration > 0.0:
            contact = min(concentration[i] / max_concentration, 1.0)
            if contact <= 0.0:
                continue
        rho = density[i]
        buoyant = (rho - pore_density[b]) / rho
        vx = velocity[0, i] + dt * (acceleration[0, i] + buoyant * gravity_parallel_x)
        vy = 0.0
        if dimension == 3:
            vy = velocity[1, i] + dt * (acceleration[1, i] + buoyant * gravity_parallel_y)
        speed = math.sqrt(vx * vx + vy * vy)
        if speed <= 0.0:
            continue
        resist = contact * _resistance(density, i, b, gravity_normal, tan_friction, cohesion_over_d0, pore_density) / rho
        a = min(resist, speed / dt) / speed
        acceleration[0, i] -= a * vx
        if dimension == 3:
            acceleration[1, i] -= a * vy
