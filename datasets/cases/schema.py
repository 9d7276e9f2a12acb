"""The schema of a validation case: enums, the metric kinds with their parameters, and the
frozen dataclasses a case file loads into. The verdict of a value against a threshold
(:meth:`Threshold.judge`) is decided here, so that every consumer applies the same rule.
The metric implementations live in ``workbench.validation``.
"""
from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

#: the case of the README's main command
DEFAULT_CASE = "dam-break-2d"


class CaseError(ValueError):
    """A case file is invalid; the message names the file, key, value and allowed values."""


class Resolution(enum.Enum):
    QUICK = "quick"  # coarse, for the quick registry layer and `validate --quick`
    DEFAULT = "default"  # the scene as shipped
    FULL = "full"  # the resolution of the acceptance numbers


class ReferenceKind(enum.Enum):
    EXPERIMENT = "experiment"  # measured data shipped in datasets/reference/ with its origin
    ANALYTIC = "analytic"  # an exact solution (expression given)
    REPORT = "report"  # the report's stated numbers (statement given)
    SYNTHETIC = "synthetic"  # a twin experiment: data derived from synthetic footage of a run (file given)


class Evidence(enum.Enum):
    """What a threshold rests on; summaries count each class apart."""

    EXPERIMENT = "experiment"  # measured data of an independent experiment
    ANALYTIC = "analytic"  # an exact solution or an exact property of it (a bound, a symmetry)
    REPORT = "report"  # a statement read off the seed report
    SELF_CONSISTENCY = "self-consistency"  # the code against its own output (a twin experiment)
    CALIBRATION = "calibration"  # a threshold used to choose a parameter value of the case

    @property
    def independent(self) -> bool:
        """True for the references that the code and the report did not produce."""
        return self in (Evidence.EXPERIMENT, Evidence.ANALYTIC)


class Verdict(enum.Enum):
    """The verdict of one thresholded metric, and of a case (its worst metric)."""

    PASS = "PASS"  # the threshold is met
    FAIL = "FAIL"  # missed, or a known miss worse than its record, or a run that failed
    XFAIL = "XFAIL"  # a known miss not worse than its record beyond the stated tolerance
    XPASS = "XPASS"  # a known miss that is now met: the case file must be updated
    ERROR = "ERROR"  # the metric could not be computed
    INFO = "INFO"  # a metric without a threshold

    @property
    def blocks(self) -> bool:
        """True for the verdicts that make ``workbench validate`` exit 1 (XFAIL only with --strict)."""
        return self in (Verdict.FAIL, Verdict.XPASS, Verdict.ERROR)


#: a case's verdict is the first of these that one of its metrics has
CASE_VERDICT_ORDER = (Verdict.ERROR, Verdict.FAIL, Verdict.XPASS, Verdict.XFAIL, Verdict.PASS)


class MetricKind(enum.Enum):
    """Metrics a case can ask for; implemented in ``workbench.validation``."""

    FRONT_ERROR = "front_error"  # dam-break front Z(T) against the reference curve
    HYDROSTATIC_PRESSURE_ERROR = "hydrostatic_pressure_error"  # gridded p vs rho g (H - z)
    MAX_SPEED = "max_speed"  # largest fluid particle speed after a time
    FRONT_SYMMETRY = "front_symmetry"  # asymmetry of the +/- fronts about a centre, in d0
    WALL_GAP = "wall_gap"  # largest gap between the fluid and a side wall at a time, in d0
    CORNER_GAP = "corner_gap"  # largest distance from a tank corner to the fluid at a time, in d0
    FRONT_ARRIVAL_TIME = "front_arrival_time"  # first time the front of a particle set reaches a station
    LAYER_MIXING = "layer_mixing"  # fraction of solid particles above the lowest liquid one of their column
    FRONT_CURVE_ERROR = "front_curve_error"  # flume front x(t) against a reference front curve, m
    FLOW_HEIGHT = "flow_height"  # height of the highest flow particle above z = 0 at a time, m
    FRONT_POSITION = "front_position"  # the front x of a particle set at a time, m
    FRONT_DRIFT = "front_drift"  # how far that front moved over a window before a time, m
    STATION_PROFILE = "station_profile"  # surface / near-bed velocity or flow depth of the d0-grid profile
    BED_REMAINING = "bed_remaining"  # movable-bed thickness left at a time over a reach, fraction of the initial
    PROBE_PEAK = "probe_peak"  # the largest value of a probe's (smoothed) series in a time window
    PROBE_RISE_TIME = "probe_rise_time"  # when that series first reaches a fraction of its window peak, s
    PROBE_NOISE = "probe_noise"  # RMS of a probe's series about its moving average in a window
    PROBE_REFERENCE_RMS = "probe_reference_rms"  # RMS of a probe's series minus a column of the reference file


class ParticleSet(enum.Enum):
    FLOW = "flow"  # fluid and solid particles
    FLUID = "fluid"  # liquid phase
    SOLID = "solid"  # solid phase (mode A two-phase)

    @property
    def kinds(self) -> tuple[str, ...]:
        return {"flow": ("fluid", "solid"), "fluid": ("fluid",), "solid": ("solid",)}[self.value]


class Statistic(enum.Enum):
    MAX_ABS = "max_abs"
    RMS = "rms"
    MEAN = "mean"


class FrontDefinition(enum.Enum):
    ROBUST = "robust"  # downstream end of the largest particle body (splashes ahead ignored)
    FARTHEST = "farthest"  # the farthest flow particle
    BULK = "bulk"  # downstream end of the flow deeper than d0/2 (workbench.analysis.particles.bulk_front)


class ProfileQuantity(enum.Enum):
    SURFACE_VELOCITY = "surface_velocity"  # u of the highest grid node with particles, m/s
    NEAR_BED_VELOCITY = "near_bed_velocity"  # u of the lowest grid node with particles, m/s
    FLOW_DEPTH = "flow_depth"  # surface minus bed at the station, m


class TimeShift(enum.Enum):
    NONE = "none"
    BEST = "best"  # shift in [-1, 1] of T minimising the RMS error (the experiment's gate delay)


class FigureKind(enum.Enum):
    """Figures a case report can hold; drawn by ``reports.figures``."""

    MARTIN_MOYCE_FRONT = "martin-moyce-front"
    HYDROSTATIC_PRESSURE = "hydrostatic-pressure"
    COLUMN_COLLAPSE_EXTENT = "column-collapse-extent"
    FIG14_COLUMN_COLLAPSE = "fig-14"
    FIG12_SETTLING = "fig-12"
    FIG16_FLUME_SNAPSHOTS = "fig-16"
    FIG17_FLUME_PROFILES = "fig-17"
    PROBE_SERIES = "probe-series"  # the probe_peak metrics' series against the reference band
    PROBE_REFERENCE = "probe-reference"  # the probe_reference_rms metrics' series against the reference, a panel each


_REQUIRED = object()
#: parameters of each metric kind: name -> (type, default (_REQUIRED: must be given), meaning)
#: the front of a particle set, shared by the metrics that take one
_FRONT_PARAMETERS = {
    "front": (FrontDefinition, FrontDefinition.BULK, "robust, farthest or bulk (deeper than d0/2)"),
    "particles": (ParticleSet, ParticleSet.FLOW, "flow, fluid or solid: whose front"),
    "max_x_m": (float, math.inf, "particles beyond this x (m) are not counted (an open end they fall off)"),
}

#: the probe series of a run, shared by the probe metrics
_PROBE_PARAMETERS = {
    "probe": (str, _REQUIRED, "the probe's name in the run's scene ([[probes]])"),
    "window_s": (list, _REQUIRED, "[t0, t1]: the time window (s)"),
    "smooth_s": (float, 0.0, "a centred moving average over this many seconds first (0: the samples as written)"),
}

METRIC_PARAMETERS: dict[MetricKind, dict[str, tuple[Any, Any, str]]] = {
    MetricKind.PROBE_PEAK: dict(_PROBE_PARAMETERS),
    MetricKind.PROBE_NOISE: {
        "probe": _PROBE_PARAMETERS["probe"],
        "window_s": _PROBE_PARAMETERS["window_s"],
        "smooth_s": (float, _REQUIRED, "the moving average's length (s) the noise is measured about"),
    },
    MetricKind.PROBE_RISE_TIME: {
        **_PROBE_PARAMETERS,
        "fraction": (float, 0.5, "the fraction of the window's peak the series must reach"),
        "level": (float, math.nan, "an absolute level (the probe's units) to reach instead of the fraction"),
    },
    MetricKind.PROBE_REFERENCE_RMS: {
        **_PROBE_PARAMETERS,
        "reference_column": (str, _REQUIRED, "the column of the case's reference file (on its time_s column)"),
    },
    MetricKind.FRONT_ERROR: {
        "column_width_m": (float, _REQUIRED, "initial column width a (m): Z = x/a, T = t sqrt(2 g/a)"),
        "statistic": (Statistic, Statistic.MAX_ABS, "max_abs, rms or mean of (Z_sim - Z_ref)/Z_ref"),
        "max_T": (float, 3.0, "reference points with T <= max_T (dimensionless time)"),
        "time_shift": (TimeShift, TimeShift.NONE, "none, or best (shift that minimises the RMS error)"),
        "fixed_time_shift_T": (float, 0.0, "a fixed start delay of the experiment in T, not fitted: the simulation "
                               "is compared at T_sim + shift (0.175 for Martin & Moyce's release, as the Lethe "
                               "benchmark corrects it); only with time_shift = 'none'"),
        "back_wall_m": (float, 0.0, "x of the back wall (m); Z is measured from it"),
        "gravity_m_per_s2": (float, 9.81, "g of the dimensionless time (m/s2)"),
    },
    MetricKind.HYDROSTATIC_PRESSURE_ERROR: {
        "depth_m": (float, _REQUIRED, "still-water depth H (m)"),
        "width_m": (float, _REQUIRED, "tank width (m); the fluid spans x in [0, width]"),
        "density_kg_per_m3": (float, 1000.0, "fluid density rho (kg/m3)"),
        "gravity_m_per_s2": (float, 9.81, "g (m/s2)"),
        "after_s": (float, _REQUIRED, "settling time (s): snapshots at t >= after_s are averaged"),
    },
    MetricKind.MAX_SPEED: {
        "after_s": (float, 0.0, "only snapshots at t >= after_s (s)"),
    },
    MetricKind.FRONT_SYMMETRY: {
        "centre_m": (list, _REQUIRED, "[x, y] of the symmetry centre (m)"),
    },
    MetricKind.WALL_GAP: {
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
        "walls_min_m": (list, _REQUIRED, "[x, y] of the inner faces of the low walls (m)"),
        "walls_max_m": (list, _REQUIRED, "[x, y] of the inner faces of the high walls (m)"),
    },
    MetricKind.CORNER_GAP: {
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
        "walls_min_m": (list, _REQUIRED, "[x, y] of the inner faces of the low walls (m)"),
        "walls_max_m": (list, _REQUIRED, "[x, y] of the inner faces of the high walls (m)"),
    },
    MetricKind.FRONT_ARRIVAL_TIME: {
        "station_m": (float, _REQUIRED, "streamwise station x (m) the front must reach"),
        "particles": (ParticleSet, ParticleSet.FLOW, "flow, fluid or solid: whose front"),
    },
    MetricKind.LAYER_MIXING: {
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
    },
    MetricKind.FLOW_HEIGHT: {
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
    },
    MetricKind.FRONT_POSITION: {
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
        **_FRONT_PARAMETERS,
    },
    MetricKind.FRONT_DRIFT: {
        "time_s": (float, _REQUIRED, "the end of the window: a snapshot time (s)"),
        "window_s": (float, 0.2, "the window's length (s)"),
        **_FRONT_PARAMETERS,
    },
    MetricKind.STATION_PROFILE: {
        "station_m": (float, _REQUIRED, "streamwise station x (m)"),
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
        "quantity": (ProfileQuantity, _REQUIRED, "surface_velocity, near_bed_velocity or flow_depth"),
        "y_m": (float, math.nan, "3D: cross-stream position of the profile (m); default: the mean over the width"),
    },
    MetricKind.BED_REMAINING: {
        "time_s": (float, _REQUIRED, "the snapshot time (s)"),
        "reach_m": (list, _REQUIRED, "[x0, x1] of the reach (m), columns d0 wide"),
    },
    MetricKind.FRONT_CURVE_ERROR: {
        "statistic": (Statistic, Statistic.RMS, "rms, max_abs or mean of x_sim - x_ref over the reference times (m)"),
        "front": (FrontDefinition, FrontDefinition.ROBUST, "robust or farthest front of the flow (held bed particles excluded)"),
    },
}


@dataclass(frozen=True)
class Run:
    """One simulation of a case: a scene and its overrides per resolution."""

    name: str
    scene: str  # shipped scene name, or an absolute path to a .toml beside the case
    overrides: tuple[str, ...] = ()
    quick: tuple[str, ...] = ()
    full: tuple[str, ...] = ()
    label: str = ""

    def overrides_for(self, resolution: Resolution) -> tuple[str, ...]:
        """The scene overrides of a resolution (common ones first, later ones win)."""
        extra = {Resolution.QUICK: self.quick, Resolution.FULL: self.full}.get(resolution, ())
        return self.overrides + extra


@dataclass(frozen=True)
class Reference:
    kind: ReferenceKind
    origin: str
    file: Path | None = None
    expression: str = ""
    statement: str = ""

    def curve(self):
        """The shipped reference curve of ``file`` (:class:`datasets.reference.ReferenceCurve`)."""
        from datasets import reference as _reference

        loaders = {
            "martin_moyce_1952_n2-2_front_table2.csv": _reference.martin_moyce_1952_front,
            "koshizuka_oka_1996_front_pysph.csv": _reference.koshizuka_oka_1996_front,
            _reference.FRONT_FLUME_TWIN_FILE: _reference.front_flume_3d_twin_front,
        }
        if self.file is None or self.file.name not in loaders:
            raise CaseError(f"reference file {self.file!s} has no curve loader; curves: {', '.join(loaders)}")
        return loaders[self.file.name]()

    def band(self):
        """The shipped measured series with its repeat band of ``file``
        (:class:`datasets.reference.ReferenceBand`)."""
        from datasets import reference as _reference

        loaders = {_reference.LOBOVSKY_SENSOR1_FILE: _reference.lobovsky_2014_sensor1}
        if self.file is None or self.file.name not in loaders:
            raise CaseError(f"reference file {self.file!s} has no band loader; bands: {', '.join(loaders)}")
        return loaders[self.file.name]()


@dataclass(frozen=True)
class Metric:
    name: str
    kind: MetricKind
    run: str
    units: str
    description: str
    parameters: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class MissRecord:
    """The measured value of a known miss at one resolution."""

    value: float
    date: str  # ISO date of the measurement
    how: str = ""  # the command or run it was measured with, when not `workbench validate`


@dataclass(frozen=True)
class KnownMiss:
    """A threshold the code is known to miss, recorded as a regression baseline.

    ``records`` holds the measured value per resolution; at a resolution without a record
    the threshold is judged as if it had no known miss. ``tolerance`` (in the metric's
    units) is how much further from the threshold than the record a value may lie and
    still count as the same miss.
    """

    note: str
    tolerance: float
    records: Mapping[Resolution, MissRecord]

    def describe_records(self, how: bool = False) -> str:
        """``quick 1.265 (2026-12-13), default 1.272 (...)``; with ``how``, each record's command."""
        return ", ".join(f"{res.value} {rec.value:.4g} ({rec.date}" + (f"; {rec.how}" if how and rec.how else "") + ")"
                         for res, rec in self.records.items())


@dataclass(frozen=True)
class Judgement:
    verdict: Verdict
    note: str = ""


@dataclass(frozen=True)
class Threshold:
    """``value <= max`` and/or ``value >= min`` for the metric of the same name."""

    metric: str
    rationale: str
    evidence: Evidence
    max: float | None = None
    min: float | None = None
    source: str = ""
    known_miss: KnownMiss | None = None

    def passes(self, value: float) -> bool:
        if value is None or not math.isfinite(value):
            return False
        if self.max is not None and not value <= self.max:
            return False
        if self.min is not None and not value >= self.min:
            return False
        return True

    def shortfall(self, value: float) -> float:
        """How far ``value`` lies outside the allowed range (0 inside it), in the metric's units."""
        if value is None or not math.isfinite(value):
            return math.inf
        over = value - self.max if self.max is not None else 0.0
        under = self.min - value if self.min is not None else 0.0
        return max(over, under, 0.0)

    def record(self, resolution: Resolution | None) -> MissRecord | None:
        """The recorded known miss at ``resolution``, if there is one."""
        return None if self.known_miss is None else self.known_miss.records.get(resolution)

    def judge(self, value: float | None, resolution: Resolution | None) -> Judgement:
        """PASS / FAIL, or XFAIL / XPASS for a known miss recorded at ``resolution``
        (``None``: no record applies). A known miss whose record misses the threshold by no
        more than its tolerance is undecided: a value that meets the threshold is an XFAIL
        too (not an XPASS), one beyond the tolerance a FAIL."""
        record = self.record(resolution)
        if self.passes(value):
            if record is None:
                return Judgement(Verdict.PASS)
            if self.shortfall(record.value) <= self.known_miss.tolerance:
                # a record within its tolerance of the threshold: a value that meets it is
                # inside the scatter the tolerance allows, no evidence of an improvement
                return Judgement(Verdict.XFAIL, f"met here, but the record ({record.value:.4g} on {record.date}) "
                                                f"lies within its tolerance {self.known_miss.tolerance:g} of the "
                                                f"threshold: undecided at this resolution: {self.known_miss.note}")
            return Judgement(Verdict.XPASS, f"known miss now met (recorded {record.value:.4g} on {record.date}): "
                                            "update the case file")
        if record is None:
            return Judgement(Verdict.FAIL)
        tolerance = self.known_miss.tolerance
        if self.shortfall(value) <= self.shortfall(record.value) + tolerance:
            return Judgement(Verdict.XFAIL, f"known miss, recorded {record.value:.4g} on {record.date} "
                                            f"(tolerance {tolerance:g}): {self.known_miss.note}")
        return Judgement(Verdict.FAIL, f"known miss made worse: recorded {record.value:.4g} on {record.date}, "
                                       f"tolerance {tolerance:g}")

    def describe(self) -> str:
        parts = []
        if self.min is not None:
            parts.append(f">= {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        return " and ".join(parts)


@dataclass(frozen=True)
class Calibration:
    """A parameter of the case chosen on some of its thresholds; others are held out."""

    parameter: str  # the scene option, e.g. "collisional_stress.alpha"
    value: float
    calibrated_on: tuple[str, ...]  # metrics whose thresholds chose the value (evidence 'calibration')
    held_out: tuple[str, ...]  # thresholds not used to choose it, the check of the calibration
    how: str


@dataclass(frozen=True)
class Case:
    name: str
    title: str
    description: str
    runs: tuple[Run, ...]
    reference: Reference
    metrics: tuple[Metric, ...]
    thresholds: Mapping[str, Threshold]
    figures: tuple[FigureKind, ...] = ()
    expected_runtime: str = ""
    calibrations: tuple[Calibration, ...] = ()
    ci: bool = False  # part of the CI validation layer: validated at quick resolution by the test suite
    path: Path | None = None
    source_toml: str = ""

    def run(self, name: str) -> Run:
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(f"case {self.name!r} has no run {name!r}; runs: {', '.join(r.name for r in self.runs)}")
