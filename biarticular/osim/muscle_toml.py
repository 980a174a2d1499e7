"""The 3-D muscle TOML of an imported OpenSim model: what its URDF cannot hold.

``write_muscles_toml(osim, urdf=...) -> str`` and ``read_muscles_toml(path) ->
MusclesToml``. The file (``format = "biarticular-osim-muscles"``, ``version =
1``) holds, in SI units and radians:

* ``name``, ``credits``, ``source`` (the .osim read), ``urdf`` (the URDF file
  beside it, a name relative to the TOML's directory);
* ``gravity`` [gx, gy, gz] m/s^2 in ground (URDF has no gravity);
* ``bodies``: the body names in the model's order (their mass, mass centre and
  inertia are the URDF links of those names); ``other_forces``: the names of
  force elements that are not muscles;
* ``[[coordinates]]``: ``name``, ``joint``, ``range`` [min, max] rad (also the
  URDF joint limits, checked equal on loading), ``default_value`` rad,
  ``clamped``, ``locked``;
* ``[[wrap_objects]]``: ``name``, ``type`` (WrapCylinder / WrapEllipsoid),
  ``body``, ``translation`` [x, y, z] m and ``xyz_body_rotation`` [a, b, c] rad
  (body-fixed XYZ Euler) in the body, ``quadrant``, ``active``, and ``radius``,
  ``length`` m (cylinder) or ``dimensions`` [a, b, c] m (ellipsoid);
* ``[[muscles]]``: ``name``, ``type``, ``max_isometric_force`` N,
  ``optimal_fiber_length`` m, ``tendon_slack_length`` m,
  ``pennation_angle_at_optimal`` rad, ``max_contraction_velocity`` (optimal
  fibre lengths per s, OpenSim's unit), the tables ``properties`` (numbers),
  ``flags`` (booleans) and ``options`` (strings) of every other scalar property,
  ``[[muscles.path_points]]`` {``name``, ``frame``, ``body``, ``position``
  [x, y, z] m in the body's frame} and ``[[muscles.path_wraps]]`` {``name``,
  ``wrap_object``, ``range`` [first, last] (1-based point indices; -1 -1 the
  whole path), ``method``}.

Floats are written with ``repr`` (the shortest text that reads back to the same
float), so reading the file gives records equal to the .osim's. Every field is
checked on reading: a ``ModelError`` names the file, the muscle / wrap object /
coordinate, the field and its value.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import tomllib

from ..errors import ModelError
from .muscle_reader import MUSCLE_TYPES, WRAP_TYPES
from .records import (
    OsimCoordinate,
    OsimModel,
    OsimMuscle,
    OsimPathPoint,
    OsimPathWrap,
    OsimWrapObject,
    frozen_array,
)

FORMAT = "biarticular-osim-muscles"
VERSION = 1
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_TOP = {"format", "version", "name", "credits", "source", "urdf", "gravity", "bodies",
        "other_forces", "coordinates", "wrap_objects", "muscles"}
_COORDINATE = {"name", "joint", "range", "default_value", "clamped", "locked"}
_WRAP = {"name", "type", "body", "translation", "xyz_body_rotation", "quadrant", "active",
         "radius", "length", "dimensions"}
_HILL = ("max_isometric_force", "optimal_fiber_length", "tendon_slack_length",
         "pennation_angle_at_optimal", "max_contraction_velocity")
_MUSCLE = {"name", "type", *_HILL, "properties", "flags", "options", "path_points", "path_wraps"}


@dataclass(frozen=True)
class MusclesToml:
    """A muscle TOML as read: ``path``, the model ``name``, ``credits``, ``source``,
    ``urdf`` (Path, resolved against the TOML's directory), ``gravity`` (3,) m/s^2,
    ``bodies`` (names), ``other_forces``, ``coordinates``, ``wrap_objects`` and
    ``muscles`` (the ``records`` dataclasses, tuples in file order)."""

    path: Path
    name: str
    credits: str
    source: str
    urdf: Path
    gravity: np.ndarray
    bodies: tuple[str, ...]
    other_forces: tuple[str, ...]
    coordinates: tuple[OsimCoordinate, ...]
    wrap_objects: tuple[OsimWrapObject, ...]
    muscles: tuple[OsimMuscle, ...]


# --------------------------------------------------------------------------- writing


def _value(v) -> str:
    """A TOML value: str, bool, int, float (repr) or a list of them."""
    if isinstance(v, str):
        # JSON's escapes are those of a TOML basic string, which also refuses a raw DEL
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (bool, np.bool_)):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    items = v.tolist() if isinstance(v, np.ndarray) else v
    return "[" + ", ".join(_value(x) for x in items) + "]"


def _key(k: str) -> str:
    return k if _BARE_KEY.fullmatch(k) else _value(k)


def _pairs(items) -> list[str]:
    return [f"{_key(k)} = {_value(v)}" for k, v in items]


def write_muscles_toml(osim: OsimModel, urdf: str) -> str:
    """The muscle TOML text (str) of ``osim``; ``urdf`` the URDF's file name beside it."""
    out = [f"# {FORMAT}: the muscles, wrap objects, gravity and coordinates of an OpenSim",
           "# model; its bodies and joints are the URDF named below. SI units, radians.",
           *_pairs([("format", FORMAT), ("version", VERSION), ("name", osim.name),
                    ("credits", osim.credits), ("source", str(osim.path)), ("urdf", urdf),
                    ("gravity", osim.gravity), ("bodies", [b.name for b in osim.bodies]),
                    ("other_forces", list(osim.other_forces))])]
    for c in osim.coordinates:
        out += ["", "[[coordinates]]", *_pairs([
            ("name", c.name), ("joint", c.joint), ("range", c.range),
            ("default_value", c.default_value), ("clamped", c.clamped), ("locked", c.locked)])]
    for w in osim.wrap_objects:
        items = [("name", w.name), ("type", w.type), ("body", w.body),
                 ("translation", w.translation), ("xyz_body_rotation", w.xyz_body_rotation),
                 ("quadrant", w.quadrant), ("active", w.active)]
        if w.type == "WrapCylinder":
            items += [("radius", w.radius), ("length", w.length)]
        else:
            items += [("dimensions", w.dimensions)]
        out += ["", "[[wrap_objects]]", *_pairs(items)]
    for m in osim.muscles:
        out += ["", "[[muscles]]", *_pairs([("name", m.name), ("type", m.type)]
                                           + [(f, getattr(m, f)) for f in _HILL])]
        for table in ("properties", "flags", "options"):
            out += [f"[muscles.{table}]", *_pairs(getattr(m, table).items())]
        for p in m.path_points:
            out += ["[[muscles.path_points]]", *_pairs([
                ("name", p.name), ("frame", p.frame), ("body", p.body), ("position", p.location)])]
        for w in m.path_wraps:
            out += ["[[muscles.path_wraps]]", *_pairs([
                ("name", w.name), ("wrap_object", w.wrap_object), ("range", list(w.range)),
                ("method", w.method)])]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------- reading


class _Table:
    """One TOML table and where it is (``path: muscle 'BIC'``), for the messages."""

    def __init__(self, where: str, table, fields: set[str]):
        if not isinstance(table, dict):
            raise ModelError(f"{where}: must be a table, got {table!r}")
        extra = sorted(set(table) - fields)
        if extra:
            raise ModelError(f"{where}: unknown field(s) {', '.join(extra)}")
        self.where, self.table = where, table

    def raw(self, key: str, default=None):
        if key not in self.table:
            if default is not None:
                return default
            raise ModelError(f"{self.where}: field {key!r} missing")
        return self.table[key]

    def fail(self, key: str, want: str):
        return ModelError(f"{self.where}: field {key!r} must be {want}, got {self.table[key]!r}")

    def text(self, key: str, choices=None, default=None) -> str:
        v = self.raw(key, default)
        if not isinstance(v, str):
            raise self.fail(key, "a string")
        if choices is not None and v not in choices:
            raise self.fail(key, f"one of {', '.join(choices)}")
        return v

    def flag(self, key: str) -> bool:
        v = self.raw(key)
        if not isinstance(v, bool):
            raise self.fail(key, "true or false")
        return v

    def number(self, key: str, check=None, want="") -> float:
        v = self.raw(key)
        if not _is_number(v):
            raise self.fail(key, "a finite number")
        if check is not None and not check(v):
            raise self.fail(key, want)
        return float(v)

    def vector(self, key: str, n: int, check=None, want="") -> np.ndarray:
        v = self.raw(key)
        if not isinstance(v, list) or len(v) != n or not all(_is_number(x) for x in v):
            raise self.fail(key, f"a list of {n} finite numbers")
        if check is not None and not check(v):
            raise self.fail(key, want)
        return frozen_array([float(x) for x in v], (n,))

    def names(self, key: str) -> tuple[str, ...]:
        v = self.raw(key)
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            raise self.fail(key, "a list of strings")
        return tuple(v)

    def tables(self, key: str, default=None) -> list:
        v = self.raw(key, default)
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            raise self.fail(key, "a list of tables")
        return v


def _is_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def read_muscles_toml(path) -> MusclesToml:
    """Read and check the muscle TOML at ``path``; ``ModelError`` naming the file,
    the muscle / wrap object / coordinate, the field and its value."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such muscle TOML file")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: not valid TOML: {exc}") from exc
    # the format first: another program's TOML is named as such, not by its fields
    if doc.get("format") != FORMAT:
        raise ModelError(f"{path}: field 'format' must be {FORMAT!r}, got {doc.get('format')!r}")
    if doc.get("version") != VERSION:
        raise ModelError(f"{path}: field 'version' must be {VERSION} (the version read), "
                         f"got {doc.get('version')!r}")
    top = _Table(str(path), doc, _TOP)
    urdf = top.text("urdf")
    coordinates = tuple(_coordinate(path, k, t) for k, t in enumerate(top.tables("coordinates")))
    wraps = tuple(_wrap_object(path, k, t) for k, t in enumerate(top.tables("wrap_objects", [])))
    bodies = top.names("bodies")
    muscles = tuple(_muscle(path, k, t, bodies, wraps)
                    for k, t in enumerate(top.tables("muscles")))  # fmt: skip
    for kind, items in (("coordinate", coordinates), ("wrap object", wraps), ("muscle", muscles)):
        seen = [x.name for x in items]
        twice = sorted({n for n in seen if seen.count(n) > 1})
        if twice:
            raise ModelError(f"{path}: {kind} {twice[0]!r}: defined twice")
    for w in wraps:
        if w.body not in bodies and w.body != "ground":
            raise ModelError(f"{path}: wrap object {w.name!r}: field 'body' is {w.body!r}, "
                             f"not one of the bodies {list(bodies)} or 'ground'")
    return MusclesToml(
        path=path, name=top.text("name"), credits=top.text("credits", default=""),
        source=top.text("source", default=""), urdf=path.parent / urdf,
        gravity=top.vector("gravity", 3), bodies=bodies, other_forces=top.names("other_forces"),
        coordinates=coordinates, wrap_objects=wraps, muscles=muscles,
    )


def _named(path: Path, kind: str, k: int, table, fields: set[str]) -> _Table:
    name = table.get("name") if isinstance(table, dict) else None
    if not isinstance(name, str):
        raise ModelError(f"{path}: [[{kind}s]] number {k + 1}: field 'name' missing or not a "
                         "string")
    return _Table(f"{path}: {kind.replace('_', ' ')} {name!r}", table, fields)


def _sub(t: _Table, key: str) -> _Table:
    """The sub-table ``key`` of a muscle (empty when absent), any keys allowed."""
    raw = t.raw(key, {})
    if not isinstance(raw, dict):
        raise t.fail(key, "a table")
    return _Table(f"{t.where}: table {key!r}", raw, set(raw))


def _coordinate(path: Path, k: int, table) -> OsimCoordinate:
    t = _named(path, "coordinate", k, table, _COORDINATE)
    return OsimCoordinate(
        name=t.text("name"), joint=t.text("joint"),
        range=t.vector("range", 2, lambda v: v[0] <= v[1], "[min, max] with min <= max (rad)"),
        default_value=t.number("default_value"), clamped=t.flag("clamped"),
        locked=t.flag("locked"),
    )


def _wrap_object(path: Path, k: int, table) -> OsimWrapObject:
    t = _named(path, "wrap_object", k, table, _WRAP)
    kind = t.text("type", WRAP_TYPES)
    common = dict(name=t.text("name"), type=kind, body=t.text("body"),
                  translation=t.vector("translation", 3),
                  xyz_body_rotation=t.vector("xyz_body_rotation", 3),
                  quadrant=t.text("quadrant"), active=t.flag("active"))
    if kind == "WrapCylinder":
        if "dimensions" in table:
            raise ModelError(f"{t.where}: field 'dimensions' is not a WrapCylinder's")
        return OsimWrapObject(**common, radius=t.number("radius", lambda v: v > 0, "> 0 m"),
                              length=t.number("length", lambda v: v > 0, "> 0 m"))
    for key in ("radius", "length"):
        if key in table:
            raise ModelError(f"{t.where}: field {key!r} is not a WrapEllipsoid's")
    return OsimWrapObject(**common, dimensions=t.vector(
        "dimensions", 3, lambda v: all(x > 0 for x in v), "three radii > 0 m"))


def _muscle(path: Path, k: int, table, bodies, wraps) -> OsimMuscle:
    t = _named(path, "muscle", k, table, _MUSCLE)
    hill = {f: t.number(f) for f in _HILL}
    props, flags, options = (_sub(t, key) for key in ("properties", "flags", "options"))
    points = []
    for j, raw in enumerate(t.tables("path_points")):
        p = _named(path, "path_point", j, raw, {"name", "frame", "body", "position"})
        p.where = f"{t.where}: path point {raw['name']!r}"
        body = p.text("body")
        if body not in bodies and body != "ground":
            raise p.fail("body", f"one of the bodies {list(bodies)} or 'ground'")
        points.append(OsimPathPoint(name=p.text("name"), frame=p.text("frame"), body=body,
                                    location=p.vector("position", 3)))
    if len(points) < 2:
        raise ModelError(f"{t.where}: field 'path_points' must hold at least 2 points, "
                         f"got {len(points)}")
    known = {w.name for w in wraps}
    path_wraps = []
    for j, raw in enumerate(t.tables("path_wraps", [])):
        w = _named(path, "path_wrap", j, raw, {"name", "wrap_object", "range", "method"})
        w.where = f"{t.where}: path wrap {raw['name']!r}"
        obj = w.text("wrap_object")
        if obj not in known:
            raise w.fail("wrap_object", f"one of the wrap objects {sorted(known)}")
        r = w.raw("range")
        if not (isinstance(r, list) and len(r) == 2
                and all(isinstance(x, int) and not isinstance(x, bool) for x in r)):
            raise w.fail("range", "two integers (1-based point indices, -1 -1 the whole path)")
        path_wraps.append(OsimPathWrap(name=w.text("name"), wrap_object=obj,
                                       range=(int(r[0]), int(r[1])), method=w.text("method")))
    return OsimMuscle(
        name=t.text("name"), type=t.text("type", MUSCLE_TYPES), **hill,
        path_points=tuple(points), path_wraps=tuple(path_wraps),
        properties={key: props.number(key) for key in props.table},
        flags={key: flags.flag(key) for key in flags.table},
        options={key: options.text(key) for key in options.table},
    )
