"""What each muscle can do at one state (q, q'): its active gain and its passive force.

With a rigid tendon (docs/hill.md, "Musculotendon force") the tension of muscle i
at activation a_i is affine in a_i:

    F_i = a_i g_i + p_i,    g_i = F_max,i f_L(l~_i) f_V(v~_i) cos(alpha_i)   (N per unit a)
                            p_i = F_max,i f_PE(l~_i) cos(alpha_i)            (N)

with the musculotendon length L_i(q) and lengthening speed L'_i = -R_i . q'
(``MuscleSet.lengths_and_moment_arms``, R = -dL/dq), the fibre state of
``hill.fiber_state`` and the curves of ``biarticular.hill``. Two switches:
``passive=False`` sets p = 0 (OpenSim's static optimization leaves passive
force out) and ``force_velocity=False`` sets f_V = 1 (isometric capacity).

One choice of our own: f_V is clipped at 0. Beyond the maximum shortening
speed (v~ < -1) the published curve turns negative, which would make a muscle
push when activated; a muscle shortening that fast makes no active force, so
g_i = 0 there and its activation cannot change its force.

Curve families. Each muscle's f_L, f_V and f_PE come from one family, named
by the muscles' optional ``curves`` attribute, one entry per muscle:
"degroote2016" (``biarticular.hill``, the default: a set without ``curves``
keeps exactly these) or "thelen2003" (``biarticular.thelen``, with the
muscle's ``ThelenCurveParameters`` from ``muscles.thelen_parameters``, as
``osim.OsimMuscleSet`` gives them). Thelen's f_V depends on activation
(c = 0.25 + 0.75 a scales the maximum speed); the gain is evaluated at a = 1,
as OpenSim's StaticOptimization scales each muscle by
``calcInextensibleTendonActiveFiberForce(s, 1.0)``, so F = a g stays affine in
a. Both families share the rigid-tendon fibre state of ``hill.fiber_state``
(constant fibre height, the pennation model of OpenSim's
``MuscleFixedWidthPennationModel``).

``hill_terms`` evaluates this with ``biarticular.hill`` (numpy, checked: a fibre
length <= 0 raises ``ValueError`` naming the muscle); ``hill_terms_kernel`` is
the same arithmetic compiled for one state, the control loop's path, whose
answers the tests compare with ``hill_terms``. The kernel reads the curves'
constants from ``biarticular.hill``, so both use the same published values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import hill, thelen
from .._jit import kernel

__all__ = ["CURVE_FAMILIES", "HillTerms", "curve_families", "hill_terms", "hill_terms_kernel",
           "muscle_table"]

#: The curve families a muscle's ``curves`` entry may name (module docstring).
CURVE_FAMILIES = ("degroote2016", "thelen2003")

_B = hill.ACTIVE_FORCE_LENGTH_PARAMS
_B11, _B21, _B31, _B41 = _B[0]
_B12, _B22, _B32, _B42 = _B[1]
_B13, _B23, _B33, _B43 = _B[2]
_D1, _D2, _D3, _D4 = hill.FORCE_VELOCITY_PARAMS
_KPE = hill.PASSIVE_KPE
_E0 = hill.PASSIVE_E0
_PASSIVE_SCALE = math.expm1(_KPE)

#: Rows of ``muscle_table``: F_max (N), l_opt (m), l_s (m), v_max (m/s), the
#: constant fibre height l_opt sin(alpha0) (m) of the pennation model, and the
#: passive curve's offset c (``hill.passive_offset`` of the set's ``passive_form``).
TABLE_ROWS = ("f_max", "optimal_fiber_length", "tendon_slack_length",
              "max_contraction_velocity", "fiber_height", "passive_offset")


@dataclass(frozen=True)
class HillTerms:
    """The Hill model of n muscles at one state, as the static optimization uses it.

    Attributes (all (n,)):
        gains: g_i = F_max f_L f_V cos(alpha), N per unit activation (>= 0).
        passive: p_i = F_max f_PE cos(alpha), N (0 with ``passive=False``;
            slightly negative below the optimal length with the published
            f_PE curve, docs/hill.md).
        l_norm: l_M / l_opt; v_norm: v_M / v_max (lengthening positive).
        f_l, f_v, f_pe: the curves' values (f_v = 1 with
            ``force_velocity=False``; clipped at 0; f_pe = 0 with ``passive=False``).
        cos_pennation: cos(alpha).
    """

    gains: np.ndarray
    passive: np.ndarray
    l_norm: np.ndarray
    v_norm: np.ndarray
    f_l: np.ndarray
    f_v: np.ndarray
    f_pe: np.ndarray
    cos_pennation: np.ndarray


def hill_terms(muscles, lengths, velocities, *, passive: bool = True,
               force_velocity: bool = True, f_max=None) -> HillTerms:
    """Active gains and passive forces (module docstring) through ``biarticular.hill``.

    The checked path's form, the curves of ``biarticular.hill`` themselves;
    ``hill_terms_kernel`` is the compiled one-state mirror for the control loop,
    where numpy's per-call cost (about 0.5 ms here) would dominate.

    Args:
        muscles: a muscle-like object (``MuscleSet``, ``hill.MuscleProperties``).
        lengths: (n,) musculotendon lengths L (m).
        velocities: (n,) lengthening speeds L' (m/s).
        passive, force_velocity: the switches of the module docstring.
        f_max: (n,) N overriding ``muscles.f_max`` (0 for a failed muscle), or None.

    Raises:
        ValueError: from ``hill.fiber_state``: a fibre length <= 0 (the
            musculotendon not longer than its tendon), naming the muscle.
    """
    state = hill.fiber_state(lengths, velocities, muscles)
    f_l = hill.active_force_length(state.l_norm)
    f_v = (np.maximum(hill.force_velocity(state.v_norm), 0.0) if force_velocity
           else np.ones_like(f_l))
    form = getattr(muscles, "passive_form", None) or "degroote2016"
    f_pe = hill.passive_force_length(state.l_norm, form) if passive else np.zeros_like(f_l)
    families = curve_families(muscles)
    if families is not None:
        # the Thelen muscles' entries replace the De Groote ones, per muscle
        params = muscles.thelen_parameters
        for i, family in enumerate(families):
            if family != "thelen2003":
                continue
            p = params[i]
            f_l[i] = thelen.active_force_length(state.l_norm[i], p)
            if force_velocity:  # at activation 1 (module docstring); >= 0 by construction
                f_v[i] = thelen.force_velocity(state.v_norm[i], 1.0, p)
            if passive:
                f_pe[i] = thelen.passive_force_length(state.l_norm[i], p)
    f_max = np.asarray(muscles.f_max if f_max is None else f_max, dtype=float)
    cos_a = state.cos_pennation
    return HillTerms(
        gains=f_max * f_l * f_v * cos_a, passive=f_max * f_pe * cos_a,
        l_norm=state.l_norm, v_norm=state.v_norm, f_l=f_l, f_v=f_v, f_pe=f_pe,
        cos_pennation=cos_a,
    )  # fmt: skip


def curve_families(muscles) -> tuple[str, ...] | None:
    """The checked ``curves`` of ``muscles`` (one family name per muscle), or None
    when it has none or names only "degroote2016" (``biarticular.hill`` throughout).

    Raises:
        ValueError: ``curves`` of the wrong length or naming an unknown family, or
            a "thelen2003" muscle without a ``ThelenCurveParameters`` in
            ``muscles.thelen_parameters``, naming the muscle.
    """
    curves = getattr(muscles, "curves", None)
    if curves is None:
        return None
    names = tuple(muscles.names)
    curves = tuple(curves)
    if len(curves) != len(names):
        raise ValueError(f"muscles.curves has {len(curves)} entries for {len(names)} muscles")
    params = getattr(muscles, "thelen_parameters", None)
    for i, family in enumerate(curves):
        if family not in CURVE_FAMILIES:
            raise ValueError(f"muscles.curves of {names[i]} is {family!r}; it must be one of "
                             f"{CURVE_FAMILIES}")
        if family == "thelen2003" and not (
                params is not None and len(params) == len(names)
                and isinstance(params[i], thelen.ThelenCurveParameters)):
            raise ValueError(f"muscle {names[i]} uses the thelen2003 curves but "
                             "muscles.thelen_parameters gives it no ThelenCurveParameters")
    return None if all(c == "degroote2016" for c in curves) else curves


def muscle_table(muscles, f_max=None) -> np.ndarray:
    """(6, n) C-contiguous float64 table of ``TABLE_ROWS`` for ``hill_terms_kernel``.

    ``max_contraction_velocity`` None means ``hill.DEFAULT_MAX_CONTRACTION_VELOCITY``
    optimal lengths per second and ``pennation_angle`` None means 0, as in
    ``biarticular.hill``; ``f_max`` (n,) overrides ``muscles.f_max``.
    """
    l_opt = np.asarray(muscles.optimal_fiber_length, dtype=float)
    v_max = getattr(muscles, "max_contraction_velocity", None)
    v_max = (hill.DEFAULT_MAX_CONTRACTION_VELOCITY * l_opt if v_max is None
             else np.asarray(v_max, dtype=float))
    alpha0 = getattr(muscles, "pennation_angle", None)
    alpha0 = np.zeros_like(l_opt) if alpha0 is None else np.asarray(alpha0, dtype=float)
    f = np.asarray(muscles.f_max if f_max is None else f_max, dtype=float)
    offset = hill.passive_offset(getattr(muscles, "passive_form", None) or "degroote2016")
    table = np.vstack([f, l_opt, np.asarray(muscles.tendon_slack_length, dtype=float), v_max,
                       l_opt * np.sin(alpha0), np.full_like(l_opt, offset)])  # fmt: skip
    return np.ascontiguousarray(table)


@kernel
def hill_terms_kernel(L, R, v0: float, v1: float, table, passive: bool, force_velocity: bool,
                      g, p) -> int:
    """``hill_terms`` for one state, compiled: gains into g (n,), passive forces into p (n,).

    The control loop's form (one state, a few microseconds with the solve);
    ``hill_terms`` stays beside it as the checked path through ``biarticular.hill``.

    Args:
        L: (n,) musculotendon lengths (m); R: (n, 2) moment arms (m);
            (v0, v1): joint velocities q' (rad/s), so L'_i = -(R_i . q').
        table: (6, n) ``muscle_table``.
        passive, force_velocity: the switches of the module docstring.
        g, p: (n,) float64 outputs (N per unit activation, N).

    Returns:
        -1, or the index of the first muscle whose fibre length is <= 0
        (L_i <= l_s,i), where g and p are left unset.
    """
    for i in range(L.shape[0]):
        f_max = table[0, i]
        l_opt = table[1, i]
        along = L[i] - table[2, i]
        if not along > 0.0:
            return i
        height = table[4, i]
        l_m = math.sqrt(along * along + height * height)
        cos_a = along / l_m
        x = l_m / l_opt
        fl = (_B11 * math.exp(-0.5 * (x - _B21) ** 2 / (_B31 + _B41 * x) ** 2)
              + _B12 * math.exp(-0.5 * (x - _B22) ** 2 / (_B32 + _B42 * x) ** 2)
              + _B13 * math.exp(-0.5 * (x - _B23) ** 2 / (_B33 + _B43 * x) ** 2))
        fv = 1.0
        if force_velocity:
            v_norm = -(R[i, 0] * v0 + R[i, 1] * v1) * cos_a / table[3, i]
            fv = max(_D1 * math.asinh(_D2 * v_norm + _D3) + _D4, 0.0)
        g[i] = f_max * fl * fv * cos_a
        if not passive:
            p[i] = 0.0
        elif table[5, i] == 1.0:  # the published curve; expm1 is exact near l~ = 1
            p[i] = f_max * (math.expm1(_KPE * (x - 1.0) / _E0) / _PASSIVE_SCALE) * cos_a
        else:  # OpenSim's, shifted to 0 at l~ = 0.2
            c = table[5, i]
            p[i] = f_max * ((math.exp(_KPE * (x - 1.0) / _E0) - c) / (math.exp(_KPE) - c)) * cos_a
    return -1
