"""Terms of the solid-liquid two-phase semi-implicit mode A (report 2.1).

- :class:`GotohFredsoe1999Concentration`: the local sediment concentration ``C_i`` from
  the arrangement of the neighbouring solid particles (weighted solid fraction scaled to
  ``C*``; formula in :mod:`solver.kernels.two_phase`), into ``state.concentration``.
- :class:`TakahashiTsujimoto1997LocalStress`: the collisional shear stress (report eq.
  10-11) as a variable viscosity of the solid particles, with the local ``C_i``, the
  granular temperature and ``d_m``; the formula is the one of mode B
  (:func:`solver.kernels.stress.collisional_viscosity`).
- :class:`SchillerNaumann1933Drag`: the interphase drag, pairwise equal and opposite.

:func:`build_semi_implicit_physics` is what :func:`solver.physics.build_physics` returns
for a semi-implicit scene: only the terms the scene switches on (a scene without solid
particles gets no drag; the concentration is computed whenever there are solids).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.geometry import KIND_FLUID, KIND_SOLID
from solver.kernels import two_phase as k
from solver.lattice import MpsConstants
from solver.neighbours import NeighbourList
from solver.scene import CollisionalStress, DragLaw, Phase, Scene, WallVelocity
from solver.state import ParticleState


def ensure_two_phase_arrays(state: ParticleState) -> None:
    """``state.concentration`` and the solid/liquid masks (the two-phase fields of
    :class:`ParticleState`, None until mode A makes them here)."""
    if state.concentration is None or state.concentration.shape[0] != state.capacity:
        state.concentration = np.zeros(state.capacity)
    refresh_phase_masks(state)


def refresh_phase_masks(state: ParticleState) -> None:
    """``state.is_solid`` and ``state.is_liquid`` from the particle kinds."""
    state.is_solid = (state.kind == KIND_SOLID).astype(np.uint8)
    state.is_liquid = (state.kind == KIND_FLUID).astype(np.uint8)


@dataclass(frozen=True)
class GotohFredsoe1999Concentration:
    max_concentration: float

    def update(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        k.concentration(state.position, state.n_active, neighbours.table, neighbours.count, constants.re_m,
                        self.max_concentration, state.is_solid, state.is_fluid, state.is_fluid,
                        state.concentration)


@dataclass(frozen=True)
class TakahashiTsujimoto1997LocalStress:
    """Report eq. (10)-(11) in mode A: ``nu_i += mu_c(T_i, C_i)/rho_i`` on solid particles."""

    parameters: CollisionalStress

    def update(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        from solver.physics import compute_granular_temperature

        p = self.parameters
        n = state.n_active
        compute_granular_temperature(state, neighbours, constants, p, state.is_solid)
        k.local_collisional_viscosity(
            state.temperature, state.concentration, state.density, n, p.max_concentration,
            p.grain_density_kg_per_m3, p.grain_diameter_m, p.restitution, p.alpha, state.is_solid,
            state.viscosity,
        )


@dataclass(frozen=True)
class SchillerNaumann1933Drag:
    liquid_density_kg_per_m3: float
    liquid_viscosity_m2_per_s: float
    grain_diameter_m: float

    def accelerate(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        k.drag_acceleration(state.velocity, state.position, state.density, state.n_active, neighbours.table,
                            neighbours.count, constants.re_m, constants.n0, self.liquid_density_kg_per_m3,
                            self.liquid_viscosity_m2_per_s, self.grain_diameter_m, state.is_solid,
                            state.is_liquid, state.acceleration)


def build_semi_implicit_physics(scene: Scene, gravity):
    """The physics set of a semi-implicit scene (see the module docstring)."""
    from solver.physics import MaterialViscosity, PhysicsSet, _ZeroViscosity, viscous_diffusion

    stress = scene.collisional_stress or CollisionalStress()
    solids = [m for m in scene.materials.values() if m.phase is Phase.SOLID]
    liquids = [m for m in scene.materials.values() if m.phase is Phase.LIQUID]
    terms: list = []
    if scene.physics.viscosity:
        terms.append(MaterialViscosity())
    elif scene.physics.collisional_stress:
        terms.append(_ZeroViscosity())
    viscous = bool(terms)
    if solids:
        terms.append(GotohFredsoe1999Concentration(stress.max_concentration))
    if scene.physics.collisional_stress:
        terms.append(TakahashiTsujimoto1997LocalStress(stress))
    if scene.physics.frictional_stress:
        from solver.physics.friction import friction_term

        if not viscous:
            terms.insert(0, _ZeroViscosity())
            viscous = True
        terms.append(friction_term(scene, True, gravity))
    diffusion = viscous_diffusion(scene, WallVelocity.ZERO) if viscous else None
    interphase: list = []
    if solids and liquids and scene.semi_implicit.drag is DragLaw.SCHILLER_NAUMANN:
        liquid = liquids[0]
        interphase.append(SchillerNaumann1933Drag(liquid.density_kg_per_m3, liquid.kinematic_viscosity_m2_per_s,
                                                  stress.grain_diameter_m))
    return PhysicsSet(gravity, tuple(terms), diffusion, tuple(interphase))
