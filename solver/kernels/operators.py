"""MPS particle-interaction operators, over a Verlet neighbour table.

Notation: ``r_ij = r_j - r_i``; ``w(r) = re/r - 1`` (eq. 18,
:func:`solver.kernels.weight.weight`); a pair takes part only if
``0 < |r_ij| < re`` and the partner's mask allows it. ``targets[i]`` selects the
particles for which a result is computed (others are left untouched).

Gradient models (``model``): 0 = standard, eq. (14), ``(p_j - p_hat_i)`` with
``p_hat_i = min(p_i, min_j p_j)``; 1 = CMPS, eq. (4), ``(p_i + p_j) - (p_hat_i + p_hat_j)``
(needs ``p_hat`` from :func:`neighbour_minimum`); 2 = symmetric ``(p_i + p_j)``; 3 = the
symmetric form times the inverse of the particle's moment matrix where its neighbourhood is
full (:func:`corrected_gradient`).
Laplacian models (``model``): 0 = standard, eq. (15), pair weight ``w``; 1 = higher
order, eqs. (6)/(17), pair weight ``re/|r_ij|^3``; the caller passes the coefficient
(``2 D_s/(n0 lambda)``, :func:`solver.kernels.weight.laplacian_coefficient`, or ``c/n0``
with c = 3 (2D), 2 (3D) or the lattice-normalised c).
"""
from __future__ import annotations

import math

from numba import prange

from solver.kernels import jit, jit_inline, neighbour, pair_inside, pair_offset
from solver.kernels.weight import weight

GRADIENT_STANDARD = 0
GRADIENT_CMPS = 1
GRADIENT_SYMMETRIC = 2
GRADIENT_CORRECTED = 3
LAPLACIAN_STANDARD = 0
LAPLACIAN_HIGHER_ORDER = 1


@jit
def number_density(pos, n, table, count, re, targets, out, period=None):
    """``n_i = sum_{j != i} w(|r_ij|)`` over all neighbours."""
    for i in prange(n):
        if not targets[i]:
            continue
        s = 0.0
        for k in range(count[i]):
            j = neighbour(table, i, k)
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            r = math.sqrt(r2)
            if 0.0 < r < re:
                s += weight(r, re)
        out[i] = s


@jit
def neighbour_minimum(field, pos, n, table, count, re, partner, targets, out, period=None):
    """``out_i = min(field_i, min_j field_j)`` over partners within ``re`` (``p_hat``)."""
    for i in prange(n):
        if not targets[i]:
            continue
        m = field[i]
        for k in range(count[i]):
            j = neighbour(table, i, k)
            if not partner[j]:
                continue
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            if 0.0 < r2 < re * re and field[j] < m:
                m = field[j]
        out[i] = m


@jit
def gradient(field, p_hat, pos, n, table, count, re, coefficient, model, partner, targets, out, period=None):
    """Gradient of a scalar field into ``out`` (3, N); ``coefficient = D_s/n0``.

    ``p_hat`` is read only by the CMPS model; the standard model finds ``p_hat_i`` itself.
    """
    re2 = re * re
    for i in prange(n):
        if not targets[i]:
            continue
        fi = field[i]
        gx = 0.0
        gy = 0.0
        gz = 0.0
        sx = 0.0  # sum of r_ij w / r^2 (for the standard model's p_hat_i term)
        sy = 0.0
        sz = 0.0
        fmin = fi
        for k in range(count[i]):
            j = neighbour(table, i, k)
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            inside, r2_safe = pair_inside(r2, re2, partner[j])
            r = math.sqrt(r2_safe)
            f = weight(r, re) / r2_safe * inside
            if model == 0:
                value = field[j]
                fmin = min(fmin, value if inside > 0.0 else fmin)
                sx += dx * f
                sy += dy * f
                sz += dz * f
            elif model == 1:
                value = fi + field[j] - p_hat[i] - p_hat[j]
            else:
                value = fi + field[j]
            gx += value * dx * f
            gy += value * dy * f
            gz += value * dz * f
        if model == 0:
            gx -= fmin * sx
            gy -= fmin * sy
            gz -= fmin * sz
        out[0, i] = coefficient * gx
        out[1, i] = coefficient * gy
        out[2, i] = coefficient * gz


@jit
def corrected_gradient(field, pos, n, table, count, re, coefficient, full_density, partner, targets, out,
                       period=None):
    """The symmetric gradient ``sum (f_i + f_j) r_ij w / r^2`` times the inverse of the
    moment matrix ``M_i = sum r_ij r_ij^T w / r^2`` (the corrective matrix of Khayyer &
    Gotoh 2011, J. Comput. Phys. 230:3093). The symmetric form of a linear field is
    ``M_i grad f (D_s/n0) + 2 f_i b_i (D_s/n0)`` with ``b_i = sum r_ij w / r^2``; ``D_s/n0``
    stands for ``M_i^-1`` of a lattice only on average, and in a sheared, anisotropic
    arrangement the diagonal of ``M_i D_s/n0`` differs from 1 by a few per cent, and the
    pressure that balances gravity with it by as much. Corrected, the first term is exact on
    any arrangement; ``2 f_i M_i^-1 b_i`` remains (0 on a lattice, stretched or not).
    A particle whose number density ``sum w`` over its partners is below ``full_density``
    (a free surface: ``M_i`` is near singular there) keeps ``coefficient`` (``D_s/n0``) in
    place of the inverse, as does one whose ``M_i`` is singular. In 2D (no z offsets) the
    2 x 2 block is inverted."""
    re2 = re * re
    for i in prange(n):
        if not targets[i]:
            continue
        fi = field[i]
        gx = 0.0
        gy = 0.0
        gz = 0.0
        mxx = 0.0
        myy = 0.0
        mzz = 0.0
        mxy = 0.0
        mxz = 0.0
        myz = 0.0
        s = 0.0
        for k in range(count[i]):
            j = neighbour(table, i, k)
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            inside, r2_safe = pair_inside(r2, re2, partner[j])
            w = weight(math.sqrt(r2_safe), re) * inside
            s += w
            f = w / r2_safe
            value = (fi + field[j]) * f
            gx += value * dx
            gy += value * dy
            gz += value * dz
            mxx += dx * dx * f
            myy += dy * dy * f
            mzz += dz * dz * f
            mxy += dx * dy * f
            mxz += dx * dz * f
            myz += dy * dz * f
        ox = coefficient * gx
        oy = coefficient * gy
        oz = coefficient * gz
        if s >= full_density:
            if mzz == 0.0:
                det = mxx * myy - mxy * mxy
                if det > 0.0:
                    ox = (myy * gx - mxy * gy) / det
                    oy = (mxx * gy - mxy * gx) / det
            else:
                c_xx = myy * mzz - myz * myz
                c_xy = mxz * myz - mxy * mzz
                c_xz = mxy * myz - mxz * myy
                det = mxx * c_xx + mxy * c_xy + mxz * c_xz
                if det > 0.0:
                    c_yy = mxx * mzz - mxz * mxz
                    c_yz = mxy * mxz - mxx * myz
                    c_zz = mxx * myy - mxy * mxy
                    ox = (c_xx * gx + c_xy * gy + c_xz * gz) / det
                    oy = (c_xy * gx + c_yy * gy + c_yz * gz) / det
                    oz = (c_xz * gx + c_yz * gy + c_zz * gz) / det
        out[0, i] = ox
        out[1, i] = oy
        out[2, i] = oz


@jit
def laplacian_scalar(field, pos, n, table, count, re, coefficient, model, partner, targets, out, period=None):
    """Laplacian of a scalar field: ``coefficient * sum phi_ij * weight_ij``."""
    for i in prange(n):
        if not targets[i]:
            continue
        s = 0.0
        for k in range(count[i]):
            j = neighbour(table, i, k)
            if not partner[j]:
                continue
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            if r2 <= 0.0 or r2 >= re * re:
                continue
            r = math.sqrt(r2)
            wij = weight(r, re) if model == 0 else re / (r2 * r)
            s += (field[j] - field[i]) * wij
        out[i] = coefficient * s


@jit_inline
def pair_viscosity(nu_i, nu_j, own_j):
    """The pair's kinematic viscosity of the viscous term: the mean ``(nu_i + nu_j)/2``, or
    ``nu_i`` when ``j`` has no viscosity of its own (a wall)."""
    return 0.5 * (nu_i + nu_j) if own_j else nu_i


@jit
def viscous_acceleration(vel, nu, own_nu, pos, n, table, count, re, coefficient, model, partner, targets, out, period=None):
    """``out_i = coefficient * sum nu_ij (u_j - u_i) weight_ij`` (3, N), the Laplacian of
    velocity with a pairwise mean kinematic viscosity ``nu_ij = (nu_i + nu_j)/2``; a partner
    without a viscosity of its own (``own_nu[j]`` false, e.g. a wall) takes ``nu_i``."""
    re2 = re * re
    for i in prange(n):
        if not targets[i]:
            continue
        ax = 0.0
        ay = 0.0
        az = 0.0
        nui = nu[i]
        for k in range(count[i]):
            j = neighbour(table, i, k)
            dx, dy, dz, r2 = pair_offset(pos, i, j, period)
            inside, r2_safe = pair_inside(r2, re2, partner[j])
            r = math.sqrt(r2_safe)
            wij = weight(r, re) if model == 0 else re / (r2_safe * r)
            wij *= pair_viscosity(nui, nu[j], own_nu[j])
            wij *= inside
            ax += (vel[0, j] - vel[0, i]) * wij
            ay += (vel[1, j] - vel[1, i]) * wij
            az += (vel[2, j] - vel[2, i]) * wij
        out[0, i] = coefficient * ax
        out[1, i] = coefficient * ay
        out[2, i] = coefficient * az
