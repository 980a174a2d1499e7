"""``read_osim``: an OpenSim 4 model file (.osim XML) read into an ``OsimModel``.

Read with ``xml.etree`` alone (OpenSim itself is not needed). What is read:
the model's name, credits and gravity; the bodies (mass, mass centre,
inertia) and their wrap objects; the joints with their frames resolved to
bodies, their coordinates and a CustomJoint's SpatialTransform; the muscles
with their path points and path wraps.

What cannot be represented as rigid bodies on revolute joints with paths of
fixed points is refused with a ``ModelError`` naming the file and the element
(type and name): a joint other than CustomJoint / PinJoint / WeldJoint
(BallJoint, FreeJoint, UniversalJoint, ...), a coordinate that translates, a coordinate through a
function other than the identity (LinearFunction slope 1, intercept 0) or on
two axes, an axis that is not constant without a coordinate, a non-zero
constant rotation before a coordinate's rotation (OpenSim's velocities ignore
it: see ``_check_constant_rotations``), a constraint
(CoordinateCouplerConstraint couples coordinates; any constraint changes the
dynamics), a MovingPathPoint or ConditionalPathPoint, a muscle type other than
Thelen2003Muscle / DeGrooteFregly2016Muscle, a wrap object other than
WrapCylinder / WrapEllipsoid, lengths not in metres, a missing or unreadable
file, invalid XML, a number that is not a finite number.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import ModelError
from ._xml import Frames, Where
from .muscle_reader import muscle, wrap_object
from .records import (
    GROUND,
    OsimBody,
    OsimCoordinate,
    OsimJoint,
    OsimModel,
    OsimTransformAxis,
    frozen_array,
)

JOINT_TYPES = ("CustomJoint", "PinJoint", "WeldJoint")
_AXIS_NAMES = ("rotation1", "rotation2", "rotation3",
               "translation1", "translation2", "translation3")


def read_osim(path) -> OsimModel:
    """The ``OsimModel`` of the OpenSim model file at ``path`` (str or Path).

    Raises ``ModelError`` naming the file and the element (type and name), the
    field and the value, for a missing or unreadable file, invalid XML, a number
    that is not one, or anything the module docstring lists as refused.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or a Path, got {type(path).__name__}")
    path = Path(path)
    shown = str(path)
    if path.is_dir():
        raise ModelError(f"{shown}: is a directory, not an OpenSim model file")
    if not path.is_file():
        raise ModelError(f"{shown}: no such OpenSim model file")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ModelError(f"{shown}: not valid XML: {exc}") from exc
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise ModelError(f"{shown}: cannot read this OpenSim model: {exc}") from exc
    model = root.find("Model")
    if root.tag != "OpenSimDocument" or model is None:
        raise ModelError(f"{shown}: not an OpenSim model (no <OpenSimDocument><Model>)")
    version = root.get("Version", "")
    if not version.isdigit() or int(version) < 40000:
        raise ModelError(
            f"{shown}: <OpenSimDocument Version={version!r}>: only OpenSim 4 files "
            "(Version >= 40000) are read; open and save it in OpenSim 4 first"
        )
    where = Where(shown, model)
    for tag, unit in (("length_units", "meters"), ("force_units", "N")):
        value = where.text(tag, default=unit)
        if value != unit:
            raise where.error(f"<{tag}>{value}</{tag}>: only {unit} are read")

    body_elements = _objects(where, "BodySet")
    bodies = tuple(_body(where.inner(b)) for b in body_elements)
    _unique(where, "Body", [b.name for b in bodies])
    joint_elements = _objects(where, "JointSet")
    joint_frames = {
        j.get("name", ""): {f.get("name", ""): f for f in j.findall("frames/*")}
        for j in joint_elements
    }
    frames = Frames(shown, {b.name for b in bodies}, joint_frames)
    joints, coordinates = [], []
    for element in joint_elements:
        joint, coords = _joint(where.inner(element), frames)
        joints.append(joint)
        coordinates.extend(coords)
    for element in _objects(where, "ConstraintSet"):
        raise where.inner(element).error(
            "constraints cannot be represented (a CoordinateCouplerConstraint couples "
            "coordinates; any constraint changes the dynamics)"
        )
    # ground is a frame that can hold wrap objects too
    holders = [(e, GROUND) for e in model.findall("Ground")]
    holders += [(b, b.get("name", "")) for b in body_elements]
    wraps = tuple(
        wrap_object(where.inner(b).inner(w), name)
        for b, name in holders for w in b.findall("WrapObjectSet/objects/*")
    )
    _unique(where, "Joint", [j.name for j in joints])
    _unique(where, "Coordinate", [c.name for c in coordinates])
    muscles, others = [], []
    for element in _objects(where, "ForceSet"):
        if element.tag.endswith("Muscle") or element.find("GeometryPath") is not None:
            muscles.append(muscle(where.inner(element), frames))
        else:
            others.append(element.get("name", element.tag))
    _unique(where, "muscle", [m.name for m in muscles])
    return OsimModel(
        path=shown,
        name=model.get("name", ""),
        credits=where.text("credits", default=""),
        gravity=where.numbers("gravity", 3, [0.0, -9.80665, 0.0]),
        bodies=bodies,
        joints=tuple(joints),
        coordinates=tuple(coordinates),
        muscles=tuple(muscles),
        wrap_objects=wraps,
        other_forces=tuple(others),
    )


def _unique(where: Where, kind: str, names: list[str]) -> None:
    seen = set()
    for name in names:
        if name in seen:
            raise where.error(f"two {kind} elements are named {name!r}")
        seen.add(name)


def _objects(where: Where, set_tag: str) -> list[ET.Element]:
    return list(where.element.findall(f"{set_tag}/objects/*"))


def _body(w: Where) -> OsimBody:
    if w.element.tag != "Body":
        raise w.error("only <Body> elements can be read in the BodySet")
    mass = w.number("mass")
    if mass < 0:
        raise w.error(f"<mass>{mass}</mass> is negative")
    return OsimBody(w.element.get("name", ""), mass, w.numbers("mass_center", 3),
                    w.numbers("inertia", 6))


def _joint(w: Where, frames: Frames) -> tuple[OsimJoint, list[OsimCoordinate]]:
    e, name = w.element, w.element.get("name", "")
    if e.tag not in JOINT_TYPES:
        raise w.error(f"{e.tag} cannot be represented (joints read: {', '.join(JOINT_TYPES)})")
    if w.flag("reverse", False):
        raise w.error("<reverse>true</reverse>: reversed joints cannot be represented")
    parent = frames.resolve(w, w.text("socket_parent_frame"), name)
    child = frames.resolve(w, w.text("socket_child_frame"), name)
    coords = [_coordinate(w.inner(c), name) for c in e.findall("coordinates/Coordinate")]
    if e.tag == "WeldJoint":
        if coords:
            raise w.error("a WeldJoint with coordinates cannot be represented")
        return OsimJoint(name, e.tag, parent, child, ()), []
    if e.tag == "PinJoint":
        if len(coords) != 1:
            raise w.error(f"a PinJoint has one coordinate, not {len(coords)}")
        return OsimJoint(name, e.tag, parent, child, (coords[0].name,),
                         _pin_transform(coords[0].name)), coords
    axes = _spatial_transform(w, [c.name for c in coords])
    return OsimJoint(name, e.tag, parent, child, tuple(c.name for c in coords), axes), coords


def _coordinate(w: Where, joint: str) -> OsimCoordinate:
    motion = w.text("motion_type", default="rotational")
    if motion != "rotational":
        raise w.error(f"<motion_type>{motion}</motion_type>: only rotational coordinates")
    if w.flag("prescribed", False):
        raise w.error("<prescribed>true</prescribed>: a coordinate prescribed in time is "
                      "not free (a motion constraint); only free coordinates are read")
    lo, hi = w.numbers("range", 2, [-10.0, 10.0])  # OpenSim's default range
    if lo > hi:
        raise w.error(f"<range>{lo} {hi}</range> is reversed")
    return OsimCoordinate(w.element.get("name", ""), joint, frozen_array([lo, hi], (2,)),
                          w.number("default_value", 0.0), w.flag("clamped", False),
                          w.flag("locked", False))


def _spatial_transform(w: Where, coordinates: list[str]) -> tuple[OsimTransformAxis, ...]:
    st = w.child("SpatialTransform")
    found = {a.get("name"): a for a in st.findall("TransformAxis")}
    used: dict[str, str] = {}
    axes = []
    for axis_name in _AXIS_NAMES:
        if axis_name not in found:
            raise w.inner(st).error(f'has no <TransformAxis name="{axis_name}">')
        a = w.inner(st).inner(found[axis_name])
        kind = "rotation" if axis_name.startswith("rotation") else "translation"
        direction = a.numbers("axis", 3)
        norm = float(np.linalg.norm(direction))
        if norm == 0.0:
            raise a.error(f"<axis>{a.text('axis')}</axis> is zero: no direction")
        names = a.text("coordinates", default="").split()
        function = _function(a)
        coordinate, value = None, 0.0
        if names:
            if len(names) > 1 or function[0] != "identity":
                raise a.error(
                    f"coordinates {names} through {function[1]}: only one coordinate through "
                    "the identity (LinearFunction 1 0) can be represented"
                )
            coordinate = names[0]
            if coordinate not in coordinates:
                raise a.error(f"coordinate {coordinate!r} is not a coordinate of this joint")
            if kind == "translation":
                raise a.error(f"coordinate {coordinate!r} translates: only rotations are read")
            if coordinate in used:
                raise a.error(f"coordinate {coordinate!r} also drives {used[coordinate]}: "
                              "a coordinate on two axes cannot be represented")
            used[coordinate] = axis_name
        elif function[0] != "constant":
            raise a.error(f"{function[1]} without a coordinate: only a Constant is read")
        else:
            value = function[2]
        axes.append(OsimTransformAxis(axis_name, kind, frozen_array(direction / norm, (3,)),
                                      coordinate, value))
    for c in coordinates:
        if c not in used:
            raise w.error(f"coordinate {c!r} drives no axis of the SpatialTransform")
    _check_constant_rotations(w.inner(st), axes)
    return tuple(axes)


def _check_constant_rotations(w: Where, axes: list[OsimTransformAxis]) -> None:
    """Refuse a non-zero constant rotation before a coordinate's rotation.

    Simbody's FunctionBased mobilizer places the body with every rotation
    (R_FM = R(a1, f1) R(a2, f2) R(a3, f3)) but builds its velocity matrix H
    (MobilizedBodyImpl.h, ``buildH``) with the constant angles set to zero:
    OpenSim's angular velocity, hence its mass matrix and dynamics, is then not
    the derivative of its own poses, and no rigid-body model matches both.
    """
    before = None
    for a in axes[:3]:
        if a.coordinate is None and a.value != 0.0:
            before = before or a
        elif a.coordinate is not None and before is not None:
            raise w.error(
                f"constant rotation {before.name} = {before.value:g} rad before coordinate "
                f"{a.coordinate!r} on {a.name}: OpenSim's velocities ignore that constant "
                "(Simbody FunctionBased buildH), so its dynamics does not follow its poses; "
                "move the constant into the joint's parent offset frame"
            )


def _pin_transform(coordinate: str) -> tuple[OsimTransformAxis, ...]:
    """A PinJoint as the SpatialTransform it is: one rotation about the common z
    axis of its two frames (Simbody's MobilizedBody::Pin), nothing else."""
    unit = np.eye(3)
    rows = [("rotation1", "rotation", unit[2], coordinate),
            ("rotation2", "rotation", unit[1], None), ("rotation3", "rotation", unit[0], None)]
    rows += [(f"translation{k + 1}", "translation", unit[k], None) for k in range(3)]
    return tuple(OsimTransformAxis(n, kind, frozen_array(axis, (3,)), c, 0.0)
                 for n, kind, axis, c in rows)


def _function(a: Where) -> tuple[str, str, float]:
    """("identity" | "constant" | "other", how the message shows it, constant value)."""
    children = [c for c in a.element if c.tag not in ("coordinates", "axis")]
    if not children:  # OpenSim's default: identity with a coordinate, else Constant 0
        return ("identity" if a.text("coordinates", default="") else "constant",
                "no function", 0.0)
    f = children[0]
    shown = f"<{f.tag}>"
    fw = a.inner(f)
    if f.tag == "Constant":
        return "constant", shown, fw.number("value")
    if f.tag == "LinearFunction":
        slope, intercept = fw.numbers("coefficients", 2)
        kind = "identity" if (slope, intercept) == (1.0, 0.0) else "other"
        return kind, f"<LinearFunction> {slope:g} {intercept:g}", 0.0
    return "other", shown, 0.0
