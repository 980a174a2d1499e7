"""The muscle curves of Thelen (2003) as OpenSim 4.6's ``Thelen2003Muscle`` computes them.

Reference: D. G. Thelen, "Adjustment of muscle mechanics model parameters to
simulate dynamic contractions in older adults", J Biomech Eng 125(1):70-77,
2003, doi:10.1115/1.1531112, eq. 3-7; implemented as OpenSim's
``Thelen2003Muscle.cpp`` (calcfal, calcfpe, calcdlceN, calcfvInv, calcfse and
their derivatives), whose departures from the paper are kept (docs/hill.md,
"Thelen 2003 (OpenSim's Thelen2003Muscle)"). Parameters: ``ThelenCurveParameters``.

Normalised quantities (dimensionless): fibre length ``l~ = l_M / l_opt``;
fibre velocity ``v~ = v_M / (v_max l_opt)`` with v_max in optimal lengths per
second (lengthening positive); force-velocity multiplier ``f_V`` (active force
over a f_L); tendon strain ``e = l_T / l_s - 1``; tendon force over F_max.

* active force-length, a Gaussian: ``f_L = exp(-(l~ - 1)^2 / KshapeActive)``;
* passive force-length: ``f_PE = (exp(KshapePassive (l~ - 1) / e0M) - 1) /
  (exp(KshapePassive) - 1)`` for l~ > 1, else 0 (e0M = FmaxMuscleStrain);
* force-velocity, eq. 6-7 as OpenSim writes it: the velocity from the force
  (c = 0.25 + 0.75 a scales v_max with activation a)::

      v~ = c (f_V - 1) / (1 + f_V / Af)                                 0 < f_V <= 1
      v~ = c (f_V - 1) (Flen - 1) / ((2 + 2 / Af) (Flen - f_V))         1 < f_V < t Flen

  and linear beyond (f_V <= 0 and f_V >= t Flen, t = fv_linear_extrap_threshold),
  continuing the curve with its value and slope at the end point
  (``force_velocity_inverse``). ``force_velocity`` is its exact inverse in closed
  form, clamped at 0 as calcfvInv clamps its Newton root;
* tendon force-strain, exponential toe then linear (e0T = FmaxTendonStrain)::

      f_T = Ftoe (exp(kToe e / eToe) - 1) / (exp(kToe) - 1)    0 < e <= eToe
      f_T = klin (e - eToe) + Ftoe                             e > eToe       (0 for e <= 0)

  kToe = 3, Ftoe = 0.33, eToe = 99 e0T e^3 / (166 e^3 - 67) (the paper's 0.609 e0T),
  klin = 0.67 / (e0T - eToe) (the paper's 1.712 / e0T), so f_T(e0T) = 1.

Each curve is one compiled scalar kernel (``biarticular.thelen_kernels``,
``*_kernel``, unchecked, for callers that evaluate one state at a time;
re-exported here); the public functions check their input, broadcast it and
run the same kernel over every element (a compiled loop).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ._validation import as_array, as_number, first_index
from .thelen_kernels import (
    ACTIVE,
    PASSIVE,
    TENDON,
    TENDON_FTOE,
    TENDON_KTOE,
    TENDON_STRAIN,
    active_force_length_kernel,
    curve_loop,
    force_velocity_inverse_kernel,
    force_velocity_kernel,
    force_velocity_loop,
    passive_force_length_kernel,
    tendon_force_length_kernel,
    tendon_strain_kernel,
    tendon_toe,
)

__all__ = [
    "OPENSIM_PROPERTIES",
    "TENDON_FTOE",
    "TENDON_KTOE",
    "ThelenCurveParameters",
    "active_force_length",
    "active_force_length_derivative",
    "active_force_length_kernel",
    "force_velocity",
    "force_velocity_derivative",
    "force_velocity_inverse",
    "force_velocity_inverse_derivative",
    "force_velocity_inverse_kernel",
    "force_velocity_kernel",
    "passive_force_length",
    "passive_force_length_derivative",
    "passive_force_length_kernel",
    "tendon_force_length",
    "tendon_force_length_derivative",
    "tendon_force_length_kernel",
    "tendon_strain_at",
    "tendon_strain_kernel",
    "tendon_toe",
]



@dataclass(frozen=True)
class ThelenCurveParameters:
    """The curve parameters of one Thelen 2003 muscle; defaults are OpenSim 4.6's.

    Attributes (OpenSim property in ``OPENSIM_PROPERTIES``):
        kshape_active: KshapeActive, width of the Gaussian f_L, > 0 (0.45).
        kshape_passive: KshapePassive, exponential shape of f_PE, > 0 (5).
        fmax_muscle_strain: FmaxMuscleStrain e0M, f_PE(1 + e0M) = 1, > 0 (0.6).
        fmax_tendon_strain: FmaxTendonStrain e0T, f_T(e0T) = 1, > 0 (0.04 in
            OpenSim 4.6, "was 0.033" there; the paper's young-adult 0.033).
        af: Af, force-velocity shape factor, > 0 (0.25).
        flen: Flen, eccentric force asymptote over a f_L, > 1 (1.4).
        fv_linear_extrap_threshold: t, f_V beyond t Flen is extrapolated
            linearly, 1 / Flen < t < 1 (0.95; OpenSim checks only the lower bound,
            but t >= 1 would divide by Flen - f_V <= 0).
        minimum_activation: OpenSim clamps activation to [this, 1] before the
            curves, 0.01 <= it < 1 (0.01); the functions here take a as given.
        max_contraction_velocity: v_max, optimal fibre lengths per second, > 0
            (10); v~ = v_M / (v_max l_opt).

    Raises:
        TypeError: a field that is not a real number.
        ValueError: a field out of its range, naming ``ThelenCurveParameters.<field>``.
    """

    kshape_active: float = 0.45
    kshape_passive: float = 5.0
    fmax_muscle_strain: float = 0.6
    fmax_tendon_strain: float = 0.04
    af: float = 0.25
    flen: float = 1.4
    fv_linear_extrap_threshold: float = 0.95
    minimum_activation: float = 0.01
    max_contraction_velocity: float = 10.0

    def __post_init__(self) -> None:
        for f in fields(self):
            name = f"ThelenCurveParameters.{f.name}"
            low = 1.0 if f.name == "flen" else 0.0
            if f.name == "minimum_activation":
                value = as_number(name, getattr(self, f.name), low=0.01, low_inclusive=True)
                if value >= 1.0:
                    raise ValueError(f"{name} must be < 1, got {value!r}")
            else:
                value = as_number(name, getattr(self, f.name), low=low)
            object.__setattr__(self, f.name, value)
        t, flen = self.fv_linear_extrap_threshold, self.flen
        if not 1.0 / flen < t < 1.0:
            raise ValueError(
                f"ThelenCurveParameters.fv_linear_extrap_threshold must be in (1 / flen, 1) = "
                f"({1.0 / flen:.6g}, 1) for flen = {flen!r}, got {t!r}"
            )


#: Field of ``ThelenCurveParameters`` -> the Thelen2003Muscle property it mirrors
#: (max_contraction_velocity is the Muscle base class's).
OPENSIM_PROPERTIES: dict[str, str] = {
    "kshape_active": "KshapeActive",
    "kshape_passive": "KshapePassive",
    "fmax_muscle_strain": "FmaxMuscleStrain",
    "fmax_tendon_strain": "FmaxTendonStrain",
    "af": "Af",
    "flen": "Flen",
    "fv_linear_extrap_threshold": "fv_linear_extrap_threshold",
    "minimum_activation": "minimum_activation",
    "max_contraction_velocity": "max_contraction_velocity",
}


def _params(params) -> ThelenCurveParameters:
    if params is None:
        return ThelenCurveParameters()
    if not isinstance(params, ThelenCurveParameters):
        raise TypeError(f"params must be a ThelenCurveParameters or None, got {params!r}")
    return params


def _contiguous(x: np.ndarray) -> np.ndarray:
    # not np.ascontiguousarray, which turns a 0-d array into shape (1,)
    return np.require(x, dtype=float, requirements="C")


def _map1(which: int, name: str, x, p0: float, p1: float = 0.0,
          derivative: bool = False) -> np.ndarray:
    arr = _contiguous(as_array(name, x))
    out = np.empty(arr.shape)
    curve_loop(which, arr.reshape(-1), p0, p1, derivative, out.reshape(-1))
    return out


def _map_fv(inverse: bool, name: str, x, activation, params, derivative: bool) -> np.ndarray:
    p = _params(params)
    arr = as_array(name, x)
    a = as_array("activation", activation)
    bad = (a < 0.0) | (a > 1.0)
    if np.any(bad):
        idx = first_index(bad)
        raise ValueError(f"activation must be in [0, 1], got {float(a[idx])!r} at index {idx}")
    try:
        arr, a = np.broadcast_arrays(arr, a)
    except ValueError as exc:
        raise ValueError(f"{name} of shape {arr.shape} and activation of shape {a.shape} "
                         "do not broadcast") from exc
    arr, a = _contiguous(arr), _contiguous(a)
    out = np.empty(arr.shape)
    force_velocity_loop(inverse, arr.reshape(-1), a.reshape(-1), p.af, p.flen,
             p.fv_linear_extrap_threshold, derivative, out.reshape(-1))
    return out


# --------------------------------------------------------------------------- public curves


def active_force_length(l_norm, params=None) -> np.ndarray:
    """f_L(l~) = exp(-(l~ - 1)^2 / KshapeActive) (Thelen eq. 3; OpenSim's calcfal).

    Args:
        l_norm: normalised fibre length l_M / l_opt, any shape.
        params: ``ThelenCurveParameters`` (None: OpenSim's defaults).

    Returns:
        f_L, same shape, in (0, 1], 1 at l~ = 1.
    """
    return _map1(ACTIVE, "l_norm", l_norm, _params(params).kshape_active)


def active_force_length_derivative(l_norm, params=None) -> np.ndarray:
    """d f_L / d l~ = -2 (l~ - 1) / KshapeActive f_L (calcDfalDlceN), same shape as ``l_norm``."""
    return _map1(ACTIVE, "l_norm", l_norm, _params(params).kshape_active, derivative=True)


def passive_force_length(l_norm, params=None) -> np.ndarray:
    """f_PE(l~) = (exp(kPE (l~ - 1) / e0M) - 1) / (exp(kPE) - 1) for l~ > 1, else 0.

    Thelen eq. 4 (kPE = KshapePassive, e0M = FmaxMuscleStrain) with OpenSim's
    calcfpe's cut at l~ = 1 (the paper's formula is negative below).

    Args:
        l_norm: normalised fibre length, any shape.
        params: ``ThelenCurveParameters`` (None: defaults).

    Returns:
        f_PE, same shape, >= 0; 1 at l~ = 1 + e0M.
    """
    p = _params(params)
    return _map1(PASSIVE, "l_norm", l_norm, p.kshape_passive, p.fmax_muscle_strain)


def passive_force_length_derivative(l_norm, params=None) -> np.ndarray:
    """d f_PE / d l~ (calcDfpeDlceN): kPE / e0M exp(kPE (l~ - 1) / e0M) / (exp(kPE) - 1)
    for l~ > 1, else 0; same shape as ``l_norm``."""
    p = _params(params)
    return _map1(PASSIVE, "l_norm", l_norm, p.kshape_passive, p.fmax_muscle_strain, True)


def force_velocity_inverse(f_v, activation, params=None) -> np.ndarray:
    """Normalised fibre velocity v~ at multiplier f_V and activation a: OpenSim's
    forward relation (calcdlceN divided by a f_L), Thelen eq. 6-7 extrapolated linearly.

    ``v~ = c (f_V - 1) / b`` with c = 0.25 + 0.75 a, b = 1 + f_V / Af
    (f_V <= 1) or (2 + 2 / Af)(Flen - f_V) / (Flen - 1) (f_V > 1), on
    0 < f_V < t Flen; beyond, the tangent line at f_V = 0 or t Flen. Increasing,
    continuous, with a kink at f_V = 1 (the eccentric slope is half the concentric).

    Args:
        f_v: force-velocity multipliers (active fibre force / (a f_L F_max)), any shape.
        activation: a in [0, 1] (OpenSim first clamps it to [minimum_activation, 1]),
            broadcast with ``f_v``.
        params: ``ThelenCurveParameters`` (None: defaults).

    Returns:
        v~ = v_M / (v_max l_opt), lengthening positive, the broadcast shape;
        -c at f_V = 0, 0 at f_V = 1.

    Raises:
        ValueError: NaN / non-numeric input, activation outside [0, 1], shapes
            that do not broadcast.
    """
    return _map_fv(True, "f_v", f_v, activation, params, False)


def force_velocity_inverse_derivative(f_v, activation, params=None) -> np.ndarray:
    """d v~ / d f_V of ``force_velocity_inverse`` (calcDdlceDaFalFv times a f_L), > 0,
    the broadcast shape; at f_V = 1 the concentric (left) slope."""
    return _map_fv(True, "f_v", f_v, activation, params, True)


def force_velocity(v_norm, activation, params=None) -> np.ndarray:
    """Force-velocity multiplier f_V at normalised velocity v~ and activation a.

    OpenSim has no closed form (calcfvInv runs Newton's method on calcdlceN to
    a tolerance, then clamps at 0); this is the exact root of
    ``force_velocity_inverse``, piece by piece::

        f_V = 0                                   v~ < -c  (clamped)
        f_V = (v~ + c) / (c - v~ / Af)            -c <= v~ <= 0
        f_V = (v~ k Flen + c) / (c + v~ k)        0 < v~ < v~(t Flen), k = (2 + 2/Af) / (Flen - 1)
        f_V = t Flen + (v~ - v~(t Flen)) / slope  beyond (the linear extrapolation)

    Args:
        v_norm: v~ = v_M / (v_max l_opt), lengthening positive, any shape.
        activation: a in [0, 1], broadcast with ``v_norm``.
        params: ``ThelenCurveParameters`` (None: defaults).

    Returns:
        f_V >= 0, the broadcast shape: 1 at v~ = 0, 0 at v~ <= -(0.25 + 0.75 a).

    Raises:
        ValueError: as ``force_velocity_inverse``.
    """
    return _map_fv(False, "v_norm", v_norm, activation, params, False)


def force_velocity_derivative(v_norm, activation, params=None) -> np.ndarray:
    """d f_V / d v~ of ``force_velocity`` (1 / ``force_velocity_inverse_derivative`` at
    the root; 0 where clamped, v~ < -c), the broadcast shape."""
    return _map_fv(False, "v_norm", v_norm, activation, params, True)


def tendon_force_length(strain, params=None) -> np.ndarray:
    """Tendon force over F_max at strain e = l_T / l_s - 1 (Thelen eq. 5; calcfse).

    Exponential toe up to eToe (force Ftoe = 0.33), linear (slope klin) above,
    0 for e <= 0 (module docstring); f_T(FmaxTendonStrain) = 1.

    Args:
        strain: tendon strain, any shape.
        params: ``ThelenCurveParameters`` (None: defaults).

    Returns:
        f_T, same shape, >= 0.
    """
    return _map1(TENDON, "strain", strain, _params(params).fmax_tendon_strain)


def tendon_force_length_derivative(strain, params=None) -> np.ndarray:
    """d f_T / d e (calcDfseDtlN; the tendon stiffness is F_max / l_s times this), same
    shape as ``strain``; 0 for e <= 0, continuous at eToe."""
    return _map1(TENDON, "strain", strain, _params(params).fmax_tendon_strain, derivative=True)


def tendon_strain_at(force_norm, params=None) -> np.ndarray:
    """The tendon strain e > 0 where ``tendon_force_length`` is ``force_norm`` (its inverse).

    ``e = eToe / kToe log(1 + f (exp(kToe) - 1) / Ftoe)`` for 0 < f <= Ftoe,
    ``eToe + (f - Ftoe) / klin`` above; 0 for f <= 0 (a slack tendon: any
    e <= 0). At f = 1 it is FmaxTendonStrain.

    Args:
        force_norm: tendon force over F_max, any shape.
        params: ``ThelenCurveParameters`` (None: defaults).

    Returns:
        e, same shape, >= 0.
    """
    return _map1(TENDON_STRAIN, "force_norm", force_norm, _params(params).fmax_tendon_strain)
