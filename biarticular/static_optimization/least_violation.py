"""The least-violation solution of an unreachable torque, for ``InfeasibleTorque``.

When b is outside the reachable zonotope {M^T x : lo <= x <= u} (``problem``:
the muscles, at most fully activated, and any reserves cannot make tau), the
static optimization reports the admissible x closest to it,

    minimise  |M^T x - b|^2 + delta sum_i c_i x_i^2    over  lo <= x <= u,

where the tiny delta = 1e-10 trace(M M^T) / max(c) picks the least-effort
point among the minimisers of the first term (the torque M^T x is unique, x
in general not) and moves the shortfall by ~delta only. Solved by scipy's
bounded-variable least squares (``lsq_linear(method="bvls")``, an active-set
method that terminates with the exact minimiser), which takes infinite bounds
(a reserve) as they are. As ``QPDistributor``'s least-violation forces, this
is the answer of a rare path, not of the control loop's (a few hundred
microseconds).
"""

from __future__ import annotations

import numpy as np

__all__ = ["least_violation"]


def least_violation(rows, b, lo, hi, c) -> np.ndarray:
    """x (m,) within [lo, hi] minimising |M^T x - b|^2 + delta sum c x^2 (module docstring).

    Args: rows (m, 2) M, b (2,), lo, hi, c (m,), float64.
    """
    from scipy.optimize import lsq_linear

    m = rows.shape[0]
    scale = float(np.trace(rows @ rows.T))
    delta = 1e-10 * max(scale, 1e-30) / float(np.max(c))
    fixed = lo == hi
    A = np.vstack([rows.T, np.diag(np.sqrt(delta * c))])
    rhs = np.concatenate([b, np.zeros(m)])
    x = np.where(fixed, lo, 0.0)
    free = ~fixed
    if np.any(free):
        # lsq_linear wants lo < hi: fixed variables move to the right-hand side.
        rhs = rhs - A[:, fixed] @ lo[fixed]
        res = lsq_linear(A[:, free], rhs, bounds=(lo[free], hi[free]), method="bvls",
                         tol=1e-14)
        x[free] = np.clip(res.x, lo[free], hi[free])
    return x
