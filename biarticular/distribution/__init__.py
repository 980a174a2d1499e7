"""Joint torque -> muscle forces: the paper's pseudo-inverse and a bounded QP.

Both solve the torque equation ``R^T F = tau`` for the n muscle tensions F
(N), given the moment-arm matrix R = -dL/dq (n x 2, m) at one posture and the
joint torque tau (2,) in N m (docs/equations.md, "Muscle forces and joint
torques"). Every method is a ``Distributor`` (``base``): ``solve(R, tau)``
returns a ``Distribution`` (``result``) that can verify itself
(``.check()``), and ``forces_unchecked(R, tau)`` is the control loop's
declared fast path.

* ``PseudoInverseDistributor`` (``pinv``): eq. (25)-(26) of Dong, Luo &
  Nagano 2011, exact, instantaneous, and free to return negative (pushing)
  forces.
* ``QPDistributor`` (``qp``): ``min sum_i c_i F_i^2  s.t.  R^T F = tau,
  0 <= F <= F_max``, solved by one of the backends (``osqp_backend``,
  ``newton_backend``, ``qpsolvers_backend``; ``backend.QPBackend`` says what
  each provides), with a verified fallback chain.

``distribute(R, tau, method=...)`` is the one-call convenience. A torque
outside the reachable set ``{R^T F : 0 <= F <= F_max}`` raises
``InfeasibleTorque`` carrying the least-violation forces (within bounds,
minimising |R^T F - tau|) and the shortfall per joint; ``on_infeasible="warn"``
returns that best effort with an ``InfeasibleTorqueWarning`` instead.
"""

from __future__ import annotations

from ..muscles import MUSCLE_NAMES  # the one definition; re-exported here for convenience
from .backend import QPAnswer, QPBackend
from .base import Distributor
from .pinv import PseudoInverseDistributor, RankDeficient
from .qp import InfeasibleTorqueWarning, QPDistributor
from .result import DEFAULT_TOL, JOINT_NAMES, Distribution

__all__ = [
    "DEFAULT_TOL",
    "JOINT_NAMES",
    "MUSCLE_NAMES",
    "Distribution",
    "Distributor",
    "InfeasibleTorqueWarning",
    "PseudoInverseDistributor",
    "QPAnswer",
    "QPBackend",
    "QPDistributor",
    "RankDeficient",
    "distribute",
]


def distribute(R, tau, method: str = "pinv", **options) -> Distribution:
    """Distribute the joint torque tau (2,) in N m over muscles with moment arms R (n, 2) in m.

    Args:
        R: (n, 2) moment arms, R = -dL/dq (m).
        tau: (2,) joint torque (N m).
        method: "pinv" (eq. 25, options: ``k_c``, ``names``, ``rank_tol``) or
            "qp" (options: ``f_max`` (required), ``weights``, ``solver``,
            ``names``, ``on_infeasible``, ``tol``, ``osqp_settings``).

    A control loop should build a ``QPDistributor`` once and call its
    ``solve``: this function sets up a new solver each call.
    """
    if not isinstance(method, str):
        raise TypeError(f"method must be 'pinv' or 'qp' (a str), got {method!r}")
    if method == "pinv":
        return PseudoInverseDistributor(**options).solve(R, tau)
    if method == "qp":
        if "f_max" not in options:
            raise ValueError("distribute(method='qp') needs f_max=(n,) maximum forces in N")
        return QPDistributor(**options).solve(R, tau)
    raise ValueError(f"method must be 'pinv' or 'qp', got {method!r}")
