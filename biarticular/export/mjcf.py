"""The arm and its muscles as a MuJoCo model file (MJCF .xml).

Written as XML (``xml.etree``), so exporting needs no MuJoCo installation;
the tests load the file in MuJoCo and compare it with ours (docs/export.md).
The mapping:

* bodies: nested ``body`` elements, each placed by its joint's placement
  (``pos``, ``quat``) in its parent, frame = Pinocchio's joint frame, with an
  ``inertial`` of Pinocchio's mass, centre of mass and ``fullinertia`` about
  the centre of mass. The URDF's fixed base is MuJoCo's world body.
  ``inertiafromgeom="false"``: the wrap cylinders add no mass.
* joints: a ``hinge`` at each body's origin about the joint axis, limited to
  the URDF's range; no damping, armature or friction (the URDF has none).
* gravity: ``option gravity`` = Pinocchio's gravity vector.
* muscles: one ``spatial`` tendon per muscle through ``site`` s at its points;
  a wrapped segment gets a ``cylinder`` geom (no contacts) on the proximal body
  of its joint, centred on the axis, and a ``sidesite`` on that body along the
  direction ``wrap_side.choose_direction`` finds for MuJoCo's side rule.
* actuators: one ``muscle`` per tendon with ``force`` = F_max and
  ``lengthrange`` / ``range`` chosen so that MuJoCo's L0 is our l_opt and its
  tendon length LT our l_s: ``range`` is the fibre's normalised length
  (L(q) - l_s) / l_opt over the joint range (a 61 x 61 grid) and
  ``lengthrange = l_s + range l_opt``. ``vmax`` = v_max / l_opt (L0/s);
  ``timeconst`` OpenSim's DeGrooteFregly2016Muscle defaults (0.015, 0.060) s.
  MuJoCo's own force-length-velocity curves replace De Groote's.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from .._xml_text import num as _num
from .._xml_text import vec as _vec
from ..errors import ModelError
from ..muscle_check import posture_grid
from .atomic import header_lines, write_atomically, xml_comment
from .engine_wraps import mujoco_side_length
from .geometry import ExportModel, direction_in_body, frame_with_z
from .osim import ACTIVATION_TIME_CONSTANT, DEACTIVATION_TIME_CONSTANT

#: The side site sits this many radii from the cylinder's axis (outside it: a
#: side site inside the cylinder switches MuJoCo to its "inside" wrap).
SIDE_SITE_RADII = 2.0
#: Half-length of a wrap cylinder geom, in radii (drawing only: MuJoCo's
#: wrapping treats the cylinder as infinite).
CYLINDER_HALF_LENGTH_RADII = 2.0
#: Largest wrap arc exported (rad): MuJoCo 4.1 takes the short way round a
#: cylinder where our path wraps more than half a turn (measured in
#: tests/test_export_mjcf.py), although its side-site rule as written in the
#: 3.x source (``engine_wraps.mujoco_side_length``) would follow it.
MAX_ARC = math.pi
#: Grid per joint for the tendon length range.
LENGTH_RANGE_GRID = 61






def quaternion_wxyz(rotation: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (3, 3), MuJoCo's order."""
    r = np.asarray(rotation, dtype=float)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def check_mjcf(model: ExportModel) -> None:
    """Refuse what a MuJoCo muscle cannot express, naming the muscle and why.

    Raises:
        ModelError: a pennation angle other than 0 (MuJoCo's muscle acts
            along its tendon: it has no pennation), F_max < 0.
    """
    for m in model.muscles:
        if m.pennation != 0.0:
            raise ModelError(
                f"muscle {m.name!r}: pennation {m.pennation} rad cannot be exported to MuJoCo: "
                "its muscle actuator pulls along the tendon and has no pennation angle"
            )
        if m.f_max < 0:
            raise ModelError(f"muscle {m.name!r}: F_max = {m.f_max} N is negative")


def _length_ranges(model: ExportModel) -> np.ndarray:
    """(muscles, 2) min and max path length over the joint range (m)."""
    arm = model.arm
    q1, q2 = posture_grid(LENGTH_RANGE_GRID, arm.q_min, arm.q_max)
    q = np.stack(np.meshgrid(q1, q2, indexing="ij"), axis=-1).reshape(-1, 2)
    lengths = model.muscle_set.lengths(q)
    return np.stack([lengths.min(axis=0), lengths.max(axis=0)], axis=-1)


def mjcf_text(model: ExportModel) -> str:
    """The MJCF document of ``model`` (see the module doc) as a string.

    Raises:
        ModelError: ``check_mjcf`` refuses a muscle, one of its wraps goes
            more than ``MAX_ARC`` round its cylinder, or no side direction
            reproduces it (``wrap_side.choose_direction``).
    """
    from .wrap_side import choose_direction

    check_mjcf(model)
    sides = {
        (k, c.segment): choose_direction(
            model, k, c, mujoco_side_length, "MuJoCo side site", max_arc=MAX_ARC
        )
        for k, m in enumerate(model.muscles)
        for c in m.cylinders
    }

    root = ET.Element("mujoco", model=model.name)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    ET.SubElement(root, "option", gravity=_vec(model.gravity))
    world = ET.SubElement(root, "worldbody")
    parents = {0: world}
    for i, b in enumerate(model.bodies, start=1):
        body = ET.SubElement(
            parents[b.parent], "body", name=b.name,
            pos=_vec(b.placement[:3, 3]), quat=_vec(quaternion_wxyz(b.placement[:3, :3])),
        )
        inertia = b.inertia
        ET.SubElement(
            body, "inertial", pos=_vec(b.com), mass=_num(b.mass),
            fullinertia=_vec([inertia[0, 0], inertia[1, 1], inertia[2, 2],
                              inertia[0, 1], inertia[0, 2], inertia[1, 2]]),
        )
        ET.SubElement(body, "joint", name=b.joint, type="hinge", pos="0 0 0",
                      axis=_vec(b.axis), range=_vec([b.q_min, b.q_max]), limited="true")
        parents[i] = body

    tendons = ET.SubElement(root, "tendon")
    actuators = ET.SubElement(root, "actuator")
    ranges = _length_ranges(model)
    for k, m in enumerate(model.muscles):
        for n, p in enumerate(m.points):
            ET.SubElement(parents[p.body], "site", name=f"{m.name}-P{n + 1}",
                          pos=_vec(p.position), size="0.004")
        spatial = ET.SubElement(tendons, "spatial", name=m.name, width="0.003")
        wraps = {c.segment: c for c in m.cylinders}
        for n in range(len(m.points)):
            ET.SubElement(spatial, "site", site=f"{m.name}-P{n + 1}")
            c = wraps.get(n)
            if c is None or n == len(m.points) - 1:
                continue
            gname = f"{m.name}_wrap{c.segment}"
            w_body = direction_in_body(model, c.joint, sides[(k, c.segment)])
            rotation = frame_with_z(c.axis, w_body)
            ET.SubElement(
                parents[c.joint], "geom", name=gname, type="cylinder",
                size=_vec([c.radius, CYLINDER_HALF_LENGTH_RADII * c.radius]),
                pos=_vec(c.centre), quat=_vec(quaternion_wxyz(rotation)),
                contype="0", conaffinity="0", group="1", rgba="0.2 0.6 0.9 0.3",
            )
            ET.SubElement(parents[c.joint], "site", name=f"{gname}_side",
                          pos=_vec(c.centre + SIDE_SITE_RADII * c.radius * w_body),
                          size="0.002")
            ET.SubElement(spatial, "geom", geom=gname, sidesite=f"{gname}_side")
        lo, hi = ranges[k]
        norm = ((lo - m.l_slack) / m.l_opt, (hi - m.l_slack) / m.l_opt)
        ET.SubElement(
            actuators, "muscle", name=m.name, tendon=m.name, force=_num(m.f_max),
            range=_vec(norm),
            lengthrange=_vec([m.l_slack + norm[0] * m.l_opt, m.l_slack + norm[1] * m.l_opt]),
            vmax=_num(m.v_max / m.l_opt),
            timeconst=_vec([ACTIVATION_TIME_CONSTANT, DEACTIVATION_TIME_CONSTANT]),
        )
    ET.indent(root, space="  ")
    return xml_comment(header_lines(model, "MuJoCo")) + ET.tostring(root, encoding="unicode") + "\n"


def write_mjcf(model: ExportModel, path: str | Path) -> Path:
    """Build the document first (every refusal raised before), then write it atomically."""
    return write_atomically(path, mjcf_text(model))
