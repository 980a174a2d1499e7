"""The muscles and wrap objects of an .osim file, for ``read_osim``.

A muscle (Thelen2003Muscle or DeGrooteFregly2016Muscle) is read with its five
common Hill parameters (N, m, m, rad, optimal fibre lengths per s), every
other scalar property (numbers, true/false flags, other text), its fixed
PathPoints (each location taken into its body's frame: x_B = R_BF x_F + p_BF
when the point's frame is an offset frame) and its PathWraps. A wrap object
(WrapCylinder or WrapEllipsoid) is read with its pose in its body. Anything
else (another muscle or wrap type, a MovingPathPoint or ConditionalPathPoint,
a value that is not a number) is a ``ModelError`` naming the file and element.
"""

from __future__ import annotations

from ..errors import ModelError
from ._xml import Frames, Where, euler_xyz, parse_flag, parse_numbers
from .records import OsimMuscle, OsimPathPoint, OsimPathWrap, OsimWrapObject, frozen_array

MUSCLE_TYPES = ("Thelen2003Muscle", "DeGrooteFregly2016Muscle")
WRAP_TYPES = ("WrapCylinder", "WrapEllipsoid")
#: The muscle parameters every muscle has, with OpenSim's default for those
#: it lets a file omit (None: required here).
_MUSCLE_FIELDS = {
    "max_isometric_force": None,
    "optimal_fiber_length": None,
    "tendon_slack_length": None,
    "pennation_angle_at_optimal": 0.0,
    "max_contraction_velocity": 10.0,
}


def wrap_object(w: Where, body: str) -> OsimWrapObject:
    """The wrap object element of ``w`` (on ``body``) as an ``OsimWrapObject``."""
    e = w.element
    if e.tag not in WRAP_TYPES:
        raise w.error(f"{e.tag} cannot be represented (wrap objects read: {', '.join(WRAP_TYPES)})")
    common = dict(
        name=e.get("name", ""), type=e.tag, body=body,
        translation=w.numbers("translation", 3, [0.0] * 3),
        xyz_body_rotation=w.numbers("xyz_body_rotation", 3, [0.0] * 3),
        quadrant=w.text("quadrant", default="all"), active=w.flag("active", True),
    )
    if e.tag == "WrapCylinder":
        return OsimWrapObject(**common, radius=w.number("radius"), length=w.number("length"))
    return OsimWrapObject(**common, dimensions=w.numbers("dimensions", 3))


def muscle(w: Where, frames: Frames) -> OsimMuscle:
    """The muscle element of ``w`` as an ``OsimMuscle``, its points resolved by ``frames``."""
    e = w.element
    if e.tag not in MUSCLE_TYPES:
        raise w.error(f"{e.tag} cannot be represented (muscles read: {', '.join(MUSCLE_TYPES)})")
    gp = w.inner(w.child("GeometryPath"))
    points = []
    for p in gp.element.findall("PathPointSet/objects/*"):
        pw = gp.inner(p)
        if p.tag != "PathPoint":
            raise pw.error(f"{p.tag} cannot be represented: only fixed PathPoints are read")
        frame = pw.text("socket_parent_frame")
        f = frames.resolve(pw, frame)
        # the point in its body: x_B = R_BF x_F + p_BF
        location = f.translation + euler_xyz(f.orientation) @ pw.numbers("location", 3)
        points.append(OsimPathPoint(p.get("name", ""), frame, f.body, frozen_array(location, (3,))))
    if len(points) < 2:
        raise gp.error(f"{len(points)} path point(s): a path needs at least two")
    wraps = []
    for pwrap in gp.element.findall("PathWrapSet/objects/*"):
        ww = gp.inner(pwrap)
        lo, hi = ww.numbers("range", 2, [-1.0, -1.0])
        if lo != int(lo) or hi != int(hi):
            raise ww.error(f"<range>{lo:g} {hi:g}</range> must be path point indices")
        wraps.append(OsimPathWrap(pwrap.get("name", ""), ww.text("wrap_object"),
                                  (int(lo), int(hi)), ww.text("method", default="hybrid")))
    fields = {k: w.number(k, d) for k, d in _MUSCLE_FIELDS.items()}
    properties, flags, options = {}, {}, {}
    for child in e:
        if child.tag in _MUSCLE_FIELDS or len(child) or child.tag == "GeometryPath":
            continue
        text = (child.text or "").strip()
        if text.lower() in ("true", "false"):
            flags[child.tag] = parse_flag(w, child.tag, text)
            continue
        try:
            properties[child.tag] = float(parse_numbers(w, child.tag, text, 1)[0])
        except ModelError:
            if _looks_numeric(text):
                raise
            options[child.tag] = text
    return OsimMuscle(e.get("name", ""), e.tag, **fields, path_points=tuple(points),
                      path_wraps=tuple(wraps), properties=properties, flags=flags,
                      options=options)


def _looks_numeric(text: str) -> bool:
    """A value meant as a number (starts like one) that failed to parse, e.g. "1.2.3"."""
    return bool(text) and (text[0].isdigit() or text[0] in "+-.")
