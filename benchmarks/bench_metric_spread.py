"""How far each metric of a validation case moves under a perturbation far below the
resolution: the case validated as shipped and with its flow particles' start positions
displaced by up to ``--amplitude`` d0 (``numerics.perturbation_over_d0``) for each of
``--seeds`` seeds, all at the quick (or ``--resolution``) resolution, through the same
``workbench validate`` a user runs. Per metric: the members' values and verdicts and their
range (max - min), and whether each member meets the threshold (the perturbed members
are judged without the known misses' records, which apply to the case's own runs). A range that reaches across a threshold means the verdict there is
decided by perturbations as small as a change of round-off (another summation order, a
solver tolerance), not by the physics; a known miss's tolerance below the range lets such a
change fail the main job.

Saves ``benchmarks/results/metric_spread.json`` (cases already in it are kept unless run
again).

    python benchmarks/bench_metric_spread.py CASE [CASE ...] [--seeds 3] [--amplitude 1e-6]
        [--workers 2] [--work DIR]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def validate_member(case: str, resolution: str, seed: int | None, amplitude: float, workers: int,
                    work: Path) -> dict:
    """One ``workbench validate`` of ``case`` (perturbed with ``seed`` unless None); its
    metrics by name (value, verdict, threshold, recorded) and wall seconds."""
    out = work / case / ("shipped" if seed is None else f"seed{seed}")
    cmd = [sys.executable, "-m", "workbench.cli", "validate", case, f"--{resolution}", "--no-figures",
           "--workers", str(workers), "--out", str(out)]
    if seed is not None:
        cmd += ["--set", f"numerics.perturbation_over_d0={amplitude:g}", "--set", f"numerics.perturbation_seed={seed}"]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    summary = out / "summary.json"
    if not summary.exists():
        raise RuntimeError(f"{' '.join(cmd)} wrote no summary (exit {done.returncode}):\n{done.stderr[-2000:]}")
    [entry] = [c for c in json.loads(summary.read_text())["cases"] if c["case"] == case]
    metrics = {m["metric"]: m for m in entry["metrics"]}
    return {"seed": seed, "wall_s": round(wall, 1), "code_version": entry["code_version"], "metrics": metrics}


def spread_of(members: list[dict]) -> dict:
    """Per metric: values and verdicts of the members (shipped first), their range."""
    names = list(members[0]["metrics"])
    result = {}
    for name in names:
        rows = [m["metrics"].get(name, {}) for m in members]
        values = [r.get("value") for r in rows]
        finite = [v for v in values if isinstance(v, (int, float)) and v == v]
        first = rows[0]
        result[name] = {
            "units": first.get("units"),
            "threshold": first.get("threshold"),
            "evidence": first.get("evidence"),
            "recorded": first.get("recorded"),
            "values": values,
            "verdicts": [r.get("verdict") for r in rows],
            "range": (max(finite) - min(finite)) if len(finite) == len(values) else None,
            # whether the threshold holds (the perturbed members are judged without the known
            # misses' records, which apply to the case's own runs only)
            "met": [None if r.get("threshold") is None else r.get("verdict") in ("PASS", "XPASS")
                    for r in rows],
        }
        result[name]["met_stable"] = len(set(result[name]["met"])) == 1
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="+")
    parser.add_argument("--seeds", type=int, default=3, help="perturbed members beside the shipped one")
    parser.add_argument("--amplitude", type=float, default=1e-6, help="largest start displacement over d0")
    parser.add_argument("--resolution", choices=("quick", "full"), default="quick")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--work", default="metric-spread", help="folder for the members' reports and runs")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "metric_spread.json"))
    args = parser.parse_args()
    out = Path(args.out)
    data = json.loads(out.read_text()) if out.exists() else {}
    data.update({"amplitude_over_d0": args.amplitude, "resolution": args.resolution,
                 "what": "each case validated as shipped and with its start positions perturbed by up to "
                         "amplitude_over_d0 d0 (numerics.perturbation_over_d0), one member per seed"})
    cases = data.setdefault("cases", {})
    work = Path(args.work).resolve()
    for case in args.cases:
        members = []
        for seed in [None, *range(1, args.seeds + 1)]:
            member = validate_member(case, args.resolution, seed, args.amplitude, args.workers, work)
            members.append(member)
            print(f"{case} {'shipped' if seed is None else f'seed {seed}'}: {member['wall_s']} s", flush=True)
        metrics = spread_of(members)
        cases[case] = {"date": time.strftime("%Y-%m-%d"), "code_version": members[0]["code_version"],
                       "seeds": [m["seed"] for m in members], "wall_s": [m["wall_s"] for m in members],
                       "metrics": metrics}
        out.write_text(json.dumps(data, indent=1) + "\n")
        for name, row in metrics.items():
            values = ", ".join(f"{v:.4g}" if isinstance(v, float) else str(v) for v in row["values"])
            flag = "" if row["met_stable"] else "  MET IN SOME, MISSED IN OTHERS: " + "/".join(row["verdicts"])
            rng = f"{row['range']:.3g}" if row["range"] is not None else "n/a"
            print(f"  {name:40s} {values}  range {rng}{flag}")


if __name__ == "__main__":
    main()
