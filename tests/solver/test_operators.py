"""MPS operators (SPEC section 2): analytic fields on the perfect lattice for every
variant in 2D and 3D, the Numba kernels against plain numpy references on disordered
sets, and momentum conservation of the pairwise terms."""
import numpy as np
import pytest

from helpers import assert_close, interior_index, lattice, neighbour_table, pair_arrays
from solver.kernels import explicit as k
from solver.kernels import operators as ops
from solver.kernels import stepping as step_kernels
from solver.lattice import mps_constants
from solver.physics import laplacian_setup
from solver.scene import LaplacianModel

CASES = [(2, 2.1), (2, 3.1), (3, 2.1), (3, 2.4)]


def _setup(dimension, re_over_d0, jitter=0.0, d0=0.01):
    cells = 11 if dimension == 2 else 9
    pos = lattice(dimension, d0, cells, jitter=jitter)
    re = re_over_d0 * d0
    table, count = neighbour_table(pos, re * 1.1)
    c = mps_constants(dimension, d0, re)
    n = pos.shape[1]
    return pos, re, table, count, c, n


def _gradient(model, field, pos, re, table, count, c, n, p_hat=None):
    out = np.zeros((3, n))
    ones = np.ones(n, np.uint8)
    p_hat = np.zeros(n) if p_hat is None else p_hat
    ops.gradient(field, p_hat, pos, n, table, count, re, c.dimension / c.n0, model, ones, ones, out)
    return out


@pytest.mark.parametrize("dimension,re_over_d0", CASES)
@pytest.mark.parametrize("model", [ops.GRADIENT_STANDARD, ops.GRADIENT_SYMMETRIC])
def test_gradient_of_linear_field_is_exact_on_lattice(dimension, re_over_d0, model):
    pos, re, table, count, c, n = _setup(dimension, re_over_d0)
    slope = np.array([3.0, -2.0, 0.5])[:dimension]
    field = 7.0 + slope @ pos[:dimension]
    g = _gradient(model, field, pos, re, table, count, c, n)
    i = interior_index(pos, dimension)
    assert_close(g[:dimension, i], slope, rtol=1e-10, atol=1e-9, what="gradient")


def _corrected(field, pos, re, table, count, c, n, full_density, partner=None):
    out = np.zeros((3, n))
    ones = np.ones(n, np.uint8)
    ops.corrected_gradient(field, pos, n, table, count, re, c.dimension / c.n0, full_density,
                           ones if partner is None else partner, ones, out)
    return out


@pytest.mark.parametrize("dimension,re_over_d0", CASES)
def test_corrected_gradient_is_exact_for_a_linear_field_on_a_stretched_lattice(dimension, re_over_d0):
    """A lattice stretched by 3 % along the last axis (an anisotropic arrangement, as a
    sheared layer's): the symmetric form's gradient along it is off by about that much, the
    corrected one is exact at the interior particle; the same on the unstretched lattice."""
    pos, re, table, count, c, n = _setup(dimension, re_over_d0)
    slope = np.array([3.0, -2.0, 0.5])[:dimension]
    i = interior_index(pos, dimension)
    for stretch in (1.0, 1.03):
        stretched = pos.copy()
        stretched[dimension - 1] *= stretch
        table, count = neighbour_table(stretched, re * 1.1)
        field = 7.0 + slope @ stretched[:dimension]
        g = _corrected(field, stretched, re, table, count, c, n, full_density=0.9 * c.n0)
        assert_close(g[:dimension, i], slope, rtol=1e-10, atol=1e-9, what=f"corrected gradient, stretch {stretch}")
    symmetric = _gradient(ops.GRADIENT_SYMMETRIC, field, stretched, re, table, count, c, n)
    assert abs(symmetric[dimension - 1, i] / slope[-1] - 1.0) > 0.01


def test_corrected_gradient_matches_reference(disordered):
    """Against numpy: ``M_i^-1 sum (f_i + f_j) r_ij w / r^2`` where the partners' ``sum w``
    reaches ``full_density``, the symmetric form (``D_s/n0``) elsewhere."""
    d = disordered
    pos, n, f, partner, dim = d["pos"], d["n"], d["field"], d["partner"], d["dim"]
    rij, r, mask, w = pair_arrays(pos, d["re"])
    mask = mask & (partner[None, :] == 1)
    weight = np.where(mask, w, 0.0)
    f_pair = weight / np.where(mask, r, 1.0) ** 2
    sums = (rij * ((f[:, None] + f[None, :]) * f_pair)[None]).sum(2)
    moments = np.einsum("aij,bij,ij->iab", rij[:dim], rij[:dim], f_pair)
    full_density = np.median(weight.sum(1))
    expected = dim / d["c"].n0 * sums
    full = weight.sum(1) >= full_density
    expected[:dim, full] = np.linalg.solve(moments[full], sums[:dim, full].T[..., None])[..., 0].T
    out = _corrected(f, pos, d["re"], d["table"], d["count"], d["c"], n, full_density, partner)
    assert 0 < full.sum() < n
    assert_close(out, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max(), what="corrected gradient")


@pytest.mark.parametrize("dimension,re_over_d0", CASES)
def test_cmps_gradient_as_printed_vanishes_for_a_linear_field(dimension, re_over_d0):
    """Eq. (4) with p_hat the neighbourhood minimum: for a linear field on the lattice,
    (p_i + p_j) - (p_hat_i + p_hat_j) is the same constant for every pair, so the sum
    vanishes by symmetry. Documented in docs/solver.md; why the stabilised variant uses
    the symmetric form instead."""
    pos, re, table, count, c, n = _setup(dimension, re_over_d0)
    field = 5.0 + 3.0 * pos[0] - 2.0 * pos[1]
    p_hat = np.zeros(n)
    ones = np.ones(n, np.uint8)
    ops.neighbour_minimum(field, pos, n, table, count, re, ones, ones, p_hat)
    g = _gradient(ops.GRADIENT_CMPS, field, pos, re, table, count, c, n, p_hat)
    i = interior_index(pos, dimension)
    assert_close(g[:, i], 0.0, atol=1e-9, what="CMPS gradient of a linear field")
    # with a uniform p_hat it is the symmetric form, which is exact
    uniform = np.full(n, field.min())
    g = _gradient(ops.GRADIENT_CMPS, field, pos, re, table, count, c, n, uniform)
    assert_close(g[:2, i], [3.0, -2.0], rtol=1e-10, what="CMPS with uniform p_hat")


# Laplacian of x^2 (exact value 2) on the perfect lattice, SPEC section 2.
EXPECTED_LAPLACIAN = {
    (LaplacianModel.STANDARD, 2, 2.1): 2.0,
    (LaplacianModel.STANDARD, 2, 3.1): 2.0,
    (LaplacianModel.STANDARD, 3, 2.1): 2.0,
    (LaplacianModel.STANDARD, 3, 2.4): 2.0,
    (LaplacianModel.HIGHER_ORDER, 2, 2.1): 4.2524,  # SPEC: 4.25
    (LaplacianModel.HIGHER_ORDER, 2, 3.1): 3.71,  # SPEC: 3.71
    (LaplacianModel.HIGHER_ORDER, 3, 2.4): 2.3034,  # SPEC: 2.30
    (LaplacianModel.HIGHER_ORDER, 3, 2.1): 2.15,  # SPEC: 2.15
    (LaplacianModel.HIGHER_ORDER_NORMALISED, 2, 2.1): 2.0,
    (LaplacianModel.HIGHER_ORDER_NORMALISED, 2, 3.1): 2.0,
    (LaplacianModel.HIGHER_ORDER_NORMALISED, 3, 2.1): 2.0,
    (LaplacianModel.HIGHER_ORDER_NORMALISED, 3, 2.4): 2.0,
}


@pytest.mark.parametrize("key", list(EXPECTED_LAPLACIAN), ids=lambda k: f"{k[0].value}-{k[1]}D-re{k[2]}")
def test_laplacian_of_quadratic_on_lattice(key):
    model, dimension, re_over_d0 = key
    pos, re, table, count, c, n = _setup(dimension, re_over_d0)
    field = pos[0] ** 2
    code, coefficient = laplacian_setup(model, c)
    out = np.zeros(n)
    ones = np.ones(n, np.uint8)
    ops.laplacian_scalar(field, pos, n, table, count, re, coefficient, code, ones, ones, out)
    i = interior_index(pos, dimension)
    tolerance = 1e-9 if EXPECTED_LAPLACIAN[key] == 2.0 else 0.006  # SPEC quotes 2-3 digits
    assert_close(out[i], EXPECTED_LAPLACIAN[key], atol=tolerance, what=f"{model.value} Laplacian of x^2")
    # the vector (viscous) form with nu = 1 is the same operator component-wise
    vel = np.zeros((3, n))
    vel[0] = field
    acc = np.zeros((3, n))
    ops.viscous_acceleration(vel, np.ones(n), ones, pos, n, table, count, re, coefficient, code, ones, ones, acc)
    assert_close(acc[0, i], out[i], rtol=1e-12, what="viscous Laplacian")


# ---------------------------------------------------------------- numpy references
@pytest.fixture(params=[2, 3], ids=["2D", "3D"])
def disordered(request):
    dimension = request.param
    pos, re, table, count, c, n = _setup(dimension, 2.1 if dimension == 2 else 2.4, jitter=0.2)
    rng = np.random.default_rng(11)
    return dict(dim=dimension, pos=pos, re=re, table=table, count=count, c=c, n=n,
                field=rng.normal(size=n), vel=np.vstack([rng.normal(size=(dimension, n)), np.zeros((3 - dimension, n))]),
                partner=(rng.uniform(size=n) > 0.2).astype(np.uint8))


def test_number_density_matches_reference(disordered):
    d = disordered
    out = np.zeros(d["n"])
    ops.number_density(d["pos"], d["n"], d["table"], d["count"], d["re"], np.ones(d["n"], np.uint8), out)
    _, _, _, w = pair_arrays(d["pos"], d["re"])
    assert_close(out, w.sum(1), rtol=1e-12, what="number density")


@pytest.mark.parametrize("model", [0, 1, 2], ids=["standard", "cmps", "symmetric"])
def test_gradient_matches_reference(disordered, model):
    d = disordered
    pos, n, f, partner = d["pos"], d["n"], d["field"], d["partner"]
    rij, r, mask, w = pair_arrays(pos, d["re"])
    mask = mask & (partner[None, :] == 1)
    p_hat = np.array([min(f[i], f[mask[i]].min(initial=np.inf)) for i in range(n)])
    if model == 0:
        value = f[None, :] - p_hat[:, None]
    elif model == 1:
        value = f[:, None] + f[None, :] - p_hat[:, None] - p_hat[None, :]
    else:
        value = f[:, None] + f[None, :]
    coef = np.where(mask, value * w / np.where(mask, r, 1.0) ** 2, 0.0)
    expected = d["dim"] / d["c"].n0 * (rij * coef[None]).sum(2)
    ph = np.zeros(n)
    ones = np.ones(n, np.uint8)
    ops.neighbour_minimum(f, pos, n, d["table"], d["count"], d["re"], partner, ones, ph)
    assert_close(ph, p_hat, rtol=0, atol=0, what="p_hat")
    out = np.zeros((3, n))
    ops.gradient(f, ph, pos, n, d["table"], d["count"], d["re"], d["dim"] / d["c"].n0, model, partner, ones, out)
    assert_close(out, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max(), what="gradient")


@pytest.mark.parametrize("model", [0, 1], ids=["standard", "higher-order"])
def test_viscous_acceleration_matches_reference(disordered, model):
    d = disordered
    pos, n, vel, partner = d["pos"], d["n"], d["vel"], d["partner"]
    rng = np.random.default_rng(5)
    nu = rng.uniform(1e-6, 1e-3, n)
    own = (rng.uniform(size=n) > 0.3).astype(np.uint8)
    rij, r, mask, w = pair_arrays(pos, d["re"])
    mask = mask & (partner[None, :] == 1)
    weight = w if model == 0 else np.where(mask, d["re"] / np.where(mask, r, 1.0) ** 3, 0.0)
    nu_ij = np.where(own[None, :] == 1, 0.5 * (nu[:, None] + nu[None, :]), nu[:, None])
    coef = np.where(mask, weight * nu_ij, 0.0)
    expected = 1.7 * ((vel[:, None, :] - vel[:, :, None]) * coef[None]).sum(2)
    out = np.zeros((3, n))
    ones = np.ones(n, np.uint8)
    ops.viscous_acceleration(vel, nu, own, pos, n, d["table"], d["count"], d["re"], 1.7, model, partner, ones, out)
    assert_close(out, expected, rtol=1e-9, atol=1e-12, what="viscous acceleration")


def test_density_rate_is_exact_derivative_of_number_density(disordered):
    """The HS rate -sum re (r_ij . u_ij)/r^3 is d/dt sum w: check by a finite difference."""
    d = disordered
    pos, n, vel = d["pos"], d["n"], d["vel"] * 0.01
    ones = np.ones(n, np.uint8)
    zeros = np.zeros(n, np.uint8)
    ngeo = np.zeros(n)
    rate = np.zeros(n)
    k.density_geometric_and_rate(pos, vel, np.zeros(n), n, d["table"], d["count"], d["re"], 0.0, 0.0, 0.0, 0.0,
                                 zeros, ones, np.zeros(n), ngeo, rate)
    h = 1e-4
    plus = np.zeros(n)
    minus = np.zeros(n)
    ops.number_density(pos + h * vel, n, d["table"], d["count"], d["re"], ones, plus)
    ops.number_density(pos - h * vel, n, d["table"], d["count"], d["re"], ones, minus)
    fd = (plus - minus) / (2 * h)
    # pairs crossing r = re during the difference are rare; compare where none does
    assert_close(np.median(np.abs(rate - fd)), 0.0, atol=1e-6 * np.abs(fd).max(), what="HS rate")
    assert np.mean(np.abs(rate - fd) < 1e-6 * np.abs(fd).max()) > 0.95


def test_diffusion_leaves_a_hydrostatic_density_field_unchanged(disordered):
    """The diffusive correction acts on the deviation from hydrostatic only."""
    d = disordered
    pos, n = d["pos"], d["n"]
    h = np.array([0.0, -3.0, 0.0]) if d["dim"] == 2 else np.array([0.0, 0.0, -3.0])
    nfield = 6.5 + h @ pos
    ones = np.ones(n, np.uint8)
    rate = np.zeros(n)
    ngeo = np.zeros(n)
    k.density_geometric_and_rate(pos, np.zeros((3, n)), nfield, n, d["table"], d["count"], d["re"], 1.0,
                                 h[0], h[1], h[2], ones, ones, np.zeros(n), ngeo, rate)
    assert_close(rate, 0.0, atol=1e-10, what="diffusion of a hydrostatic field")


# ---------------------------------------------------------------- conservation
def test_symmetric_gradient_and_viscosity_conserve_momentum(disordered):
    d = disordered
    pos, n, f = d["pos"], d["n"], d["field"]
    ones = np.ones(n, np.uint8)
    g = np.zeros((3, n))
    ops.gradient(f, np.zeros(n), pos, n, d["table"], d["count"], d["re"], 1.0, ops.GRADIENT_SYMMETRIC, ones, ones, g)
    assert_close(g.sum(1), 0.0, atol=1e-10 * np.abs(g).sum(), what="sum of symmetric pressure forces")
    acc = np.zeros((3, n))
    ops.viscous_acceleration(d["vel"], np.full(n, 1e-3), ones, pos, n, d["table"], d["count"], d["re"], 1.0, 1,
                             ones, ones, acc)
    assert_close(acc.sum(1), 0.0, atol=1e-10 * np.abs(acc).sum(), what="sum of viscous forces")


def test_collisions_conserve_momentum_and_separate_pairs(disordered):
    d = disordered
    pos, n = d["pos"], d["n"]
    ones = np.ones(n, np.uint8)
    zeros = np.zeros(n, np.uint8)
    dv = np.zeros((3, n))
    water = np.full(n, 1000.0)
    step_kernels.collision_impulses(d["vel"], pos, water, n, d["table"], d["count"], 0.9 * 0.01, 0.9 * 0.01, 0.2, 0.0, ones, zeros,
                                    dv)
    assert np.abs(dv).sum() > 0  # the jittered set has approaching close pairs
    assert_close(dv.sum(1), 0.0, atol=1e-12 * np.abs(dv).sum(), what="collision impulses")
    # two phases (mode A): every other particle sediment; the heavier one takes the smaller share
    rho = np.where(np.arange(n) % 2 == 0, 1000.0, 2650.0)
    step_kernels.collision_impulses(d["vel"], pos, rho, n, d["table"], d["count"], 0.9 * 0.01, 0.9 * 0.01, 0.2, 0.0, ones, zeros,
                                    dv)
    momentum = (rho * dv).sum(1)
    assert_close(momentum, 0.0, atol=1e-12 * (rho * np.abs(dv)).sum(), what="two-phase collision momentum")
    # an isolated head-on pair, water against sediment: the approach reverses to -e times itself
    pair = np.zeros((3, 2))
    pair[0, 1] = 0.004
    vel = np.zeros((3, 2))
    vel[0] = (1.0, -0.5)  # approaching at 1.5 m/s
    rho2 = np.array([1000.0, 2650.0])
    out = np.zeros((3, 2))
    step_kernels.collision_impulses(vel, pair, rho2, 2, np.array([[1], [0]], np.int32), np.array([1, 1], np.int32), 0.005,
                                    0.005, 0.2, 0.0, np.ones(2, np.uint8), np.zeros(2, np.uint8), out)
    after = vel + out
    assert_close(after[0, 1] - after[0, 0], 0.2 * 1.5, atol=1e-12, what="separation speed e * approach")
    assert_close((rho2 * after[0]).sum(), (rho2 * vel[0]).sum(), atol=1e-9, what="pair momentum")
    # the look-ahead (mode A): 5.5 mm apart (collision distance 5 mm), closing 1 mm per step
    pair[0, 1] = 0.0055
    vel[0] = (0.5, 0.0)  # 0.5 m/s over dt = 2e-3 s: 1 mm closer
    for lookahead, expect in ((0.0, False), (2.0e-3, True)):
        step_kernels.collision_impulses(vel, pair, rho2, 2, np.array([[1], [0]], np.int32), np.array([1, 1], np.int32),
                                        0.005, 0.005, 0.2, lookahead, np.ones(2, np.uint8), np.zeros(2, np.uint8), out)
        assert (np.abs(out).sum() > 0) == expect, f"look-ahead {lookahead} s"
