"""``Distribution``: the muscle forces of one solve, and the check of its constraints."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConstraintViolation

#: Joint names used in messages.
JOINT_NAMES: tuple[str, str] = ("shoulder", "elbow")

#: Default relative tolerance of the torque equation (see ``Distribution.check``).
DEFAULT_TOL = 1e-6


@dataclass(frozen=True)
class Distribution:
    """Muscle forces for one posture and one joint torque.

    Attributes:
        forces: (n,) muscle tensions F (N).
        R: (n, 2) moment arms used (m).
        tau: (2,) requested joint torque (N m).
        lower, upper: (n,) force bounds (N); -inf / +inf for the pseudo-inverse.
        status: "solved", "infeasible" (best effort returned with
            ``on_infeasible="warn"``) or the backend's own word.
        iterations: solver iterations (0 for the closed form, -1 if unknown).
        method: "pinv", "qp:osqp", "qp:daqp", ...
        names: (n,) muscle names, for messages.
        cost: the criterion at ``forces`` (sum c_i F_i^2; sum F_i^2 for pinv).
        solve_time: wall-clock time of the solve (s), informative only.
    """

    forces: np.ndarray
    R: np.ndarray
    tau: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    status: str
    iterations: int
    method: str
    names: tuple[str, ...]
    cost: float
    solve_time: float = float("nan")

    @property
    def torque(self) -> np.ndarray:
        """(2,) joint torque the forces produce, R^T F (N m), eq. (24) with R = -J_m."""
        return self.R.T @ self.forces

    @property
    def residual(self) -> np.ndarray:
        """(2,) tau - R^T F (N m); the shortfall per joint when infeasible."""
        return self.tau - self.torque

    @property
    def _bound_tol(self) -> float:
        finite = self.upper[np.isfinite(self.upper)]
        return 1e-9 * max(1.0, float(np.max(finite)) if finite.size else 1.0)

    @property
    def at_lower(self) -> np.ndarray:
        """(n,) bool: muscles at their lower bound (slack, F = 0 for the QP)."""
        return self.forces <= self.lower + self._bound_tol

    @property
    def at_upper(self) -> np.ndarray:
        """(n,) bool: muscles at their upper bound F_max (saturated)."""
        return self.forces >= self.upper - self._bound_tol

    @property
    def negative(self) -> np.ndarray:
        """(n,) bool: muscles asked to push (F < 0); only the pseudo-inverse does."""
        return self.forces < 0

    def check(self, tol: float = DEFAULT_TOL) -> Distribution:
        """Verify R^T F = tau and lower <= F <= upper; return self if they hold.

        Tolerances: |tau_j - (R^T F)_j| <= tol max(1 N m, |tau|_inf) for each joint
        and bound violations <= tol max(1 N, F_max,i) for each muscle.

        Raises:
            ConstraintViolation: naming the first joint or muscle that fails.
        """
        bad = np.flatnonzero(~np.isfinite(self.forces))
        if bad.size:
            raise ConstraintViolation(f"force of {self.names[bad[0]]} is {self.forces[bad[0]]}")
        scale = tol * max(1.0, float(np.max(np.abs(self.tau))))
        res = self.residual
        for j in np.flatnonzero(np.abs(res) > scale):
            raise ConstraintViolation(
                f"{self.method}: the {JOINT_NAMES[j]} torque R^T F = {self.torque[j]:.9g} N m "
                f"misses tau = {self.tau[j]:.9g} N m by {res[j]:.3g} N m (tolerance {scale:.3g}; "
                f"status {self.status!r})"
            )
        for i in range(self.forces.shape[0]):
            slack = tol * max(1.0, float(self.upper[i]) if np.isfinite(self.upper[i]) else 1.0)
            if self.forces[i] < self.lower[i] - slack:
                raise ConstraintViolation(
                    f"{self.method}: {self.names[i]} force {self.forces[i]:.9g} N is below its "
                    f"lower bound {self.lower[i]:.9g} N"
                )
            if self.forces[i] > self.upper[i] + slack:
                raise ConstraintViolation(
                    f"{self.method}: {self.names[i]} force {self.forces[i]:.9g} N exceeds its "
                    f"maximum {self.upper[i]:.9g} N"
                )
        return self
