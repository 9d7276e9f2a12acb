"""Physics terms, assembled from the scene by :func:`build_physics`.

Each term is a small unit with one job; the set holds only the terms the scene switches
on, so a term that is off is never computed. The integrators know no rheology: they ask
the set for the predictor acceleration (everything but pressure) and for gravity.

Terms
- :class:`Gravity`: constant body force in flume-aligned axes (tilted for a slope).
- :class:`MaterialViscosity`: the Newtonian kinematic viscosity of each material.
- :class:`TakahashiTsujimoto1997Stress`: kinetic-theory collisional shear stress as an
  effective viscosity (report eq. 19-21).
- :class:`ViscousDiffusion`: ``nu Lap u`` with the scene's Laplacian and a pairwise mean
  viscosity, no-slip walls at rest or mirrored; present when any viscosity contributor is.
- Frictional stress (``physics.frictional_stress``): :mod:`solver.physics.friction`, mu(I)
  or the Takahashi-Tsujimoto skeleton stress, with the viscous term then implicit.
- Semi-implicit mode A (two phases): :mod:`solver.physics.two_phase`.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.kernels import explicit as explicit_kernels
from solver.kernels import operators as ops
from solver.kernels import stepping as stepping_kernels
from solver.kernels import stress as stress_kernels
from solver.lattice import MpsConstants
from solver.neighbours import NeighbourList
from solver.scene import CollisionalStress, LaplacianModel, Mode, Scene, Temperature, ViscousLaplacian, WallVelocity
from solver.state import ParticleState


def laplacian_setup(model: LaplacianModel, constants: MpsConstants) -> tuple[int, float]:
    """(kernel model, coefficient) of a Laplacian variant: standard (15), higher order as
    printed (6)/(17), or higher order normalised on the lattice."""
    if model is LaplacianModel.STANDARD:
        return ops.LAPLACIAN_STANDARD, constants.laplacian_coefficient
    if model is LaplacianModel.HIGHER_ORDER:
        return ops.LAPLACIAN_HIGHER_ORDER, constants.hl_coefficient / constants.n0
    return ops.LAPLACIAN_HIGHER_ORDER, constants.hl_normalised_coefficient / constants.n0


@dataclass(frozen=True)
class Gravity:
    vector_m_per_s2: tuple[float, float, float]


@dataclass(frozen=True)
class MaterialViscosity:
    """Newtonian viscosity: fills the base viscosity (already in the state)."""

    def update(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        stepping_kernels.copy_values(state.base_viscosity, state.n_active, state.viscosity)


TEMPERATURE_CODES = {
    Temperature.REPORT: stress_kernels.TEMPERATURE_REPORT,
    Temperature.KINETIC: stress_kernels.TEMPERATURE_KINETIC,
    Temperature.EQUILIBRIUM: stress_kernels.TEMPERATURE_EQUILIBRIUM,
}


def compute_granular_temperature(state: ParticleState, neighbours: NeighbourList, constants: MpsConstants,
                                 parameters: CollisionalStress, members: np.ndarray) -> None:
    """Granular temperature of the ``members`` (from the velocity scatter of the other
    members, or from the strain rate for the ``equilibrium`` definition) into
    ``state.temperature``; shared by both modes."""
    stress_kernels.granular_temperature(
        state.velocity, state.position, state.n_active, neighbours.table, neighbours.count, constants.re_m,
        constants.dimension, TEMPERATURE_CODES[parameters.temperature], parameters.grain_diameter_m,
        parameters.restitution, constants.dimension / constants.n0, members, state.viscous_partner, members,
        state.temperature, neighbours.period,
    )


@dataclass(frozen=True)
class TakahashiTsujimoto1997Stress:
    """Collisional shear stress of Takahashi & Tsujimoto (1997), report eq. (19)-(21)."""

    parameters: CollisionalStress

    def update(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        p = self.parameters
        compute_granular_temperature(state, neighbours, constants, p, state.is_fluid)
        stress_kernels.effective_viscosity(
            state.temperature, state.density, state.viscosity, state.n_active, p.concentration,
            p.max_concentration, p.grain_density_kg_per_m3, p.grain_diameter_m, p.restitution, p.alpha,
            state.is_fluid, state.viscosity,
        )


@dataclass(frozen=True)
class ViscousDiffusion:
    laplacian: LaplacianModel
    wall_velocity: WallVelocity = WallVelocity.ZERO
    implicit = False  # explicit: an acceleration of the predictor

    def accelerate(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        model, coefficient = laplacian_setup(self.laplacian, constants)
        velocity = state.velocity
        if self.wall_velocity is WallVelocity.MIRRORED:
            velocity = state.viscous_velocity
            explicit_kernels.wall_velocity_mirrored(
                state.velocity, state.position, state.n_active, neighbours.table, neighbours.count,
                constants.re_m, state.is_fluid, state.no_slip_wall, velocity, neighbours.period)
        ops.viscous_acceleration(
            velocity, state.viscosity, state.is_fluid, state.position, state.n_active,
            neighbours.table, neighbours.count, constants.re_m, coefficient, model,
            state.viscous_partner, state.is_fluid, state.acceleration, neighbours.period,
        )


@dataclass(frozen=True)
class PhysicsSet:
    gravity: Gravity | None
    viscosity_terms: tuple = field(default_factory=tuple)  # fill state.viscosity, in order
    diffusion: ViscousDiffusion | None = None
    interphase_terms: tuple = field(default_factory=tuple)  # mode A: add to state.acceleration

    @property
    def names(self) -> list[str]:
        terms = [self.gravity, *self.viscosity_terms, self.diffusion, *self.interphase_terms]
        return [type(t).__name__ for t in terms if t is not None]

    @property
    def gravity_vector(self) -> tuple[float, float, float]:
        return self.gravity.vector_m_per_s2 if self.gravity else (0.0, 0.0, 0.0)

    def predictor_acceleration(self, state: ParticleState, neighbours: NeighbourList,
                               constants: MpsConstants) -> np.ndarray:
        """Acceleration of every term but pressure and gravity into ``state.acceleration``."""
        n = state.n_active
        for term in self.viscosity_terms:
            term.update(state, neighbours, constants)
        if self.diffusion is not None:
            self.diffusion.accelerate(state, neighbours, constants)
        else:
            state.acceleration[:, :n] = 0.0
        for term in self.interphase_terms:  # mode A two-phase
            term.accelerate(state, neighbours, constants)
        return state.acceleration

    @property
    def implicit_viscosity(self) -> bool:
        return self.diffusion is not None and self.diffusion.implicit

    def after_predict(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants,
                      dt: float, pressure_gradient: np.ndarray) -> None:
        """The implicit viscous step, when the viscous term is implicit (``pressure_gradient``:
        the last step's, Pa/m, per particle)."""
        if self.implicit_viscosity:
            self.diffusion.after_predict(state, neighbours, constants, dt, pressure_gradient)


def build_physics(scene: Scene) -> PhysicsSet:
    """The physics set of a scene: only the terms it switches on."""
    gravity = Gravity(scene.gravity.vector(scene.dimension)) if scene.physics.gravity else None
    if scene.mode is Mode.SEMI_IMPLICIT:  # mode A: two-phase terms
        from solver.physics.two_phase import build_semi_implicit_physics

        return build_semi_implicit_physics(scene, gravity)
    viscosity_terms: list = []
    if scene.physics.viscosity:
        viscosity_terms.append(MaterialViscosity())
    if scene.physics.collisional_stress:
        if not scene.physics.viscosity:
            viscosity_terms.append(_ZeroViscosity())
        viscosity_terms.append(TakahashiTsujimoto1997Stress(scene.collisional_stress or CollisionalStress()))
    if scene.physics.frictional_stress:
        from solver.physics.friction import friction_term

        if not viscosity_terms:
            viscosity_terms.append(_ZeroViscosity())
        viscosity_terms.append(friction_term(scene, False, gravity))
    diffusion = viscous_diffusion(scene, scene.scheme.wall_velocity) if viscosity_terms else None
    return PhysicsSet(gravity, tuple(viscosity_terms), diffusion)


def viscous_diffusion(scene: Scene, wall_velocity: WallVelocity):
    """The viscous term of a scene with a viscosity: implicit with the frictional stress."""
    if scene.physics.frictional_stress:
        from solver.physics.friction import ImplicitViscousDiffusion

        num = scene.numerics
        corrected = scene.frictional_stress.laplacian is ViscousLaplacian.CORRECTED
        return ImplicitViscousDiffusion(wall_velocity, num.viscous_number * num.d0_m * num.d0_m,
                                        num.beta if corrected else None)
    return ViscousDiffusion(scene.scheme.laplacian, wall_velocity)


@dataclass(frozen=True)
class _ZeroViscosity:
    """Base viscosity 0 when the Newtonian term is off but the stress model is on."""

    def update(self, state: ParticleState, neighbours: NeighbourList, constants: MpsConstants) -> None:
        state.viscosity[: state.n_active] = 0.0
