"""``Distributor``: what every joint-torque -> muscle-force method provides.

A distributor solves the torque equation ``R^T F = tau`` for the n muscle
tensions F (N), given the moment-arm matrix R = -dL/dq (n, 2) in m at one
posture and the joint torque tau (2,) in N m (docs/equations.md, "Muscle
forces and joint torques"). It offers two entry points:

* ``solve(R, tau) -> Distribution``: checks its input, solves, and returns a
  ``Distribution`` that can verify itself (``.check()``);
* ``forces_unchecked(R, tau) -> (n,) forces``: the control loop's fast path.
  The caller guarantees R is a C-contiguous float64 (n, 2) array and tau a
  C-contiguous float64 (2,) array, both finite (what ``solve`` would check);
  the result is the same forces ``solve`` returns, without the
  ``Distribution`` record, and the same exceptions (``InfeasibleTorque``
  carrying the least-violation forces, a ``ValueError`` for an undefined
  solve). A few microseconds instead of tens.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from .._validation import as_array
from ..muscles import MUSCLE_NAMES
from .result import Distribution


class Distributor(ABC):
    """Base of the distribution methods (module docstring).

    Attributes every distributor has:
        n: number of muscles.
        names: (n,) muscle names, for messages.
    """

    n: int
    names: tuple[str, ...]

    @abstractmethod
    def solve(self, R, tau) -> Distribution:
        """Forces for moment arms R (n, 2) in m and joint torque tau (2,) in N m."""

    def forces_unchecked(self, R: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """(n,) forces of ``solve`` for already checked R and tau (module docstring).

        The default goes through ``solve``; methods with a cheaper path override it.
        """
        return self.solve(R, tau).forces


def muscle_names(names: Sequence[str] | None, n: int) -> tuple[str, ...]:
    """``names`` as a tuple of n unique strings.

    None: the default muscle set's names when n matches it (the names callers
    of the first releases relied on), else "muscle 0", "muscle 1", ...
    """
    if names is None:
        if n == len(MUSCLE_NAMES):
            return MUSCLE_NAMES
        return tuple(f"muscle {i}" for i in range(n))
    names = tuple(str(s) for s in names)
    if len(names) != n:
        raise ValueError(f"names has {len(names)} entries for {n} muscles")
    if len(set(names)) != n:
        raise ValueError(f"names are not unique: {names}")
    return names


def checked_problem(R, tau, n: int, source: str) -> tuple[np.ndarray, np.ndarray]:
    """R (n, 2) and tau (2,) as checked, C-contiguous float arrays (the input itself
    when it already is one); ``source`` names what set n.

    Raises:
        ValueError: naming R or tau: wrong shape, not numeric, or not finite.
    """
    # Fast path for the common case (float arrays of the right shape, finite): skip
    # the generic checks when nothing is wrong. C-contiguous only: the compiled
    # kernels would compile again for each other memory layout.
    if (type(R) is np.ndarray and type(tau) is np.ndarray and R.dtype == np.float64
            and tau.dtype == np.float64 and R.shape == (n, 2) and tau.shape == (2,)
            and R.flags.c_contiguous and tau.flags.c_contiguous
            and np.isfinite(R).all() and np.isfinite(tau).all()):  # fmt: skip
        return R, tau
    R = as_array("R", R)
    if R.ndim == 2 and R.shape[1] == 2 and R.shape[0] != n:
        # The usual mistake is the other argument's length, not R's: name both.
        raise ValueError(
            f"R has {R.shape[0]} rows (muscles) but {source} has {n} entries: R must have "
            f"shape ({n}, 2), one row per entry of {source}, got shape {R.shape}"
        )
    if R.shape != (n, 2):
        raise ValueError(
            f"R must have shape ({n}, 2) (one posture per solve, no batch), got shape {R.shape}"
        )
    tau = as_array("tau", tau, (2,))
    if tau.ndim != 1:
        raise ValueError(f"tau must have shape (2,) (one torque per solve), got shape {tau.shape}")
    return np.ascontiguousarray(R), np.ascontiguousarray(tau)


def numerical_rank(R: np.ndarray, rank_tol: float) -> int:
    """Numerical rank of the (n, 2) R: singular values below rank_tol * s_max count as 0."""
    s = np.linalg.svd(R, compute_uv=False)
    if s[0] == 0.0:
        return 0
    return int(np.sum(s > rank_tol * s[0]))
