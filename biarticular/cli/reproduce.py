"""``biarticular reproduce``: the paper's Fig. 4 (``reproduce.reproduce``), and its table."""

from __future__ import annotations

from ..reproduce import reproduce


def cli_reproduce(args) -> int:
    """``biarticular reproduce [--out DIR]``: run, write, print the comparison."""
    rep = reproduce(
        args.out,
        duration=args.duration,
        control_rate=args.control_rate,
        progress=not args.no_progress,
    )
    print(rep.table())
    print(f"\nwrote {len(rep.figures)} figures, results and comparison.md to {rep.out}/")
    return 0
