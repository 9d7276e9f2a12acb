"""The case registry (datasets/cases): every shipped case parses, and a broken case file
is rejected with a message that names the key, the value and what is allowed."""
import re

import pytest

from datasets.cases import (
    CASE_DIR,
    DEFAULT_CASE,
    CaseError,
    MetricKind,
    Resolution,
    load_case,
    load_registry,
    loads_case,
    shipped_case_names,
)
from helpers import TINY_DAM_BREAK

EXPECTED = {"dam-break-2d", "dam-break-2d-semi-implicit", "hydrostatic-tank-2d", "column-collapse-3d",
            "column-collapse-3d-stress", "settling-tank", "front-flume-3d", "numerical-flume-3d", "hirano-flume",
            "granular-collapse-2d"}


def _tiny(**replace) -> str:
    text = TINY_DAM_BREAK.replace("{max}", "0.1")
    for old, new in replace.items():
        text = text.replace(old, new)
    return text


def test_every_shipped_case_parses_with_rationales():
    cases = load_registry()
    assert EXPECTED <= {c.name for c in cases}
    assert DEFAULT_CASE in shipped_case_names()
    for case in cases:
        assert case.thresholds, case.name
        for name, threshold in case.thresholds.items():
            assert threshold.rationale.strip(), (case.name, name)
            assert threshold.max is not None or threshold.min is not None
        assert {m.run for m in case.metrics} <= {r.name for r in case.runs}
        assert case.reference.origin
        assert (CASE_DIR / f"{case.name}.toml").exists()


def test_targets_are_the_stated_ones():
    """The thresholds are the issue/SPEC targets, not loosened to what the solver does."""
    for name in ("dam-break-2d", "dam-break-2d-semi-implicit"):
        thresholds = load_case(name).thresholds
        corrected = load_case(name).metrics
        assert thresholds["front_error_max_release_delay"].max == 0.10
        shift = next(m for m in corrected if m.name == "front_error_max_release_delay").parameters
        assert shift["fixed_time_shift_T"] == 0.175  # the literature's release correction, fixed
        assert "front_error_max" not in thresholds  # the uncorrected error is information
        assert "front_error_max_after_shift" not in thresholds  # a fitted shift is no validation
    hydro = load_case("hydrostatic-tank-2d").thresholds
    assert hydro["pressure_error_max"].max == 0.05


def test_report_statement_thresholds_are_the_stated_readings():
    """The flume cases hold the report's words: "about X" as X +- 20 %, "past"/"at least"
    as the bound itself (not loosened to what the solver does)."""
    flume = load_case("numerical-flume-3d").thresholds
    assert (flume["a_front_0_5s"].min, flume["a_front_0_5s"].max) == (0.56, 0.84)
    assert flume["a_front_1_0s"].min == 1.3 and flume["a_front_1_0s"].max is None
    assert (flume["a_surface_velocity"].min, flume["a_surface_velocity"].max) == (2.0, 3.0)
    assert flume["c_near_bed_velocity"].min == 1.5
    for v in "abce":
        assert flume[f"{v}_surface_velocity"].min == 2.0, v
    hirano = load_case("hirano-flume").thresholds
    assert (hirano["arrival_at_2m"].min, hirano["arrival_at_2m"].max) == (2.08, 3.12)
    assert (hirano["arrival_at_7m"].min, hirano["arrival_at_7m"].max) == (6.36, 9.54)


def test_the_flume_figures_run_the_case_runs():
    """Fig-16/17 and the benchmark take their variants from the case file: the same
    scene and overrides, so they share the run cache."""
    from workbench.commands.figures import FIGURES

    case = load_case("numerical-flume-3d")
    specs = {s.name: s for s in FIGURES}
    for name in ("fig-16", "fig-17"):
        assert specs[name].variants == tuple((r.label, r.overrides) for r in case.runs)
        assert specs[name].quick == case.runs[0].quick
    assert [r.name for r in case.runs] == [r.label[1] for r in case.runs]


def test_tiny_case_parses():
    case = loads_case(_tiny())
    assert case.name == "tiny-dam-break"
    metric = case.metrics[0]
    assert metric.kind is MetricKind.FRONT_ERROR
    assert metric.run == "explicit"  # the only run is the default
    assert metric.parameters["max_T"] == 3.0
    assert case.thresholds["front_error_max"].passes(0.05)
    assert not case.thresholds["front_error_max"].passes(0.2)
    assert not case.thresholds["front_error_max"].passes(float("nan"))


def test_overrides_per_resolution():
    run = load_case("dam-break-2d").run("stabilised")
    assert run.overrides_for(Resolution.QUICK)[-1] == "numerics.d0=0.01"
    assert run.overrides_for(Resolution.FULL)[-1] == "numerics.d0=0.0025"
    assert run.overrides_for(Resolution.DEFAULT) == ()


@pytest.mark.parametrize("old, new, message", [
    ('title = "tiny', 'titel = "tiny', r"unknown key 'case.titel'; allowed: .*title"),
    ('kind = "front_error"', 'kind = "front_eror"', r"'metrics.front_error_max.kind' = 'front_eror' is not allowed; allowed: .*'front_error'"),
    ('statistic = "max_abs"', 'statistic = "maximum"', r"'metrics.front_error_max.statistic' = 'maximum' is not allowed; allowed: 'max_abs', 'rms', 'mean'"),
    ('column_width_m = 0.2', 'column_width = 0.2', r"'metrics.front_error_max.column_width_m' is missing"),
    ('column_width_m = 0.2', 'column_width_m = "wide"', r"'metrics.front_error_max.column_width_m' = 'wide' must be a float"),
    ('rationale = "test threshold"', 'rationale = "  "', r"'thresholds.front_error_max.rationale' is empty"),
    ('rationale = "test threshold"', 'reason = "x"', r"'thresholds.front_error_max.rationale' is missing"),
    ('[thresholds.front_error_max]', '[thresholds.front_error]', r"'thresholds.front_error' names no metric; metrics: front_error_max"),
    ('max = 0.1', 'maximum = 0.1', r"unknown key 'thresholds.front_error_max.maximum'"),
    ('kind = "experiment"', 'kind = "measured"', r"'reference.kind' = 'measured' is not allowed; allowed: 'experiment', 'analytic', 'report'"),
    ('file = "martin_moyce_1952_n2-2_front_table2.csv"', 'file = "nope.csv"', r"'reference.file' = 'nope.csv' is not in datasets/reference/; shipped: .*martin_moyce"),
    ('scene = "dam-break-2d"', 'scene = "missing-scene.toml"', r"'runs\[0\].scene' = 'missing-scene.toml': file .* does not exist"),
    ('figures = ["martin-moyce-front"]', 'figures = ["fig-99"]', r"'case.figures' has 'fig-99'; allowed: .*'fig-14'"),
    ('overrides = ["numerics.d0=0.02", "numerics.end_time=0.15"]', 'overrides = "numerics.d0=0.02"', r"'runs\[0\].overrides' = 'numerics.d0=0.02' must be a list"),
])
def test_broken_case_files_are_rejected_naming_key_value_and_allowed(old, new, message):
    text = _tiny()
    assert old in text
    with pytest.raises(CaseError, match=message):
        loads_case(text.replace(old, new, 1))


def test_metric_of_an_unknown_run_and_min_above_max():
    text = _tiny().replace('units = "1"', 'units = "1"\nrun = "other"', 1)
    with pytest.raises(CaseError, match=r"'metrics.front_error_max.run' = 'other' is not a run of this case; runs: explicit"):
        loads_case(text)
    text = _tiny().replace("max = 0.1", "max = 0.1\nmin = 0.5")
    with pytest.raises(CaseError, match=re.escape("min = 0.5 > max = 0.1")):
        loads_case(text)


def test_unknown_case_name_lists_the_shipped_ones():
    with pytest.raises(FileNotFoundError, match="shipped: .*dam-break-2d"):
        load_case("no-such-case")


def test_cases_command_lists_every_case(capsys):
    from workbench.cli import main

    assert main(["cases", "-v"]) == 0
    out = capsys.readouterr().out
    for name in EXPECTED:
        assert f"{name}:" in out
    assert "rationale:" in out and "known miss:" in out
    assert "<= 0.1 [experiment]" in out and "calibration collisional_stress.alpha = 30" in out
    assert re.search(r"thresholds by evidence: experiment \d+, analytic \d+, report \d+, self-consistency \d+, "
                     r"calibration \d+", out), out


def _with_known_miss(record: str, threshold: str = "max = 0.1", tolerance: str = "0.01") -> str:
    text = _tiny().replace("max = 0.1", threshold, 1)
    return text + f"""
[thresholds.front_error_max.known_miss]
note = "test"
tolerance = {tolerance}
{record}
"""


def test_a_known_miss_judges_against_its_record_at_that_resolution():
    threshold = loads_case(_with_known_miss('quick = { value = 0.2, date = "2026-12-18" }')).thresholds[
        "front_error_max"]
    quick, default = Resolution.QUICK, Resolution.DEFAULT
    assert threshold.judge(0.2, quick).verdict.value == "XFAIL"
    assert threshold.judge(0.205, quick).verdict.value == "XFAIL"  # within the tolerance of the record
    assert threshold.judge(0.25, quick).verdict.value == "FAIL"  # made worse
    assert "made worse" in threshold.judge(0.25, quick).note
    assert threshold.judge(0.05, quick).verdict.value == "XPASS"
    assert threshold.judge(float("nan"), quick).verdict.value == "FAIL"
    # no record at the default resolution: judged plainly
    assert threshold.judge(0.2, default).verdict.value == "FAIL"
    assert threshold.judge(0.05, default).verdict.value == "PASS"


def test_a_two_sided_known_miss_is_judged_by_its_distance_outside_the_range():
    text = _with_known_miss('quick = { value = 0.9, date = "2026-12-18" }', threshold="min = 0.5\nmax = 0.84",
                            tolerance="0.02")
    threshold = loads_case(text).thresholds["front_error_max"]
    assert threshold.shortfall(0.9) == pytest.approx(0.06)
    assert threshold.judge(0.91, Resolution.QUICK).verdict.value == "XFAIL"
    assert threshold.judge(0.95, Resolution.QUICK).verdict.value == "FAIL"
    assert threshold.judge(0.44, Resolution.QUICK).verdict.value == "XFAIL"  # the other side, as far out
    assert threshold.judge(0.40, Resolution.QUICK).verdict.value == "FAIL"


def test_a_known_miss_recorded_within_its_tolerance_of_the_threshold_is_undecided():
    """A record 0.005 past the threshold with a tolerance of 0.02 (the measured scatter):
    a value that meets the threshold is within that scatter, an XFAIL saying so, not an
    XPASS asking for the case file to be updated; one beyond the tolerance still fails."""
    text = _with_known_miss('quick = { value = 0.105, date = "2026-12-20" }', tolerance="0.02")
    threshold = loads_case(text).thresholds["front_error_max"]
    met = threshold.judge(0.09, Resolution.QUICK)
    assert met.verdict.value == "XFAIL" and "undecided" in met.note
    assert threshold.judge(0.12, Resolution.QUICK).verdict.value == "XFAIL"
    assert threshold.judge(0.13, Resolution.QUICK).verdict.value == "FAIL"


@pytest.mark.parametrize("record, tolerance, message", [
    ('quick = { value = 0.05, date = "2026-12-18" }', "0.01", r"'thresholds.front_error_max.known_miss.quick.value' = 0.05 meets <= 0.1"),
    ('quick = { value = 0.2, date = "18.12.2026" }', "0.01", r"'thresholds.front_error_max.known_miss.quick.date' = '18.12.2026' must be an ISO date"),
    ('quick = { value = 0.2 }', "0.01", r"'thresholds.front_error_max.known_miss.quick.date' is missing"),
    ("", "0.01", r"'thresholds.front_error_max.known_miss' records no value; give at least one of quick, default, full"),
    ('quick = { value = 0.2, date = "2026-12-18" }', "-1.0", r"'thresholds.front_error_max.known_miss.tolerance' = -1.0 must be >= 0"),
    ('fast = { value = 0.2, date = "2026-12-18" }', "0.01", r"unknown key 'thresholds.front_error_max.known_miss.fast'"),
])
def test_broken_known_misses_are_rejected(record, tolerance, message):
    with pytest.raises(CaseError, match=message):
        loads_case(_with_known_miss(record, tolerance=tolerance))


def test_evidence_is_required_and_a_calibration_needs_a_held_out_threshold():
    with pytest.raises(CaseError, match=r"'thresholds.front_error_max.evidence' is missing; allowed: 'experiment', "
                                        r"'analytic', 'report', 'self-consistency', 'calibration'"):
        loads_case(_tiny().replace('evidence = "experiment"\n', ""))
    calibrated = _tiny().replace('evidence = "experiment"', 'evidence = "calibration"')
    with pytest.raises(CaseError, match=r"evidence' = 'calibration' but no \[\[calibrations\]\] table names it"):
        loads_case(calibrated)
    table = """
[[calibrations]]
parameter = "collisional_stress.alpha"
value = 30.0
calibrated_on = ["front_error_max"]
held_out = {held}
how = "test"
"""
    with pytest.raises(CaseError, match=r"'calibrations\[0\].held_out' is empty; name the thresholds not used"):
        loads_case(calibrated + table.format(held="[]"))
    with pytest.raises(CaseError, match=r"'calibrations\[0\].held_out' has 'front_error_max', which chose the value"):
        loads_case(calibrated + table.format(held='["front_error_max"]'))


def test_every_shipped_calibration_holds_out_a_threshold():
    """A parameter calibrated on a case is checked on a threshold it was not chosen on;
    front-flume-3d (its reference made by the code) is self-consistency, not validation."""
    for case in load_registry():
        for calibration in case.calibrations:
            assert calibration.held_out and not set(calibration.held_out) & set(calibration.calibrated_on)
        for name, threshold in case.thresholds.items():
            if threshold.known_miss:
                assert threshold.known_miss.records, (case.name, name)
    stress = load_case("column-collapse-3d-stress")
    assert [c.parameter for c in stress.calibrations] == ["collisional_stress.alpha"]
    assert {t.evidence.value for t in load_case("front-flume-3d").thresholds.values()} == {"self-consistency"}
