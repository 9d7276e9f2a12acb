"""The validation-case registry: one TOML file per case in ``datasets/cases/``.

A case is one or more simulation runs (a scene, shipped or beside the case file, with
overrides per resolution), a reference (experimental data with its origin, an analytic
solution, or the report's stated numbers), the metrics to compute from the runs and a
threshold per metric with its rationale and evidence class, known misses recorded as
regression baselines, and the calibrations with their held-out thresholds. The format is
documented in ``docs/validation.md``; the thresholds are meant to be edited there, never
in code. The verdict of a value against a threshold (:meth:`Threshold.judge`) is decided
here too, so that every consumer applies the same rule.

Parsing happens here, once: an unknown key, a wrong type, an unknown metric kind or
parameter, a threshold without rationale or evidence or for an unknown metric raise
:class:`CaseError` naming the key, the value and what is allowed. Option strings become
enums here and nowhere else. This module imports nothing of the project's other
packages (``datasets`` is the data model); the metric implementations live in
``workbench.validation``.
"""
from __future__ import annotations

import enum
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

CASE_DIR = Path(__file__).resolve().parent / "cases"
REFERENCE_DIR = Path(__file__).resolve().parent / "reference"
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
    STATION_PROFILE = "station_profile"  # surface / near-bed velocity or flow depth of the d0-grid profile
    BED_REMAINING = "bed_remaining"  # movable-bed thickness left at a time over a reach, fraction of the initial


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
    BULK = "bulk"  # downstream end of the flow deeper than d0/2 (workbench.particles.bulk_front)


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


_REQUIRED = object()
#: parameters of each metric kind: name -> (type, default (_REQUIRED: must be given), meaning)
METRIC_PARAMETERS: dict[MetricKind, dict[str, tuple[Any, Any, str]]] = {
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
        "front": (FrontDefinition, FrontDefinition.BULK, "robust, farthest or bulk (deeper than d0/2)"),
        "particles": (ParticleSet, ParticleSet.FLOW, "flow, fluid or solid: whose front"),
        "max_x_m": (float, math.inf, "particles beyond this x (m) are not counted (an open end they fall off)"),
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
        (``None``: no record applies)."""
        record = self.record(resolution)
        if self.passes(value):
            if record is None:
                return Judgement(Verdict.PASS)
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


# ----------------------------------------------------------------------------- parsing
class _Table:
    """A TOML table with the keys read so far, so unknown keys can be reported."""

    def __init__(self, data: Any, path: str, where: str):
        if not isinstance(data, dict):
            raise CaseError(f"{where}: '{path}' must be a table, got {type(data).__name__}")
        self.data, self.path, self.where, self.used = data, path, where, set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def get(self, name: str, kind: type, default: Any = _REQUIRED) -> Any:
        self.used.add(name)
        if name not in self.data:
            if default is _REQUIRED:
                if isinstance(kind, type) and issubclass(kind, enum.Enum):
                    raise CaseError(f"{self.where}: '{self.key(name)}' is missing; allowed: "
                                    f"{', '.join(repr(m.value) for m in kind)}")
                raise CaseError(f"{self.where}: '{self.key(name)}' is missing (a {kind.__name__} is needed)")
            return default
        value = self.data[name]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(kind, type) and issubclass(kind, enum.Enum):
            allowed = [m.value for m in kind]
            if value not in allowed:
                raise CaseError(f"{self.where}: '{self.key(name)}' = {value!r} is not allowed; "
                                f"allowed: {', '.join(map(repr, allowed))}")
            return kind(value)
        if kind is list:
            if not isinstance(value, list):
                raise CaseError(f"{self.where}: '{self.key(name)}' = {value!r} must be a list")
            return value
        if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
            raise CaseError(f"{self.where}: '{self.key(name)}' = {value!r} must be a {kind.__name__}")
        if kind is float and not math.isfinite(value):
            raise CaseError(f"{self.where}: '{self.key(name)}' = {value!r} must be finite")
        return value

    def strings(self, name: str) -> tuple[str, ...]:
        value = self.get(name, list, [])
        if not all(isinstance(v, str) for v in value):
            raise CaseError(f"{self.where}: '{self.key(name)}' = {value!r} must be a list of strings "
                            "such as \"numerics.d0=0.01\"")
        return tuple(value)

    def finish(self, allowed_extra: tuple[str, ...] = ()) -> None:
        unknown = sorted(set(self.data) - self.used - set(allowed_extra))
        if unknown:
            allowed = sorted(self.used | set(allowed_extra))
            raise CaseError(f"{self.where}: unknown key '{self.key(unknown[0])}'; allowed: {', '.join(allowed)}")


def _parse(raw: Mapping[str, Any], where: str, base: Path | None) -> Case:
    top = _Table(dict(raw), "", where)
    c = _Table(top.get("case", dict), "case", where)
    name = c.get("name", str)
    title = c.get("title", str, name)
    description = c.get("description", str, "")
    runtime = c.get("expected_runtime", str, "")
    ci = c.get("ci", bool, False)
    figures = []
    for value in c.get("figures", list, []):
        allowed = [f.value for f in FigureKind]
        if value not in allowed:
            raise CaseError(f"{where}: 'case.figures' has {value!r}; allowed: {', '.join(map(repr, allowed))}")
        figures.append(FigureKind(value))
    c.finish()

    runs_raw = top.get("runs", list)
    if not runs_raw:
        raise CaseError(f"{where}: 'runs' is empty; give at least one [[runs]] table")
    runs: list[Run] = []
    for index, item in enumerate(runs_raw):
        t = _Table(item, f"runs[{index}]", where)
        run_name = t.get("name", str)
        scene = t.get("scene", str)
        if scene.endswith(".toml"):
            path = Path(scene)
            if not path.is_absolute() and base is not None:
                path = base / path
            if not path.exists():
                raise CaseError(f"{where}: '{t.key('scene')}' = {scene!r}: file {str(path)!r} does not exist")
            scene = str(path)
        runs.append(Run(run_name, scene, t.strings("overrides"), t.strings("quick"), t.strings("full"),
                        t.get("label", str, run_name)))
        t.finish()
    names = [r.name for r in runs]
    if len(set(names)) != len(names):
        raise CaseError(f"{where}: run names must be unique; got {names}")

    r = _Table(top.get("reference", dict), "reference", where)
    kind = r.get("kind", ReferenceKind)
    origin = r.get("origin", str)
    file_name = r.get("file", str, "")
    file = None
    if file_name:
        file = REFERENCE_DIR / file_name
        if not file.exists():
            shipped = sorted(p.name for p in REFERENCE_DIR.glob("*.csv"))
            raise CaseError(f"{where}: 'reference.file' = {file_name!r} is not in datasets/reference/; "
                            f"shipped: {', '.join(shipped)}")
    reference = Reference(kind, origin, file, r.get("expression", str, ""), r.get("statement", str, ""))
    r.finish()
    if kind in (ReferenceKind.EXPERIMENT, ReferenceKind.SYNTHETIC) and file is None:
        raise CaseError(f"{where}: 'reference.kind' = {kind.value!r} needs 'reference.file' (the data with its origin)")
    if kind is ReferenceKind.ANALYTIC and not reference.expression:
        raise CaseError(f"{where}: 'reference.kind' = 'analytic' needs 'reference.expression'")
    if kind is ReferenceKind.REPORT and not reference.statement:
        raise CaseError(f"{where}: 'reference.kind' = 'report' needs 'reference.statement' (the report's words)")

    metrics_raw = top.get("metrics", dict)
    if not metrics_raw:
        raise CaseError(f"{where}: 'metrics' is empty; give at least one [metrics.NAME] table")
    metrics: list[Metric] = []
    for metric_name, item in metrics_raw.items():
        t = _Table(item, f"metrics.{metric_name}", where)
        mkind = t.get("kind", MetricKind)
        run = t.get("run", str, runs[0].name if len(runs) == 1 else _REQUIRED)
        if run not in names:
            raise CaseError(f"{where}: '{t.key('run')}' = {run!r} is not a run of this case; runs: {', '.join(names)}")
        units = t.get("units", str)
        desc = t.get("description", str, "")
        params: dict[str, Any] = {}
        for pname, (ptype, default, _meaning) in METRIC_PARAMETERS[mkind].items():
            value = t.get(pname, ptype, default)
            if ptype is list:
                if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                    raise CaseError(f"{where}: '{t.key(pname)}' = {value!r} must be a list of numbers")
                value = tuple(float(v) for v in value)
            params[pname] = value
        if mkind is MetricKind.FRONT_CURVE_ERROR and params["front"] is FrontDefinition.BULK:
            raise CaseError(f"{where}: '{t.key('front')}' = 'bulk' is not allowed for a front curve; "
                            "allowed: 'robust', 'farthest'")
        if mkind is MetricKind.BED_REMAINING and (len(params["reach_m"]) != 2
                                                  or not params["reach_m"][0] < params["reach_m"][1]):
            raise CaseError(f"{where}: '{t.key('reach_m')}' = {list(params['reach_m'])!r} must be [x0, x1] "
                            "with x0 < x1 (m)")
        t.finish()
        metrics.append(Metric(metric_name, mkind, run, units, desc, params))

    thresholds: dict[str, Threshold] = {}
    for metric_name, item in top.get("thresholds", dict, {}).items():
        t = _Table(item, f"thresholds.{metric_name}", where)
        if metric_name not in metrics_raw:
            raise CaseError(f"{where}: 'thresholds.{metric_name}' names no metric; metrics: "
                            f"{', '.join(metrics_raw)}")
        hi = t.get("max", float, None)
        lo = t.get("min", float, None)
        rationale = t.get("rationale", str)
        evidence = t.get("evidence", Evidence)
        source = t.get("source", str, "")
        miss_raw = t.get("known_miss", dict, None)
        t.finish()
        if hi is None and lo is None:
            raise CaseError(f"{where}: 'thresholds.{metric_name}' needs 'max' and/or 'min'")
        if hi is not None and lo is not None and lo > hi:
            raise CaseError(f"{where}: 'thresholds.{metric_name}': min = {lo!r} > max = {hi!r}")
        if not rationale.strip():
            raise CaseError(f"{where}: 'thresholds.{metric_name}.rationale' is empty; say why this value")
        threshold = Threshold(metric_name, rationale, evidence, hi, lo, source)
        if miss_raw is not None:  # the records are checked against the threshold they miss
            threshold = replace(threshold, known_miss=_known_miss(miss_raw, threshold,
                                                                  f"thresholds.{metric_name}.known_miss", where))
        thresholds[metric_name] = threshold
    if not thresholds:
        raise CaseError(f"{where}: 'thresholds' is empty; a case needs at least one [thresholds.METRIC] table")
    calibrations = tuple(_calibration(item, f"calibrations[{i}]", where, thresholds)
                         for i, item in enumerate(top.get("calibrations", list, [])))
    for metric_name, threshold in thresholds.items():
        if threshold.evidence is Evidence.CALIBRATION and not any(metric_name in c.calibrated_on
                                                                  for c in calibrations):
            raise CaseError(f"{where}: 'thresholds.{metric_name}.evidence' = 'calibration' but no "
                            "[[calibrations]] table names it in 'calibrated_on'")
    top.finish()
    return Case(name, title, description, tuple(runs), reference, tuple(metrics), thresholds,
                tuple(figures), runtime, calibrations, ci)


def _known_miss(raw: Any, threshold: Threshold, path: str, where: str) -> KnownMiss:
    """``[thresholds.M.known_miss]``: note, tolerance and one ``{value, date}`` per resolution."""
    t = _Table(raw, path, where)
    note = t.get("note", str)
    tolerance = t.get("tolerance", float)
    if tolerance < 0:
        raise CaseError(f"{where}: '{t.key('tolerance')}' = {tolerance!r} must be >= 0 (in the metric's units)")
    records: dict[Resolution, MissRecord] = {}
    for resolution in Resolution:
        item = t.get(resolution.value, dict, None)
        if item is None:
            continue
        r = _Table(item, t.key(resolution.value), where)
        value, date, how = r.get("value", float), r.get("date", str), r.get("how", str, "")
        r.finish()
        if not _is_iso_date(date):
            raise CaseError(f"{where}: '{r.key('date')}' = {date!r} must be an ISO date such as \"2026-12-18\"")
        if threshold.passes(value):
            raise CaseError(f"{where}: '{r.key('value')}' = {value!r} meets {threshold.describe()}: a met "
                            "threshold is no known miss; remove the record")
        records[resolution] = MissRecord(value, date, how)
    t.finish()
    if not records:
        raise CaseError(f"{where}: '{path}' records no value; give at least one of "
                        f"{', '.join(r.value for r in Resolution)} = {{ value = ..., date = \"YYYY-MM-DD\" }}")
    return KnownMiss(note, tolerance, records)


def _is_iso_date(text: str) -> bool:
    import datetime

    try:
        datetime.date.fromisoformat(text)
    except ValueError:
        return False
    return len(text) == 10


def _calibration(raw: Any, path: str, where: str, thresholds: Mapping[str, Threshold]) -> Calibration:
    """``[[calibrations]]``: the parameter, its value, the thresholds that chose it and those held out."""
    t = _Table(raw, path, where)
    parameter = t.get("parameter", str)
    value = t.get("value", float)
    on, held = t.strings("calibrated_on"), t.strings("held_out")
    how = t.get("how", str)
    t.finish()
    for key, names in (("calibrated_on", on), ("held_out", held)):
        if not names:
            raise CaseError(f"{where}: '{t.key(key)}' is empty; name the thresholds "
                            + ("that chose the value" if key == "calibrated_on" else
                               "not used to choose it (another time, concentration or quantity)"))
        for metric_name in names:
            if metric_name not in thresholds:
                raise CaseError(f"{where}: '{t.key(key)}' has {metric_name!r}, which has no threshold; "
                                f"thresholds: {', '.join(thresholds)}")
    for metric_name in on:
        if thresholds[metric_name].evidence is not Evidence.CALIBRATION:
            raise CaseError(f"{where}: '{t.key('calibrated_on')}' has {metric_name!r}: its threshold's evidence "
                            f"must be 'calibration', not {thresholds[metric_name].evidence.value!r}")
    for metric_name in held:
        if metric_name in on or thresholds[metric_name].evidence is Evidence.CALIBRATION:
            raise CaseError(f"{where}: '{t.key('held_out')}' has {metric_name!r}, which chose the value: a "
                            "held-out threshold is one the calibration did not use")
    return Calibration(parameter, value, on, held, how)


def loads_case(text: str, where: str = "case", base: Path | None = None) -> Case:
    """Parse the text of a case TOML; ``base``: folder for scene paths relative to it."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{where}: not valid TOML: {exc}") from None
    case = _parse(raw, where, base)
    return Case(**{**case.__dict__, "source_toml": text})


def shipped_case_names() -> list[str]:
    return sorted(p.stem for p in CASE_DIR.glob("*.toml") if not p.stem.startswith("_"))


def resolve_case_path(name_or_path: str | Path) -> Path:
    path = Path(name_or_path)
    if path.suffix == ".toml":
        if not path.exists():
            raise FileNotFoundError(f"case file {str(path)!r} does not exist")
        return path
    candidate = CASE_DIR / f"{name_or_path}.toml"
    if candidate.exists():
        return candidate
    raise FileNotFoundError(f"case {str(name_or_path)!r} is neither a .toml file nor a shipped case; "
                            f"shipped: {', '.join(shipped_case_names())}")


def load_case(name_or_path: str | Path) -> Case:
    """A shipped case by name, or a case TOML file."""
    path = resolve_case_path(name_or_path)
    case = loads_case(path.read_text(encoding="utf-8"), where=str(path), base=path.parent)
    if path.parent.resolve() == CASE_DIR and case.name != path.stem:
        raise CaseError(f"{path}: 'case.name' = {case.name!r} must equal the file name {path.stem!r}")
    return Case(**{**case.__dict__, "path": path})


def load_registry() -> list[Case]:
    """Every shipped case, in name order."""
    return [load_case(name) for name in shipped_case_names()]
