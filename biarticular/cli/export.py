"""``biarticular export``: write the arm and its muscles as an OpenSim or MuJoCo model,
or (``--from``) an imported OpenSim model back to an .osim file."""

from __future__ import annotations

from pathlib import Path

from ..export import FORMATS, export_model
from ..model import load_arm
from ..muscles import load_muscles

#: The default muscle preset when neither --preset nor --muscles is given.
DEFAULT_PRESET = "default"


def cli_export(args) -> int:
    """``biarticular export OUT.osim|OUT.xml [--preset P | --muscles FILE] [--urdf FILE]
    [--reserves [N]]``, or ``biarticular export OUT.osim --from MODEL [--force]``.

    The format comes from OUT's suffix (``biarticular.export.FORMATS``). Prints
    one line naming the file written; returns 0. Errors (an unknown suffix, an
    unwritable path, a muscle the format cannot express) raise and ``cli.main``
    prints them on one line; no file is left behind.

    With ``--from`` (``export_imported``), ``--preset``, ``--muscles``,
    ``--urdf`` and ``--reserves`` are refused (they describe the planar arm);
    ``--wraps`` is for ``--from`` with an MJCF (.xml) OUT only.
    """
    if getattr(args, "source", None) is not None:
        return export_imported(args)
    if getattr(args, "force", False):
        raise ValueError("--force is for --from: the arm's export always replaces OUT")
    if getattr(args, "wraps", None) is not None:
        raise ValueError("--wraps is for --from with an .xml OUT (an imported model's wraps)")
    preset = args.preset if args.preset is not None else DEFAULT_PRESET
    arm = load_arm(args.urdf)
    muscles = load_muscles(arm, args.muscles if args.muscles is not None else preset)
    path = export_model(arm, muscles, args.out, reserves=args.reserves)
    fmt = FORMATS[path.suffix.lower()]
    print(f"wrote {path} ({fmt} model: 2 joints, {len(muscles.names)} muscles"
          + (f", reserves of {args.reserves:g} N m" if args.reserves is not None else "") + ")")
    return 0


def export_imported(args) -> int:
    """``biarticular export OUT.osim|OUT.xml --from MODEL [--force] [--wraps W]``: MODEL
    (an .osim file, or a muscle TOML written by ``biarticular import``) read
    (``read_osim`` / ``read_imported``) and written to OUT, atomically, an existing
    OUT refused unless ``--force``: an .osim by ``osim.osim_writer.write_osim``, an
    MJCF .xml by ``export.mjcf_imported.write_imported_mjcf`` (``--wraps``: all,
    cylinders or none). Prints one line; returns 0. Raises ``ValueError`` naming
    the options refused with ``--from``.
    """
    given = [flag for flag, value in (("--preset", args.preset), ("--muscles", args.muscles),
                                      ("--urdf", args.urdf), ("--reserves", args.reserves))
             if value is not None]
    if given:
        raise ValueError(f"--from exports the model MODEL; {', '.join(given)} describe the "
                         "planar arm and cannot be given with it")
    out = Path(args.out)
    suffix = out.suffix.lower()
    if FORMATS.get(suffix) == "MuJoCo":
        return _export_imported_mjcf(args, out)
    if args.wraps is not None:
        raise ValueError("--wraps is for an MJCF (.xml) OUT; OpenSim keeps every wrap")
    if suffix != ".osim":
        raise ValueError(f"{out}: --from writes an OpenSim (.osim) or MuJoCo (.xml) model")
    from ..osim.imported import read_imported
    from ..osim.osim_writer import write_osim
    from ..osim.reader import read_osim

    source = Path(args.source)
    if source.suffix.lower() == ".toml":
        model, osim = read_imported(source)
    else:
        model, osim = None, read_osim(source)
    path = write_osim(osim, out, overwrite=args.force, model=model)
    print(f"wrote {path} (OpenSim model of {source}: {len(osim.bodies)} bodies, "
          f"{len(osim.coordinates)} coordinates, {len(osim.muscles)} muscles, "
          f"{len(osim.wrap_objects)} wrap objects)")
    return 0


def _export_imported_mjcf(args, out: Path) -> int:
    """``export_imported`` to MJCF: the import's arm and muscles (``import_osim``)."""
    from ..export.mjcf_imported import write_imported_mjcf
    from ..osim import import_osim

    if out.exists() and not args.force:
        raise ValueError(f"{out} exists; pass --force to replace it")
    arm, muscles = import_osim(args.source)
    wraps = args.wraps or "all"
    path = write_imported_mjcf(arm.model, arm.osim, muscles, out, wraps)
    print(f"wrote {path} (MuJoCo model of {args.source}: {arm.model.nq} joints, "
          f"{len(muscles.names)} muscles, wraps: {wraps})")
    return 0
