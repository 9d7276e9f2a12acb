"""The quantities taken directly from the particles of a run
(``docs/output-format.md``): front position, free surface, bed level and flow depth along the flume.

Definitions (documented in ``docs/gridding.md``)
------------------------------------------------
- A particle represents a cell of edge ``d0`` around its centre, so an edge of the
  material lies ``extent = d0/2`` beyond the outermost centre (a lattice block whose
  centres run from ``d0/2`` to ``L - d0/2`` has its front at ``L`` and surface at ``h``).
- *Flow particles*: kinds ``fluid`` and ``solid`` (``FLOW_KINDS``) unless told otherwise;
  with ``rest_speed`` given, flow particles slower than it count as bed (movable bed).
- Streamwise bins ("columns") are ``d0`` wide, ``[a d0, (a+1) d0)``, centred at
  ``(a + 1/2) d0``; in 3D a column spans the whole width, so the surface is the highest
  point across the width, as seen through a glass side wall. At a profile station the
  column is ``2 d0`` wide, centred on the station (the particles within ``d0`` of it), so
  that a station on a node between two particle columns sees both.
- Front, farthest: the largest ``x`` of any flow particle, plus ``extent``.
- Front, robust (``x_front``): the bins holding flow particles are split into bodies
  wherever more than ``max_gap`` (default ``2 d0``) of empty length separates them; the
  body holding the most particles is the flow, and its largest ``x`` (plus ``extent``) is
  the front. Isolated splash particles and droplets ahead of the front are ignored
  however many particles they hold, as long as a gap wider than ``max_gap`` separates
  them.
- Free surface: per column, cells of ``d0`` in ``z``; the highest occupied cell connected
  to the lowest occupied one through gaps of at most ``max_gap``; the surface is the
  highest particle centre in that cell plus ``extent`` (splash above is ignored).
- Bed: the same connected top over *bed particles*: ``wall`` particles under the flow's
  width (3D: side walls outside the flow's cross-stream range are left out) plus, with
  ``rest_speed``, flow particles at rest. A column without bed particles has its bed at
  ``bed_datum`` (0 by default, the flume-aligned datum).
- Flow depth: ``max(surface - bed, 0)``; a column without flow particles has depth 0 and
  surface = bed.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from datasets.quantities import (
    CF_CONVENTIONS,
    FLOW_KINDS,
    KIND_FILL,
    apply_attrs,
    kind_codes,
)
from workbench.analysis.gridding_kernels import column_cells, connected_top
from workbench.io.run_file import (
    FIELD_NAMES,
    OPTIONAL_FIELDS,
    POSITION_NAMES,
    as_run,
    run_geometry,
)


@dataclass(frozen=True)
class Snapshot:
    """The existing particles of one snapshot.

    ``positions`` (N, 3) float64 in data-model axes ``x, y, z`` (``z`` bed-normal; 2D runs
    have ``y = 0``); ``kind`` (N,) int8; ``fields`` maps data-model names (``u``, ``w``,
    ``pressure`` ...) to (N,) float64.
    """

    time: float
    positions: np.ndarray
    kind: np.ndarray
    fields: dict[str, np.ndarray]
    dimension: int
    d0: float

    def select(self, kinds: Sequence[str] = FLOW_KINDS) -> "Snapshot":
        """Only the particles of the given kinds."""
        mask = np.isin(self.kind, kind_codes(kinds))
        return self.subset(mask)

    def subset(self, mask: np.ndarray) -> "Snapshot":
        return Snapshot(
            self.time,
            self.positions[mask],
            self.kind[mask],
            {k: v[mask] for k, v in self.fields.items()},
            self.dimension,
            self.d0,
        )

    def speed(self) -> np.ndarray:
        names = velocity_fields(self.dimension)
        missing = [n for n in names if n not in self.fields]
        if missing:
            raise ValueError(f"speed needs the fields {names}; this snapshot lacks {missing}")
        return np.sqrt(sum(self.fields[n] ** 2 for n in names))


def velocity_fields(dimension: int) -> tuple[str, ...]:
    """Data-model names of the velocity components of a run."""
    return ("u", "v", "w") if dimension == 3 else ("u", "w")


def snapshot_kinds(one: xr.Dataset) -> np.ndarray:
    """The int8 kind per particle slot of one snapshot (``run.isel(time=k)``),
    ``KIND_FILL`` where no particle exists."""
    kind = np.asarray(one["kind"].values)
    if kind.dtype.kind == "f":  # xarray decodes the int8 _FillValue to NaN
        kind = np.where(np.isfinite(kind), kind, KIND_FILL)
    return kind.astype(np.int8)


def snapshot(run: xr.Dataset, index: int, fields: Sequence[str] | None = None) -> Snapshot:
    """Existing particles of snapshot ``index``; ``fields`` are data-model names
    (default: every field the run holds)."""
    dim, d0 = run_geometry(run)
    one = run.isel(time=index)
    kind = snapshot_kinds(one)
    names = POSITION_NAMES[dim]
    raw = [np.asarray(one[n].values, dtype=np.float64) for n in names]
    exists = (kind != KIND_FILL) & np.all(np.isfinite(np.stack(raw)), axis=0)
    positions = np.zeros((int(exists.sum()), 3))
    positions[:, 0] = raw[0][exists]
    positions[:, 2] = raw[-1][exists]
    if dim == 3:
        positions[:, 1] = raw[1][exists]
    available = dict(FIELD_NAMES[dim])
    available.update({f: f for f in OPTIONAL_FIELDS})
    to_file = {model: var for var, model in available.items() if var in run.variables}
    wanted = list(to_file) if fields is None else list(fields)
    out = {}
    for name in wanted:
        if name not in to_file:
            raise ValueError(
                f"field {name!r} is not in this {dim}D run; available: {', '.join(sorted(to_file))}"
            )
        out[name] = np.asarray(one[to_file[name]].values, dtype=np.float64)[exists]
    return Snapshot(float(one["time"].values), positions, kind[exists], out, dim, d0)


def snapshot_indices(run: xr.Dataset, time: float, window: float | None = None) -> np.ndarray:
    """Indices of the snapshots used for ``time``: the nearest one (``window`` None), or
    every snapshot with ``|t - time| <= window/2``. Raises ValueError if ``time`` lies
    outside the run by more than half a snapshot interval, or the window holds none."""
    times = np.asarray(run["time"].values, dtype=np.float64)
    step = float(np.median(np.diff(times))) if times.size > 1 else 0.0
    if time < times[0] - 0.5 * step - 1e-12 or time > times[-1] + 0.5 * step + 1e-12:
        raise ValueError(
            f"time={time} s is outside the run; allowed: {times[0]:g} … {times[-1]:g} s"
        )
    if window is None:
        return np.array([int(np.argmin(np.abs(times - time)))])
    if window < 0:
        raise ValueError(f"window={window} s is negative; allowed: >= 0")
    inside = np.nonzero(np.abs(times - time) <= 0.5 * window + 1e-9 * max(1.0, abs(time)))[0]
    if inside.size == 0:
        raise ValueError(
            f"no snapshot within window={window} s around time={time} s; "
            f"snapshots are {step:g} s apart"
        )
    return inside


# --------------------------------------------------------------------------- columns
def _column_tops(stream, normal, origin_s, width, ns, cell, max_gap_cells):
    """Connected top (highest centre) per streamwise bin of ``width``, with bed-normal
    cells of ``cell``; NaN for empty bins."""
    if stream.size == 0:
        return np.full(ns, np.nan), np.zeros(ns, dtype=np.int64)
    # bin streamwise in units of the bin width by scaling the stream coordinate
    scaled = (stream - origin_s) * (cell / width)
    origin_n = np.floor(normal.min() / cell) * cell
    nn = int(np.floor((normal.max() - origin_n) / cell)) + 1
    count = np.zeros((ns, nn), dtype=np.int64)
    top = np.full((ns, nn), -np.inf)
    column_cells(scaled, normal, 0.0, origin_n, cell, ns, nn, count, top)
    index = np.empty(ns, dtype=np.int64)
    connected_top(count, max_gap_cells, index)
    cols = np.arange(ns)
    result = np.where(index >= 0, top[cols, np.maximum(index, 0)], np.nan)
    return result, count.sum(axis=1)


def _bed_particles(snap: Snapshot, flow: Snapshot, rest_speed: float | None,
                   x_range: tuple[float, float] | None = None) -> np.ndarray:
    """Positions of the particles that make up the bed (see module docstring). In 3D
    the wall particles across the flow's width count, the width taken from the flow
    particles within ``x_range`` (the columns asked for), so that particles elsewhere
    (e.g. spreading beyond an open flume end) do not bring the side walls in."""
    walls = snap.select(("wall",))
    pos = walls.positions
    if snap.dimension == 3 and flow.positions.shape[0] and pos.shape[0]:
        across = flow.positions
        if x_range is not None:
            near = (across[:, 0] >= x_range[0]) & (across[:, 0] <= x_range[1])
            if near.any():
                across = across[near]
        lo, hi = across[:, 1].min(), across[:, 1].max()
        pos = pos[(pos[:, 1] >= lo - 0.5 * snap.d0) & (pos[:, 1] <= hi + 0.5 * snap.d0)]
    if rest_speed is not None:
        resting = flow.positions[flow.speed() < rest_speed]
        pos = np.concatenate([pos, resting])
    return pos


def surface_columns(
    snap: Snapshot,
    x_edges_origin: float,
    ncol: int,
    width: float,
    kinds: Sequence[str] = FLOW_KINDS,
    max_gap: float | None = None,
    rest_speed: float | None = None,
    bed_datum: float = 0.0,
    y_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(surface_elevation, bed_elevation, flow_depth) for ``ncol`` columns of ``width``
    starting at ``x_edges_origin`` (see module docstring for the definitions); bed-normal
    cells are ``d0``."""
    d0 = snap.d0
    extent = 0.5 * d0
    gap = 2.0 * d0 if max_gap is None else max_gap
    if gap < 0:
        raise ValueError(f"max_gap={gap} m is negative; allowed: >= 0")
    gap_cells = int(np.floor(gap / d0 + 1e-9))
    if y_range is not None and snap.dimension == 3:
        y = snap.positions[:, 1]
        snap = snap.subset((y >= y_range[0]) & (y <= y_range[1]))
    flow = snap.select(kinds)
    surf, nflow = _column_tops(
        flow.positions[:, 0], flow.positions[:, 2], x_edges_origin, width, ncol, d0, gap_cells
    )
    bed_pos = _bed_particles(snap, flow, rest_speed, (x_edges_origin, x_edges_origin + ncol * width))
    bed, _ = _column_tops(
        bed_pos[:, 0], bed_pos[:, 2], x_edges_origin, width, ncol, d0, gap_cells
    )
    bed = np.where(np.isfinite(bed), bed + extent, bed_datum)
    surf = np.where(nflow > 0, surf + extent, bed)
    surf = np.maximum(surf, bed)
    return surf, bed, surf - bed


def free_surface(
    run: xr.Dataset | str | Path,
    times: Sequence[float] | None = None,
    kinds: Sequence[str] = FLOW_KINDS,
    max_gap: float | None = None,
    rest_speed: float | None = None,
    bed_datum: float = 0.0,
    x_range: tuple[float, float] | None = None,
    y_range: tuple[float, float] | None = None,
) -> xr.Dataset:
    """``surface_elevation``, ``bed_elevation`` and ``flow_depth`` (time, x) along the
    flume, on column centres ``(a + 1/2) d0``; ``times`` default: every snapshot."""
    run = as_run(run)
    dim, d0 = run_geometry(run)
    indices = _time_indices(run, times)
    snaps = [snapshot(run, int(k), fields=velocity_fields(dim)) for k in indices]
    if x_range is None:
        xs = np.concatenate([s.positions[:, 0] for s in snaps])
        if xs.size == 0:
            raise ValueError("the run holds no particle in the snapshots asked for")
        x_range = (xs.min(), xs.max())
    a0 = int(np.floor(x_range[0] / d0 + 1e-9))
    a1 = int(np.floor(x_range[1] / d0 + 1e-9))
    ncol = a1 - a0 + 1
    centres = (np.arange(a0, a1 + 1) + 0.5) * d0
    out = np.empty((3, len(snaps), ncol))
    for t, snap in enumerate(snaps):
        out[:, t, :] = surface_columns(
            snap, a0 * d0, ncol, d0, kinds, max_gap, rest_speed, bed_datum, y_range
        )
    ds = xr.Dataset(
        {
            "surface_elevation": (("time", "x"), out[0]),
            "bed_elevation": (("time", "x"), out[1]),
            "flow_depth": (("time", "x"), out[2]),
        },
        coords={"time": [s.time for s in snaps], "x": centres},
    )
    ds.attrs.update(_provenance(run, kinds, "free surface from particles (connected column top)"))
    ds.attrs.update({"max_gap": 2.0 * d0 if max_gap is None else max_gap, "bed_datum": bed_datum})
    if rest_speed is not None:
        ds.attrs["rest_speed"] = rest_speed
    return apply_attrs(ds)


def surface_at(
    snap: Snapshot,
    stations: Sequence[float],
    kinds: Sequence[str] = FLOW_KINDS,
    max_gap: float | None = None,
    rest_speed: float | None = None,
    bed_datum: float = 0.0,
    y_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(surface, bed, depth) in a column ``2 d0`` wide centred on each station (the
    particles within ``d0`` of it streamwise, so that a station on a node between two
    particle columns sees both)."""
    res = np.empty((3, len(stations)))
    for s, xs in enumerate(stations):
        res[:, s] = np.ravel(
            surface_columns(
                snap, xs - snap.d0, 1, 2.0 * snap.d0, kinds, max_gap, rest_speed, bed_datum,
                y_range,
            )
        )
    return res[0], res[1], res[2]


# --------------------------------------------------------------------------- front
def front_of(
    snap: Snapshot,
    kinds: Sequence[str] = FLOW_KINDS,
    max_gap: float | None = None,
    rest_speed: float | None = None,
) -> tuple[float, float]:
    """(robust front, farthest front) of one snapshot, m; NaN without flow particles.
    Particles still held in a movable bed (``held`` field, when the run has it) are bed,
    not flow."""
    d0 = snap.d0
    flow = snap.select(kinds)
    if "held" in flow.fields:
        flow = flow.subset(flow.fields["held"] != 1)
    if rest_speed is not None:
        flow = flow.subset(flow.speed() >= rest_speed)
    x = flow.positions[:, 0]
    if x.size == 0:
        return float("nan"), float("nan")
    extent = 0.5 * d0
    farthest = float(x.max()) + extent
    gap = 2.0 * d0 if max_gap is None else max_gap
    if gap < 0:
        raise ValueError(f"max_gap={gap} m is negative; allowed: >= 0")
    bins = np.floor(x / d0 + 1e-9).astype(np.int64)
    bins -= bins.min()
    counts = np.bincount(bins)
    occupied = np.nonzero(counts)[0]
    gap_bins = int(np.floor(gap / d0 + 1e-9))
    breaks = np.nonzero(np.diff(occupied) > gap_bins + 1)[0]
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [occupied.size - 1]])
    mass = np.add.reduceat(counts[occupied], starts)
    body = int(np.argmax(mass))
    last_bin = occupied[ends[body]]
    robust = float(x[bins <= last_bin].max()) + extent
    return robust, farthest


def bulk_front(x: np.ndarray, d0: float, dimension: int, width_m: float = 1.0,
               min_depth_m: float | None = None) -> float:
    """Downstream end (m) of the flow deeper than ``min_depth_m`` (default ``d0/2``):
    the particle centres ``x`` are counted in bins ``2 d0`` long from the rearmost one,
    the volume depth of a bin is ``count d0^3 / (2 d0 width_m)`` in 3D and
    ``count d0^2 / (2 d0)`` in 2D (per unit width; ``width_m`` unused), and the front is the
    downstream edge of the last bin deeper than that. A sparse spray ahead of a thin sheet
    (at most one particle per bin in 2D; in 3D, across a 7 cm flume at d0 = 5 mm, fewer than
    14) is not counted, however long it is, where a sheet one layer deep is; NaN without
    such a bin."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return float("nan")
    if dimension not in (2, 3):
        raise ValueError(f"dimension={dimension}; allowed: 2, 3")
    if dimension == 3 and not width_m > 0:
        raise ValueError(f"width_m={width_m} m must be positive")
    min_depth = 0.5 * d0 if min_depth_m is None else float(min_depth_m)
    edges = np.arange(x.min(), x.max() + 2.0 * d0, 2.0 * d0)
    counts, edges = np.histogram(x, edges)
    cell = d0**3 / width_m if dimension == 3 else d0**2
    depth = counts * cell / (2.0 * d0)
    deep = np.nonzero(depth > min_depth * (1.0 + 1e-9))[0]
    return float(edges[deep[-1] + 1]) if deep.size else float("nan")


def bulk_front_of(snap: Snapshot, kinds: Sequence[str] = FLOW_KINDS, min_depth_m: float | None = None) -> float:
    """:func:`bulk_front` of one snapshot's flow particles (held bed particles excluded); in
    3D the width is the flow's cross-stream extent (outermost centres + ``d0``)."""
    flow = snap.select(kinds)
    if "held" in flow.fields:
        flow = flow.subset(flow.fields["held"] != 1)
    if flow.positions.shape[0] == 0:
        return float("nan")
    y = flow.positions[:, 1]
    width = float(y.max() - y.min()) + snap.d0
    return bulk_front(flow.positions[:, 0], snap.d0, snap.dimension, width, min_depth_m)


def front_position(
    run: xr.Dataset | str | Path,
    times: Sequence[float] | None = None,
    kinds: Sequence[str] = FLOW_KINDS,
    max_gap: float | None = None,
    rest_speed: float | None = None,
) -> xr.Dataset:
    """``x_front`` (robust), ``x_front_farthest`` and ``front_velocity`` (time)."""
    run = as_run(run)
    dim, d0 = run_geometry(run)
    indices = _time_indices(run, times)
    fronts = np.empty((len(indices), 2))
    time = np.empty(len(indices))
    for t, k in enumerate(indices):
        fields = velocity_fields(dim) + (("held",) if "held" in run.variables else ())
        snap = snapshot(run, int(k), fields=fields)
        time[t] = snap.time
        fronts[t] = front_of(snap, kinds, max_gap, rest_speed)
    if len(time) >= 2:
        velocity = np.gradient(fronts[:, 0], time)
    else:
        velocity = np.full(len(time), np.nan)
    ds = xr.Dataset(
        {
            "x_front": ("time", fronts[:, 0]),
            "x_front_farthest": ("time", fronts[:, 1]),
            "front_velocity": ("time", velocity),
        },
        coords={"time": time},
    )
    ds.attrs.update(_provenance(run, kinds, "front position from particles"))
    ds.attrs["max_gap"] = 2.0 * d0 if max_gap is None else max_gap
    ds["x_front"].attrs["comment"] = (
        "downstream end of the largest particle body; bodies are split by gaps wider "
        "than max_gap, so isolated splash particles ahead are ignored; + d0/2"
    )
    ds["x_front_farthest"].attrs["comment"] = "largest x of any flow particle + d0/2"
    ds["front_velocity"].attrs["comment"] = "numpy.gradient of x_front over time"
    return apply_attrs(ds)


# --------------------------------------------------------------------------- helpers
def _time_indices(run: xr.Dataset, times: Sequence[float] | None) -> np.ndarray:
    if times is None:
        return np.arange(run.sizes["time"])
    return np.array([snapshot_indices(run, float(t))[0] for t in times], dtype=np.int64)


def _provenance(run: xr.Dataset, kinds: Sequence[str], title: str) -> dict[str, object]:
    dim, d0 = run_geometry(run)
    return {
        "Conventions": CF_CONVENTIONS,
        "title": title,
        "source": "simulation",
        "scene_name": str(run.attrs.get("scene_name", "")),
        "solver_version": str(run.attrs.get("solver_version", "")),
        "source_file": str(run.encoding.get("source", "")),
        "dimension": dim,
        "d0": d0,
        "kinds": " ".join(kinds),
    }
