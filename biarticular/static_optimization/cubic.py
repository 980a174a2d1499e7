"""The cubic criterion "activation3" (sum a^3, Crowninshield & Brand 1981) by Newton on its dual.

Crowninshield & Brand (1981, J. Biomech. 14:793-801) minimise the sum of cubed
muscle stresses F_i / PCSA_i, which for a muscle at its optimal length and at
rest is the sum of cubed activations up to a constant; with the Hill model it
is ``sum_i c_i a_i^3`` over 0 <= a_i <= 1 (c_i = w_i, 1 by default), and a
reserve's |a_j|^3 like a muscle's. The problem (``problem``, in activations)

    minimise  sum_i c_i |x_i|^3   s.t.   M^T x = b,   lo <= x <= u

is convex and separable, with two equality constraints, so it is solved like
the quadratic ones, on its two-dimensional Lagrange dual. For a multiplier
lambda the Lagrangian ``sum c_i |x_i|^3 - lambda . (M^T x - b)`` has the
minimiser, per coordinate (z_i = M_i . lambda),

    x_i(lambda) = clip(sign(z_i) sqrt(|z_i| / (3 c_i)), lo_i, u_i),

the dual g(lambda) = sum_i (c_i |x_i|^3 - z_i x_i) + lambda . b is concave and
continuously differentiable with gradient b - M^T x(lambda) and generalised
Hessian -sum_{free i} M_i M_i^T / (6 c_i |x_i|). Newton's method with a
backtracking (and expanding) line search on g converges to a multiplier
where the gradient vanishes; then x(lambda) satisfies every KKT condition:
stationarity 3 c_i x_i |x_i| - z_i = mu_lo - mu_up with the bound multipliers
of the clip, complementarity by construction, the bounds by the clip, and
the equality to the stopping test |b - M^T x|_inf <= 1e-12 max(1 N m,
|tau|_inf) (Newton converges quadratically here, so the tighter test of the
quadratic criteria's 1e-10 costs an iteration at most). The problem is
strictly convex, so that x is its unique minimiser.

Six to eight variables: numpy, not compiled (a solve takes about a
millisecond; this criterion is not the loop's default). Reachability is
decided before iterating by the closed-form zonotope test
(``zonotope.interval_excess``), as for the quadratic criteria.
"""

from __future__ import annotations

import numpy as np

__all__ = ["cubic_multiplier_start", "solve_cubic"]

#: Status codes, as ``quadratic``: solved, (infeasible: decided by the caller), max_iter.
SOLVED, MAX_ITER = 0, 2


def _primal(rows, lam, lo, hi, c):
    z = rows @ lam
    x = np.clip(np.sign(z) * np.sqrt(np.abs(z) / (3.0 * c)), lo, hi)
    return z, x


def _dual(rows, b, lam, lo, hi, c):
    """(g, grad g, x, z) at lam."""
    z, x = _primal(rows, lam, lo, hi, c)
    g = float(np.sum(c * np.abs(x) ** 3 - z * x) + lam @ b)
    return g, b - rows.T @ x, x, z


def cubic_multiplier_start(rows, b, c) -> np.ndarray:
    """A start multiplier: that of ``min sum c x^2, M^T x = b`` without bounds, scaled.

    For the quadratic problem x = C M lambda / 2; the cubic's x = sqrt(z / 3c)
    has the same size at the solution when lambda is scaled by the typical
    3 c |x|^2 / z; the scale only shortens the first Newton steps.
    """
    A = rows.T @ (rows / (2.0 * c)[:, None])
    try:
        lam = np.linalg.solve(A + 1e-12 * np.trace(A) * np.eye(2), b)
    except np.linalg.LinAlgError:
        return np.zeros(2)
    x = rows @ lam / (2.0 * c)
    z = rows @ lam
    big = np.abs(z) > 0
    if not np.any(big):
        return lam
    scale = float(np.median(3.0 * c[big] * x[big] ** 2 / np.abs(z[big])))
    return lam * scale if np.isfinite(scale) and scale > 0 else lam


def solve_cubic(rows, b, lo, hi, c, lam0, tau_scale: float, tol: float = 1e-12,
                max_iter: int = 200) -> tuple[np.ndarray, np.ndarray, int, int]:
    """(x (m,), lambda (2,), status code, iterations) of the cubic problem (module docstring).

    Args:
        rows: (m, 2) M; b: (2,); lo, hi, c: (m,) (c > 0, lo <= 0 <= hi for a
            muscle's activation, infinite for a reserve); lam0: (2,) start.
        tau_scale: max(1, |tau|_inf) (N m); the stopping test is
            |b - M^T x|_inf <= tol tau_scale.
    """
    lam = np.asarray(lam0, dtype=float).copy()
    g, grad, x, _ = _dual(rows, b, lam, lo, hi, c)
    tol_abs = tol * tau_scale
    for k in range(max_iter + 1):
        if np.max(np.abs(grad)) <= tol_abs:
            return x, lam, SOLVED, k
        if k == max_iter:
            break
        free = (x > lo) & (x < hi) & (x != 0.0)
        d_free = 1.0 / (6.0 * c[free] * np.abs(x[free]))
        Mf = rows[free]
        H = Mf.T @ (Mf * d_free[:, None])
        tr = float(np.trace(H))
        shift = 1e-12 * tr if tr > 0 else 1.0
        if np.linalg.det(H) <= 1e-12 * tr * tr:
            shift = max(shift, 1e-9 * tr) if tr > 0 else 1.0
        d = np.linalg.solve(H + shift * np.eye(2), grad)
        slope = float(grad @ d)
        if not slope > 0:
            d, slope = grad, float(grad @ grad)
        # The full Newton step when it reduces the residual or passes an Armijo test
        # on g (near the optimum g changes below its round-off, the residual does
        # not); else backtracking. A step whose gain is close to the linear
        # prediction (g nearly linear along d: a rank-deficient H gives a poorly
        # scaled step) is expanded while g grows by more than its round-off.
        allowance = 1e-13 * (abs(g) + float(np.sum(c * np.abs(x) ** 3)))
        norm = float(np.max(np.abs(grad)))
        trial = _dual(rows, b, lam + d, lo, hi, c)
        gain = trial[0] - g
        t = 1.0
        if not (float(np.max(np.abs(trial[1]))) < norm or gain >= 1e-4 * slope - allowance):
            for _ in range(80):
                t *= 0.5
                trial = _dual(rows, b, lam + t * d, lo, hi, c)
                if trial[0] >= g + 1e-4 * t * slope - allowance:
                    break
            else:
                break  # no ascent left in floating point
        elif gain > 0.9 * slope and slope > 1e3 * allowance:
            for _ in range(60):
                bigger = _dual(rows, b, lam + 2.0 * t * d, lo, hi, c)
                if not bigger[0] > trial[0] + allowance:
                    break
                t, trial = 2.0 * t, bigger
        lam = lam + t * d
        g, grad, x, _ = trial
    return x, lam, MAX_ITER, k
