"""Command-line interface: ``biarticular verify | reproduce | simulate | view | export | import
| sweep``.

This module parses the arguments, dispatches to the sub-command's handler and
maps errors to exit status 1 with a one-line message (``biarticular CMD:
error: ...``, naming the file or the argument; every ``OSError`` included, so
an unwritable output path is one line, not a traceback), and Ctrl-C to exit
status 130 with one line. Each handler has its own
file (``cli/verify.py``, ``cli/reproduce.py``, ``cli/simulate.py``,
``cli/view.py``, ``cli/export.py``, ``cli/import_model.py``, ``cli/sweep.py``) and calls the library
modules that own the work; a handler
is imported only when its sub-command runs (``view`` loads meshcat, which the
others do not need).
"""

from __future__ import annotations

import argparse
import sys


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="biarticular",
        description="Dynamics, adaptive control and muscle-force distribution of a "
        "muscle-driven two-link arm (Dong, Luo & Nagano 2011).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("verify", help="check the closed-form dynamics against Pinocchio")
    p.add_argument("--urdf", default=None, help="URDF of a planar two-link arm (default: ours)")
    p.add_argument("--osim", default=None,
                   help="an OpenSim model (.osim) or the muscle TOML `biarticular import` wrote: "
                        "its numerical regressors against Pinocchio")
    p.add_argument("--n", type=int, default=1000, help="number of random states (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--no-gravity", action="store_true", help="horizontal-plane mode (g = 0)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(handler=_verify)

    p = sub.add_parser("reproduce", help="reproduce the paper's Fig. 4 (pinv and QP)")
    p.add_argument("--out", default="results", help="output directory (default results/)")
    p.add_argument("--force", action="store_true", help="replace results already in --out")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time in s (default 10)")
    p.add_argument(
        "--control-rate", type=float, default=10_000.0, help="control rate in Hz (default 10000)"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_reproduce)

    p = sub.add_parser("simulate", help="run a scenario TOML file and save the result")
    p.add_argument("scenario", help="scenario TOML file")
    p.add_argument("--out", default="results", help="output directory (default results/)")
    p.add_argument(
        "--force", action="store_true", help="replace a result of the same name in --out"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_simulate)

    p = sub.add_parser("view", help="show the arm, its muscles or a result in meshcat")
    p.add_argument("result", nargs="?", default=None, help="a result .npz written by simulate")
    p.add_argument(
        "--scenario", default=None, help="'paper' or a scenario TOML: simulate, then show"
    )
    p.add_argument("--html", default=None, help="write a self-contained HTML page and exit")
    p.add_argument("--force", action="store_true", help="replace an existing --html file")
    p.add_argument("--port", type=int, default=None, help="port for a new meshcat server")
    p.add_argument("--url", default=None, help="zmq URL of an existing meshcat server")
    p.set_defaults(handler=_view)

    p = sub.add_parser("export", help="write the arm and its muscles as an OpenSim or MuJoCo model")
    p.add_argument("out", help="the file to write: NAME.osim (OpenSim) or NAME.xml (MuJoCo MJCF)")
    which = p.add_mutually_exclusive_group()
    which.add_argument(
        "--preset", default=None, help="muscle preset: default or paper (default: default)"
    )
    which.add_argument("--muscles", default=None, help="a muscle TOML file instead of a preset")
    p.add_argument("--urdf", default=None, help="URDF of a planar two-link arm (default: ours)")
    p.add_argument("--from", dest="source", default=None, metavar="MODEL",
                   help="export an imported model instead of the arm: an OpenSim model (.osim) "
                        "or the muscle TOML `biarticular import` wrote; OUT .osim or .xml")
    p.add_argument("--wraps", choices=("all", "cylinders", "none"), default=None,
                   help="with --from and an .xml OUT: export every wrap (MuJoCo has no "
                        "ellipsoids: refused), the cylinders only, or none (default: all)")
    p.add_argument("--force", action="store_true",
                   help="with --from: replace OUT if it exists (the arm's export always does)")
    p.add_argument(
        "--reserves", type=float, nargs="?", const=1.0, default=None, metavar="N",
        help="OpenSim only: a CoordinateActuator per joint, optimal force N N m (default 1)",
    )
    p.set_defaults(handler=_export)

    p = sub.add_parser("import", help="write an OpenSim model as a URDF and a muscle TOML")
    p.add_argument("model", help="the OpenSim model file MODEL.osim")
    p.add_argument("--out", required=True,
                   help="directory for MODEL.urdf and MODEL_muscles.toml")  # fmt: skip
    p.add_argument("--force", action="store_true", help="replace those files if they exist")
    p.set_defaults(handler=_import)

    p = sub.add_parser("sweep", help="run a sweep file (many scenarios) into a resumable table")
    p.add_argument("sweep", help="sweep TOML file (docs/sweeps.md)")
    p.add_argument("--out", required=True, help="output directory (DIR/runs.csv, figures)")
    p.add_argument("--workers", type=int, default=None,
                   help="local worker processes (default: one per CPU)")  # fmt: skip
    p.add_argument("--scheduler", default=None,
                   help="run on Dask: 'local' (a LocalCluster) or tcp://host:port")  # fmt: skip
    p.add_argument("--force", action="store_true", help="start afresh if DIR holds another sweep")
    p.add_argument("--save-results", action="store_true",
                   help="also save each run's result.npz in DIR/results/")  # fmt: skip
    p.add_argument("--no-figures", action="store_true", help="no figures")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_sweep)
    return parser


def _verify(args: argparse.Namespace) -> int:
    from .verify import cli_verify

    return cli_verify(args)


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import cli_reproduce

    return cli_reproduce(args)


def _simulate(args: argparse.Namespace) -> int:
    from .simulate import cli_simulate

    return cli_simulate(args)


def _view(args: argparse.Namespace) -> int:
    from .view import cli_view

    return cli_view(args)


def _export(args: argparse.Namespace) -> int:
    from .export import cli_export

    return cli_export(args)


def _import(args: argparse.Namespace) -> int:
    from .import_model import cli_import

    return cli_import(args)


def _sweep(args: argparse.Namespace) -> int:
    from .sweep import cli_sweep

    return cli_sweep(args)
#: Exit status after Ctrl-C (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``biarticular`` command; returns the exit status.

    0 on success, 1 with ``biarticular CMD: error: ...`` on stderr for a
    ``ModelError``, ``InfeasibleTorque``, ``SimulationDiverged``,
    ``ValueError``, ``TypeError`` or any ``OSError`` (a file that cannot be
    read or written: the message names it), 130 with one line after Ctrl-C.
    """
    from ..errors import InfeasibleTorque, ModelError, SimulationDiverged

    args = _build_parser().parse_args(argv)
    try:
        return int(args.handler(args))
    except (ModelError, InfeasibleTorque, SimulationDiverged, ValueError, TypeError) as exc:
        print(f"biarticular {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"biarticular {args.command}: error: {_os_error(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"biarticular {args.command}: interrupted (Ctrl-C)", file=sys.stderr)
        return EXIT_INTERRUPTED


def _os_error(exc: OSError) -> str:
    """One line naming the path: ours say it first; the system's as "path: reason"."""
    if exc.filename is not None and exc.strerror:
        target = f" -> {exc.filename2}" if exc.filename2 is not None else ""
        return f"{exc.filename}{target}: {exc.strerror}"
    return str(exc).replace("\n", " ")
