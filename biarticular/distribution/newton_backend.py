"""The force QP by the exact dual Newton method of ``biarticular.box_qp``, warm-started.

The semismooth Newton method on the problem's two-dimensional dual, compiled
with numba (docs/distribution.md, "The exact solver"): about 4 us per
control-loop call against ~60 us for the reused OSQP problem, and exact to
machine precision. Each solve starts from the previous step's multiplier.
"""

from __future__ import annotations

import numpy as np

from ..box_qp_newton import DEFAULT_MAX_ITER, DEFAULT_TOL, STATUSES, dual_newton_kernel
from .backend import QPAnswer, QPBackend
from .osqp_backend import cold_solve


class NewtonBackend(QPBackend):
    """The exact dual Newton solve (module docstring).

    Args:
        n, c: see ``QPBackend``.
        settings: OSQP settings, for the cold fallback solve only.
    """

    name = "newton"

    def __init__(self, n: int, c: np.ndarray, settings: dict) -> None:
        super().__init__(n, c)
        self.settings = settings
        # The last step's dual multiplier, as floats (the compiled kernel takes them
        # as they are); warm is False for a cold start.
        self.lam0 = self.lam1 = 0.0
        self.warm = False

    def solve(self, R, tau, upper, tol) -> QPAnswer:
        """Same defaults as ``box_qp.solve_box_qp`` (tol 1e-10 relative, 50 iterations).

        The forces lie in 0 <= F <= u exactly (the box minimiser of the
        Lagrangian); ``ok`` also requires |tau - R^T F| <= tol max(1, |tau|_inf)
        per joint, the check the other backends make.
        """
        t0, t1 = tau.tolist()
        scale = max(1.0, abs(t0), abs(t1))
        forces = np.empty(self.n)
        l0, l1, iters, code, e0, e1 = dual_newton_kernel(
            R, self.c, upper, t0, t1, self.lam0, self.lam1, self.warm,
            DEFAULT_TOL * scale, DEFAULT_MAX_ITER, forces)  # fmt: skip
        status = STATUSES[code]
        ok = status == "solved"
        # A failed solve's multiplier can be huge (tau outside the reachable set):
        # the next step starts cold instead.
        self.warm = ok
        if ok:
            self.lam0, self.lam1 = l0, l1
            tol_abs = tol * scale
            ok = abs(e0) <= tol_abs and abs(e1) <= tol_abs
        return forces, status, int(iters), ok

    def solve_cold(self, R, tau, upper) -> QPAnswer:
        # OSQP, not Newton again: a second, independent method for the fallback.
        return cold_solve(self.c * self.cost_scale(), R, tau, upper, self.settings)
