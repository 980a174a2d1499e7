"""``biarticular sweep``: run a sweep file into a resumable table (docs/sweeps.md).

``biarticular sweep SWEEP.toml --out DIR [--workers N] [--scheduler ADDRESS]
[--force] [--save-results] [--no-figures] [--no-progress]``. The sweep file is
checked whole (every run's scenario) before anything runs; the table is
``DIR/runs.csv``, a row appended as each run finishes. Re-running the same
command runs only the runs missing from the table and says how many it
reused; a changed sweep file is refused unless ``--force``. Ctrl-C stops
the workers and keeps every finished row (exit 130).
"""

from __future__ import annotations

import sys

from ..sweep import run_sweep
from ..sweep.spec import Sweep

PROG = "biarticular sweep"


def cli_sweep(args) -> int:
    """Run the sweep; 0 when its table is whole, 1 if runs were lost (a worker died)."""
    from . import EXIT_INTERRUPTED

    sweep = Sweep.load(args.sweep)
    print(f"{PROG}: {args.sweep}: {len(sweep)} runs ({sweep.mode} of "
          f"{' x '.join(f'{a.field} ({len(a.values)})' for a in sweep.axes)})",
          file=sys.stderr)  # fmt: skip
    try:
        report = run_sweep(
            sweep, args.out, workers=args.workers, scheduler=args.scheduler, force=args.force,
            save_results=args.save_results, progress=not args.no_progress,
            figures=not args.no_figures,
        )  # fmt: skip
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    print(report.text())
    if not report.complete:
        print(f"{PROG}: {report.lost} runs did not finish; run the same command again to do "
              "them", file=sys.stderr)  # fmt: skip
        return 1
    return 0
