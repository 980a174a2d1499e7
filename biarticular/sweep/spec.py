"""The sweep file: a base scenario, axes over its fields, the metrics to keep.

Shape (TOML; docs/sweeps.md)::

    mode = "grid"                 # every combination of the axes; "zip": the i-th of each
    metrics = ["max_tracking_error", "peak_torque"]   # keys of Result.summary(); default all
    [base]                        # Scenario fields over a starting point
    preset = "recommended"        # "recommended", "paper", a scenario file; default Scenario()
    control_rate = 1000.0
    [[axis]]
    field = "Lambda"
    values = [10.0, 20.0, 40.0]   # or linspace / logspace / random (sweep.axes)

``Sweep.load`` checks everything before anything runs: the keys, the base
scenario, each axis (``axes.parse_axis``), and then every run's scenario is
built and validated (``Sweep.runs``), so that a value a field refuses, or an
axis over a field the runs' law does not use, is an error naming the axis
and the field, not a failed run an hour later.
"""

from __future__ import annotations

import difflib
import json
import os
import sys
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

from ..errors import ModelError
from ..scenario import Scenario
from .axes import Axis, parse_axis
from .expand import Run, combinations, expand

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

MODES = ("grid", "zip")
SWEEP_KEYS = ("mode", "metrics", "base", "axis")
PRESETS = ("recommended", "paper")

#: The keys of ``Result.summary()`` (tests/test_sweep.py checks them against a run).
SUMMARY_KEYS = (
    "settle", "max_tracking_error", "max_tracking_error_per_joint", "rms_tracking_error",
    "peak_torque", "torque_range", "min_force", "negative_force_share", "infeasible_steps",
    "limit_violation_steps", "undefined_activations", "parameter_error",
    "parameter_error_per_estimate", "information_condition", "weakest_eigenvalue",
    "weakest_direction",
)  # fmt: skip


@dataclass(frozen=True)
class Sweep:
    """A validated sweep (module docstring).

    Attributes:
        base: the scenario every run starts from.
        axes: the swept fields, in file order.
        mode: ``"grid"`` (the product of the axes, the last axis varying
            fastest) or ``"zip"`` (the axes side by side, all of one length).
        metrics: the ``Result.summary()`` keys written to the table.
        source: the file (or "sweep") named in messages.
    """

    base: Scenario
    axes: tuple[Axis, ...]
    mode: str = "grid"
    metrics: tuple[str, ...] = SUMMARY_KEYS
    source: str = "sweep"

    # ------------------------------------------------------------ reading
    @classmethod
    def load(cls, path) -> Sweep:
        """Read and validate a sweep TOML file (every run's scenario included).

        A relative scenario path in ``base.preset`` (and relative ``arm`` /
        ``muscle_preset`` paths) are taken relative to the file's folder.

        Raises:
            ModelError: the file and the problem: missing, not TOML, an
                unknown key, a bad base scenario, and for an axis its number
                and field: an unknown field, an empty axis, a value the field
                refuses, a field the runs do not use.
            TypeError: ``path`` is not a path.
        """
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file path (str or pathlib.Path), got {path!r}")
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: no such sweep file")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ModelError(f"{path}: not a valid sweep TOML file: {exc}") from exc
        except OSError as exc:
            raise ModelError(f"{path}: cannot read the sweep file: {exc}") from exc
        try:
            return cls.from_dict(data, source=str(path), folder=path.parent)
        except ValueError as exc:
            raise ModelError(str(exc)) from exc

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "sweep", folder=None) -> Sweep:
        """A sweep from the parsed TOML (``load``'s checks; ``folder`` resolves
        relative paths, default the working directory).

        Raises:
            ValueError: as ``load``'s ModelError.
        """
        if not isinstance(data, dict):
            raise ValueError(f"{source}: a sweep must be a table, got {data!r}")
        unknown = [k for k in data if k not in SWEEP_KEYS]
        if unknown:
            hints = []
            for key in unknown:
                close = difflib.get_close_matches(str(key), SWEEP_KEYS, n=1)
                hints.append(f"{key!r}" + (f" (did you mean {close[0]!r}?)" if close else ""))
            raise ValueError(
                f"{source}: unknown key(s) {', '.join(hints)}; a sweep has "
                f"{', '.join(SWEEP_KEYS)} (base scenario fields go under [base])"
            )
        mode = data.get("mode", "grid")
        if mode not in MODES:
            raise ValueError(f"{source}: mode must be one of {MODES}, got {mode!r}")
        metrics = _metrics(data.get("metrics"), source)
        base = _base(data.get("base", {}), source, Path(folder) if folder else Path.cwd())
        tables = data.get("axis", [])
        if not isinstance(tables, list) or not tables:
            raise ValueError(f"{source}: needs at least one [[axis]] table (field, values)")
        axes = tuple(parse_axis(i, t, source) for i, t in enumerate(tables, start=1))
        seen: dict[str, Axis] = {}
        for axis in axes:
            if axis.field in seen:
                raise ValueError(
                    f"{source}: {axis.name}: the field is already swept by {seen[axis.field].name}"
                )
            seen[axis.field] = axis
        if mode == "zip" and len({len(a.values) for a in axes}) > 1:
            sizes = ", ".join(f"{a.name}: {len(a.values)}" for a in axes)
            raise ValueError(f"{source}: mode = 'zip' needs axes of one length, got {sizes}")
        sweep = cls(base=base, axes=axes, mode=mode, metrics=metrics, source=source)
        sweep.runs()  # every run's scenario, validated now, not when it runs
        return sweep

    # ----------------------------------------------------------- expanding
    def combinations(self) -> list[tuple]:
        """The axis values of each run, in run order (``expand.combinations``)."""
        return combinations(self.axes, self.mode)

    def runs(self) -> list[Run]:
        """Every run with its validated scenario (``expand.expand``).

        Raises:
            ValueError: naming the axis, its field and the value the field
                refuses, or a field the run's law does not use.
        """
        return expand(self.base, self.axes, self.mode, self.source)

    def __len__(self) -> int:
        return len(self.combinations())

    def fingerprint(self) -> str:
        """Canonical JSON text of what decides the table: mode, metrics, the base
        scenario's fields and the axes (a changed file changes it)."""
        return json.dumps(
            {
                "mode": self.mode,
                "metrics": list(self.metrics),
                "base": self.base.to_dict(),
                "axes": [{"field": a.field, "values": list(a.values)} for a in self.axes],
            },
            sort_keys=True,
            indent=1,
        )


def _metrics(value, source: str) -> tuple[str, ...]:
    if value is None:
        return SUMMARY_KEYS
    if not (isinstance(value, list) and value and all(isinstance(m, str) for m in value)):
        raise ValueError(f"{source}: metrics must be a non-empty list of names, got {value!r}")
    for m in value:
        if m not in SUMMARY_KEYS:
            close = difflib.get_close_matches(m, SUMMARY_KEYS, n=2)
            hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
            raise ValueError(
                f"{source}: unknown metric {m!r}{hint}; the keys of Result.summary() are "
                f"{', '.join(SUMMARY_KEYS)}"
            )
    if len(set(value)) != len(value):
        raise ValueError(f"{source}: metrics lists a name twice: {value!r}")
    return tuple(value)


def _base(table, source: str, folder: Path) -> Scenario:
    """The base scenario: ``preset`` (default ``Scenario()``) with the other keys over it."""
    if not isinstance(table, dict):
        raise ValueError(f"{source}: [base] must be a table of Scenario fields, got {table!r}")
    table = dict(table)
    preset = table.pop("preset", None)
    for key in ("arm", "muscle_preset"):
        value = table.get(key)
        if isinstance(value, str) and (value.endswith((".urdf", ".toml"))) and not Path(
            value).is_absolute():  # fmt: skip
            table[key] = os.path.abspath(folder / value)
    try:
        if preset is None:
            start = Scenario()
        elif preset == "recommended":
            start = Scenario.recommended()
        elif preset == "paper":
            start = Scenario.paper()
        elif isinstance(preset, str):
            file = Path(preset)
            start = Scenario.load(file if file.is_absolute() else folder / file)
        else:
            raise ValueError(
                f"[base] preset must be {' | '.join(map(repr, PRESETS))} or a scenario file "
                f"path, got {preset!r}"
            )
        known = set(Scenario.__dataclass_fields__)
        unknown = [k for k in table if k not in known]
        if unknown:
            key = unknown[0]
            close = difflib.get_close_matches(key, sorted(known), n=3)
            hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
            raise ValueError(f"[base]: unknown Scenario field {key!r}{hint}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            return replace(start, **table)
    except (TypeError, ValueError) as exc:
        text = str(exc)
        if not text.startswith("[base]"):
            text = f"[base]: {text}"
        raise ValueError(f"{source}: {text}") from None
