"""Expanding a sweep's axes into its runs, each with its validated scenario.

Grid: the product of the axes in file order, the last axis varying fastest
(run 0 is every axis's first value). Zip: the i-th value of every axis. The
run index is the position in that order, so that a table written in the
order runs finish can be resumed and sorted back.
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass, replace

from ..scenario import Scenario
from .axes import Axis, check_used


@dataclass(frozen=True)
class Run:
    """One run of a sweep: its index (the table's ``run``), its axis values, its scenario."""

    index: int
    values: tuple
    scenario: Scenario


def combinations(axes: tuple[Axis, ...], mode: str) -> list[tuple]:
    """The axis values of each run, in run order (module docstring)."""
    if mode == "zip":
        return list(zip(*(a.values for a in axes), strict=True))
    return list(itertools.product(*(a.values for a in axes)))


def expand(base: Scenario, axes: tuple[Axis, ...], mode: str, source: str) -> list[Run]:
    """Every run: ``base`` with each axis's value set, validated by ``Scenario``.

    Raises:
        ValueError: ``source``, the axis (number and field) and the value the
            field refuses (``Scenario``'s message), or an axis over a field
            that run's scenario does not use (``axes.check_used``).
    """
    out = []
    for index, values in enumerate(combinations(axes, mode)):
        scenario = base
        for axis, value in zip(axes, values, strict=True):
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", UserWarning)  # events after the end
                    scenario = replace(scenario, **{axis.field: _copy(value)})
            except (TypeError, ValueError) as exc:
                raise ValueError(
                    f"{source}: {axis.name}: value {value!r} is refused: {exc}"
                ) from None
        for axis in axes:
            check_used(axis, scenario, source)
        out.append(Run(index, values, scenario))
    return out


def _copy(value):
    """A fresh copy of a TOML value (validation normalises lists and dicts in place)."""
    if isinstance(value, list):
        return [_copy(v) for v in value]
    if isinstance(value, dict):
        return {k: _copy(v) for k, v in value.items()}
    return value
