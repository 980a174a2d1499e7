"""Every knob of a closed-loop run, and its TOML form.

``Scenario.paper()`` is the paper's §6 set-up (EQUATIONS.md §7) as printed: sgn
switching, the ten-entry law with Gamma^-1 = 0.0015 I and Xi = 0.001 I, 1 kHz.
It does not work in a sampled loop (docs/control.md). ``Scenario.recommended()``
is the configuration that reaches the paper's tracking error: base parameters,
RLS composite term, boundary layer just above the discrete bound, 10 kHz.

TOML: ``Scenario.load(path)`` / ``scenario.save(path)`` /
``Scenario.from_toml(text)`` / ``scenario.to_toml()``. Field names are the
public API; ``None`` values are left out of the file (TOML has no null).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np
import tomli_w

from .adaptation import ADAPTATIONS, PAPER_GAMMA, PAPER_XI
from .control import DEFAULT_K, DEFAULT_LAMBDA, DEFAULT_PHI_MARGIN, SWITCHING
from .errors import ModelError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

DISTRIBUTIONS = ("pinv", "qp", "none")
MEASURED_ACCELERATION = ("exact", "difference")


@dataclass
class Scenario:
    """One closed-loop experiment (SI units, radians, seconds, Hz).

    Attributes:
        arm: URDF path; None for the project's arm.
        gravity: gravity in the plane of motion (False: horizontal-plane mode).
        muscle_preset: ``load_muscles`` preset, ``"default"`` or ``"paper"``.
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
        gamma: tracking adaptation gain, a scalar or one per estimate (the
            paper: Gamma^-1 = 0.0015).
        xi: prediction-error gain (the paper: Xi = 0.001); 0 disables it.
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
        distribution: ``"pinv"`` (eq. 25-26) | ``"qp"`` | ``"none"`` (ideal
            joint-torque actuators, no muscles).
        qp_solver: qpsolvers name for the QP distributor.
        payload: list of (time s, mass kg): from that time on a point mass at
            the hand (0 drops it). The controller is not told.
        muscle_failures: {muscle name: time s}: from then on the muscle makes
            no force, and the QP distributor is told to leave it out.
        noise: {"q": std rad, "v": std rad/s} of Gaussian measurement noise.
        seed: random seed of the noise.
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
    qp_solver: str = "osqp"
    payload: list[tuple[float, float]] = field(default_factory=list)
    muscle_failures: dict[str, float] = field(default_factory=dict)
    noise: dict[str, float] = field(default_factory=lambda: {"q": 0.0, "v": 0.0})
    seed: int = 0

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------ checks
    def validate(self) -> None:
        """Raise ``ValueError`` naming the first field that is not usable."""

        def pair(name: str, positive: bool = True, allow_zero: bool = False) -> list[float]:
            value = getattr(self, name)
            arr = np.broadcast_to(np.asarray(value, dtype=float), (2,)) if _numeric(value) else None
            if arr is None or not np.all(np.isfinite(arr)):
                raise ValueError(f"Scenario.{name} must be a number or 2 numbers, got {value!r}")
            if positive and (np.any(arr < 0) if allow_zero else np.any(arr <= 0)):
                raise ValueError(f"Scenario.{name} must be positive, got {value!r}")
            return [float(x) for x in arr]

        def choice(name: str, options: tuple[str, ...]) -> None:
            if getattr(self, name) not in options:
                raise ValueError(
                    f"Scenario.{name} must be one of {options}, got {getattr(self, name)!r}"
                )

        def positive(name: str) -> None:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"Scenario.{name} must be a positive number, got {value!r}")

        self.amplitude = pair("amplitude", positive=False)
        self.Lambda = pair("Lambda")
        self.K = pair("K", allow_zero=True)
        if self.phi is not None:
            self.phi = pair("phi")
        if self.q0 is not None:
            self.q0 = pair("q0", positive=False)
        positive("w")
        positive("duration")
        positive("control_rate")
        if not (isinstance(self.substeps, int) and self.substeps >= 1):
            raise ValueError(f"Scenario.substeps must be an integer >= 1, got {self.substeps!r}")
        if not self.phi_margin > 1.0:
            raise ValueError(f"Scenario.phi_margin must be > 1, got {self.phi_margin!r}")
        choice("switching", SWITCHING)
        choice("adaptation", ADAPTATIONS)
        choice("distribution", DISTRIBUTIONS)
        choice("measured_acceleration", MEASURED_ACCELERATION)
        if not 0.0 < self.forgetting <= 1.0:
            raise ValueError(f"Scenario.forgetting must be in (0, 1], got {self.forgetting!r}")
        if not (_numeric(self.xi) and float(self.xi) >= 0):
            raise ValueError(f"Scenario.xi must be a non-negative number, got {self.xi!r}")
        if not (_numeric(self.gamma) and np.all(np.asarray(self.gamma, dtype=float) >= 0)):
            raise ValueError(f"Scenario.gamma must be non-negative number(s), got {self.gamma!r}")
        if self.theta_bounds is not None and len(self.theta_bounds) == 0:
            self.theta_bounds = None  # TOML spelling of "no projection"
        if self.theta_bounds is not None:
            tb = list(self.theta_bounds)
            if len(tb) != 2 or not tb[0] <= tb[1]:
                raise ValueError(
                    "Scenario.theta_bounds must be [lower, upper] factors, "
                    f"got {self.theta_bounds!r}"
                )
            self.theta_bounds = [float(tb[0]), float(tb[1])]
        if not _numeric(self.initial_estimates):
            raise ValueError(
                "Scenario.initial_estimates must be a scale or a vector, "
                f"got {self.initial_estimates!r}"
            )
        if np.ndim(self.initial_estimates) == 1:
            k = 10 if self.adaptation == "paper" else 5
            if len(self.initial_estimates) != k:
                raise ValueError(
                    f"Scenario.initial_estimates: adaptation={self.adaptation!r} needs {k} "
                    f"values, got {len(self.initial_estimates)}"
                )
        events = []
        for item in self.payload:
            if len(item) != 2:
                raise ValueError(
                    f"Scenario.payload entries must be (time s, mass kg), got {item!r}"
                )
            t, m = float(item[0]), float(item[1])
            if not (math.isfinite(t) and t >= 0 and math.isfinite(m) and m >= 0):
                raise ValueError(
                    f"Scenario.payload entry {item!r}: need time >= 0 s and mass >= 0 kg"
                )
            events.append((t, m))
        self.payload = sorted(events)
        failures = {}
        for name, t in dict(self.muscle_failures).items():
            if not (isinstance(t, (int, float)) and math.isfinite(t) and t >= 0):
                raise ValueError(
                    f"Scenario.muscle_failures[{name!r}] must be a time >= 0 s, got {t!r}"
                )
            failures[str(name)] = float(t)
        self.muscle_failures = failures
        if self.muscle_failures and self.distribution == "none":
            raise ValueError("Scenario.muscle_failures needs muscles (distribution 'pinv' or 'qp')")
        noise = dict(self.noise)
        unknown = set(noise) - {"q", "v"}
        if unknown:
            raise ValueError(f"Scenario.noise keys are 'q' and 'v', got {sorted(unknown)}")
        for key in ("q", "v"):
            value = float(noise.get(key, 0.0))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"Scenario.noise[{key!r}] must be a standard deviation >= 0")
            noise[key] = value
        self.noise = noise

    # ----------------------------------------------------------- constructors
    @classmethod
    def paper(cls, **changes) -> Scenario:
        """The paper's §6 settings as printed (EQUATIONS.md §7).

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
        """What reaches the paper's +-6e-6 rad (docs/control.md).

        Base parameters with the Slotine-Li regressor, the composite term with
        an RLS gain, a boundary layer 1.5 x the discrete bound, 10 kHz control,
        QP distribution.
        """
        return replace(cls(control_rate=10000.0), **changes)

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
        """Build from a dict (e.g. parsed TOML); unknown keys are an error."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError(
                f"{source}: unknown scenario field(s) {unknown}; known: {sorted(known)}"
            )
        kwargs = dict(data)
        if "payload" in kwargs:
            kwargs["payload"] = [tuple(item) for item in kwargs["payload"]]
        try:
            return cls(**kwargs)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: {exc}") from exc

    def to_toml(self) -> str:
        """The scenario as TOML text."""
        return tomli_w.dumps(self.to_dict())

    @classmethod
    def from_toml(cls, text: str, *, source: str = "scenario TOML") -> Scenario:
        """Parse TOML text written by ``to_toml`` (or by hand)."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ModelError(f"{source}: not valid TOML: {exc}") from exc
        return cls.from_dict(data, source=source)

    def save(self, path) -> Path:
        """Write the scenario to a TOML file; returns the path."""
        path = Path(path)
        path.write_text(self.to_toml(), encoding="utf-8")
        return path

    @classmethod
    def load(cls, path) -> Scenario:
        """Read a scenario TOML file (``ModelError`` if missing or not TOML)."""
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: no such scenario file")
        return cls.from_toml(path.read_text(encoding="utf-8"), source=str(path))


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


def _numeric(value) -> bool:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return arr.ndim <= 1 and bool(np.all(np.isfinite(arr)))


__all__ = ["DISTRIBUTIONS", "MEASURED_ACCELERATION", "Scenario"]
