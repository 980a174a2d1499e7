"""The XML side of ``read_osim``: numbers, flags and frames of an .osim element,
each refusal a ``ModelError`` naming the file, the element (type and name), the
field and the value.

Frames: OpenSim places a joint's frames, path points and wrap objects on
PhysicalOffsetFrames, each a pose (translation, body-fixed XYZ Euler angles)
in a parent frame, which may itself be an offset frame. ``Frames.resolve``
follows those to the body and returns the frame's pose in the body:
X_B,F = X_B,P1 X_P1,P2 ... X_Pn,F, with X = (R, p), x_B = R x_F + p.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import ModelError
from .records import GROUND, OsimFrame, frozen_array


def describe(element: ET.Element) -> str:
    """``<Tag name="...">``, how a message names an element."""
    name = element.get("name")
    return f"<{element.tag} name={name!r}>" if name is not None else f"<{element.tag}>"


class Where:
    """The file being read and the element reached: ``Where(path, element)``
    makes every message start with ``path: <Tag name=...>``."""

    def __init__(self, path: str, element: ET.Element, outer: Where | None = None):
        self.path = path
        self.element = element
        self.outer = outer

    def inner(self, element: ET.Element) -> Where:
        return Where(self.path, element, self)

    def __str__(self) -> str:
        chain = []
        w: Where | None = self
        while w is not None:
            chain.append(describe(w.element))
            w = w.outer
        return f"{self.path}: " + " in ".join(chain)

    def error(self, what: str) -> ModelError:
        return ModelError(f"{self}: {what}")

    # ------------------------------------------------------------ children
    def child(self, tag: str, required: bool = True) -> ET.Element | None:
        found = self.element.find(tag)
        if found is None and required:
            raise self.error(f"has no <{tag}>")
        return found

    def text(self, tag: str, default: str | None = None) -> str:
        found = self.child(tag, required=default is None)
        if found is None:
            return default
        return (found.text or "").strip()

    def numbers(self, tag: str, n: int, default=None) -> np.ndarray:
        """The ``n`` finite numbers of child ``<tag>``, as a read-only (n,) array."""
        found = self.child(tag, required=default is None)
        if found is None:
            return frozen_array(default, (n,))
        return parse_numbers(self, tag, found.text, n)

    def number(self, tag: str, default: float | None = None) -> float:
        return float(self.numbers(tag, 1, None if default is None else [default])[0])

    def flag(self, tag: str, default: bool) -> bool:
        found = self.child(tag, required=False)
        if found is None:
            return default
        return parse_flag(self, tag, found.text)


def parse_numbers(where: Where, tag: str, text: str | None, n: int) -> np.ndarray:
    words = (text or "").split()
    shown = f"<{tag}>{(text or '').strip()}</{tag}>"
    if len(words) != n:
        raise where.error(f"{shown} must be {n} number{'s' if n > 1 else ''}")
    try:
        values = [float(w) for w in words]
    except ValueError:
        raise where.error(f"{shown} is not numeric") from None
    if not all(math.isfinite(v) for v in values):
        raise where.error(f"{shown} is not finite")
    return frozen_array(values, (n,))


def parse_flag(where: Where, tag: str, text: str | None) -> bool:
    word = (text or "").strip().lower()
    if word not in ("true", "false"):
        raise where.error(f"<{tag}>{(text or '').strip()}</{tag}> must be true or false")
    return word == "true"


# ---------------------------------------------------------------- rotations
def euler_xyz(angles) -> np.ndarray:
    """R = Rx(a) Ry(b) Rz(c), (3, 3), of body-fixed XYZ Euler angles (3,) rad."""
    a, b, c = angles
    ca, sa = math.cos(a), math.sin(a)
    cb, sb = math.cos(b), math.sin(b)
    cc, sc = math.cos(c), math.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rx @ ry @ rz


def xyz_from_rotation(r: np.ndarray) -> np.ndarray:
    """The body-fixed XYZ Euler angles (3,) rad of a rotation matrix (3, 3)
    (inverse of ``euler_xyz``; b in [-pi/2, pi/2])."""
    b = math.asin(max(-1.0, min(1.0, r[0, 2])))
    a = math.atan2(-r[1, 2], r[2, 2])
    c = math.atan2(-r[0, 1], r[0, 0])
    return np.array([a, b, c])


# ---------------------------------------------------------------- frames
class Frames:
    """Resolves socket paths to frames fixed on bodies.

    ``bodies`` are the body names; ``joint_frames`` maps a joint's name to its
    ``<frames>`` (name -> PhysicalOffsetFrame element). A path is resolved
    relative to a joint (its own frames first), then absolutely:
    ``/ground``, ``/bodyset/B``, ``/jointset/J/F``, or a bare body name.
    """

    def __init__(self, path: str, bodies: set[str], joint_frames: dict[str, dict[str, ET.Element]]):
        self.path = path
        self.bodies = bodies
        self.joint_frames = joint_frames

    def resolve(self, where: Where, socket: str, joint: str | None = None,
                depth: int = 0) -> OsimFrame:
        parts = [p for p in socket.strip().split("/") if p not in ("", ".", "..")]
        local = self.joint_frames.get(joint, {}) if joint is not None else {}
        if depth > 20:
            raise where.error(f"frame {socket!r}: offset frames form a loop")
        if len(parts) == 1 and parts[0] in local:
            return self._offset(where, local[parts[0]], joint, depth)
        if parts in ([GROUND],):
            return _body_frame(GROUND)
        if len(parts) == 1 and parts[0] in self.bodies:
            return _body_frame(parts[0])
        if len(parts) == 2 and parts[0] == "bodyset" and parts[1] in self.bodies:
            return _body_frame(parts[1])
        if (len(parts) == 3 and parts[0] == "jointset"
                and parts[2] in self.joint_frames.get(parts[1], {})):
            return self._offset(where, self.joint_frames[parts[1]][parts[2]], parts[1], depth)
        raise where.error(
            f"frame {socket.strip()!r} is neither a body, ground, nor an offset frame of a joint"
        )

    def _offset(self, where: Where, element: ET.Element, joint: str | None,
                depth: int) -> OsimFrame:
        here = where.inner(element)
        if element.tag != "PhysicalOffsetFrame":
            raise here.error("only PhysicalOffsetFrame frames can be read")
        parent = self.resolve(here, here.text("socket_parent"), joint, depth + 1)
        t = here.numbers("translation", 3, [0.0, 0.0, 0.0])
        o = here.numbers("orientation", 3, [0.0, 0.0, 0.0])
        r_parent = euler_xyz(parent.orientation)
        translation = parent.translation + r_parent @ t
        # a body's own frame (no rotation) keeps the file's angles exactly
        orientation = (o if not parent.orientation.any()
                       else xyz_from_rotation(r_parent @ euler_xyz(o)))
        return OsimFrame(element.get("name", ""), parent.body,
                         frozen_array(translation, (3,)), frozen_array(orientation, (3,)))


def _body_frame(body: str) -> OsimFrame:
    return OsimFrame(body, body, frozen_array([0.0] * 3, (3,)), frozen_array([0.0] * 3, (3,)))
