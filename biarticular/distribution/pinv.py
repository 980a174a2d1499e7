"""The paper's pseudo-inverse distribution, eq. (25)-(26)."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from .._jit import kernel
from .._validation import as_array
from ..muscles import MUSCLE_NAMES
from .base import Distributor, checked_problem, muscle_names, numerical_rank
from .result import Distribution


class RankDeficient(ValueError):
    """The pseudo-inverse's R has rank < 2 (a ``ValueError``, so callers that catch
    that keep working); lets a caller (the simulation) tell it from other bad input."""


class PseudoInverseDistributor(Distributor):
    """The paper's distribution, eq. (25)-(26): minimum norm plus a null-space term.

    ``F = (R^T)^+ tau + (I - (R^T)^+ R^T) k_c``, ``(R^T)^+ = R (R^T R)^-1``;
    computed as ``F = k_c + R (R^T R)^-1 (tau - R^T k_c)`` (same value, one
    2 x 2 solve). The result satisfies R^T F = tau exactly and is returned as
    it is: negative (pushing) forces included, no bounds.

    Args:
        k_c: (n,) null-space preference (N); the paper's [1 1 1 1 1 1] (one per
            muscle of the default set) when None. With k_c = 0 the result is
            the least-norm solution of R^T F = tau.
        names: muscle names for messages (default: the default set's names).
        rank_tol: R counts as rank-deficient when its smaller singular value is
            below rank_tol times the larger one (R^T R is then not invertible).
    """

    def __init__(self, k_c=None, *, names: Sequence[str] | None = None, rank_tol: float = 1e-10):
        k_c = np.ones(len(MUSCLE_NAMES)) if k_c is None else as_array("k_c", k_c)
        if k_c.ndim != 1 or k_c.shape[0] == 0:
            raise ValueError(f"k_c must have shape (n,) with n >= 1 muscles, got shape {k_c.shape}")
        self.k_c = k_c
        self.n = int(k_c.shape[0])
        self.names = muscle_names(names, self.n)
        if isinstance(rank_tol, bool) or not isinstance(rank_tol, (int, float, np.integer,
                                                                   np.floating)):
            raise TypeError(f"rank_tol must be a number in [0, 1), got {rank_tol!r}")
        if not 0.0 <= float(rank_tol) < 1.0:
            raise ValueError(f"rank_tol must be a number in [0, 1), got {rank_tol!r}")
        self.rank_tol = float(rank_tol)

    def solve(self, R, tau) -> Distribution:
        """Forces for moment arms R (n, 2) in m and joint torque tau (2,) in N m.

        Raises:
            ValueError: bad shapes or NaN; R of rank < 2 (e.g. the paper's
                geometry at q = 0), where eq. (26) is undefined.
        """
        t0 = time.perf_counter()
        R, tau = checked_problem(R, tau, self.n, "k_c")
        forces = self.forces_unchecked(R, tau)
        n_inf = np.full(self.n, np.inf)
        return Distribution(
            forces=forces, R=R, tau=tau, lower=-n_inf, upper=n_inf, status="solved",
            iterations=0, method="pinv", names=self.names, cost=float(forces @ forces),
            solve_time=time.perf_counter() - t0,
        )  # fmt: skip

    def forces_unchecked(self, R: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The forces of ``solve`` for already checked (n, 2) and (2,) float64 arrays.

        The control loop's path (``Distributor.forces_unchecked``): the compiled
        eq. (25)-(26), no input checks, no ``Distribution``.

        Raises:
            RankDeficient: R has rank < 2 here.
        """
        forces = np.empty(R.shape[0])
        if not pinv_kernel(R, tau, self.k_c, self.rank_tol, forces):
            raise RankDeficient(
                f"pinv: R has rank {numerical_rank(R, self.rank_tol)} < 2 at this posture "
                f"(singular values {np.linalg.svd(R, compute_uv=False)} m): (R^T)^+ = "
                "R (R^T R)^-1 of eq. (26) does not exist and some joint torques need no or "
                "infinite force"
            )
        return forces


@kernel
def pinv_kernel(R, tau, k_c, rank_tol: float, out) -> bool:
    """out = k_c + R (R^T R)^-1 (tau - R^T k_c), eq. (25)-(26) (compiled).

    Returns False, leaving ``out`` undefined, when R (n, 2) is rank-deficient:
    the eigenvalues of the 2 x 2 R^T R in closed form give cond(R)^2 =
    l_max / l_min, and l_min <= rank_tol^2 l_max counts as singular.
    """
    n = R.shape[0]
    m00 = m01 = m11 = b0 = b1 = 0.0
    for i in range(n):
        m00 += R[i, 0] * R[i, 0]
        m01 += R[i, 0] * R[i, 1]
        m11 += R[i, 1] * R[i, 1]
        b0 += R[i, 0] * k_c[i]
        b1 += R[i, 1] * k_c[i]
    half_tr = 0.5 * (m00 + m11)
    det = m00 * m11 - m01 * m01
    # The rank test uses det(R^T R) = (r11 r22)^2 of R = QR (Gram-Schmidt on R's
    # two columns), not m00 m11 - m01^2, which cancels for a nearly singular R
    # (its error ~1e-16 m00 m11 exceeds a true det of a singular-value ratio
    # below ~1e-8); then l_min = det / l_max, not half_tr - disc (cancels too).
    if m00 == 0.0:
        return False
    r12 = m01 / m00
    r22_sq = 0.0
    for i in range(n):
        w = R[i, 1] - r12 * R[i, 0]
        r22_sq += w * w
    det_qr = m00 * r22_sq
    l_max = half_tr + max(half_tr * half_tr - det_qr, 0.0) ** 0.5
    l_min = det_qr / l_max
    if not l_min > rank_tol**2 * l_max:
        return False
    b0, b1 = tau[0] - b0, tau[1] - b1
    y0 = (m11 * b0 - m01 * b1) / det
    y1 = (m00 * b1 - m01 * b0) / det
    for i in range(n):
        out[i] = k_c[i] + (R[i, 0] * y0 + R[i, 1] * y1)
    return True
