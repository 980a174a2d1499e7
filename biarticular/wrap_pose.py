"""A wrap object's pose and active side, as OpenSim 4.6 defines them.

OpenSim places a wrap object (``WrapCylinder``, ``WrapEllipsoid``) in the
frame F of the body it is attached to by two properties
(``WrapObject::extendFinalizeFromProperties``):

* ``xyz_body_rotation`` (a, b, c), rad: a body-fixed X-Y-Z rotation,
  ``R = Rx(a) Ry(b) Rz(c)`` (SimTK ``Rotation::setRotationToBodyFixedXYZ``),
  whose columns are the wrap frame's axes expressed in F;
* ``translation`` t (m): the wrap frame's origin in F.

A point p_F (m) of the body frame is, in the wrap frame W,

    p_W = R^T (p_F - t)          (``Transform::shiftBaseStationToFrame``)

and a vector's gradient transforms back as dL/dp_F = R dL/dp_W (chain rule,
R orthogonal). Distances are the same in both frames, so a wrapped segment's
length can be computed entirely in W.

``quadrant`` restricts the wrap to one side: "+x", "-y", ... gives the axis
index (0, 1, 2) and the sign (+1, -1) of the wrap frame's half-space the path
must stay on; "all" (or OpenSim's default "Unassigned") gives sign 0, no
constraint. Spellings accepted are OpenSim's: "x", "+x", "X", "+X", "-x",
"-X", likewise for y and z, and "all", "All", "ALL".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._validation import as_array

#: OpenSim's quadrant spellings -> (axis index, sign); sign 0 means "all".
QUADRANTS: dict[str, tuple[int, int]] = {
    **{name: (0, -1) for name in ("-x", "-X")},
    **{name: (0, 1) for name in ("x", "+x", "X", "+X")},
    **{name: (1, -1) for name in ("-y", "-Y")},
    **{name: (1, 1) for name in ("y", "+y", "Y", "+Y")},
    **{name: (2, -1) for name in ("-z", "-Z")},
    **{name: (2, 1) for name in ("z", "+z", "Z", "+Z")},
    **{name: (0, 0) for name in ("all", "All", "ALL", "Unassigned")},
}


def parse_quadrant(quadrant: str) -> tuple[int, int]:
    """(axis index 0-2, sign -1 / 0 / +1) of an OpenSim ``quadrant`` string.

    Raises:
        ValueError: naming the value and the spellings OpenSim accepts.
    """
    if not isinstance(quadrant, str) or quadrant not in QUADRANTS:
        raise ValueError(
            f"quadrant must be one of OpenSim's spellings "
            f"({', '.join(sorted(QUADRANTS))}), got {quadrant!r}"
        )
    return QUADRANTS[quadrant]


def body_fixed_xyz(angles) -> np.ndarray:
    """R = Rx(a) Ry(b) Rz(c) (..., 3, 3) of body-fixed X-Y-Z angles (..., 3) in rad."""
    ang = as_array("xyz_body_rotation", angles, (3,))
    ca, cb, cc = np.cos(ang[..., 0]), np.cos(ang[..., 1]), np.cos(ang[..., 2])
    sa, sb, sc = np.sin(ang[..., 0]), np.sin(ang[..., 1]), np.sin(ang[..., 2])
    one, zero = np.ones_like(ca), np.zeros_like(ca)

    def rows(*entries):
        return np.stack([np.stack(r, axis=-1) for r in entries], axis=-2)

    rx = rows((one, zero, zero), (zero, ca, -sa), (zero, sa, ca))
    ry = rows((cb, zero, sb), (zero, one, zero), (-sb, zero, cb))
    rz = rows((cc, -sc, zero), (sc, cc, zero), (zero, zero, one))
    return rx @ ry @ rz


@dataclass(frozen=True)
class WrapPose:
    """A wrap frame W in a body frame F: rotation R (3, 3) (columns: W's axes in F)
    and origin t (3,) in m."""

    rotation: np.ndarray
    translation: np.ndarray

    @classmethod
    def from_opensim(cls, translation, xyz_body_rotation) -> WrapPose:
        """The pose of OpenSim's ``translation`` (3,) m and ``xyz_body_rotation`` (3,) rad."""
        t = as_array("translation", translation, (3,))
        if t.shape != (3,):
            raise ValueError(f"translation must have shape (3,), got shape {t.shape}")
        r = body_fixed_xyz(xyz_body_rotation)
        if r.shape != (3, 3):
            raise ValueError(f"xyz_body_rotation must have shape (3,), got shape {r.shape[:-1]}")
        return cls(rotation=r, translation=t)

    def to_wrap(self, points) -> np.ndarray:
        """p_W = R^T (p_F - t): body-frame points (..., 3) m -> wrap frame (..., 3)."""
        p = as_array("points", points, (3,))
        return (p - self.translation) @ self.rotation

    def to_body(self, points) -> np.ndarray:
        """p_F = R p_W + t: wrap-frame points (..., 3) m -> body frame (..., 3)."""
        p = as_array("points", points, (3,))
        return p @ self.rotation.T + self.translation

    def gradient_to_body(self, gradient) -> np.ndarray:
        """dL/dp_F = R dL/dp_W for gradients (..., 3) taken in the wrap frame."""
        g = as_array("gradient", gradient, (3,))
        return g @ self.rotation.T
