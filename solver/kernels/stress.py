"""Kinetic-theory collisional stress (Takahashi & Tsujimoto 1997 after Ding & Gidaspow
1990; report eq. (10)-(11) and (19)-(21)): one implementation of the
formula for both modes.

Only the shear part acts: an effective dynamic viscosity
``mu_c = alpha (4/(5 sqrt(pi))) sigma C^2 d_m g0 (1 + e) sqrt(T)`` (Pa s when ``T`` is a
kinetic-theory temperature in m^2/s^2), with the radial distribution function
``g0 = (1 - (C/C*)^(1/3))^-1`` (eq. 11). ``C/C*`` is capped at :data:`G0_RATIO_CAP` so that
``g0`` stays finite (at most about 300) when a local concentration reaches ``C*``.

The frictional (quasi-static) stress, ``mu_eff p_eff`` as a viscosity, and the pore water's
hydrostatic pressure it takes off the particle pressure, for both modes.
"""
from __future__ import annotations

import math

from numba import prange

from solver.kernels import jit, jit_exact, jit_inline, jit_serial, neighbour, pair_inside, pair_offset
from solver.kernels.weight import weight

G0_RATIO_CAP = 0.99
TEMPERATURE_REPORT = 0
TEMPERATURE_KINETIC = 1
TEMPERATURE_EQUILIBRIUM = 2


@jit_serial
def radial_distribution(concentration, max_concentration):
    """Eq. (11) with ``C/C*`` capped at ``G0_RATIO_CAP`` (and at 0 below)."""
    ratio = concentration / max_concentration
    if ratio < 0.0:
        ratio = 0.0
    if ratio > G0_RATIO_CAP:
        ratio = G0_RATIO_CAP
    return 1.0 / (1.0 - ratio ** (1.0 / 3.0))


@jit_serial
def collisional_viscosity(temperature, concentration, max_concentration, grain_density,
                          grain_diameter, restitution, alpha):
    """Shear part of eq. (19) as a dynamic viscosity, Pa s (for T in m^2/s^2)."""
    if temperature <= 0.0:
        return 0.0
    g0 = radial_distribution(concentration, max_concentration)
    return (alpha * 4.0 / (5.0 * math.sqrt(math.pi)) * grain_density * concentration ** 2
            * grain_diameter * g0 * (1.0 + restitution) * math.sqrt(temperature))


@jit_exact
def corrected_strain_rate_squared(full_density, s, g00, g01, g02, g10, g11, g12, g20, g21, g22,
                                  mxx, myy, mzz, mxy, mxz, myz):
    """``2 S:S`` of the velocity gradient ``G M^-1`` (the sums ``G = sum (u_j - u_i) (x)
    r_ij w / r^2`` and ``M = sum r_ij r_ij^T w / r^2``, ``s = sum w``), or -1 where ``s`` is
    below ``full_density`` or ``M`` is singular. Without fastmath: compiled with contraction
    into fused multiply-adds, this arithmetic came out differently in a process that
    compiled it and in one that loaded it from the cache (tests/solver/test_compile_independence.py)."""
    if s < full_density:
        return -1.0
    a02 = a12 = a20 = a21 = a22 = 0.0
    # G M^-1 with M^-1 = adj(M) / det (M symmetric; in 2D the 2 x 2 block)
    if mzz == 0.0:
        det = mxx * myy - mxy * mxy
        if not det > 0.0:
            return -1.0
        a00 = (g00 * myy - g01 * mxy) / det
        a01 = (g01 * mxx - g00 * mxy) / det
        a10 = (g10 * myy - g11 * mxy) / det
        a11 = (g11 * mxx - g10 * mxy) / det
    else:
        c_xx = myy * mzz - myz * myz
        c_xy = mxz * myz - mxy * mzz
        c_xz = mxy * myz - mxz * myy
        det = mxx * c_xx + mxy * c_xy + mxz * c_xz
        if not det > 0.0:
            return -1.0
        c_yy = mxx * mzz - mxz * mxz
        c_yz = mxy * mxz - mxx * myz
        c_zz = mxx * myy - mxy * mxy
        a00 = (g00 * c_xx + g01 * c_xy + g02 * c_xz) / det
        a01 = (g00 * c_xy + g01 * c_yy + g02 * c_yz) / det
        a02 = (g00 * c_xz + g01 * c_yz + g02 * c_zz) / det
        a10 = (g10 * c_xx + g11 * c_xy + g12 * c_xz) / det
        a11 = (g10 * c_xy + g11 * c_yy + g12 * c_yz) / det
        a12 = (g10 * c_xz + g11 * c_yz + g12 * c_zz) / det
        a20 = (g20 * c_xx + g21 * c_xy + g22 * c_xz) / det
        a21 = (g20 * c_xy + g21 * c_yy + g22 * c_yz) / det
        a22 = (g20 * c_xz + g21 * c_yz + g22 * c_zz) / det
    s01 = 0.5 * (a01 + a10)
    s02 = 0.5 * (a02 + a20)
    s12 = 0.5 * (a12 + a21)
    return 2.0 * (a00 * a00 + a11 * a11 + a22 * a22 + 2.0 * (s01 * s01 + s02 * s02 + s12 * s12))


@jit_inline
def strain_rate_squared(vel, pos, i, table, count, re, grad_coefficient, partner, period, full_density=None):
    """``|gamma_dot|^2 = 2 S:S`` at particle ``i``, ``S`` the symmetric part of the MPS
    velocity gradient ``G = (D_s/n0) sum (u_j - u_i) (x) r_ij w/|r_ij|^2`` over the
    ``partner``s within ``re`` (``grad_coefficient = D_s/n0``), 1/s^2.

    With ``full_density`` (a number, not None) the gradient is corrected by the inverse
    moment matrix, ``sum (u_j - u_i) (x) r_ij w/r^2 M_i^-1`` with
    ``M_i = sum r_ij r_ij^T w/r^2``: exact for a linear velocity field on any arrangement
    (``D_s/n0`` stands for ``M_i^-1`` only on a lattice; in a sheared, anisotropic
    arrangement the plain form misses the shear rate by a few per cent). As for the
    corrected pressure gradient, a particle whose ``sum w`` over its partners is below
    ``full_density`` (a free surface) or whose ``M_i`` is singular keeps ``D_s/n0``. With
    None the moment sums are not compiled."""
    g00 = 0.0
    g01 = 0.0
    g02 = 0.0
    g10 = 0.0
    g11 = 0.0
    g12 = 0.0
    g20 = 0.0
    g21 = 0.0
    g22 = 0.0
    mxx = 0.0
    myy = 0.0
    mzz = 0.0
    mxy = 0.0
    mxz = 0.0
    myz = 0.0
    s = 0.0
    re2 = re * re
    for k in range(count[i]):
        j = neighbour(table, i, k)
        dx, dy, dz, r2 = pair_offset(pos, i, j, period)
        inside, r2_safe = pair_inside(r2, re2, partner[j])
        f = weight(math.sqrt(r2_safe), re) / r2_safe * inside
        du = vel[0, j] - vel[0, i]
        dv = vel[1, j] - vel[1, i]
        dw = vel[2, j] - vel[2, i]
        g00 += du * dx * f
        g01 += du * dy * f
        g02 += du * dz * f
        g10 += dv * dx * f
        g11 += dv * dy * f
        g12 += dv * dz * f
        g20 += dw * dx * f
        g21 += dw * dy * f
        g22 += dw * dz * f
        if full_density is not None:
            s += f * r2_safe
            mxx += dx * dx * f
            myy += dy * dy * f
            mzz += dz * dz * f
            mxy += dx * dy * f
            mxz += dx * dz * f
            myz += dy * dz * f
    if full_density is not None:
        corrected = corrected_strain_rate_squared(full_density, s, g00, g01, g02, g10, g11, g12, g20, g21, g22,
                                                  mxx, myy, mzz, mxy, mxz, myz)
        if corrected >= 0.0:
            return corrected
    c = grad_coefficient
    s01 = 0.5 * (g01 + g10) * c
    s02 = 0.5 * (g02 + g20) * c
    s12 = 0.5 * (g12 + g21) * c
    ss = (g00 * c) ** 2 + (g11 * c) ** 2 + (g22 * c) ** 2 + 2.0 * (s01 * s01 + s02 * s02 + s12 * s12)
    return 2.0 * ss


@jit
def shear_rate(vel, pos, n, table, count, re, grad_coefficient, partner, targets, out, period=None,
               full_density=None):
    """``out_i = |gamma_dot|`` (:func:`strain_rate_squared`, corrected with ``full_density``)
    for the ``targets``, 1/s: the shear rate the frictional stress sees."""
    for i in prange(n):
        if targets[i]:
            out[i] = math.sqrt(strain_rate_squared(vel, pos, i, table, count, re, grad_coefficient, partner, period,
                                                   full_density))


@jit
def granular_temperature(vel, pos, n, table, count, re, dimension, definition, grain_diameter,
                         restitution, grad_coefficient, partner, shear_partner, targets, out, period=None):
    """Granular temperature per particle.

    ``report`` (0): ``T = sqrt(sum_c (u_c - U_bar_c)^2)`` with
    ``U_bar = (u_i + sum_j u_j)/(N + 1)`` over the N partners within ``re`` (eq. 20-21);
    ``kinetic`` (1): ``T = (1/D_s) sum_c (u_c - U_bar_c)^2``;
    ``equilibrium`` (2): ``T = d_m^2 |gamma_dot|^2 / (15 (1 - e))`` with
    ``|gamma_dot| = sqrt(2 S:S)`` from the MPS velocity gradient
    ``(D_s/n0) sum (u_j - u_i) (x) r_ij w/|r_ij|^2`` over ``shear_partner``s
    (``grad_coefficient = D_s/n0``).
    """
    re2 = re * re
    for i in prange(n):
        if not targets[i]:
            continue
        if definition == 2:
            shear_rate2 = strain_rate_squared(vel, pos, i, table, count, re, grad_coefficient, shear_partner, period)
            out[i] = grain_diameter * grain_diameter * shear_rate2 / (15.0 * (1.0 - restitution))
            continue
        sx = vel[0, i]
        sy = vel[1, i]
        sz = vel[2, i]
        m = 1.0  # the particle and its partners, counted in floating point (exact)
        for k in range(count[i]):
            j = neighbour(table, i, k)
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            inside, _ = pair_inside(r2, re2, partner[j])
            sx += vel[0, j] * inside
            sy += vel[1, j] * inside
            sz += vel[2, j] * inside
            m += inside
        ex = vel[0, i] - sx / m
        ey = vel[1, i] - sy / m
        ez = vel[2, i] - sz / m
        sq = ex * ex + ey * ey + ez * ez
        out[i] = math.sqrt(sq) if definition == 0 else sq / dimension


@jit
def effective_viscosity(temperature, rho, base_nu, n, concentration, max_concentration, grain_density,
                        grain_diameter, restitution, alpha, targets, out):
    """``nu_eff = nu_base + mu_c(T) / rho`` per particle, m^2/s."""
    for i in prange(n):
        if not targets[i]:
            continue
        mu = collisional_viscosity(temperature[i], concentration, max_concentration, grain_density,
                                   grain_diameter, restitution, alpha)
        out[i] = base_nu[i] + mu / rho[i]


FRICTION_MU_I = 0
FRICTION_SKELETON = 1


@jit_serial
def friction_coefficient(model, shear_rate, pressure, mu_s, mu_2, i0, grain_diameter, grain_density):
    """``mu_eff``: ``mu(I) = mu_s + (mu_2 - mu_s) I / (I0 + I)`` with
    ``I = gamma_dot d / sqrt(p / rho_grain)`` (``mu_s`` at ``I = 0``, ``mu_2`` where
    ``p = 0``), or the constant ``mu_s`` (``= tan phi``) of the skeleton stress."""
    if model == FRICTION_SKELETON:
        return mu_s
    if pressure <= 0.0:
        return mu_2
    inertial = shear_rate * grain_diameter / math.sqrt(pressure / grain_density)
    return mu_s + (mu_2 - mu_s) * inertial / (i0 + inertial)


@jit_serial
def skeleton_share(concentration, threshold_concentration, max_concentration):
    """The skeleton's share of the pressure, ``((C - C3)/(C* - C3))^(1/5)`` for
    ``C3 < C`` (1 from ``C*`` on), 0 below ``C3``."""
    if concentration <= threshold_concentration:
        return 0.0
    ratio = (concentration - threshold_concentration) / (max_concentration - threshold_concentration)
    return 1.0 if ratio >= 1.0 else ratio ** 0.2


@jit
def frictional_viscosity(vel, pos, pressure, pore_pressure, rho, concentration, n, table, count, re,
                         grad_coefficient, partner, targets, moving, model, mu_s, mu_2, i0, grain_diameter,
                         grain_density, threshold_concentration, max_concentration, regularisation_rate, max_viscosity,
                         out, period=None, full_density=None):
    """``out_i += min(mu_eff p_eff / (rho_i sqrt(|gamma_dot|^2 + lambda^2)), nu_max)`` for the
    ``targets`` that are ``moving``, m^2/s: the frictional stress ``tau = mu_eff p_eff`` as a
    kinematic viscosity, regularised at rest by the rate ``lambda`` (``regularisation_rate``)
    and capped. A particle a movable bed holds is bed, not flow: it keeps its own viscosity,
    so that a flow over the bed does not take, through the pairwise mean viscosity, the
    capped viscosity of a material at rest.
    ``p_eff = max(p_i - p_pore,i, 0)`` with ``p_pore`` from ``pore_pressure`` (Pa; one value
    for every particle when the array holds one), times :func:`skeleton_share` of
    ``concentration[i]`` (or of ``concentration[0]`` when the array holds one value) for the
    skeleton stress. ``full_density`` (not None): the shear rate of the corrected velocity
    gradient (:func:`strain_rate_squared`)."""
    one_value = concentration.size == 1
    one_pore = pore_pressure.size == 1
    lam2 = regularisation_rate * regularisation_rate
    for i in prange(n):
        if not (targets[i] and moving[i]):
            continue
        p = pressure[i] - (pore_pressure[0] if one_pore else pore_pressure[i])
        if p <= 0.0:
            continue
        g2 = strain_rate_squared(vel, pos, i, table, count, re, grad_coefficient, partner, period, full_density)
        if model == FRICTION_SKELETON:
            c = concentration[0] if one_value else concentration[i]
            p = p * skeleton_share(c, threshold_concentration, max_concentration)
        mu = friction_coefficient(model, math.sqrt(g2), p, mu_s, mu_2, i0, grain_diameter, grain_density)
        nu = mu * p / (rho[i] * math.sqrt(g2 + lam2))
        out[i] += nu if nu < max_viscosity else max_viscosity


@jit_serial
def hydrostatic_pore_pressure(height, order, column, gap, pore_density, gravity_normal, out):
    """The pore water's hydrostatic pressure ``rho_pore g_n (h_top - h_k)`` (Pa) of each
    particle ``k`` of ``height`` (m, along the scene's up axis), ``order`` sorting them by
    ``column`` and, within a column, by height. ``h_top`` is the top of the particle's stack:
    each column is walked down from its highest particle, and a gap of more than ``gap`` (m)
    between consecutive heights starts a new stack, so that a splash above a surface does not
    load the flow below it."""
    k = order.size - 1
    while k >= 0:
        first = order[k]
        c = column[first]
        top = height[first]
        below = top
        while k >= 0 and column[order[k]] == c:
            j = order[k]
            if below - height[j] > gap:
                top = height[j]
            out[j] = pore_density * gravity_normal * (top - height[j])
            below = height[j]
            k -= 1
