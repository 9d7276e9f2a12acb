"""A thin fast water sheet down a slope (the 2D analogue of numerical-flume-3d variant
(b), issue 4): how the explicit scheme's density diffusion and the resolution set the
sheet's velocity, against the inviscid Bernoulli estimate.

Water enters at 1 m/s through a 5 cm deep inflow at x = 0 of a 2 m flume at 15 deg
(no-slip bed, open end); at x = 1.2 m, t = 1-2 s the mean, surface and near-bed
velocities of the particles within 5 cm of the station are measured, and the front at
0.5 s. Along the free surface of a steady inviscid sheet ``v^2 = v0^2 + 2 g (x sin(theta)
+ cos(theta) (h0 - q / v))`` with ``q = v0 h0``: 2.78 m/s at 1.2 m. The mean mechanical
energy per unit mass just past the inflow (x = 0-0.2 m) and at the station tells where
the sheet loses (or gains) energy: an inviscid sheet keeps the 0.74 J/kg its inflow
delivers (``v0^2/2 + g cos(theta) h0/2``). Prints a table and saves
``benchmarks/results/flume_sheet_2d.json``.

    python benchmarks/bench_flume_sheet_2d.py                      # d0 = 1 cm, delta 0, 0.1, 0.35
    python benchmarks/bench_flume_sheet_2d.py --d0 0.005 --delta 0.1 0.35
    python benchmarks/bench_flume_sheet_2d.py --delta 0.1 --set scheme.collision_wall_distance_over_d0=0 --out ...
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from solver.run import Simulation, SimulationUnstable
from solver.scene import loads_scene

SCENE = """
[scene]
name = "flume-sheet-2d"
description = "2D analogue of numerical-flume-3d (b): 1 m/s, 5 cm water inflow, 2 m flume at 15 deg"
mode = "explicit"
dimension = 2
[domain]
min = [-0.15, -0.1]
max = [2.3, 0.4]
[numerics]
d0 = 0.01
sound_speed = 25.0
courant = 0.2
end_time = 2.0
[scheme]
variant = "stabilised"
[gravity]
slope_deg = 15.0
[materials.water]
density = 1000.0
kinematic_viscosity = 1.0e-6
[[bodies]]
type = "inflow"
min = [-0.02, 0.0]
max = [0.0, 0.05]
velocity = 1.0
material = "water"
[[bodies]]
type = "box"
min = [-0.1, 0.0]
max = [2.0, 0.15]
wall_layers = 2
dummy_layers = 1
open_faces = ["x_max"]
slip = {bottom = "no-slip", x_min = "no-slip"}
[outputs]
interval = 0.1
fields = ["p", "n", "kind"]
"""
STATION_M = 1.2
ENTRY_M = (0.0, 0.2)  # the reach just past the inflow threshold, for the energy balance
G = 9.81


def bernoulli_speed(x_m: float, v0: float = 1.0, h0: float = 0.05, slope_deg: float = 15.0) -> float:
    """Surface speed of a steady inviscid sheet at ``x_m`` (m/s)."""
    th = math.radians(slope_deg)
    q = v0 * h0
    return brentq(lambda v: v * v - v0 * v0 - 2 * G * (x_m * math.sin(th) + math.cos(th) * (h0 - q / v)), q / h0 * 0.99,
                  20.0)


def energy_per_mass(x, z, u, w, slope_deg: float = 15.0) -> float:
    """Mean mechanical energy per unit mass (J/kg) of particles on the slope: kinetic
    plus the potential of the tilted gravity, zero at the bed at x = 0."""
    th = math.radians(slope_deg)
    return float(np.mean(0.5 * (u * u + w * w) + G * (math.cos(th) * z - math.sin(th) * x)))


def measure(d0: float, delta: float, overrides: list[str] | None = None) -> dict:
    sim = Simulation(loads_scene(SCENE, [f"numerics.d0={d0}", f"scheme.density_diffusion={delta}"] + (overrides or [])))
    s = sim.state
    row = {"d0_m": d0, "density_diffusion": delta, "overrides": overrides or [], "error": ""}
    samples = []
    wall = time.perf_counter()
    try:
        for t in (0.5, 1.0, 1.5, 2.0):
            sim.run(end_time_s=t)
            n = s.n_active
            fluid = s.is_fluid[:n] == 1
            x, z = s.position[0, :n][fluid], s.position[1, :n][fluid]
            u, w = s.velocity[0, :n][fluid], s.velocity[1, :n][fluid]
            if t == 0.5:
                row["front_at_0_5s_m"] = round(float(x[x <= 2.0].max() + 0.5 * d0), 3)
                continue
            near = np.abs(x - STATION_M) < 0.05
            if near.sum() < 3:
                continue
            zs, us = z[near], u[near]
            entry = (x >= ENTRY_M[0]) & (x < ENTRY_M[1])
            samples.append((us.mean(), us[zs > zs.max() - 1.5 * d0].mean(), us[zs < zs.min() + 1.5 * d0].mean(),
                            near.sum() * d0 * d0 / 0.1,
                            energy_per_mass(x[entry], z[entry], u[entry], w[entry]),
                            energy_per_mass(x[near], z[near], u[near], w[near])))
    except SimulationUnstable as exc:
        row["error"] = str(exc)
    row["wall_s"] = round(time.perf_counter() - wall, 1)
    if samples:
        mean, top, bottom, depth, e_entry, e_station = np.mean(np.array(samples), axis=0)
        row.update(mean_u_m_per_s=round(float(mean), 3), surface_u_m_per_s=round(float(top), 3),
                   near_bed_u_m_per_s=round(float(bottom), 3), volume_depth_m=round(float(depth), 4),
                   energy_entry_j_per_kg=round(float(e_entry), 3),
                   energy_station_j_per_kg=round(float(e_station), 3))
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--d0", type=float, nargs="+", default=[0.01], help="particle spacings, m")
    parser.add_argument("--delta", type=float, nargs="+", default=[0.0, 0.1, 0.35],
                        help="scheme.density_diffusion values")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="extra scene override for every run, e.g. scheme.collision_wall_distance_over_d0=0")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "flume_sheet_2d.json"))
    args = parser.parse_args()
    reference = bernoulli_speed(STATION_M)
    print(f"inviscid Bernoulli speed at x = {STATION_M} m: {reference:.2f} m/s")
    print(f"{'d0 (m)':>7} {'delta':>6} {'front 0.5 s (m)':>15} {'mean u':>7} {'surface':>8} {'near bed':>9} "
          f"{'depth (m)':>9} {'E 0-0.2 m':>9} {'E 1.2 m':>8} {'wall (s)':>8}")
    rows = []
    for d0 in args.d0:
        for delta in args.delta:
            row = measure(d0, delta, args.set)
            rows.append(row)
            print(f"{d0:7.4f} {delta:6.2f} {row.get('front_at_0_5s_m', float('nan')):15.3f} "
                  f"{row.get('mean_u_m_per_s', float('nan')):7.2f} {row.get('surface_u_m_per_s', float('nan')):8.2f} "
                  f"{row.get('near_bed_u_m_per_s', float('nan')):9.2f} {row.get('volume_depth_m', float('nan')):9.4f} "
                  f"{row.get('energy_entry_j_per_kg', float('nan')):9.2f} "
                  f"{row.get('energy_station_j_per_kg', float('nan')):8.2f} "
                  f"{row['wall_s']:8.1f} {row['error'][:60]}", flush=True)
    out = {"description": "thin water sheet on a 15 deg slope, velocities at x = 1.2 m averaged over t = 1-2 s",
           "bernoulli_speed_m_per_s": round(reference, 3), "rows": rows}
    Path(args.out).write_text(json.dumps(out, indent=1))
    print(f"saved {args.out}")


if __name__ == "__main__":
    main()
