"""The Thelen (2003) curves of ``biarticular.thelen`` as compiled kernels.

One scalar kernel per curve (``*_kernel``; unchecked: finite float arguments,
the parameters of ``thelen.ThelenCurveParameters``; the formulas and their
OpenSim sources are in ``thelen``'s module docstring), and two compiled loops
over arrays (``curve_loop``, ``force_velocity_loop``) that ``thelen``'s
checked, broadcasting functions run. The kernels are the declared fast path
for a caller that evaluates one state at a time (a muscle model inside a
compiled control step).
"""

from __future__ import annotations

import math

from ._jit import kernel

__all__ = [
    "ACTIVE",
    "PASSIVE",
    "TENDON",
    "TENDON_FTOE",
    "TENDON_KTOE",
    "TENDON_STRAIN",
    "active_force_length_kernel",
    "curve_loop",
    "force_velocity_inverse_kernel",
    "force_velocity_kernel",
    "force_velocity_loop",
    "passive_force_length_kernel",
    "tendon_force_length_kernel",
    "tendon_strain_kernel",
    "tendon_toe",
]

#: Tendon toe-region shape kToe and the normalised force Ftoe where the toe ends.
TENDON_KTOE = 3.0
TENDON_FTOE = 33.0 / 100.0


# --------------------------------------------------------------------------- scalar kernels


@kernel
def active_force_length_kernel(x: float, k: float, derivative: bool) -> float:
    """f_L(l~) = exp(-(l~ - 1)^2 / k) (calcfal), or d f_L / d l~ = -2 (l~ - 1) / k f_L
    (calcDfalDlceN)."""
    d = x - 1.0
    g = math.exp(-(d * d) / k)
    return -2.0 * d / k * g if derivative else g


@kernel
def passive_force_length_kernel(x: float, kpe: float, e0: float, derivative: bool) -> float:
    """f_PE(l~) (or d f_PE / d l~) of calcfpe / calcDfpeDlceN: 0 for l~ <= 1."""
    if not x > 1.0:
        return 0.0
    g = math.exp(kpe * (x - 1.0) / e0)
    return kpe / e0 * g / (math.exp(kpe) - 1.0) if derivative else (g - 1.0) / (math.exp(kpe) - 1.0)


@kernel
def tendon_toe(e0: float) -> tuple:
    """(eToe, klin) of FmaxTendonStrain e0, with calcfse's arithmetic (its exp(3) is kToe's)."""
    t1 = math.exp(TENDON_KTOE)
    e_toe = (99.0 * e0 * t1) / (166.0 * t1 - 67.0)
    return e_toe, (67.0 / 100.0) * 1.0 / (e0 - e_toe)


@kernel
def tendon_force_length_kernel(strain: float, e0: float, derivative: bool) -> float:
    """f_T(e) (or d f_T / d e) of calcfse / calcDfseDtlN: 0 for e <= 0."""
    e_toe, klin = tendon_toe(e0)
    if strain > e_toe:
        return klin if derivative else klin * (strain - e_toe) + TENDON_FTOE
    if strain > 0.0:
        scale = TENDON_FTOE / (math.exp(TENDON_KTOE) - 1.0)
        g = math.exp(TENDON_KTOE * strain / e_toe)
        return scale * TENDON_KTOE / e_toe * g if derivative else scale * (g - 1.0)
    return 0.0


@kernel
def tendon_strain_kernel(force: float, e0: float) -> float:
    """The strain e > 0 with f_T(e) = force, 0 for force <= 0."""
    e_toe, klin = tendon_toe(e0)
    if force > TENDON_FTOE:
        return e_toe + (force - TENDON_FTOE) / klin
    if force > 0.0:
        return e_toe / TENDON_KTOE * math.log1p(force * (math.exp(TENDON_KTOE) - 1.0) / TENDON_FTOE)
    return 0.0


@kernel
def _fv_end(f: float, c: float, af: float, flen: float) -> tuple:
    """(v~, d v~ / d f_V) of eq. 6-7 at f_V = f inside the curve: b and db of calcdlceN."""
    if f <= 1.0:
        b, db = 1.0 + f / af, 1.0 / af
    else:
        b, db = (2.0 + 2.0 / af) * (flen - f) / (flen - 1.0), -(2.0 + 2.0 / af) / (flen - 1.0)
    return c * (f - 1.0) / b, c / b - c * (f - 1.0) / (b * b) * db


@kernel
def force_velocity_inverse_kernel(f: float, a: float, af: float, flen: float, t: float,
                                  derivative: bool) -> float:
    """v~ at multiplier f_V = f and activation a (calcdlceN / (a f_L)), or d v~ / d f_V
    (calcDdlceDaFalFv times a f_L): eq. 6-7 on 0 < f < t Flen, linear beyond."""
    c = 0.25 + 0.75 * a
    if f > 0.0 and f < flen * t:
        v, dv = _fv_end(f, c, af, flen)
        return dv if derivative else v
    f0 = 0.0 if f <= 0.0 else t * flen
    v0, dv = _fv_end(f0, c, af, flen)
    return dv if derivative else v0 + dv * (f - f0)


@kernel
def force_velocity_kernel(v: float, a: float, af: float, flen: float, t: float,
                          derivative: bool) -> float:
    """f_V at v~ = v and activation a, the closed-form root of ``force_velocity_inverse_kernel``
    clamped at 0 (calcfvInv), or d f_V / d v~ (0 where clamped)."""
    c = 0.25 + 0.75 * a
    if v < -c:  # the root is < 0 (concentric extrapolation): calcfvInv returns max(0, root)
        return 0.0
    if v <= 0.0:  # v (1 + f / Af) = c (f - 1)
        f = (v + c) / (c - v / af)
    else:
        f0 = t * flen
        v0, dv0 = _fv_end(f0, c, af, flen)
        if v < v0:  # v k (Flen - f) = c (f - 1), k = (2 + 2 / Af) / (Flen - 1)
            k = (2.0 + 2.0 / af) / (flen - 1.0)
            f = (v * k * flen + c) / (c + v * k)
        else:
            f = f0 + (v - v0) / dv0
    if not derivative:
        return f
    return 1.0 / force_velocity_inverse_kernel(f, a, af, flen, t, True)


# --------------------------------------------------------------------------- compiled loops


# The curves of one array argument, as ``curve_loop``'s ``which``: one compiled loop for
# the four of them (a branch per element is nothing beside an exp, and it keeps the
# compile time and the cached kernels to one loop instead of four copies of it).
ACTIVE, PASSIVE, TENDON, TENDON_STRAIN = range(4)


@kernel
def curve_loop(which: int, x, p0: float, p1: float, derivative: bool, out) -> None:
    """out[i] = curve ``which`` at x[i] (x, out (N,) float64; p0, p1 its parameters)."""
    for i in range(x.shape[0]):
        if which == ACTIVE:
            out[i] = active_force_length_kernel(x[i], p0, derivative)
        elif which == PASSIVE:
            out[i] = passive_force_length_kernel(x[i], p0, p1, derivative)
        elif which == TENDON:
            out[i] = tendon_force_length_kernel(x[i], p0, derivative)
        else:
            out[i] = tendon_strain_kernel(x[i], p0)


@kernel
def force_velocity_loop(inverse: bool, x, a, af: float, flen: float, t: float, derivative: bool,
             out) -> None:
    """out[i] = the force-velocity curve (or its inverse) at x[i], a[i] (all (N,) float64)."""
    for i in range(x.shape[0]):
        if inverse:
            out[i] = force_velocity_inverse_kernel(x[i], a[i], af, flen, t, derivative)
        else:
            out[i] = force_velocity_kernel(x[i], a[i], af, flen, t, derivative)
