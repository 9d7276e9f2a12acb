"""Entry point of the ``workbench`` command line.

Sub-commands live in :mod:`workbench.commands`, one module per topic, each exposing
``register(subparsers)``; they are discovered here so that no central list has to be
kept in step.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys

from workbench import commands as _commands
from workbench.commands.exits import EXIT_INPUT, EXIT_SIGINT, EXIT_SIGTERM, EXIT_UNSTABLE, Terminated, UserError


def _raise_terminated(signum, frame):
    raise Terminated


def build_parser() -> argparse.ArgumentParser:
    from solver import __version__

    parser = argparse.ArgumentParser(
        prog="workbench",
        description="MPS debris-flow validation workbench: run scenes, ingest flume "
        "footage, compare simulation and experiment.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(_commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{_commands.__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:  # the sub-commands and the solver load in a second or more: Ctrl-C there is one line too
        parser = build_parser()
        args = parser.parse_args(argv)
        if getattr(args, "func", None) is None:
            parser.print_help()
            return EXIT_INPUT
        from solver.pressure_solvers import PressureSolveError
        from solver.run import SimulationUnstable
    except KeyboardInterrupt:
        print("workbench: interrupted (SIGINT) while loading, before the command started; nothing done",
              file=sys.stderr)
        return EXIT_SIGINT

    previous = signal.signal(signal.SIGTERM, _raise_terminated) if _main_thread() else None
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError, FileNotFoundError, KeyError) as exc:
        # ValueError/KeyError raised by our validators carry the field, value and allowed values.
        return _error(args, exc.args[0] if exc.args else str(exc), EXIT_INPUT)
    except OSError as exc:  # the file system: permissions, a full disk, an unreadable file
        where = f" ({exc.filename})" if exc.filename and str(exc.filename) not in str(exc.strerror) else ""
        return _error(args, f"{exc.strerror or exc}{where}", EXIT_INPUT)
    except (SimulationUnstable, PressureSolveError) as exc:
        return _error(args, str(exc), EXIT_UNSTABLE)
    except Terminated:
        return _error(args, "terminated (SIGTERM)", EXIT_SIGTERM)
    except KeyboardInterrupt:
        return _error(args, "interrupted (SIGINT)", EXIT_SIGINT)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _error(args: argparse.Namespace, message: str, code: int) -> int:
    print(f"workbench {args.command}: error: {message}", file=sys.stderr)
    return code


if __name__ == "__main__":  # pragma: no cover
    code = main()
    # A Ctrl-C that passed through a library's exec() of a string while loading (scipy's
    # array-API shim does one) leaves CPython's "unhandled interrupt" flag set although the
    # interrupt was handled, and under `python -m` the interpreter then kills itself by SIGINT
    # at exit instead of returning the code. Executing a string clears that flag.
    exec("pass")
    sys.exit(code)
