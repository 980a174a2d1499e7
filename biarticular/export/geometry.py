"""The arm and its muscles as an engine file needs them: bodies, joints, points, wraps.

Both exporters write the same description, read here from Pinocchio's model
and the ``MuscleSet``, never from numbers typed in (docs/export.md, "What maps
to what"):

* Each moving body's frame is Pinocchio's joint frame of the joint that moves
  it (for a URDF revolute joint, the child link's frame). The fixed base (the
  URDF's root link, ``arm.link_names[0]``) is the engine's world / ground frame,
  Pinocchio's universe frame.
* A body has its joint's placement ``M`` in the parent body's frame (4 x 4),
  its unit rotation axis in its own frame, its limits, and Pinocchio's
  inertia: mass (kg), centre of mass (m) and the 3 x 3 rotational inertia
  about the centre of mass (kg m^2), all in the body frame. Pinocchio has
  already merged fixed child links (the hand) into their parent.
* Each muscle point is expressed in the frame of the body it is attached to
  (``frame.placement * position``: a URDF link frame that is not its joint's
  frame is handled). Each wrap is a cylinder on the proximal body of its joint
  (the body the joint's parent side belongs to), centred on the joint axis in
  the plane of the points, its axis along the plane normal ``arm.normal``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..model import Arm
from ..muscle_file import PRESETS
from ..muscle_path import compile_path, plane_position
from ..muscles import MuscleSet


@dataclass(frozen=True)
class Body:
    """A moving body of the arm and the revolute joint that moves it.

    Attributes:
        name: the URDF link name (e.g. "upper_arm").
        parent: index of the parent body, 0 for the fixed base, 1 for body 1.
        joint: the joint's name (e.g. "shoulder").
        placement: (4, 4) homogeneous transform of this body's frame at q = 0
            in the parent body's frame (m).
        axis: (3,) unit rotation axis in this body's frame.
        q_min, q_max: joint limits (rad).
        mass: kg. com: (3,) centre of mass in this body's frame (m).
        inertia: (3, 3) rotational inertia about the centre of mass, body axes (kg m^2).
    """

    name: str
    parent: int
    joint: str
    placement: np.ndarray
    axis: np.ndarray
    q_min: float
    q_max: float
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Point:
    """A muscle path point: ``body`` 0 (fixed base), 1 or 2, ``position`` (3,) m in its frame."""

    body: int
    position: np.ndarray


@dataclass(frozen=True)
class Cylinder:
    """A wrap cylinder of one path segment, on the proximal body of its joint.

    Attributes:
        segment: the segment it wraps (point ``segment`` -> ``segment + 1``).
        joint: 0 shoulder, 1 elbow; the cylinder lies on body ``joint`` (0 the base).
        centre: (3,) on the joint axis, in the plane of the points, in that body's frame (m).
        axis: (3,) unit, the plane normal ``arm.normal`` in that body's frame.
        radius: m.
        sense: +1 / -1, our sweep sense in the (e1, e2) plane (``muscle_path.PathSegment``).
    """

    segment: int
    joint: int
    centre: np.ndarray
    axis: np.ndarray
    radius: float
    sense: float


@dataclass(frozen=True)
class Muscle:
    """One muscle as an engine needs it (SI units).

    Attributes:
        name: the muscle's name in the ``MuscleSet``.
        points: its path points, origin first.
        cylinders: its wraps, one per wrapped segment.
        f_max: N. l_opt: optimal fibre length (m). l_slack: tendon slack length (m).
        v_max: maximum contraction velocity (m/s). pennation: at l_opt (rad).
    """

    name: str
    points: tuple[Point, ...]
    cylinders: tuple[Cylinder, ...]
    f_max: float
    l_opt: float
    l_slack: float
    v_max: float
    pennation: float


@dataclass(frozen=True)
class ExportModel:
    """Everything an exporter writes.

    Attributes:
        name: model name (the URDF file's stem).
        base: the fixed base's link name (the engine's ground / world).
        gravity: (3,) m/s^2 in the base frame (zero in the horizontal-plane mode).
        bodies: the two moving bodies, shoulder's first.
        muscles: in the ``MuscleSet``'s order.
        arm, muscle_set: what it was read from (for the wrap-side search).
        sources: the files read (URDF, muscle file).
        preset: the preset name ("default", "paper") or "file".
    """

    name: str
    base: str
    gravity: np.ndarray
    bodies: tuple[Body, Body]
    muscles: tuple[Muscle, ...]
    arm: Arm
    muscle_set: MuscleSet
    sources: tuple[Path, ...]
    preset: str


def _homogeneous(m: pin.SE3) -> np.ndarray:
    out = np.eye(4)
    out[:3, :3] = np.asarray(m.rotation, dtype=float)
    out[:3, 3] = np.asarray(m.translation, dtype=float)
    return out


def preset_name(muscles: MuscleSet) -> str:
    """"default" / "paper" when ``muscles.source`` is a shipped preset file, else "file"."""
    from ..model import data_file

    for name, filename in PRESETS.items():
        try:
            if Path(muscles.source).resolve() == data_file(filename).resolve():
                return name
        except FileNotFoundError:
            continue
    return "file"


def describe(arm: Arm, muscles: MuscleSet) -> ExportModel:
    """Read the ``ExportModel`` of ``arm`` and ``muscles`` (see the module doc).

    Raises:
        ValueError: ``muscles`` was loaded on another arm.
    """
    if muscles.arm is not arm:
        raise ValueError(
            "muscles must be loaded on the arm being exported (muscles.arm is not arm)"
        )
    model = arm.model
    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.framesForwardKinematics(model, data, q0)
    bodies = []
    for jid in (1, 2):
        axis = _joint_axis(model, jid)
        inertia = model.inertias[jid]
        bodies.append(
            Body(
                name=arm.link_names[jid],
                parent=int(model.parents[jid]),
                joint=model.names[jid],
                placement=_homogeneous(model.jointPlacements[jid]),
                axis=axis,
                q_min=float(arm.q_min[jid - 1]),
                q_max=float(arm.q_max[jid - 1]),
                mass=float(inertia.mass),
                com=np.asarray(inertia.lever, dtype=float).copy(),
                inertia=np.asarray(inertia.inertia, dtype=float).copy(),
            )
        )
    out = []
    elbow0 = plane_position(arm, 2)
    for k, spec in enumerate(muscles.specs):
        path = compile_path(arm, spec, muscles.source, elbow0)
        points = []
        for p in spec.points:
            fid = model.getFrameId(p.body)
            frame = model.frames[fid]
            pos = frame.placement.act(np.asarray(p.position, dtype=float))
            points.append(Point(body=int(frame.parentJoint), position=np.asarray(pos, dtype=float)))
        cylinders = []
        for w in spec.wraps:
            seg = path.segs[w.segment]
            j = int(seg.wrap_joint)
            cylinders.append(
                Cylinder(
                    segment=w.segment,
                    joint=j,
                    centre=_in_body(arm, data, j, _joint_in_plane(arm, data, j + 1)),
                    axis=_direction_in_body(data, j, arm.normal),
                    radius=float(w.radius),
                    sense=float(seg.sense),
                )
            )
        out.append(
            Muscle(
                name=spec.name,
                points=tuple(points),
                cylinders=tuple(cylinders),
                f_max=float(muscles.f_max[k]),
                l_opt=float(muscles.optimal_fiber_length[k]),
                l_slack=float(muscles.tendon_slack_length[k]),
                v_max=float(muscles.max_contraction_velocity[k]),
                pennation=_pennation(muscles, k),
            )
        )
    return ExportModel(
        name=Path(arm.urdf_path).stem,
        base=arm.link_names[0],
        gravity=np.asarray(model.gravity.linear, dtype=float).copy(),
        bodies=(bodies[0], bodies[1]),
        muscles=tuple(out),
        arm=arm,
        muscle_set=muscles,
        sources=(Path(arm.urdf_path), Path(muscles.source).resolve()),
        preset=preset_name(muscles),
    )


def _pennation(muscles: MuscleSet, k: int) -> float:
    """Pennation angle at the optimal fibre length of muscle k (rad), 0 when the set has none."""
    alpha = getattr(muscles, "pennation_angle", None)
    if alpha is None:
        return 0.0
    return float(np.broadcast_to(np.asarray(alpha, dtype=float), (len(muscles.names),))[k])


def _joint_axis(model: pin.Model, jid: int) -> np.ndarray:
    """Unit (3,) rotation axis of revolute joint ``jid`` in its own frame."""
    joint = model.joints[jid]
    kind = joint.shortname()
    table = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}
    if kind in table:
        axis = np.zeros(3)
        axis[table[kind]] = 1.0
        return axis
    axis = np.asarray(joint.extract().axis, dtype=float).ravel()
    return axis / np.linalg.norm(axis)


def _joint_in_plane(arm: Arm, data: pin.Data, jid: int) -> np.ndarray:
    """World position (3,) at q = 0 of joint ``jid``'s axis where it meets the plane of motion."""
    p = np.asarray(data.oMi[jid].translation, dtype=float)
    return p - ((p - arm.origin) @ arm.normal) * arm.normal


def _in_body(arm: Arm, data: pin.Data, body: int, world: np.ndarray) -> np.ndarray:
    """A world point (3,) at q = 0 in the frame of body ``body`` (0 the base)."""
    if body == 0:
        return world.copy()
    return np.asarray(data.oMi[body].actInv(world), dtype=float)


def _direction_in_body(data: pin.Data, body: int, world: np.ndarray) -> np.ndarray:
    """A world direction (3,) at q = 0 in the axes of body ``body`` (0 the base)."""
    if body == 0:
        return np.asarray(world, dtype=float).copy()
    return np.asarray(data.oMi[body].rotation, dtype=float).T @ world


def direction_in_body(model: ExportModel, body: int, plane_dir: np.ndarray) -> np.ndarray:
    """An in-plane direction (2,) along (e1, e2) at q = 0 as a (3,) unit vector in body axes."""
    arm = model.arm
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    world = plane_dir[0] * arm.e1 + plane_dir[1] * arm.e2
    v = _direction_in_body(data, body, world)
    return v / np.linalg.norm(v)


def euler_xyz(rotation: np.ndarray) -> np.ndarray:
    """Body-fixed X-Y-Z angles (3,) rad with ``rotation = Rx(a) Ry(b) Rz(c)``.

    OpenSim's ``orientation`` and ``xyz_body_rotation`` convention; MuJoCo's
    ``euler`` with ``eulerseq="XYZ"``.
    """
    r = np.asarray(rotation, dtype=float)
    b = math.asin(max(-1.0, min(1.0, r[0, 2])))
    if abs(r[0, 2]) < 1.0 - 1e-12:
        a = math.atan2(-r[1, 2], r[2, 2])
        c = math.atan2(-r[0, 1], r[0, 0])
    else:  # gimbal lock: put the whole rotation about x
        a = math.atan2(r[2, 1], r[1, 1])
        c = 0.0
    return np.array([a, b, c])


def frame_with_z(z: np.ndarray, x_hint: np.ndarray | None = None) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit ``z``; first column along ``x_hint``.

    ``x_hint`` is made orthogonal to ``z``; without one (or one parallel to z)
    the axis of least |z| component is used.
    """
    z = np.asarray(z, dtype=float) / np.linalg.norm(z)
    x = None
    if x_hint is not None:
        x = np.asarray(x_hint, dtype=float) - (np.asarray(x_hint, dtype=float) @ z) * z
        if np.linalg.norm(x) < 1e-9:
            x = None
    if x is None:
        x = np.zeros(3)
        x[int(np.argmin(np.abs(z)))] = 1.0
        x = x - (x @ z) * z
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])
