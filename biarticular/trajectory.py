"""Desired joint motions.

The paper's bend-stretch movement (its §6.3;
docs/equations.md#bend-stretch-experiment) is, per joint,

    q_d(t) = q_0 + (A / 2) (1 - cos(w t))

with A the peak-to-peak amplitude (rad): it starts at rest at q_0, reaches
q_0 + A at t = pi / w and comes back at t = 2 pi / w. Its derivatives are exact:

    q_d'(t)  = (A / 2) w sin(w t)
    q_d''(t) = (A / 2) w^2 cos(w t)

The paper uses A = pi/2 on both joints (0 -> 90 deg -> 0) and "frequency 2 pi",
read as w = 2 pi rad/s (a 1 s period).

It moves both joints in step, which leaves two base parameters hard to tell
apart (docs/experiments.md). ``MultiSine`` is an exciting motion for
identification: per joint j a sum of bend-stretch terms at whole multiples k of
a base frequency 1 / T,

    q_d,j(t) = q_0,j + sum_i (A_ji / 2) (1 - cos(w_ji t)),   w_ji = 2 pi k_ji / T

periodic with period T, band-limited to max k / T Hz, starting at rest at
q_0 (every velocity term is a sine), with exact derivatives
(docs/equations.md#multi-sine-motion).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from ._jit import kernel
from ._validation import as_array, as_number, as_per

#: Samples per period of the fastest term of a ``MultiSine`` when its range is
#: computed (``MultiSine.joint_range``): the extremes are then found to
#: (pi / 1000)^2 / 2 = 5e-6 of that term's amplitude.
RANGE_SAMPLES = 1000


@dataclass(frozen=True)
class DesiredState:
    """Desired joint positions (rad), velocities (rad/s), accelerations (rad/s^2).

    Each array has shape ``t.shape + (2,)``.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray


@dataclass(frozen=True)
class BendStretch:
    """The bend-stretch motion q_d = q_0 + (A/2)(1 - cos(w t)) per joint.

    Attributes:
        amplitude: (2,) peak-to-peak amplitude A per joint (rad); a scalar
            applies to both joints. The paper: pi/2.
        w: angular frequency (rad/s), > 0. The paper: 2 pi.
        offset: (2,) starting posture q_0 (rad).
    """

    amplitude: np.ndarray = field(default_factory=lambda: np.full(2, math.pi / 2))
    w: float = 2.0 * math.pi
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        amp = as_per("amplitude", self.amplitude, 2)
        off = as_per("offset", self.offset, 2)
        w = as_array("w", self.w)
        if w.shape != ():
            raise ValueError(f"w must be one angular frequency in rad/s, got shape {w.shape}")
        w = float(w)
        if not w > 0.0:
            raise ValueError(f"w must be a positive angular frequency in rad/s, got {w}")
        object.__setattr__(self, "amplitude", amp)
        object.__setattr__(self, "offset", off)
        object.__setattr__(self, "w", w)

    @property
    def period(self) -> float:
        """One bend-stretch cycle, 2 pi / w (s)."""
        return 2.0 * math.pi / self.w

    def __call__(self, t) -> DesiredState:
        """Desired state at time(s) ``t`` (s, any shape): arrays of shape t.shape + (2,).

        The batched numpy form; one time at a time goes through the compiled
        ``bend_stretch_rows`` (``sample``), since numpy's per-call cost on (2,)
        arrays is most of a control period's budget.
        """
        t = as_array("t", t)
        wt = self.w * t[..., None]
        half = 0.5 * self.amplitude
        return DesiredState(
            q=self.offset + half * (1.0 - np.cos(wt)),
            v=half * self.w * np.sin(wt),
            a=half * self.w**2 * np.cos(wt),
        )

    def position(self, t) -> np.ndarray:
        """q_d(t) (rad), shape t.shape + (2,)."""
        return self(t).q

    def velocity(self, t) -> np.ndarray:
        """q_d'(t) (rad/s), shape t.shape + (2,)."""
        return self(t).v

    def acceleration(self, t) -> np.ndarray:
        """q_d''(t) (rad/s^2), shape t.shape + (2,)."""
        return self(t).a

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q_d', q_d'') at one scalar time t (s), each (2,): ``sample_rows``' rows.

        Raises:
            TypeError: t is not a real number (None, a str, a bool, an array).
            ValueError: t is not finite.
        """
        t = as_number("t", t, what="one time in s (a real number)")
        q_d, v_d, a_d = self.sample_rows(t)
        return q_d, v_d, a_d

    def sample_rows(self, t: float) -> np.ndarray:
        """(3, 2) rows q_d, q_d', q_d'' at one time t (s, a float): the control loop's
        path, the compiled ``bend_stretch_rows``."""
        return bend_stretch_rows(t, self.w, self.offset, self.amplitude)


@kernel
def bend_stretch_rows(t: float, w: float, offset, amplitude) -> np.ndarray:
    """(3, 2) rows q_d, q_d', q_d'' of the bend-stretch motion at time t (compiled).

    The single-time form of ``BendStretch.__call__`` (module docstring's
    formulas), for a float t (s), w (rad/s) and (2,) float64 offset, amplitude:
    two implementations, this one for the loop, that one batched over times.
    """
    wt = w * t
    c, s = math.cos(wt), math.sin(wt)
    out = np.empty((3, 2))
    for j in range(2):
        half = 0.5 * amplitude[j]
        out[0, j] = offset[j] + half * (1.0 - c)
        out[1, j] = half * (w * s)
        out[2, j] = half * (w**2 * c)
    return out



@dataclass(frozen=True)
class MultiSine:
    """A periodic multi-sine q_d,j = q_0,j + sum_i (A_ji / 2)(1 - cos(2 pi k_ji t / T)).

    Attributes:
        period: T (s), > 0: the motion repeats every T s.
        harmonics: per joint, the whole multiples k_ji >= 1 of 1 / T (Hz) of
            its terms (2 lists, distinct integers within a joint).
        amplitudes: per joint, the peak-to-peak amplitude A_ji of each term
            (rad; as many as that joint's harmonics). A term alone goes from
            q_0 to q_0 + A and back, like the bend-stretch.
        offset: (2,) starting posture q_0 (rad).

    Raises:
        ValueError: naming the attribute: a non-positive period, a harmonic
            that is not a whole number >= 1 or repeats, or amplitudes that do
            not match the harmonics.
    """

    period: float = 5.0
    harmonics: tuple = ((1, 3, 5), (2, 4, 7))
    amplitudes: tuple = ((0.8, 0.4, 0.3), (1.2, 0.8, 0.5))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self) -> None:
        period = self.period
        if not (isinstance(period, numbers.Real) and not isinstance(period, (bool, np.bool_))
                and math.isfinite(period) and period > 0.0):  # fmt: skip
            raise ValueError(f"period must be a number > 0 (s), got {period!r}")
        period = float(period)
        harmonics, amplitudes = _terms(self.harmonics, self.amplitudes)
        off = np.broadcast_to(as_array("offset", self.offset), (2,)).copy()
        object.__setattr__(self, "period", period)
        object.__setattr__(self, "harmonics", harmonics)
        object.__setattr__(self, "amplitudes", amplitudes)
        object.__setattr__(self, "offset", off)
        # (2, m) padded tables for the kernel: angular frequencies (rad/s) and
        # half amplitudes (rad); a missing term has amplitude 0.
        m = max(len(h) for h in harmonics)
        w, half = np.zeros((2, m)), np.zeros((2, m))
        for j in range(2):
            for i, (k, amp) in enumerate(zip(harmonics[j], amplitudes[j], strict=True)):
                w[j, i], half[j, i] = 2.0 * math.pi * k / period, 0.5 * amp
        object.__setattr__(self, "_w", w)
        object.__setattr__(self, "_half", half)

    @property
    def bandwidth(self) -> float:
        """The fastest term's frequency, max k / T (Hz)."""
        return max(max(h) for h in self.harmonics) / self.period

    def __call__(self, t) -> DesiredState:
        """Desired state at time(s) ``t`` (s, any shape): arrays of shape t.shape + (2,).

        The batched numpy form; one time at a time goes through the compiled
        ``multisine_rows`` (``sample_rows``), as for ``BendStretch``.
        """
        t = as_array("t", t)
        wt = t[..., None, None] * self._w  # (..., 2, m)
        return DesiredState(
            q=self.offset + np.sum(self._half * (1.0 - np.cos(wt)), axis=-1),
            v=np.sum(self._half * self._w * np.sin(wt), axis=-1),
            a=np.sum(self._half * self._w**2 * np.cos(wt), axis=-1),
        )

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, q_d', q_d'') at one scalar time t (s), each (2,): ``sample_rows``' rows."""
        q_d, v_d, a_d = self.sample_rows(float(t))
        return q_d, v_d, a_d

    def sample_rows(self, t: float) -> np.ndarray:
        """(3, 2) rows q_d, q_d', q_d'' at one time t (s, a float): the control loop's
        path, the compiled ``multisine_rows``."""
        return multisine_rows(t, self.offset, self._w, self._half)

    def joint_range(self) -> tuple[np.ndarray, np.ndarray]:
        """(min, max) of q_d per joint over one period, each (2,) rad, from
        ``RANGE_SAMPLES`` samples per period of the fastest term."""
        n = RANGE_SAMPLES * max(max(h) for h in self.harmonics)
        q = self(np.linspace(0.0, self.period, n + 1)).q
        return q.min(axis=0), q.max(axis=0)

    def check_range(self, q_min, q_max, name: str = "amplitudes") -> None:
        """Raise ``ValueError`` naming ``name`` if q_d leaves [q_min, q_max] (2,) rad."""
        low, high = self.joint_range()
        q_min, q_max = np.asarray(q_min, dtype=float), np.asarray(q_max, dtype=float)
        for j in range(2):
            if low[j] < q_min[j] or high[j] > q_max[j]:
                raise ValueError(
                    f"{name}: the multi-sine moves joint {j + 1} over [{low[j]:.4g}, "
                    f"{high[j]:.4g}] rad, outside its range [{q_min[j]:.4g}, {q_max[j]:.4g}] "
                    f"rad (harmonics {list(self.harmonics[j])}, amplitudes "
                    f"{list(self.amplitudes[j])}, starting at {self.offset[j]:.4g} rad)"
                )


def _terms(harmonics, amplitudes) -> tuple[tuple, tuple]:
    """(harmonics, amplitudes) as 2 tuples of ints and 2 tuples of floats, checked
    (each message starts with the attribute's name, which ``Scenario`` prefixes)."""
    per_joint = []
    for name, value in (("harmonics", harmonics), ("amplitudes", amplitudes)):
        value = value.tolist() if isinstance(value, np.ndarray) else value
        if not (isinstance(value, (list, tuple)) and len(value) == 2 and all(
                isinstance(x, (list, tuple, np.ndarray)) for x in value)):  # fmt: skip
            raise ValueError(f"{name} must be 2 lists, one per joint, got {value!r}")
        per_joint.append([x.tolist() if isinstance(x, np.ndarray) else list(x) for x in value])
    out_h, out_a = [], []
    for j, (h, a) in enumerate(zip(*per_joint, strict=True)):
        whole = all(isinstance(k, numbers.Integral) and not isinstance(k, (bool, np.bool_))
                    and k >= 1 for k in h)  # fmt: skip
        if not (h and whole and len(set(h)) == len(h)):
            raise ValueError(
                f"harmonics must be 2 lists of distinct whole numbers >= 1, got joint {j + 1}: "
                f"{h!r} (in {harmonics!r})"
            )
        real = all(isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))
                   and math.isfinite(x) for x in a)  # fmt: skip
        if not (real and len(a) == len(h)):
            raise ValueError(
                f"amplitudes must be 2 lists of finite numbers (rad), one per harmonic: joint "
                f"{j + 1} has {len(h)} harmonics and amplitudes {a!r} (in {amplitudes!r})"
            )
        out_h.append(tuple(int(k) for k in h))
        out_a.append(tuple(float(x) for x in a))
    return tuple(out_h), tuple(out_a)


@kernel
def multisine_rows(t: float, offset, w, half) -> np.ndarray:
    """(3, 2) rows q_d, q_d', q_d'' of the multi-sine at time t (compiled).

    The single-time form of ``MultiSine.__call__`` for a float t (s), the (2,)
    offset (rad) and the (2, m) tables of angular frequencies w (rad/s) and
    half amplitudes (rad): two implementations, this one for the loop, that
    one batched over times.
    """
    out = np.zeros((3, 2))
    for j in range(2):
        out[0, j] = offset[j]
        for i in range(w.shape[1]):
            wt = w[j, i] * t
            c, s = math.cos(wt), math.sin(wt)
            out[0, j] += half[j, i] * (1.0 - c)
            out[1, j] += half[j, i] * (w[j, i] * s)
            out[2, j] += half[j, i] * (w[j, i] ** 2 * c)
    return out


# The compiled kernels of this module are internal: the loop's building blocks.
__all__ = ["BendStretch", "DesiredState", "MultiSine"]
