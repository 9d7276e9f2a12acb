"""The frictional stress (mu(I) and the Takahashi-Tsujimoto skeleton stress) and its
implicit viscous step: the kernels against numpy references, the scene's refusals, and
the properties the implicit step must have (momentum, rigid limit)."""
from __future__ import annotations

import math
import re

import numpy as np
import pytest

from helpers import MINIMAL_SCENE, assert_close, interior_index, lattice, neighbour_table
from solver.kernels import stress as k
from solver.lattice import mps_constants
from solver.run import Simulation
from solver.scene import FrictionModel, SceneError, load_scene, loads_scene

MU_S, MU_2, I0, D, RHO_GRAIN = 0.382, 0.644, 0.279, 1.0e-3, 2500.0
NO_PORE_PRESSURE = np.zeros(1)


def mu_of_i_reference(shear_rate, pressure):
    """Jop, Forterre & Pouliquen (2006): mu_s + (mu_2 - mu_s)/(I0/I + 1)."""
    inertial = shear_rate * D / math.sqrt(pressure / RHO_GRAIN)
    return MU_S + (MU_2 - MU_S) / (I0 / inertial + 1.0) if inertial > 0 else MU_S


@pytest.mark.parametrize("shear_rate, pressure", [(0.0, 100.0), (1.0, 100.0), (50.0, 100.0), (1e4, 1.0), (10.0, 5e3)])
def test_mu_of_i_follows_the_published_form(shear_rate, pressure):
    got = k.friction_coefficient(k.FRICTION_MU_I, shear_rate, pressure, MU_S, MU_2, I0, D, RHO_GRAIN)
    assert_close(got, mu_of_i_reference(shear_rate, pressure), rtol=1e-12, what="mu(I)")
    assert MU_S <= got <= MU_2


def test_mu_of_i_is_mu_2_without_pressure_and_the_skeleton_friction_is_constant():
    assert k.friction_coefficient(k.FRICTION_MU_I, 3.0, 0.0, MU_S, MU_2, I0, D, RHO_GRAIN) == MU_2
    tan_phi = math.tan(math.radians(35.0))
    for rate in (0.0, 1.0, 1e3):
        assert k.friction_coefficient(k.FRICTION_SKELETON, rate, 50.0, tan_phi, MU_2, I0, D, RHO_GRAIN) == tan_phi


@pytest.mark.parametrize("c, expected", [(0.3, 0.0), (0.5, 0.0), (0.55, 0.5 ** 0.2), (0.6, 1.0), (0.7, 1.0)])
def test_skeleton_share_of_the_pressure(c, expected):
    assert_close(k.skeleton_share(c, 0.5, 0.6), expected, rtol=1e-12, what=f"share at C = {c}")


def _shear_lattice(dimension, rate):
    d0 = 0.01
    pos = lattice(dimension, d0, 9)
    vel = np.zeros_like(pos)
    vel[0] = rate * pos[dimension - 1]  # u = rate * z: |gamma_dot| = rate
    return d0, pos, vel


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("model", [k.FRICTION_MU_I, k.FRICTION_SKELETON])
def test_frictional_viscosity_of_a_simple_shear(dimension, model):
    """On a perfect lattice the MPS gradient of a linear field is exact in the interior, so
    an interior particle's viscosity is the formula's at |gamma_dot| = rate."""
    rate, lam, cap = 20.0, 0.01, 1e3
    d0, pos, vel = _shear_lattice(dimension, rate)
    c = mps_constants(dimension, d0, 2.1 * d0)
    n = pos.shape[1]
    table, count = neighbour_table(pos, c.re_m)
    pressure = np.full(n, 800.0)
    rho = np.full(n, 1500.0)
    ones = np.ones(n, np.uint8)
    out = np.zeros(n)
    conc = np.array([0.58])
    k.frictional_viscosity(vel, pos, pressure, NO_PORE_PRESSURE, rho, conc, n, table, count, c.re_m, dimension / c.n0,
                           ones, ones, ones, model, MU_S, MU_2, I0, D, RHO_GRAIN, 0.5, 0.6, lam, cap, out)
    i = interior_index(pos, dimension)
    p_eff = 800.0 * (k.skeleton_share(0.58, 0.5, 0.6) if model == k.FRICTION_SKELETON else 1.0)
    mu = mu_of_i_reference(rate, p_eff) if model == k.FRICTION_MU_I else MU_S
    assert_close(out[i], mu * p_eff / (1500.0 * math.sqrt(rate ** 2 + lam ** 2)), rtol=1e-9,
                 what="viscosity of the interior particle")


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_corrected_shear_rate_is_exact_for_a_linear_flow_on_a_disordered_set(dimension):
    """A linear velocity field ``u = A x`` on a lattice jittered by 0.15 d0: with the
    moment-matrix correction every particle whose partners' ``sum w`` reaches the threshold
    sees ``|gamma_dot| = sqrt(2 S:S)`` of ``A`` to rounding; the plain MPS gradient misses it
    by more than 1 % somewhere among them, and below the threshold (the set's rim) the
    corrected kernel gives the plain value."""
    d0 = 0.01
    pos = lattice(dimension, d0, 9 if dimension == 2 else 7, jitter=0.15, seed=3)
    n = pos.shape[1]
    grad = np.array([[0.3, 12.0, -1.0], [2.0, -0.4, 0.5], [0.7, -3.0, 0.1]])
    grad[dimension:, :] = 0.0
    grad[:, dimension:] = 0.0
    vel = np.ascontiguousarray(grad @ pos)
    strain = 0.5 * (grad + grad.T)
    exact = math.sqrt(2.0 * (strain * strain).sum())
    c = mps_constants(dimension, d0, 2.1 * d0)
    table, count = neighbour_table(pos, c.re_m)
    ones = np.ones(n, np.uint8)
    full_density = 0.97 * c.n0
    plain, corrected = np.zeros(n), np.zeros(n)
    k.shear_rate(vel, pos, n, table, count, c.re_m, dimension / c.n0, ones, ones, plain)
    k.shear_rate(vel, pos, n, table, count, c.re_m, dimension / c.n0, ones, ones, corrected, None, full_density)
    rij = pos[:, None, :] - pos[:, :, None]
    r = np.sqrt((rij ** 2).sum(0))
    weight = np.where((r > 0) & (r < c.re_m), c.re_m / np.where(r > 0, r, 1.0) - 1.0, 0.0)
    full = weight.sum(1) >= full_density
    assert 0 < full.sum() < n
    assert_close(corrected[full], np.full(full.sum(), exact), rtol=1e-9, what="corrected shear rate")
    assert np.abs(plain[full] / exact - 1.0).max() > 0.01
    assert_close(corrected[~full], plain[~full], rtol=1e-12, what="below the threshold: the plain shear rate")


def test_frictional_viscosity_is_capped_at_rest_and_zero_without_pressure():
    d0, pos, vel = _shear_lattice(2, 0.0)
    c = mps_constants(2, d0, 2.1 * d0)
    n = pos.shape[1]
    table, count = neighbour_table(pos, c.re_m)
    ones = np.ones(n, np.uint8)
    pressure = np.where(np.arange(n) % 2 == 0, 1000.0, -5.0)
    out = np.zeros(n)
    k.frictional_viscosity(vel, pos, pressure, NO_PORE_PRESSURE, np.full(n, 1500.0), np.array([0.55]), n, table,
                           count, c.re_m, 2 / c.n0, ones, ones, ones, k.FRICTION_MU_I, MU_S, MU_2, I0, D, RHO_GRAIN,
                           0.5, 0.6, 1e-2, 7.0, out)
    assert np.all(out[::2] == 7.0)  # mu_s p / (rho lambda) = 25 m^2/s: capped
    assert np.all(out[1::2] == 0.0)  # negative pressure: no friction


def test_the_friction_acts_on_the_pressure_less_the_pore_pressure():
    """With a pore pressure the skeleton carries ``p - p_pore``; where the pore water
    carries the whole pressure the skeleton carries nothing."""
    rate, lam, cap = 20.0, 0.01, 1e3
    d0, pos, vel = _shear_lattice(2, rate)
    c = mps_constants(2, d0, 2.1 * d0)
    n = pos.shape[1]
    table, count = neighbour_table(pos, c.re_m)
    ones = np.ones(n, np.uint8)
    pressure = np.full(n, 800.0)
    pore = np.where(np.arange(n) % 2 == 0, 300.0, 900.0)
    out = np.zeros(n)
    k.frictional_viscosity(vel, pos, pressure, pore, np.full(n, 1500.0), np.array([0.55]), n, table, count, c.re_m,
                           2 / c.n0, ones, ones, ones, k.FRICTION_MU_I, MU_S, MU_2, I0, D, RHO_GRAIN, 0.5, 0.6,
                           lam, cap, out)
    i = interior_index(pos, 2)
    assert i % 2 == 0, "the interior particle is one with the lower pore pressure"
    assert_close(out[i], mu_of_i_reference(rate, 500.0) * 500.0 / (1500.0 * math.sqrt(rate ** 2 + lam ** 2)),
                 rtol=1e-9, what="viscosity on the effective pressure 800 - 300 Pa")
    assert np.all(out[1::2] == 0.0)  # pore pressure above the pressure: no skeleton load


def test_a_particle_held_by_a_bed_keeps_its_own_viscosity():
    """Only moving particles take the frictional viscosity: a held bed particle at rest
    would otherwise carry the capped viscosity of a material below its yield and glue the
    flow over it through the pairwise mean."""
    d0, pos, vel = _shear_lattice(2, 0.0)
    c = mps_constants(2, d0, 2.1 * d0)
    n = pos.shape[1]
    table, count = neighbour_table(pos, c.re_m)
    ones = np.ones(n, np.uint8)
    moving = (np.arange(n) % 3 != 0).astype(np.uint8)
    out = np.full(n, 1e-6)
    k.frictional_viscosity(vel, pos, np.full(n, 1000.0), NO_PORE_PRESSURE, np.full(n, 1500.0), np.array([0.55]), n,
                           table, count, c.re_m, 2 / c.n0, ones, ones, moving, k.FRICTION_MU_I, MU_S, MU_2, I0, D,
                           RHO_GRAIN, 0.5, 0.6, 1e-2, 7.0, out)
    assert np.all(out[moving == 0] == 1e-6)
    assert np.all(out[moving == 1] == 7.0 + 1e-6)


def test_the_pore_pressure_is_hydrostatic_under_each_stack_top():
    """Columns of a bed under water, one of them with a drop above a gap: each particle's
    pore pressure is ``rho g (h_top - h)`` with the top of its own stack."""
    d0, rho, g = 0.01, 1000.0, 9.81
    x, y = np.meshgrid(np.arange(6) * d0, np.arange(10) * d0, indexing="ij")
    x, y = x.ravel(), y.ravel()
    top = np.full(x.size, 9 * d0)
    x = np.append(x, [2 * d0, 2 * d0])  # a drop of two particles 4 d0 above column 2
    y = np.append(y, [13 * d0, 14 * d0])
    top = np.append(top, [14 * d0, 14 * d0])
    column = np.floor(x / (2 * d0) + 1e-9).astype(np.int64)
    order = np.lexsort((y, column))
    out = np.full(x.size, np.nan)
    k.hydrostatic_pore_pressure(y, order, column, 2.1 * d0, rho, g, out)
    np.testing.assert_allclose(out, rho * g * (top - y), rtol=0, atol=1e-9)


def test_in_mode_a_the_skeleton_is_saturated_by_the_scene_liquid_unless_told():
    """Mode A: saturated by its liquid by default; mode B: the mixture's whole pressure."""
    scene = load_scene("settling-tank", ["physics.frictional_stress=true"])
    assert scene.frictional_stress.pore_fluid_density_kg_per_m3 == 1000.0
    dry = load_scene("settling-tank", ["physics.frictional_stress=true", "frictional_stress.pore_fluid_density=0"])
    assert dry.frictional_stress.pore_fluid_density_kg_per_m3 == 0.0
    with pytest.raises(SceneError, match=re.escape("'frictional_stress.pore_fluid_density' = -1.0 is out of range")):
        load_scene("settling-tank", ["physics.frictional_stress=true", "frictional_stress.pore_fluid_density=-1"])
    explicit = load_scene("granular-collapse-2d")
    assert explicit.frictional_stress.pore_fluid_density_kg_per_m3 == 0.0  # mode B: the whole pressure


def test_in_mode_a_the_skeleton_takes_the_concentration_scale_of_the_solid_phase():
    """Mode A's C_i is scaled by collisional_stress.max_concentration (packed: C = C*), so
    the skeleton stress's C* is that one, the collisional stress on or not."""
    scene = load_scene("settling-tank", ["physics.frictional_stress=true", "collisional_stress.max_concentration=0.58",
                                         "frictional_stress.model='takahashi-tsujimoto-1997'"])
    assert not scene.physics.collisional_stress
    assert scene.frictional_stress.max_concentration == 0.58
    with pytest.raises(SceneError, match=re.escape("'frictional_stress.max_concentration' = 0.6 differs from "
                                                   "'collisional_stress.max_concentration' = 0.58: it scales")):
        load_scene("settling-tank", ["physics.frictional_stress=true", "collisional_stress.max_concentration=0.58",
                                     "frictional_stress.max_concentration=0.6"])


def test_mode_a_takes_the_pore_pressure_under_the_stack_of_grains_and_water():
    """settling-tank (grains beside water, both 0.2 m deep): the frictional term's pore
    pressure is the water's ``rho_w g (h_top - h)`` at every grain and water particle, 0 at
    the walls; with the term's effective pressure a grain at depth ``d`` under a
    hydrostatic pressure ``rho_s g d`` carries ``(rho_s - rho_w) g d``."""
    sim = Simulation(load_scene("settling-tank", ["physics.frictional_stress=true"]))
    s, c = sim.state, sim.integrator.constants
    term = next(t for t in sim.integrator.physics.viscosity_terms if hasattr(t, "pore_pressure"))
    n = s.n_active
    moving = s.is_fluid[:n] == 1
    solid = moving & (s.is_solid[:n] == 1)
    assert solid.any() and (moving & ~solid).any(), "the scene has grains and water"
    g = term.gravity_normal_m_per_s2
    assert g == 9.81
    y = s.position[1, :n]
    top = y[moving].max()
    pore = term.pore_pressure(s, c)[:n]
    np.testing.assert_allclose(pore[moving], 1000.0 * g * (top - y[moving]), rtol=1e-12, atol=1e-9)
    assert np.all(pore[~moving] == 0.0)
    grains = s.density[:n][solid]
    effective = grains * g * (top - y[solid]) - pore[solid]
    np.testing.assert_allclose(effective, (grains - 1000.0) * g * (top - y[solid]), rtol=1e-12, atol=1e-9)


def test_in_3d_the_pore_pressure_stacks_are_columns_over_the_plane():
    """column-collapse-3d's cube of mixture, saturated: every mixture particle's pore
    pressure is ``rho g (h_top - h)`` with the cube's top, the walls' 0."""
    sim = Simulation(load_scene("column-collapse-3d", ["physics.frictional_stress=true",
                                                       "frictional_stress.pore_fluid_density=1000"]))
    s, c = sim.state, sim.integrator.constants
    term = next(t for t in sim.integrator.physics.viscosity_terms if hasattr(t, "pore_pressure"))
    n = s.n_active
    fluid = s.is_fluid[:n] == 1
    z = s.position[2, :n]
    pore = term.pore_pressure(s, c)[:n]
    np.testing.assert_allclose(pore[fluid], 1000.0 * 9.81 * (z[fluid].max() - z[fluid]), rtol=1e-12, atol=1e-9)
    assert np.all(pore[~fluid] == 0.0)


@pytest.mark.parametrize("override, words", [
    ("frictional_stress.mu_2=0.2", "'frictional_stress.mu_2' = 0.2 is below 'frictional_stress.mu_s'"),
    ("frictional_stress.i0=-0.1", "'frictional_stress.i0' = -0.1 is out of range"),
    ("frictional_stress.friction_angle_deg=90", "'frictional_stress.friction_angle_deg' = 90.0 is out of range"),
    ("frictional_stress.friction_angle_deg=0", "'frictional_stress.friction_angle_deg' = 0.0 is out of range"),
    ("frictional_stress.model='coulomb'", "'frictional_stress.model' = 'coulomb' is not allowed"),
])
def test_bad_frictional_parameters_are_refused_naming_the_key(override, words):
    with pytest.raises(SceneError, match=re.escape(words)):
        load_scene("granular-collapse-2d", [override])


def test_a_skeleton_stress_that_carries_nothing_is_refused():
    base = ["frictional_stress.model='takahashi-tsujimoto-1997'"]
    with pytest.raises(SceneError, match="'frictional_stress.concentration' = 0.45 is not above"):
        load_scene("granular-collapse-2d", base + ["frictional_stress.concentration=0.45"])
    with pytest.raises(SceneError, match="'frictional_stress.threshold_concentration' = 0.6 must be below"):
        load_scene("granular-collapse-2d", base + ["frictional_stress.threshold_concentration=0.6"])
    scene = load_scene("granular-collapse-2d", base)
    assert scene.frictional_stress.model is FrictionModel.TAKAHASHI_TSUJIMOTO_1997


def test_with_the_collisional_stress_the_mixture_is_given_once():
    """Mode B: the skeleton takes the collisional stress's C and C*; other values given
    for the same mixture are refused, naming both keys."""
    both = ["physics.collisional_stress=true", "collisional_stress.concentration=0.52",
            "frictional_stress.model='takahashi-tsujimoto-1997'"]
    scene = load_scene("granular-collapse-2d", both)
    assert scene.frictional_stress.concentration == 0.52
    assert scene.frictional_stress.max_concentration == scene.collisional_stress.max_concentration
    with pytest.raises(SceneError, match="'frictional_stress.concentration' = 0.53 differs from "
                                         "'collisional_stress.concentration' = 0.52"):
        load_scene("granular-collapse-2d", both + ["frictional_stress.concentration=0.53"])
    assert load_scene("granular-collapse-2d", both + ["frictional_stress.concentration=0.52"]).frictional_stress


def test_the_semi_implicit_mode_needs_a_solid_phase_for_the_frictional_stress():
    with pytest.raises(SceneError, match="no material has phase = 'solid'"):
        load_scene("dam-break-2d-semi-implicit", ["physics.frictional_stress=true"])
    scene = load_scene("settling-tank", ["physics.frictional_stress=true"])
    assert scene.frictional_stress is not None


def test_the_term_is_off_unless_a_scene_enables_it():
    from solver.physics import build_physics

    names = build_physics(loads_scene(MINIMAL_SCENE)).names
    assert not any("MuI" in n or "Skeleton" in n or "Implicit" in n for n in names)
    names = build_physics(load_scene("granular-collapse-2d")).names
    assert "JopForterrePouliquen2006MuI" in names and "ImplicitViscousDiffusion" in names
    names = build_physics(load_scene("settling-tank", ["physics.frictional_stress=true",
                                                       "frictional_stress.model='takahashi-tsujimoto-1997'"])).names
    assert "TakahashiTsujimoto1997SkeletonStress" in names and "ImplicitViscousDiffusion" in names


def test_the_corrected_shear_rate_is_a_key_of_the_frictional_stress():
    """``frictional_stress.shear_rate = 'corrected'`` gives the term the threshold of the
    corrected velocity gradient (``numerics.beta``); by default the MPS gradient; another
    value is refused naming the key."""
    from solver.physics import build_physics

    plain = build_physics(load_scene("granular-collapse-2d")).viscosity_terms[-1]
    assert plain.corrected_beta is None
    scene = load_scene("granular-collapse-2d", ["frictional_stress.shear_rate='corrected'"])
    corrected = build_physics(scene).viscosity_terms[-1]
    assert corrected.corrected_beta == scene.numerics.beta
    with pytest.raises(SceneError, match=re.escape("'frictional_stress.shear_rate' = 'smooth' is not allowed")):
        load_scene("granular-collapse-2d", ["frictional_stress.shear_rate='smooth'"])


def _viscous_rows(pos, c, tensor):
    """``L phi`` of the implicit step's matrix (``dt = nu = 1``, every particle a row, all
    partners): ``(phi - A phi) / dt`` per row is returned as the operator, as a function."""
    from solver.kernels import viscous_matrix as vm

    n = pos.shape[1]
    table, count = neighbour_table(pos, c.re_m * 1.05)
    ones = np.ones(n, np.uint8)
    row_of = np.arange(n, dtype=np.int64)
    indptr = np.concatenate([[0], np.cumsum(count.astype(np.int64) + 1)])
    row_end = np.empty(n, np.int64)
    indices, data = np.empty(indptr[-1], np.int64), np.empty(indptr[-1])
    zeros3 = np.zeros((3, n))
    vm.assemble(zeros3, zeros3, np.ones(n), ones, pos, n, table, count, c.re_m, c.laplacian_coefficient, 1.0, ones,
                row_of, indptr, row_end, indices, data, np.zeros((3, n)), None, tensor)

    def apply(phi):
        out = np.empty(n)
        for r in range(n):
            out[r] = phi[r] - sum(data[k] * phi[indices[k]] for k in range(indptr[r], row_end[r]))
        return out
    return apply, table, count


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_corrected_viscous_laplacian_is_exact_for_a_quadratic_field_on_a_stretched_lattice(dimension):
    """A lattice stretched by 3 % along the last axis (the sheared layer's particles are
    closer along the flow than across it): with the pair weights corrected by the fourth
    moments, the implicit step's Laplacian of a quadratic field is its exact ``tr(H)`` at
    the particles whose neighbours all have a full neighbourhood, to rounding; the
    standard Laplacian misses it by more than 0.5 %. On the unstretched lattice the
    correction is the identity."""
    from solver.kernels import viscous_matrix as vm

    d0 = 0.01
    cells = 11 if dimension == 2 else 9
    c = mps_constants(dimension, d0, 2.1 * d0)
    hessian = np.array([[2.0, 0.6, -0.4], [0.6, -1.0, 0.3], [-0.4, 0.3, 3.0]])[:dimension, :dimension]
    for stretch in (1.0, 1.03):
        pos = lattice(dimension, d0, cells)
        pos[dimension - 1] *= stretch
        n = pos.shape[1]
        ones = np.ones(n, np.uint8)
        table, count = neighbour_table(pos, c.re_m * 1.05)
        moments, weight_sum, tensor = np.zeros((n, 15)), np.zeros(n), np.zeros((6, n))
        vm.fourth_moments(pos, n, table, count, c.re_m, ones, ones, moments, weight_sum)
        full_density = (1.0 - 1e-9) * weight_sum.max()  # the particles with every lattice neighbour
        vm.laplacian_tensors(moments, weight_sum, n, ones, full_density, 2.0 / c.laplacian_coefficient, dimension,
                             tensor)
        full = weight_sum >= full_density
        deep = np.array([full[table[i, :count[i]]].all() and full[i] for i in range(n)])
        assert deep.sum() >= 1
        x = pos[:dimension]
        phi = 0.5 * np.einsum("ai,ab,bi->i", x, hessian, x) + 0.7 * x[0] - 0.2
        corrected, _, _ = _viscous_rows(pos, c, tensor)
        standard, _, _ = _viscous_rows(pos, c, None)
        exact = np.trace(hessian)
        assert_close(corrected(phi)[deep], np.full(deep.sum(), exact), rtol=1e-9,
                     what=f"corrected Laplacian, stretch {stretch}")
        if stretch == 1.0:
            identity = np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
            assert_close(tensor[:, full].T, np.tile(identity, (full.sum(), 1)), atol=1e-9,
                         what="the correction on a lattice")
        else:
            assert np.abs(standard(phi)[deep] / exact - 1.0).max() > 0.005
        assert (tensor[:, ~full] == np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0])[:, None]).all()


def test_the_laplacian_tensor_is_trusted_only_with_its_eigenvalues_between_half_and_two():
    """The fourth moments' tensor is used only where every eigenvalue lies in (0.5, 2), so
    that every pair weight ``e^T A e`` stays positive: a tensor whose diagonal and
    off-diagonal entries are each within bounds but which has a negative eigenvalue is
    refused."""
    from solver.kernels.viscous_matrix import _eigenvalues_within

    assert _eigenvalues_within(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]), 0.5, 2.0)
    assert _eigenvalues_within(np.array([1.1, 0.95, 1.0, 0.03, -0.02, 0.01]), 0.5, 2.0)
    assert not _eigenvalues_within(np.array([0.5, 0.5, 0.5, 0.5, -0.5, 0.5]), 0.5, 2.0)  # eigenvalues -0.5, 1, 1
    assert not _eigenvalues_within(np.array([2.5, 1.0, 1.0, 0.0, 0.0, 0.0]), 0.5, 2.0)
    assert not _eigenvalues_within(np.array([0.9, 0.9, 1.0, 0.5, 0.0, 0.0]), 0.5, 2.0)  # 2D block: 0.4 and 1.4


def test_the_corrected_viscous_laplacian_is_a_key_of_the_frictional_stress():
    """``frictional_stress.laplacian = 'corrected'`` gives the implicit step the threshold
    ``numerics.beta``; by default the standard Laplacian; another value is refused naming
    the key."""
    from solver.physics import build_physics

    assert build_physics(load_scene("granular-collapse-2d")).diffusion.corrected_beta is None
    scene = load_scene("granular-collapse-2d", ["frictional_stress.laplacian='corrected'"])
    assert build_physics(scene).diffusion.corrected_beta == scene.numerics.beta
    with pytest.raises(SceneError, match=re.escape("'frictional_stress.laplacian' = 'smooth' is not allowed")):
        load_scene("granular-collapse-2d", ["frictional_stress.laplacian='smooth'"])


def _implicit_step(nu_value, seed=3):
    """One implicit viscous step of a block of fluid particles without walls."""
    from solver.physics.friction import ImplicitViscousDiffusion
    from solver.run import Simulation

    scene = loads_scene(MINIMAL_SCENE.replace('[[bodies]]\ntype = "box"\nmin = [0.0, 0.0]\nmax = [0.5, 0.4]\n', ""))
    sim = Simulation(scene)
    s = sim.state
    n = s.n_active
    rng = np.random.default_rng(seed)
    s.velocity[:2, :n] = rng.normal(size=(2, n))
    s.viscosity[:n] = nu_value
    before = s.velocity[:, :n].copy()
    ImplicitViscousDiffusion().after_predict(s, sim.integrator.neighbours, sim.integrator.constants, 1e-3)
    return before, s.velocity[:, :n].copy()


def test_the_implicit_viscous_step_conserves_momentum():
    before, after = _implicit_step(0.5)
    assert_close(after.sum(axis=1), before.sum(axis=1), atol=1e-5 * np.abs(before).sum(),
                 what="total momentum (equal masses), to the solve's tolerance")
    assert np.abs(after - after.mean(axis=1, keepdims=True)).max() < np.abs(before - before.mean(axis=1, keepdims=True)).max()


def test_a_huge_viscosity_makes_the_block_move_as_one():
    before, after = _implicit_step(1e4)
    spread = np.abs(after[:2] - before[:2].mean(axis=1, keepdims=True)).max()
    assert spread < 1e-2 * np.abs(before[:2]).max(), spread


def test_the_jacobi_cg_solves_each_component_of_a_padded_matrix():
    """Three right-hand sides on one padded SPD matrix (rows with unused room), one of them
    already solved by its first guess: each matches a direct solve to the tolerance, and the
    solved one takes no iteration."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from solver.kernels import viscous_matrix as vm

    rng = np.random.default_rng(5)
    m = 60
    dense = sp.random(m, m, density=0.1, random_state=rng).toarray()
    dense = -np.abs(dense + dense.T)
    np.fill_diagonal(dense, 1.0 - dense.sum(axis=1))  # diagonally dominant M-matrix
    indptr = np.zeros(m + 1, np.int64)
    row_end = np.zeros(m, np.int64)
    indices, data = [], []
    for i in range(m):
        row = [i] + [j for j in np.nonzero(dense[i])[0] if j != i]
        indptr[i] = len(indices)
        indices += row + [0, 0]  # two slots of unused room
        data += [dense[i, j] for j in row] + [np.nan, np.nan]
        row_end[i] = indptr[i] + len(row)
    indptr[m] = len(indices)
    x_true = rng.normal(size=(3, m))
    b = x_true @ dense.T
    x = np.zeros((3, m))
    x[2] = spla.spsolve(sp.csr_matrix(dense), b[2])
    taken = np.zeros(3, np.int64)
    vm.jacobi_cg(indptr, row_end, np.array(indices, np.int64), np.array(data), b, x, 3, 1e-10, 200,
                 *(np.empty((3, m)) for _ in range(4)), taken)
    assert taken[2] == 0 and 0 < taken[0] <= 200 and 0 < taken[1] <= 200, taken
    assert_close(x, x_true, atol=1e-7 * np.abs(x_true).max(), what="the solutions")
