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
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._jit import kernel
from ._validation import as_array, as_number, as_per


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

# The compiled kernels of this module are internal: the loop's building blocks.
__all__ = ["BendStretch", "DesiredState"]
