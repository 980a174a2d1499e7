"""Hill-type muscle model of De Groote et al. (2016), rigid tendon.

Reference: F. De Groote, A. L. Kinney, A. V. Rao, B. J. Fregly, "Evaluation of
direct collocation optimal control problem formulations for solving the muscle
redundancy problem", Annals of Biomedical Engineering 44(10):2922-2936, 2016,
doi:10.1007/s10439-016-1591-9 (supplementary material, eq. S1-S4). The same
curves are OpenSim's ``DeGrooteFregly2016Muscle``.

Normalised quantities (dimensionless):

* fibre length ``l~ = l_M / l_opt`` (1 at the optimal fibre length),
* fibre velocity ``v~ = v_M / v_max`` (lengthening positive, -1 is the maximum
  shortening velocity ``v_max``, by default 10 optimal fibre lengths per second).

Curves (all smooth closed forms):

* active force-length, a sum of three Gaussian-like terms (eq. S2)::

      f_L(l~) = sum_i b1i exp(-0.5 (l~ - b2i)^2 / (b3i + b4i l~)^2)

* passive force-length, an exponential (eq. S3)::

      f_PE(l~) = (exp(kPE (l~ - 1) / e0) - 1) / (exp(kPE) - 1),  kPE = 4, e0 = 0.6

  This is the published form (``form="degroote2016"``, the default): 0 at
  l~ = 1, 1 at l~ = 1.6, and slightly negative below the optimal length (down
  to -1 / (e^4 - 1) = -0.0187 as l~ -> 0). OpenSim's ``DeGrooteFregly2016Muscle``
  shifts the curve to be 0 at l~ = 0.2 and keeps 1 at l~ = 1.6
  (``form="opensim"``; docs/hill.md, "Passive curve: ours and OpenSim's")::

      f_PE(l~) = (exp(kPE (l~ - 1) / e0) - c) / (exp(kPE) - c),  c = exp(kPE (0.2 - 1) / e0)

  A muscle set chooses its form with the attribute ``passive_form``.

* force-velocity, an inverse hyperbolic sine (eq. S4)::

      f_V(v~) = d1 asinh(d2 v~ + d3) + d4

  with d2 = -8.149 and d3 = -0.374 as published, and d1, d4 as refined in
  OpenSim so that the curve passes exactly through f_V(0) = 1 and
  f_V(-1) = 0 (the published 4-digit d1 = -0.318, d4 = 0.886 give
  f_V(0) = 1.0024).

Musculotendon force along the tendon, rigid tendon, fibre length
``l_M = l_MT - l_s`` (or, with a pennation angle ``alpha0`` at the optimal
length and constant fibre thickness, ``l_M = sqrt((l_MT - l_s)^2 +
(l_opt sin alpha0)^2)``, ``cos alpha = (l_MT - l_s) / l_M``)::

    F = F_max (a f_L(l~) f_V(v~) + f_PE(l~)) cos(alpha)              (eq. S1)

``activation_from_force`` inverts this exactly for the activation ``a``.

The tendon is rigid here. OpenSim's DeGrooteFregly2016Muscle gives it the
force-strain curve f_T(e) = c1 exp(kT e) - c3 (e = l_T / l_s - 1, c1 = c3 =
0.2, kT = ln((1 + c3) / c1) / e0), which reaches F_max at the strain e0
(``tendon_strain_at_one_norm_force``, default 0.049): at full force a real
tendon is l_s e0 longer than the rigid one, and the fibre that much shorter
(``degroote_tendon_force_length``, ``degroote_tendon_strain_at``; the muscle
checks report l_s e0 per muscle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ._validation import as_array, as_number, as_vector, first_index

__all__ = [
    "ACTIVE_FORCE_LENGTH_PARAMS",
    "DEFAULT_MAX_CONTRACTION_VELOCITY",
    "DEGROOTE_TENDON",
    "DEGROOTE_TENDON_STRAIN",
    "FORCE_VELOCITY_PARAMS",
    "MIN_ACTIVE_FORCE",
    "OPENSIM_MIN_NORM_FIBER_LENGTH",
    "PASSIVE_E0",
    "PASSIVE_FORMS",
    "PASSIVE_KPE",
    "MuscleProperties",
    "MuscleState",
    "activation_from_force",
    "activation_or_nan",
    "active_force_length",
    "active_force_length_derivative",
    "degroote_tendon_force_length",
    "degroote_tendon_strain_at",
    "fiber_state",
    "force_from_activation",
    "force_velocity",
    "force_velocity_derivative",
    "force_velocity_inverse",
    "isometric_capacity",
    "passive_force",
    "passive_force_length",
    "passive_force_length_derivative",
    "passive_offset",
]

#: (b1i, b2i, b3i, b4i) for i = 1, 2, 3 of the active force-length curve, eq. S2
#: (full-precision values of OpenSim's DeGrooteFregly2016Muscle; b33 = sqrt(0.5) / 2).
ACTIVE_FORCE_LENGTH_PARAMS: tuple[tuple[float, float, float, float], ...] = (
    (0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
    (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
    (0.1, 1.0, 0.353553390593274, 0.0),
)
#: Passive force-length stiffness kPE and strain e0 at which f_PE = 1, eq. S3.
PASSIVE_KPE = 4.0
PASSIVE_E0 = 0.6
#: The passive curve's forms: "degroote2016" (eq. S3 as published, 0 at l~ = 1)
#: and "opensim" (OpenSim's DeGrooteFregly2016Muscle, 0 at l~ = 0.2).
PASSIVE_FORMS: tuple[str, ...] = ("degroote2016", "opensim")
#: OpenSim's minimum normalised fibre length, where its passive curve is 0
#: (``m_minNormFiberLength`` of DeGrooteFregly2016Muscle.h).
OPENSIM_MIN_NORM_FIBER_LENGTH = 0.2
#: (d1, d2, d3, d4) of the force-velocity curve, eq. S4 (d1, d4 refined by
#: OpenSim so that f_V(0) = 1 and f_V(-1) = 0 hold exactly).
FORCE_VELOCITY_PARAMS: tuple[float, float, float, float] = (
    -0.3211346127989808,
    -8.149,
    -0.374,
    0.8825327733249912,
)
#: Maximum contraction velocity used when a muscle gives none, in optimal fibre
#: lengths per second (OpenSim's default).
DEFAULT_MAX_CONTRACTION_VELOCITY = 10.0
#: activation_from_force refuses states where f_L f_V is below this value: the
#: activation would be (force - passive) / ~0, meaningless.
MIN_ACTIVE_FORCE = 1e-6


# --------------------------------------------------------------------------- curves


#: (c1, c2, c3) of the DeGrooteFregly2016Muscle tendon curve (OpenSim 4.6).
DEGROOTE_TENDON = (0.2, 1.0, 0.2)
#: OpenSim 4.6's default ``tendon_strain_at_one_norm_force`` of a DeGrooteFregly2016Muscle.
DEGROOTE_TENDON_STRAIN = 0.049


def _k_t(strain_at_one: float) -> float:
    c1, c2, c3 = DEGROOTE_TENDON
    e0 = as_number("strain_at_one", strain_at_one, low=0.0, what="a tendon strain")
    return math.log((1.0 + c3) / c1) / (1.0 + e0 - c2)


def degroote_tendon_force_length(strain, strain_at_one: float = DEGROOTE_TENDON_STRAIN
                                 ) -> np.ndarray:
    """De Groote's tendon force over F_max at tendon strain e = l_T / l_s - 1 (any shape):
    c1 exp(kT e) - c3 (c2 = 1), OpenSim's ``calcTendonForceMultiplier(1 + e)``.

    Raises ValueError: a strain that is not finite, ``strain_at_one`` not > 0."""
    c1, c2, c3 = DEGROOTE_TENDON
    e = as_array("strain", strain)
    return c1 * np.exp(_k_t(strain_at_one) * (1.0 + e - c2)) - c3


def degroote_tendon_strain_at(force_norm, strain_at_one: float = DEGROOTE_TENDON_STRAIN
                              ) -> np.ndarray:
    """The tendon strain e where ``degroote_tendon_force_length`` is ``force_norm``
    (> -c3, any shape): c2 - 1 + ln((f + c3) / c1) / kT.

    Raises ValueError: a force that is not finite or <= -c3, ``strain_at_one`` not > 0."""
    c1, c2, c3 = DEGROOTE_TENDON
    f = as_array("force_norm", force_norm)
    if np.any(f <= -c3):
        raise ValueError(f"force_norm must be > {-c3} (the curve's floor), got {f.min()!r}")
    return c2 - 1.0 + np.log((f + c3) / c1) / _k_t(strain_at_one)



def active_force_length(l_norm) -> np.ndarray:
    """Active force-length multiplier f_L(l~), eq. S2 of De Groote et al. 2016.

    Args:
        l_norm: normalised fibre length l_M / l_opt, any shape.

    Returns:
        f_L, same shape, dimensionless; peaks at about 1 near l~ = 1.
    """
    x = as_array("l_norm", l_norm)
    out = np.zeros_like(x)
    for b1, b2, b3, b4 in ACTIVE_FORCE_LENGTH_PARAMS:
        out += b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2)
    return out


def active_force_length_derivative(l_norm) -> np.ndarray:
    """d f_L / d l~ of ``active_force_length``, same shape as ``l_norm``."""
    x = as_array("l_norm", l_norm)
    out = np.zeros_like(x)
    for b1, b2, b3, b4 in ACTIVE_FORCE_LENGTH_PARAMS:
        s = b3 + b4 * x
        g = b1 * np.exp(-0.5 * (x - b2) ** 2 / s**2)
        # d/dx of -(x-b2)^2 / (2 s^2) = -(x-b2)/s^2 + b4 (x-b2)^2 / s^3
        out += g * (-(x - b2) / s**2 + b4 * (x - b2) ** 2 / s**3)
    return out


def passive_offset(form: str) -> float:
    """The constant c of f_PE = (exp(kPE (l~ - 1) / e0) - c) / (exp(kPE) - c) for ``form``
    ("degroote2016": 1; "opensim": exp(kPE (0.2 - 1) / e0)); a ValueError names an
    unknown form."""
    if form == "degroote2016":
        return 1.0
    if form == "opensim":
        return float(np.exp(PASSIVE_KPE * (OPENSIM_MIN_NORM_FIBER_LENGTH - 1.0) / PASSIVE_E0))
    raise ValueError(
        f"passive form must be one of {', '.join(map(repr, PASSIVE_FORMS))}, got {form!r}"
    )


def passive_force_length(l_norm, form: str = "degroote2016") -> np.ndarray:
    """Passive force-length multiplier f_PE(l~), eq. S3 of De Groote et al. 2016.

    ``f_PE = (exp(kPE (l~ - 1) / e0) - c) / (exp(kPE) - c)`` with kPE = 4,
    e0 = 0.6 and c = 1 (``form="degroote2016"``, the published curve) or
    c = exp(kPE (0.2 - 1) / e0) (``form="opensim"``, OpenSim's
    DeGrooteFregly2016Muscle). Both are 1 at l~ = 1 + e0 = 1.6.

    Args:
        l_norm: normalised fibre length, any shape.
        form: "degroote2016" or "opensim" (``PASSIVE_FORMS``).

    Returns:
        f_PE, same shape, dimensionless. "degroote2016": 0 at l~ = 1, slightly
        negative below (at worst -0.0187); "opensim": 0 at l~ = 0.2, 0.0182 at
        l~ = 1, negative only below 0.2.

    Raises:
        ValueError: an unknown ``form``, or NaN / non-numeric ``l_norm``.
    """
    c = passive_offset(form)
    x = as_array("l_norm", l_norm)
    if form == "degroote2016":  # expm1: exact near l~ = 1, where the curve crosses 0
        return np.expm1(PASSIVE_KPE * (x - 1.0) / PASSIVE_E0) / np.expm1(PASSIVE_KPE)
    return (np.exp(PASSIVE_KPE * (x - 1.0) / PASSIVE_E0) - c) / (np.exp(PASSIVE_KPE) - c)


def passive_force_length_derivative(l_norm, form: str = "degroote2016") -> np.ndarray:
    """d f_PE / d l~ of ``passive_force_length`` (same ``form``), same shape as ``l_norm``."""
    c = passive_offset(form)
    x = as_array("l_norm", l_norm)
    k = PASSIVE_KPE / PASSIVE_E0
    denominator = np.expm1(PASSIVE_KPE) if form == "degroote2016" else np.exp(PASSIVE_KPE) - c
    return k * np.exp(k * (x - 1.0)) / denominator


def force_velocity(v_norm) -> np.ndarray:
    """Force-velocity multiplier f_V(v~), eq. S4 of De Groote et al. 2016.

    Args:
        v_norm: normalised fibre velocity v_M / v_max, lengthening positive,
            any shape. The curve is fitted on -1 <= v~ <= 1.

    Returns:
        f_V, same shape: 1 at v~ = 0, 0 at v~ = -1 (maximum shortening), about
        1.8 at v~ = 1 (eccentric), increasing.
    """
    v = as_array("v_norm", v_norm)
    d1, d2, d3, d4 = FORCE_VELOCITY_PARAMS
    return d1 * np.arcsinh(d2 * v + d3) + d4


def force_velocity_derivative(v_norm) -> np.ndarray:
    """d f_V / d v~ of ``force_velocity``, same shape as ``v_norm`` (always > 0)."""
    v = as_array("v_norm", v_norm)
    d1, d2, d3, _ = FORCE_VELOCITY_PARAMS
    return d1 * d2 / np.sqrt((d2 * v + d3) ** 2 + 1.0)


def force_velocity_inverse(f_v) -> np.ndarray:
    """Inverse of ``force_velocity``: v~ = (sinh((f_V - d4) / d1) - d3) / d2.

    Defined for every real f_V (the asinh is a bijection); f_V in 0..1.8 maps
    to v~ in -1..1.
    """
    f = as_array("f_v", f_v)
    d1, d2, d3, d4 = FORCE_VELOCITY_PARAMS
    return (np.sinh((f - d4) / d1) - d3) / d2


# --------------------------------------------------------------------------- muscles


@dataclass(frozen=True)
class MuscleProperties:
    """Hill-model parameters of a set of n muscles, each an (n,) array.

    Any object with the attributes ``f_max``, ``optimal_fiber_length``,
    ``tendon_slack_length`` (and optionally ``max_contraction_velocity``,
    ``pennation_angle``, ``passive_form``, ``names``) works with this module,
    e.g. a ``MuscleSet``; this dataclass is the minimal one.

    Attributes:
        f_max: maximum isometric force F_max (N), >= 0 (0 = disabled muscle).
        optimal_fiber_length: l_opt (m), > 0.
        tendon_slack_length: l_s (m), >= 0.
        max_contraction_velocity: v_max (m/s), > 0; None means
            ``DEFAULT_MAX_CONTRACTION_VELOCITY * optimal_fiber_length``.
        pennation_angle: pennation at the optimal fibre length (rad), in
            [0, pi/2); None means 0 (parallel fibres).
        names: optional muscle names, used in error messages.
        passive_form: the passive curve, "degroote2016" (published, the
            default) or "opensim" (``passive_force_length``).
    """

    f_max: np.ndarray
    optimal_fiber_length: np.ndarray
    tendon_slack_length: np.ndarray
    max_contraction_velocity: np.ndarray | None = None
    pennation_angle: np.ndarray | None = None
    names: tuple[str, ...] | None = field(default=None)
    passive_form: str = "degroote2016"

    def __post_init__(self) -> None:
        # Validate once here so that a bad table fails at construction, naming the field.
        _Params.of(self)


@dataclass(frozen=True)
class _Params:
    """Checked (n,) parameter arrays read from any muscle-like object."""

    f_max: np.ndarray
    l_opt: np.ndarray
    l_slack: np.ndarray
    v_max: np.ndarray
    alpha0: np.ndarray
    names: tuple[str, ...]
    passive_form: str = "degroote2016"

    @staticmethod
    def of(muscles) -> _Params:
        for attr in ("f_max", "optimal_fiber_length", "tendon_slack_length"):
            if not hasattr(muscles, attr):
                raise ValueError(f"muscles has no attribute {attr!r} (needs f_max, "
                                 "optimal_fiber_length, tendon_slack_length)")
        f_max = as_vector("muscles.f_max", muscles.f_max)
        n = f_max.shape[0]
        names = getattr(muscles, "names", None)
        names = tuple(str(s) for s in names) if names is not None else tuple(
            f"muscle {i}" for i in range(n))
        if len(names) != n:
            raise ValueError(f"muscles.names has {len(names)} entries for {n} muscles")
        l_opt = as_vector("muscles.optimal_fiber_length", muscles.optimal_fiber_length, n)
        l_slack = as_vector("muscles.tendon_slack_length", muscles.tendon_slack_length, n)
        v_max = getattr(muscles, "max_contraction_velocity", None)
        v_max = (DEFAULT_MAX_CONTRACTION_VELOCITY * l_opt if v_max is None
                 else as_vector("muscles.max_contraction_velocity", v_max, n))
        alpha0 = getattr(muscles, "pennation_angle", None)
        alpha0 = np.zeros(n) if alpha0 is None else as_vector("muscles.pennation_angle", alpha0, n)
        _positive("muscles.f_max", f_max, names, allow_zero=True)
        _positive("muscles.optimal_fiber_length", l_opt, names)
        _positive("muscles.tendon_slack_length", l_slack, names, allow_zero=True)
        _positive("muscles.max_contraction_velocity", v_max, names)
        bad = np.flatnonzero((alpha0 < 0) | (alpha0 >= np.pi / 2))
        if bad.size:
            i = int(bad[0])
            raise ValueError(f"muscles.pennation_angle of {names[i]} is {alpha0[i]} rad; "
                             "it must be in [0, pi/2)")
        form = getattr(muscles, "passive_form", None) or "degroote2016"
        if form not in PASSIVE_FORMS:
            raise ValueError(f"muscles.passive_form must be one of "
                             f"{', '.join(map(repr, PASSIVE_FORMS))}, got {form!r}")
        return _Params(f_max, l_opt, l_slack, v_max, alpha0, names, form)


def _positive(name: str, arr: np.ndarray, names, *, allow_zero: bool = False) -> None:
    bad = np.flatnonzero(arr < 0 if allow_zero else arr <= 0)
    if bad.size:
        i = int(bad[0])
        rel = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} of {names[i]} is {arr[i]}; it must be {rel}")


@dataclass(frozen=True)
class MuscleState:
    """Fibre state of n muscles for given musculotendon lengths and velocities.

    All arrays have the broadcast shape (..., n).

    Attributes:
        fiber_length: l_M (m).
        fiber_velocity: v_M (m/s), lengthening positive.
        l_norm: l_M / l_opt.
        v_norm: v_M / v_max.
        cos_pennation: cos(alpha), 1 without pennation.
    """

    fiber_length: np.ndarray
    fiber_velocity: np.ndarray
    l_norm: np.ndarray
    v_norm: np.ndarray
    cos_pennation: np.ndarray


def fiber_state(length, velocity, muscles) -> MuscleState:
    """Rigid-tendon fibre kinematics from musculotendon length and velocity.

    ``l_M cos(alpha) = l_MT - l_s`` and ``l_M sin(alpha) = l_opt sin(alpha0)``
    (constant-thickness pennation); without pennation ``l_M = l_MT - l_s``.
    With a rigid tendon the fibre velocity is ``v_M = v_MT cos(alpha)``.

    Args:
        length: musculotendon lengths l_MT (m), shape (..., n).
        velocity: musculotendon lengthening velocities (m/s), shape (..., n).
        muscles: a muscle-like object (see ``MuscleProperties``).

    Raises:
        ValueError: bad shapes or NaN, or a fibre length <= 0 (the musculotendon
            is shorter than the tendon slack length), naming the muscle.
    """
    return _fiber_state(length, velocity, _Params.of(muscles))


def _fiber_state(length, velocity, p: _Params) -> MuscleState:
    n = p.f_max.shape[0]
    l_mt = as_array("length", length, (n,))
    v_mt = as_array("velocity", velocity, (n,))
    along = l_mt - p.l_slack
    height = p.l_opt * np.sin(p.alpha0)
    l_m = np.sqrt(along**2 + height**2)
    # along <= 0: the musculotendon is not longer than its tendon (a slack tendon, or
    # fibres at 90 deg pennation), outside what a rigid-tendon model describes.
    bad = np.broadcast_to(along <= 0, l_m.shape)
    if np.any(bad):
        idx = first_index(bad)
        i = idx[-1]
        raise ValueError(
            f"length of {p.names[i]} is {np.broadcast_to(l_mt, l_m.shape)[idx]} m, not longer "
            f"than its tendon slack length {p.l_slack[i]} m: with a rigid tendon the fibre "
            "length would be <= 0"
        )
    cos_a = along / l_m
    v_m = v_mt * cos_a
    return MuscleState(l_m, v_m, l_m / p.l_opt, v_m / p.v_max, cos_a)


def isometric_capacity(length, muscles) -> np.ndarray:
    """The largest active force at rest, F_max f_L(l~) cos(alpha) (N), shape (..., n).

    Eq. S1 at full activation a = 1 and zero fibre velocity (f_V(0) = 1),
    without the passive term: the upper bound of the isometric torque
    zonotope {R^T F : 0 <= F <= F_max f_L cos(alpha)} that ``MuscleSet.check``
    measures. Fibre length and pennation as in ``fiber_state``.

    Args:
        length: musculotendon lengths l_MT (m), shape (..., n).
        muscles: a muscle-like object (see ``MuscleProperties``).

    Raises:
        ValueError: as ``fiber_state`` (bad input, a fibre length <= 0).
    """
    p = _Params.of(muscles)
    s = _fiber_state(length, np.zeros(p.f_max.shape[0]), p)
    return p.f_max * active_force_length(s.l_norm) * s.cos_pennation


def passive_force(length, muscles) -> np.ndarray:
    """The passive force along the tendon, F_max f_PE(l~) cos(alpha) (N), shape (..., n).

    Eq. S1 at zero activation, with the muscles' ``passive_form``; negative
    where that form is (the published curve below l~ = 1).

    Args:
        length: musculotendon lengths l_MT (m), shape (..., n).
        muscles: a muscle-like object (see ``MuscleProperties``).

    Raises:
        ValueError: as ``fiber_state`` (bad input, a fibre length <= 0).
    """
    p = _Params.of(muscles)
    s = _fiber_state(length, np.zeros(p.f_max.shape[0]), p)
    return p.f_max * passive_force_length(s.l_norm, p.passive_form) * s.cos_pennation


def force_from_activation(activation, length, velocity, muscles) -> np.ndarray:
    """Musculotendon force F = F_max (a f_L f_V + f_PE) cos(alpha), eq. S1.

    Args:
        activation: a, shape (..., n), dimensionless; not clipped (a outside
            0..1 is extrapolated linearly, which ``activation_from_force``
            needs for an exact inverse).
        length: musculotendon lengths (m), shape (..., n).
        velocity: musculotendon lengthening velocities (m/s), shape (..., n).
        muscles: a muscle-like object (see ``MuscleProperties``).

    Returns:
        F (N), broadcast shape (..., n).
    """
    p = _Params.of(muscles)
    a = as_array("activation", activation, (p.f_max.shape[0],))
    s = _fiber_state(length, velocity, p)
    f_l = active_force_length(s.l_norm)
    f_v = force_velocity(s.v_norm)
    f_pe = passive_force_length(s.l_norm, p.passive_form)
    return p.f_max * (a * f_l * f_v + f_pe) * s.cos_pennation


def activation_from_force(force, length, velocity, muscles) -> np.ndarray:
    """Exact inverse of ``force_from_activation``: a = (F / (F_max cos alpha) - f_PE) / (f_L f_V).

    The result is not clipped: a > 1 means the force needs more than full
    activation in this state, a < 0 that it is below the passive force. A
    disabled muscle (F_max = 0) asked for zero force gets activation 0.

    Args:
        force: musculotendon forces F (N), shape (..., n).
        length: musculotendon lengths (m), shape (..., n).
        velocity: musculotendon lengthening velocities (m/s), shape (..., n).
        muscles: a muscle-like object (see ``MuscleProperties``).

    Returns:
        a, broadcast shape (..., n).

    Raises:
        ValueError: bad input; a state where f_L f_V < ``MIN_ACTIVE_FORCE``
            (fibre far from its working range or shortening at v_max or faster:
            no activation produces force there); a disabled muscle asked for a
            non-zero force. The message names the muscle and the state.
    """
    p = _Params.of(muscles)
    n = p.f_max.shape[0]
    f = as_array("force", force, (n,))
    s = _fiber_state(length, velocity, p)
    f_l = active_force_length(s.l_norm)
    f_v = force_velocity(s.v_norm)
    f_pe = passive_force_length(s.l_norm, p.passive_form)
    shape = np.broadcast_shapes(f.shape, s.l_norm.shape)
    f, f_l, f_v, f_pe = (np.broadcast_to(x, shape) for x in (f, f_l, f_v, f_pe))
    l_norm = np.broadcast_to(s.l_norm, shape)
    v_norm = np.broadcast_to(s.v_norm, shape)
    cos_a = np.broadcast_to(s.cos_pennation, shape)
    enabled = np.broadcast_to(p.f_max > 0, shape)

    weak = enabled & (f_l * f_v < MIN_ACTIVE_FORCE)
    if np.any(weak):
        idx = first_index(weak)
        i = idx[-1]
        raise ValueError(
            f"{p.names[i]} cannot produce active force in this state (normalised fibre "
            f"length {l_norm[idx]:.4g}, normalised velocity {v_norm[idx]:.4g}: "
            f"f_L f_V = {f_l[idx] * f_v[idx]:.3g} < {MIN_ACTIVE_FORCE}); its activation "
            "is undefined"
        )
    pushed = ~enabled & (f != 0)
    if np.any(pushed):
        idx = first_index(pushed)
        i = idx[-1]
        raise ValueError(f"{p.names[i]} is disabled (f_max = 0) but asked for force {f[idx]} N")

    f_max = np.broadcast_to(p.f_max, shape)
    safe_fmax = np.where(enabled, f_max, 1.0)
    safe_active = np.where(enabled, f_l * f_v, 1.0)
    a = (f / (safe_fmax * cos_a) - f_pe) / safe_active
    return np.where(enabled, a, 0.0)


def activation_or_nan(force, length, velocity, muscles) -> np.ndarray:
    """``activation_from_force`` over a whole record: NaN where it has no answer.

    Each (sample, muscle) entry that ``activation_from_force`` would refuse (a
    fibre length <= 0, f_L f_V < ``MIN_ACTIVE_FORCE``, a disabled muscle asked
    for force) becomes NaN; every other entry is computed as that function
    computes it, in one batched call.

    Args:
        force, length, velocity: (..., n) forces (N), musculotendon lengths (m)
            and lengthening velocities (m/s).
        muscles: a muscle-like object (see ``MuscleProperties``).

    Returns:
        a, broadcast shape (..., n), NaN where undefined.
    """
    try:
        return np.asarray(activation_from_force(force, length, velocity, muscles), dtype=float)
    except ValueError:
        pass
    # The Hill inverse is elementwise: the undefined entries are given a state that
    # has one (zero force, fibres at their optimal length l_M = l_opt, at rest) for
    # the batched call and blanked afterwards.
    undefined = _undefined_activation(force, length, velocity, muscles)
    p = _Params.of(muscles)
    optimal = p.l_slack + p.l_opt * np.cos(p.alpha0)  # l_M cos(alpha) = l_MT - l_s
    rest_length = np.broadcast_to(optimal, np.shape(length))
    out = activation_from_force(
        np.where(undefined, 0.0, force),
        np.where(undefined, rest_length, length),
        np.where(undefined, 0.0, velocity),
        muscles,
    )
    return np.where(undefined, np.nan, np.asarray(out, dtype=float))


def _undefined_activation(force, length, velocity, muscles) -> np.ndarray:
    """(..., n) bool: where ``activation_from_force`` has no answer (and raises).

    Its three reasons, evaluated everywhere instead of stopping at the first
    (a fibre length <= 0; f_L f_V < ``MIN_ACTIVE_FORCE`` for an enabled muscle;
    a disabled muscle asked for force), with the same arithmetic, so that a
    caller can compute a whole trajectory in one batched call and mark the
    rest undefined rather than calling row by row.
    """
    p = _Params.of(muscles)
    n = p.f_max.shape[0]
    f = as_array("force", force, (n,))
    l_mt = as_array("length", length, (n,))
    too_short = l_mt - p.l_slack <= 0
    # Any usable length where the real one has none, so the curves stay finite.
    s = _fiber_state(np.where(too_short, p.l_slack + p.l_opt, l_mt), velocity, p)
    enabled = p.f_max > 0
    weak = enabled & (active_force_length(s.l_norm) * force_velocity(s.v_norm) < MIN_ACTIVE_FORCE)
    pushed = ~enabled & (f != 0)
    return too_short | weak | pushed
