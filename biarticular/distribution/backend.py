"""``QPBackend``: what every solver of the force QP provides to ``QPDistributor``.

The problem (docs/distribution.md, "The non-negative QP"):

    min_F  sum_i c_i F_i^2   s.t.   R^T F = tau,   0 <= F <= u

for R (n, 2) in m, tau (2,) in N m, cost diagonal c (n,) in 1/N^2 and upper
bounds u (n,) in N (0 for a disabled muscle). One backend per file, as
qpsolvers keeps one solver per file: ``osqp_backend`` (one reused OSQP
problem), ``newton_backend`` (the exact dual Newton method of
``biarticular.box_qp``), ``qpsolvers_backend`` (any other solver, one call each).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np


class QPAnswer(NamedTuple):
    """A backend's answer: (forces, status, iterations, ok).

    Backends return it as a plain tuple of these four fields (a NamedTuple's
    construction costs as much as a warm solve); this class names them.

    Attributes:
        forces: (n,) forces (N), clipped to [0, u]; None when the backend found none.
        status: the backend's word ("solved", "primal infeasible", ...).
        iterations: iterations used (-1 if unknown).
        ok: solved, and |tau - R^T F| <= tol max(1, |tau|_inf) N m per joint.
    """

    forces: np.ndarray | None
    status: str
    iterations: int
    ok: bool


class QPBackend(ABC):
    """A solver of the force QP (module docstring), kept from one solve to the next.

    Args:
        n: number of muscles.
        c: (n,) cost diagonal (1/N^2), > 0.
    """

    #: The name ``QPDistributor(solver=...)`` selects this backend by.
    name: str

    def __init__(self, n: int, c: np.ndarray) -> None:
        self.n = n
        self.c = c

    def set_cost(self, c: np.ndarray) -> None:
        """A new cost diagonal (n,) (1/N^2), e.g. after F_max changed."""
        self.c = c

    @abstractmethod
    def solve(self, R: np.ndarray, tau: np.ndarray, upper: np.ndarray, tol: float) -> QPAnswer:
        """Solve for checked float64 R (n, 2), tau (2,), upper (n,); ``tol`` relative."""

    @abstractmethod
    def solve_cold(self, R: np.ndarray, tau: np.ndarray, upper: np.ndarray) -> QPAnswer:
        """A cold solve with tight tolerances (the fallback when ``solve`` failed);
        ``forces`` unclipped and unverified (the caller verifies)."""

    def cost_scale(self) -> float:
        """1 / max(c): a positive factor on the cost does not move the minimiser, and
        weights of O(1) keep a solver's scaling and dual tolerances sensible."""
        return 1.0 / float(np.max(self.c))


def verified(R: np.ndarray, tau: np.ndarray, x: np.ndarray, upper: np.ndarray, tol: float):
    """(x clipped to [0, upper], whether |tau - R^T F| <= tol max(1, |tau|_inf) per joint)."""
    # Polishing lands on the bounds to ~1e-15; clip that dust so that a disabled
    # muscle is exactly 0. Anything larger shows in the residual check.
    forces = np.minimum(np.maximum(x, 0.0), upper)
    t1, t2 = tau.tolist()  # in floats: this runs every control step
    r1, r2 = (R.T @ forces).tolist()
    scale = tol * max(1.0, abs(t1), abs(t2))
    return forces, abs(t1 - r1) <= scale and abs(t2 - r2) <= scale
