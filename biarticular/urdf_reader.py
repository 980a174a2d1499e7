"""Reading a URDF into Pinocchio without losing anything on the way.

urdfdom (under Pinocchio) is lenient: it drops an element whose number it
cannot parse, logs a line and carries on, and takes negative masses, a zero
axis and reversed limits as given. ``read_urdf_model`` checks the file as XML,
reads every number of its links and joints itself (``check_urdf_numbers``),
refuses anything that is not made of rigid bodies, as MuJoCo's compiler does,
and then compares the model Pinocchio built with the file
(``check_built_masses``). Every error is a ``ModelError`` that names the file,
the link or joint, the attribute and its value.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ModelError

#: A number as URDF writes it (what urdfdom parses; no inf, nan, hex or "1_0").
_URDF_NUMBER = re.compile(r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")

#: The numeric attributes of the elements of a <link> or <joint>: tag ->
#: {attribute: how many whitespace-separated numbers}.
_URDF_NUMBERS = {
    "origin": {"xyz": 3, "rpy": 3},
    "mass": {"value": 1},
    "inertia": dict.fromkeys(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), 1),
    "axis": {"xyz": 3},
    "limit": dict.fromkeys(("lower", "upper", "effort", "velocity"), 1),
    "dynamics": dict.fromkeys(("damping", "friction"), 1),
    "safety_controller": dict.fromkeys(
        ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity"), 1
    ),
    "calibration": dict.fromkeys(("rising", "falling", "reference_position"), 1),
    "mimic": dict.fromkeys(("multiplier", "offset"), 1),
    "box": {"size": 3},
    "cylinder": dict.fromkeys(("radius", "length"), 1),
    "sphere": {"radius": 1},
    "mesh": {"scale": 3},
    "color": {"rgba": 4},
}

#: Relative tolerance of the triangle inequality of principal moments,
#: I_a + I_b >= I_c (a thin plate or rod sits on its boundary).
INERTIA_TRIANGLE_TOL = 1e-9


def read_urdf_model(path: Path, gravity: bool, *, massless_links: bool = False) -> pin.Model:
    """The Pinocchio model of the URDF at ``path``; gravity zeroed when ``gravity`` is False.

    Checks that the file exists and is well-formed XML (so that the message names
    the line) before Pinocchio parses it. Raises ``ModelError`` naming ``path``.
    ``massless_links`` admits a moving link without mass (the intermediate link
    between two rotations of one OpenSim joint, which a later joint's bodies
    carry) and requires a positive definite mass matrix at the middle of the
    joint limits instead (``check_mass_matrix``).
    """
    if path.is_dir():
        raise ModelError(f"{path}: is a directory, not a URDF file")
    if not path.is_file():
        raise ModelError(f"{path}: no such URDF file")
    try:
        tree = ET.parse(path)
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not valid XML: {exc}") from exc
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ModelError(f"{path}: cannot read this URDF: {exc}") from exc
    file_mass = check_urdf_numbers(path, tree.getroot())
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio cannot read this URDF: {exc}") from exc
    check_built_masses(model, path, file_mass, moving_mass=not massless_links)
    if massless_links:
        check_mass_matrix(model, path)
    if not gravity:
        model.gravity.linear = np.zeros(3)
    return model


def check_urdf_numbers(path: Path, robot: ET.Element) -> float:
    """Read every number of the URDF's links and joints ourselves, and refuse a
    model that is not made of rigid bodies, as MuJoCo's compiler does.

    urdfdom (under Pinocchio) drops an element whose number it cannot parse,
    logs a line and carries on (``<mass value="heavy"/>`` becomes a massless
    link); and it takes negative masses, a zero axis and reversed limits as
    given. Checked here, before Pinocchio reads the file:

    * every numeric attribute (``_URDF_NUMBERS``) holds the right count of
      finite numbers in URDF's syntax;
    * an ``<inertial>``: mass > 0 (a massless link has none, or mass 0 and a
      zero inertia, as end-effector frames often do); the inertia matrix
      [[ixx ixy ixz] [ixy iyy iyz] [ixz iyz izz]] positive definite, its
      principal moments meeting the triangle inequality I_a + I_b >= I_c
      (relative tolerance ``INERTIA_TRIANGLE_TOL``);
    * a moving joint's axis is not zero; a limit has lower <= upper.

    Returns:
        the file's total mass (kg), which ``check_built_masses`` compares
        with Pinocchio's model.

    Raises:
        ModelError: naming ``path``, the link or joint, the attribute and its value.
    """
    total = 0.0
    for kind in ("link", "joint"):
        for element in robot.findall(kind):
            where = f"{path}: {kind} {element.get('name', '?')!r}"
            values = _element_numbers(where, element)
            if kind == "link":
                total += _check_inertial(where, element, values)
            else:
                _check_joint(where, element, values)
    return total


def _element_numbers(where: str, element: ET.Element) -> dict[int, dict[str, list[float]]]:
    """{id(sub-element): {attribute: numbers}} for every numeric attribute below ``element``."""
    found: dict[int, dict[str, list[float]]] = {}
    for sub in element.iter():
        for attr, count in _URDF_NUMBERS.get(sub.tag, {}).items():
            raw = sub.get(attr)
            if raw is None:
                continue
            words = raw.split()
            shown = f'<{sub.tag} {attr}="{raw}">'
            if len(words) != count or not all(_URDF_NUMBER.fullmatch(w) for w in words):
                want = "a finite number" if count == 1 else f"{count} finite numbers"
                raise ModelError(f"{where}: {shown} must be {want}")
            numbers = [float(w) for w in words]
            if not all(math.isfinite(x) for x in numbers):
                raise ModelError(f"{where}: {shown} is not finite")
            found.setdefault(id(sub), {})[attr] = numbers
    return found


def _check_inertial(where: str, link: ET.Element, values: dict) -> float:
    """The mass (kg) of ``link``'s ``<inertial>`` (0 without one), checked physical."""
    inertial = link.find("inertial")
    if inertial is None:
        return 0.0
    mass_el = inertial.find("mass")
    if mass_el is None or "value" not in values.get(id(mass_el), {}):
        raise ModelError(f"{where}: <inertial> has no <mass value=...>")
    mass = values[id(mass_el)]["value"][0]
    inertia_el = inertial.find("inertia")
    got = values.get(id(inertia_el), {}) if inertia_el is not None else {}
    ixx, ixy, ixz, iyy, iyz, izz = (
        got.get(k, [0.0])[0] for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    )
    matrix = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    shown = f"ixx={ixx:g} ixy={ixy:g} ixz={ixz:g} iyy={iyy:g} iyz={iyz:g} izz={izz:g} kg m^2"
    if mass == 0.0 and not matrix.any():
        return 0.0  # a massless frame written out (an end effector): nothing to check
    if mass <= 0.0:
        raise ModelError(
            f"{where}: mass {mass:g} kg is not positive (a rigid body has mass > 0; a "
            "massless link has no <inertial>, or mass 0 and a zero inertia)"
        )
    moments = np.linalg.eigvalsh(matrix)  # ascending
    if moments[0] <= 0.0:
        raise ModelError(
            f"{where}: inertia ({shown}) is not positive definite (smallest principal "
            f"moment {moments[0]:.3g} kg m^2); a rigid body with mass has I > 0"
        )
    if moments[0] + moments[1] < moments[2] * (1.0 - INERTIA_TRIANGLE_TOL):
        raise ModelError(
            f"{where}: inertia ({shown}) breaks the triangle inequality: principal moments "
            f"{moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g} kg m^2 (no rigid body "
            "has them)"
        )
    return mass


def _check_joint(where: str, joint: ET.Element, values: dict) -> None:
    """A moving joint's axis is not zero; its limits are not reversed."""
    if joint.get("type") in ("fixed", "floating", "planar"):
        return
    axis = joint.find("axis")
    if axis is not None:
        if "xyz" not in values.get(id(axis), {}):
            # urdfdom reads an <axis> without xyz as the zero vector
            raise ModelError(f"{where}: <axis> has no xyz attribute (the axis direction)")
        xyz = values[id(axis)]["xyz"]
        if math.hypot(*xyz) == 0.0:
            raise ModelError(f'{where}: <axis xyz="{axis.get("xyz")}"> is zero: no direction')
    limit = joint.find("limit")
    if limit is not None:
        got = values.get(id(limit), {})
        lower, upper = got.get("lower", [0.0])[0], got.get("upper", [0.0])[0]
        if lower > upper:
            raise ModelError(
                f"{where}: <limit lower={lower:g} upper={upper:g}> is reversed "
                "(lower > upper, rad)"
            )


def check_built_masses(model: pin.Model, path: Path, file_mass: float, *,
                       moving_mass: bool = True) -> None:  # fmt: skip
    """Pinocchio's model carries the file's mass, and (``moving_mass``) every moving
    link has mass.

    A mismatch means that Pinocchio (urdfdom) dropped or changed an element
    the checks above let through; a link moved by a joint without mass (and
    no massive fixed child) makes the mass matrix singular.
    """
    built = float(sum(model.inertias[i].mass for i in range(model.njoints)))
    if abs(built - file_mass) > 1e-9 * max(1.0, file_mass):
        raise ModelError(
            f"{path}: Pinocchio built a model of {built:.9g} kg from a file of "
            f"{file_mass:.9g} kg: an element of the file was dropped or misread"
        )
    for jid in range(1, model.njoints if moving_mass else 1):
        if model.inertias[jid].mass <= 0.0:
            raise ModelError(
                f"{path}: the link moved by joint {model.names[jid]!r} has no mass "
                f"({float(model.inertias[jid].mass):g} kg): the arm's mass matrix "
                "would be singular"
            )


def check_mass_matrix(model: pin.Model, path: Path) -> None:
    """The mass matrix at the middle of the joint limits is positive definite (kg m^2)."""
    q = 0.5 * (model.lowerPositionLimit + model.upperPositionLimit)
    smallest = float(np.linalg.eigvalsh(pin.crba(model, model.createData(), q), UPLO="U")[0])
    if not smallest > 0.0:
        raise ModelError(f"{path}: the mass matrix at the middle of the joint limits is not "
                         f"positive definite (smallest eigenvalue {smallest:.3g} kg m^2)")


__all__ = ["INERTIA_TRIANGLE_TOL", "check_built_masses", "check_mass_matrix",
           "check_urdf_numbers", "read_urdf_model"]
