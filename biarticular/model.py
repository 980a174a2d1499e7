"""The arm model: a planar two-link URDF loaded into Pinocchio.

``load_arm`` reads a URDF with Pinocchio, checks that it is a planar arm that
the closed-form dynamics of the paper describe (two parallel revolute joints in
a serial chain, centres of mass on the link lines) and extracts ``ArmParams``
from Pinocchio's model, never from hard-coded numbers.

Geometry of a general planar arm (docs/dynamics.md, "From a URDF to ArmParams"):

* ``n``: the shoulder axis in the world frame at q = 0; it is the normal of the
  plane of motion and fixes the sense of positive rotation.
* ``e1``: the unit vector from the shoulder to the elbow at q = 0, projected on
  the plane; ``e2 = n x e1``. Link 1 points along ``cos q1 e1 + sin q1 e2``.
* ``gravity_angle`` phi: the in-plane "up" direction is at angle ``pi/2 - phi``
  from ``e1``, so that G1 = g (m1 c1 + m2 d1) cos(q1 + phi) + ... . phi = 0 for
  the project's arm (q = 0 horizontal, positive angles flex upward).
* ``elbow_sign``: +1 when the elbow axis points along ``n``, -1 when it points
  against it (the relative elbow angle is then ``-q2``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from importlib import metadata, resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ModelError

_REVOLUTE = {
    "JointModelRX": np.array([1.0, 0.0, 0.0]),
    "JointModelRY": np.array([0.0, 1.0, 0.0]),
    "JointModelRZ": np.array([0.0, 0.0, 1.0]),
}
_CONTINUOUS = {
    "JointModelRUBX",
    "JointModelRUBY",
    "JointModelRUBZ",
    "JointModelRevoluteUnboundedUnaligned",
}

#: Geometric tolerance (m, or rad for directions) for "on the line" / "parallel".
GEOMETRY_TOL = 1e-9


@dataclass(frozen=True)
class ArmParams:
    """Physical parameters of a planar two-link arm (SI units, radians).

    Attributes:
        m1, m2: segment masses (kg).
        c1, c2: distance from the proximal joint to the segment's centre of
            mass, along the link line (m).
        d1, d2: segment lengths (m): shoulder to elbow, elbow to hand.
        I1, I2: moment of inertia about the centre of mass, about the flexion
            axis (kg m^2); for the project's arm the ISB I33 of Table 1.
        g: magnitude of gravity in the plane of motion (m/s^2); 0 for the
            horizontal-plane mode.
        gravity_angle: phi in G1 = g (m1 c1 + m2 d1) cos(q1 + phi) + g m2 c2
            cos(q1 + q2 + phi) (rad); 0 when q = 0 is horizontal and positive
            angles flex upward.
        elbow_sign: +1 if the elbow axis is parallel to the shoulder axis, -1
            if antiparallel.
    """

    m1: float
    m2: float
    c1: float
    c2: float
    d1: float
    d2: float
    I1: float
    I2: float
    g: float
    gravity_angle: float = 0.0
    elbow_sign: float = 1.0

    @property
    def J1(self) -> float:
        """Inertia of link 1 about the shoulder, m1 c1^2 + I1 (kg m^2).

        The paper prints m1 d1^2 + I1; the parallel-axis theorem and Pinocchio say c1
        (docs/equations.md#inertia-matrix).
        """
        return self.m1 * self.c1**2 + self.I1

    @property
    def J2(self) -> float:
        """Inertia of link 2 about the elbow, m2 c2^2 + I2 (kg m^2)."""
        return self.m2 * self.c2**2 + self.I2


@dataclass
class Arm:
    """A loaded arm: the Pinocchio model, its data and the extracted parameters.

    Attributes:
        model: ``pinocchio.Model`` (gravity zeroed when loaded with gravity=False).
        data: ``pinocchio.Data`` for ``model``.
        params: the ``ArmParams`` read from the model.
        urdf_path: the file the arm was loaded from.
        joint_names: (shoulder, elbow) joint names.
        link_names: (base, link 1, link 2) URDF link names, e.g.
            ("torso", "upper_arm", "forearm").
        hand_frame: name of the frame at the hand (d2 from the elbow), or None
            when the URDF has none (then d2 = 2 c2).
        q_min, q_max: (2,) joint limits in rad. A URDF whose limits are empty
            (lower == upper, as in example-robot-data's pendulums) gets
            -pi..pi and ``has_limits`` False.
        origin: (3,) shoulder position in the world (m).
        normal, e1, e2: (3,) the plane's basis in the world (see module doc).
    """

    model: pin.Model
    data: pin.Data
    params: ArmParams
    urdf_path: Path
    joint_names: tuple[str, str]
    link_names: tuple[str, str, str]
    hand_frame: str | None
    q_min: np.ndarray
    q_max: np.ndarray
    has_limits: bool
    origin: np.ndarray
    normal: np.ndarray
    e1: np.ndarray
    e2: np.ndarray

    @property
    def gravity(self) -> bool:
        """True when gravity acts in the plane of motion."""
        return self.params.g > 0.0

    def within_limits(self, q) -> np.ndarray:
        """Boolean (...,) mask: is each posture q (..., 2) inside the joint limits?"""
        q = np.asarray(q, dtype=float)
        return np.all((q >= self.q_min) & (q <= self.q_max), axis=-1)

    def to_plane(self, points) -> np.ndarray:
        """World points (..., 3) -> in-plane coordinates (..., 2) along (e1, e2), m."""
        p = np.asarray(points, dtype=float) - self.origin
        return np.stack([p @ self.e1, p @ self.e2], axis=-1)

    def from_plane(self, xy) -> np.ndarray:
        """In-plane coordinates (..., 2) along (e1, e2) -> world points (..., 3), m."""
        xy = np.asarray(xy, dtype=float)
        return self.origin + xy[..., :1] * self.e1 + xy[..., 1:2] * self.e2


def default_urdf() -> Path:
    """Path of the project's anthropometric arm URDF (shipped with the package)."""
    return data_file("arm.urdf")


def data_file(name: str) -> Path:
    """Path of a file in the project's ``urdf/`` data directory.

    After ``pip install .`` the directory is the package ``biarticular.urdf``;
    in a source checkout it is ``urdf/`` beside the package.
    """
    try:
        candidate = Path(str(resources.files("biarticular.urdf").joinpath(name)))
        if candidate.is_file():
            return candidate
    except (ModuleNotFoundError, TypeError):
        pass
    candidate = Path(__file__).resolve().parent.parent / "urdf" / name
    if candidate.is_file():
        return candidate
    raise FileNotFoundError(
        f"biarticular data file {name!r} not found (looked in the package and urdf/)"
    )


def example_robot_urdf(relative: str) -> Path:
    """Locate a URDF of the installed ``example-robot-data`` package.

    Args:
        relative: path below its ``robots/`` directory, e.g.
            ``"double_pendulum_description/urdf/double_pendulum_simple.urdf"``.
    """
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError as exc:
        raise ModelError("example-robot-data is not installed") from exc
    for base in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(str(dist.locate_file(f"{base}/{relative}")))
        if path.is_file():
            return path
    raise ModelError(f"example-robot-data has no file robots/{relative}")


def load_arm(urdf: str | Path | None = None, *, gravity: bool = True) -> Arm:
    """Load a planar two-link arm from a URDF into Pinocchio.

    Args:
        urdf: path of the URDF; None for the project's arm (``urdf/arm.urdf``).
        gravity: True for gravity in the plane of motion (the paper's Fig. 4),
            False for the horizontal-plane mode (g = 0, in Pinocchio too).

    Returns:
        an ``Arm`` whose ``params`` come from Pinocchio's model.

    Raises:
        ModelError: naming the file and the problem: missing file, XML error,
            not exactly two actuated joints, a joint that is not revolute, a
            chain that is not serial, non-parallel axes, a centre of mass off
            the link line.
    """
    if urdf is not None and not isinstance(urdf, (str, Path)):
        raise TypeError(f"urdf must be a path (str or pathlib.Path) or None, got {urdf!r}")
    path = Path(urdf) if urdf is not None else default_urdf()
    if not path.is_file():
        raise ModelError(f"{path}: no such URDF file")
    try:
        ET.parse(path)
    except ET.ParseError as exc:
        raise ModelError(f"{path}: not valid XML: {exc}") from exc
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio cannot read this URDF: {exc}") from exc
    if not gravity:
        model.gravity.linear = np.zeros(3)

    names = [model.names[i] for i in range(1, model.njoints)]
    if model.njoints - 1 != 2:
        raise ModelError(
            f"{path}: needs exactly 2 actuated joints, found {model.njoints - 1}"
            + (f" ({', '.join(names)})" if names else "")
        )
    axes_local = []
    for jid in (1, 2):
        joint = model.joints[jid]
        kind = joint.shortname()
        name = model.names[jid]
        if kind in _REVOLUTE:
            axes_local.append(_REVOLUTE[kind])
        elif kind == "JointModelRevoluteUnaligned":
            axes_local.append(np.asarray(joint.extract().axis, dtype=float).ravel())
        elif kind in _CONTINUOUS:
            raise ModelError(
                f"{path}: joint {name!r} is continuous (unbounded); biarticular needs "
                "revolute joints with limits"
            )
        else:
            raise ModelError(f"{path}: joint {name!r} is not revolute (Pinocchio type {kind})")
    if model.parents[2] != 1:
        raise ModelError(
            f"{path}: joint {names[1]!r} is not a child of joint {names[0]!r}; "
            "the arm must be a serial chain"
        )

    data = model.createData()
    q0 = np.zeros(model.nq)
    pin.forwardKinematics(model, data, q0)
    o1, o2 = data.oMi[1], data.oMi[2]
    n = o1.rotation @ axes_local[0]
    n /= np.linalg.norm(n)
    a2 = o2.rotation @ axes_local[1]
    a2 /= np.linalg.norm(a2)
    misalignment = float(np.linalg.norm(np.cross(n, a2)))
    if misalignment > GEOMETRY_TOL:
        angle = math.degrees(math.asin(min(1.0, misalignment)))
        raise ModelError(
            f"{path}: the axes of joints {names[0]!r} and {names[1]!r} are not parallel "
            f"(angle {angle:.6g} deg); the arm must be planar"
        )
    elbow_sign = 1.0 if float(n @ a2) > 0 else -1.0

    def in_plane(vec: np.ndarray) -> np.ndarray:
        return vec - (vec @ n) * n

    link = in_plane(o2.translation - o1.translation)
    d1 = float(np.linalg.norm(link))
    if d1 <= GEOMETRY_TOL:
        raise ModelError(
            f"{path}: joint {names[1]!r} lies on the axis of joint {names[0]!r} (d1 = 0)"
        )
    e1 = link / d1
    e2 = np.cross(n, e1)

    def com_on_line(jid: int, joint_pos: np.ndarray) -> float:
        inertia = model.inertias[jid]
        com = data.oMi[jid].act(np.asarray(inertia.lever, dtype=float))
        r = in_plane(com - joint_pos)
        along = float(r @ e1)
        off = float(np.linalg.norm(r - along * e1))
        scale = max(1.0, abs(along))
        if inertia.mass > 0 and off > GEOMETRY_TOL * scale:
            raise ModelError(
                f"{path}: the centre of mass of the link moved by joint {model.names[jid]!r} "
                f"is {off:.3g} m off the link line (the line through the joints at q = 0, "
                "continued past the elbow for the second link: a forearm bent at q = 0 is not "
                "supported); the closed-form dynamics need it on the line"
            )
        return along

    c1 = com_on_line(1, o1.translation)
    c2 = com_on_line(2, o2.translation)

    def axial_inertia(jid: int, axis_local: np.ndarray) -> float:
        a = axis_local / np.linalg.norm(axis_local)
        return float(a @ np.asarray(model.inertias[jid].inertia) @ a)

    hand_frame, d2 = _find_hand(model, data, e1, o2.translation, in_plane)
    m2 = float(model.inertias[2].mass)
    if d2 is None:
        d2 = 2.0 * c2

    g_world = np.asarray(model.gravity.linear, dtype=float)
    g_plane = in_plane(g_world)
    g = float(np.linalg.norm(g_plane))
    if g <= 1e-12:
        g, phi = 0.0, 0.0
    else:
        up = -g_plane / g
        phi = math.atan2(float(up @ e1), float(up @ e2))

    params = ArmParams(
        m1=float(model.inertias[1].mass),
        m2=m2,
        c1=c1,
        c2=c2,
        d1=d1,
        d2=float(d2),
        I1=axial_inertia(1, axes_local[0]),
        I2=axial_inertia(2, axes_local[1]),
        g=g,
        gravity_angle=phi,
        elbow_sign=elbow_sign,
    )

    lo = np.asarray(model.lowerPositionLimit, dtype=float).copy()
    hi = np.asarray(model.upperPositionLimit, dtype=float).copy()
    has_limits = bool(
        np.all(hi - lo > 1e-12) and np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
    )
    if not has_limits:
        lo, hi = np.full(2, -math.pi), np.full(2, math.pi)

    return Arm(
        model=model,
        data=data,
        params=params,
        urdf_path=path.resolve(),
        joint_names=(names[0], names[1]),
        link_names=_link_names(model),
        hand_frame=hand_frame,
        q_min=lo,
        q_max=hi,
        has_limits=has_limits,
        origin=np.asarray(o1.translation, dtype=float).copy(),
        normal=n,
        e1=e1,
        e2=e2,
    )


def _link_names(model: pin.Model) -> tuple[str, str, str]:
    """URDF names of the base link and the links moved by joints 1 and 2."""
    found: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in found:
            found[frame.parentJoint] = frame.name
    return (found.get(0, "universe"), found.get(1, model.names[1]), found.get(2, model.names[2]))


def _find_hand(model, data, e1, elbow, in_plane):
    """The frame on link 2 farthest along the link line: (name, d2) or (None, None)."""
    pin.updateFramePlacements(model, data)
    best_name, best_d = None, None
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != 2 or frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            continue
        r = in_plane(np.asarray(data.oMf[fid].translation) - elbow)
        along = float(r @ e1)
        if np.linalg.norm(r - along * e1) > 1e-6 or along <= GEOMETRY_TOL:
            continue
        if best_d is None or along > best_d:
            best_name, best_d = frame.name, along
    return best_name, best_d
