"""Throughput of the explicit 3D step on ``column-collapse-3d`` (38,456 particles):
particle-steps per second with 1 and 2 threads, water only and with the collisional
stress model, and the share of time per phase (neighbour search, density and pressure,
pressure gradient and corrector, viscosity, stress, collisions and shifting). Two states
are timed: from rest (after 20 warm-up steps: the column still standing, most walls idle,
the step's best case) and the dynamic phase (the state at t = 0.5 s: the column
collapsing, the walls hit, what a run spends its time on). From the 1- and 2-thread times
of each: the 2-thread speed-up and the serial share ``f = 2 / S - 1`` (Amdahl), for the
whole step and per phase.

Each configuration (state and model) runs in a fresh process started with 2 Numba threads,
after a warm-up that compiles the kernels; its 2- and 1-thread blocks alternate in that
process (``numba.set_num_threads``), so the speed-up compares blocks timed side by side. Saves ``benchmarks/results/explicit_step.json``.
The peer (PySPH) is measured by ``../shared/peers/pysph-dam-break-3d`` in the same
session; pass ``--peer`` to run it here and quote the ratio. Each rate is the fastest of
``--repeats`` timed blocks (ours) or runs (the peer): on a shared machine other work only
ever slows a block down; all are kept in the JSON.

    python benchmarks/bench_explicit_step.py [--steps 150] [--repeats 3] [--peer]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

DYNAMIC_FROM_S = 0.5


def timed_steps(integ, steps: int) -> tuple[float, int]:
    """Wall seconds of ``steps`` steps of an integrator at its own time step, and the
    particle-steps they made (the active count summed over the steps)."""
    t0 = time.perf_counter()
    particle_steps = 0
    for _ in range(steps):
        integ.step(integ.time_step().dt_s)
        particle_steps += integ.state.n_active
    return time.perf_counter() - t0, particle_steps


def measure(steps: int, stress: bool, dynamic: bool, extra: list[str] | None = None, repeats: int = 3,
            thread_counts: tuple[int, ...] = (2, 1)) -> list[dict]:
    """Run in this process: after a warm-up (and, for the dynamic phase, after advancing to
    :data:`DYNAMIC_FROM_S`), ``repeats`` rounds of one block of ``steps`` steps per thread
    count, the thread counts alternating (``numba.set_num_threads``), so that each count's
    blocks see the same machine and nearly the same flow; a count's rate is its fastest
    block (other work on a shared machine only ever slows a block down; every block's rate
    is kept). Then one block per thread count with the integrator's phase timers on (shares
    and per-phase seconds). One record per thread count."""
    import numba

    from solver.run import Simulation
    from solver.scene import load_scene

    overrides = ["physics.collisional_stress=true", "collisional_stress.alpha=0.08"] if stress else []
    overrides += list(extra or [])
    sim = Simulation(load_scene("column-collapse-3d", overrides))
    integ = sim.integrator
    for _ in range(20):  # warm-up: compile and leave the initial lattice
        integ.step(integ.time_step().dt_s)
    advanced_s = 0.0
    if dynamic:
        while advanced_s < DYNAMIC_FROM_S:
            dt = integ.time_step().dt_s
            integ.step(dt)
            advanced_s += dt
    blocks: dict[int, list] = {t: [] for t in thread_counts}
    for _ in range(repeats):
        for threads in thread_counts:
            numba.set_num_threads(threads)
            blocks[threads].append(timed_steps(integ, steps))
    records = []
    for threads in thread_counts:
        numba.set_num_threads(threads)
        integ.phase_seconds = {}
        t0 = time.perf_counter()
        for _ in range(steps):
            integ.step(integ.time_step().dt_s)
        timed = time.perf_counter() - t0
        plain, particle_steps = min(blocks[threads])
        fluid = int(integ.state.count_kind(0))
        records.append({
            "threads": threads, "stress": stress, "phase": "dynamic" if dynamic else "from rest",
            "timed_from_s": advanced_s, "overrides": list(extra or []), "steps": steps,
            "particles": int(integ.state.n_active),
            "fluid_particles": fluid, "particle_steps_per_s": particle_steps / plain,
            "fluid_particle_steps_per_s": fluid * steps / plain,
            "block_particle_steps_per_s": [ps / seconds for seconds, ps in blocks[threads]],
            "phase_share": {k: v / timed for k, v in integ.phase_seconds.items()},
            "phase_seconds_per_step": {k: v / steps for k, v in integ.phase_seconds.items()},
            "outside_step_share": 1.0 - sum(integ.phase_seconds.values()) / timed,
            "neighbour_builds": integ.neighbours.builds, "table_width": integ.neighbours.width,
        })
    integ.phase_seconds = None
    return records


def run_peer(threads: int, repeats: int) -> dict:
    """The peer's rate with ``threads``: the fastest of ``repeats`` runs, as for ours."""
    script = Path(__file__).resolve().parents[2] / "shared" / "peers" / "pysph-dam-break-3d"
    rates, outputs = [], []
    for _ in range(repeats):
        out = subprocess.run(["bash", str(script), str(threads)], capture_output=True, text=True, check=True).stdout
        rates.append(float(re.search(r"particle-steps/s=([0-9.e+]+)", out).group(1)))
        outputs.append(out.strip().splitlines()[-2:])
    best = max(range(repeats), key=rates.__getitem__)
    return {"threads": threads, "particle_steps_per_s": rates[best], "run_particle_steps_per_s": rates,
            "output": outputs[best]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=3,
                        help="timed blocks of --steps steps per configuration; the fastest counts")
    parser.add_argument("--peer", action="store_true", help="also run the PySPH peer with 2 and 1 threads")
    parser.add_argument("--child", nargs=2, metavar=("STRESS", "DYNAMIC"), help=argparse.SUPPRESS)
    parser.add_argument("--child-threads", type=int, nargs="+", default=[2, 1], help=argparse.SUPPRESS)
    parser.add_argument("--set", action="append", default=[], help=argparse.SUPPRESS)
    parser.add_argument("--skins", type=float, nargs="*", default=[],
                        help="neighbour skins (in d0) to time the dynamic water step at, 2 threads, instead of "
                        "the full set: the trade between table rebuilds and table width")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "explicit_step.json"))
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(measure(args.steps, args.child[0] == "1", args.child[1] == "1", args.set, args.repeats,
                                 tuple(args.child_threads))))
        return 0
    if args.skins:
        rows = []
        for skin in args.skins:
            env = dict(os.environ, NUMBA_NUM_THREADS="2")
            out = subprocess.run([sys.executable, __file__, "--steps", str(args.steps), "--repeats", str(args.repeats),
                                  "--child", "0", "1", "--child-threads", "2",
                                  "--set", f"numerics.neighbour_skin_over_d0={skin!r}"],
                                 capture_output=True, text=True, env=env, check=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])[0]
            rows.append(r)
            print(f"skin {skin:g} d0: {r['particle_steps_per_s']:.3g} particle-steps/s, table width "
                  f"{r['table_width']}, {r['neighbour_builds']} builds, neighbours "
                  f"{r['phase_share'].get('neighbours', 0):.0%}", flush=True)
        path = Path(args.out).with_name("explicit_step_skins.json")
        path.write_text(json.dumps({"benchmark": "explicit_step skins", "scene": "column-collapse-3d",
                                    "state": f"dynamic (t = {DYNAMIC_FROM_S} s), water, 2 threads", "runs": rows},
                                   indent=1))
        print(f"saved {path}")
        return 0
    results, scaling = [], []
    for dynamic in (False, True):
        for stress in (False, True):
            env = dict(os.environ, NUMBA_NUM_THREADS="2")
            out = subprocess.run([sys.executable, __file__, "--steps", str(args.steps), "--repeats", str(args.repeats),
                                  "--child", "1" if stress else "0", "1" if dynamic else "0"],
                                 capture_output=True, text=True, env=env, check=True)
            pair = {}
            for r in json.loads(out.stdout.strip().splitlines()[-1]):
                results.append(r)
                pair[r["threads"]] = r
                shares = ", ".join(f"{k} {v:.0%}" for k, v in r["phase_share"].items() if v > 0.005)
                print(f"{r['phase']:9s} {'stress' if stress else 'water '} {r['threads']} thread(s): "
                      f"{r['particle_steps_per_s']:.3g} particle-steps/s ({r['fluid_particle_steps_per_s']:.3g} "
                      f"counting fluid only); {shares}")
                sys.stdout.flush()
            speedup = pair[2]["particle_steps_per_s"] / pair[1]["particle_steps_per_s"]
            per_phase = {k: pair[1]["phase_seconds_per_step"][k] / pair[2]["phase_seconds_per_step"][k]
                         for k in pair[2]["phase_seconds_per_step"] if pair[2]["phase_seconds_per_step"][k] > 0}
            scaling.append({"phase": pair[2]["phase"], "stress": stress, "speedup_2_threads": speedup,
                            "serial_share_amdahl": 2.0 / speedup - 1.0,
                            "phase_speedup_2_threads": per_phase,
                            "phase_serial_share_amdahl": {k: 2.0 / v - 1.0 for k, v in per_phase.items()}})
            print(f"  2-thread speed-up {speedup:.2f} (serial share {2.0 / speedup - 1.0:.2f}); per phase: "
                  + ", ".join(f"{k} {v:.2f}" for k, v in per_phase.items()))
    from workbench.io.provenance import code_version

    record = {"benchmark": "explicit_step", "scene": "column-collapse-3d", "code_version": code_version(),
              "machine": platform.platform(), "cpus": os.cpu_count(), "python": sys.version.split()[0],
              "dynamic_from_s": DYNAMIC_FROM_S, "runs": results, "scaling": scaling}
    if args.peer:
        peers = [run_peer(2, args.repeats), run_peer(1, args.repeats)]
        record["peer_pysph_dam_break_3d"] = peers
        ours = {r["threads"]: r["particle_steps_per_s"] for r in results
                if not r["stress"] and r["phase"] == "dynamic"}
        for p in peers:
            print(f"PySPH dam_break_3d, {p['threads']} thread(s): {p['particle_steps_per_s']:.3g} particle-steps/s; "
                  f"ours (dynamic phase) / PySPH = {ours[p['threads']] / p['particle_steps_per_s']:.2f}")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(record, indent=1))
    print(f"saved {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
