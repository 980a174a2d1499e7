"""The checks of ``Scenario``'s fields: each returns the normalised value or
raises a ``ValueError`` that names the field as ``Scenario.<field>``, shows the
value and says what is expected.

They are the scenario's own vocabulary of checks (a number in a range, one
value per joint, a choice, a path, the payload events, ...), kept apart from
the ``Scenario`` dataclass so that the class reads as its fields and their
meaning. Anything that builds or edits scenario fields from outside (a sweep
file, a command line) can call the same checks and give the same messages.
"""

from __future__ import annotations

import difflib
import itertools
import math
import numbers
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .muscles import MUSCLE_NAMES, PRESETS


def is_real(value) -> bool:
    """A real number that is not a bool (``numbers.Real`` counts True as 1)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def range_text(low, high, low_inclusive: bool) -> str:
    if low is not None and high is not None:
        return f" in {'[' if low_inclusive else '('}{low:g}, {high:g}]"
    if low is not None:
        return f" {'>=' if low_inclusive else '>'} {low:g}"
    return ""


def number(
    name: str,
    value,
    unit: str,
    *,
    low: float | None = None,
    high: float | None = None,
    low_inclusive: bool = False,
    what: str | None = None,
) -> float:
    """A finite real in ``(low, high]`` (``[low, high]`` if ``low_inclusive``) as float."""
    expected = what or "a number" + range_text(low, high, low_inclusive)
    if unit:
        expected += f" ({unit})"
    if not (is_real(value) and math.isfinite(value)):
        raise ValueError(f"Scenario.{name} must be {expected}, got {value!r}")
    x = float(value)
    too_low = low is not None and (x < low if low_inclusive else x <= low)
    if too_low or (high is not None and x > high):
        raise ValueError(f"Scenario.{name} must be {expected}, got {value!r}")
    return x


def real_sequence(name: str, value, what: str) -> list[float]:
    """A list / tuple / 1-D array of finite reals (no bools, no strings) as floats."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        items = value.tolist()
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise ValueError(f"Scenario.{name} must be {what}, got {value!r}")
    for x in items:
        if not (is_real(x) and math.isfinite(x)):
            raise ValueError(f"Scenario.{name} must be {what}, got {value!r} (entry {x!r})")
    return [float(x) for x in items]


def pair(
    name: str, value, unit: str, *, low: float | None = None, low_inclusive: bool = False
) -> list[float]:
    """One value per joint: a scalar (broadcast) or exactly 2 values, as 2 floats."""
    bound = range_text(low, None, low_inclusive)
    what = f"a number or 2 numbers{bound} ({unit}, one per joint)"
    if is_real(value) or (isinstance(value, np.ndarray) and value.ndim == 0):
        x = value.item() if isinstance(value, np.ndarray) else value
        values = [number(name, x, unit, low=low, low_inclusive=low_inclusive, what=what)] * 2
    else:
        values = real_sequence(name, value, what)
        if len(values) != 2:
            raise ValueError(
                f"Scenario.{name} must be {what}, got {len(values)} values: {value!r}"
            )
    for x in values:
        if low is not None and (x < low if low_inclusive else x <= low):
            raise ValueError(f"Scenario.{name} must be {what}, got {value!r}")
    return values


def at_least_one_period(duration: float, control_rate: float) -> None:
    """A run of N = round(duration x control_rate) + 1 samples needs N >= 2.

    Checked by ``simulate`` (a scenario that is never run may have any
    duration), not by ``validate``.

    Raises:
        ValueError: naming Scenario.duration and control_rate.
    """
    periods = duration * control_rate
    if not math.isfinite(periods):
        raise ValueError(
            f"Scenario.duration x control_rate = {duration!r} s x {control_rate!r} Hz is not "
            "a finite number of control periods"
        )
    if round(periods) < 1:
        raise ValueError(
            f"Scenario.duration = {duration!r} s is shorter than one control period "
            f"(1 / control_rate = {1.0 / control_rate:.6g} s at control_rate = {control_rate!r} "
            "Hz): the run would have no step; lengthen duration or raise control_rate"
        )


def integer(name: str, value, *, minimum: int) -> int:
    if not (isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))):
        raise ValueError(f"Scenario.{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"Scenario.{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def flag(name: str, value) -> bool:
    # Only real booleans: "no" or "false" (a typo in a TOML file) are truthy.
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"Scenario.{name} must be True or False (a bool), got {value!r}")
    return bool(value)


def choice(name: str, value, options: tuple[str, ...]) -> None:
    if not (isinstance(value, str) and value in options):
        close = difflib.get_close_matches(value, options, n=1) if isinstance(value, str) else []
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"Scenario.{name} must be one of {options}, got {value!r}{hint}")


def path_text(name: str, value, what: str) -> str:
    if isinstance(value, os.PathLike):
        value = os.fspath(value)  # stored as str: TOML has no path type
    if not (isinstance(value, str) and value):
        raise ValueError(f"Scenario.{name} must be {what}, got {value!r}")
    return value


def muscle_preset(value) -> str:
    what = f"one of {tuple(PRESETS)} or the path of an existing .toml muscle file"
    value = path_text("muscle_preset", value, what)
    if value in PRESETS:
        return value
    if not value.endswith(".toml"):
        close = difflib.get_close_matches(value, tuple(PRESETS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"Scenario.muscle_preset must be {what}, got {value!r}{hint}")
    if not Path(value).is_file():
        raise ValueError(f"Scenario.muscle_preset: no such muscle file {value!r} ({what})")
    return value


def theta_bounds(value) -> list[float] | None:
    what = "[lower, upper] factors of the URDF's theta (lower <= upper), or None / []"
    if value is None:
        return None
    bounds = real_sequence("theta_bounds", value, what)
    if not bounds:
        return None  # TOML spelling of "no projection"
    if len(bounds) != 2 or not bounds[0] <= bounds[1]:
        raise ValueError(f"Scenario.theta_bounds must be {what}, got {value!r}")
    return bounds


def payload(value) -> list[tuple[float, float]]:
    what = "a list of (time s, mass kg) pairs with time >= 0 and mass >= 0"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"Scenario.payload must be {what}, got {value!r}")
    events = []
    for i, item in enumerate(value):
        ok = isinstance(item, (list, tuple, np.ndarray)) and len(item) == 2
        t, m = (item[0], item[1]) if ok else (None, None)
        ok = ok and all(is_real(x) and math.isfinite(x) and x >= 0 for x in (t, m))
        if not ok:
            raise ValueError(f"Scenario.payload[{i}] = {item!r}: payload must be {what}")
        events.append((float(t), float(m)))
    events.sort()
    for (t0, m0), (t1, m1) in itertools.pairwise(events):
        if t0 == t1:
            # Both would be applied in the same step and only one would count.
            raise ValueError(
                f"Scenario.payload has two masses at t = {t0} s ({m0} kg and {m1} kg); "
                "give one (time s, mass kg) pair per time"
            )
    return events


def muscle_failures(value) -> dict[str, float]:
    what = "a {muscle name: time s} mapping, time >= 0"
    if not isinstance(value, Mapping):
        raise ValueError(f"Scenario.muscle_failures must be {what}, got {value!r}")
    failures = {}
    for name, t in value.items():
        if name not in MUSCLE_NAMES:
            close = (
                difflib.get_close_matches(name, MUSCLE_NAMES, n=2) if isinstance(name, str) else []
            )
            hint = f" (did you mean {' or '.join(map(repr, close))}?)" if close else ""
            raise ValueError(
                f"Scenario.muscle_failures names an unknown muscle {name!r}{hint}; "
                f"muscles: {', '.join(MUSCLE_NAMES)}"
            )
        if not (is_real(t) and math.isfinite(t) and t >= 0):
            raise ValueError(
                f"Scenario.muscle_failures[{name!r}] must be a time >= 0 s, got {t!r}"
            )
        failures[name] = float(t)
    return failures


def reserves(value) -> dict[str, float]:
    what = ("a {joint name: optimal torque N m} mapping, torques > 0 (the joint names are "
            "checked against the arm when the run starts)")
    if not isinstance(value, Mapping):
        raise ValueError(f"Scenario.reserves must be {what}, got {value!r}")
    reserves = {}
    for joint, torque in value.items():
        if not (isinstance(joint, str) and joint):
            raise ValueError(f"Scenario.reserves must be {what}, got the key {joint!r}")
        if not (is_real(torque) and math.isfinite(torque) and torque > 0):
            raise ValueError(
                f"Scenario.reserves[{joint!r}] must be an optimal torque > 0 (N m), got {torque!r}"
            )
        reserves[joint] = float(torque)
    return reserves


def noise(value) -> dict[str, float]:
    if not isinstance(value, Mapping):
        raise ValueError(
            f"Scenario.noise must be a mapping {{'q': std rad, 'v': std rad/s}}, got {value!r}"
        )
    unknown = sorted(set(value) - {"q", "v"}, key=repr)
    if unknown:
        raise ValueError(f"Scenario.noise keys are 'q' and 'v', got {unknown} in {value!r}")
    noise = {}
    for key, unit in (("q", "rad"), ("v", "rad/s")):
        x = value.get(key, 0.0)
        if not (is_real(x) and math.isfinite(x) and x >= 0):
            raise ValueError(
                f"Scenario.noise[{key!r}] must be a standard deviation >= 0 ({unit}), got {x!r}"
            )
        noise[key] = float(x)
    return noise


#: What ``Scenario.plant_muscles`` may scale: the muscle file's Hill and
#: activation-dynamics parameters.
PLANT_MUSCLE_PARAMETERS = (
    "f_max", "optimal_fiber_length", "tendon_slack_length", "max_contraction_velocity",
    "activation_time_constant", "deactivation_time_constant",
)


def plant_muscles(value) -> str | dict[str, float] | None:
    """The plant's own muscles: None (the controller's), a muscle file's path, or
    {parameter: scale > 0} applied to every muscle of the controller's set."""
    what = (f"None, the path of an existing .toml muscle file, or a {{parameter: scale > 0}} "
            f"mapping with parameters {', '.join(PLANT_MUSCLE_PARAMETERS)}")
    if value is None:
        return None
    if isinstance(value, (str, os.PathLike)):
        text = path_text("plant_muscles", value, what)
        if not text.endswith(".toml") or not Path(text).is_file():
            raise ValueError(f"Scenario.plant_muscles: no such muscle file {text!r} ({what})")
        return text
    if not isinstance(value, Mapping):
        raise ValueError(f"Scenario.plant_muscles must be {what}, got {value!r}")
    scales = {}
    for key, x in value.items():
        if key not in PLANT_MUSCLE_PARAMETERS:
            close = difflib.get_close_matches(str(key), PLANT_MUSCLE_PARAMETERS, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(
                f"Scenario.plant_muscles names an unknown muscle parameter {key!r}{hint}; "
                f"parameters: {', '.join(PLANT_MUSCLE_PARAMETERS)}"
            )
        if not (is_real(x) and math.isfinite(x) and x > 0):
            raise ValueError(f"Scenario.plant_muscles[{key!r}] must be a scale > 0, got {x!r}")
        scales[key] = float(x)
    return scales or None


__all__ = [
    "PLANT_MUSCLE_PARAMETERS",
    "at_least_one_period",
    "choice",
    "flag",
    "integer",
    "is_real",
    "muscle_failures",
    "muscle_preset",
    "noise",
    "number",
    "pair",
    "path_text",
    "payload",
    "plant_muscles",
    "range_text",
    "real_sequence",
    "reserves",
    "theta_bounds",
]
