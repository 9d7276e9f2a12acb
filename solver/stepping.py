"""The stepping skeleton both integrators share, and the protocol the run loop calls.

An integrator (:class:`Integrator`) has ``init``, ``time_step``, ``step`` and
``progress_note``. Both modes derive from :class:`SteppingIntegrator`, which holds what
their steps have in common:

- the set-up: the lattice constants, the physics set, the movable bed, the clock;
- the time step (:meth:`SteppingIntegrator.select_time_step`): the smallest of the
  Courant (sound speed: mode B only; advection), viscous, acceleration and ``dt_max``
  limits, with the largest speed of the moving particles for the run loop's check;
- the neighbour update at the start of a step;
- the predictor ``u* = u + dt (a + g)``, ``r* = r + dt u*`` with ``a`` every term but
  pressure (:meth:`~solver.physics.PhysicsSet.predictor_acceleration`), after the movable
  bed's criterion;
- the pressure gradient (standard, CMPS or symmetric) and the corrector
  ``u = u* - dt grad p / rho``, ``r += dt (u - u*)``, which also measures the largest
  pressure acceleration for the next time step;
- the pair collisions (0 distances: off);
- the progress note (none by default).

What differs stays in each mode: mode B (:mod:`solver.explicit`) has the equation of
state, the density models and shifting; mode A (:mod:`solver.semi_implicit`) the
pressure Poisson equation and the two phases.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from solver.bed import MovableBed
from solver.geometry import Particles
from solver.kernels import operators as ops
from solver.kernels import stepping as ks
from solver.lattice import MpsConstants, mps_constants
from solver.neighbours import NeighbourList
from solver.physics import PhysicsSet, build_physics
from solver.scene import GradientModel, Scene
from solver.state import ParticleState

GRADIENT_CODES = {
    GradientModel.STANDARD: ops.GRADIENT_STANDARD,
    GradientModel.CMPS: ops.GRADIENT_CMPS,
    GradientModel.SYMMETRIC: ops.GRADIENT_SYMMETRIC,
    GradientModel.CORRECTED: ops.GRADIENT_CORRECTED,
}
#: the time-step limits, in the order they are compared (the first of equal ones governs)
LIMITS = ("sound", "advection", "viscous", "acceleration", "dt_max")


@dataclass
class TimeStep:
    dt_s: float
    limit: str  # which of LIMITS governed
    max_speed_m_per_s: float = 0.0  # of the moving particles (the run loop's per-step instability check)


@runtime_checkable
class Integrator(Protocol):
    """What the run loop (:class:`solver.run.Simulation`) needs of an integrator."""

    constants: MpsConstants
    physics: PhysicsSet
    neighbours: NeighbourList
    steps: int  # steps taken (the run loop resets it after a relaxation)
    time_s: float  # simulated time, s

    def init(self, hydrostatic: bool = False) -> None:
        """Neighbour lists, number density and pressure of the current state."""

    def time_step(self) -> TimeStep:
        """The next step's size and the limit that governs it."""

    def step(self, dt: float) -> None:
        """Advance the state by ``dt`` seconds."""

    def progress_note(self) -> str:
        """Short integrator-specific text for the progress line ("" for none)."""


class SteppingIntegrator:
    """The pieces both integrators share (module docstring); a subclass sets
    ``self.neighbours`` and implements ``init``, ``time_step`` and ``step``."""

    neighbours: NeighbourList

    def __init__(self, scene: Scene, state: ParticleState, physics: PhysicsSet | None = None):
        self.scene = scene
        self.state = state
        num = scene.numerics
        self.constants: MpsConstants = mps_constants(scene.dimension, num.d0_m, num.re_m)
        self.physics = physics or build_physics(scene)
        self.bed = MovableBed.from_scene(scene, state, self.constants)  # None without a movable bed
        #: largest |grad p| / rho of the last corrector (m/s^2), for the acceleration limit
        self.last_acceleration = 0.0
        #: the scene's gates (solver/gates.py), set by the run loop; moved at each step's start
        self.gates = None
        self.steps = 0
        self.time_s = 0.0

    def progress_note(self) -> str:
        return ""

    # ------------------------------------------------------------------ time step
    def select_time_step(self, speed_mask: np.ndarray, sound_speed_m_per_s: float | None = None,
                         extra_speed_m_per_s: float = 0.0) -> TimeStep:
        """The smallest of the limits over the particles of ``speed_mask``: the sound
        limit when ``sound_speed_m_per_s`` is given, the Courant limit of the largest speed
        (at least ``extra_speed_m_per_s``, e.g. a prescribed inflow), the viscous limit of
        the largest viscosity (with an explicit viscous term), the acceleration limit of the largest
        of the last predictor acceleration, the last pressure acceleration and gravity,
        and ``dt_max``. The step reports the largest speed of ``speed_mask``."""
        s, num = self.state, self.scene.numerics
        vmax, amax = ks.max_speed_and_acceleration(s.velocity, s.acceleration, s.n_active, speed_mask)
        measured_speed = vmax
        vmax = max(vmax, extra_speed_m_per_s)
        amax = max(amax, self.last_acceleration, float(np.linalg.norm(self.physics.gravity_vector)))
        explicit_viscosity = self.physics.diffusion is not None and not self.physics.implicit_viscosity
        nu_max = float(s.viscosity[: s.n_active].max(initial=0.0)) if explicit_viscosity else 0.0
        d0 = num.d0_m
        candidates = {}
        if sound_speed_m_per_s is not None:
            candidates["sound"] = num.courant * d0 / sound_speed_m_per_s
        candidates["advection"] = num.courant * d0 / vmax if vmax > 0 else math.inf
        candidates["viscous"] = num.viscous_number * d0 * d0 / nu_max if nu_max > 0 else math.inf
        candidates["acceleration"] = num.acceleration_number * math.sqrt(d0 / amax) if amax > 0 else math.inf
        candidates["dt_max"] = num.dt_max_s
        limit = min(candidates, key=candidates.get)
        return TimeStep(candidates[limit], limit, measured_speed)

    @property
    def body_speed_m_per_s(self) -> float:
        """The largest speed of a prescribed body (a gate): the Courant limit covers it."""
        return self.gates.max_speed_m_per_s if self.gates is not None else 0.0

    def move_bodies(self, dt: float) -> None:
        """The gates at their place at the end of the step (solver/gates.py)."""
        if self.gates is not None:
            self.gates.move(self.state, self.time_s, dt)

    # ------------------------------------------------------------------ step pieces
    def refresh_neighbours(self) -> bool:
        """Rebuild the neighbour lists when a particle has moved half the skin (or the
        lists were invalidated); returns whether they were rebuilt."""
        if self.neighbours.needs_rebuild(self.state):
            self.neighbours.rebuild(self.state, self.scene.numerics.d0_m)
            return True
        return False

    def predict(self, dt: float) -> np.ndarray:
        """The predictor; a movable bed's held particles stay at rest unless its criterion
        releases them now. Returns the moving-particle mask (``state.is_moving``)."""
        s, nb, c = self.state, self.neighbours, self.constants
        n = s.n_active
        acc = self.physics.predictor_acceleration(s, nb, c)
        gx, gy, gz = self.physics.gravity_vector
        if self.bed is not None:
            self.bed.update(s, acc, self.physics.gravity_vector, dt)
        moving = s.is_moving
        ks.predict(s.velocity, s.position, acc, gx, gy, gz, dt, n, moving)
        if self.physics.implicit_viscosity:
            # the implicit viscous step sees the last step's pressure gradient beside the
            # predictor's forces: without it, the no-slip walls take part of each step's
            # gravity increment before the pressure can balance it, and a static layer
            # ends up carrying part of its weight in viscous stress (docs/friction.md)
            self.corrector_gradient(moving)
            self.physics.after_predict(s, nb, c, dt, s.gradient)
        return moving

    def corrector_gradient(self, moving: np.ndarray) -> None:
        """``state.gradient``: the corrector's pressure gradient of the current pressure."""
        raise NotImplementedError

    def pressure_gradient(self, field: np.ndarray, gradient_code: int, minimum_targets: np.ndarray) -> None:
        """``state.gradient`` of ``field`` at the moving particles with the model
        ``gradient_code``; CMPS first takes the neighbourhood minimum ``p_hat`` for
        ``minimum_targets`` into ``state.minimum``; the corrected model inverts the moment
        matrix of the particles whose number density reaches ``beta n0``."""
        s, nb, c = self.state, self.neighbours, self.constants
        n = s.n_active
        if gradient_code == ops.GRADIENT_CORRECTED:
            ops.corrected_gradient(field, s.position, n, nb.table, nb.count, c.re_m, c.dimension / c.n0,
                                   self.scene.numerics.beta * c.n0, s.not_dummy, s.is_moving, s.gradient, nb.period)
            return
        if gradient_code == ops.GRADIENT_CMPS:
            ops.neighbour_minimum(field, s.position, n, nb.table, nb.count, c.re_m, s.not_dummy,
                                  minimum_targets, s.minimum, nb.period)
        ops.gradient(field, s.minimum, s.position, n, nb.table, nb.count, c.re_m, c.dimension / c.n0,
                     gradient_code, s.not_dummy, s.is_moving, s.gradient, nb.period)

    def correct(self, dt: float) -> None:
        """The corrector with ``state.gradient``; keeps the largest pressure acceleration."""
        s = self.state
        n = s.n_active
        ks.correct(s.velocity, s.position, s.gradient, s.density, dt, n, s.is_moving)
        self.last_acceleration = ks.max_pressure_acceleration(s.gradient, s.density, n, s.is_moving)

    def collide(self, distance_over_d0: float, wall_distance_over_d0: float, restitution: float,
                lookahead_s: float, dt: float) -> None:
        """Pair collisions of moving particles closer than ``distance_over_d0`` d0 (to a
        wall particle: ``wall_distance_over_d0``), or coming that close within
        ``lookahead_s`` (:func:`solver.kernels.stepping.collision_impulses`); nothing when
        both distances are 0."""
        if not (distance_over_d0 > 0.0 or wall_distance_over_d0 > 0.0):
            return
        s, nb = self.state, self.neighbours
        d0 = self.scene.numerics.d0_m
        n = s.n_active
        ks.collision_impulses(s.velocity, s.position, s.density, n, nb.table, nb.count, distance_over_d0 * d0,
                              wall_distance_over_d0 * d0, restitution, lookahead_s, s.is_moving, s.not_dummy,
                              s.scratch, nb.period)
        ks.apply_velocity_change(s.velocity, s.position, s.scratch, dt, n, s.is_moving)

    def advance_clock(self, dt: float) -> None:
        self.steps += 1
        self.time_s += dt


def make_state(scene: Scene, particles: Particles, capacity: int | None = None) -> ParticleState:
    """State with each particle's reference density and viscosity from its material;
    wall particles take the first fluid material's values."""
    names = list(scene.materials)
    rho = np.array([scene.materials[m].density_kg_per_m3 for m in names])
    nu = np.array([scene.materials[m].kinematic_viscosity_m2_per_s for m in names])
    first_fluid = int(particles.material[particles.material >= 0][0])
    index = np.where(particles.material >= 0, particles.material, first_fluid)
    return ParticleState.from_particles(particles, rho[index], nu[index], capacity)
