"""The metrics of the validation cases, each computed from run files through the same
code that treats any run (``workbench.analysis``).

Metric definitions (units in the case files; ``d0`` from the run file):
- ``front_error``: Z = (x_front - back_wall)/a against T = t sqrt(2 g/a), ``x_front`` the
  robust front of :func:`workbench.analysis.particles.front_position` (largest particle body,
  + d0/2), compared on the reference's points T <= max_T with
  :func:`workbench.analysis.metrics.relative_front_error` (origin 0: (Z_sim - Z_ref)/Z_ref);
  with ``time_shift = "best"`` the shift of :func:`workbench.analysis.dam_break.compare_front`;
- ``hydrostatic_pressure_error``: the d0-grid pressure (:func:`workbench.analysis.gridding.grid_particles`,
  mean over particles within 2 d0 of each node and over the snapshots at t >= after_s),
  at nodes more than max(re, 2 d0) from the side walls, the bed and the still surface,
  against rho g (H - z); value max |error| / (rho g H);
- ``max_speed``: the largest flow-particle speed at the snapshots at t >= after_s (m/s);
- ``front_symmetry``: max over snapshots of the differences between the +x/-x (and
  +y/-y, and x/y) extents of the fluid particle centres about ``centre_m``, over d0;
- ``wall_gap``: at the snapshot nearest ``time_s``, the largest distance between a side
  wall's inner face and the outermost fluid particle centre, over d0;
- ``corner_gap``: at the snapshot nearest ``time_s``, the largest over the four corners
  of the plan-view distance from the corner to the nearest fluid particle centre, over d0;
- ``front_arrival_time``: the first time the robust front of the particle set reaches
  ``station_m`` (:func:`workbench.analysis.metrics.arrival_times`, linear between snapshots), s;
- ``layer_mixing``: at the snapshot at ``time_s``, the fraction of solid particles lying
  above the lowest liquid particle of their column (columns d0 wide): 0 for a sediment
  layer under clear water.
- ``front_position``: at the snapshot at ``time_s``, the bulk
  (:func:`workbench.analysis.particles.bulk_front_of`), robust or farthest
  (:func:`workbench.analysis.particles.front_of`) front of the particle set with ``x <= max_x_m``, m;
- ``front_drift``: the largest displacement along x, over the ``window_s`` before
  ``time_s``, of the particles within 2 d0 behind that front at ``time_s`` (followed by
  particle id), m (a deposit that stopped: a small drift);
- ``station_profile``: surface velocity, near-bed velocity (the lowest node with
  particles) or flow depth of :func:`workbench.analysis.gridding.station_profiles` at
  ``station_m``, ``time_s`` (``y_m`` in 3D);
- ``bed_remaining``: at ``time_s``, per d0 column of ``reach_m`` the highest particle still
  held down to the bed's bottom at t = 0 (+ d0), the column mean over the initial mean;
- ``probe_peak``: the largest value of the probe series ``probe_<probe>`` (docs/probes.md)
  in ``window_s``, after a centred moving average over ``smooth_s``, in the probe's units;
- ``probe_rise_time``: the first time that series reaches ``level`` (or ``fraction`` of its
  window peak), s;
- ``probe_reference_rms``: the RMS of that series minus the case's reference file column
  ``reference_column`` at the reference's times in the window, in the probe's units;
- ``probe_noise``: the RMS of the probe's samples about their moving average over
  ``smooth_s`` in ``window_s``, in the probe's units.
"""
from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import xarray as xr

from datasets.cases import (
    Case,
    FrontDefinition,
    Metric,
    MetricKind,
    ProfileQuantity,
    ReferenceKind,
    Resolution,
    Statistic,
    TimeShift,
)
from workbench.validation.outcomes import MetricOutcome


# ----------------------------------------------------------------------------- metrics
def _flow_positions(run: xr.Dataset, index: int) -> np.ndarray:
    from workbench.analysis.particles import snapshot

    snap = snapshot(run, index, fields=[]).select()
    return snap.positions


def _front_error(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.dam_break import compare_front
    from workbench.analysis.metrics import relative_front_error
    from workbench.analysis.particles import front_position

    p = metric.parameters
    a, g = p["column_width_m"], p["gravity_m_per_s2"]
    fronts = front_position(run)
    t = fronts["time"].values
    x = fronts["x_front"].values - p["back_wall_m"]
    T = t * math.sqrt(2.0 * g / a)
    Z = x / a
    curve = case.reference.curve()
    keep = curve.x <= p["max_T"] + 1e-9
    detail = {"T_simulated": T, "Z_simulated": Z, "T_reference": curve.x, "Z_reference": curve.y,
              "column_width_m": a, "reference_origin": curve.origin}
    shift = p["fixed_time_shift_T"]
    if shift != 0.0 and p["time_shift"] is TimeShift.BEST:
        raise ValueError(f"metric {metric.name!r}: fixed_time_shift_T = {shift:g} with time_shift = 'best'; "
                         "allowed: a fixed shift with time_shift = 'none', or the fitted shift alone")
    if p["time_shift"] is TimeShift.BEST:
        cmp = compare_front(t, x, a, g=g, t_max=p["max_T"], reference=curve)
        if p["statistic"] is Statistic.MAX_ABS:
            value = cmp.shifted_max_abs_relative_error
        elif p["statistic"] is Statistic.RMS:
            value = cmp.shifted_rms_relative_error
        else:
            raise ValueError(f"metric {metric.name!r}: statistic 'mean' with time_shift 'best' is not defined; "
                             "allowed with 'best': 'max_abs', 'rms'")
        detail.update(shift_T=cmp.shift_T)
        return value, detail
    if shift != 0.0:
        detail.update(shift_T=shift)
    sim = xr.DataArray(Z, dims="time", coords={"time": T + shift}, name="Z", attrs={"units": "1"})
    ref = xr.DataArray(curve.y[keep], dims="time", coords={"time": curve.x[keep]}, name="Z", attrs={"units": "1"})
    result = relative_front_error(sim, ref, origin=0.0, statistic=p["statistic"].value)
    detail.update(n_points=result.n_points)
    return result.value, detail


def reference_spread(case: Case, name: str) -> tuple[float, str] | None:
    """The value metric ``name`` of ``case`` would take if the reference's second
    transcription were the simulation (no time shift): the reference's own reading spread
    in the metric's units, with what it is; 0 for an analytic reference (exact); ``None``
    where the reference states no spread (a curve transcribed once, a statement)."""
    from workbench.analysis.metrics import relative_front_error

    if case.reference.kind is ReferenceKind.ANALYTIC:
        return 0.0, "an analytic solution: exact"
    metric = next((m for m in case.metrics if m.name == name), None)
    if metric is None or metric.kind is not MetricKind.FRONT_ERROR or case.reference.file is None:
        return None
    curve = case.reference.curve()
    if curve.alternative is None:
        return None
    p = metric.parameters
    keep = curve.x <= p["max_T"] + 1e-9
    t2, z2 = curve.alternative
    sim = xr.DataArray(z2, dims="time", coords={"time": t2}, name="Z", attrs={"units": "1"})
    ref = xr.DataArray(curve.y[keep], dims="time", coords={"time": curve.x[keep]}, name="Z", attrs={"units": "1"})
    result = relative_front_error(sim, ref, origin=0.0, statistic=p["statistic"].value)
    return float(result.value), "the reference's reading spread (its two transcriptions scored against each other)"


def release_delay_of(outcomes) -> float | None:
    """The fixed start delay (T) of the first front_error metric that has one, else None."""
    for outcome in outcomes:
        if outcome.metric.kind is MetricKind.FRONT_ERROR and outcome.metric.parameters["fixed_time_shift_T"]:
            return outcome.metric.parameters["fixed_time_shift_T"]
    return None


def _hydrostatic(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.gridding import grid_particles

    p = metric.parameters
    times = np.asarray(run["time"].values, float)
    after = times[times >= p["after_s"] - 1e-9]
    if after.size == 0:
        raise ValueError(f"metric {metric.name!r}: after_s = {p['after_s']} s but the run ends at {times[-1]:g} s")
    d0 = float(run.attrs["d0"])
    re = float(run.attrs.get("re", 2.1 * d0))
    margin = max(re, 2.0 * d0)
    H, W = p["depth_m"], p["width_m"]
    centre, width = 0.5 * (after[0] + after[-1]), after[-1] - after[0]
    grid = grid_particles(run, fields=("pressure",), times=[centre], window=width + 1e-6)
    pressure = grid["pressure"].isel(time=0)
    z, x = pressure["z"].values, pressure["x"].values
    zi = (z > margin - 1e-9) & (z < H - margin + 1e-9)
    xi = (x > margin - 1e-9) & (x < W - margin + 1e-9)
    interior = pressure.values[np.ix_(zi, xi)]
    rho_g = p["density_kg_per_m3"] * p["gravity_m_per_s2"]
    analytic = rho_g * (H - z[zi])[:, None]
    error = (interior - analytic) / (rho_g * H)
    if not np.isfinite(error).any():
        raise ValueError(f"metric {metric.name!r}: no interior grid node holds particles")
    detail = {"z": z, "pressure_mean_x": np.nanmean(np.where(xi[None, :], pressure.values, np.nan), axis=1),
              "z_interior": z[zi], "error_by_z": np.nanmax(np.abs(error), axis=1), "depth_m": H,
              "rho_g": rho_g, "margin_m": margin, "snapshots": int(after.size),
              "window_s": (float(after[0]), float(after[-1]))}
    return float(np.nanmax(np.abs(error))), detail


def _max_speed(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.particles import snapshot, velocity_fields

    dim = int(run.attrs["dimension"])
    times = np.asarray(run["time"].values, float)
    best, when = 0.0, float("nan")
    for k in np.nonzero(times >= metric.parameters["after_s"] - 1e-9)[0]:
        snap = snapshot(run, int(k), fields=list(velocity_fields(dim))).select()
        if snap.positions.shape[0]:
            speed = float(snap.speed().max())
            if speed > best:
                best, when = speed, float(times[k])
    return best, {"time_of_max_s": when}


def _extents(run: xr.Dataset) -> xr.Dataset:
    times = np.asarray(run["time"].values, float)
    rows = []
    for k in range(times.size):
        pos = _flow_positions(run, k)
        rows.append((pos[:, 0].min(), pos[:, 0].max(), pos[:, 1].min(), pos[:, 1].max(), pos[:, 2].max()))
    rows = np.array(rows)
    names = ("x_min", "x_max", "y_min", "y_max", "z_max")
    return xr.Dataset({n: ("time", rows[:, i], {"units": "m", "long_name": f"{n} of the fluid particle centres"})
                       for i, n in enumerate(names)}, coords={"time": ("time", times, {"units": "s"})},
                      attrs={"d0": float(run.attrs["d0"])})


def _symmetry(metric: Metric, run: xr.Dataset, case: Case):
    ext = _extents(run)
    cx, cy = metric.parameters["centre_m"][:2]
    d0 = float(run.attrs["d0"])
    ax = np.abs((ext.x_max - cx) - (cx - ext.x_min))
    ay = np.abs((ext.y_max - cy) - (cy - ext.y_min))
    axy = np.abs((ext.x_max - ext.x_min) - (ext.y_max - ext.y_min))
    worst = np.maximum(np.maximum(ax, ay), axy) / d0
    return float(worst.max()), {"extents": ext, "time_of_max_s": float(ext.time.values[int(np.argmax(worst.values))])}


def _snapshot_near(run: xr.Dataset, time_s: float) -> tuple[int, float]:
    from workbench.analysis.particles import snapshot_indices

    k = int(snapshot_indices(run, time_s)[0])
    t = float(run["time"].values[k])
    if abs(t - time_s) > 1e-6 * max(1.0, time_s) + 1e-9:
        raise ValueError(f"no snapshot at t = {time_s} s (nearest {t:g} s); the run must write one there")
    return k, t


def _wall_gap(metric: Metric, run: xr.Dataset, case: Case):
    p = metric.parameters
    k, t = _snapshot_near(run, p["time_s"])
    pos = _flow_positions(run, k)
    (wx0, wy0), (wx1, wy1) = p["walls_min_m"][:2], p["walls_max_m"][:2]
    gaps = np.array([pos[:, 0].min() - wx0, wx1 - pos[:, 0].max(), pos[:, 1].min() - wy0, wy1 - pos[:, 1].max()])
    d0 = float(run.attrs["d0"])
    return float(gaps.max() / d0), {"gaps_over_d0": gaps / d0, "time_s": t}


def _corner_gap(metric: Metric, run: xr.Dataset, case: Case):
    p = metric.parameters
    k, t = _snapshot_near(run, p["time_s"])
    pos = _flow_positions(run, k)
    (wx0, wy0), (wx1, wy1) = p["walls_min_m"][:2], p["walls_max_m"][:2]
    corners = np.array([[wx0, wy0], [wx0, wy1], [wx1, wy0], [wx1, wy1]])
    dist = np.sqrt(((pos[None, :, :2] - corners[:, None, :]) ** 2).sum(-1)).min(axis=1)
    d0 = float(run.attrs["d0"])
    return float(dist.max() / d0), {"corner_distance_over_d0": dist / d0, "time_s": t}


def _flow_height(metric: Metric, run: xr.Dataset, case: Case):
    """Top of the highest flow particle (its centre plus d0/2) above z = 0, m."""
    k, t = _snapshot_near(run, metric.parameters["time_s"])
    pos = _flow_positions(run, k)
    if not pos.shape[0]:
        raise ValueError(f"metric {metric.name!r}: no flow particle at t = {t:g} s")
    d0 = float(run.attrs["d0"])
    return float(pos[:, -1].max() + 0.5 * d0), {"time_s": t, "d0_m": d0}


def _arrival(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.metrics import arrival_times
    from workbench.analysis.particles import front_position

    p = metric.parameters
    fronts = front_position(run, kinds=p["particles"].kinds)["x_front"]
    value = float(arrival_times(fronts, [p["station_m"]]).values[0])
    if not math.isfinite(value):
        end = float(run["time"].values[-1])
        raise ValueError(f"metric {metric.name!r}: the {p['particles'].value} front never reaches x = "
                         f"{p['station_m']} m before the run ends at {end:g} s (furthest {float(fronts.max()):.4g} m)")
    return value, {"x_front_end_m": float(fronts.values[-1])}


def _layer_mixing(metric: Metric, run: xr.Dataset, case: Case):
    from datasets.quantities import KIND_FLAGS
    from workbench.analysis.particles import snapshot

    k, t = _snapshot_near(run, metric.parameters["time_s"])
    snap = snapshot(run, k, fields=[])
    d0 = float(run.attrs["d0"])
    solid = snap.kind == KIND_FLAGS["solid"]
    liquid = snap.kind == KIND_FLAGS["fluid"]
    if not solid.any() or not liquid.any():
        raise ValueError(f"metric {metric.name!r}: the snapshot at {t:g} s needs solid and liquid particles")
    column = np.floor(snap.positions[:, 0] / d0).astype(np.int64)
    column -= column.min()
    lowest_liquid = np.full(column.max() + 1, np.inf)
    np.minimum.at(lowest_liquid, column[liquid], snap.positions[liquid, 2])
    above = snap.positions[solid, 2] > lowest_liquid[column[solid]]
    return float(above.mean()), {"time_s": t, "solid_particles": int(solid.sum())}


def _front_curve_error(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.metrics import max_error, rms_error
    from workbench.analysis.particles import front_position

    p = metric.parameters
    fronts = front_position(run)
    column = "x_front" if p["front"] is FrontDefinition.ROBUST else "x_front_farthest"
    curve = case.reference.curve()
    sim = xr.DataArray(fronts[column].values, dims="time", coords={"time": fronts["time"].values}, name="x_front",
                       attrs={"units": "m"})
    ref = xr.DataArray(curve.y, dims="time", coords={"time": curve.x}, name="x_front", attrs={"units": "m"})
    statistic = p["statistic"]
    if statistic is Statistic.MEAN:
        result = rms_error(sim, ref)
        used = result.points["used"].values == 1
        value = float(np.mean(result.points["difference"].values[used]))
    else:
        result = (rms_error if statistic is Statistic.RMS else max_error)(sim, ref)
        value = result.value
    return value, {"t_simulated": fronts["time"].values, "x_simulated": fronts[column].values, "t_reference": curve.x,
                   "x_reference": curve.y, "reference_origin": curve.origin, "n_points": result.n_points}


def _front_in(metric: Metric, run: xr.Dataset, k: int) -> float:
    """The front (``front``, ``particles``, ``max_x_m`` of the metric) of snapshot ``k``, m."""
    from workbench.analysis.particles import (
        bulk_front_of,
        front_of,
        snapshot,
        velocity_fields,
    )

    p = metric.parameters
    dim = int(run.attrs["dimension"])
    fields = velocity_fields(dim) + (("held",) if "held" in run.variables else ())
    snap = snapshot(run, k, fields=fields)
    kinds = p["particles"].kinds
    inside = snap.subset(snap.positions[:, 0] <= p["max_x_m"])
    if p["front"] is FrontDefinition.BULK:
        value = bulk_front_of(inside, kinds)
    else:
        robust, farthest = front_of(inside, kinds)
        value = robust if p["front"] is FrontDefinition.ROBUST else farthest
    if not math.isfinite(value):
        t = float(run["time"].values[k])
        raise ValueError(f"metric {metric.name!r}: no {p['front'].value} front of the {p['particles'].value} "
                         f"particles at {t:g} s")
    return value


def _front_at(metric: Metric, run: xr.Dataset, case: Case):
    k, t = _snapshot_near(run, metric.parameters["time_s"])
    return _front_in(metric, run, k), {"time_s": t}


def _front_drift(metric: Metric, run: xr.Dataset, case: Case):
    """How far the front's particles moved over the ``window_s`` before ``time_s``, m: the
    particles of the metric's set (``x <= max_x_m``, held bed particles excluded) within
    2 d0 behind the front at ``time_s``, each one's largest ``|x(t) - x(time_s)|`` over the
    snapshots of the window, the largest of them. Followed by particle (the run's particle
    axis is the particle id), because the front itself moves in steps of its 2 d0 bins
    when one particle creeps across a bin edge."""
    from datasets.quantities import kind_codes
    from workbench.analysis.particles import snapshot_kinds
    from workbench.io.run_file import POSITION_NAMES, run_geometry

    p = metric.parameters
    k_end, t_end = _snapshot_near(run, p["time_s"])
    times = run["time"].values[: k_end + 1]
    window = np.nonzero(times >= t_end - p["window_s"] - 1e-9)[0]
    if window.size < 2:
        raise ValueError(f"metric {metric.name!r}: fewer than two snapshots in the {p['window_s']:g} s "
                         f"before {t_end:g} s; the run must write more often")
    front = _front_in(metric, run, k_end)
    dim, d0 = run_geometry(run)
    x = np.asarray(run[POSITION_NAMES[dim][0]].isel(time=window).values, dtype=np.float64)
    kind = snapshot_kinds(run.isel(time=k_end))
    end = x[-1]
    lead = np.isin(kind, kind_codes(p["particles"].kinds)) & np.isfinite(end)
    lead &= (end <= p["max_x_m"]) & (end >= front - 2.0 * d0)
    if "held" in run.variables:
        lead &= np.asarray(run["held"].isel(time=k_end).values) != 1
    value = float(np.nanmax(np.abs(x[:, lead] - end[lead])))  # lead holds the front's own bin
    return value, {"time_s": times[window], "front_m": front, "front_particles": int(lead.sum())}


def _station_profile(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.gridding import station_profiles

    p = metric.parameters
    k, t = _snapshot_near(run, p["time_s"])
    y = None if math.isnan(p["y_m"]) else p["y_m"]
    prof = station_profiles(run, [p["station_m"]], [t], y=y)
    u = prof["u"].isel(time=0, station=0).dropna("z")
    quantity = p["quantity"]
    if quantity is ProfileQuantity.FLOW_DEPTH:
        value = float(prof["flow_depth"].isel(time=0, station=0))
    elif u.size == 0:
        raise ValueError(f"metric {metric.name!r}: no grid node with particles at x = {p['station_m']} m, t = {t:g} s")
    elif quantity is ProfileQuantity.SURFACE_VELOCITY:
        value = float(prof["u_surface"].isel(time=0, station=0))
    else:
        value = float(u.isel(z=0))
    return value, {"time_s": t, "z_m": u["z"].values, "u_m_per_s": u.values}


def _bed_remaining(metric: Metric, run: xr.Dataset, case: Case):
    from workbench.analysis.particles import snapshot

    p = metric.parameters
    if "held" not in run.variables:
        raise ValueError(f"metric {metric.name!r}: the run has no 'held' field (a movable bed's output)")
    k, t = _snapshot_near(run, p["time_s"])
    d0 = float(run.attrs["d0"])
    x0, x1 = p["reach_m"]
    edges = np.arange(x0, x1 + 0.5 * d0, d0)

    def held_extremes(index: int, reduce) -> np.ndarray:
        """Per d0 column of the reach, ``reduce`` (np.maximum / np.minimum) of the held
        particles' heights; NaN where the column holds none."""
        snap = snapshot(run, index, fields=["held"])
        held = snap.subset(snap.fields["held"] == 1)
        column = np.digitize(held.positions[:, 0], edges) - 1
        inside = (column >= 0) & (column < edges.size - 1)
        start = -np.inf if reduce is np.maximum else np.inf
        out = np.full(edges.size - 1, start)
        reduce.at(out, column[inside], held.positions[inside, 2])
        out[~np.isfinite(out)] = np.nan
        return out

    top0, bottom0, top_t = held_extremes(0, np.maximum), held_extremes(0, np.minimum), held_extremes(k, np.maximum)
    bed = np.isfinite(top0)
    if not bed.any():
        raise ValueError(f"metric {metric.name!r}: no held bed particle in x = {x0} ... {x1} m at t = 0")
    thickness0 = top0[bed] - bottom0[bed] + d0
    left = np.where(np.isfinite(top_t[bed]), top_t[bed] - bottom0[bed] + d0, 0.0)
    return float(np.mean(left) / np.mean(thickness0)), {
        "time_s": t, "initial_thickness_m": float(np.mean(thickness0)), "thickness_m": float(np.mean(left)),
        "least_fraction": float(np.min(left / thickness0))}


def probe_window(metric: Metric, run: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """The probe series of the metric (``probe``) in its ``window_s``, after a centred
    moving average over ``smooth_s`` (the samples are evenly spaced): (times s, values)."""
    p = metric.parameters
    name = f"probe_{p['probe']}"
    if name not in run:
        probes = [v.removeprefix("probe_") for v in run.data_vars if v.startswith("probe_") and not v.endswith("_time")]
        raise ValueError(f"metric {metric.name!r}: the run has no probe {p['probe']!r}; it has "
                         f"{', '.join(probes) or 'none'}")
    series = run[name]
    time, values = np.asarray(series[series.dims[0]].values, float), np.asarray(series.values, float)
    t0, t1 = (float(v) for v in p["window_s"])
    if p["smooth_s"] > 0.0 and time.size > 1:
        width = max(1, int(round(p["smooth_s"] / (time[1] - time[0]))))
        values = np.convolve(values, np.ones(width) / width, mode="same")
    keep = (time >= t0) & (time <= t1)
    if not keep.any():
        raise ValueError(f"metric {metric.name!r}: probe {p['probe']!r} has no sample in [{t0:g}, {t1:g}] s "
                         f"(it spans {time[0]:g} to {time[-1]:g} s)")
    return time[keep], values[keep]


def _probe_peak(metric: Metric, run: xr.Dataset, case: Case):
    """The largest value of the (smoothed) probe series in the window, in its units."""
    time, values = probe_window(metric, run)
    k = int(np.argmax(values))
    return float(values[k]), {"time_s": time, "values": values, "peak_time_s": float(time[k]),
                              "units": run[f"probe_{metric.parameters['probe']}"].attrs.get("units", "1")}


def _probe_rise_time(metric: Metric, run: xr.Dataset, case: Case):
    """The first time the (smoothed) series reaches ``level`` (or ``fraction`` of its peak)
    in the window, s (linear between samples)."""
    time, values = probe_window(metric, run)
    p = metric.parameters
    level = p["level"] if math.isfinite(p["level"]) else p["fraction"] * values.max()
    if not (values >= level).any():
        raise ValueError(f"metric {metric.name!r}: probe {p['probe']!r} does not reach {level:g} in the window")
    k = int(np.argmax(values >= level))
    if k == 0:
        return float(time[0]), {"level": float(level)}
    t = time[k - 1] + (level - values[k - 1]) * (time[k] - time[k - 1]) / (values[k] - values[k - 1])
    return float(t), {"level": float(level)}


def _probe_reference_rms(metric: Metric, run: xr.Dataset, case: Case):
    """RMS of the probe's series minus the reference file's ``reference_column`` (linear in
    time onto the reference's times) over the reference's times in the window."""
    from datasets.reference import reference_table

    if case.reference is None or case.reference.file is None:
        raise ValueError(f"metric {metric.name!r}: the case has no reference file")
    table = reference_table(case.reference.file.name)
    column = metric.parameters["reference_column"]
    if column not in table:
        raise ValueError(f"metric {metric.name!r}: the reference {case.reference.file.name} has no column "
                         f"{column!r}; it has {', '.join(table)}")
    time, values = probe_window(metric, run)
    keep = (table["time_s"] >= time[0]) & (table["time_s"] <= time[-1])
    measured = table[column][keep]
    simulated = np.interp(table["time_s"][keep], time, values)
    return float(np.sqrt(np.mean((simulated - measured) ** 2))), {
        "time_s": time, "values": values, "reference_time_s": table["time_s"][keep], "reference": measured}


def _probe_noise(metric: Metric, run: xr.Dataset, case: Case):
    """RMS of the probe's samples about their centred moving average over ``smooth_s``, in
    the window, in the probe's units (the noise of a sensor at its rate)."""
    raw = replace(metric, parameters={**metric.parameters, "smooth_s": 0.0})
    time, values = probe_window(raw, run)
    _, smooth = probe_window(metric, run)
    return float(np.sqrt(np.mean((values - smooth) ** 2))), {"samples": int(time.size)}


METRIC_FUNCTIONS = {
    MetricKind.PROBE_PEAK: _probe_peak,
    MetricKind.PROBE_NOISE: _probe_noise,
    MetricKind.PROBE_REFERENCE_RMS: _probe_reference_rms,
    MetricKind.PROBE_RISE_TIME: _probe_rise_time,
    MetricKind.FRONT_POSITION: _front_at,
    MetricKind.FRONT_DRIFT: _front_drift,
    MetricKind.STATION_PROFILE: _station_profile,
    MetricKind.BED_REMAINING: _bed_remaining,
    MetricKind.FRONT_CURVE_ERROR: _front_curve_error,
    MetricKind.FRONT_ARRIVAL_TIME: _arrival,
    MetricKind.LAYER_MIXING: _layer_mixing,
    MetricKind.FRONT_ERROR: _front_error,
    MetricKind.HYDROSTATIC_PRESSURE_ERROR: _hydrostatic,
    MetricKind.MAX_SPEED: _max_speed,
    MetricKind.FRONT_SYMMETRY: _symmetry,
    MetricKind.WALL_GAP: _wall_gap,
    MetricKind.CORNER_GAP: _corner_gap,
    MetricKind.FLOW_HEIGHT: _flow_height,
}


def compute_metric(metric: Metric, run_file: Path | None, case: Case,
                   resolution: Resolution | None = Resolution.DEFAULT) -> MetricOutcome:
    """The metric's value on ``run_file``, judged with the known-miss record of ``resolution``
    (``None``: judged against the threshold alone)."""
    from workbench.io.run_file import open_run

    threshold = case.thresholds.get(metric.name)
    if run_file is None:
        return MetricOutcome(metric, None, threshold, error=f"run {metric.run!r} wrote no snapshot",
                             resolution=resolution)
    try:
        with open_run(run_file) as run:
            value, detail = METRIC_FUNCTIONS[metric.kind](metric, run, case)
    except ValueError as exc:
        return MetricOutcome(metric, None, threshold, error=str(exc), resolution=resolution)
    return MetricOutcome(metric, float(value), threshold, detail=detail, resolution=resolution)
