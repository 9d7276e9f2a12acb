"""``workbench validate`` and ``workbench cases``: the validation-case registry
(``datasets/cases/*.toml``, format in ``docs/validation.md``) run against its thresholds.

``workbench validate CASE [--quick|--full] [--out DIR]`` runs (or reuses) the case's
simulations, computes its metrics, applies the thresholds of the case file, writes
``DIR/<case>.html`` and ``DIR/<case>.md`` (with the figures), ``DIR/index.html`` and
``DIR/summary.json``, prints the verdict table with the counts by evidence class and exits
1 when a metric FAILs (a miss, or a known miss worse than its record), is an XPASS (a known
miss now met: the case file needs updating), cannot be computed, or a run fails; with
``--strict`` an XFAIL (a known miss as recorded) counts as a failure too.
``--run NAME=FILE`` takes a run file made elsewhere for the case's run NAME when its
recorded options are the case's (``workbench.validation.cache.supplied_run``).
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from datasets.cases import Resolution

DEFAULT_OUT = "validation-report"


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "validate", help="run validation cases against their thresholds and write the report",
        description="Run a validation case (or all with --all), compare its metrics with the thresholds of "
                    "its TOML file, write an HTML + Markdown report and exit 1 on a FAIL (a miss, or a known "
                    "miss worse than its record) or an XPASS (a known miss now met); XFAIL (a known miss as "
                    "recorded) exits 0 unless --strict.")
    p.add_argument("case", nargs="*", metavar="CASE", help="shipped case name (see 'workbench cases') or a case .toml")
    p.add_argument("--all", action="store_true", help="every shipped case")
    res = p.add_mutually_exclusive_group()
    res.add_argument("--quick", action="store_true", help="quick resolution (the case's 'quick' overrides)")
    res.add_argument("--full", action="store_true", help="full resolution (the case's 'full' overrides)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR", help=f"report folder (default {DEFAULT_OUT}/)")
    p.add_argument("--cache-dir", default=None, metavar="DIR",
                   help="run files reused when scene, options and code are unchanged (default DIR/runs)")
    p.add_argument("--rerun", action="store_true", help="ignore cached runs")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="extra scene override for every run, after the case's own (repeatable; shown in the report)")
    p.add_argument("--workers", type=int, default=1, metavar="N",
                   help="obtain the runs of all selected cases first on N one-thread worker processes, the "
                        "largest first (default 1: each case's runs in turn, on all Numba threads); the same "
                        "values, the solver's results depending neither on the thread count nor on the "
                        "process (docs/validation.md)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures (faster)")
    p.add_argument("--strict", action="store_true", help="exit 1 on a known miss (XFAIL) too")
    p.add_argument("--run", dest="supplied", action="append", default=[], metavar="NAME=FILE",
                   help="use a run file made elsewhere (workbench run, another machine) for the case's run NAME "
                        "instead of running it; its recorded options must be the case's (repeatable; one case)")
    p.add_argument("--allow-differences", action="store_true",
                   help="with --run: accept a file whose options differ from the case's run (listed in the report)")
    p.set_defaults(func=validate_command)

    c = subparsers.add_parser("cases", help="list the validation cases, their runs, metrics and thresholds")
    c.add_argument("--verbose", "-v", action="store_true", help="also print every threshold's rationale")
    c.set_defaults(func=cases_command)


def resolution_of(args) -> "Resolution":
    from datasets.cases import Resolution

    return Resolution.QUICK if args.quick else Resolution.FULL if args.full else Resolution.DEFAULT


def selected_cases(args) -> list:
    from datasets.cases import load_case, load_registry

    if args.all:
        if args.case:
            raise ValueError(f"give either --all or case names, not both (got {', '.join(args.case)})")
        return load_registry()
    if not args.case:
        raise ValueError("give a case name (see 'workbench cases') or --all")
    return [load_case(name) for name in args.case]


def supplied_runs(items: list[str]) -> dict[str, Path]:
    """``NAME=FILE`` items of ``--run`` as run name -> path."""
    out: dict[str, Path] = {}
    for item in items:
        name, sep, file = item.partition("=")
        if not sep or not name or not file:
            raise ValueError(f"--run {item!r}: give NAME=FILE, e.g. --run a=runs/flume_a.nc")
        if name in out:
            raise ValueError(f"--run names run {name!r} twice")
        out[name] = Path(file)
    return out


def validate_command(args: argparse.Namespace) -> int:
    from workbench.validation.outcomes import format_table
    from workbench.validation.engine import validate_case

    cases = selected_cases(args)
    resolution = resolution_of(args)
    supplied = supplied_runs(args.supplied)
    if supplied and len(cases) != 1:
        raise ValueError(f"--run names runs of one case; got {len(cases)} cases")
    out = Path(args.out)
    cache = Path(args.cache_dir) if args.cache_dir else out / "runs"
    if args.workers < 1:
        raise ValueError(f"--workers {args.workers}: give a number of worker processes >= 1")
    t0 = time.perf_counter()
    prepared = {}
    if args.workers > 1:
        from workbench.studies.parallel_runs import obtain_runs

        prepared = obtain_runs(cases, resolution, cache, rerun=args.rerun, extra_overrides=tuple(args.overrides),
                               n_workers=args.workers, skip=[(cases[0].name, name) for name in supplied])
    results = []
    for case in cases:
        print(f"case {case.name} ({resolution.value})", file=sys.stderr, flush=True)
        result = validate_case(case, resolution, cache, rerun=args.rerun, figures=not args.no_figures,
                               extra_overrides=tuple(args.overrides), supplied=supplied,
                               allow_differences=args.allow_differences,
                               prepared={run: o for (name, run), o in prepared.items() if name == case.name})
        html_path, _ = write_case_report(result, out)
        from reports.figures import close_figures

        close_figures(result.figures)
        print(f"  {case.name}: {result.verdict} ({result.wall_s:.1f} s); report {html_path}", file=sys.stderr)
        results.append(result)
    index = write_report_index(results, out)
    write_summary_json(results, out)
    wall = time.perf_counter() - t0
    print(format_table(results))
    if args.overrides:
        print(f"known-miss records not applied: the runs carry --set {' '.join(args.overrides)}, "
              "so they are not the case's runs the records were measured on")
    failing = [r.case.name for r in results if r.blocks(args.strict)]
    tally = ", ".join(f"{n} {v}" for v in ("PASS", "XFAIL", "XPASS", "FAIL", "ERROR")
                      if (n := sum(r.verdict == v for r in results)))
    print(f"\ncases: {tally}; {wall:.0f} s wall; report: {index}")
    if failing:
        print(f"exit 1: {', '.join(failing)}" + (" (--strict: known misses count)" if args.strict else ""))
    return 1 if failing else 0


def write_summary_json(results, out: Path) -> Path:
    """``out/summary.json``: every metric's value, threshold, evidence, record and verdict,
    and the counts by evidence class, of this invocation."""
    from workbench.validation.outcomes import evidence_counts, format_evidence_counts

    cases = []
    for r in results:
        metrics = []
        for m in r.metrics:
            t = m.threshold
            metrics.append({"metric": m.metric.name, "value": m.value, "units": m.metric.units,
                            "threshold": t.describe() if t else None, "evidence": t.evidence.value if t else None,
                            "recorded": m.recorded, "verdict": m.verdict, "note": m.judgement.note})
        cases.append({"case": r.case.name, "resolution": r.resolution.value, "verdict": r.verdict,
                      "runs_ok": all(run.ok for run in r.runs), "code_version": r.code_version,
                      "started": r.started, "metrics": metrics})
    counts = evidence_counts(results)
    path = Path(out) / "summary.json"
    path.write_text(json.dumps({"cases": cases, "evidence": counts, "evidence_line": format_evidence_counts(counts)},
                               indent=1))
    return path


def case_page(result):
    """The :class:`reports.html.ReportPage` of a case result: verdict and figures first, then
    the table (evidence class, recorded value), then the definitions, collapsed."""
    from reports.html import ReportPage
    from workbench.validation.outcomes import ROW_COLUMNS, evidence_counts, format_evidence_counts, result_rows

    case = result.case
    thresholds = []
    for m in result.metrics:
        t = m.threshold
        if t is None:
            continue
        line = f"{m.metric.name} {t.describe()} [{t.evidence.value}]: {t.rationale}"
        if t.source:
            line += f" [source: {t.source}]"
        if t.known_miss:
            line += (f" [known miss, tolerance {t.known_miss.tolerance:g}, recorded "
                     f"{t.known_miss.describe_records(how=True)}: {t.known_miss.note}]")
        thresholds.append(line)
    calibrations = [f"{c.parameter} = {c.value:g} chosen on {', '.join(c.calibrated_on)}; held out: "
                    f"{', '.join(c.held_out)}; {c.how}" for c in case.calibrations]
    ref = case.reference
    ref_text = f"{ref.kind.value}: {ref.origin}"
    if ref.file is not None:
        ref_text += f" (file datasets/reference/{ref.file.name})"
    if ref.expression:
        ref_text += f"; {ref.expression}"
    if ref.statement:
        ref_text += f"; {ref.statement}"
    runs = []
    sections = []
    for r in result.runs:
        runs.append(f"{r.run.name} ({r.run.label}): scene {Path(r.run.scene).name}, overrides "
                    f"{list(r.overrides) or 'none'}, {r.status}, "
                    f"{'supplied file' if r.summary.get('supplied') else 'reused cached run' if r.reused else f'{r.wall_s:.1f} s wall'}, "
                    f"{r.summary.get('steps', '?')} steps to t = {r.summary.get('time_s', float('nan')):.4g} s, "
                    f"file {r.path} (key {r.key[:16]})")
        sections.append((f"Scene of run {r.run.name} (TOML with overrides)", r.scene_toml))
        sections.append((f"Resolved options of run {r.run.name}", json.dumps(r.options, indent=1, sort_keys=True,
                                                                               default=str)))
    details = []
    for m in result.metrics:
        extra = ", ".join(f"{k} = {_fmt(v)}" for k, v in m.detail.items() if isinstance(v, (int, float, str, tuple)))
        params = ", ".join(f"{k} = {_fmt(v)}" for k, v in m.metric.parameters.items())
        details.append(f"{m.metric.name} [{m.metric.kind.value}: {params}]: {m.metric.description}"
                       + (f" ({extra})" if extra else ""))
    sections.insert(0, ("Case file", case.source_toml))
    definitions = [("Metric definitions", details), ("Thresholds, evidence and rationale", thresholds)]
    if calibrations:
        definitions.append(("Calibrations", calibrations))
    return ReportPage(
        name=case.name,
        title=f"{case.title} ({result.resolution.value})",
        verdict=result.verdict,
        summary=format_evidence_counts(evidence_counts([result])),
        columns=ROW_COLUMNS,
        rows=result_rows(result),
        paragraphs=[("Case", case.description), ("Reference", ref_text), ("Runs", runs)],
        definitions=definitions,
        sections=sections,
        figures=dict(result.figures),
        figure_notes=dict(result.figure_errors),
        metadata={"case": case.name, "resolution": result.resolution.value, "code version": result.code_version,
                  "started (UTC)": result.started, "wall time": f"{result.wall_s:.1f} s",
                  "case file": str(case.path or "")},
    )


def _fmt(value) -> str:
    import enum

    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, tuple):
        return "(" + ", ".join(_fmt(v) for v in value) + ")"
    return str(value)


def write_case_report(result, out: Path):
    from reports.html import write_page

    return write_page(case_page(result), out)


def write_report_index(results, out: Path):
    """``out/index.html``: one line per case validated into ``out`` (this run and earlier
    ones, kept in ``out/index.json``) and the counts by evidence class over them."""
    from reports.html import write_index
    from workbench.validation.outcomes import evidence_counts, format_evidence_counts, sum_evidence_counts

    record = Path(out) / "index.json"
    known: dict[str, dict] = {}
    if record.exists():
        try:
            known = {e["case"]: e for e in json.loads(record.read_text()) if isinstance(e, dict) and "counts" in e}
        except (ValueError, TypeError, KeyError):
            known = {}
    for r in results:
        blocking = [m.metric.name for m in r.metrics if m.verdict in ("FAIL", "ERROR", "XPASS")]
        xfail = [m.metric.name for m in r.metrics if m.verdict == "XFAIL"]
        counts = evidence_counts([r])
        summary = (f"{r.resolution.value}; " + (f"FAIL/XPASS/ERROR: {', '.join(blocking)}; " if blocking else "")
                   + (f"known misses: {', '.join(xfail)}; " if xfail else "")
                   + f"{format_evidence_counts(counts)}; {r.started}; code {r.code_version}")
        known[r.case.name] = {"case": r.case.name, "verdict": r.verdict, "summary": summary, "counts": counts}
    record.write_text(json.dumps(list(known.values()), indent=1))
    metadata = {"thresholds by evidence": format_evidence_counts(sum_evidence_counts(
        [entry["counts"] for entry in known.values()]))}
    if results:
        metadata["code version"] = results[0].code_version
    entries = sorted((e["case"], e["case"], e["verdict"], e["summary"]) for e in known.values())
    html_path, _ = write_index(entries, out, metadata=metadata)
    return html_path


def cases_command(args: argparse.Namespace) -> int:
    from collections import Counter

    from datasets.cases import Evidence, load_registry

    cases = load_registry()
    for case in cases:
        print(f"{case.name}: {case.title}")
        if case.expected_runtime:
            print(f"  run time: {case.expected_runtime}")
        print(f"  reference: {case.reference.kind.value}: {case.reference.origin}")
        for run in case.runs:
            print(f"  run {run.name}: scene {Path(run.scene).name}; quick {list(run.quick) or '-'}; "
                  f"full {list(run.full) or '-'}")
        for m in case.metrics:
            t = case.thresholds.get(m.name)
            limit = f"{t.describe()} [{t.evidence.value}]" if t else "(info)"
            if t and t.known_miss:
                limit += " known miss: " + t.known_miss.describe_records()
            print(f"  metric {m.name} [{m.kind.value}, {m.units}]: {limit}")
            if args.verbose and t:
                print(f"      rationale: {t.rationale}")
                if t.known_miss:
                    print(f"      known miss (tolerance {t.known_miss.tolerance:g}): {t.known_miss.note}")
        for c in case.calibrations:
            print(f"  calibration {c.parameter} = {c.value:g}: chosen on {', '.join(c.calibrated_on)}; "
                  f"held out {', '.join(c.held_out)}")
        if case.figures:
            print(f"  figures: {', '.join(f.value for f in case.figures)}")
    counts = Counter(t.evidence for case in cases for t in case.thresholds.values())
    print("thresholds by evidence: " + ", ".join(f"{e.value} {counts[e]}" for e in Evidence)
          + f" ({sum(counts[e] for e in Evidence if e.independent)} independent of the code and the report)")
    return 0
