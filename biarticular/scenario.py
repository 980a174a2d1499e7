"""Every knob of a closed-loop run, and its TOML form.

``Scenario.paper()`` is the paper's §6 set-up as printed
(docs/equations.md#bend-stretch-experiment): sgn switching, the ten-entry law
with Gamma^-1 = 0.0015 I and Xi = 0.001 I, 1 kHz. It does not work in a sampled
loop (docs/control.md). ``Scenario.recommended()`` is the configuration that
reaches the paper's tracking error: base parameters, RLS composite term on the
filtered prediction error (no acceleration measured) restarted on a detected
change, boundary layer just above the discrete bound, 10 kHz.

TOML: ``Scenario.load(path)`` / ``scenario.save(path)`` /
``Scenario.from_toml(text)`` / ``scenario.to_toml()``. Field names are the
public API; ``None`` values are left out of the file (TOML has no null).
Relative ``arm`` and ``muscle_preset`` paths in a file are relative to the
file's folder: ``Scenario.load`` makes them absolute, so the same file gives
the same arm from any working directory.
"""

from __future__ import annotations

import dataclasses
import difflib
import itertools
import math
import numbers
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import tomli_w

from ._files import write_text
from .adaptation import ADAPTATIONS, PAPER_GAMMA, PAPER_XI, PREDICTIONS
from .control import DEFAULT_K, DEFAULT_LAMBDA, DEFAULT_PHI_MARGIN, SWITCHING
from .errors import ModelError
from .muscles import MUSCLE_NAMES, PRESETS
from .static_optimization import CRITERIA
from .trajectory import BendStretch, MultiSine

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

DISTRIBUTIONS = ("pinv", "qp", "so", "none")
MEASURED_ACCELERATION = ("exact", "difference")
TRAJECTORIES = ("bend_stretch", "multisine")


@dataclass
class Scenario:
    """One closed-loop experiment (SI units, radians, seconds, Hz).

    Attributes:
        arm: URDF path; None for the project's arm.
        gravity: gravity in the plane of motion (False: horizontal-plane mode).
        muscle_preset: ``load_muscles`` preset, ``"default"`` or ``"paper"``, or
            the path of an existing ``.toml`` muscle file (checked at once).
        amplitude: (2,) peak-to-peak bend-stretch amplitude per joint (rad).
        w: bend-stretch angular frequency (rad/s).
        q0: (2,) initial posture (rad); None = q_d(0). The arm starts at rest.
        duration: simulated time (s).
        control_rate: control frequency (Hz); dt = 1 / control_rate.
        substeps: RK4 steps per control period (plant rate = substeps x
            control_rate), >= 1.
        Lambda: (2,) sliding-surface bandwidth (1/s).
        K: (2,) switching gain (N m).
        switching: ``"sgn"`` | ``"sat"`` | ``"linear"``.
        phi: (2,) boundary layer (rad/s); None = ``phi_margin`` x the discrete
            bound K lambda_max(H^-1) dt / 2 at this control rate.
        phi_margin: margin over that bound when phi is None (> 1).
        adaptation: ``"paper"`` | ``"base"`` | ``"none"``.
        gamma: tracking adaptation gain, a scalar or one per estimate (10 for
            "paper", 5 for "base" / "none"; the paper: Gamma^-1 = 0.0015).
        xi: prediction-error gain (the paper: Xi = 0.001); 0 disables it. A
            scalar, or 10 values for "paper" (the base law takes one weight).
        rls: least-squares gain for the base law.
        forgetting: RLS forgetting factor per control step (1 = none).
        theta_bounds: (lower, upper) factors times the URDF's base parameters
            for the base law's projection box; None (``[]`` in TOML) for no
            projection.
        initial_estimates: a scale applied to the true values at q = q' = 0
            (0.8 by default), or the explicit estimate vector (10 for "paper",
            5 for "base" / "none").
        measured_acceleration: ``"exact"`` (the plant's, from ABA) or
            ``"difference"`` (finite difference of measured velocity).
        distribution: ``"pinv"`` (eq. 25-26) | ``"qp"`` | ``"so"`` (static
            optimization of the activations with the Hill model,
            ``biarticular.StaticOptimization``, at the measured state) |
            ``"none"`` (ideal joint-torque actuators, no muscles).
        qp_solver: solver of the QP distributor: ``"newton"`` (default: the
            exact, compiled dual Newton solver of ``biarticular.box_qp``, a few
            us a step), ``"osqp"`` (the reused OSQP problem, ~60 us a step,
            ``QPDistributor``'s own default) or a qpsolvers backend name. The
            problem is the same; docs/control.md says why the loop defaults
            to the exact solver.
        criterion: the static optimization's criterion with
            ``distribution="so"``: ``"activation2"`` (sum a^2, OpenSim's),
            ``"force2"``, ``"volume2"``, ``"activation3"`` or ``"minmax"``.
        reserves: {joint name: optimal torque N m} of reserve actuators with
            ``distribution="so"`` (an ideal torque a T on that joint, a in the
            criterion like a muscle's activation); {} for none.
        payload: list of (time s, mass kg), time >= 0, mass >= 0, one per
            time (kept sorted): from that time on a point mass at the hand (0
            drops it). The controller is not told.
        muscle_failures: {muscle name: time s}: from then on the muscle makes
            no force, and the QP distributor is told to leave it out.
        noise: {"q": std rad, "v": std rad/s} of Gaussian measurement noise.
        seed: random seed of the noise, an integer >= 0.
        prediction: the base law's prediction error, ``"acceleration"`` (at
            ``measured_acceleration``) or ``"filtered"`` (no acceleration;
            not with ``adaptation="paper"``).
        filter_bandwidth: lambda of the filtered prediction (rad/s), > 0 and,
            if ``"filtered"``, below the loop's Nyquist rate pi x control_rate.
        restart_on_change: restart the base law's gain and filter when the
            prediction error jumps (a payload) instead of forgetting.
        trajectory: ``"bend_stretch"`` (``amplitude``, ``w``) or ``"multisine"``.
        multisine_period: T (s); the terms are at whole multiples of 1 / T Hz.
        multisine_harmonics: per joint, the multiples k >= 1 (distinct ints).
        multisine_amplitudes: per joint, each term's peak-to-peak amplitude
            (rad); ``simulate`` refuses a motion leaving the joint range.

    Numbers are real numbers, never bools (numpy scalars are fine and stored
    as Python floats / ints); flags are real bools. ``validate`` says which
    field is wrong, its value and what it should be.
    """

    arm: str | None = None
    gravity: bool = True
    muscle_preset: str = "default"
    amplitude: list[float] = field(default_factory=lambda: [math.pi / 2, math.pi / 2])
    w: float = 2.0 * math.pi
    q0: list[float] | None = None
    duration: float = 10.0
    control_rate: float = 1000.0
    substeps: int = 1
    Lambda: list[float] = field(default_factory=lambda: [DEFAULT_LAMBDA, DEFAULT_LAMBDA])
    K: list[float] = field(default_factory=lambda: [DEFAULT_K, DEFAULT_K])
    switching: str = "sat"
    phi: list[float] | None = None
    phi_margin: float = DEFAULT_PHI_MARGIN
    adaptation: str = "base"
    gamma: float | list[float] = 10.0
    xi: float = 100.0
    rls: bool = True
    forgetting: float = 1.0
    theta_bounds: list[float] | None = field(default_factory=lambda: [0.0, 10.0])
    initial_estimates: float | list[float] = 0.8
    measured_acceleration: str = "exact"
    distribution: str = "qp"
    qp_solver: str = "newton"
    criterion: str = "activation2"
    reserves: dict[str, float] = field(default_factory=dict)
    payload: list[tuple[float, float]] = field(default_factory=list)
    muscle_failures: dict[str, float] = field(default_factory=dict)
    noise: dict[str, float] = field(default_factory=lambda: {"q": 0.0, "v": 0.0})
    seed: int = 0
    prediction: str = "acceleration"
    filter_bandwidth: float = 10.0
    restart_on_change: bool = False
    trajectory: str = "bend_stretch"
    multisine_period: float = 5.0
    multisine_harmonics: list[list[int]] = field(default_factory=lambda: [[1, 3, 5], [2, 4, 7]])
    multisine_amplitudes: list[list[float]] = field(
        default_factory=lambda: [[0.8, 0.4, 0.3], [1.2, 0.8, 0.5]]
    )

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        """Check every field and normalise it in place (floats, lists, sorted events).

        Raises:
            ValueError: naming the first unusable field as ``Scenario.<field>``,
                its value and what is expected.

        Warns:
            UserWarning: a payload or muscle-failure time after ``duration``
                (the event would never happen; not an error, since a scenario
                is often shortened with ``replace(duration=...)``).
        """
        if self.arm is not None:
            self.arm = _path_text("arm", self.arm, "a URDF path (str) or None")
        self.gravity = _flag("gravity", self.gravity)
        self.muscle_preset = _muscle_preset(self.muscle_preset)
        self.amplitude = _pair("amplitude", self.amplitude, "rad")
        self.w = _number("w", self.w, "rad/s", low=0.0)
        if self.q0 is not None:
            self.q0 = _pair("q0", self.q0, "rad")
        self.duration = _number("duration", self.duration, "s", low=0.0)
        self.control_rate = _number("control_rate", self.control_rate, "Hz", low=0.0)
        self.substeps = _integer("substeps", self.substeps, minimum=1)
        self.Lambda = _pair("Lambda", self.Lambda, "1/s", low=0.0)
        self.K = _pair("K", self.K, "N m", low=0.0, low_inclusive=True)
        _choice("switching", self.switching, SWITCHING)
        if self.phi is not None:
            self.phi = _pair("phi", self.phi, "rad/s", low=0.0)
        self.phi_margin = _number("phi_margin", self.phi_margin, "", low=1.0)
        _choice("adaptation", self.adaptation, ADAPTATIONS)
        k = 10 if self.adaptation == "paper" else 5
        self.gamma = self._per_estimate("gamma", self.gamma, k, low=0.0)
        if self.adaptation == "paper":
            self.xi = self._per_estimate("xi", self.xi, k, low=0.0)
        else:  # the base law weighs the prediction error with one scalar
            what = f"a number >= 0 (one weight for adaptation={self.adaptation!r})"
            self.xi = _number("xi", self.xi, "", low=0.0, low_inclusive=True, what=what)
        self.rls = _flag("rls", self.rls)
        self.forgetting = _number("forgetting", self.forgetting, "", low=0.0, high=1.0)
        self.theta_bounds = _theta_bounds(self.theta_bounds)
        self.initial_estimates = self._per_estimate("initial_estimates", self.initial_estimates, k)
        _choice("measured_acceleration", self.measured_acceleration, MEASURED_ACCELERATION)
        _choice("distribution", self.distribution, DISTRIBUTIONS)
        if not (isinstance(self.qp_solver, str) and self.qp_solver):
            raise ValueError(
                f"Scenario.qp_solver must be a qpsolvers solver name (str), got {self.qp_solver!r}"
            )
        _choice("criterion", self.criterion, CRITERIA)
        self.reserves = _reserves(self.reserves)
        if self.reserves and self.distribution != "so":
            raise ValueError(
                f"Scenario.reserves {self.reserves!r} are reserve actuators of the static "
                f"optimization: they need distribution='so', got {self.distribution!r}"
            )
        self.payload = _payload(self.payload)
        self.muscle_failures = _muscle_failures(self.muscle_failures)
        if self.muscle_failures and self.distribution == "none":
            raise ValueError(
                f"Scenario.muscle_failures {self.muscle_failures!r} needs muscles "
                "(distribution 'pinv', 'qp' or 'so'), got distribution='none'"
            )
        self.noise = _noise(self.noise)
        self.seed = _integer("seed", self.seed, minimum=0)
        self._validate_identification()
        for t, m in self.payload:
            if t > self.duration:
                _warn(
                    f"Scenario.payload event ({t} s, {m} kg) is after the end of the run "
                    f"(duration = {self.duration} s): it will not happen"
                )
        for name, t in self.muscle_failures.items():
            if t > self.duration:
                _warn(
                    f"Scenario.muscle_failures[{name!r}] at {t} s is after the end of the run "
                    f"(duration = {self.duration} s): it will not happen"
                )

    def _validate_identification(self) -> None:
        """The prediction error's and the desired motion's fields (the last block)."""
        _choice("prediction", self.prediction, PREDICTIONS)
        if self.prediction == "filtered" and self.adaptation == "paper":
            raise ValueError(
                "Scenario.prediction = 'filtered' needs adaptation = 'base' (the paper law's "
                "entries move with the posture, so they have no filtered form), got "
                "adaptation = 'paper'; use prediction = 'acceleration'"
            )
        self.filter_bandwidth = _number("filter_bandwidth", self.filter_bandwidth, "rad/s",
                                        low=0.0)  # fmt: skip
        nyquist = math.pi * self.control_rate
        if self.prediction == "filtered" and not self.filter_bandwidth < nyquist:
            raise ValueError(
                f"Scenario.filter_bandwidth must be below the control loop's Nyquist rate "
                f"pi x control_rate = {nyquist:g} rad/s, got {self.filter_bandwidth!r} rad/s"
            )
        self.restart_on_change = _flag("restart_on_change", self.restart_on_change)
        _choice("trajectory", self.trajectory, TRAJECTORIES)
        try:  # MultiSine's checks, whose messages start with the attribute's name
            motion = MultiSine(self.multisine_period, self.multisine_harmonics,
                               self.multisine_amplitudes)  # fmt: skip
        except ValueError as exc:
            raise ValueError(f"Scenario.multisine_{exc}") from None
        self.multisine_period = motion.period
        self.multisine_harmonics = [list(h) for h in motion.harmonics]
        self.multisine_amplitudes = [list(a) for a in motion.amplitudes]

    def desired_motion(self) -> BendStretch | MultiSine:
        """The desired joint motion of ``trajectory``: ``BendStretch(amplitude, w)`` or
        ``MultiSine(multisine_period, multisine_harmonics, multisine_amplitudes)``,
        both starting at q = 0 (the joint range is checked by ``simulate``)."""
        if self.trajectory == "multisine":
            return MultiSine(self.multisine_period, self.multisine_harmonics,
                             self.multisine_amplitudes)  # fmt: skip
        return BendStretch(amplitude=self.amplitude, w=self.w)

    def _per_estimate(self, name: str, value, k: int, low: float | None = None):
        """A scalar (float) or exactly ``k`` values (list), k set by the adaptation law."""
        bound = _range_text(low, None, True)
        per = f"one per estimate of adaptation={self.adaptation!r}"
        what = f"a number or {k} numbers{bound} ({per})"
        if _is_real(value) or (isinstance(value, np.ndarray) and value.ndim == 0):
            return _number(name, value.item() if isinstance(value, np.ndarray) else value,
                           "", low=low, low_inclusive=True, what=what)  # fmt: skip
        values = _real_sequence(name, value, what)
        if len(values) != k:
            raise ValueError(
                f"Scenario.{name} must be a number or {k} numbers: adaptation="
                f"{self.adaptation!r} needs {k} values, got {len(values)} ({value!r})"
            )
        if low is not None and min(values) < low:
            raise ValueError(f"Scenario.{name} must be {what}, got {value!r}")
        return values

    # ----------------------------------------------------------- constructors
    @classmethod
    def paper(cls, **changes) -> Scenario:
        """The paper's §6 settings as printed (docs/equations.md#bend-stretch-experiment).

        q_d = (pi/4)(1 - cos 2 pi t) on both joints, 10 s, K = 20, sgn switching,
        the ten-entry law (eq. 18) with Gamma^-1 = 0.0015 I and Xi = 0.001 I,
        initial estimates 0.8 x the true P at q = 0, pinv distribution. Choices
        the paper leaves open: Lambda = 20 (docs/control.md), 1 kHz control,
        exact measured acceleration.
        """
        base = cls(
            switching="sgn",
            adaptation="paper",
            gamma=PAPER_GAMMA,
            xi=PAPER_XI,
            rls=False,
            theta_bounds=None,
            distribution="pinv",
        )
        return replace(base, **changes)

    @classmethod
    def recommended(cls, **changes) -> Scenario:
        """What reaches the paper's +-6e-6 rad (docs/control.md) without measuring
        the acceleration, and absorbs a payload without a forgetting factor.

        Base parameters with the Slotine-Li regressor, the composite term with
        an RLS gain on the filtered prediction error (``prediction="filtered"``)
        restarted on a detected change (``restart_on_change``) and weighted
        xi = 1e4 (so that the initial gain's prior fades within a second), a
        boundary layer 1.5 x the discrete bound, 10 kHz control, QP
        distribution.
        """
        base = cls(control_rate=10000.0, xi=1e4, prediction="filtered", restart_on_change=True)
        return replace(base, **changes)

    def replace(self, **changes) -> Scenario:
        """A copy with some fields changed (validated)."""
        return replace(self, **changes)

    # -------------------------------------------------------------- helpers
    def load_arm(self):
        """The ``Arm`` this scenario runs (``biarticular.load_arm``)."""
        from .model import load_arm

        return load_arm(self.arm, gravity=self.gravity)

    def load_muscles(self, arm):
        """The ``MuscleSet`` of this scenario's preset on ``arm``."""
        from .muscles import load_muscles

        return load_muscles(arm, preset=self.muscle_preset)

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict:
        """Plain-Python dict of every field (None values dropped)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "theta_bounds" and value is None:
                value = []  # TOML has no null; [] reads back as None
            if value is None:
                continue
            if f.name == "payload":
                value = [list(item) for item in value]
            out[f.name] = value
        return asdict_safe(out)

    @classmethod
    def from_dict(cls, data: dict, *, source: str = "scenario") -> Scenario:
        """Build from a dict (e.g. parsed TOML), validated.

        Raises:
            ValueError: ``source``, then an unknown key (with close matches and
                the known fields) or the first unusable field's message.
        """
        return cls._from_mapping(data, source, ValueError)

    @classmethod
    def _from_mapping(cls, data, source: str, error: type[ValueError]) -> Scenario:
        # ``error`` is ModelError for files (from_toml, load), ValueError for dicts.
        if not isinstance(data, Mapping):
            raise error(f"{source}: a scenario must be a mapping of fields, got {data!r}")
        known = [f.name for f in fields(cls)]
        unknown = [key for key in data if key not in known]
        if unknown:
            lines = []
            for key in unknown:
                close = difflib.get_close_matches(str(key), known, n=3)
                hint = f" (did you mean {', '.join(map(repr, close))}?)" if close else ""
                lines.append(f"{key!r}{hint}")
            raise error(
                f"{source}: unknown scenario field(s) {'; '.join(lines)}; known fields: "
                f"{', '.join(known)}"
            )
        # Warnings (events after the end) are re-issued with the file's name.
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                scenario = cls(**data)
            except (TypeError, ValueError) as exc:
                raise error(f"{source}: {exc}") from exc
        for w in caught:
            if w.category is UserWarning:
                _warn(f"{source}: {w.message}")
            else:
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        return scenario

    def to_toml(self) -> str:
        """The scenario as TOML text."""
        return tomli_w.dumps(self.to_dict())

    @classmethod
    def from_toml(cls, text: str, *, source: str = "scenario TOML") -> Scenario:
        """Parse TOML text written by ``to_toml`` (or by hand).

        Relative ``arm`` / ``muscle_preset`` paths stay as written (relative
        to the working directory); ``load`` resolves them against the file.

        Raises:
            ModelError: ``source`` and the problem: invalid TOML, an unknown key
                (with close matches) or an unusable field value.
            TypeError: ``text`` is not a str.
        """
        return cls._from_mapping(_parse_toml(text, source), source, ModelError)

    def save(self, path) -> Path:
        """Write the scenario to a TOML file, atomically (a temporary file in the
        same directory, then renamed over ``path``); returns the path.

        Raises:
            OSError: the path cannot be written (the message names it).
        """
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file path (str or pathlib.Path), got {path!r}")
        return write_text(Path(path), self.to_toml())

    @classmethod
    def load(cls, path) -> Scenario:
        """Read a scenario TOML file.

        A relative ``arm`` or ``muscle_preset`` path in the file is taken
        relative to the file's folder and stored absolute.

        Raises:
            ModelError: the file and the problem: missing, a directory,
                unreadable, not UTF-8 text (a binary file), invalid TOML, an
                unknown key (with close matches) or an unusable field value.
            TypeError: ``path`` is not a path.
        """
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be a file path (str or pathlib.Path), got {path!r}")
        path = Path(path)
        if path.is_dir():
            raise ModelError(f"{path}: is a directory, not a scenario file")
        if not path.is_file():
            raise ModelError(f"{path}: no such scenario file")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise ModelError(
                f"{path}: not a scenario TOML file: not UTF-8 text ({exc})"
            ) from exc
        except OSError as exc:
            raise ModelError(f"{path}: cannot read the scenario file: {exc}") from exc
        data = _relative_to(_parse_toml(text, str(path)), path.parent)
        return cls._from_mapping(data, str(path), ModelError)


def _parse_toml(text, source: str) -> dict:
    """``tomllib.loads(text)``, its errors as ``ModelError`` naming ``source``."""
    if not isinstance(text, str):
        raise TypeError(f"text must be TOML text (str), got {type(text).__name__}")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: not valid TOML: {exc}") from exc


def _relative_to(data: dict, folder: Path) -> dict:
    """``data`` with a relative ``arm`` / ``muscle_preset`` path made absolute
    against ``folder`` (a preset name and absolute paths are kept)."""
    data = dict(data)
    for key in ("arm", "muscle_preset"):
        value = data.get(key)
        if not isinstance(value, str) or not value or (key == "muscle_preset" and value in PRESETS):
            continue
        if not Path(value).is_absolute():
            data[key] = os.path.abspath(folder / value)
    return data


def asdict_safe(data: dict) -> dict:
    """Turn numpy scalars / tuples into TOML-friendly Python values."""

    def clean(x):
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple, np.ndarray)):
            return [clean(v) for v in x]
        if isinstance(x, np.generic):
            return x.item()
        return x

    return clean(data)


# --------------------------------------------------------------- field checks
# Each returns the normalised value or raises a ValueError that names the field
# as ``Scenario.<field>``, shows the value and says what is expected.


def _is_real(value) -> bool:
    """A real number that is not a bool (``numbers.Real`` counts True as 1)."""
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _range_text(low, high, low_inclusive: bool) -> str:
    if low is not None and high is not None:
        return f" in {'[' if low_inclusive else '('}{low:g}, {high:g}]"
    if low is not None:
        return f" {'>=' if low_inclusive else '>'} {low:g}"
    return ""


def _number(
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
    expected = what or "a number" + _range_text(low, high, low_inclusive)
    if unit:
        expected += f" ({unit})"
    if not (_is_real(value) and math.isfinite(value)):
        raise ValueError(f"Scenario.{name} must be {expected}, got {value!r}")
    x = float(value)
    too_low = low is not None and (x < low if low_inclusive else x <= low)
    if too_low or (high is not None and x > high):
        raise ValueError(f"Scenario.{name} must be {expected}, got {value!r}")
    return x


def _real_sequence(name: str, value, what: str) -> list[float]:
    """A list / tuple / 1-D array of finite reals (no bools, no strings) as floats."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        items = value.tolist()
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise ValueError(f"Scenario.{name} must be {what}, got {value!r}")
    for x in items:
        if not (_is_real(x) and math.isfinite(x)):
            raise ValueError(f"Scenario.{name} must be {what}, got {value!r} (entry {x!r})")
    return [float(x) for x in items]


def _pair(
    name: str, value, unit: str, *, low: float | None = None, low_inclusive: bool = False
) -> list[float]:
    """One value per joint: a scalar (broadcast) or exactly 2 values, as 2 floats."""
    bound = _range_text(low, None, low_inclusive)
    what = f"a number or 2 numbers{bound} ({unit}, one per joint)"
    if _is_real(value) or (isinstance(value, np.ndarray) and value.ndim == 0):
        x = value.item() if isinstance(value, np.ndarray) else value
        values = [_number(name, x, unit, low=low, low_inclusive=low_inclusive, what=what)] * 2
    else:
        values = _real_sequence(name, value, what)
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


def _integer(name: str, value, *, minimum: int) -> int:
    if not (isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))):
        raise ValueError(f"Scenario.{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise ValueError(f"Scenario.{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _flag(name: str, value) -> bool:
    # Only real booleans: "no" or "false" (a typo in a TOML file) are truthy.
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"Scenario.{name} must be True or False (a bool), got {value!r}")
    return bool(value)


def _choice(name: str, value, options: tuple[str, ...]) -> None:
    if not (isinstance(value, str) and value in options):
        close = difflib.get_close_matches(value, options, n=1) if isinstance(value, str) else []
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"Scenario.{name} must be one of {options}, got {value!r}{hint}")


def _path_text(name: str, value, what: str) -> str:
    if isinstance(value, os.PathLike):
        value = os.fspath(value)  # stored as str: TOML has no path type
    if not (isinstance(value, str) and value):
        raise ValueError(f"Scenario.{name} must be {what}, got {value!r}")
    return value


def _muscle_preset(value) -> str:
    what = f"one of {tuple(PRESETS)} or the path of an existing .toml muscle file"
    value = _path_text("muscle_preset", value, what)
    if value in PRESETS:
        return value
    if not value.endswith(".toml"):
        close = difflib.get_close_matches(value, tuple(PRESETS), n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"Scenario.muscle_preset must be {what}, got {value!r}{hint}")
    if not Path(value).is_file():
        raise ValueError(f"Scenario.muscle_preset: no such muscle file {value!r} ({what})")
    return value


def _theta_bounds(value) -> list[float] | None:
    what = "[lower, upper] factors of the URDF's theta (lower <= upper), or None / []"
    if value is None:
        return None
    bounds = _real_sequence("theta_bounds", value, what)
    if not bounds:
        return None  # TOML spelling of "no projection"
    if len(bounds) != 2 or not bounds[0] <= bounds[1]:
        raise ValueError(f"Scenario.theta_bounds must be {what}, got {value!r}")
    return bounds


def _payload(value) -> list[tuple[float, float]]:
    what = "a list of (time s, mass kg) pairs with time >= 0 and mass >= 0"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, (list, tuple)):
        raise ValueError(f"Scenario.payload must be {what}, got {value!r}")
    events = []
    for i, item in enumerate(value):
        ok = isinstance(item, (list, tuple, np.ndarray)) and len(item) == 2
        t, m = (item[0], item[1]) if ok else (None, None)
        ok = ok and all(_is_real(x) and math.isfinite(x) and x >= 0 for x in (t, m))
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


def _muscle_failures(value) -> dict[str, float]:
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
        if not (_is_real(t) and math.isfinite(t) and t >= 0):
            raise ValueError(
                f"Scenario.muscle_failures[{name!r}] must be a time >= 0 s, got {t!r}"
            )
        failures[name] = float(t)
    return failures


def _reserves(value) -> dict[str, float]:
    what = ("a {joint name: optimal torque N m} mapping, torques > 0 (the joint names are "
            "checked against the arm when the run starts)")
    if not isinstance(value, Mapping):
        raise ValueError(f"Scenario.reserves must be {what}, got {value!r}")
    reserves = {}
    for joint, torque in value.items():
        if not (isinstance(joint, str) and joint):
            raise ValueError(f"Scenario.reserves must be {what}, got the key {joint!r}")
        if not (_is_real(torque) and math.isfinite(torque) and torque > 0):
            raise ValueError(
                f"Scenario.reserves[{joint!r}] must be an optimal torque > 0 (N m), got {torque!r}"
            )
        reserves[joint] = float(torque)
    return reserves


def _noise(value) -> dict[str, float]:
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
        if not (_is_real(x) and math.isfinite(x) and x >= 0):
            raise ValueError(
                f"Scenario.noise[{key!r}] must be a standard deviation >= 0 ({unit}), got {x!r}"
            )
        noise[key] = float(x)
    return noise


def _warn(message: str) -> None:
    """``UserWarning`` pointed at the first caller outside this module and dataclasses."""
    internal = {__file__, dataclasses.__file__}
    level, frame = 2, sys._getframe(1)  # stacklevel 2 is the frame that called _warn
    while frame is not None and (
        frame.f_code.co_filename in internal or frame.f_code.co_filename.startswith("<")
    ):
        level += 1
        frame = frame.f_back
    warnings.warn(message, UserWarning, stacklevel=level)


__all__ = ["DISTRIBUTIONS", "MEASURED_ACCELERATION", "TRAJECTORIES", "Scenario"]
