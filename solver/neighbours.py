"""Verlet neighbour lists over a cell-linked list, rebuilt when any particle has moved
more than half the skin since the last build. Each build sorts the state by cell.

The table has a fixed width; an overflow is detected (never silent) and the table is
rebuilt wider. Periodic axes (a period in m per axis, 0 = not periodic) wrap positions
into one period and use minimum-image distances; the kernels take ``period`` from here.
"""
from __future__ import annotations

import numpy as np

from solver.geometry import KIND_DUMMY, KIND_WALL
from solver.kernels.neighbours import build_verlet, cell_sort, grid_for, largest_displacement_sq, mark_listed
from solver.kernels.operators import number_density
from solver.state import ParticleState

_NOT_PERIODIC = np.zeros(3)


class NeighbourList:
    def __init__(self, re_m: float, skin_m: float, dimension: int, width: int = 0,
                 period_m: np.ndarray | None = None, period_origin_m: np.ndarray | None = None,
                 idle_walls: bool = False, compact_walls: bool = False):
        self.re_m = re_m
        #: with idle walls, a wall's row lists flow particles only; the number density its
        #: fixed wall and dummy neighbours give, constant, is ``state.wall_density`` (for
        #: kernels that read a wall's flow neighbours only: not with the CMPS gradient,
        #: which reads the walls' neighbourhood minimum pressure)
        self.compact_walls = compact_walls and idle_walls
        #: rows only for the wall particles listed by a flow particle (the others are idle,
        #: ``state.near_flow = 0``): a wall beyond the list radius ``re + skin`` of every
        #: flow particle at a build cannot come within ``re`` of one before the next build
        #: (each moves at most half the skin in between)
        self.idle_walls = idle_walls
        self.skin_m = skin_m
        self.radius_m = re_m + skin_m
        self.dimension = dimension
        self.width = max(int(width), 0)  # 0: chosen from d0 at the first build
        self.table = np.zeros((0, 0), dtype=np.int32)
        self.count = np.zeros(0, dtype=np.int32)
        self.builds = 0
        self.max_count = 0
        #: period per axis (m, 0 = not periodic), or None when no axis is periodic
        self.period = None
        self.period_origin = np.zeros(3)
        if period_m is not None and np.any(np.asarray(period_m) > 0.0):
            self.period = np.ascontiguousarray(period_m, dtype=np.float64)
            self.period_origin = np.ascontiguousarray(period_origin_m, dtype=np.float64)

    def _initial_width(self, d0: float) -> int:
        r = self.radius_m / d0
        lattice = np.pi * r * r if self.dimension == 2 else 4.0 / 3.0 * np.pi * r**3
        return int(lattice * 1.6) + 8

    def needs_rebuild(self, state: ParticleState) -> bool:
        if self.builds == 0 or self.table.shape[0] < state.capacity:
            return True
        period = self.period if self.period is not None else _NOT_PERIODIC
        largest = largest_displacement_sq(state.position, state.reference_position, state.n_active, period)
        return bool(largest > (0.5 * self.skin_m) ** 2)

    def rebuild(self, state: ParticleState, d0: float) -> None:
        n = state.n_active
        if self.width == 0:
            self.width = self._initial_width(d0)
        self.wrap(state)
        origin, inv_cell, ncell = grid_for(state.position, n, self.radius_m, self.dimension,
                                           self.period, self.period_origin)
        cell_of = np.empty(n, dtype=np.int64)
        order = np.empty(n, dtype=np.int64)
        cell_start = np.zeros(int(np.prod(ncell)) + 1, dtype=np.int64)
        cell_sort(state.position, n, origin, inv_cell, ncell, cell_of, order, cell_start)
        state.permute(order, overwritten=("reference_position",))
        if self.idle_walls:
            walls = (state.kind == KIND_WALL).astype(np.uint8)
            needs = state.not_dummy & (walls ^ 1)
        else:
            needs = state.not_dummy
        flow_partner = needs if self.compact_walls else None
        while True:
            if self.table.shape != (state.capacity, self.width):
                self.table = np.zeros((state.capacity, self.width), dtype=np.int32)
                self.count = np.zeros(state.capacity, dtype=np.int32)
            worst = 0
            if self.compact_walls and not state.wall_density_ready:
                worst = self._static_wall_density(state, walls, origin, inv_cell, ncell, cell_start)
            if worst <= self.width:
                worst = build_verlet(state.position, n, needs, origin, inv_cell, ncell, cell_start,
                                     self.radius_m, self.table, self.count, self.period)
            if self.idle_walls and worst <= self.width:
                mark_listed(n, needs, self.table, self.count, walls, state.near_flow)
                prefix = None
                if flow_partner is not None:  # the wall rows list flow particles only: skip cells without any
                    prefix = np.zeros(n + 1, np.int64)
                    np.cumsum(flow_partner[:n], out=prefix[1:])
                worst = max(worst, build_verlet(state.position, n, state.near_flow, origin, inv_cell, ncell,
                                                cell_start, self.radius_m, self.table, self.count, self.period,
                                                False, flow_partner, prefix))
                state.near_flow[:n] |= walls[:n] ^ 1  # (only walls can be idle)
                state.refresh_masks()
            if worst <= self.width:
                break
            self.width = int(worst * 1.25) + 4
        self.max_count = int(worst)
        state.reference_position[:, :n] = state.position[:, :n]
        self.builds += 1

    def _static_wall_density(self, state: ParticleState, walls, origin, inv_cell, ncell, cell_start) -> int:
        """``state.wall_density``: each wall particle's number density from its wall and
        dummy neighbours (fixed particles: computed once); returns the widest row."""
        n = state.n_active
        fixed = (state.kind == KIND_WALL) | (state.kind == KIND_DUMMY)
        worst = build_verlet(state.position, n, walls, origin, inv_cell, ncell, cell_start, self.radius_m,
                             self.table, self.count, self.period, True, fixed.astype(np.uint8))
        if worst <= self.width:
            state.wall_density[:] = 0.0
            number_density(state.position, n, self.table, self.count, self.re_m, walls, state.wall_density,
                           self.period)
            state.wall_density_ready = True
        return worst

    def wrap(self, state: ParticleState) -> None:
        """Move positions on periodic axes back into ``[origin, origin + period)``."""
        if self.period is None:
            return
        n = state.n_active
        for axis in np.nonzero(self.period > 0.0)[0]:
            x = state.position[axis, :n]
            x -= self.period[axis] * np.floor((x - self.period_origin[axis]) / self.period[axis])
