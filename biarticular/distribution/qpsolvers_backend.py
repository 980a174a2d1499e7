"""The force QP through ``qpsolvers.solve_problem`` with any installed solver.

One call per solve, no state kept: for comparing solvers, not for a control loop.
"""

from __future__ import annotations

import numpy as np

from .backend import QPAnswer, QPBackend, verified


def available(name: str) -> None:
    """Raise a ValueError naming the installed solvers unless qpsolvers has ``name``."""
    import qpsolvers

    if name not in qpsolvers.available_solvers:
        raise ValueError(
            f"solver {name!r} is not installed; qpsolvers has "
            f"{sorted(qpsolvers.available_solvers)} (and 'osqp' is the reused OSQP "
            "object, 'newton' the exact dual Newton solver of biarticular.box_qp)"
        )


class QpsolversBackend(QPBackend):
    """The force QP through qpsolvers with the solver ``name`` ("daqp", "proxqp", ...)."""

    def __init__(self, n: int, c: np.ndarray, name: str) -> None:
        available(name)
        super().__init__(n, c)
        self.name = name

    def solve(self, R, tau, upper, tol) -> QPAnswer:
        x, status, iters, ok = self.solve_cold(R, tau, upper)
        if not ok:
            return (None, status, iters, False)
        forces, ok = verified(R, tau, x, upper, tol)
        return (forces, status, iters, ok)

    def solve_cold(self, R, tau, upper) -> QPAnswer:
        import qpsolvers

        problem = qpsolvers.Problem(
            P=np.diag(self.c * self.cost_scale()), q=np.zeros(self.n),
            A=R.T.copy(), b=tau.copy(), lb=np.zeros(self.n), ub=upper.copy(),
        )  # fmt: skip
        sol = qpsolvers.solve_problem(problem, solver=self.name)
        x = sol.x if sol.x is not None else np.full(self.n, np.nan)
        ok = bool(sol.found) and bool(np.all(np.isfinite(x)))
        iters = sol.extras.get("iter", sol.extras.get("iterations", -1)) if sol.extras else -1
        try:
            iters = int(iters)
        except (TypeError, ValueError):
            iters = -1
        return (np.array(x, dtype=float), "solved" if ok else "not found", iters, ok)
