"""``write_osim``: an ``OsimModel`` written back as an OpenSim 4 model file (.osim).

The document is built with ``xml.etree`` (OpenSim is not needed) and holds
everything ``read_osim`` reads, so that ``read_osim`` of the written file gives
the same records (the path points' ``frame`` apart: each point is written on
its body, ``/bodyset/<body>`` or ``/ground``, with its location in the body's
frame, which is what ``read_osim`` resolved it to):

* the model's name, credits, gravity (3,) m/s^2, ``meters`` and ``N``;
* ground, with the wrap objects fixed on it;
* each body: ``mass`` kg, ``mass_center`` (3,) m, ``inertia`` (6,) kg m^2
  (Ixx Iyy Izz Ixy Ixz Iyz about the mass centre, body axes) and its wrap
  objects: WrapCylinder (``radius``, ``length`` m) or WrapEllipsoid
  (``dimensions`` (3,) m), each with ``translation`` (3,) m,
  ``xyz_body_rotation`` (3,) rad (body-fixed XYZ), ``quadrant`` and ``active``;
* each joint as its type was read: a CustomJoint with its six TransformAxis
  (unit ``axis``; a coordinate through ``LinearFunction 1 0``, else a
  ``Constant``), a PinJoint, a WeldJoint; its parent and child frames as
  PhysicalOffsetFrames on their bodies (``translation`` m, ``orientation``
  rad, body-fixed XYZ, as ``read_osim`` resolved them); its coordinates
  with ``range`` (2,) rad, ``default_value`` rad, ``clamped``, ``locked``;
* each muscle with its type, the five common Hill parameters, every other
  scalar property, flag and option ``read_osim`` read, its GeometryPath
  (PathPoints on their bodies, PathWraps with ``wrap_object``, ``method``,
  ``range``).

An ``OsimModel`` from ``imported.read_imported`` has no joints (its tree is its
URDF's): pass that URDF's Pinocchio model as ``model`` and the joints are
rebuilt from it (``joints_from_pinocchio``): each revolute joint, named after
its coordinate, a CustomJoint turning about the joint's axis (rotation1; the
other five axes constant zero) from the joint's placement in its parent link;
each fixed joint a WeldJoint of its name; each link that is no body of the
model (the massless link between two rotations of one OpenSim joint, or before
a child offset frame) a massless body. The mass matrix, gravity torque and
muscle paths are those of the original model; the joints are not the
original's (a PinJoint with offset frames becomes a CustomJoint, a massless
body and a weld).

Not written: ``other_forces`` (read by name only), geometry and appearance
(never read), a muscle's nested (non-scalar) properties.
"""

from __future__ import annotations

import dataclasses
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._files import check_output, staged
from .._xml_text import num as _num
from .._xml_text import object_set as _objects
from .._xml_text import sub as _sub
from .._xml_text import vec as _vec
from ..errors import ModelError
from ._xml import xyz_from_rotation
from .records import (
    GROUND,
    OsimBody,
    OsimFrame,
    OsimJoint,
    OsimModel,
    OsimTransformAxis,
    frozen_array,
)

#: OpenSim document version written (what OpenSim 4.6 writes).
DOCUMENT_VERSION = "40600"
_HILL_FIELDS = ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length",
                "pennation_angle_at_optimal", "max_contraction_velocity")


# ------------------------------------------------------------------ XML helpers




def _flag(b: bool) -> str:
    return "true" if b else "false"






def _socket(body: str) -> str:
    return "/ground" if body == GROUND else f"/bodyset/{body}"


# ------------------------------------------------------------------ the document
def osim_model_text(osim: OsimModel, model: pin.Model | None = None) -> str:
    """The .osim document (str) of ``osim`` (see the module doc).

    Args:
        osim: from ``read_osim``, or from ``read_imported`` (no joints: then
            ``model`` is needed).
        model: the Pinocchio model whose joints replace the missing ones
            (``read_imported``'s first element); ignored when ``osim`` has joints.

    Raises:
        TypeError: ``osim`` is not an ``OsimModel``, ``model`` not a
            ``pinocchio.Model``.
        ModelError: naming the model's file and the element: a model without
            joints and no ``model``, a wrap object or path point on a body the
            model does not have, a muscle property that would hide another
            element, a PinJoint without its one coordinate.
    """
    if not isinstance(osim, OsimModel):
        raise TypeError(f"osim must be an OsimModel (from read_osim or read_imported), "
                        f"got {type(osim).__name__}")
    if not osim.joints and osim.bodies:
        if model is None:
            raise ModelError(f"{osim.path}: the model has no joints (an imported model: "
                             "its tree is its URDF's); pass the Pinocchio model of that URDF "
                             "(read_imported's first element) as model")
        osim = joints_from_pinocchio(osim, model)
    _check(osim)

    doc = ET.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    root = _sub(doc, "Model", name=osim.name)
    ground = _sub(root, "Ground", name=GROUND)
    _sub(root, "gravity", _vec(osim.gravity))
    _sub(root, "credits", osim.credits)
    _sub(root, "length_units", "meters")
    _sub(root, "force_units", "N")

    wrap_sets = {GROUND: _objects(ground, "WrapObjectSet", "wrapobjectset")}
    bodies = _objects(root, "BodySet", "bodyset")
    for b in osim.bodies:
        body = _sub(bodies, "Body", name=b.name)
        _sub(body, "mass", _num(b.mass))
        _sub(body, "mass_center", _vec(b.mass_center))
        _sub(body, "inertia", _vec(b.inertia))
        wrap_sets[b.name] = _objects(body, "WrapObjectSet", "wrapobjectset")
    for w in osim.wrap_objects:
        _wrap_object(wrap_sets[w.body], w)

    coordinates = {c.name: c for c in osim.coordinates}
    joints = _objects(root, "JointSet", "jointset")
    for j in osim.joints:
        _joint(joints, j, coordinates)

    forces = _objects(root, "ForceSet", "forceset")
    for m in osim.muscles:
        _muscle(forces, m)

    ET.indent(doc, space="\t")
    comment = (f"Written by biarticular (write_osim) from {osim.path}: bodies, joints, "
               "coordinates, muscles and wrap objects as read_osim read them.")
    return ('<?xml version="1.0" encoding="UTF-8" ?>\n'
            f"<!-- {comment.replace('--', '- -')} -->\n"
            + ET.tostring(doc, encoding="unicode") + "\n")


def _check(osim: OsimModel) -> None:
    """Refuse, naming the element, what the document could not hold as read."""
    holders = {GROUND} | {b.name for b in osim.bodies}
    for w in osim.wrap_objects:
        if w.body not in holders:
            raise ModelError(f"{osim.path}: wrap object {w.name!r}: body {w.body!r} is not a "
                             "body of the model")
        if w.type not in ("WrapCylinder", "WrapEllipsoid"):
            raise ModelError(f"{osim.path}: wrap object {w.name!r}: type {w.type!r} cannot be "
                             "written (WrapCylinder, WrapEllipsoid)")
    for j in osim.joints:
        if j.type == "PinJoint" and len(j.coordinates) != 1:
            raise ModelError(f"{osim.path}: <PinJoint name={j.name!r}>: {len(j.coordinates)} "
                             "coordinates, a PinJoint has one")
        for f in (j.parent, j.child):
            if f.body not in holders:
                raise ModelError(f"{osim.path}: joint {j.name!r}: frame {f.name!r} is on "
                                 f"{f.body!r}, not a body of the model")
    reserved = set(_HILL_FIELDS) | {"GeometryPath"}
    for m in osim.muscles:
        for p in m.path_points:
            if p.body not in holders:
                raise ModelError(f"{osim.path}: muscle {m.name!r}: path point {p.name!r} is on "
                                 f"{p.body!r}, not a body of the model")
        for group in (m.properties, m.flags, m.options):
            for key in group:
                if key in reserved:
                    raise ModelError(f"{osim.path}: muscle {m.name!r}: property {key!r} would "
                                     "be written twice")


def _wrap_object(objects: ET.Element, w) -> None:
    e = _sub(objects, w.type, name=w.name)
    _sub(e, "active", _flag(w.active))
    _sub(e, "xyz_body_rotation", _vec(w.xyz_body_rotation))
    _sub(e, "translation", _vec(w.translation))
    _sub(e, "quadrant", w.quadrant)
    if w.type == "WrapCylinder":
        _sub(e, "radius", _num(w.radius))
        _sub(e, "length", _num(w.length))
    else:
        _sub(e, "dimensions", _vec(w.dimensions))


def _joint(joints: ET.Element, j: OsimJoint, coordinates: dict) -> None:
    e = _sub(joints, j.type, name=j.name)
    parent_name = j.parent.name if j.parent.name != j.parent.body else f"{j.parent.body}_offset"
    child_name = j.child.name if j.child.name != j.child.body else f"{j.child.body}_offset"
    if child_name == parent_name:
        child_name = f"{child_name}_child"
    _sub(e, "socket_parent_frame", parent_name)
    _sub(e, "socket_child_frame", child_name)
    coords = _sub(e, "coordinates")
    for name in j.coordinates:
        c = coordinates[name]
        ce = _sub(coords, "Coordinate", name=c.name)
        _sub(ce, "default_value", _num(c.default_value))
        _sub(ce, "default_speed_value", "0")
        _sub(ce, "range", _vec(c.range))
        _sub(ce, "clamped", _flag(c.clamped))
        _sub(ce, "locked", _flag(c.locked))
    frames = _sub(e, "frames")
    for name, f in ((parent_name, j.parent), (child_name, j.child)):
        fe = _sub(frames, "PhysicalOffsetFrame", name=name)
        _sub(fe, "socket_parent", _socket(f.body))
        _sub(fe, "translation", _vec(f.translation))
        _sub(fe, "orientation", _vec(f.orientation))
    if j.type != "CustomJoint":
        return
    st = _sub(e, "SpatialTransform")
    for a in j.spatial_transform:
        ta = _sub(st, "TransformAxis", name=a.name)
        _sub(ta, "coordinates", a.coordinate or "")
        _sub(ta, "axis", _vec(a.axis))
        if a.coordinate is not None:
            lf = _sub(ta, "LinearFunction", name="function")
            _sub(lf, "coefficients", "1 0")
        else:
            const = _sub(ta, "Constant", name="function")
            _sub(const, "value", _num(a.value))


def _muscle(forces: ET.Element, m) -> None:
    e = _sub(forces, m.type, name=m.name)
    for key, value in m.flags.items():
        _sub(e, key, _flag(value))
    path = _sub(e, "GeometryPath", name="path")
    points = _objects(path, "PathPointSet", "pathpointset")
    for p in m.path_points:
        pe = _sub(points, "PathPoint", name=p.name)
        _sub(pe, "socket_parent_frame", _socket(p.body))
        _sub(pe, "location", _vec(p.location))
    wraps = _objects(path, "PathWrapSet", "pathwrapset")
    for w in m.path_wraps:
        we = _sub(wraps, "PathWrap", name=w.name)
        _sub(we, "wrap_object", w.wrap_object)
        _sub(we, "method", w.method)
        _sub(we, "range", f"{int(w.range[0])} {int(w.range[1])}")
    for key in _HILL_FIELDS:
        _sub(e, key, _num(getattr(m, key)))
    for key, value in m.properties.items():
        _sub(e, key, _num(value))
    for key, value in m.options.items():
        _sub(e, key, value)


# ------------------------------------------------------------------ imported models
def joints_from_pinocchio(osim: OsimModel, model: pin.Model) -> OsimModel:
    """``osim`` with the joints (and massless link bodies) of the Pinocchio model
    ``model`` built from its URDF (``read_imported``), as the module doc says.

    Each link (a BODY frame) placed by a revolute joint gets a CustomJoint named
    after the joint (its coordinate), its parent frame the joint's placement
    X_PJ = X_JP^-1 X_J (in the parent link, translation m, XYZ angles rad), its
    child frame the link's own; a link placed by a fixed joint F gets a
    WeldJoint named F with its parent frame X_PL. Coordinates keep their order
    and values, their ``joint`` the new joint's name.

    Raises:
        TypeError: ``model`` is not a ``pinocchio.Model``.
        ModelError: naming the file: a joint other than a revolute one, a joint
            that is not a coordinate of ``osim``.
    """
    if not isinstance(model, pin.Model):
        raise TypeError(f"model must be a pinocchio.Model, got {type(model).__name__}")
    frames = list(model.frames)
    coordinates = {c.name: c for c in osim.coordinates}
    bodies = {b.name: b for b in osim.bodies}
    joints, new_bodies = [], []
    for f in frames:
        if f.type != pin.FrameType.BODY or f.name == GROUND:
            continue
        via = frames[f.parentFrame]
        parent_link = frames[via.parentFrame]
        if parent_link.type != pin.FrameType.BODY:
            raise ModelError(f"{osim.path}: link {f.name!r}: its joint {via.name!r} does not "
                             "hang from a link of the URDF")
        # X_PL: the link in its parent link (both placements in their joints' frames)
        if via.type == pin.FrameType.JOINT:
            jid = via.parentJoint
            jm = model.joints[jid]
            if via.name not in coordinates:
                raise ModelError(f"{osim.path}: URDF joint {via.name!r} is not a coordinate "
                                 f"of the model (coordinates: {list(coordinates)})")
            axis = _revolute_axis(osim, via.name, jm)
            x_pj = parent_link.placement.inverse() * model.jointPlacements[jid]
            st = _custom_axes(axis, via.name)
            kind, coords = "CustomJoint", (via.name,)
        else:
            x_pj = parent_link.placement.inverse() * f.placement
            st, kind, coords = (), "WeldJoint", ()
        parent = OsimFrame(f"{parent_link.name}_offset", parent_link.name,
                           frozen_array(x_pj.translation, (3,)),
                           frozen_array(xyz_from_rotation(x_pj.rotation), (3,)))
        child = OsimFrame(f"{f.name}_offset", f.name, frozen_array(np.zeros(3), (3,)),
                          frozen_array(np.zeros(3), (3,)))
        joints.append(OsimJoint(via.name, kind, parent, child, coords, st))
        if f.name not in bodies:
            zero = frozen_array(np.zeros(3), (3,))
            new_bodies.append(OsimBody(f.name, 0.0, zero, frozen_array(np.zeros(6), (6,))))
    used = {c for j in joints for c in j.coordinates}
    missing = [c for c in coordinates if c not in used]
    if missing:
        raise ModelError(f"{osim.path}: coordinates {missing} are no joint of the URDF")
    coords = tuple(dataclasses.replace(c, joint=c.name) for c in osim.coordinates)
    return dataclasses.replace(osim, bodies=osim.bodies + tuple(new_bodies),
                               joints=tuple(joints), coordinates=coords)


def _revolute_axis(osim: OsimModel, name: str, jm) -> np.ndarray:
    kind = jm.shortname()
    aligned = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
    if kind in aligned:
        return np.eye(3)[aligned[kind]]
    if kind == "JointModelRevoluteUnaligned":
        return np.asarray(jm.extract().axis, dtype=float)
    raise ModelError(f"{osim.path}: URDF joint {name!r} is a {kind}: only revolute joints "
                     "can be written as OpenSim joints")


def _custom_axes(axis: np.ndarray, coordinate: str) -> tuple[OsimTransformAxis, ...]:
    """rotation1 about ``axis`` (3,) carrying ``coordinate``; rotation2/3 about two unit
    axes completing it to an orthonormal basis and translations x, y, z, all constant 0."""
    a = axis / np.linalg.norm(axis)
    e = np.eye(3)[int(np.argmin(np.abs(a)))]
    b = np.cross(a, e)
    b /= np.linalg.norm(b)
    c = np.cross(a, b)
    rows = [("rotation1", "rotation", a, coordinate), ("rotation2", "rotation", b, None),
            ("rotation3", "rotation", c, None)]
    rows += [(f"translation{k + 1}", "translation", np.eye(3)[k], None) for k in range(3)]
    return tuple(OsimTransformAxis(n, kind, frozen_array(v, (3,)), co, 0.0)
                 for n, kind, v, co in rows)


# ------------------------------------------------------------------ the file
def write_osim(osim: OsimModel, path, overwrite: bool = False,
               model: pin.Model | None = None) -> Path:
    """Write ``osim`` to ``path`` (str or Path) as an .osim file; returns the path.

    The whole document is built first (``osim_model_text``: every refusal is
    raised before anything touches the disk), then written to a temporary
    file in the target's directory and moved over the target with
    ``os.replace`` (``_files.staged``): a failure leaves neither the target
    nor a temporary file. ``model`` as for ``osim_model_text``.

    Raises:
        TypeError: ``osim`` not an ``OsimModel``, ``path`` not a str or Path.
        ModelError: from ``osim_model_text``.
        FileExistsError: ``path`` exists and ``overwrite`` is False (named).
        IsADirectoryError, FileNotFoundError (its directory does not exist),
        NotADirectoryError, PermissionError / OSError: naming ``path``.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or a Path, got {type(path).__name__}")
    text = osim_model_text(osim, model)
    target = Path(path)
    directory = target.parent
    if directory.exists() and not directory.is_dir():
        raise NotADirectoryError(f"{target}: cannot write: {directory} is not a directory")
    if not directory.is_dir():
        raise FileNotFoundError(f"{target}: cannot write: directory {directory} does not exist")
    try:
        check_output(target, overwrite=overwrite, hint="pass overwrite=True")
        with staged(target, overwrite=overwrite) as (tmp,):
            tmp.write_text(text, encoding="utf-8")
    except (FileExistsError, IsADirectoryError):
        raise
    except OSError as exc:
        error = type(exc)(f"{target}: cannot write the OpenSim model: {exc}")
        error.errno = exc.errno
        raise error from exc
    return target
