"""The muscle file: a TOML description of the six muscles, parsed and validated.

One ``[[muscle]]`` table per muscle, all six names exactly once, SI units
(format in docs/muscles.md, "The muscle file"). ``read_muscle_file`` turns a
file into six ``MuscleSpec`` in the paper's order; every problem raises a
``ModelError`` naming the file, the muscle and the field. Whether the points
lie in the plane of motion and clear their wrap cylinders needs the arm's
kinematics: ``biarticular.muscle_path`` checks that.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import ModelError
from .model import Arm, data_file

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: The paper's muscles 1..6, in order.
MUSCLE_NAMES: tuple[str, ...] = (
    "shoulder_flexor",
    "shoulder_extensor",
    "elbow_flexor",
    "elbow_extensor",
    "biarticular_flexor",
    "biarticular_extensor",
)

#: Preset name -> muscle file shipped with the package (``model.data_file``).
PRESETS: dict[str, str] = {"default": "muscles_default.toml", "paper": "muscles_paper.toml"}

_SIDES = ("flexion", "extension")
_FIELDS = {
    "name", "f_max", "optimal_fiber_length", "tendon_slack_length",
    "max_contraction_velocity", "points", "wraps", "note", "pennation",
    "activation_time_constant", "deactivation_time_constant",
}
#: The activation dynamics' time constants (s) of a muscle that gives none
#: (De Groote et al. 2016; ``biarticular.activation_dynamics``).
DEFAULT_ACTIVATION_TIME_CONSTANT = 0.015
DEFAULT_DEACTIVATION_TIME_CONSTANT = 0.060
_WRAP_FIELDS = {"segment", "joint", "radius", "side"}


@dataclass(frozen=True)
class PathPoint:
    """A path point fixed in a body: ``position`` (3,) in the body frame, m."""

    body: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class Wrap:
    """A cylinder at ``joint`` (axis = joint axis, centre on it) wrapping one segment.

    Attributes:
        segment: index of the segment (point ``segment`` -> ``segment + 1``).
        joint: joint name, e.g. "elbow".
        radius: cylinder radius (m).
        side: "flexion" keeps the path on the flexion side of the joint (the side
            the distal bone turns towards when the joint flexes): a moment arm
            of at least ``radius`` in flexion while wrapped; "extension" the
            other side.
    """

    segment: int
    joint: str
    radius: float
    side: str


@dataclass(frozen=True)
class MuscleSpec:
    """One muscle as read from a muscle file (SI units).

    ``pennation`` is the pennation angle at the optimal fibre length (rad,
    in [0, pi/2); optional in the file, 0 for parallel fibres).
    ``activation_time_constant`` and ``deactivation_time_constant`` are the
    activation dynamics' tau_act and tau_deact (s, > 0; optional in the file,
    15 ms and 60 ms).
    """

    name: str
    points: tuple[PathPoint, ...]
    wraps: tuple[Wrap, ...]
    f_max: float
    optimal_fiber_length: float
    tendon_slack_length: float
    max_contraction_velocity: float
    note: str = ""
    pennation: float = 0.0
    activation_time_constant: float = DEFAULT_ACTIVATION_TIME_CONSTANT
    deactivation_time_constant: float = DEFAULT_DEACTIVATION_TIME_CONSTANT


def muscle_file_path(preset: str | Path) -> Path:
    """The muscle file of ``preset``: "default", "paper" or a path to a .toml file.

    Raises:
        ValueError: an unknown preset name (a ``str`` that is neither a preset
            nor ends in ``.toml``).
    """
    if isinstance(preset, str) and preset in PRESETS:
        return data_file(PRESETS[preset])
    if isinstance(preset, Path) or (isinstance(preset, str) and preset.endswith(".toml")):
        return Path(preset)
    raise ValueError(
        f"preset must be one of {', '.join(map(repr, PRESETS))} or a path to a .toml "
        f"muscle file, got {preset!r}"
    )


def read_muscle_file(path: Path, arm: Arm) -> tuple[MuscleSpec, ...]:
    """Parse and validate a muscle TOML file; specs in the paper's order."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such muscle file")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: not valid TOML: {exc}") from exc
    table = doc.get("muscle")
    if not isinstance(table, list) or not all(isinstance(t, dict) for t in table):
        raise ModelError(f"{path}: needs a list of [[muscle]] tables")
    found: dict[str, MuscleSpec] = {}
    for k, entry in enumerate(table):
        name = entry.get("name")
        if not isinstance(name, str):
            raise ModelError(
                f"{path}: [[muscle]] number {k + 1}: field 'name' missing or not a string"
            )
        if name not in MUSCLE_NAMES:
            raise ModelError(
                f"{path}: muscle {name!r}: field 'name' is not one of {', '.join(MUSCLE_NAMES)}"
            )
        if name in found:
            raise ModelError(f"{path}: muscle {name!r}: defined twice")
        found[name] = _parse_muscle(path, name, entry, arm)
    missing = [n for n in MUSCLE_NAMES if n not in found]
    if missing:
        raise ModelError(f"{path}: missing muscle(s) {', '.join(missing)}")
    return tuple(found[n] for n in MUSCLE_NAMES)


def _number(path, name, entry, key, *, positive=False, nonneg=False) -> float:
    """Field ``key`` of a muscle table as a finite float (> 0 / >= 0 if asked)."""
    where = f"{path}: muscle {name!r}: field {key!r}"
    if key not in entry:
        raise ModelError(f"{where} missing")
    v = entry[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{where} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ModelError(f"{where} must be > 0, got {v!r}")
    if nonneg and v < 0:
        raise ModelError(f"{where} must be >= 0, got {v!r}")
    return float(v)


def _parse_muscle(path: Path, name: str, entry: dict, arm: Arm) -> MuscleSpec:
    """One ``[[muscle]]`` table -> ``MuscleSpec`` (SI units, as in the file)."""
    extra = sorted(set(entry) - _FIELDS)
    if extra:
        raise ModelError(f"{path}: muscle {name!r}: unknown field(s) {', '.join(extra)}")
    f_max = _number(path, name, entry, "f_max", nonneg=True)
    l_opt = _number(path, name, entry, "optimal_fiber_length", positive=True)
    l_slack = _number(path, name, entry, "tendon_slack_length", nonneg=True)
    v_max = _number(path, name, entry, "max_contraction_velocity", positive=True)
    pennation = _pennation(path, name, entry)
    points = _parse_points(path, name, entry.get("points"), arm)
    wraps = _parse_wraps(path, name, entry.get("wraps", []), len(points), arm)
    note = entry.get("note", "")
    t_act = _optional_time(path, name, entry, "activation_time_constant",
                           DEFAULT_ACTIVATION_TIME_CONSTANT)
    t_deact = _optional_time(path, name, entry, "deactivation_time_constant",
                             DEFAULT_DEACTIVATION_TIME_CONSTANT)
    return MuscleSpec(name, points, wraps, f_max, l_opt, l_slack, v_max, str(note), pennation,
                      t_act, t_deact)


def _optional_time(path: Path, name: str, entry: dict, key: str, default: float) -> float:
    """Optional time-constant field ``key`` (s): a finite number > 0, ``default`` when absent."""
    if key not in entry:
        return default
    return _number(path, name, entry, key, positive=True)


def _pennation(path: Path, name: str, entry: dict) -> float:
    """Optional field ``pennation``: the pennation angle at optimal fibre length, rad.

    0 when absent; it must lie in [0, pi/2) (at pi/2 the fibres would pull
    across the tendon, with no force along it).
    """
    if "pennation" not in entry:
        return 0.0
    alpha = _number(path, name, entry, "pennation")
    if not 0.0 <= alpha < math.pi / 2:
        raise ModelError(
            f"{path}: muscle {name!r}: field 'pennation' must be in [0, pi/2) rad "
            f"(0 <= alpha < {math.pi / 2:.6f}), got {alpha!r}"
        )
    return alpha


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _parse_points(path: Path, name: str, raw_points, arm: Arm) -> tuple[PathPoint, ...]:
    """Field ``points``: at least 2 tables ``{ body = link, position = [x, y, z] }`` (m)."""
    if not isinstance(raw_points, list) or len(raw_points) < 2:
        raise ModelError(
            f"{path}: muscle {name!r}: field 'points' needs a list of at least 2 points"
        )
    points = []
    for k, p in enumerate(raw_points):
        where = f"{path}: muscle {name!r}: field 'points' [{k}]"
        if not isinstance(p, dict) or "body" not in p or "position" not in p:
            raise ModelError(f"{where} must be a table {{ body = ..., position = [x, y, z] }}")
        if p["body"] not in arm.link_names:
            raise ModelError(
                f"{where}: body {p['body']!r} is not a link of the arm "
                f"({', '.join(arm.link_names)})"
            )
        pos = p["position"]
        if (
            not isinstance(pos, list)
            or len(pos) != 3
            or not all(_is_number(c) for c in pos)
            or not all(math.isfinite(c) for c in pos)
        ):
            raise ModelError(f"{where}: position must be 3 finite numbers (m), got {pos!r}")
        points.append(PathPoint(p["body"], (float(pos[0]), float(pos[1]), float(pos[2]))))
    return tuple(points)


def _parse_wraps(path: Path, name: str, raw_wraps, n_points: int, arm: Arm) -> tuple[Wrap, ...]:
    """Field ``wraps`` (optional): tables ``{ segment, joint, radius, side }``, one per segment."""
    if not isinstance(raw_wraps, list):
        raise ModelError(f"{path}: muscle {name!r}: field 'wraps' must be a list of tables")
    wraps: list[Wrap] = []
    for k, w in enumerate(raw_wraps):
        where = f"{path}: muscle {name!r}: field 'wraps' [{k}]"
        if not isinstance(w, dict) or set(w) != _WRAP_FIELDS:
            raise ModelError(f"{where} must be a table with exactly segment, joint, radius, side")
        seg = w["segment"]
        if isinstance(seg, bool) or not isinstance(seg, int) or not 0 <= seg < n_points - 1:
            raise ModelError(
                f"{where}: segment must be an integer in 0..{n_points - 2}, got {seg!r}"
            )
        if w["joint"] not in arm.joint_names:
            raise ModelError(
                f"{where}: joint {w['joint']!r} is not one of {', '.join(arm.joint_names)}"
            )
        r = w["radius"]
        if not _is_number(r) or not math.isfinite(r) or r <= 0:
            raise ModelError(f"{where}: radius must be a number > 0 (m), got {r!r}")
        if w["side"] not in _SIDES:
            raise ModelError(f"{where}: side must be 'flexion' or 'extension', got {w['side']!r}")
        if any(o.segment == seg for o in wraps):
            raise ModelError(f"{where}: segment {seg} already has a wrap")
        wraps.append(Wrap(seg, w["joint"], float(r), w["side"]))
    return tuple(wraps)
