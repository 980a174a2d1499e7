"""``osim_urdf_text``: an ``OsimModel``'s arm as a URDF with the same Pinocchio model.

The URDF is built by the same walk as ``pinocchio_model.osim_pinocchio_model``,
so that ``pin.buildModelFromXML`` of it has the same joints, in the same order,
with the same placements and inertias:

* the root link is ``ground`` (massless);
* each coordinate is a ``revolute`` joint named after it, child link = the
  joint's frame; its ``origin`` is the placement of that frame in the parent
  link, X = (R, p) with ``xyz`` = p m and ``rpy`` (roll, pitch, yaw) rad the
  fixed-axis angles URDF uses, R = Rz(yaw) Ry(pitch) Rx(roll); its ``axis`` the
  coordinate's unit axis (3,) in the joint frame (Pinocchio builds RX/RY/RZ
  when it is exactly x, y or z, else an unaligned revolute joint, as
  ``osim_pinocchio_model`` does); ``limit lower/upper`` the coordinate's range
  rad (``effort``/``velocity`` 0: urdfdom requires them, OpenSim has no such
  limits, and no dynamics reads them);
* a body is a link named after it, with its ``inertial``: mass kg, ``origin
  xyz`` the mass centre m (rpy 0) and the inertia kg m^2 about the mass centre
  in body axes (OpenSim's Ixx, Iyy, Izz, Ixy, Ixz, Iyz);
* where the body frame is not the last joint's frame (OpenSim's child offset
  frame M: X_JB = X_BM^-1), or for a WeldJoint, a ``fixed`` joint places the
  body's link: named ``<joint>`` for a weld (Pinocchio's FIXED_JOINT frame of
  that name, as ``osim_pinocchio_model`` adds), ``<joint>_child`` otherwise;
  Pinocchio appends the fixed link's inertia to the moving joint;
* a joint with several rotations (one CustomJoint carrying several
  coordinates) gets a massless link ``<joint>_<coordinate>`` after each
  rotation but the last.

Numbers are written with ``repr`` (the shortest text that reads back to the
same float). URDF has no gravity: the model's gravity is kept in the muscle
TOML (``muscle_toml``) and applied by ``imported.read_imported``.
"""

from __future__ import annotations

from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .pinocchio_model import frame_se3, tree_order
from .records import GROUND, OsimModel


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def _origin(x: pin.SE3) -> str:
    rpy = pin.rpy.matrixToRpy(x.rotation)
    return f'<origin xyz="{_numbers(x.translation)}" rpy="{_numbers(rpy)}"/>'


class _Writer:
    """The links and joints of the URDF, each name checked unique."""

    def __init__(self, osim: OsimModel):
        self.osim = osim
        self.lines: list[str] = []
        self.links: set[str] = set()
        self.joints: set[str] = set()

    def link(self, name: str, body=None) -> None:
        if name in self.links:
            raise ModelError(f"{self.osim.path}: URDF link name {name!r} would be used twice "
                             "(a body named like a joint's intermediate link)")
        self.links.add(name)
        if body is None:
            self.lines.append(f"  <link name={quoteattr(name)}/>")
            return
        xx, yy, zz, xy, xz, yz = (repr(float(v)) for v in body.inertia)
        self.lines += [
            f"  <link name={quoteattr(name)}>",
            "    <inertial>",
            f'      <origin xyz="{_numbers(body.mass_center)}" rpy="0.0 0.0 0.0"/>',
            f'      <mass value="{float(body.mass)!r}"/>',
            f'      <inertia ixx="{xx}" ixy="{xy}" ixz="{xz}" iyy="{yy}" iyz="{yz}" izz="{zz}"/>',
            "    </inertial>",
            "  </link>",
        ]

    def joint(self, name: str, kind: str, parent: str, child: str, x: pin.SE3,
              axis=None, limits=None) -> None:
        if name in self.joints:
            raise ModelError(f"{self.osim.path}: URDF joint name {name!r} would be used twice")
        self.joints.add(name)
        self.lines += [
            f"  <joint name={quoteattr(name)} type={quoteattr(kind)}>",
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(child)}/>",
            f"    {_origin(x)}",
        ]
        if axis is not None:
            self.lines.append(f'    <axis xyz="{_numbers(axis)}"/>')
            lo, hi = (repr(float(v)) for v in limits)
            self.lines.append(f'    <limit lower="{lo}" upper="{hi}" effort="0" velocity="0"/>')
        self.lines.append("  </joint>")


def osim_urdf_text(osim: OsimModel) -> str:
    """The URDF text (str) of ``osim``'s bodies, joints and coordinates.

    Its Pinocchio model has nq = nv = len(osim.coordinates), joint i named
    ``osim.coordinates[i].name``, a BODY frame per body, and the mass matrix,
    rnea and frame placements of ``osim_pinocchio_model(osim)`` (gravity apart:
    URDF has none). Raises ``ModelError`` naming the file for a body not
    connected to ground, a closed loop, or a link name used twice.
    """
    w = _Writer(osim)
    w.link(GROUND)
    bodies = {b.name: b for b in osim.bodies}
    coordinates = {c.name: c for c in osim.coordinates}
    # body -> (URDF link its placement is relative to, X_LB)
    placed: dict[str, tuple[str, pin.SE3]] = {GROUND: (GROUND, pin.SE3.Identity())}
    for joint in tree_order(osim):
        body = bodies[joint.child.body]
        link, x_lp = placed[joint.parent.body]
        current = x_lp * frame_se3(joint.parent)
        rotations = [a for a in joint.spatial_transform if a.kind == "rotation"]
        translation = sum((a.value * a.axis for a in joint.spatial_transform
                           if a.kind == "translation"), np.zeros(3))  # fmt: skip
        current = current * pin.SE3(np.eye(3), translation)
        moving = [a for a in rotations if a.coordinate is not None]
        for a in rotations:
            if a.coordinate is None:
                current = current * pin.SE3(pin.AngleAxis(a.value, a.axis).matrix(), np.zeros(3))
                continue
            c = coordinates[a.coordinate]
            last = a is moving[-1]
            x_jb = frame_se3(joint.child).inverse()
            # the body's link is the joint's child when the body frame is the joint frame
            body_here = last and x_jb.isIdentity(0.0) and not _after(rotations, a)
            child = body.name if body_here else f"{joint.name}_{c.name}"
            w.joint(c.name, "revolute", link, child, current, a.axis, c.range)
            if body_here:
                placed[body.name] = (child, pin.SE3.Identity())
            else:
                w.link(child)
            link, current = child, pin.SE3.Identity()
        if body.name not in placed:
            x_lb = current * frame_se3(joint.child).inverse()
            name = joint.name if joint.type == "WeldJoint" or not moving else f"{joint.name}_child"
            w.joint(name, "fixed", link, body.name, x_lb)
            placed[body.name] = (body.name, pin.SE3.Identity())
        w.link(body.name, body)
    head = ['<?xml version="1.0"?>',
            f"<!-- written by biarticular from {osim.path}; gravity is in the muscle TOML -->",
            f"<robot name={quoteattr(osim.name)}>"]
    return "\n".join(head + w.lines + ["</robot>", ""])


def _after(rotations, a) -> bool:
    """A constant rotation follows ``a`` (then the body is not at ``a``'s joint frame)."""
    k = next(i for i, r in enumerate(rotations) if r is a)
    return any(r.coordinate is None and r.value != 0.0 for r in rotations[k + 1:])
