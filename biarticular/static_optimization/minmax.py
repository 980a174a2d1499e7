"""The "minmax" criterion: the smallest peak activation (Rasmussen, Damsgaard & Voigt 2001).

    minimise  t = max_i w_i |x_i|   s.t.   M^T x = b,   lo <= x <= u

in activations (``problem``; w_i = 1 by default; a reserve's |a_j| counts
like a muscle's activation). It is a linear programme, solved here exactly in
closed form. For a peak t the admissible x form the box
x_i in [max(lo_i, -t / w_i), min(u_i, t / w_i)], whose image under M^T is a
zonotope Z(t) with support function

    h_t(n) = sum_i |n . M_i| min(cap_i(n), t / w_i),
    cap_i(n) = u_i if n . M_i > 0 else -lo_i          (0 <= cap_i <= inf),

and the same edge normals for every t > 0 (+-perp(M_i) / |M_i|, plus
+-M_i / |M_i|, of the variables that are not fixed). b is in Z(t) iff
n . b <= h_t(n) for each of those normals, and each h_t(n) is a
nondecreasing, concave, piecewise-linear function of t with kinks at
t = w_i cap_i(n); so the smallest peak is

    t* = max over normals n with n . b > 0 of  min {t : h_t(n) >= n . b},

each a walk over at most m kinks, and inf (unreachable) when some n . b
exceeds h_inf(n). ``peak_activation`` returns t*; the tests compare it with
scipy's HiGHS LP solver.

The minimiser is not unique (only the muscles that set the peak are
determined), so, as Rasmussen et al. suggest, ``solve_minmax`` picks among
the minimisers the one with the least sum of squared activations: the box QP
``min sum w_i x_i^2`` over the box of t* (1 + 1e-9) by the exact dual Newton
solver (``box_qp``, lower bounds); the 1e-9 keeps the tie-break's feasible
set from being a single face of Z, where its dual has no finite maximiser.
The peak returned is then within 1e-9 t* of the minimum.
"""

from __future__ import annotations

import math

import numpy as np

from ..box_qp_newton import bounded_dual_newton_kernel

__all__ = ["PEAK_SLACK", "peak_activation", "solve_minmax"]

#: Relative slack of the tie-break's box over the smallest peak (module docstring).
PEAK_SLACK = 1e-9

#: Status codes, as ``quadratic``.
SOLVED, INFEASIBLE, MAX_ITER = 0, 1, 2


def _normals(rows: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(K, 2) unit edge normals of the zonotopes Z(t): both signs of perp and parallel."""
    free = (hi > lo) & (np.hypot(rows[:, 0], rows[:, 1]) > 0)
    G = rows[free]
    if G.shape[0] == 0:
        return np.zeros((0, 2))
    G = G / np.hypot(G[:, 0], G[:, 1])[:, None]
    perp = np.column_stack([-G[:, 1], G[:, 0]])
    return np.vstack([perp, -perp, G, -G])


def _smallest_peak_along(d: np.ndarray, cap: np.ndarray, w: np.ndarray, need: float) -> float:
    """min {t >= 0 : sum_i |d_i| min(cap_i, t / w_i) >= need} (need > 0), or inf."""
    a = np.abs(d)
    use = (a > 0) & (cap > 0)
    a, cap, w = a[use], cap[use], w[use]
    if a.size == 0:
        return math.inf
    kinks = cap * w  # t at which variable i reaches its cap (inf for a reserve)
    order = np.argsort(kinks)
    a, w, kinks = a[order], w[order], kinks[order]
    # dh/dt between kink i-1 and kink i: the variables not yet at their cap
    slopes = np.cumsum((a / w)[::-1])[::-1]
    t_prev, h_prev = 0.0, 0.0
    for i in range(a.size):
        t_k, slope = float(kinks[i]), float(slopes[i])
        h_k = h_prev + slope * (t_k - t_prev) if math.isfinite(t_k) else math.inf
        if h_k >= need:
            return t_prev + (need - h_prev) / slope
        t_prev, h_prev = t_k, h_k
    return math.inf


def peak_activation(rows, b, lo, hi, w) -> float:
    """t* = min max_i w_i |x_i| over M^T x = b, lo <= x <= hi (module docstring); inf if none.

    Args: rows (m, 2), b (2,), lo, hi (m,) with lo <= 0 <= hi, w (m,) > 0.
    """
    b = np.asarray(b, dtype=float)
    normals = _normals(rows, lo, hi)
    if normals.shape[0] == 0:
        # Z(t) = {0} (activations: every variable fixed at 0): only b = 0 is reachable
        return 0.0 if b[0] == 0.0 and b[1] == 0.0 else math.inf
    t_star = 0.0
    D = normals @ rows.T  # (K, m): n . M_i
    need = normals @ b
    for k in np.flatnonzero(need > 0.0):
        d = D[k]
        cap = np.where(d > 0, hi, -lo)
        t_star = max(t_star, _smallest_peak_along(d, cap, w, float(need[k])))
        if not math.isfinite(t_star):
            return math.inf
    return t_star


def solve_minmax(rows, b, lo, hi, w, w2, tau_scale: float, t_star: float | None = None,
                 max_iter: int = 200) -> tuple[np.ndarray, float, int, int]:
    """(x, t*, status code, iterations): the least-squares minimiser of the peak.

    Args:
        rows, b, lo, hi, w: as ``peak_activation``; w2: (m,) weights of the
            tie-break's sum w2_i x_i^2; tau_scale: max(1, |tau|_inf) N m.
        t_star: the smallest peak if already known (e.g. from an LP solver).
    """
    if t_star is None:
        t_star = peak_activation(rows, b, lo, hi, w)
    m = rows.shape[0]
    x = np.zeros(m)
    if not math.isfinite(t_star):
        return x, t_star, INFEASIBLE, 0
    level = t_star * (1.0 + PEAK_SLACK)
    lo_t = np.ascontiguousarray(np.maximum(lo, -level / w))
    hi_t = np.ascontiguousarray(np.minimum(hi, level / w))
    _, _, iters, code, _, _ = bounded_dual_newton_kernel(
        np.ascontiguousarray(rows), np.ascontiguousarray(w2), lo_t, hi_t, float(b[0]),
        float(b[1]), 0.0, 0.0, False, 1e-10 * tau_scale, max_iter, x)  # fmt: skip
    return x, t_star, int(code), int(iters)
