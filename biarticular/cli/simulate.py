"""``biarticular simulate``: run a scenario TOML file, save the result and its summary.

The output is checked before the run starts (``DIR/NAME.npz`` and
``DIR/NAME.json`` writable, not already there unless ``--force``). The two
files are written as one unit (``Result.save(..., with_json=True)``): a
Ctrl-C at any moment leaves the earlier pair or the new one, whole. A run
stopped by Ctrl-C or by a divergence is saved too, as
``DIR/NAME.interrupted.npz`` / ``DIR/NAME.diverged.npz`` (+ ``.json``), never
over a complete result, with one line saying so.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .._files import check_output
from ..errors import SimulationDiverged, SimulationInterrupted
from ..scenario import Scenario
from ..simulation import simulate

PROG = "biarticular simulate"


def cli_simulate(args) -> int:
    """``biarticular simulate SCENARIO.toml [--out DIR] [--force]``: run and save a scenario.

    Returns 0 when saved, 1 after a divergence (the samples up to it saved),
    130 after Ctrl-C (the samples completed saved).
    """
    from . import EXIT_INTERRUPTED

    path = Path(args.scenario)
    scenario = Scenario.load(path)
    npz = Path(args.out) / f"{path.stem}.npz"
    for target in (npz, npz.with_suffix(".json")):
        check_output(target, overwrite=args.force, hint="give --force")
    try:
        result = simulate(scenario, progress=not args.no_progress)
    except SimulationInterrupted as exc:
        _save_partial(exc.result, npz, args.force, f"{PROG}: interrupted (Ctrl-C)")
        return EXIT_INTERRUPTED
    except SimulationDiverged as exc:
        _save_partial(exc.result, npz, args.force, f"{PROG}: error: {exc}")
        return 1
    before = _identity(npz)
    try:
        saved = result.save(npz, overwrite=args.force, with_json=True)
    except KeyboardInterrupt:
        # Ctrl-C is held back while the files are renamed into place: either
        # both are this run's or both are untouched.
        done = _identity(npz) not in (before, None)
        what = f"{npz} and its .json written" if done else "nothing written (earlier files kept)"
        print(f"{PROG}: interrupted (Ctrl-C) while saving: {what}", file=sys.stderr)
        return EXIT_INTERRUPTED
    summary = result.summary()
    width = max(len(k) for k in summary)
    for key, value in summary.items():
        print(f"{key:<{width}}  {value}")
    print(f"\nsaved {saved}")
    return 0


def _identity(path: Path):
    """(device, inode, mtime) of a file, None if absent: a replaced file changes it."""
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_dev, st.st_ino, st.st_mtime_ns)


def _save_partial(result, npz: Path, force: bool, head: str) -> None:
    """Save a stopped run as NAME.<status>.npz (+ .json) and say so in one line."""
    if result is None:
        print(f"{head}; stopped before the first sample, nothing to save", file=sys.stderr)
        return
    target = _free_name(npz, result.status, force)
    try:
        saved = result.save(target, overwrite=force, with_json=True)
    except KeyboardInterrupt:
        print(f"{head}; interrupted again while saving: nothing saved", file=sys.stderr)
        return
    except OSError as exc:
        print(f"{head}; could not save the {len(result.t)} samples: {exc}", file=sys.stderr)
        return
    print(
        f"{head}; the {len(result.t)} samples up to t = {result.t[-1]:.6g} s saved to {saved} "
        f"(status {result.status!r})",
        file=sys.stderr,
    )


def _free_name(npz: Path, status: str, force: bool) -> Path:
    """NAME.<status>.npz, or with ``-2``, ``-3``, ... if taken (unless ``force``)."""
    stem = npz.name.removesuffix(".npz")
    for i in range(1, 10_000):
        tail = "" if i == 1 else f"-{i}"
        candidate = npz.with_name(f"{stem}.{status}{tail}.npz")
        if force or not (candidate.exists() or candidate.with_suffix(".json").exists()):
            return candidate
    return candidate  # pragma: no cover - 10 000 stopped runs of one name
