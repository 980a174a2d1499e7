"""Throughput of ``biarticular sweep``: 16 runs of 10 s at 1 kHz, 1 worker vs 2.

    python -m benchmarks.sweep_throughput             # 3 repeats of each, ~2-4 minutes
    python -m benchmarks.sweep_throughput --repeats 5

The whole command is timed (``python -m biarticular sweep FILE --out DIR
--workers N --no-progress --no-figures`` in a fresh directory, as a user
runs it): interpreter start, imports, validating the 16 scenarios, starting
the worker processes, loading the compiled kernels (once, in the sweeping
process before the workers are forked: docs/sweeps.md#workers-and-the-kernel-cache),
the runs and the table. One untimed sweep first makes sure the numba cache
is warm (and, the commands running with Python's default of writing
bytecode even where the environment sets PYTHONDONTWRITEBYTECODE, as some
containers do, that biarticular's ~70 modules are not compiled from source
at every start: ~0.3 s of the serial start-up here). The two worker counts
alternate, repeat by repeat, so that a change in the machine's load hits
both; the medians and their ratio are printed,
with the load average (the goal, 2 workers >= 1.6 x 1 worker, assumes two
idle cores: on a machine shared with other jobs it says so).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SWEEP = """
metrics = ["max_tracking_error"]
[base]
control_rate = 1000.0
duration = 10.0
[[axis]]
field = "K"
linspace = [10.0, 40.0, 16]
"""


def sweep_seconds(sweep: Path, workers: int) -> float:
    """Wall time of one whole ``biarticular sweep`` command in a fresh directory."""
    with tempfile.TemporaryDirectory() as out:
        command = [sys.executable, "-m", "biarticular", "sweep", str(sweep), "--out", out,
                   "--workers", str(workers), "--no-progress", "--no-figures"]  # fmt: skip
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        start = time.perf_counter()
        subprocess.run(command, cwd=ROOT, env=env, check=True, capture_output=True)
        return time.perf_counter() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed sweeps per worker count")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        sweep = Path(folder) / "throughput.toml"
        sweep.write_text(SWEEP)
        sweep_seconds(sweep, 2)  # warm numba cache
        times: dict[int, list[float]] = {1: [], 2: []}
        loads = [os.getloadavg()[0]]
        for _ in range(args.repeats):
            for workers in (1, 2):
                times[workers].append(sweep_seconds(sweep, workers))
                loads.append(os.getloadavg()[0])
    one, two = statistics.median(times[1]), statistics.median(times[2])
    print("| workers | whole command, s (median) | runs |")
    print("|---|---|---|")
    for workers in (1, 2):
        runs = ", ".join(f"{t:.2f}" for t in times[workers])
        median = statistics.median(times[workers])
        print(f"| {workers} | {median:.2f} | {runs} |")
    ratio = one / two
    print(f"\nthroughput 2 workers / 1 worker: {ratio:.2f} (goal >= 1.6: "
          f"{'PASS' if ratio >= 1.6 else 'MISS'})")  # fmt: skip
    print(f"CPUs: {os.cpu_count()}; 1-minute load average during the benchmark: "
          f"{min(loads):.2f} to {max(loads):.2f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
