"""Export the arm and its muscles to OpenSim (.osim) and MuJoCo (MJCF .xml).

``export_osim(arm, muscles, path)`` and ``export_mjcf(arm, muscles, path)``
write one engine's model file; ``export_model`` picks the format from the
file's suffix (``FORMATS``). The files are plain XML written by this package
(no engine needed to export), atomically, with a comment naming the package
version, the muscle preset and the source files. What maps to what, and what
does not carry over: docs/export.md.

Files, one concept each: ``geometry`` (the description both formats write,
read from Pinocchio and the ``MuscleSet``), ``engine_wraps`` (the engines'
one-sided wrap rules, restated), ``wrap_side`` (choosing the direction that
makes an engine's wrap ours), ``osim`` and ``mjcf`` (the two writers),
``atomic`` (the atomic write and the header), ``opensim_static_optimization``
(running OpenSim's StaticOptimization on an exported model; needs ``opensim``).
"""

from __future__ import annotations

import os
from pathlib import Path

from ..model import Arm
from ..muscles import MuscleSet
from .geometry import describe
from .mjcf import write_mjcf
from .mjcf_imported import imported_mjcf_text, write_imported_mjcf
from .osim import write_osim

__all__ = ["FORMATS", "export_mjcf", "export_model", "export_osim", "imported_mjcf_text",
           "write_imported_mjcf"]

#: File suffix -> format name.
FORMATS: dict[str, str] = {".osim": "OpenSim", ".xml": "MuJoCo", ".mjcf": "MuJoCo"}


def export_osim(
    arm: Arm, muscles: MuscleSet, path: str | os.PathLike, *, reserves: float | None = None
) -> Path:
    """Write ``arm`` and ``muscles`` as an OpenSim 4 model file.

    Args:
        arm: from ``biarticular.load_arm``.
        muscles: from ``biarticular.load_muscles(arm, ...)``.
        path: the file to write (any name; ``.osim`` by convention).
        reserves: optimal force (N m) of one ``CoordinateActuator`` per joint
            (named ``reserve_<joint>``), or None for none.

    Returns:
        the path written.

    Raises:
        ModelError: a muscle OpenSim cannot express (the message names it and
            says why), or the file cannot be written; nothing is left behind.
        ValueError: ``reserves`` is not a positive number, or ``muscles`` is
            not loaded on ``arm``.
    """
    return write_osim(describe(arm, muscles), path, reserves=reserves)


def export_mjcf(arm: Arm, muscles: MuscleSet, path: str | os.PathLike) -> Path:
    """Write ``arm`` and ``muscles`` as a MuJoCo MJCF model file.

    Args:
        arm, muscles: as for ``export_osim``.
        path: the file to write (any name; ``.xml`` by convention).

    Returns:
        the path written.

    Raises:
        ModelError: a muscle MuJoCo cannot express (the message names it and
            says why), or the file cannot be written; nothing is left behind.
        ValueError: ``muscles`` is not loaded on ``arm``.
    """
    return write_mjcf(describe(arm, muscles), path)


def export_model(
    arm: Arm, muscles: MuscleSet, path: str | os.PathLike, *, reserves: float | None = None
) -> Path:
    """``export_osim`` for a ``.osim`` path, ``export_mjcf`` for ``.xml`` / ``.mjcf``.

    Raises:
        ValueError: another suffix (naming it and the known ones), or
            ``reserves`` given for MuJoCo (reserves are OpenSim actuators).
        ModelError: as ``export_osim`` / ``export_mjcf``.
    """
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        known = ", ".join(f"{s} ({f})" for s, f in FORMATS.items())
        raise ValueError(
            f"{path}: unknown model file suffix {suffix or '(none)'!r}; known: {known}"
        )
    if FORMATS[suffix] == "OpenSim":
        return export_osim(arm, muscles, path, reserves=reserves)
    if reserves is not None:
        raise ValueError(
            f"{path}: reserves are OpenSim CoordinateActuators; a MuJoCo file has none "
            "(export to .osim, or leave out reserves)"
        )
    return export_mjcf(arm, muscles, path)
