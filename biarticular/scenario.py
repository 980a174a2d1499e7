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

import copy
import dataclasses
import difflib
import math
import os
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import tomli_w

from . import scenario_fields as check
from ._files import write_text
from .adaptation import ADAPTATIONS, PAPER_GAMMA, PAPER_XI, PREDICTIONS
from .control import DEFAULT_K, DEFAULT_LAMBDA, DEFAULT_PHI_MARGIN, SWITCHING
from .errors import ModelError
from .muscles import PRESETS
from .static_optimization import CRITERIA
from .trajectory import BendStretch, MultiSine

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

DISTRIBUTIONS = ("pinv", "qp", "so", "none")
MEASURED_ACCELERATION = ("exact", "difference")
TRAJECTORIES = ("bend_stretch", "multisine")
ACTUATIONS = ("force", "muscle")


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
        actuation: ``"force"`` (the muscles are ideal force sources: the
            distributed forces are applied exactly, the paper's set-up) or
            ``"muscle"`` (the static optimization's activations become
            excitations through the inverse of the activation dynamics, and
            the plant integrates its muscles' activations and applies their
            Hill forces; needs ``distribution="so"``; docs/control.md,
            "Muscle mode").
        plant_muscles: with ``actuation="muscle"``, the plant's own muscles
            when they differ from the controller's (who is not told): the path
            of a muscle file, or {parameter: scale} of the controller's (e.g.
            ``{"f_max": 0.9}``; ``scenario_fields.PLANT_MUSCLE_PARAMETERS``);
            None for the same muscles.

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
    actuation: str = "force"
    plant_muscles: str | dict[str, float] | None = None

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
            self.arm = check.path_text("arm", self.arm, "a URDF path (str) or None")
            if self.arm.lower().endswith((".osim", ".toml")):
                # an imported model (biarticular.osim) has no closed forms and no
                # controller yet: say so here, not as a URDF parser's error
                raise ValueError(
                    f"Scenario.arm: {self.arm!r} is an OpenSim model or an imported muscle "
                    "file; the closed loop runs on a planar two-link URDF only for now "
                    "(an imported model works with import_osim, StaticOptimization, "
                    "biarticular verify --osim and biarticular export --from)")
        self.gravity = check.flag("gravity", self.gravity)
        self.muscle_preset = check.muscle_preset(self.muscle_preset)
        self.amplitude = check.pair("amplitude", self.amplitude, "rad")
        self.w = check.number("w", self.w, "rad/s", low=0.0)
        if self.q0 is not None:
            self.q0 = check.pair("q0", self.q0, "rad")
        self.duration = check.number("duration", self.duration, "s", low=0.0)
        self.control_rate = check.number("control_rate", self.control_rate, "Hz", low=0.0)
        self.substeps = check.integer("substeps", self.substeps, minimum=1)
        self.Lambda = check.pair("Lambda", self.Lambda, "1/s", low=0.0)
        self.K = check.pair("K", self.K, "N m", low=0.0, low_inclusive=True)
        check.choice("switching", self.switching, SWITCHING)
        if self.phi is not None:
            self.phi = check.pair("phi", self.phi, "rad/s", low=0.0)
        self.phi_margin = check.number("phi_margin", self.phi_margin, "", low=1.0)
        check.choice("adaptation", self.adaptation, ADAPTATIONS)
        k = 10 if self.adaptation == "paper" else 5
        self.gamma = self._per_estimate("gamma", self.gamma, k, low=0.0)
        if self.adaptation == "paper":
            self.xi = self._per_estimate("xi", self.xi, k, low=0.0)
        else:  # the base law weighs the prediction error with one scalar
            what = f"a number >= 0 (one weight for adaptation={self.adaptation!r})"
            self.xi = check.number("xi", self.xi, "", low=0.0, low_inclusive=True, what=what)
        self.rls = check.flag("rls", self.rls)
        self.forgetting = check.number("forgetting", self.forgetting, "", low=0.0, high=1.0)
        self.theta_bounds = check.theta_bounds(self.theta_bounds)
        self.initial_estimates = self._per_estimate("initial_estimates", self.initial_estimates, k)
        check.choice("measured_acceleration", self.measured_acceleration, MEASURED_ACCELERATION)
        check.choice("distribution", self.distribution, DISTRIBUTIONS)
        if not (isinstance(self.qp_solver, str) and self.qp_solver):
            raise ValueError(
                f"Scenario.qp_solver must be a qpsolvers solver name (str), got {self.qp_solver!r}"
            )
        check.choice("criterion", self.criterion, CRITERIA)
        self.reserves = check.reserves(self.reserves)
        if self.reserves and self.distribution != "so":
            raise ValueError(
                f"Scenario.reserves {self.reserves!r} are reserve actuators of the static "
                f"optimization: they need distribution='so', got {self.distribution!r}"
            )
        self.payload = check.payload(self.payload)
        self.muscle_failures = check.muscle_failures(self.muscle_failures)
        if self.muscle_failures and self.distribution == "none":
            raise ValueError(
                f"Scenario.muscle_failures {self.muscle_failures!r} needs muscles "
                "(distribution 'pinv', 'qp' or 'so'), got distribution='none'"
            )
        self.noise = check.noise(self.noise)
        self.seed = check.integer("seed", self.seed, minimum=0)
        self._validate_identification()
        self._validate_actuation()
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
        check.choice("prediction", self.prediction, PREDICTIONS)
        if self.prediction == "filtered" and self.adaptation == "paper":
            raise ValueError(
                "Scenario.prediction = 'filtered' needs adaptation = 'base' (the paper law's "
                "entries move with the posture, so they have no filtered form), got "
                "adaptation = 'paper'; use prediction = 'acceleration'"
            )
        self.filter_bandwidth = check.number("filter_bandwidth", self.filter_bandwidth, "rad/s",
                                        low=0.0)  # fmt: skip
        nyquist = math.pi * self.control_rate
        if self.prediction == "filtered" and not self.filter_bandwidth < nyquist:
            raise ValueError(
                f"Scenario.filter_bandwidth must be below the control loop's Nyquist rate "
                f"pi x control_rate = {nyquist:g} rad/s, got {self.filter_bandwidth!r} rad/s"
            )
        self.restart_on_change = check.flag("restart_on_change", self.restart_on_change)
        check.choice("trajectory", self.trajectory, TRAJECTORIES)
        try:  # MultiSine's checks, whose messages start with the attribute's name
            motion = MultiSine(self.multisine_period, self.multisine_harmonics,
                               self.multisine_amplitudes)  # fmt: skip
        except ValueError as exc:
            raise ValueError(f"Scenario.multisine_{exc}") from None
        self.multisine_period = motion.period
        self.multisine_harmonics = [list(h) for h in motion.harmonics]
        self.multisine_amplitudes = [list(a) for a in motion.amplitudes]

    def _validate_actuation(self) -> None:
        """``actuation`` and ``plant_muscles`` (muscle mode needs the static optimization)."""
        check.choice("actuation", self.actuation, ACTUATIONS)
        self.plant_muscles = check.plant_muscles(self.plant_muscles)
        if self.actuation == "muscle" and self.distribution != "so":
            why = {
                "pinv": "the pseudo-inverse's forces can be negative or exceed F_max, so they "
                        "have no activations in [0, 1]",
                "qp": "the force QP knows no Hill model, so its forces have no activations "
                      "in [0, 1] at the muscles' fibre state",
                "none": "there are no muscles",
            }[self.distribution]
            raise ValueError(
                f"Scenario.actuation = 'muscle' needs distribution = 'so' (the static "
                f"optimization's activations drive the muscles), got Scenario.distribution = "
                f"{self.distribution!r}: {why}"
            )
        if self.plant_muscles is not None and self.actuation != "muscle":
            raise ValueError(
                f"Scenario.plant_muscles {self.plant_muscles!r} sets the plant's own muscles, "
                f"which only muscle mode has: it needs actuation = 'muscle', got "
                f"Scenario.actuation = {self.actuation!r}"
            )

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
        bound = check.range_text(low, None, True)
        per = f"one per estimate of adaptation={self.adaptation!r}"
        what = f"a number or {k} numbers{bound} ({per})"
        if check.is_real(value) or (isinstance(value, np.ndarray) and value.ndim == 0):
            return check.number(name, value.item() if isinstance(value, np.ndarray) else value,
                           "", low=low, low_inclusive=True, what=what)  # fmt: skip
        values = check.real_sequence(name, value, what)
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

    def load_plant_muscles(self, arm, muscles):
        """The plant's ``MuscleSet`` in muscle mode: ``muscles`` (the controller's),
        another muscle file, or ``muscles`` with scaled parameters (``plant_muscles``)."""
        from .muscles import load_muscles

        if self.plant_muscles is None:
            return muscles
        if isinstance(self.plant_muscles, str):
            return load_muscles(arm, preset=self.plant_muscles)
        plant = copy.copy(muscles)
        for name, scale in self.plant_muscles.items():
            setattr(plant, name, np.asarray(getattr(muscles, name), dtype=float) * scale)
        return plant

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
    for key in ("arm", "muscle_preset", "plant_muscles"):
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


__all__ = ["ACTUATIONS", "DISTRIBUTIONS", "MEASURED_ACCELERATION", "TRAJECTORIES", "Scenario"]
