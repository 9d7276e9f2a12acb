"""Turns a scene's bodies into particles: fluid blocks filled on a lattice of spacing
``d0`` (particles at cell centres, so a block of volume V holds V/d0^D particles) and
boxes built of wall then dummy particle layers outside their inner volume, and the
layers of inflow particles of an inflow region.

All positions are returned with 3 components (2D scenes have the third one 0), the last
axis of the scene's dimension being bed-normal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from solver.scene import Box, FluidBlock, Gate, Inflow, Scene, Slip, box_faces, cross_section_points

KIND_FLUID = 0
KIND_WALL = 1
KIND_DUMMY = 2
KIND_INFLOW = 3
KIND_SOLID = 4
KIND_NAMES = ("fluid", "wall", "dummy", "inflow", "solid")


@dataclass
class Particles:
    """Initial particle set (plain arrays; the solver copies them into its state)."""

    position_m: np.ndarray  # (3, N)
    velocity_m_per_s: np.ndarray  # (3, N)
    kind: np.ndarray  # (N,) int8
    material: np.ndarray  # (N,) int16, index into the scene's materials (-1 for walls)
    no_slip: np.ndarray  # (N,) bool, wall particles: take part in the viscous term
    held: np.ndarray | None = None  # (N,) uint8, 1 + index of the movable bed holding the particle, 0: free
    gate: np.ndarray | None = None  # (N,) int16, 1 + index of the gate (scene.gates) a wall particle belongs to, 0: none

    @property
    def count(self) -> int:
        return int(self.kind.size)

    def count_of(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind == kind))


def _axis_points(lo: float, hi: float, d0: float) -> np.ndarray:
    count = int(round((hi - lo) / d0))
    return lo + (np.arange(count) + 0.5) * d0


def fill_block(block: FluidBlock | Gate, d0: float) -> np.ndarray:
    """Cell-centred lattice points filling ``block`` (shape (D, k))."""
    axes = [_axis_points(a, b, d0) for a, b in zip(block.min_m, block.max_m)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid])


def build_box(box: Box, dimension: int, d0: float, periodic: tuple[int, ...] = ()
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wall and dummy particles of a box: positions (D, k), kinds (k,), no-slip flags (k,).

    The layer of a point is its Chebyshev distance outside the inner volume, in
    particle layers; layers ``1..wall_layers`` are wall particles, the next
    ``dummy_layers`` dummy particles. The top face is left open when ``open_top``; the
    faces across a ``periodic`` axis are left out (the box spans the period).
    """
    shape = box_lattice_shape(box, dimension, d0, periodic)
    counts = [n for n, _, _ in shape]
    axes = [np.arange(-lo, n + hi) for n, lo, hi in shape]
    grid = np.meshgrid(*axes, indexing="ij")
    index = np.stack([g.ravel() for g in grid])  # integer cell index per axis
    outside = np.zeros_like(index)
    for axis in range(dimension):
        below = -index[axis]  # index -1 -> 1 layer outside
        above = index[axis] - (counts[axis] - 1)
        outside[axis] = np.maximum(np.maximum(below, above), 0)
    layer = outside.max(axis=0)
    keep = layer > 0
    index, outside, layer = index[:, keep], outside[:, keep], layer[keep]
    position = np.array(box.min_m)[:, None] + (index + 0.5) * d0
    kind = np.where(layer <= box.wall_layers, KIND_WALL, KIND_DUMMY).astype(np.int8)
    faces = box_faces(dimension)
    no_slip = np.zeros(layer.size, dtype=bool)
    for axis in range(dimension):
        lo_face, hi_face = faces[2 * axis], faces[2 * axis + 1]
        for face, mask in ((lo_face, index[axis] < 0), (hi_face, index[axis] >= counts[axis])):
            if box.slip.get(face, Slip.NO_SLIP) is Slip.NO_SLIP:
                no_slip |= mask
    return position, kind, no_slip


def box_lattice_shape(box: Box, dimension: int, d0: float, periodic: tuple[int, ...] = ()
                      ) -> list[tuple[int, int, int]]:
    """Per axis of a box: (inner cells, wall + dummy layers below, layers above), the
    lattice ``build_box`` spans; its particles are the outer cells less the inner ones.
    Open faces and periodic axes have no layers."""
    layers = box.wall_layers + box.dummy_layers
    vertical = dimension - 1
    shape = []
    for axis in range(dimension):
        n_inner = int(round((box.max_m[axis] - box.min_m[axis]) / d0))
        lo_face, hi_face = box_faces(dimension)[2 * axis: 2 * axis + 2]
        low_layers = 0 if axis in periodic or lo_face in box.open_faces else layers
        top_open = (axis == vertical and box.open_top) or hi_face in box.open_faces
        top_layers = 0 if top_open or axis in periodic else layers
        shape.append((n_inner, low_layers, top_layers))
    return shape


def count_particles(scene: Scene) -> int:
    """The particle count ``build_particles`` gives, from the lattice sizes alone (no
    array is allocated: a scene too fine for the memory is refused before it is built)."""
    d0 = scene.numerics.d0_m
    dim = scene.dimension
    total = 0
    for block in scene.fluid_blocks:
        total += math.prod(int(round((b - a) / d0)) for a, b in zip(block.min_m, block.max_m))
    for inflow in scene.inflows:
        layers = int(round((inflow.max_m[0] - inflow.min_m[0]) / d0))
        section = math.prod(int(round((b - a) / d0)) for a, b in zip(inflow.min_m[1:], inflow.max_m[1:]))
        total += layers * section
    periodic = tuple("xyz".index(name) for name in scene.domain.periodic)
    for box in scene.boxes:
        shape = box_lattice_shape(box, dim, d0, periodic)
        total += math.prod(n + lo + hi for n, lo, hi in shape) - math.prod(n for n, _, _ in shape)
    for gate in scene.gates:
        total += math.prod(int(round((b - a) / d0)) for a, b in zip(gate.min_m, gate.max_m))
    return total


def inflow_layer(inflow: Inflow, x_m: float, d0: float) -> np.ndarray:
    """Positions (D, k) of one layer of inflow particles at streamwise position ``x_m``."""
    cross = cross_section_points(inflow.min_m, inflow.max_m, d0)
    return np.vstack([np.full(cross.shape[1], x_m), cross])


def build_particles(scene: Scene) -> Particles:
    d0 = scene.numerics.d0_m
    dim = scene.dimension
    material_names = list(scene.materials)
    pos_parts, vel_parts, kinds, mats, slips, held = [], [], [], [], [], []
    beds = 0
    for block in scene.fluid_blocks:
        pts = fill_block(block, d0)
        k = pts.shape[1]
        pos_parts.append(pts)
        vel_parts.append(np.repeat(np.array(block.velocity_m_per_s, dtype=float)[:, None], k, axis=1))
        kinds.append(np.full(k, KIND_FLUID, np.int8))
        mats.append(np.full(k, material_names.index(block.material), np.int16))
        slips.append(np.zeros(k, bool))
        if block.bed is not None:
            beds += 1
        held.append(np.full(k, beds if block.bed is not None else 0, np.uint8))
    for inflow in scene.inflows:
        layers = int(round((inflow.max_m[0] - inflow.min_m[0]) / d0))
        pts = np.hstack([inflow_layer(inflow, inflow.min_m[0] + (k + 0.5) * d0, d0) for k in range(layers)])
        k = pts.shape[1]
        pos_parts.append(pts)
        vel = np.zeros_like(pts)
        vel[0] = inflow.velocity_m_per_s
        vel_parts.append(vel)
        kinds.append(np.full(k, KIND_INFLOW, np.int8))
        mats.append(np.full(k, material_names.index(inflow.material), np.int16))
        slips.append(np.zeros(k, bool))
        held.append(np.zeros(k, np.uint8))
    periodic = tuple("xyz".index(name) for name in scene.domain.periodic)
    for box in scene.boxes:
        pts, kind, no_slip = build_box(box, dim, d0, periodic)
        pos_parts.append(pts)
        vel_parts.append(np.zeros_like(pts))
        kinds.append(kind)
        mats.append(np.full(kind.size, -1, np.int16))
        slips.append(no_slip)
        held.append(np.zeros(kind.size, np.uint8))
    gate_of = [np.zeros(k.size, np.int16) for k in kinds]
    for index, gate in enumerate(scene.gates):  # wall particles on the lattice filling the gate
        pts = fill_block(gate, d0)
        pos_parts.append(pts)
        vel_parts.append(np.zeros_like(pts))
        kinds.append(np.full(pts.shape[1], KIND_WALL, np.int8))
        mats.append(np.full(pts.shape[1], -1, np.int16))
        slips.append(np.full(pts.shape[1], gate.slip is Slip.NO_SLIP))
        held.append(np.zeros(pts.shape[1], np.uint8))
        gate_of.append(np.full(pts.shape[1], index + 1, np.int16))
    position = np.concatenate(pos_parts, axis=1)
    velocity = np.concatenate(vel_parts, axis=1)
    if dim == 2:
        position = np.vstack([position, np.zeros(position.shape[1])])
        velocity = np.vstack([velocity, np.zeros(velocity.shape[1])])
    particles = Particles(
        position_m=np.ascontiguousarray(position),
        velocity_m_per_s=np.ascontiguousarray(velocity),
        kind=np.concatenate(kinds),
        material=np.concatenate(mats),
        no_slip=np.concatenate(slips),
        held=np.concatenate(held),
        gate=np.concatenate(gate_of),
    )
    _check_no_coincident(particles, d0)
    if scene.numerics.perturbation_over_d0 > 0.0:
        perturb_start(particles, scene.numerics.perturbation_over_d0 * d0, scene.numerics.perturbation_seed, dim)
    return particles


def perturb_start(particles: Particles, amplitude_m: float, seed: int, dimension: int) -> None:
    """Displace the start position of every fluid and inflow particle by an independent
    uniform offset in ``[-amplitude_m, amplitude_m]`` along each axis of the run (seeded).

    Not physics: a run perturbed by a tiny amplitude (e.g. 1e-6 d0) shows how far a result
    moves under a change of its start state far below the resolution, which bounds what a
    change of round-off (another summation order, another solver tolerance) can do to it."""
    flow = np.nonzero((particles.kind == KIND_FLUID) | (particles.kind == KIND_INFLOW))[0]
    rng = np.random.default_rng(seed)
    particles.position_m[:dimension, flow] += rng.uniform(-amplitude_m, amplitude_m, (dimension, flow.size))


def _check_no_coincident(particles: Particles, d0: float) -> None:
    """Two bodies that put particles closer than d0/2 overlap (e.g. two boxes)."""
    key = np.round(particles.position_m / (0.5 * d0)).astype(np.int64)
    _, counts = np.unique(key, axis=1, return_counts=True)
    if counts.max(initial=1) > 1:
        from solver.scene import SceneError

        raise SceneError(
            "bodies overlap: some particles of different bodies coincide (closer than d0/2); "
            "move the bodies apart or make a fluid block lie inside a box's inner volume"
        )
