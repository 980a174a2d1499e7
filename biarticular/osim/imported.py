"""An OpenSim model in our own file formats: written, read back, imported.

``write_imported(osim, directory, overwrite=False)`` writes two files,
atomically and together (``_files.staged``: both or neither):

* ``<stem>.urdf`` (``urdf_writer.osim_urdf_text``): the bodies (mass, mass
  centre, inertia), the joints (one revolute joint per coordinate, welds as
  fixed joints) and the coordinate ranges as joint limits;
* ``<stem>_muscles.toml`` (``muscle_toml.write_muscles_toml``): what the URDF
  cannot hold: gravity, the body order, the coordinates' default values and
  flags, the wrap objects and the muscles.

``<stem>`` is the .osim file's name without its suffix.
``read_imported(toml_path) -> (model, osim)`` reads them back: ``model`` the
URDF's ``pinocchio.Model`` (``urdf_reader.read_urdf_model``, every number
checked) with the TOML's gravity, ``osim`` an ``OsimModel`` whose bodies are
the URDF's links, and whose coordinates, muscles, wrap objects and gravity are
the TOML's. Its ``joints`` is empty: the kinematic tree is the URDF's, and
``model`` (not ``osim_pinocchio_model(osim)``) is its Pinocchio model.

``import_osim(path) -> (arm, muscles)`` takes an .osim file or a muscle TOML
written here, and returns an ``OsimArm`` and its ``OsimMuscleSet`` (the
general ``biarticular.Arm`` and ``MuscleSet`` for an imported model are a
later step).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._files import staged
from ..errors import ModelError
from ..urdf_reader import read_urdf_model
from .muscle_set import OsimArm, OsimMuscleSet
from .muscle_toml import read_muscles_toml, write_muscles_toml
from .pinocchio_model import osim_pinocchio_model
from .reader import read_osim
from .records import OsimBody, OsimModel, OsimMuscle, frozen_array
from .urdf_writer import osim_urdf_text

#: The suffixes of the two files: ``<stem>.urdf``, ``<stem>_muscles.toml``.
URDF_SUFFIX = ".urdf"
TOML_SUFFIX = "_muscles.toml"


def imported_paths(osim_path, directory) -> tuple[Path, Path]:
    """(URDF, muscle TOML) paths in ``directory`` for the .osim file ``osim_path``."""
    stem = Path(osim_path).stem
    directory = Path(directory)
    return directory / f"{stem}{URDF_SUFFIX}", directory / f"{stem}{TOML_SUFFIX}"


def write_imported(osim: OsimModel, directory, overwrite: bool = False) -> tuple[Path, Path]:
    """Write ``osim`` as a URDF and a muscle TOML in ``directory`` (created if missing).

    Both texts are built before anything is written, then both files are
    written atomically together. Returns (URDF path, TOML path). Raises
    ``FileExistsError`` naming a file that exists when ``overwrite`` is False
    (nothing written), ``ModelError`` when the model cannot be written.
    """
    urdf_path, toml_path = imported_paths(osim.path, directory)
    urdf_text = osim_urdf_text(osim)
    toml_text = write_muscles_toml(osim, urdf=urdf_path.name)
    with staged(urdf_path, toml_path, overwrite=overwrite) as (tmp_urdf, tmp_toml):
        tmp_urdf.write_text(urdf_text, encoding="utf-8")
        tmp_toml.write_text(toml_text, encoding="utf-8")
    return urdf_path, toml_path


def read_imported(toml_path) -> tuple[pin.Model, OsimModel]:
    """(Pinocchio model, ``OsimModel``) of a muscle TOML and the URDF it names.

    Raises ``ModelError`` naming the file, element, field and value: a TOML field
    (``muscle_toml.read_muscles_toml``), a URDF number (``read_urdf_model``), a
    body of the TOML without its URDF link, a URDF whose joints are not the
    TOML's coordinates (names, order, limits).
    """
    t = read_muscles_toml(toml_path)
    model = _read_urdf(t.urdf)
    model.gravity = pin.Motion(np.asarray(t.gravity, dtype=float), np.zeros(3))
    model.name = t.name
    names = list(model.names)[1:]
    wanted = [c.name for c in t.coordinates]
    if names != wanted:
        raise ModelError(f"{t.urdf}: the revolute joints {names} are not the coordinates "
                         f"{wanted} of {t.path}")
    for k, c in enumerate(t.coordinates):
        limits = (model.lowerPositionLimit[k], model.upperPositionLimit[k])
        if tuple(float(v) for v in limits) != tuple(float(v) for v in c.range):
            raise ModelError(f"{t.urdf}: joint {c.name!r}: limits {limits} are not the "
                             f"coordinate's range {tuple(c.range)} in {t.path}")
    osim = OsimModel(
        path=str(t.path), name=t.name, credits=t.credits, gravity=t.gravity,
        bodies=_urdf_bodies(t.urdf, t.bodies), joints=(), coordinates=t.coordinates,
        muscles=t.muscles, wrap_objects=t.wrap_objects, other_forces=t.other_forces,
    )
    for m in osim.muscles:
        for p in m.path_points:
            if not model.existFrame(p.body):
                raise ModelError(f"{t.path}: muscle {m.name!r}: path point {p.name!r}: field "
                                 f"'body' is {p.body!r}, which {t.urdf} has no link for")
    return model, osim


def _read_urdf(urdf: Path) -> pin.Model:
    """The URDF's Pinocchio model, every number and rigid body checked
    (``read_urdf_model``), admitting the massless link between two rotations of
    one OpenSim joint that ``urdf_writer`` writes (``massless_links``: the mass
    matrix at the middle of the joint limits must then be positive definite)."""
    return read_urdf_model(urdf, gravity=True, massless_links=True)


def _urdf_bodies(urdf: Path, names: tuple[str, ...]) -> tuple[OsimBody, ...]:
    """The bodies ``names`` from the URDF's links: mass kg, mass centre (3,) m and
    (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) (6,) kg m^2 (numbers already checked)."""
    links = {e.get("name"): e for e in ET.parse(urdf).getroot().findall("link")}
    out = []
    for name in names:
        link = links.get(name)
        inertial = link.find("inertial") if link is not None else None
        if inertial is None:
            raise ModelError(f"{urdf}: link {name!r}: missing, or without <inertial> (a body "
                             "of the muscle TOML)")
        origin = inertial.find("origin")
        rpy = [float(v) for v in origin.get("rpy", "0 0 0").split()] if origin is not None \
            else [0.0] * 3
        if any(rpy):
            raise ModelError(f"{urdf}: link {name!r}: <inertial><origin rpy=...> must be 0 0 0 "
                             f"(inertia in body axes), got {rpy}")
        xyz = origin.get("xyz", "0 0 0").split() if origin is not None else [0.0] * 3
        mass_el, i = inertial.find("mass"), inertial.find("inertia")
        mass = float(mass_el.get("value")) if mass_el is not None else 0.0
        inertia = [float(i.get(k, 0.0)) if i is not None else 0.0
                   for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]  # fmt: skip
        out.append(OsimBody(name=name, mass=mass, mass_center=frozen_array(xyz, (3,)),
                            inertia=frozen_array(inertia, (6,))))
    return tuple(out)


def import_osim(path, paths: Callable[[pin.Model, OsimModel, OsimMuscle], object] | None = None
                ) -> tuple[OsimArm, OsimMuscleSet]:
    """(arm, muscles) of an OpenSim model: ``path`` an .osim file (``read_osim``) or a
    muscle TOML written by ``write_imported`` / ``biarticular import`` (``read_imported``).

    ``paths(model, osim, muscle)`` builds each muscle's path object (with
    ``lengths_and_moment_arms(q)``); None for ``muscle_path`` (straight, or with
    the muscle's PathWraps as OpenSim applies them). ``arm`` is an
    ``OsimArm`` (``model``, ``joint_names``, ``q_min``, ``q_max`` rad, ``osim``),
    ``muscles`` an ``OsimMuscleSet`` on ``arm.model``. Raises ``ModelError``
    naming the file.
    """
    path = Path(path)
    if path.suffix.lower() == ".toml":
        model, osim = read_imported(path)
    else:
        osim = read_osim(path)
        model = osim_pinocchio_model(osim)
    built = None if paths is None else [paths(model, osim, m) for m in osim.muscles]
    muscles = OsimMuscleSet(osim, model=model, paths=built)
    return muscles.arm, muscles
