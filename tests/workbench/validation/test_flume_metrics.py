"""The flume metrics of workbench.validation (front_position, front_drift, station_profile,
bed_remaining) and workbench.analysis.particles.bulk_front, on synthetic runs with known answers
(lattice blocks written in the solver's run format by tests/fixtures/synthetic.py)."""
import numpy as np
import pytest

from datasets.cases import CaseError, loads_case
from helpers import assert_close
from validation_helpers import metric_named
from workbench.analysis.particles import bulk_front
from fixtures.synthetic import SyntheticSnapshot, lattice, particle_run, write_run
from workbench.validation.case_metrics import compute_metric

D0 = 0.01
FLUID, SOLID = 0, 4  # KIND_FLAGS codes of datasets.quantities

CASE = """
[case]
name = "synthetic-flume"
[[runs]]
name = "r"
scene = "numerical-flume-3d"
[reference]
kind = "report"
statement = "test"
origin = "test"
[metrics.bulk]
kind = "front_position"
units = "m"
time_s = 1.0
[metrics.bulk_inside]
kind = "front_position"
units = "m"
time_s = 1.0
max_x_m = 0.5
[metrics.robust]
kind = "front_position"
units = "m"
time_s = 1.0
front = "robust"
[metrics.farthest]
kind = "front_position"
units = "m"
time_s = 1.0
front = "farthest"
[metrics.drift]
kind = "front_drift"
units = "m"
time_s = 1.0
window_s = 0.2
[metrics.surface]
kind = "station_profile"
units = "m s-1"
station_m = 0.4
time_s = 1.0
quantity = "surface_velocity"
[metrics.bed]
kind = "station_profile"
units = "m s-1"
station_m = 0.4
time_s = 1.0
quantity = "near_bed_velocity"
[metrics.depth]
kind = "station_profile"
units = "m"
station_m = 0.4
time_s = 1.0
quantity = "flow_depth"
[metrics.left]
kind = "bed_remaining"
units = "1"
time_s = 1.0
reach_m = [0.0, 0.4]
[thresholds.bulk]
max = 1.0
evidence = "analytic"
rationale = "test"
"""


@pytest.fixture(scope="module")
def case():
    return loads_case(CASE)


def _sheet_with_spray(dimension: int, width_m: float = 0.07):
    """A 10 d0 deep block over x = 0-0.6 m, a one-layer sheet over 0.6-0.7 m (d0 deep)
    and single particles every 5 d0 from 0.7 to 1.2 m (the spray, at the bed)."""
    lateral = [(0.0, width_m)] if dimension == 3 else []
    body = lattice(D0, [(0.0, 0.6)] + lateral + [(0.0, 10 * D0)])
    sheet = lattice(D0, [(0.6, 0.7)] + lateral + [(0.0, D0)])
    spray_x = 0.7 + (np.arange(10) * 5 + 0.5) * D0
    spray = np.zeros((spray_x.size, dimension))
    spray[:, 0] = spray_x
    spray[:, -1] = 0.5 * D0
    if dimension == 3:
        spray[:, 1] = 0.5 * width_m
    return np.vstack([body, sheet, spray])


@pytest.mark.parametrize("dimension", [2, 3])
def test_bulk_front_ends_where_the_flow_is_half_a_d0_deep(dimension):
    """The one-layer sheet (d0 deep) counts, the spray ahead (one particle per 5 d0: 0.2 d0
    deep in 2D, far less across 7 cm in 3D) does not; a deeper threshold stops at the body."""
    pos = _sheet_with_spray(dimension)
    width = 0.07
    front = bulk_front(pos[:, 0], D0, dimension, width)
    assert_close(front, 0.7, atol=2 * D0, what="bulk front at the sheet's end")
    assert front < 0.7 + 2 * D0 < pos[:, 0].max()
    assert_close(bulk_front(pos[:, 0], D0, dimension, width, min_depth_m=2 * D0), 0.6, atol=2 * D0,
                 what="bulk front with a 2 d0 threshold")
    assert np.isnan(bulk_front(np.array([]), D0, dimension, width))


def test_bulk_front_rejects_bad_dimension_and_width():
    with pytest.raises(ValueError, match="dimension=4; allowed: 2, 3"):
        bulk_front(np.zeros(3), D0, 4)
    with pytest.raises(ValueError, match="width_m=0"):
        bulk_front(np.zeros(3), D0, 3, 0.0)


def _run(path, positions, velocity_x, kind=None, held=None, times=(0.0, 1.0)):
    snaps = []
    for t in times:
        pos = positions(t) if callable(positions) else positions
        vel = np.zeros_like(pos)
        vel[:, 0] = velocity_x(pos) if callable(velocity_x) else velocity_x
        k = np.full(pos.shape[0], FLUID, dtype=np.int8) if kind is None else kind
        extra = {} if held is None else {"held": held(t, pos).astype(float)}
        snaps.append(SyntheticSnapshot(t, pos, vel, k, extra=extra))
    return write_run(path, particle_run(snaps, D0, capacity=max(s.positions.shape[0] for s in snaps)))


def test_front_positions_of_a_sheet_with_spray(case, tmp_path):
    pos = _sheet_with_spray(3)
    run = _run(tmp_path / "sheet.nc", pos, 1.0)
    bulk = compute_metric(metric_named(case, "bulk"), run, case)
    assert_close(bulk.value, 0.7, atol=2 * D0, what="bulk front")
    assert bulk.verdict == "PASS"
    assert_close(compute_metric(metric_named(case, "farthest"), run, case).value, pos[:, 0].max() + 0.5 * D0,
                 atol=1e-6, what="farthest front (float32 positions)")
    # the spray is 5 d0 apart, more than the robust front's 2 d0 gap: the robust front is the
    # sheet's, with the first spray particle, which touches it (centre at 0.7 m + d0/2)
    assert_close(compute_metric(metric_named(case, "robust"), run, case).value, 0.7 + D0, atol=1e-6, what="robust front")
    # particles beyond max_x_m (an open end) do not count
    assert_close(compute_metric(metric_named(case, "bulk_inside"), run, case).value, 0.5, atol=2 * D0,
                 what="bulk front inside x <= 0.5 m")


def test_station_profile_of_a_two_layer_flow(case, tmp_path):
    """A 12 d0 deep 2D block: 0.5 m/s below z = 6 d0, 2.0 m/s above. The lowest grid node
    sees only the slow layer, the highest only the fast one; the depth is the block's."""
    pos = lattice(D0, [(0.0, 0.8), (0.0, 12 * D0)])
    run = _run(tmp_path / "layers.nc", pos, lambda p: np.where(p[:, 1] < 6 * D0, 0.5, 2.0))
    assert_close(compute_metric(metric_named(case, "surface"), run, case).value, 2.0, atol=1e-9, what="surface")
    assert_close(compute_metric(metric_named(case, "bed"), run, case).value, 0.5, atol=1e-9, what="near bed")
    assert_close(compute_metric(metric_named(case, "depth"), run, case).value, 12 * D0, atol=1e-6, what="depth")


def test_bed_remaining_after_the_top_half_is_released(case, tmp_path):
    """A held bed of 6 layers over x = 0-0.8 m; at 1 s the top 3 layers over x < 0.2 m are
    released: half the thickness left over half the reach, 0.75 on average over 0-0.4 m."""
    pos = lattice(D0, [(0.0, 0.8), (0.0, 6 * D0)])
    kind = np.full(pos.shape[0], SOLID, dtype=np.int8)

    def held(t, p):
        released = (t > 0) & (p[:, 0] < 0.2) & (p[:, 1] > 3 * D0)
        return ~released

    run = _run(tmp_path / "bed.nc", pos, 0.0, kind=kind, held=held)
    out = compute_metric(metric_named(case, "left"), run, case)
    assert_close(out.value, 0.75, atol=1e-6, what="bed left over 0-0.4 m (float32 positions)")
    assert_close(out.detail["least_fraction"], 0.5, atol=1e-6, what="least column")
    no_held = _run(tmp_path / "nobed.nc", pos, 0.0, kind=kind)
    out = compute_metric(metric_named(case, "left"), no_held, case)
    assert out.verdict == "ERROR" and "no 'held' field" in out.error


@pytest.mark.parametrize("old, new, message", [
    ('time_s = 1.0\nfront = "robust"', 'time_s = 1.0\nfront = "sideways"', "'metrics.robust.front' = 'sideways'"),
    ('quantity = "flow_depth"', 'quantity = "depth"', "allowed: 'surface_velocity', 'near_bed_velocity', 'flow_depth'"),
    ("reach_m = [0.0, 0.4]", "reach_m = [0.4, 0.0]", "'metrics.left.reach_m' = [0.4, 0.0] must be [x0, x1]"),
])
def test_bad_flume_metric_keys_are_rejected_naming_key_value_and_allowed(old, new, message):
    assert old in CASE
    with pytest.raises(CaseError, match=message.replace("[", r"\[").replace("]", r"\]")):
        loads_case(CASE.replace(old, new, 1))


def test_a_bulk_front_curve_is_rejected():
    text = CASE.replace("[metrics.bulk]\nkind = \"front_position\"\nunits = \"m\"\ntime_s = 1.0\n",
                        "[metrics.bulk]\nkind = \"front_curve_error\"\nunits = \"m\"\nfront = \"bulk\"\n", 1)
    with pytest.raises(CaseError, match="'bulk' is not allowed for a front curve"):
        loads_case(text)


def test_front_drift_follows_the_front_particles_over_the_window(case, tmp_path):
    """A block stretching along x until 0.9 s and then resting: over the window 0.8-1.0 s
    the leading particle (lattice x0 = 0.295 m, at x0 (1 + 0.5 t)) moved 0.05 x0; the
    stretch before 0.8 s not counted."""
    block = lattice(D0, [(0.0, 0.3), (0.0, 5 * D0)])

    def positions(t):
        moved = block.copy()
        moved[:, 0] *= 1.0 + 0.5 * min(t, 0.9)
        return moved

    times = (0.0, 0.4, 0.8, 0.9, 1.0)
    run = _run(tmp_path / "drift.nc", positions, 0.0, times=times)
    drift = compute_metric(metric_named(case, "drift"), run, case)
    assert_close(drift.value, 0.05 * (0.3 - 0.5 * D0), rtol=1e-5, what="front particles' drift over 0.8-1.0 s")


def test_front_drift_does_not_step_when_a_creeping_particle_crosses_a_bin_edge(case, tmp_path):
    """A deposit at rest but for one particle of its thin tail, which creeps 1 mm over the
    window into the bin of the next: the bulk front steps by a 2 d0 bin, the drift is the
    1 mm the particle moved."""
    block = lattice(D0, [(0.0, 0.3), (0.0, 2 * D0)])
    # one particle per 2 d0 bin (bins from x = 0.005 m): too thin to count; the middle one
    # 0.5 mm short of the next bin's edge at 0.345 m
    tail_x = np.array([0.321, 0.3445, 0.361])

    def positions(t):
        x = tail_x.copy()
        x[1] += 1e-3 * max(t - 0.8, 0.0) / 0.2
        tail = np.column_stack([x, np.full(x.size, 0.5 * D0)])
        return np.vstack([block, tail])

    fronts = [bulk_front(positions(t)[:, 0], D0, 2) for t in (0.8, 1.0)]
    assert fronts[1] - fronts[0] > 5.9 * D0  # the bin front steps to the tail's end
    run = _run(tmp_path / "creep.nc", positions, 0.0, times=(0.0, 0.8, 0.9, 1.0))
    drift = compute_metric(metric_named(case, "drift"), run, case)
    assert_close(drift.value, 1e-3, rtol=1e-4, what="drift of the creeping particle")
