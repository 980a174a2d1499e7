"""The arm and its muscles as an OpenSim 4 model file (.osim).

Written as XML (``xml.etree``), so exporting needs no OpenSim installation;
the tests load the file in OpenSim 4.6 and compare it with ours
(docs/export.md). The mapping:

* bodies: one ``Body`` per moving link, its frame Pinocchio's joint frame,
  with Pinocchio's mass, centre of mass and inertia about the centre of mass
  (``Ixx Iyy Izz Ixy Ixz Iyz``). The URDF's fixed base is OpenSim's ground.
* joints: one ``PinJoint`` per joint. A pin turns about the z axis of its two
  offset frames, so both get the rotation ``A`` that takes z to the joint axis:
  the child frame ``A`` on the child body, the parent frame ``M A`` on the
  parent body (``M`` the joint placement). The coordinate, named as the joint,
  is then our joint angle, with the URDF's limits as its range.
* gravity: Pinocchio's gravity vector (zero in the horizontal-plane mode).
* muscles: one ``DeGrooteFregly2016Muscle`` per muscle, rigid tendon
  (``ignore_tendon_compliance``), F_max, l_opt, l_s, pennation at l_opt, and
  v_max in optimal fibre lengths per second (OpenSim's unit); its points are
  ``PathPoint`` s on their bodies (ground for the base).
* wraps: one ``WrapCylinder`` per wrap, on the proximal body of its joint,
  centred on the joint axis in the plane of the points, its z axis the plane
  normal, and its quadrant "+x" with the x axis along the direction that
  ``wrap_side.choose_direction`` finds for OpenSim's quadrant rule; the
  ``PathWrap`` range is the wrapped segment's two points.
* reserves (optional): one ``CoordinateActuator`` per joint.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._xml_text import num as _num
from .._xml_text import object_set as _objects
from .._xml_text import sub as _sub
from .._xml_text import vec as _vec
from ..errors import ModelError
from .atomic import header_lines, write_atomically, xml_comment
from .engine_wraps import opensim_quadrant_length
from .geometry import ExportModel, direction_in_body, euler_xyz, frame_with_z

#: OpenSim document version written (OpenSim 4.6).
DOCUMENT_VERSION = "40600"
#: DeGrooteFregly2016Muscle's own defaults, written out: our model has no
#: activation dynamics (docs/export.md, "What does not carry over").
ACTIVATION_TIME_CONSTANT = 0.015
DEACTIVATION_TIME_CONSTANT = 0.060
#: Cylinder length written, in radii (only the tangent points' axial position
#: is checked against it; ours are in the plane, at its middle).
CYLINDER_LENGTH_RADII = 10.0
#: Largest pennation angle OpenSim accepts is below pi / 2.
_MAX_PENNATION = math.pi / 2










def check_osim(model: ExportModel) -> None:
    """Refuse what a DeGrooteFregly2016Muscle cannot express, naming the muscle and why.

    Raises:
        ModelError: a pennation angle outside [0, pi/2) (OpenSim's bound).
    """
    for m in model.muscles:
        if not 0.0 <= m.pennation < _MAX_PENNATION:
            raise ModelError(
                f"muscle {m.name!r}: pennation {m.pennation} rad cannot be exported to OpenSim: "
                "DeGrooteFregly2016Muscle needs 0 <= pennation_angle_at_optimal < pi/2"
            )


def osim_text(model: ExportModel, *, reserves: float | None = None) -> str:
    """The .osim document of ``model`` (see the module doc) as a string.

    Args:
        model: from ``geometry.describe``.
        reserves: optimal force (N m) of one CoordinateActuator per joint, or None.

    Raises:
        ModelError: ``check_osim`` refuses a muscle, or no quadrant direction
            reproduces one of its wraps (``wrap_side.choose_direction``).
        ValueError: ``reserves`` not a positive finite number.
    """
    from .wrap_side import choose_direction

    if reserves is not None and not (math.isfinite(reserves) and reserves > 0):
        raise ValueError(f"reserves must be a positive optimal force in N m, got {reserves!r}")
    check_osim(model)
    # choose every quadrant first, so that a refused wrap raises before anything is built
    sides = {
        (k, c.segment): choose_direction(model, k, c, opensim_quadrant_length,
                                         "OpenSim WrapCylinder quadrant")
        for k, m in enumerate(model.muscles)
        for c in m.cylinders
    }

    doc = ET.Element("OpenSimDocument", Version=DOCUMENT_VERSION)
    root = _sub(doc, "Model", name=model.name)
    _sub(root, "gravity", _vec(model.gravity))
    frame_path = ["/ground"] + [f"/bodyset/{b.name}" for b in model.bodies]

    wrap_sets = {}
    bodies = _objects(root, "BodySet", "bodyset")
    for i, b in enumerate(model.bodies, start=1):
        body = _sub(bodies, "Body", name=b.name)
        wrap_sets[i] = _objects(body, "WrapObjectSet", "wrapobjectset")
        _sub(body, "mass", _num(b.mass))
        _sub(body, "mass_center", _vec(b.com))
        inertia = b.inertia
        _sub(body, "inertia", _vec([inertia[0, 0], inertia[1, 1], inertia[2, 2],
                                    inertia[0, 1], inertia[0, 2], inertia[1, 2]]))
    # a wrap on the base needs ground's WrapObjectSet
    ground_wraps = None

    joints = _objects(root, "JointSet", "jointset")
    for i, b in enumerate(model.bodies, start=1):
        a = frame_with_z(b.axis)
        pin_joint = _sub(joints, "PinJoint", name=b.joint)
        parent_name = "ground" if b.parent == 0 else model.bodies[b.parent - 1].name
        _sub(pin_joint, "socket_parent_frame", f"{parent_name}_offset")
        _sub(pin_joint, "socket_child_frame", f"{b.name}_offset")
        coords = _sub(pin_joint, "coordinates")
        coord = _sub(coords, "Coordinate", name=b.joint)
        _sub(coord, "default_value", "0")
        _sub(coord, "range", _vec([b.q_min, b.q_max]))
        frames = _sub(pin_joint, "frames")
        for name, parent, translation, rotation in (
            (f"{parent_name}_offset", frame_path[b.parent], b.placement[:3, 3],
             b.placement[:3, :3] @ a),
            (f"{b.name}_offset", frame_path[i], np.zeros(3), a),
        ):
            f = _sub(frames, "PhysicalOffsetFrame", name=name)
            _sub(f, "socket_parent", parent)
            _sub(f, "translation", _vec(translation))
            _sub(f, "orientation", _vec(euler_xyz(rotation)))

    forces = _objects(root, "ForceSet", "forceset")
    for k, m in enumerate(model.muscles):
        mus = _sub(forces, "DeGrooteFregly2016Muscle", name=m.name)
        _sub(mus, "min_control", "0")
        _sub(mus, "max_control", "1")
        path = _sub(mus, "GeometryPath", name="path")
        points = _objects(path, "PathPointSet", "pathpointset")
        for n, p in enumerate(m.points):
            pp = _sub(points, "PathPoint", name=f"{m.name}-P{n + 1}")
            _sub(pp, "socket_parent_frame", frame_path[p.body])
            _sub(pp, "location", _vec(p.position))
        wraps = _objects(path, "PathWrapSet", "pathwrapset")
        for c in m.cylinders:
            wname = f"{m.name}_wrap{c.segment}"
            w_body = direction_in_body(model, c.joint, sides[(k, c.segment)])
            rotation = np.column_stack([w_body, np.cross(c.axis, w_body), c.axis])
            if c.joint == 0:
                if ground_wraps is None:
                    ground_wraps = ET.Element("WrapObjectSet", name="wrapobjectset")
                    ground_objects = _sub(ground_wraps, "objects")
                    _sub(ground_wraps, "groups")
                target = ground_objects
            else:
                target = wrap_sets[c.joint]
            cyl = _sub(target, "WrapCylinder", name=wname)
            _sub(cyl, "xyz_body_rotation", _vec(euler_xyz(rotation)))
            _sub(cyl, "translation", _vec(c.centre))
            _sub(cyl, "quadrant", "+x")
            _sub(cyl, "radius", _num(c.radius))
            _sub(cyl, "length", _num(CYLINDER_LENGTH_RADII * c.radius))
            pw = _sub(wraps, "PathWrap", name=f"{wname}_pathwrap")
            _sub(pw, "wrap_object", wname)
            _sub(pw, "method", "hybrid")
            _sub(pw, "range", f"{c.segment + 1} {c.segment + 2}")
        _sub(mus, "max_isometric_force", _num(m.f_max))
        _sub(mus, "optimal_fiber_length", _num(m.l_opt))
        _sub(mus, "tendon_slack_length", _num(m.l_slack))
        _sub(mus, "pennation_angle_at_optimal", _num(m.pennation))
        _sub(mus, "max_contraction_velocity", _num(m.v_max / m.l_opt))
        _sub(mus, "ignore_tendon_compliance", "true")
        _sub(mus, "activation_time_constant", _num(ACTIVATION_TIME_CONSTANT))
        _sub(mus, "deactivation_time_constant", _num(DEACTIVATION_TIME_CONSTANT))
    if reserves is not None:
        for b in model.bodies:
            act = _sub(forces, "CoordinateActuator", name=f"reserve_{b.joint}")
            _sub(act, "coordinate", b.joint)
            _sub(act, "optimal_force", _num(reserves))

    if ground_wraps is not None:
        ground = ET.Element("Ground", name="ground")
        ground.append(ground_wraps)
        root.insert(0, ground)
    ET.indent(doc, space="\t")
    body = ET.tostring(doc, encoding="unicode")
    return (
        '<?xml version="1.0" encoding="UTF-8" ?>\n'
        + xml_comment(header_lines(model, "OpenSim"))
        + body
        + "\n"
    )


def write_osim(model: ExportModel, path: str | Path, *, reserves: float | None = None) -> Path:
    """Build the document first (every refusal raised before), then write it atomically."""
    return write_atomically(path, osim_text(model, reserves=reserves))
