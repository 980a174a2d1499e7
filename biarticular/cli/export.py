"""``biarticular export``: write the arm and its muscles as an OpenSim or MuJoCo model."""

from __future__ import annotations

from ..export import FORMATS, export_model
from ..model import load_arm
from ..muscles import load_muscles


def cli_export(args) -> int:
    """``biarticular export OUT.osim|OUT.xml [--preset P | --muscles FILE] [--urdf FILE]
    [--reserves [N]]``.

    The format comes from OUT's suffix (``biarticular.export.FORMATS``). Prints
    one line naming the file written; returns 0. Errors (an unknown suffix, an
    unwritable path, a muscle the format cannot express) raise and ``cli.main``
    prints them on one line; no file is left behind.
    """
    arm = load_arm(args.urdf)
    muscles = load_muscles(arm, args.muscles if args.muscles is not None else args.preset)
    path = export_model(arm, muscles, args.out, reserves=args.reserves)
    fmt = FORMATS[path.suffix.lower()]
    print(f"wrote {path} ({fmt} model: 2 joints, {len(muscles.names)} muscles"
          + (f", reserves of {args.reserves:g} N m" if args.reserves is not None else "") + ")")
    return 0
