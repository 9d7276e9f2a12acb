"""``workbench run``, ``workbench scenes`` and ``workbench export-vtu``."""
from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from workbench.commands.exits import EXIT_OK, EXIT_SIGINT, EXIT_SIGTERM, EXIT_UNSTABLE, Terminated


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run a scene (shipped name or TOML file) and write a netCDF file",
                              description="Run a scene and write its snapshots to a netCDF file as the run goes. "
                                          "Exit codes: 0 the run ended (at its end time, or at numerics.max_steps: "
                                          "said on stderr), 2 bad input (one line naming it), 3 the run became "
                                          "unstable (the snapshots before are kept), 130 SIGINT, 143 SIGTERM (the "
                                          "state at the stop is written).")
    p.add_argument("scene", metavar="SCENE_OR_NAME", help="shipped scene name (see 'workbench scenes') or a .toml file")
    p.add_argument("-o", "--output", required=True, metavar="OUT.nc", help="netCDF output file (a new file; see --force)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing output file (kept until the new run has a snapshot past its start)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scene key, e.g. --set numerics.d0=0.01 (repeatable; validated like the file)")
    p.add_argument("--end-time", type=float, default=None, metavar="SECONDS",
                   help="stop at this simulated time instead of numerics.end_time")
    p.add_argument("--skip-memory-check", action="store_true",
                   help="run even when the memory estimate exceeds the memory this machine has free")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run_command)

    s = subparsers.add_parser("scenes", help="list the shipped scenes")
    s.set_defaults(func=scenes_command)

    e = subparsers.add_parser("export-vtu", help="export a run file to VTU files (+ .pvd) for ParaView")
    e.add_argument("run_file", metavar="OUT.nc")
    e.add_argument("directory", metavar="DIR")
    e.set_defaults(func=export_command)


def run_command(args: argparse.Namespace) -> int:
    from solver.memory import check_memory
    from solver.pressure_solvers import PressureSolveError
    from solver.run import Simulation, SimulationUnstable
    from solver.scene import load_scene, resolve_scene_path
    from workbench.io.writer import NetcdfWriter, check_output_path

    scene_path = resolve_scene_path(args.scene)
    check_output_path(args.output, args.force, inputs=(scene_path,))
    scene = load_scene(scene_path, args.overrides)
    end = scene.numerics.end_time_s if args.end_time is None else args.end_time
    if not end > 0:
        raise ValueError(f"--end-time = {end!r} must be > 0 s")
    if not args.skip_memory_check:
        check_memory(scene, end)
    writer = NetcdfWriter(args.output, overwrite=args.force)
    if scene.numerics.relaxation_time_s > 0:  # a minute or more without output otherwise
        print(f"relaxing the start lattice for {scene.numerics.relaxation_time_s:g} s of simulated time before "
              "t = 0 (numerics.relaxation_time); Ctrl-C stops without writing", file=sys.stderr, flush=True)
    try:
        sim = Simulation(scene, writers=[writer])
    except (SimulationUnstable, PressureSolveError) as exc:
        print(f"workbench run: error: {exc} (during the relaxation before t = 0; nothing written)", file=sys.stderr)
        return EXIT_UNSTABLE
    except KeyboardInterrupt as exc:  # SIGINT, or SIGTERM (cli.Terminated), while the scene is built
        code = EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT
        print(f"workbench run: interrupted while building the scene, before the first snapshot; nothing "
              f"written{' (the existing file is unchanged)' if Path(args.output).exists() else ''}", file=sys.stderr)
        return code
    fluid = sim.state.count_kind(0)
    print(f"scene {scene.info.name}: {sim.state.n_active} particles ({fluid} fluid), "
          f"d0 = {scene.numerics.d0_m:g} m, end time {end:g} s, variant {scene.scheme.variant.value}, "
          f"physics {', '.join(sim.integrator.physics.names) or 'none'}", file=sys.stderr)
    bar = _progress_bar(sim, end, args.quiet)
    try:
        summary = sim.run(end)
    except (SimulationUnstable, PressureSolveError) as exc:
        bar.close()
        print(f"workbench run: error: {exc}; {_kept(writer, args.output)}", file=sys.stderr)
        return EXIT_UNSTABLE
    except KeyboardInterrupt:
        bar.close()
        print(f"workbench run: interrupted twice at t = {sim.time_s:.4g} s (step {sim.steps}); "
              f"{_kept(writer, args.output)}", file=sys.stderr)
        return EXIT_SIGINT
    bar.close()
    if summary.stop_reason == "interrupted":
        print(f"interrupted ({summary.stop_detail}); {_kept(writer, args.output)}, the last one the state at "
              "the stop", file=sys.stderr)
        return EXIT_SIGTERM if summary.stop_signal == signal.SIGTERM else EXIT_SIGINT
    limits = ", ".join(f"{k} {v}" for k, v in summary.limit_counts.items() if v)
    if summary.stop_reason != "completed":
        print(f"stopped early ({summary.stop_reason}): {summary.stop_detail}", file=sys.stderr)
    print(f"done: {summary.steps} steps to t = {summary.time_s:.4g} s in {summary.wall_s:.1f} s "
          f"({summary.particle_steps_per_second:.3g} particle-steps/s); time-step limits: {limits}; "
          f"removed {summary.removed_total} particles; {summary.snapshots} snapshots in {args.output}",
          file=sys.stderr)
    return EXIT_OK


def _kept(writer, output: str) -> str:
    if not writer.count:
        return f"the existing {output} is unchanged" if Path(output).exists() else f"nothing written to {output}"
    return f"{writer.count} snapshot{'s' if writer.count > 1 else ''} kept in {output}"


class _NoBar:
    def close(self) -> None:
        pass


def _progress_bar(sim, end: float, quiet: bool):
    """A tqdm bar fed by the run's progress reports (nothing with ``quiet``)."""
    if quiet:
        return _NoBar()
    from tqdm import tqdm

    bar = tqdm(total=end, unit="s", unit_scale=False,
               bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s [{elapsed}<{remaining}{postfix}]",
               file=sys.stderr, dynamic_ncols=True)

    def progress(p):
        bar.n = min(p.time_s, end)
        bar.set_postfix_str(f"{p.steps_per_second:.0f} steps/s, dt {p.dt_s:.2e} s ({p.limit}), "
                            f"time left {p.eta_s:.0f} s, removed {p.removed_total}"
                            + (f", {p.note}" if p.note else ""), refresh=True)

    sim.progress = progress
    return bar


def scenes_command(args: argparse.Namespace) -> int:
    from solver.geometry import build_particles
    from solver.scene import load_scene, shipped_scene_names

    rows = []
    for name in shipped_scene_names():
        scene = load_scene(name)
        try:
            count = build_particles(scene).count
        except Exception as exc:  # a broken shipped scene must still be listed
            count = f"error: {exc}"
        rows.append((name, f"{scene.dimension}D {scene.mode.value}", str(count), scene.info.description,
                     scene.info.expected_runtime))
    width = max(len(r[0]) for r in rows)
    for name, mode, count, description, runtime in rows:
        print(f"{name:<{width}}  {mode:<16} {count:>8} particles  {description}")
        if runtime:
            print(f"{'':<{width}}  expected run time: {runtime}")
    return 0


def export_command(args: argparse.Namespace) -> int:
    from workbench.io.run_file import open_run
    from workbench.io.vtu import export_run

    with open_run(args.run_file) as run:
        files = export_run(run, args.directory, stem=Path(args.run_file).stem)
    print(f"wrote {len(files) - 1} VTU files and {files[-1]}")
    return 0
