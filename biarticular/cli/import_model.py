"""``biarticular import``: an OpenSim model written as a URDF and a muscle TOML."""

from __future__ import annotations

from .._files import check_output
from ..osim.imported import imported_paths, write_imported
from ..osim.reader import read_osim


def cli_import(args) -> int:
    """``biarticular import MODEL.osim --out DIR [--force]``.

    Reads MODEL.osim (``read_osim``), builds both texts, then writes
    DIR/<stem>.urdf and DIR/<stem>_muscles.toml together and atomically
    (``osim.imported.write_imported``); an existing file of those two is
    refused unless ``--force``. A model that cannot be read (a BallJoint, a
    missing file...) raises before anything is written, and ``cli.main`` prints
    it on one line with exit status 1. Prints the files written; returns 0.
    """
    osim = read_osim(args.model)
    for target in imported_paths(osim.path, args.out):
        check_output(target, overwrite=args.force, hint="pass --force")
    urdf, toml = write_imported(osim, args.out, overwrite=args.force)
    print(f"wrote {urdf} ({len(osim.bodies)} bodies, {len(osim.coordinates)} joints: "
          f"{', '.join(c.name for c in osim.coordinates)})")
    print(f"wrote {toml} ({len(osim.muscles)} muscles, {len(osim.wrap_objects)} wrap objects, "
          "gravity)")
    return 0
