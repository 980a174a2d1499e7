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
import numbers
from dataclasses import dataclass, fields
from importlib import metadata, resources
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .errors import ModelError
from .urdf_reader import read_urdf_model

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

    def __post_init__(self) -> None:
        """Every field a finite real number, physically possible.

        Raises:
            TypeError: a field that is not a real number (a bool is not one).
            ValueError: a field that is not finite, m1 or m2 <= 0, I1 or I2 < 0,
                d1 <= 0, d2 < 0, g < 0, or elbow_sign not +-1; naming the field.
        """
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise TypeError(f"ArmParams.{f.name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"ArmParams.{f.name} must be finite, got {value!r}")
        wrong = [
            (name, rule)
            for name, ok, rule in (
                ("m1", self.m1 > 0, "> 0 kg"),
                ("m2", self.m2 > 0, "> 0 kg"),
                ("I1", self.I1 >= 0, ">= 0 kg m^2"),
                ("I2", self.I2 >= 0, ">= 0 kg m^2"),
                ("d1", self.d1 > 0, "> 0 m"),
                ("d2", self.d2 >= 0, ">= 0 m"),
                ("g", self.g >= 0, ">= 0 m/s^2"),
                ("elbow_sign", self.elbow_sign in (1.0, -1.0), "+1 or -1"),
            )
            if not ok
        ]
        if wrong:
            name, rule = wrong[0]
            raise ValueError(f"ArmParams.{name} must be {rule}, got {getattr(self, name)!r}")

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
    if not isinstance(relative, str):
        raise TypeError(
            f"relative must be a path below robots/ (str), e.g. 'double_pendulum_description/"
            f"urdf/double_pendulum_simple.urdf', got {relative!r}"
        )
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
            a number that is not one (or not finite), a link that is not a
            rigid body (mass <= 0, an inertia that is not positive definite or
            breaks the triangle inequality), a zero joint axis, reversed joint
            limits, a model that Pinocchio built with another mass than the
            file's, not exactly two actuated joints, a joint that is not
            revolute, a chain that is not serial, non-parallel axes, a centre
            of mass off the link line; always with the link or joint and the
            value.
        TypeError: ``urdf`` is not a path, ``gravity`` not a bool.
    """
    if urdf is not None and not isinstance(urdf, (str, Path)):
        raise TypeError(f"urdf must be a path (str or pathlib.Path) or None, got {urdf!r}")
    if not isinstance(gravity, (bool, np.bool_)):
        # "no" or "false" (e.g. from a config file) would be truthy
        raise TypeError(f"gravity must be True or False (a bool), got {gravity!r}")
    path = Path(urdf) if urdf is not None else default_urdf()
    model = read_urdf_model(path, gravity)
    names, axes_local = _actuated_joints(model, path)

    # the plane, the link line and the centres of mass are read at q = 0
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(model.nq))
    plane = _plane_basis(data, axes_local, names, path)
    params, hand_frame = _arm_params(model, data, axes_local, plane, path)
    q_min, q_max, has_limits = _joint_limits(model)

    return Arm(
        model=model,
        data=data,
        params=params,
        urdf_path=path.resolve(),
        joint_names=names,
        link_names=_link_names(model),
        hand_frame=hand_frame,
        q_min=q_min,
        q_max=q_max,
        has_limits=has_limits,
        origin=np.asarray(data.oMi[1].translation, dtype=float).copy(),
        normal=plane.normal,
        e1=plane.e1,
        e2=plane.e2,
    )


class _PlaneBasis(NamedTuple):
    """The plane of motion read from the arm at q = 0 (see the module doc).

    Attributes:
        normal: (3,) unit shoulder axis in the world frame, the plane's normal.
        e1: (3,) unit vector from the shoulder to the elbow, in the plane.
        e2: (3,) ``normal x e1``.
        d1: shoulder-to-elbow distance in the plane (m), > 0.
        elbow_sign: +1.0 if the elbow axis points along ``normal``, -1.0 if against it.
    """

    normal: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    d1: float
    elbow_sign: float


def _actuated_joints(model: pin.Model, path: Path) -> tuple[tuple[str, str], list[np.ndarray]]:
    """The (shoulder, elbow) joint names and their (3,) axes in their own joint frames.

    Checks, in this order, that the model has exactly two actuated joints, that
    each is a bounded revolute joint and that the elbow is a child of the
    shoulder (a serial chain). Raises ``ModelError`` naming ``path`` and the joint.
    """
    names = [model.names[i] for i in range(1, model.njoints)]
    if model.njoints - 1 != 2:
        raise ModelError(
            f"{path}: needs exactly 2 actuated joints, found {model.njoints - 1}"
            + (f" ({', '.join(names)})" if names else "")
        )
    axes_local = [_revolute_axis(model, jid, path) for jid in (1, 2)]
    if model.parents[2] != 1:
        raise ModelError(
            f"{path}: joint {names[1]!r} is not a child of joint {names[0]!r}; "
            "the arm must be a serial chain"
        )
    return (names[0], names[1]), axes_local


def _revolute_axis(model: pin.Model, jid: int, path: Path) -> np.ndarray:
    """The (3,) rotation axis of joint ``jid`` in its joint frame (not normalised).

    Raises ``ModelError`` when the joint is continuous (unbounded) or not revolute.
    """
    joint = model.joints[jid]
    kind = joint.shortname()
    name = model.names[jid]
    if kind in _REVOLUTE:
        return _REVOLUTE[kind]
    if kind == "JointModelRevoluteUnaligned":
        axis = np.asarray(joint.extract().axis, dtype=float).ravel()
        if not (np.all(np.isfinite(axis)) and np.linalg.norm(axis) > 0.0):
            raise ModelError(f"{path}: joint {name!r} has no axis direction ({axis.tolist()})")
        return axis
    if kind in _CONTINUOUS:
        raise ModelError(
            f"{path}: joint {name!r} is continuous (unbounded); biarticular needs "
            "revolute joints with limits"
        )
    raise ModelError(f"{path}: joint {name!r} is not revolute (Pinocchio type {kind})")


def _in_plane(vec: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The projection ``vec - (vec . n) n`` of a (3,) world vector on the plane of motion."""
    return vec - (vec @ normal) * normal


def _plane_basis(
    data: pin.Data, axes_local: list[np.ndarray], names: tuple[str, str], path: Path
) -> _PlaneBasis:
    """The plane of motion from the joint placements ``data.oMi`` at q = 0.

    Checks that the two joint axes are parallel within ``GEOMETRY_TOL`` (|n x a2|,
    the sine of the angle between them) and that the elbow is off the shoulder
    axis (d1 > ``GEOMETRY_TOL`` m). Raises ``ModelError`` naming ``path`` and the joints.
    """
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

    link = _in_plane(o2.translation - o1.translation, n)
    d1 = float(np.linalg.norm(link))
    if d1 <= GEOMETRY_TOL:
        raise ModelError(
            f"{path}: joint {names[1]!r} lies on the axis of joint {names[0]!r} (d1 = 0)"
        )
    e1 = link / d1
    e2 = np.cross(n, e1)
    return _PlaneBasis(normal=n, e1=e1, e2=e2, d1=d1, elbow_sign=elbow_sign)


def _arm_params(
    model: pin.Model,
    data: pin.Data,
    axes_local: list[np.ndarray],
    plane: _PlaneBasis,
    path: Path,
) -> tuple[ArmParams, str | None]:
    """``ArmParams`` read from Pinocchio's inertias and gravity, and the hand frame's name.

    c1, c2 come from ``_com_along_link`` (which checks the centres of mass), d2
    from the hand frame (``2 c2`` without one), I1, I2 from ``_axial_inertia``,
    g and phi from ``_gravity_in_plane``. The hand frame name is None without one.
    """
    elbow = data.oMi[2].translation
    c1 = _com_along_link(model, data, 1, data.oMi[1].translation, plane, path)
    c2 = _com_along_link(model, data, 2, elbow, plane, path)
    hand_frame, d2 = _find_hand(model, data, plane.e1, elbow, plane.normal)
    if d2 is None:
        d2 = 2.0 * c2
    g, phi = _gravity_in_plane(model, plane)
    try:
        params = ArmParams(
            m1=float(model.inertias[1].mass),
            m2=float(model.inertias[2].mass),
            c1=c1,
            c2=c2,
            d1=plane.d1,
            d2=float(d2),
            I1=_axial_inertia(model, 1, axes_local[0]),
            I2=_axial_inertia(model, 2, axes_local[1]),
            g=g,
            gravity_angle=phi,
            elbow_sign=plane.elbow_sign,
        )
    except (TypeError, ValueError) as exc:  # what the checks above did not foresee
        raise ModelError(f"{path}: the arm read from it is not physical: {exc}") from exc
    return params, hand_frame


def _com_along_link(
    model: pin.Model,
    data: pin.Data,
    jid: int,
    joint_pos: np.ndarray,
    plane: _PlaneBasis,
    path: Path,
) -> float:
    """Distance (m) along ``e1`` from the joint at ``joint_pos`` (3,) to the link's centre of mass.

    Checks that a link with mass has its centre of mass on the link line: the
    in-plane offset from it must be at most ``GEOMETRY_TOL * max(1, |along|)`` m
    (an offset along the joint axis is fine). Raises ``ModelError`` with the offset.
    """
    inertia = model.inertias[jid]
    com = data.oMi[jid].act(np.asarray(inertia.lever, dtype=float))
    r = _in_plane(com - joint_pos, plane.normal)
    along = float(r @ plane.e1)
    off = float(np.linalg.norm(r - along * plane.e1))
    scale = max(1.0, abs(along))
    if inertia.mass > 0 and off > GEOMETRY_TOL * scale:
        raise ModelError(
            f"{path}: the centre of mass of the link moved by joint {model.names[jid]!r} "
            f"is {off:.3g} m off the link line (the line through the joints at q = 0, "
            "continued past the elbow for the second link: a forearm bent at q = 0 is not "
            "supported); the closed-form dynamics need it on the line"
        )
    return along


def _axial_inertia(model: pin.Model, jid: int, axis_local: np.ndarray) -> float:
    """Moment of inertia (kg m^2) of body ``jid`` about its centre of mass, about the joint axis.

    ``a^T I_c a`` with ``a`` the unit (3,) ``axis_local`` and ``I_c`` the (3, 3)
    rotational inertia at the centre of mass, both in the joint frame.
    """
    a = axis_local / np.linalg.norm(axis_local)
    return float(a @ np.asarray(model.inertias[jid].inertia) @ a)


def _gravity_in_plane(model: pin.Model, plane: _PlaneBasis) -> tuple[float, float]:
    """(g, phi): Pinocchio's gravity projected on the plane, in m/s^2 and rad.

    g is the magnitude of the in-plane gravity and phi the angle in
    G1 = g (m1 c1 + m2 d1) cos(q1 + phi) + ...: the in-plane "up" is
    ``sin(phi) e1 + cos(phi) e2``. Both are 0 when the in-plane gravity is at
    most 1e-12 m/s^2 (the horizontal-plane mode).
    """
    g_plane = _in_plane(np.asarray(model.gravity.linear, dtype=float), plane.normal)
    g = float(np.linalg.norm(g_plane))
    if g <= 1e-12:
        return 0.0, 0.0
    up = -g_plane / g
    return g, math.atan2(float(up @ plane.e1), float(up @ plane.e2))


def _joint_limits(model: pin.Model) -> tuple[np.ndarray, np.ndarray, bool]:
    """(q_min, q_max, has_limits): the (2,) joint limits in rad from the URDF.

    Empty limits (upper - lower <= 1e-12 rad, or not finite, as in
    example-robot-data's pendulums) become -pi..pi with ``has_limits`` False.
    """
    lo = np.asarray(model.lowerPositionLimit, dtype=float).copy()
    hi = np.asarray(model.upperPositionLimit, dtype=float).copy()
    has_limits = bool(
        np.all(hi - lo > 1e-12) and np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))
    )
    if not has_limits:
        lo, hi = np.full(2, -math.pi), np.full(2, math.pi)
    return lo, hi, has_limits


def _link_names(model: pin.Model) -> tuple[str, str, str]:
    """URDF names of the base link and the links moved by joints 1 and 2."""
    found: dict[int, str] = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in found:
            found[frame.parentJoint] = frame.name
    return (found.get(0, "universe"), found.get(1, model.names[1]), found.get(2, model.names[2]))


def _find_hand(model, data, e1, elbow, normal):
    """The frame on link 2 farthest along the link line: (name, d2) or (None, None).

    Candidates are the body and operational frames of link 2 whose in-plane
    offset from the line through ``elbow`` (3,) along ``e1`` (3,) is at most
    1e-6 m and that lie past the elbow; d2 is their distance along ``e1`` (m).
    """
    pin.updateFramePlacements(model, data)
    best_name, best_d = None, None
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != 2 or frame.type not in (pin.FrameType.BODY, pin.FrameType.OP_FRAME):
            continue
        r = _in_plane(np.asarray(data.oMf[fid].translation) - elbow, normal)
        along = float(r @ e1)
        if np.linalg.norm(r - along * e1) > 1e-6 or along <= GEOMETRY_TOL:
            continue
        if best_d is None or along > best_d:
            best_name, best_d = frame.name, along
    return best_name, best_d
