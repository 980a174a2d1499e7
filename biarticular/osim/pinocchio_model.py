"""``osim_pinocchio_model``: the Pinocchio model of an ``OsimModel``.

OpenSim places a child body B on its parent P through the joint's parent
frame F (fixed on P) and child frame M (fixed on B):

    X_PB(q) = X_PF  X_FM(q)  X_BM^-1,

with X = (R, p) mapping x_child to x_parent = R x + p. For a CustomJoint,
Simbody's FunctionBased mobilizer (MobilizedBodyImpl.h,
``calcMobilizerTransformFromQ``) composes its SpatialTransform as

    R_FM = R(a1, f1) R(a2, f2) R(a3, f3),   p_FM = f4 a4 + f5 a5 + f6 a6,

R(a, f) the rotation by f rad about the unit axis a; the rotations are
body-fixed (a2 is about the frame left by the first rotation) and the
translation is in F, applied before the rotations: X_FM = (I, p_FM) (R_FM, 0).
Each f is a coordinate (identity function) or a constant (``read_osim``
refuses anything else), so the chain is built as: a Pinocchio revolute joint
for each rotation carrying a coordinate, about its axis, placed by the product
of everything constant since the previous joint; a constant rotation or
translation is folded into the next placement. A PinJoint is the rotation
about the common z axis of F and M (Simbody's MobilizedBody::Pin), read as
that SpatialTransform. A WeldJoint is X_FM = I: the child body is a
FIXED_JOINT frame on the parent's joint.

Each body's inertia (mass kg, mass centre m and inertia kg m^2 about the
mass centre in body axes, as OpenSim gives them) is appended to the joint it
moves with at the body's placement; every body gets a BODY frame named after
it, each weld a FIXED_JOINT frame named after the weld, and ground the frame
``"ground"`` on the universe. Joint names are the coordinate names in model
order, position limits the coordinate ranges, gravity the model's.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ._xml import euler_xyz
from .records import GROUND, OsimFrame, OsimModel


def frame_se3(frame: OsimFrame) -> pin.SE3:
    """X_BF (SE3) of a frame fixed on its body: R = Rx Ry Rz of its Euler angles."""
    return pin.SE3(euler_xyz(frame.orientation), np.asarray(frame.translation, dtype=float))


def body_inertia(mass: float, mass_center, inertia) -> pin.Inertia:
    """The Pinocchio inertia (in body axes at the body origin) of OpenSim's mass (kg),
    mass centre (3,) m and (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) (6,) kg m^2 about the mass centre."""
    xx, yy, zz, xy, xz, yz = (float(v) for v in inertia)
    i_c = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    return pin.Inertia(float(mass), np.asarray(mass_center, dtype=float), i_c)


def _revolute(axis: np.ndarray):
    """An aligned revolute joint when ``axis`` is +x, +y or +z exactly, else unaligned."""
    for k, joint in enumerate((pin.JointModelRX, pin.JointModelRY, pin.JointModelRZ)):
        if np.array_equal(axis, np.eye(3)[k]):
            return joint()
    return pin.JointModelRevoluteUnaligned(*(float(a) for a in axis))


def osim_pinocchio_model(osim: OsimModel) -> pin.Model:
    """The Pinocchio model of ``osim``: one revolute joint per coordinate (nq = nv =
    len(osim.coordinates)), joint i named ``osim.coordinates[i].name``.

    Raises ``ModelError`` naming the file and joint when a joint's parent body
    is never placed (a body not connected to ground) or the coordinates are
    not in an order Pinocchio can number (a child's before its parent's).
    """
    model = pin.Model()
    model.name = osim.name
    model.gravity = pin.Motion(np.asarray(osim.gravity, dtype=float), np.zeros(3))
    model.addFrame(pin.Frame(GROUND, 0, 0, pin.SE3.Identity(), pin.FrameType.FIXED_JOINT))
    # body -> (Pinocchio joint it moves with, X_JB its placement in that joint's frame)
    placed: dict[str, tuple[int, pin.SE3]] = {GROUND: (0, pin.SE3.Identity())}
    bodies = {b.name: b for b in osim.bodies}
    coordinates = {c.name: c for c in osim.coordinates}
    for joint in tree_order(osim):
        parent_id, x_jp = placed[joint.parent.body]
        current = x_jp * frame_se3(joint.parent)
        joint_id = parent_id
        if joint.spatial_transform:  # CustomJoint, PinJoint
            translation = sum(
                (a.value * a.axis for a in joint.spatial_transform if a.kind == "translation"),
                np.zeros(3),
            )
            current = current * pin.SE3(np.eye(3), translation)
            for a in joint.spatial_transform:
                if a.kind != "rotation":
                    continue
                if a.coordinate is None:
                    current = current * pin.SE3(pin.AngleAxis(a.value, a.axis).matrix(),
                                                np.zeros(3))
                    continue
                c = coordinates[a.coordinate]
                joint_id = model.addJoint(
                    joint_id, _revolute(np.asarray(a.axis)), current, c.name,
                    np.full(1, np.inf), np.full(1, np.inf),
                    np.array([c.range[0]]), np.array([c.range[1]]),
                )
                current = pin.SE3.Identity()
        x_jb = current * frame_se3(joint.child).inverse()
        placed[joint.child.body] = (joint_id, x_jb)
        if joint.type == "WeldJoint":
            model.addFrame(pin.Frame(joint.name, joint_id, 0, x_jb, pin.FrameType.FIXED_JOINT))
        body = bodies[joint.child.body]
        model.appendBodyToJoint(joint_id, body_inertia(body.mass, body.mass_center,
                                                       body.inertia), x_jb)
        model.addFrame(pin.Frame(body.name, joint_id, 0, x_jb, pin.FrameType.BODY))
    names = list(model.names)[1:]
    wanted = [c.name for c in osim.coordinates]
    if names != wanted:
        raise ModelError(f"{osim.path}: the coordinates {wanted} are not in tree order "
                         f"(parents first: {names}); Pinocchio numbers joints that way")
    return model


def tree_order(osim: OsimModel) -> list:
    """``osim.joints`` parents first: each joint after the one that places its parent body.

    The one walk of the tree that ``osim_pinocchio_model`` and the URDF writer
    make. Raises ``ModelError`` naming the file and the joint: a parent body not
    connected to ground, a child that is not a body of the BodySet or already
    has a joint (a closed loop), a body without a joint.
    """
    bodies = {b.name for b in osim.bodies}
    placed = {GROUND}
    remaining, order = list(osim.joints), []
    while remaining:
        ready = [j for j in remaining if j.parent.body in placed]
        if not ready:
            j = remaining[0]
            raise ModelError(f"{osim.path}: <{j.type} name={j.name!r}>: its parent body "
                             f"{j.parent.body!r} is not connected to ground")
        joint = ready[0]
        remaining.remove(joint)
        child = joint.child.body
        if child not in bodies:
            raise ModelError(f"{osim.path}: <{joint.type} name={joint.name!r}>: child "
                             f"{child!r} is not a body of the BodySet")
        if child in placed:
            raise ModelError(f"{osim.path}: <{joint.type} name={joint.name!r}>: body "
                             f"{child!r} already has a joint (a closed loop)")
        placed.add(child)
        order.append(joint)
    unplaced = [b.name for b in osim.bodies if b.name not in placed]
    if unplaced:
        raise ModelError(f"{osim.path}: bodies {unplaced} have no joint")
    return order
