"""The scene format: shipped scenes load, bad input is rejected with a message that
names the key, the value and what is allowed."""
import re

import numpy as np
import pytest

from helpers import MINIMAL_SCENE as MINIMAL
from solver.geometry import KIND_DUMMY, KIND_FLUID, KIND_INFLOW, KIND_WALL, build_particles
from solver.scene import (DensityModel, GradientModel, SceneError, Variant, load_scene, loads_scene,
                          resolve_scene_path, shipped_scene_names)


def test_minimal_scene_defaults():
    s = loads_scene(MINIMAL)
    assert s.dimension == 2 and s.numerics.re_over_d0 == 2.1
    assert s.scheme.variant is Variant.STABILISED and s.scheme.density is DensityModel.CONTINUITY
    assert s.gravity.vector(2) == (0.0, -9.81, 0.0)


@pytest.mark.parametrize("name", shipped_scene_names())
def test_every_shipped_scene_loads_and_builds(name):
    scene = load_scene(name)
    particles = build_particles(scene)
    assert particles.count_of(KIND_FLUID) + particles.count_of(KIND_INFLOW) > 0
    assert scene.info.description and scene.info.expected_runtime and scene.info.reproduces


def test_column_collapse_particle_count_matches_report():
    """SPEC section 5: 38,456 particles with walls (8,000 fluid + 13,068 floor + 17,388 walls)."""
    p = build_particles(load_scene("column-collapse-3d"))
    assert p.count == 38456
    assert p.count_of(KIND_FLUID) == 8000
    assert p.count_of(KIND_WALL) + p.count_of(KIND_DUMMY) == 13068 + 17388


def test_report_variant_preset_and_individual_override():
    s = loads_scene(MINIMAL, ["scheme.variant=report"])
    assert s.scheme.density is DensityModel.GEOMETRIC and s.scheme.gradient is GradientModel.STANDARD
    s = loads_scene(MINIMAL, ["scheme.variant=report", "scheme.gradient=symmetric"])
    assert s.scheme.gradient is GradientModel.SYMMETRIC and s.scheme.density is DensityModel.GEOMETRIC


@pytest.mark.parametrize("override,pattern", [
    (["numerics.d0=-0.01"], r"'numerics.d0' = -0.01 is out of range: must be > 0"),
    (["numerics.dzero=0.01"], r"unknown key 'numerics.dzero' in \[numerics\]; allowed keys: .*d0"),
    (["numerics.d0=\"fine\""], r"'numerics.d0' = 'fine' has the wrong type: must be a number"),
    (["scene.dimension=4"], r"'scene.dimension' = 4 is not allowed; allowed: 2, 3"),
    (["scheme.gradient=\"best\""], r"'scheme.gradient' = 'best' is not allowed; allowed: 'standard', 'cmps', 'symmetric'"),
    (["physics.viscosity=1"], r"'physics.viscosity' = 1 has the wrong type: must be true or false"),
    (["bodies.0.material=\"mud\""], r"'bodies\[0\].material' = 'mud' is not defined; defined: water"),
    (["bodies.0.max=[0.2]"], r"'bodies\[0\].max' = \[0.2\] must be a list of 2 numbers"),
    (["bodies.1.slip=\"sticky\""], r"'bodies\[1\].slip.bottom' = 'sticky' is not allowed"),
    (["outputs.fields=[\"vorticity\"]"], r"'outputs.fields' has 'vorticity'; allowed: p, n"),
    (["scheme.variant=report", "scheme.initial_pressure=hydrostatic"], r"needs 'scheme.density' = 'continuity'"),
    (["collisional_stress.concentration=0.6"], r"must be below 'collisional_stress.max_concentration' = 0.55"),
    (["numerics.courant=1.5"], r"'numerics.courant' = 1.5 is out of range: must be <= 1.0"),
    (["bodies.5.max=[1, 1]"], r"'bodies.5' does not exist"),
    (["numerics.d0"], r"must look like KEY=VALUE"),
])
def test_bad_values_name_key_value_and_allowed(override, pattern):
    with pytest.raises(SceneError, match=pattern):
        loads_scene(MINIMAL, override)


def test_overlapping_fluid_blocks_are_rejected():
    text = MINIMAL + '\n[[bodies]]\ntype = "fluid_block"\nmin = [0.1, 0.1]\nmax = [0.3, 0.3]\nmaterial = "water"\n'
    with pytest.raises(SceneError, match=r"fluid blocks overlap: bodies \(min=\[0.0, 0.0\]"):
        loads_scene(text)


def test_fluid_block_overlapping_a_wall_is_rejected():
    with pytest.raises(SceneError, match="overlaps the walls of the box"):
        loads_scene(MINIMAL, ["bodies.0.min=[-0.03, 0.0]"])


def test_empty_fluid_is_rejected():
    text = re.sub(r'\[\[bodies\]\]\ntype = "fluid_block".*?material = "water"\n', "", MINIMAL, flags=re.S)
    with pytest.raises(SceneError, match="the scene has no fluid"):
        loads_scene(text)
    with pytest.raises(SceneError, match="thinner than one particle spacing"):
        loads_scene(MINIMAL, ["bodies.0.max=[0.01, 0.2]"])


def test_unknown_top_level_table_and_bad_toml():
    with pytest.raises(SceneError, match=r"unknown key 'solver' in the top level"):
        loads_scene(MINIMAL + "\n[solver]\nx = 1\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        loads_scene(MINIMAL + "\n[numerics\n")


def test_unknown_scene_name_lists_shipped():
    with pytest.raises(FileNotFoundError, match="shipped: .*dam-break-2d"):
        resolve_scene_path("dam-brake-2d")


def test_overrides_are_recorded_in_source():
    s = loads_scene(MINIMAL, ["numerics.d0=0.01"])
    assert s.numerics.d0_m == 0.01 and s.overrides == ("numerics.d0=0.01",)
    assert "numerics.d0=0.01" in s.source_toml


def test_box_layers_and_slip_flags():
    s = loads_scene(MINIMAL, ['bodies.1.slip={bottom="no-slip", x_min="free-slip", x_max="free-slip"}'])
    p = build_particles(s)
    walls = p.kind == KIND_WALL
    bottom = walls & (p.position_m[1] < 0) & (p.position_m[0] > 0) & (p.position_m[0] < 0.5)
    side = walls & (p.position_m[1] > 0)
    assert p.no_slip[bottom].all() and not p.no_slip[side].any()
    # two wall layers then one dummy layer below the floor
    below = sorted(set(np.round(p.position_m[1][p.position_m[1] < 0], 6)))
    assert below == [-0.05, -0.03, -0.01]
    assert (p.kind[np.isclose(p.position_m[1], -0.05)] == KIND_DUMMY).all()


def test_the_fixed_concentration_bound_applies_to_the_explicit_mode_only():
    """Mode A computes C_i per particle and never uses collisional_stress.concentration."""
    scene = load_scene("settling-tank-stress", ["collisional_stress.max_concentration=0.3"])
    assert scene.collisional_stress.max_concentration == 0.3
    with pytest.raises(SceneError, match="must be below 'collisional_stress.max_concentration'"):
        load_scene("periodic-incline-stress-2d", ["collisional_stress.max_concentration=0.3"])


def test_a_perturbed_start_moves_only_the_flow_particles_by_at_most_its_amplitude():
    """numerics.perturbation_over_d0: every fluid and inflow particle displaced by a seeded
    offset of at most that times d0 per axis (none along z in 2D), walls untouched; the
    same seed gives the same start, another seed another; the default leaves the lattice."""
    def start(*overrides):
        return build_particles(load_scene("dam-break-2d", list(overrides)))

    plain = start()
    d0 = load_scene("dam-break-2d").numerics.d0_m
    one = start("numerics.perturbation_over_d0=1e-6", "numerics.perturbation_seed=1")
    moved = np.abs(one.position_m - plain.position_m)
    fluid = plain.kind == KIND_FLUID
    assert moved[:2, fluid].max() <= 1e-6 * d0 and (moved[:2, fluid] > 0).mean() > 0.99
    assert moved[:, ~fluid].max() == 0.0 and moved[2].max() == 0.0
    again = start("numerics.perturbation_over_d0=1e-6", "numerics.perturbation_seed=1")
    other = start("numerics.perturbation_over_d0=1e-6", "numerics.perturbation_seed=2")
    assert np.array_equal(again.position_m, one.position_m)
    assert not np.array_equal(other.position_m, one.position_m)
    with pytest.raises(SceneError, match="'numerics.perturbation_over_d0' = 0.1 is out of range: must be <= 0.01"):
        load_scene("dam-break-2d", ["numerics.perturbation_over_d0=0.1"])
