"""Inflow boundaries by discharge (report 2.2.3).

Layers of inflow particles (kind ``inflow``: wall-like, they push on the fluid and take
part in the viscous term) move along +x at the inflow velocity. After every step a
particle whose x has passed the region's downstream face (the threshold) turns into
fluid, and whenever the most upstream layer has advanced one spacing a new layer enters
behind it, so the layers stay one ``d0`` apart and the volume flux through the
threshold is the requested discharge (``velocity x discretised cross-section``).

The state's capacity is sized at the start for every particle the inflows will create
until the end time (:func:`planned_particles`), so particle ids stay below it and the
output's particle dimension holds them all.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.geometry import KIND_FLUID, KIND_INFLOW, inflow_layer
from solver.kernels.stepping import advance_inflow
from solver.scene import Inflow, Scene
from solver.state import ParticleState


def planned_particles(scene: Scene) -> int:
    """Upper bound of the particles the scene's inflows create until its end time."""
    d0 = scene.numerics.d0_m
    total = 0
    for inflow in scene.inflows:
        layers = math.ceil(inflow.velocity_m_per_s * scene.numerics.end_time_s / d0) + 2
        section = math.prod(int(round((b - a) / d0)) for a, b in zip(inflow.min_m[1:], inflow.max_m[1:]))
        total += layers * section  # as cross_section_points(...).shape[1], nothing allocated
    return total


@dataclass
class _Feed:
    inflow: Inflow
    material: int
    density_kg_per_m3: float
    viscosity_m2_per_s: float
    upstream_x_m: float  # streamwise position of the most upstream layer
    converted: int = 0  # particles turned into fluid

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The region's corners (m, 3 axes) as the inflow kernel reads them."""
        lo, hi = np.zeros(3), np.zeros(3)
        lo[: len(self.inflow.min_m)] = self.inflow.min_m
        hi[: len(self.inflow.max_m)] = self.inflow.max_m
        return lo, hi


class InflowBoundary:
    """Moves, converts and replenishes the inflow particles of a scene's inflows."""

    def __init__(self, scene: Scene, state: ParticleState, n0: float):
        self.scene = scene
        self.d0 = scene.numerics.d0_m
        self.n0 = n0
        names = list(scene.materials)
        self.feeds = [
            _Feed(inflow, names.index(inflow.material), scene.materials[inflow.material].density_kg_per_m3,
                  scene.materials[inflow.material].kinematic_viscosity_m2_per_s, inflow.min_m[0] + 0.5 * self.d0)
            for inflow in scene.inflows
        ]
        self.next_id = int(state.particle_id[: state.n_active].max(initial=-1)) + 1
        self.particle_volume_m3 = self.d0 ** scene.dimension

    @property
    def delivered_volume(self) -> float:
        """Volume turned into fluid so far: m^3 in 3D, m^2 (per unit width) in 2D."""
        return sum(f.converted for f in self.feeds) * self.particle_volume_m3

    def advance(self, state: ParticleState, dt: float) -> bool:
        """Move the inflow particles by ``velocity dt``, convert those past the threshold,
        add layers upstream. Returns True when particles were added (the neighbour list
        must then be rebuilt)."""
        added = False
        for feed in self.feeds:
            u = feed.inflow.velocity_m_per_s
            count = advance_inflow(state.position, state.velocity, state.kind, state.n_active, KIND_INFLOW,
                                   KIND_FLUID, *feed.bounds(), self.scene.dimension, u * dt, u, feed.inflow.threshold_m)
            if count:
                feed.converted += count
                state.refresh_masks()
            feed.upstream_x_m += u * dt
            while feed.upstream_x_m >= feed.inflow.min_m[0] + 1.5 * self.d0 - 1e-12:
                feed.upstream_x_m -= self.d0
                self._add_layer(state, feed, feed.upstream_x_m)
                added = True
        return added

    def _add_layer(self, state: ParticleState, feed: _Feed, x_m: float) -> None:
        pts = inflow_layer(feed.inflow, x_m, self.d0)
        k = pts.shape[1]
        position = np.zeros((3, k))
        position[: pts.shape[0]] = pts
        velocity = np.zeros((3, k))
        velocity[0] = feed.inflow.velocity_m_per_s
        ids = np.arange(self.next_id, self.next_id + k)
        self.next_id += k
        slots = state.append(position, velocity, KIND_INFLOW, feed.material, feed.density_kg_per_m3,
                             feed.viscosity_m2_per_s, ids)
        # the new layer enters at the lattice density, at rest in pressure
        state.number_density[slots] = self.n0
        state.number_density_geometric[slots] = self.n0
