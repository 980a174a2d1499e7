"""Time of arm26's muscle paths (``muscle_path``) at one posture: per muscle and all six.

    PYTHONPATH=. python -m benchmarks.osim_paths            # the table
    PYTHONPATH=. python -m benchmarks.osim_paths --grid 7 --repeats 30

For each muscle of tests/data/arm26.osim, one call at one posture of
``lengths(q)`` (the length alone) and of ``lengths_and_moment_arms(q)``
(length and -dL/dq) with q of shape (2,), timed with ``perf_counter_ns`` on a
grid x grid set of postures over the coordinate ranges, each ``repeats``
times, after one untimed call per posture (the kernels compiled or loaded
from their cache). Printed: the median over postures and repeats (us) per
muscle, and the median of the time of all six muscles called one after the
other at one posture, and the slowest posture's median for all six, all in
this process. Only the public API is used, so
the same script times any version of the package.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from biarticular.osim import muscle_path, osim_pinocchio_model, read_osim

ARM26 = Path(__file__).resolve().parents[1] / "tests" / "data" / "arm26.osim"


def _times_us(fn, postures, repeats: int) -> np.ndarray:
    """Times (us) of fn(q), (postures, repeats), after one untimed call per posture."""
    times = np.empty((len(postures), repeats))
    for k, q in enumerate(postures):
        fn(q)
        for r in range(repeats):
            t0 = time.perf_counter_ns()
            fn(q)
            times[k, r] = (time.perf_counter_ns() - t0) / 1e3
    return times


def _median_us(fn, postures, repeats: int) -> float:
    """Median time (us) of fn(q) over postures x repeats."""
    return float(np.median(_times_us(fn, postures, repeats)))


def run(grid: int = 5, repeats: int = 20) -> list[tuple[str, str, float, float]]:
    """Rows (muscle, path class, lengths us, lengths and moment arms us); the last two
    are "all six" (one posture, the muscles one after the other): the median over
    postures and repeats, and the slowest posture's median over its repeats."""
    data = read_osim(ARM26)
    model = osim_pinocchio_model(data)
    axes = [np.linspace(*c.range, grid) for c in data.coordinates]
    postures = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    paths = {mu.name: muscle_path(model, data, mu) for mu in data.muscles}
    rows = []
    for name, path in paths.items():
        lengths = _median_us(path.lengths, postures, repeats)
        both = _median_us(path.lengths_and_moment_arms, postures, repeats)
        rows.append((name, type(path).__name__, lengths, both))

    def all_lengths(q):
        for p in paths.values():
            p.lengths(q)

    def all_both(q):
        for p in paths.values():
            p.lengths_and_moment_arms(q)

    lengths, both = (_times_us(f, postures, repeats) for f in (all_lengths, all_both))
    rows.append(("all six", "", float(np.median(lengths)), float(np.median(both))))
    # a control loop's budget is set by its slowest posture (the median of its repeats)
    rows.append(("all six, slowest posture", "", float(np.median(lengths, axis=1).max()),
                 float(np.median(both, axis=1).max())))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=5, help="postures per coordinate")
    parser.add_argument("--repeats", type=int, default=20, help="timed calls per posture")
    args = parser.parse_args(argv)
    rows = run(args.grid, args.repeats)
    print(f"arm26, one posture (q (2,)), median of {args.grid}x{args.grid} postures x "
          f"{args.repeats} calls, us")
    print("| muscle | path | lengths(q) | lengths_and_moment_arms(q) |")
    print("|---|---|---|---|")
    for name, kind, lengths, both in rows:
        print(f"| {name} | {kind} | {lengths:.1f} | {both:.1f} |")


if __name__ == "__main__":
    main()
