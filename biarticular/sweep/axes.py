"""One axis of a sweep: a ``Scenario`` field and the values it takes.

An axis of a sweep file is a ``[[axis]]`` table with ``field`` (any
``Scenario`` field) and exactly one way to give its values:

* ``values = [v1, v2, ...]``: the values as written (a scalar on a pair
  field such as ``Lambda`` or ``K`` is broadcast to both joints by
  ``Scenario`` itself);
* ``linspace = [a, b, n]``: n evenly spaced numbers from a to b, both
  included (``numpy.linspace``);
* ``logspace = [a, b, n]``: n numbers from a to b (the values, not their
  exponents: a, b > 0) evenly spaced in log10, rounded to 15 significant
  digits (so that [2.5, 80, 6] is 2.5, 5, 10, 20, 40, 80);
* ``random = {low = a, high = b, n = n, seed = s}``: n numbers drawn
  uniformly in [a, b) by ``numpy.random.default_rng(s)`` (seed 0 if left
  out): the same file gives the same samples on every machine.

Optional ``labels`` (one string per value) name the values in the figures
(``muscle_failures = {biarticular_flexor = 3.0}`` reads better as
"biarticular flexor"). Every check names the axis (its number in the file,
from 1, and its field).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..scenario import Scenario

#: The ways an axis gives its values (exactly one per axis).
VALUE_KEYS = ("values", "linspace", "logspace", "random")
#: Every key an ``[[axis]]`` table may have.
AXIS_KEYS = ("field", *VALUE_KEYS, "labels")
#: Fields that only some scenarios use: field -> (what uses it, test on a Scenario).
#: An axis over a field its runs ignore would give a table of identical rows.
_USED_WHEN = {
    "rls": ("adaptation = 'base'", lambda s: s.adaptation == "base"),
    "forgetting": ("adaptation = 'base'", lambda s: s.adaptation == "base"),
    "theta_bounds": ("adaptation = 'base'", lambda s: s.adaptation == "base"),
    "prediction": ("adaptation = 'base'", lambda s: s.adaptation == "base"),
    "restart_on_change": ("adaptation = 'base'", lambda s: s.adaptation == "base"),
    "filter_bandwidth": (
        "adaptation = 'base' with prediction = 'filtered'",
        lambda s: s.adaptation == "base" and s.prediction == "filtered",
    ),
    "gamma": ("an adaptive law (adaptation 'paper' or 'base')", lambda s: s.adaptation != "none"),
    "xi": ("an adaptive law (adaptation 'paper' or 'base')", lambda s: s.adaptation != "none"),
    "qp_solver": ("distribution = 'qp'", lambda s: s.distribution == "qp"),
    "criterion": ("distribution = 'so'", lambda s: s.distribution == "so"),
    "phi": ("switching 'sat' or 'linear'", lambda s: s.switching != "sgn"),
    "phi_margin": (
        "switching 'sat' or 'linear' with phi unset",
        lambda s: s.switching != "sgn" and s.phi is None,
    ),
    "amplitude": ("trajectory = 'bend_stretch'", lambda s: s.trajectory == "bend_stretch"),
    "w": ("trajectory = 'bend_stretch'", lambda s: s.trajectory == "bend_stretch"),
    "multisine_period": ("trajectory = 'multisine'", lambda s: s.trajectory == "multisine"),
    "multisine_harmonics": ("trajectory = 'multisine'", lambda s: s.trajectory == "multisine"),
    "multisine_amplitudes": ("trajectory = 'multisine'", lambda s: s.trajectory == "multisine"),
    "muscle_preset": (
        "muscles (distribution 'pinv', 'qp' or 'so')",
        lambda s: s.distribution != "none",
    ),
}

SCENARIO_FIELDS = tuple(f.name for f in fields(Scenario))


@dataclass(frozen=True)
class Axis:
    """One swept field.

    Attributes:
        number: the axis's place in the file, from 1 (for messages).
        field: the ``Scenario`` field it sets.
        values: the values, in order (plain Python: floats, lists, dicts, ...).
        labels: one text per value, for the figures.
        random: the values were drawn at random (the figure is a histogram).
    """

    number: int
    field: str
    values: tuple
    labels: tuple[str, ...]
    random: bool = False

    @property
    def name(self) -> str:
        """``axis N (field 'F')``, how messages name the axis."""
        return f"axis {self.number} (field {self.field!r})"

    def numeric(self) -> bool:
        """True when every value is a real number (the figures use a numeric scale)."""
        return all(_is_real(v) for v in self.values)


def parse_axis(number: int, table, source: str) -> Axis:
    """The ``Axis`` of the ``number``-th ``[[axis]]`` table of ``source``.

    Raises:
        ValueError: naming ``source``, the axis and its field: not a table, an
            unknown key, an unknown ``Scenario`` field, no values or more than
            one way to give them, an empty axis, a malformed linspace /
            logspace / random, labels that do not match the values.
    """
    where = f"{source}: axis {number}"
    if not isinstance(table, dict):
        raise ValueError(f"{where}: an [[axis]] must be a table with field = ..., got {table!r}")
    field = table.get("field")
    if not isinstance(field, str) or not field:
        raise ValueError(f"{where}: needs field = \"<Scenario field>\", got {field!r}")
    where = f"{source}: axis {number} (field {field!r})"
    if field not in SCENARIO_FIELDS:
        import difflib

        close = difflib.get_close_matches(field, SCENARIO_FIELDS, n=3)
        hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
        raise ValueError(
            f"{where}: unknown Scenario field{hint}; known fields: {', '.join(SCENARIO_FIELDS)}"
        )
    unknown = [k for k in table if k not in AXIS_KEYS]
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {unknown}; an axis has {', '.join(AXIS_KEYS)}")
    given = [k for k in VALUE_KEYS if k in table]
    if len(given) != 1:
        raise ValueError(
            f"{where}: give its values in exactly one way ({' | '.join(VALUE_KEYS)}), "
            f"got {given or 'none'}"
        )
    how = given[0]
    spec = table[how]
    if how == "values":
        if not isinstance(spec, list):
            raise ValueError(f"{where}: values must be a list, got {spec!r}")
        values = tuple(spec)
    elif how in ("linspace", "logspace"):
        values = _spaced(where, how, spec)
    else:
        values = _random(where, spec)
    if not values:
        raise ValueError(f"{where}: the axis is empty (no values)")
    labels = table.get("labels")
    if labels is None:
        labels = tuple(_label(v) for v in values)
    else:
        if not (isinstance(labels, list) and all(isinstance(x, str) for x in labels)):
            raise ValueError(f"{where}: labels must be a list of strings, got {labels!r}")
        if len(labels) != len(values):
            raise ValueError(
                f"{where}: {len(labels)} labels for {len(values)} values (one label per value)"
            )
        labels = tuple(labels)
    return Axis(number, field, values, labels, random=how == "random")


def check_used(axis: Axis, scenario: Scenario, source: str) -> None:
    """Refuse an axis over a field that ``scenario`` (one of its runs) does not use.

    Raises:
        ValueError: naming the axis, its field and what the field needs.
    """
    rule = _USED_WHEN.get(axis.field)
    if rule is not None and not rule[1](scenario):
        raise ValueError(
            f"{source}: {axis.name}: Scenario.{axis.field} is used only with {rule[0]}; "
            f"the run's scenario has adaptation = {scenario.adaptation!r}, distribution = "
            f"{scenario.distribution!r}, prediction = {scenario.prediction!r}, switching = "
            f"{scenario.switching!r}, trajectory = {scenario.trajectory!r}: the runs would "
            "not differ"
        )


def _spaced(where: str, how: str, spec) -> tuple[float, ...]:
    form = f"{how} = [first, last, count]"
    if not (isinstance(spec, list) and len(spec) == 3 and all(_is_real(x) for x in spec)):
        raise ValueError(f"{where}: {form} (two numbers and a count), got {spec!r}")
    a, b, n = spec
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"{where}: {form}: the count must be an integer >= 1, got {n!r}")
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"{where}: {form}: first and last must be finite, got {spec!r}")
    if how == "logspace":
        if a <= 0 or b <= 0:
            raise ValueError(f"{where}: {form}: first and last must be > 0 (values), got {spec!r}")
        points = np.logspace(math.log10(a), math.log10(b), n)
        # 15 significant digits: logspace [2.5, 80, 6] gives 5.0, not 4.999999999999999
        return tuple(float(f"{x:.15g}") for x in points)
    return tuple(float(x) for x in np.linspace(a, b, n))


def _random(where: str, spec) -> tuple[float, ...]:
    form = "random = {low = a, high = b, n = count, seed = s}"
    if not isinstance(spec, dict) or not {"low", "high", "n"} <= set(spec) or not set(spec) <= {
        "low", "high", "n", "seed"}:  # fmt: skip
        raise ValueError(f"{where}: {form}, got {spec!r}")
    low, high, n, seed = spec["low"], spec["high"], spec["n"], spec.get("seed", 0)
    if not (_is_real(low) and _is_real(high) and math.isfinite(low) and math.isfinite(high)
            and low < high):  # fmt: skip
        raise ValueError(f"{where}: {form}: low < high, finite numbers, got {spec!r}")
    if not (isinstance(n, int) and not isinstance(n, bool) and n >= 1):
        raise ValueError(f"{where}: {form}: n must be an integer >= 1, got {n!r}")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and seed >= 0):
        raise ValueError(f"{where}: {form}: seed must be an integer >= 0, got {seed!r}")
    draws = np.random.default_rng(seed).uniform(low, high, n)
    return tuple(float(x) for x in draws)


def _is_real(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def _label(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, dict):
        return ", ".join(f"{k}={_label(v)}" for k, v in value.items()) or "none"
    if isinstance(value, list):
        return "[" + ", ".join(_label(v) for v in value) + "]" if value else "none"
    return str(value)
