"""``StaticOptimizationResult``: a ``Distribution`` with activations, passive forces, reserves."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..distribution import DEFAULT_TOL, JOINT_NAMES, Distribution
from ..errors import ConstraintViolation

__all__ = ["StaticOptimizationResult"]


@dataclass(frozen=True, kw_only=True)
class StaticOptimizationResult(Distribution):
    """One static optimization at a state (q, q'): a ``Distribution`` that also carries
    the activations, passive forces and reserve torques.

    The forces are F_i = a_i g_i + p_i (``hill_terms``); the ``Distribution``
    bounds are the forces at a = 0 and a = 1: ``lower = passive_forces``,
    ``upper = passive_forces + active_gains``. ``torque`` is what muscles and
    reserves make together, R^T F + reserve_torques, so ``residual`` and
    ``check`` test R^T F + reserves = tau.

    Attributes (besides those of ``Distribution``):
        q, v: (2,) the state (rad, rad/s).
        criterion: the criterion's name ("activation2", ...).
        activations: (n,) a_i, within [0, 1].
        passive_forces: (n,) p_i (N).
        active_gains: (n,) g_i = F_max f_L f_V cos(alpha) (N per unit activation).
        reserve_torques: (2,) the reserves' torque per joint (N m; 0 without one).
        reserve_activations: (2,) their activations, torque / optimal torque
            (unbounded; 0 without a reserve).
        reserve_optimal_torques: (2,) the optimal torque of each joint's reserve
            (N m; 0 without one).
    """

    q: np.ndarray
    v: np.ndarray
    criterion: str
    activations: np.ndarray
    passive_forces: np.ndarray
    active_gains: np.ndarray
    reserve_torques: np.ndarray
    reserve_activations: np.ndarray
    reserve_optimal_torques: np.ndarray

    @property
    def muscle_torque(self) -> np.ndarray:
        """(2,) R^T F (N m): the muscles' share of the joint torque."""
        return self.R.T @ self.forces

    @property
    def torque(self) -> np.ndarray:
        """(2,) R^T F + reserve_torques (N m): the joint torque produced."""
        return self.R.T @ self.forces + self.reserve_torques

    @property
    def reserve_used(self) -> bool:
        """Whether any reserve makes a torque (|torque| > 1e-9 N m)."""
        return bool(np.any(np.abs(self.reserve_torques) > 1e-9))

    def check(self, tol: float = DEFAULT_TOL) -> StaticOptimizationResult:
        """``Distribution.check`` (R^T F + reserves = tau, forces within their bounds),
        activations within [0, 1] and F = a g + p, each to ``tol`` (relative).

        Raises:
            ConstraintViolation: naming the joint or muscle that fails.
        """
        super().check(tol)
        a = self.activations
        bad = np.flatnonzero(~np.isfinite(a) | (a < -tol) | (a > 1.0 + tol))
        if bad.size:
            i = bad[0]
            raise ConstraintViolation(
                f"{self.method}: activation of {self.names[i]} is {a[i]:.9g}, outside [0, 1]")
        model = a * self.active_gains + self.passive_forces
        for i in range(a.shape[0]):
            slack = tol * max(1.0, abs(float(self.upper[i])))
            if abs(model[i] - self.forces[i]) > slack:
                raise ConstraintViolation(
                    f"{self.method}: force of {self.names[i]} {self.forces[i]:.9g} N is not "
                    f"a g + p = {model[i]:.9g} N at its activation {a[i]:.9g}")
        bad = np.flatnonzero(~np.isfinite(self.reserve_torques))
        if bad.size:
            raise ConstraintViolation(
                f"{self.method}: the {JOINT_NAMES[bad[0]]} reserve torque is not finite")
        return self
