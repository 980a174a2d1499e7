"""What ``read_osim`` reads from an OpenSim model file: frozen dataclasses.

Units are the file's own, which ``read_osim`` requires to be SI: metres,
kilograms, seconds, newtons, radians. Every vector is a read-only float64
``numpy`` array of the stated shape; every collection is a tuple in file order.

Frames. A joint's parent and child frames, a path point's frame and a wrap
object's pose are given relative to a *body* (or ``"ground"``): OpenSim's
PhysicalOffsetFrames are resolved by ``read_osim`` into the pose of the frame
in its body, ``translation`` (3,) m and ``orientation`` (3,) rad, the body-fixed
(intrinsic) X-Y-Z Euler angles of OpenSim, R = Rx(a) Ry(b) Rz(c).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

#: The name OpenSim gives the ground frame (the Pinocchio universe).
GROUND = "ground"


def frozen_array(values, shape: tuple[int, ...]) -> np.ndarray:
    """A read-only float64 copy of ``values`` with the given shape."""
    out = np.array(values, dtype=float).reshape(shape)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class OsimBody:
    """A rigid body: ``mass`` kg, ``mass_center`` (3,) m in body axes, and
    ``inertia`` (6,) kg m^2 = (Ixx, Iyy, Izz, Ixy, Ixz, Iyz) about the mass
    centre in body axes (OpenSim's order)."""

    name: str
    mass: float
    mass_center: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class OsimFrame:
    """A frame fixed on ``body`` (a body name or ``"ground"``): origin at
    ``translation`` (3,) m and axes rotated by the body-fixed XYZ Euler angles
    ``orientation`` (3,) rad, both in the body's frame. ``name`` is the frame's
    name in the file (the body's own name when it is the body frame)."""

    name: str
    body: str
    translation: np.ndarray
    orientation: np.ndarray


@dataclass(frozen=True)
class OsimTransformAxis:
    """One of the six axes of a CustomJoint's SpatialTransform.

    ``kind`` is ``"rotation"`` or ``"translation"``; ``axis`` (3,) the unit
    direction (in the joint's parent frame for the first rotation and the
    translations; each later rotation is about its axis in the frame left by
    the rotations before it). The displacement (rad or m) along the axis is
    ``coordinate``'s value when ``coordinate`` is a name (identity function),
    else the constant ``value``.
    """

    name: str
    kind: str
    axis: np.ndarray
    coordinate: str | None
    value: float


@dataclass(frozen=True)
class OsimJoint:
    """A joint: ``type`` ("CustomJoint", "PinJoint" or "WeldJoint"), the parent
    and child frames (on the parent and child bodies), its coordinates' names in
    order, and for a CustomJoint its six transform axes (rotation1-3,
    translation1-3); a PinJoint's are those of a rotation about z."""

    name: str
    type: str
    parent: OsimFrame
    child: OsimFrame
    coordinates: tuple[str, ...]
    spatial_transform: tuple[OsimTransformAxis, ...] = ()


@dataclass(frozen=True)
class OsimCoordinate:
    """A rotational coordinate of ``joint``: ``range`` (2,) rad (min, max),
    ``default_value`` rad, and OpenSim's ``clamped`` / ``locked`` flags."""

    name: str
    joint: str
    range: np.ndarray
    default_value: float
    clamped: bool
    locked: bool


@dataclass(frozen=True)
class OsimPathPoint:
    """A path point fixed on ``body`` at ``location`` (3,) m in the body's frame;
    ``frame`` is the socket_parent_frame as written in the file."""

    name: str
    frame: str
    body: str
    location: np.ndarray


@dataclass(frozen=True)
class OsimPathWrap:
    """A muscle's use of a wrap object: its name, the path-point index ``range``
    (2,) (1-based; -1 -1 is the whole path) and the wrapping ``method``."""

    name: str
    wrap_object: str
    range: tuple[int, int]
    method: str


@dataclass(frozen=True)
class OsimWrapObject:
    """A wrap surface fixed on ``body``: ``type`` "WrapCylinder" (``radius``,
    ``length`` m) or "WrapEllipsoid" (``dimensions`` (3,) m, the radii), placed at
    ``translation`` (3,) m with axes rotated by ``xyz_body_rotation`` (3,) rad
    (body-fixed XYZ Euler) in the body's frame; ``quadrant`` as written
    ("all", "x", "-y", ...); ``active``."""

    name: str
    type: str
    body: str
    translation: np.ndarray
    xyz_body_rotation: np.ndarray
    quadrant: str
    active: bool
    radius: float | None = None
    length: float | None = None
    dimensions: np.ndarray | None = None


@dataclass(frozen=True)
class OsimMuscle:
    """A muscle: ``type`` ("Thelen2003Muscle" or "DeGrooteFregly2016Muscle"),
    the five common Hill parameters (N, m, m, rad, optimal fibre lengths per s),
    its path points and path wraps in file order, and every other scalar
    property of the element: ``properties`` (numbers), ``flags`` (true/false)
    and ``options`` (other text), for the physiology stage."""

    name: str
    type: str
    max_isometric_force: float
    optimal_fiber_length: float
    tendon_slack_length: float
    pennation_angle_at_optimal: float
    max_contraction_velocity: float
    path_points: tuple[OsimPathPoint, ...]
    path_wraps: tuple[OsimPathWrap, ...]
    properties: dict[str, float] = field(default_factory=dict)
    flags: dict[str, bool] = field(default_factory=dict)
    options: dict[str, str] = field(default_factory=dict)

    def __post_init__(self):
        # frozen all the way down: the mappings are read-only views of copies
        for name in ("properties", "flags", "options"):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))


@dataclass(frozen=True)
class OsimModel:
    """An OpenSim model as ``read_osim`` read it from ``path``.

    ``gravity`` (3,) m/s^2 in ground; ``bodies``, ``joints``, ``coordinates``
    (model order: joints in file order, each joint's coordinates in order),
    ``muscles`` and ``wrap_objects`` as tuples; ``other_forces`` the names of
    force elements that are not muscles (read by name only: they act on
    neither the mass matrix nor the gravity torque).
    """

    path: str
    name: str
    credits: str
    gravity: np.ndarray
    bodies: tuple[OsimBody, ...]
    joints: tuple[OsimJoint, ...]
    coordinates: tuple[OsimCoordinate, ...]
    muscles: tuple[OsimMuscle, ...]
    wrap_objects: tuple[OsimWrapObject, ...]
    other_forces: tuple[str, ...] = ()

    def body(self, name: str) -> OsimBody:
        """The body called ``name``; ``ValueError`` naming it when there is none."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise ValueError(f"{self.path}: no body {name!r} (bodies: {[b.name for b in self.bodies]})")

    def muscle(self, name: str) -> OsimMuscle:
        """The muscle called ``name``; ``ValueError`` naming it when there is none."""
        for m in self.muscles:
            if m.name == name:
                return m
        raise ValueError(
            f"{self.path}: no muscle {name!r} (muscles: {[m.name for m in self.muscles]})"
        )
