"""First-order activation dynamics of De Groote et al. (2016) and its inverse over a period.

Reference: F. De Groote, A. L. Kinney, A. V. Rao, B. J. Fregly, "Evaluation of
direct collocation optimal control problem formulations for solving the muscle
redundancy problem", Annals of Biomedical Engineering 44(10):2922-2936, 2016,
eq. (1)-(2); the same form as OpenSim's ``DeGrooteFregly2016Muscle``
(``activation_time_constant``, ``deactivation_time_constant``,
``activation_dynamics_smoothing``). For one muscle, excitation u and activation
a (both dimensionless, in [0, 1])::

    da/dt = ( (f + 1/2) / (tau_act (1/2 + 3/2 a)) + (1/2 + 3/2 a) (1/2 - f) / tau_deact ) (u - a)

    f = 1/2 tanh(b (u - a)),   b = 0.1 (the smooth switch between activation and
                                        deactivation, ``SMOOTHING``)

with tau_act = 15 ms and tau_deact = 60 ms by default (``DEFAULT_TAU_ACT``,
``DEFAULT_TAU_DEACT``; a muscle file may set them per muscle). For a constant
u the rate is k(a) (u - a) with k > 0, so a moves monotonically towards u and
stays in [0, 1] when it starts there.

The control loop holds the excitation over a control period dt (zero-order
hold) while the plant integrates a with the classical RK4 (``substeps`` steps
of h = dt / substeps, the same tableau as ``plant.rk4_step``, which carries a
with q and q'). ``rk4_activation`` is that map a(t_k) -> a(t_k + dt) for one
muscle; ``excitation_kernel`` inverts it: the u in [0, 1] whose RK4 map reaches
the target activation, found by a safeguarded Newton iteration on the map
itself (its u-derivative carried through the RK4 stages), so that simulating
the returned u reproduces the target to rounding (about 1e-15) whenever the
target is reachable from a in one period; otherwise u saturates at 0 or 1.

``activation_rate`` is the numpy form (any shapes, checked input);
``rate_kernel`` and the kernels below are the compiled one-state forms the
control loop and the plant call every period.
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, int64

from ._jit import EntryPoint, kernel
from ._validation import as_array

__all__ = [
    "DEFAULT_TAU_ACT",
    "DEFAULT_TAU_DEACT",
    "SMOOTHING",
    "activation_rate",
    "excitation_kernel",
    "rate_kernel",
    "rk4_activation",
    "rk4_activations_kernel",
    "step_activation",
]

#: Activation time constant tau_act (s) when a muscle gives none (De Groote et al. 2016).
DEFAULT_TAU_ACT = 0.015
#: Deactivation time constant tau_deact (s) when a muscle gives none.
DEFAULT_TAU_DEACT = 0.060
#: b, the smoothness of the tanh switch between activation and deactivation.
SMOOTHING = 0.1
#: Newton iterations of the excitation inverse, at most (it converges in 3-5).
_MAX_NEWTON = 50


def activation_rate(u, a, tau_act=DEFAULT_TAU_ACT, tau_deact=DEFAULT_TAU_DEACT,
                    smoothing: float = SMOOTHING) -> np.ndarray:
    """da/dt (1/s) of eq. (1)-(2) (module docstring), numpy over broadcast shapes.

    Args:
        u: excitations, any shape (dimensionless).
        a: activations, broadcast with u.
        tau_act, tau_deact: time constants (s), > 0, broadcast with u.
        smoothing: b of the tanh switch (> 0).

    Raises:
        ValueError: a NaN / non-numeric input, or a time constant or b <= 0.
    """
    u = as_array("u", u)
    a = as_array("a", a)
    t_a = as_array("tau_act", tau_act)
    t_d = as_array("tau_deact", tau_deact)
    for name, x in (("tau_act", t_a), ("tau_deact", t_d)):
        if np.any(x <= 0):
            raise ValueError(f"{name} must be > 0 (s), got {x}")
    if not (isinstance(smoothing, (int, float)) and math.isfinite(smoothing) and smoothing > 0):
        raise ValueError(f"smoothing must be a number > 0, got {smoothing!r}")
    f = 0.5 * np.tanh(smoothing * (u - a))
    c = 0.5 + 1.5 * a
    return ((f + 0.5) / (t_a * c) + c * (0.5 - f) / t_d) * (u - a)


@kernel
def rate_kernel(u: float, a: float, t_act: float, t_deact: float, b: float) -> float:
    """da/dt of eq. (1)-(2) for one muscle (compiled; ``activation_rate``'s arithmetic)."""
    d = u - a
    f = 0.5 * math.tanh(b * d)
    c = 0.5 + 1.5 * a
    return ((f + 0.5) / (t_act * c) + c * (0.5 - f) / t_deact) * d


@kernel
def _rate_and_partials(u: float, a: float, t_act: float, t_deact: float, b: float):
    """(da/dt, its derivative in u, its derivative in a) for one muscle."""
    d = u - a
    th = math.tanh(b * d)
    f = 0.5 * th
    c = 0.5 + 1.5 * a
    k = (f + 0.5) / (t_act * c) + c * (0.5 - f) / t_deact
    df = 0.5 * b * (1.0 - th * th)  # df/du = -df/da
    dk_du = df * (1.0 / (t_act * c) - c / t_deact)
    dk_da = -dk_du - 1.5 * (f + 0.5) / (t_act * c * c) + 1.5 * (0.5 - f) / t_deact
    return k * d, dk_du * d + k, dk_da * d - k


@kernel
def rk4_activation(a: float, u: float, t_act: float, t_deact: float, b: float, h: float,
                   steps: int) -> float:
    """a after ``steps`` classical RK4 steps of h (s) with u held (one muscle, compiled).

    The stages are ``plant.rk4_step``'s: k1 = r(a), k2 = r(a + h/2 k1),
    k3 = r(a + h/2 k2), k4 = r(a + h k3), a+ = a + h/6 (k1 + 2 k2 + 2 k3 + k4).
    """
    hh, h6 = 0.5 * h, h / 6.0
    for _ in range(steps):
        k1 = rate_kernel(u, a, t_act, t_deact, b)
        k2 = rate_kernel(u, a + hh * k1, t_act, t_deact, b)
        k3 = rate_kernel(u, a + hh * k2, t_act, t_deact, b)
        k4 = rate_kernel(u, a + h * k3, t_act, t_deact, b)
        a = a + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return a


@kernel
def _rk4_with_du(a: float, u: float, t_act: float, t_deact: float, b: float, h: float,
                 steps: int):
    """(``rk4_activation``, its derivative in u): the u-sensitivity carried through the stages."""
    hh, h6 = 0.5 * h, h / 6.0
    s = 0.0  # d a / d u
    for _ in range(steps):
        k1, k1u, k1a = _rate_and_partials(u, a, t_act, t_deact, b)
        s1 = k1u + k1a * s
        a2, s2a = a + hh * k1, s + hh * s1
        k2, k2u, k2a = _rate_and_partials(u, a2, t_act, t_deact, b)
        s2 = k2u + k2a * s2a
        a3, s3a = a + hh * k2, s + hh * s2
        k3, k3u, k3a = _rate_and_partials(u, a3, t_act, t_deact, b)
        s3 = k3u + k3a * s3a
        a4, s4a = a + h * k3, s + h * s3
        k4, k4u, k4a = _rate_and_partials(u, a4, t_act, t_deact, b)
        s4 = k4u + k4a * s4a
        a = a + h6 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        s = s + h6 * (s1 + 2.0 * s2 + 2.0 * s3 + s4)
    return a, s


@kernel
def excitation_kernel(a0, target, t_act, t_deact, b: float, h: float, steps: int,
                      alive, u_out, a_out, saturated_out) -> int:
    """The excitations that bring activations a0 to ``target`` over one period (compiled).

    For each muscle i the u_i in [0, 1] with ``rk4_activation(a0_i, u_i, ...) ==
    target_i``: u = 0 or 1 when the target lies beyond what that u reaches (the
    map is increasing in u), otherwise a Newton iteration on the map, kept
    inside the bracket that shrinks around the root (bisection when a step
    leaves it), to |map - target| <= 1e-14. A muscle with ``alive[i]`` false
    gets u = 0.

    Args:
        a0, target: (n,) activations now and wanted after the period.
        t_act, t_deact: (n,) time constants (s).
        b: the tanh switch's smoothness (``SMOOTHING``).
        h, steps: the plant's RK4 step (s) and steps per period.
        alive: (n,) bool.
        u_out: (n,) output excitations; a_out: (n,) output, the activations the
            map gives for them (the plant's, after the period); saturated_out:
            (n,) bool output, u at 0 or 1 with the target out of reach.

    Returns:
        the number of saturated excitations (u = 0 or 1 with the target out of reach).
    """
    saturated = 0
    for i in range(a0.shape[0]):
        a, ta, td = a0[i], t_act[i], t_deact[i]
        saturated_out[i] = False
        if not alive[i]:
            u_out[i] = 0.0
            a_out[i] = rk4_activation(a, 0.0, ta, td, b, h, steps)
            continue
        want = target[i]
        lo_a = rk4_activation(a, 0.0, ta, td, b, h, steps)
        if want <= lo_a:
            u_out[i], a_out[i] = 0.0, lo_a
            saturated_out[i] = want < lo_a - 1e-12
            saturated += saturated_out[i]
            continue
        hi_a = rk4_activation(a, 1.0, ta, td, b, h, steps)
        if want >= hi_a:
            u_out[i], a_out[i] = 1.0, hi_a
            saturated_out[i] = want > hi_a + 1e-12
            saturated += saturated_out[i]
            continue
        lo, hi = 0.0, 1.0
        u = (want - lo_a) / (hi_a - lo_a)  # the secant of the bracket: close already
        got = want
        for _ in range(_MAX_NEWTON):
            got, slope = _rk4_with_du(a, u, ta, td, b, h, steps)
            err = got - want
            if err > 0.0:
                hi = u
            else:
                lo = u
            if abs(err) <= 1e-14:
                break
            step = u - err / slope if slope > 0.0 else -1.0
            u = step if lo < step < hi else 0.5 * (lo + hi)
            if hi - lo <= 1e-15:
                break
        u_out[i], a_out[i] = u, rk4_activation(a, u, ta, td, b, h, steps)
    return saturated


@kernel
def rk4_activations_kernel(a0, u, t_act, t_deact, b: float, h: float, steps: int, out) -> None:
    """``rk4_activation`` for each of n muscles: out[i] = map(a0[i], u[i]) (compiled)."""
    for i in range(a0.shape[0]):
        out[i] = rk4_activation(a0[i], u[i], t_act[i], t_deact[i], b, h, steps)


def step_activation(a, u, h: float, steps: int = 1, tau_act=DEFAULT_TAU_ACT,
                    tau_deact=DEFAULT_TAU_DEACT, smoothing: float = SMOOTHING) -> np.ndarray:
    """Activations (n,) after ``steps`` RK4 steps of h (s) with excitations u (n,) held.

    The checked form of ``rk4_activations_kernel`` (time constants scalars or (n,)).

    Raises:
        ValueError: bad shapes, NaN, h or a time constant <= 0, steps < 1.
    """
    a = np.ascontiguousarray(as_array("a", a), dtype=float).reshape(-1)
    u = np.ascontiguousarray(as_array("u", u), dtype=float).reshape(-1)
    if u.shape != a.shape:
        raise ValueError(f"u must have the shape of a {a.shape}, got {u.shape}")
    t_a = np.ascontiguousarray(np.broadcast_to(as_array("tau_act", tau_act), a.shape), float)
    t_d = np.ascontiguousarray(np.broadcast_to(as_array("tau_deact", tau_deact), a.shape), float)
    for name, x in (("tau_act", t_a), ("tau_deact", t_d)):
        if np.any(x <= 0):
            raise ValueError(f"{name} must be > 0 (s), got {x}")
    if not (isinstance(h, (int, float)) and math.isfinite(h) and h > 0):
        raise ValueError(f"h must be a step > 0 (s), got {h!r}")
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    out = np.empty_like(a)
    rk4_activations_kernel(a, u, t_a, t_d, float(smoothing), float(h), steps, out)
    return out


#: ``excitation_kernel`` for the control loop's types (``_jit.EntryPoint``: no
#: per-call typing, once a period in muscle mode): a0, target, t_act, t_deact (n,)
#: float64 and alive (n,) bool of any layout, the outputs C-contiguous (n,).
excitation_entry = EntryPoint(excitation_kernel, int64(
    float64[:], float64[:], float64[:], float64[:], float64, float64, int64, boolean[:],
    float64[::1], float64[::1], boolean[::1]))
