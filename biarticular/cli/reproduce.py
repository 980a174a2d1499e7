"""``biarticular reproduce``: the paper's Fig. 4 (``reproduce.reproduce``), and its table."""

from __future__ import annotations

from .._files import check_output
from ..reproduce import output_files, reproduce


def cli_reproduce(args) -> int:
    """``biarticular reproduce [--out DIR] [--force]``: run, write, print the comparison.

    The outputs are checked before the runs start (``reproduce``): files
    already in ``--out`` are replaced only with ``--force``.
    """
    for path in output_files(args.out):  # reproduce checks too, with the library's wording
        check_output(path, overwrite=args.force, hint="give --force")
    rep = reproduce(
        args.out,
        duration=args.duration,
        control_rate=args.control_rate,
        progress=not args.no_progress,
        overwrite=args.force,
    )
    print(rep.table())
    print(f"\nwrote {len(rep.figures)} figures, results and comparison.md to {rep.out}/")
    return 0
