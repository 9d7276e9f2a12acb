"""numerical-flume-3d, the report's three variants (Fig-16/17; SPEC section 5): (a) the
collisional stress model, (b) Newtonian with water viscosity, (c) Newtonian with
nu = 1e-4 m^2/s; and (e), (a) with the ``equilibrium`` temperature (SPEC section 4, the
consistent closure beside the report's), with the uniform Bagnold flow of the inflow's
discharge as its analytic reference. For each: the front at 0.5, 1.0 and 1.5 s, as the farthest fluid
particle still in the flume (x <= 2 m) and as the bulk front (the end of the flow deeper
than d0/2, :func:`workbench.analysis.particles.bulk_front`; the report's Fig-16 does not say which it shows), and the
velocity profile at x = 1.2 m, t = 2.0 s on the
d0 grid of workbench/analysis/gridding.py (surface velocity, the velocity of the lowest grid node
above the bed, flow depth), next to the report's statements.

Saves ``benchmarks/results/numerical_flume.json``.

    python benchmarks/bench_numerical_flume.py             # quick resolution d0 = 1 cm
    python benchmarks/bench_numerical_flume.py --d0 0.005  # the shipped resolution (about 2 h each on 2 cores)
    python benchmarks/bench_numerical_flume.py --variants a --set collisional_stress.alpha=0.08 --out ...
    python benchmarks/bench_numerical_flume.py --d0 0.005 --variants b --progress --keep runs/  # keep the run file
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from solver.run import Probe, Simulation, SimulationUnstable
from solver.scene import Temperature, load_scene
from workbench.commands.figures import NUMERICAL_FLUME_VARIANTS
from workbench.analysis.gridding import station_profiles
from workbench.io.provenance import code_version
from workbench.io.writer import NetcdfWriter
from workbench.analysis.particles import bulk_front
from workbench.analysis.uniform_flow import bagnold_coefficient, bagnold_surface_velocity, bagnold_uniform_depth

# One table of the variants with `workbench figures` (Fig-16/17) and `workbench validate
# numerical-flume-3d` (the runs of its case file), keyed here by each label's letter:
# (a), (b), (c) the report's, (e) (a) with the equilibrium temperature.
VARIANTS = {label[1]: (label, list(overrides)) for label, overrides in NUMERICAL_FLUME_VARIANTS}
REPORT = {
    "a": "front ~0.7 m at 0.5 s, past 1.3 m at 1.0 s, near steady from 1.5 s; at x = 1.2 m, t = 2 s: "
         "surface ~2.5 m/s, near-bed close to 0 with a steep gradient",
    "b": "front already at 1.0 m at 0.5 s, steady from 1.0 s; flat profile, >= 2.5 m/s near the bed",
    "c": "front and velocities at 0.5 s like (a) (~0.7 m) but above 1 m/s near the bed; at x = 1.2 m, "
         "t = 2 s: surface ~2.5 m/s, in between (a) and (b), >= 1.5 m/s near the bed",
}
REPORT["e"] = REPORT["a"]
FRONT_TIMES = (0.5, 1.0, 1.5)
FLUME_END_M = 2.0
FLUME_WIDTH_M = 0.07
STATION_M = 1.2
PROFILE_TIME_S = 2.0


class Fronts(Probe):
    """Farthest fluid particle inside the flume and the bulk front (``bulk_front``)
    at every output."""

    def __init__(self, d0: float, progress: bool = False):
        self.rows: list[tuple[float, float, float]] = []
        self.d0 = d0
        self.progress = progress
        self.started = time.perf_counter()

    def write(self, sim):
        s = sim.state
        n = s.n_active
        x = s.position[0, :n][s.is_fluid[:n] == 1]
        inside = x[x <= FLUME_END_M]
        self.rows.append((sim.time_s, float(inside.max()) if inside.size else float("nan"),
                          bulk_front(inside, self.d0, 3, FLUME_WIDTH_M)))
        if self.progress and len(self.rows) % 4 == 1:
            print(f"  t = {sim.time_s:.2f} s, front {self.rows[-1][1]:.3f} m (bulk {self.rows[-1][2]:.3f} m), "
                  f"{n} particles, wall {time.perf_counter() - self.started:.0f} s", flush=True)

    def at(self, t: float, column: int = 1) -> float:
        times = np.array([r[0] for r in self.rows])
        k = int(np.argmin(np.abs(times - t)))
        return self.rows[k][column] if abs(times[k] - t) < 1e-6 else float("nan")


def run_variant(letter: str, overrides: list[str], d0: float, folder: Path, progress: bool = False) -> dict:
    scene = load_scene("numerical-flume-3d", [f"numerics.d0={d0}", "outputs.interval=0.05"] + overrides)
    path = folder / f"flume_{letter}.nc"
    fronts = Fronts(d0, progress)
    sim = Simulation(scene, writers=[fronts, NetcdfWriter(path)])
    wall = time.perf_counter()
    error = ""
    try:
        sim.run()
    except SimulationUnstable as exc:
        error = str(exc)
    wall = time.perf_counter() - wall
    row = {"variant": VARIANTS[letter][0], "overrides": overrides, "d0_m": d0, "wall_s": round(wall, 1), "steps": sim.steps,
           "max_particles": int(sim.state.n_active), "removed": int(sim.state.removed_total), "error": error,
           "report": REPORT[letter]}
    row.update({f"front_m_at_{t}s": round(fronts.at(t), 3) for t in FRONT_TIMES})
    row.update({f"bulk_front_m_at_{t}s": round(fronts.at(t, 2), 3) for t in FRONT_TIMES})
    if not error:
        prof = station_profiles(path, [STATION_M], [PROFILE_TIME_S], y=0.035)
        u = prof["u"].isel(time=0, station=0)
        valid = u.dropna("z")
        row.update(
            surface_velocity_m_per_s=round(float(prof["u_surface"].isel(time=0, station=0)), 3),
            near_bed_velocity_m_per_s=round(float(valid.isel(z=0)), 3) if valid.size else float("nan"),
            near_bed_height_m=round(float(valid["z"].isel(z=0)), 4) if valid.size else float("nan"),
            flow_depth_m=round(float(prof["flow_depth"].isel(time=0, station=0)), 4),
            profile_z_m=np.round(valid["z"].values, 4).tolist(),
            profile_u_m_per_s=np.round(valid.values, 3).tolist(),
        )
    if scene.physics.collisional_stress and scene.collisional_stress.temperature is Temperature.EQUILIBRIUM:
        row.update(uniform_bagnold_flow(scene))
    return row


def uniform_bagnold_flow(scene) -> dict:
    """The uniform flow of the equilibrium closure that carries the inflow's discharge per
    unit width (workbench/analysis/uniform_flow.py): what the flow tends to far down a long flume."""
    inflow = scene.inflows[0]
    discharge = inflow.discharge / (inflow.max_m[1] - inflow.min_m[1])
    k = bagnold_coefficient(scene.collisional_stress, scene.materials[inflow.material].density_kg_per_m3)
    slope, g = scene.gravity.slope_deg, scene.gravity.magnitude_m_per_s2
    depth = bagnold_uniform_depth(discharge, slope, k, g)
    return {"uniform_flow_depth_m": round(depth, 4),
            "uniform_flow_surface_velocity_m_per_s": round(bagnold_surface_velocity(depth, slope, k, g), 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--d0", type=float, default=0.01, help="particle spacing, m (shipped 0.005)")
    parser.add_argument("--variants", default="abce", help="which of a, b, c (the report's) and e (a with the "
                        "equilibrium temperature, the consistent closure) to run")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra scene override for every variant (repeatable), e.g. collisional_stress.alpha=0.08")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "numerical_flume.json"))
    parser.add_argument("--progress", action="store_true", help="print simulated time, front and wall time as it runs")
    parser.add_argument("--keep", metavar="DIR", help="keep each variant's netCDF run file in DIR (default: discarded)")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.keep) if args.keep else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for letter, (label, overrides) in VARIANTS.items():
            if letter not in args.variants:
                continue
            rows.append(run_variant(letter, overrides + args.set, args.d0, folder, args.progress))
            r = rows[-1]
            print(f"{label} fronts {[r.get(f'front_m_at_{t}s') for t in FRONT_TIMES]} m "
                  f"(bulk {[r.get(f'bulk_front_m_at_{t}s') for t in FRONT_TIMES]} m); at x = 1.2 m, t = 2 s: "
                  f"surface {r.get('surface_velocity_m_per_s')} m/s, near bed {r.get('near_bed_velocity_m_per_s')} m/s "
                  f"(z = {r.get('near_bed_height_m')} m), depth {r.get('flow_depth_m')} m; wall {r['wall_s']} s "
                  f"{r['error']}\n    report: {r['report']}", flush=True)
            if "uniform_flow_depth_m" in r:
                print(f"    uniform Bagnold flow of this discharge: surface {r['uniform_flow_surface_velocity_m_per_s']} m/s, "
                      f"depth {r['uniform_flow_depth_m']} m", flush=True)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps({"benchmark": "numerical flume", "code_version": code_version(),
                                          "machine": platform.platform(), "cpus": os.cpu_count(),
                                          "python": sys.version.split()[0], "d0_m": args.d0, "overrides": args.set,
                                          "runs": rows}, indent=1))
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
