"""``ParticleState``: a structure of arrays with fixed capacity and an active count.

Particles ``0 .. n_active-1`` are alive; the order changes when the neighbour search
sorts particles by cell and when particles are removed, so every particle carries a
stable ``particle_id`` (its column in the output file).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from solver.geometry import KIND_DUMMY, KIND_FLUID, KIND_INFLOW, KIND_SOLID, KIND_WALL, Particles
from solver.kernels.neighbours import gather_in_place, gather_rows_in_place

_VECTOR = ("position", "velocity", "acceleration", "gradient", "scratch", "reference_position",
           "viscous_velocity")
_SCALAR = ("pressure", "number_density", "number_density_geometric", "density_rate", "density",
           "viscosity", "base_viscosity", "temperature", "minimum")


@dataclass
class ParticleState:
    capacity: int
    n_active: int
    position: np.ndarray  # (3, capacity) m
    velocity: np.ndarray  # (3, capacity) m/s
    kind: np.ndarray  # (capacity,) int8
    material: np.ndarray  # (capacity,) int16
    particle_id: np.ndarray  # (capacity,) int64
    no_slip: np.ndarray  # (capacity,) bool
    held: np.ndarray  # (capacity,) uint8, 1 + index of the movable bed holding the particle at rest, 0: free (solver/bed.py)
    bed_of: np.ndarray  # (capacity,) uint8, 1 + index of the movable bed the particle was made in, 0: none (kept)
    density: np.ndarray  # (capacity,) kg/m^3 (reference density rho0 of the particle)
    base_viscosity: np.ndarray  # (capacity,) m^2/s (material kinematic viscosity)
    pressure: np.ndarray = field(default=None)  # Pa
    number_density: np.ndarray = field(default=None)  # n used by the equation of state
    number_density_geometric: np.ndarray = field(default=None)  # sum_j w(r_ij)
    density_rate: np.ndarray = field(default=None)  # Dn/Dt, 1/s
    viscosity: np.ndarray = field(default=None)  # effective kinematic viscosity, m^2/s
    temperature: np.ndarray = field(default=None)  # granular temperature
    minimum: np.ndarray = field(default=None)  # scratch (p_hat)
    acceleration: np.ndarray = field(default=None)  # (3, capacity) m/s^2
    gradient: np.ndarray = field(default=None)  # (3, capacity)
    scratch: np.ndarray = field(default=None)  # (3, capacity)
    reference_position: np.ndarray = field(default=None)  # positions at the last neighbour build
    viscous_velocity: np.ndarray = field(default=None)  # (3, capacity) m/s, the velocity the viscous term sees
    free_surface: np.ndarray = field(default=None)  # bool
    #: uint8; 0 for a wall particle the last neighbour build found beyond the list radius
    #: of every flow particle (idle: its density and pressure are not computed), else 1
    near_flow: np.ndarray = field(default=None)
    #: number density a wall particle gets from its fixed (wall and dummy) neighbours, for
    #: neighbour lists that give walls their flow neighbours only (solver/neighbours.py)
    wall_density: np.ndarray = field(default=None)
    wall_density_ready: bool = False
    removed_total: int = 0
    reorders: int = 0  # permutations so far (a slot found for a particle id holds until this changes)

    # masks (uint8 per particle), refreshed by refresh_masks()
    is_fluid: np.ndarray = field(default=None)
    is_moving: np.ndarray = field(default=None)  # fluid or solid and not held: the particles the step moves
    is_wall: np.ndarray = field(default=None)
    not_dummy: np.ndarray = field(default=None)
    live: np.ndarray = field(default=None)  # not a dummy and not an idle wall (near_flow): density and pressure computed
    viscous_partner: np.ndarray = field(default=None)
    no_slip_wall: np.ndarray = field(default=None)
    all_particles: np.ndarray = field(default=None)

    # two-phase arrays of mode A (semi-implicit), None in mode B; made and refreshed by
    # solver.physics.two_phase (ensure_two_phase_arrays, refresh_phase_masks); as arrays
    # they are permuted and removed with the state like the others
    #: (capacity,) local sediment volume concentration ``C_i`` (dimensionless, 0 to ``C*``)
    concentration: np.ndarray | None = None
    is_solid: np.ndarray | None = None  # (capacity,) uint8, 1 for a particle of kind solid
    is_liquid: np.ndarray | None = None  # (capacity,) uint8, 1 for a particle of kind fluid (the liquid phase)

    @classmethod
    def from_particles(cls, particles: Particles, density: np.ndarray, viscosity: np.ndarray,
                       capacity: int | None = None) -> "ParticleState":
        n = particles.count
        cap = max(capacity or n, n)

        def vec(values=None):
            out = np.zeros((3, cap))
            if values is not None:
                out[:, :n] = values
            return out

        def pad(values, dtype, fill=0):
            out = np.full(cap, fill, dtype=dtype)
            out[:n] = values
            return out

        state = cls(
            capacity=cap,
            n_active=n,
            position=vec(particles.position_m),
            velocity=vec(particles.velocity_m_per_s),
            kind=pad(particles.kind, np.int8, -1),
            material=pad(particles.material, np.int16, -1),
            particle_id=pad(np.arange(n), np.int64, -1),
            no_slip=pad(particles.no_slip, bool, False),
            held=pad(particles.held if particles.held is not None else np.zeros(n, np.uint8), np.uint8, 0),
            bed_of=pad(particles.held if particles.held is not None else np.zeros(n, np.uint8), np.uint8, 0),
            density=pad(density, np.float64, 0.0),
            base_viscosity=pad(viscosity, np.float64, 0.0),
        )
        for name in _SCALAR:
            if getattr(state, name) is None:
                setattr(state, name, np.zeros(cap))
        for name in _VECTOR:
            if getattr(state, name) is None:
                setattr(state, name, vec())
        state.viscosity[:] = state.base_viscosity
        state.free_surface = np.zeros(cap, dtype=np.uint8)
        state.near_flow = np.ones(cap, dtype=np.uint8)
        state.wall_density = np.zeros(cap)
        state.refresh_masks()
        return state

    # ------------------------------------------------------------------ bookkeeping
    def _arrays(self):
        for name, value in vars(self).items():
            if isinstance(value, np.ndarray):
                yield name, value

    def refresh_masks(self) -> None:
        k = self.kind
        fluid = (k == KIND_FLUID) | (k == KIND_SOLID)
        self.is_fluid = fluid.astype(np.uint8)
        self.is_moving = (fluid & (self.held == 0)).astype(np.uint8)
        self.is_wall = ((k == KIND_WALL) | (k == KIND_INFLOW)).astype(np.uint8)
        self.not_dummy = ((k >= 0) & (k != KIND_DUMMY)).astype(np.uint8)
        self.live = (self.not_dummy.astype(bool) & ((k != KIND_WALL) | (self.near_flow == 1))).astype(np.uint8)
        self.viscous_partner = (fluid | (k == KIND_INFLOW) | ((k == KIND_WALL) & self.no_slip)).astype(np.uint8)
        self.no_slip_wall = ((k == KIND_WALL) & self.no_slip).astype(np.uint8)
        self.all_particles = (k >= 0).astype(np.uint8)

    def permute(self, order: np.ndarray, overwritten: tuple[str, ...] = ()) -> None:
        """Reorder the active particles: new slot s holds old particle ``order[s]`` (a
        parallel gather per array, through one scratch buffer per dtype). The arrays
        named in ``overwritten``, which the caller sets whole right after, are left as
        they are."""
        self.reorders += 1
        n = self.n_active
        order = np.ascontiguousarray(order, dtype=np.int64)
        scratch: dict = {}
        for name, value in self._arrays():
            if name in overwritten:
                continue
            if value.ndim == 1 and value.shape[0] == self.capacity:
                buf = scratch.setdefault(value.dtype, np.empty(n, value.dtype))
                gather_in_place(value, order, n, buf)
            elif value.ndim == 2 and value.shape[1] == self.capacity:
                buf = scratch.setdefault(value.dtype, np.empty(n, value.dtype))
                gather_rows_in_place(value, order, n, buf)

    def remove(self, mask: np.ndarray) -> int:
        """Remove active particles where ``mask`` (length n_active) is true; returns the count."""
        count = int(mask.sum())
        if count == 0:
            return 0
        keep = np.nonzero(~mask)[0]
        self.permute(np.concatenate([keep, np.nonzero(mask)[0]]))
        new_n = keep.size
        self.kind[new_n:self.n_active] = -1
        self.particle_id[new_n:self.n_active] = -1
        self.n_active = new_n
        self.removed_total += count
        self.refresh_masks()
        return count

    def append(self, position: np.ndarray, velocity: np.ndarray, kind: int, material: int, density: float,
               viscosity: float, particle_id: np.ndarray) -> np.ndarray:
        """Add particles at the end of the active range (no-slip off, number density
        ``n`` and pressure left for the caller); returns their slots. The capacity is
        fixed when the state is made (outputs are sized by it): exceeding it is an error."""
        k = position.shape[1]
        lo, hi = self.n_active, self.n_active + k
        if hi > self.capacity:
            raise RuntimeError(
                f"particle capacity {self.capacity} exceeded: {self.n_active} active + {k} new; the inflow "
                "plan under-estimated the particles created (a bug: please report it)")
        if particle_id.size and int(particle_id.max()) >= self.capacity:
            raise RuntimeError(f"particle id {int(particle_id.max())} is beyond the capacity {self.capacity}")
        self.position[:, lo:hi] = position
        self.velocity[:, lo:hi] = velocity
        self.reference_position[:, lo:hi] = position
        self.kind[lo:hi] = kind
        self.material[lo:hi] = material
        self.particle_id[lo:hi] = particle_id
        self.no_slip[lo:hi] = False
        self.held[lo:hi] = 0
        self.bed_of[lo:hi] = 0
        self.density[lo:hi] = density
        self.base_viscosity[lo:hi] = viscosity
        self.viscosity[lo:hi] = viscosity
        for name in ("pressure", "density_rate", "temperature", "minimum"):
            getattr(self, name)[lo:hi] = 0.0
        for name in ("acceleration", "gradient", "scratch", "viscous_velocity"):
            getattr(self, name)[:, lo:hi] = 0.0
        self.free_surface[lo:hi] = 0
        self.n_active = hi
        self.refresh_masks()
        return np.arange(lo, hi)

    def slots_of(self, ids: np.ndarray) -> np.ndarray:
        """The current slots of the active particles ``ids`` (the state is reordered by the
        neighbour search)."""
        n = self.n_active
        slot_of = np.full(int(self.particle_id[:n].max(initial=0)) + 1, -1, np.int64)
        slot_of[self.particle_id[:n]] = np.arange(n)
        return slot_of[ids]

    def count_kind(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind[: self.n_active] == kind))

    def fluid_indices(self) -> np.ndarray:
        return np.nonzero(self.is_fluid[: self.n_active])[0]

    def kinetic_energy(self, dimension: int) -> float:
        """Sum of 0.5 m |u|^2 over fluid particles, with m = rho0 d0^D folded in by the caller."""
        f = self.is_fluid[: self.n_active].astype(bool)
        v = self.velocity[:, : self.n_active][:, f]
        return float(0.5 * (self.density[: self.n_active][f] * (v * v).sum(axis=0)).sum())


KINDS = {"fluid": KIND_FLUID, "wall": KIND_WALL, "dummy": KIND_DUMMY, "inflow": KIND_INFLOW, "solid": KIND_SOLID}


class TrackedParticles:
    """Particles known by their ids (a sensor's or a gate's wall particles), whose slots
    in the state are looked up again only after the state was reordered."""

    def __init__(self, ids: np.ndarray):
        self.ids = np.asarray(ids, np.int64)
        self._slots = self.ids
        self._reorders = -1

    def slots(self, state: "ParticleState") -> np.ndarray:
        if self._reorders != state.reorders:
            self._slots = state.slots_of(self.ids)
            self._reorders = state.reorders
        return self._slots
