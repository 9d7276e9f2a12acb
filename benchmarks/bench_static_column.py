"""Static granular columns held for 10 s with the frictional stress (issue: stability at
the extremes): hydrostatic-tank-2d's 0.2 m column as the 2D collapse's glass beads (bulk
density 1500 kg/m^3, mu_s 0.2 / 0.382 / 0.8) in its closed tank, mode B, for mu(I) and
the skeleton stress. Per run: the largest displacement of a flow particle from its start
over the run (against d0), the largest speed after the first second (the start lattice
settles under its weight in that time), whether any position, velocity or pressure was
not finite, particles removed. Writes ``benchmarks/results/static_column.json``.

    python benchmarks/bench_static_column.py [--end 10] [--mu-s 0.2 0.382 0.8]

With ``--mode-a``: hydrostatic-tank-2d-semi-implicit's column made of the solid phase
(quartz grains, 2650 kg/m^3, 3 mm), whose frictional stress acts on its effective pressure,
dry (``--pore-density 0``) and saturated with its pore water up to its surface
(``--pore-density 1000``: the pore pressure taken off, no water particles); writes
``benchmarks/results/static_column_mode_a.json``.

    python benchmarks/bench_static_column.py --mode-a [--pore-density 0 1000] [--mu-s 0.2 0.8]
    python benchmarks/bench_static_column.py --mode-a --model none --mu-s 0.2 --pore-density 0 --out F
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

from solver.run import Probe, Simulation
from solver.scene import load_scene

SETTLE_S = 1.0
MATERIAL = ["materials.water.density=1500", "physics.frictional_stress=true", "frictional_stress.mu_2=0.9",
            "frictional_stress.i0=0.279", "frictional_stress.grain_diameter=1.15e-3",
            "frictional_stress.grain_density=2500", "outputs.interval=0.05"]


MODE_A_MATERIAL = ["materials.water.phase='solid'", "materials.water.density=2650", "physics.frictional_stress=true",
                   "frictional_stress.mu_2=0.9", "frictional_stress.grain_diameter=3e-3",
                   "frictional_stress.grain_density=2650", "outputs.interval=0.05"]


class Drift(Probe):
    def __init__(self):
        self.start: dict[int, np.ndarray] = {}
        self.largest_displacement_m = 0.0
        self.largest_speed_after_settling = 0.0
        self.finite = True

    def write(self, sim):
        s = sim.state
        n = s.n_active
        f = s.is_fluid[:n] == 1
        ids, pos = s.particle_id[:n][f], s.position[:, :n][:, f]
        self.finite &= bool(np.isfinite(pos).all() and np.isfinite(s.velocity[:, :n]).all()
                            and np.isfinite(s.pressure[:n]).all())
        if not self.start:
            self.start = dict(zip(ids.tolist(), pos.T.copy()))
        start = np.array([self.start[i] for i in ids.tolist()]).T
        self.largest_displacement_m = max(self.largest_displacement_m,
                                          float(np.sqrt(((pos - start) ** 2).sum(axis=0)).max()))
        if sim.time_s >= SETTLE_S - 1e-9:
            speed = np.sqrt((s.velocity[:, :n][:, f] ** 2).sum(axis=0))
            self.largest_speed_after_settling = max(self.largest_speed_after_settling, float(speed.max()))


def _without_friction(overrides: list[str]) -> list[str]:
    return [o for o in overrides if not o.startswith(("physics.frictional_stress", "frictional_stress."))]


def run(model: str, mu_s: float, end_s: float, pore_density: float | None = None) -> dict:
    """One column; ``pore_density`` (kg/m^3) runs mode A's column of grains instead;
    ``model`` 'none': the same column without the frictional stress."""
    common = [f"frictional_stress.model={model}", f"frictional_stress.mu_s={mu_s}", f"numerics.end_time={end_s}"]
    if pore_density is None:
        overrides = MATERIAL + common
        scene_name = "hydrostatic-tank-2d"
    else:  # the skeleton stress's friction is tan(phi): the same friction as mu_s
        angle = math.degrees(math.atan(mu_s))
        overrides = MODE_A_MATERIAL + common + [f"frictional_stress.pore_fluid_density={pore_density}",
                                                f"frictional_stress.friction_angle_deg={angle}"]
        scene_name = "hydrostatic-tank-2d-semi-implicit"
    if model == "none":
        overrides = _without_friction(overrides)
    scene = load_scene(scene_name, overrides)
    drift = Drift()
    sim = Simulation(scene, writers=[drift])
    t0 = time.perf_counter()
    summary = sim.run(handle_signals=False)
    d0 = scene.numerics.d0_m
    row = {"model": model, "mu_s": mu_s, "pore_density_kg_per_m3": pore_density, "end_time_s": sim.time_s, "stop_reason": sim.stop_reason,
           "largest_displacement_m": drift.largest_displacement_m,
           "largest_displacement_over_d0": drift.largest_displacement_m / d0,
           "largest_speed_after_settling_m_per_s": drift.largest_speed_after_settling,
           "all_finite": drift.finite, "removed": summary.removed_total, "wall_s": time.perf_counter() - t0}
    print(f"{model} mu_s={mu_s} pore density {pore_density}: displacement {row['largest_displacement_over_d0']:.3f} d0, speed after "
          f"{SETTLE_S:g} s {drift.largest_speed_after_settling:.2e} m/s, finite {drift.finite}, removed "
          f"{summary.removed_total}, {row['wall_s']:.0f} s", flush=True)
    return row


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--end", type=float, default=10.0)
    parser.add_argument("--mu-s", type=float, nargs="+", default=[0.2, 0.382, 0.8])
    parser.add_argument("--model", nargs="+", default=["mu-i", "takahashi-tsujimoto-1997"],
                        help="'none': the column without the frictional stress")
    parser.add_argument("--mode-a", action="store_true", help="mode A's column of the solid phase")
    parser.add_argument("--pore-density", type=float, nargs="+", default=[0.0, 1000.0],
                        help="with --mode-a: pore water densities, kg/m^3")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    from workbench.io.provenance import code_version

    results = Path(__file__).parent / "results"
    if args.mode_a:
        out = args.out or results / "static_column_mode_a.json"
        scene_name, overrides = "hydrostatic-tank-2d-semi-implicit", MODE_A_MATERIAL
        rows = [run(model, mu_s, args.end, pore) for model in args.model for mu_s in args.mu_s
                for pore in args.pore_density]
    else:
        out = args.out or results / "static_column.json"
        scene_name, overrides = "hydrostatic-tank-2d", MATERIAL
        rows = [run(model, mu_s, args.end) for model in args.model for mu_s in args.mu_s]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({
        "benchmark": "static granular column", "scene": scene_name, "overrides": overrides,
        "settle_s": SETTLE_S, "code_version": code_version(), "machine": platform.platform(),
        "python": sys.version.split()[0],
        "command": "python benchmarks/bench_static_column.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "runs": rows}, indent=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
