"""``QPDistributor``: non-negative, bounded muscle forces of least effort, by a QP.

    min_F sum_i c_i F_i^2   s.t.   R^T F = tau,   0 <= F <= F_max

with ``c_i = 1 / F_max,i^2`` by default (the squared-activation criterion of
OpenSim static optimization for a rigid tendon at optimal length and zero
velocity) or user weights ``c_i = w_i`` (docs/distribution.md). The solve is
delegated to a backend (``backend.QPBackend``, one per file); whatever the
backend, an answer is kept only if it verifies (R^T F = tau within ``tol``),
otherwise a fallback chain decides:

1. reachability, by the closed-form support-function test of the torque
   zonotope {R^T F : 0 <= F <= F_max} (``biarticular.zonotope``), not by an
   iterative solve (an unconverged least-violation solve once declared
   reachable boundary torques infeasible); an unreachable torque gets the
   least-violation forces and ``InfeasibleTorque``;
2. a reachable one is solved once more from scratch with tight tolerances;
3. then by the exact dual Newton method (``box_qp.solve_box_qp``), which also
   handles torques on the boundary, where ADMM can stall;
4. last, the least-violation point, which satisfies every bound and, with its
   tiny effort regulariser, R^T F = tau to about the tolerance.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Sequence

import numpy as np

from .._validation import as_array
from ..box_qp import solve_box_qp
from ..errors import InfeasibleTorque
from ..zonotope import zonotope_excess
from .backend import QPBackend
from .base import Distributor, checked_problem, muscle_names, numerical_rank
from .newton_backend import NewtonBackend
from .osqp_backend import LeastViolation, OSQPBackend
from .qpsolvers_backend import QpsolversBackend
from .result import DEFAULT_TOL, JOINT_NAMES, Distribution


class InfeasibleTorqueWarning(UserWarning):
    """Emitted with ``on_infeasible="warn"`` when a best-effort distribution is returned."""


class QPDistributor(Distributor):
    """Non-negative, bounded muscle forces of least effort, by a QP (module docstring).

    ``solver="osqp"``: one OSQP problem, set up once and updated in place each
    ``solve`` (``osqp_backend``); ``"newton"``: the exact dual Newton method
    (``newton_backend``, ``biarticular.box_qp``), about 4 us per control-loop
    call and exact to machine precision; any other name runs the same problem
    through ``qpsolvers.solve_problem`` with that solver, for comparison.

    A disabled muscle (F_max,i = 0) has bounds 0..0; its default weight, which
    would be 1 / 0, is set to 1 / max(F_max)^2 instead: finite, and irrelevant
    since the bounds fix the force.

    Args:
        f_max: (n,) maximum isometric forces (N), >= 0.
        weights: (n,) positive weights w_i (1/N^2), or None for 1 / F_max^2.
        solver: "osqp" (reused object), "newton" (exact dual Newton,
            ``biarticular.box_qp``) or a qpsolvers backend name ("daqp", ...).
        names: (n,) muscle names for ``disable`` and messages.
        on_infeasible: "raise" (``InfeasibleTorque``) or "warn" (return the
            least-violation forces with status "infeasible" and an
            ``InfeasibleTorqueWarning``).
        tol: relative tolerance of R^T F = tau accepted from the solver.
        osqp_settings: extra OSQP settings overriding the defaults below.

    Attributes:
        backend: the ``QPBackend`` that solves first.
    """

    #: OSQP settings: tight tolerances and polishing so that R^T F = tau holds to
    #: far better than 1e-6 relative, without the cost of eps ~ 1e-12 in ADMM.
    OSQP_DEFAULTS: dict = {  # noqa: RUF012 - read-only defaults, copied per instance
        "eps_abs": 1e-8,
        "eps_rel": 1e-8,
        "eps_prim_inf": 1e-9,
        "eps_dual_inf": 1e-9,
        "polishing": True,
        "polish_refine_iter": 5,
        "max_iter": 20000,
        "warm_starting": True,
        "verbose": False,
    }

    def __init__(
        self,
        f_max,
        weights=None,
        solver: str = "osqp",
        names: Sequence[str] | None = None,
        *,
        on_infeasible: str = "raise",
        tol: float = DEFAULT_TOL,
        osqp_settings: dict | None = None,
    ) -> None:
        f_max = as_array("f_max", f_max)
        if f_max.ndim != 1 or f_max.shape[0] == 0:
            raise ValueError(f"f_max must have shape (n,), got shape {f_max.shape}")
        self.n = int(f_max.shape[0])
        self.names = muscle_names(names, self.n)
        self._f_max = self._checked_f_max(f_max)
        self._f_max_nominal = self._f_max.copy()
        self._weights = None if weights is None else self._checked_weights(weights)
        self._c = self._cost_diagonal()
        if on_infeasible not in ("raise", "warn"):
            raise ValueError(f"on_infeasible must be 'raise' or 'warn', got {on_infeasible!r}")
        self.on_infeasible = on_infeasible
        if isinstance(tol, bool) or not isinstance(tol, (int, float, np.integer, np.floating)):
            raise TypeError(f"tol must be a number > 0 (relative tolerance), got {tol!r}")
        if not (math.isfinite(tol) and tol > 0):
            raise ValueError(f"tol must be a finite number > 0 (relative tolerance), got {tol!r}")
        self.tol = float(tol)
        self.solver = str(solver)
        self._settings = {**self.OSQP_DEFAULTS, **(osqp_settings or {})}
        self.backend = self._make_backend()
        self._least_violation = LeastViolation(self._settings)

    def _make_backend(self) -> QPBackend:
        if self.solver == "osqp":
            return OSQPBackend(self.n, self._c, self._settings)
        if self.solver == "newton":
            return NewtonBackend(self.n, self._c, self._settings)
        return QpsolversBackend(self.n, self._c, self.solver)

    # ---------------------------------------------------------------- properties

    def _checked_f_max(self, f_max) -> np.ndarray:
        f_max = as_array("f_max", f_max)
        if f_max.shape != (self.n,):
            raise ValueError(f"f_max must have shape ({self.n},), got shape {f_max.shape}")
        bad = np.flatnonzero(f_max < 0)
        if bad.size:
            raise ValueError(f"f_max of {self.names[bad[0]]} is {f_max[bad[0]]} N; it must be >= 0")
        return f_max.astype(float, copy=True)

    def _checked_weights(self, weights) -> np.ndarray:
        w = as_array("weights", weights)
        if w.shape != (self.n,):
            raise ValueError(f"weights must have shape ({self.n},), got shape {w.shape}")
        bad = np.flatnonzero(w <= 0)
        if bad.size:
            raise ValueError(f"weights of {self.names[bad[0]]} is {w[bad[0]]}; weights must be > 0")
        return w.copy()

    @property
    def f_max(self) -> np.ndarray:
        """(n,) current maximum forces (N); 0 for disabled muscles. Settable."""
        return self._f_max.copy()

    @f_max.setter
    def f_max(self, value) -> None:
        self._f_max = self._checked_f_max(value)
        self._c = self._cost_diagonal()
        self.backend.set_cost(self._c)

    @property
    def weights(self) -> np.ndarray:
        """(n,) cost weights c_i of sum c_i F_i^2 (1/N^2), disabled muscles included."""
        return self._c.copy()

    def _cost_diagonal(self) -> np.ndarray:
        if self._weights is not None:
            return self._weights.copy()
        f = self._f_max
        ref = float(np.max(f)) if np.any(f > 0) else 1.0
        return 1.0 / np.where(f > 0, f, ref) ** 2

    def index(self, muscle: int | str) -> int:
        """Index of a muscle given by name or index."""
        if isinstance(muscle, str):
            try:
                return self.names.index(muscle)
            except ValueError:
                raise ValueError(f"no muscle named {muscle!r}; muscles are {self.names}") from None
        # bool is an int subclass and float(1.7) truncates: both are mistakes, not indices.
        if isinstance(muscle, (bool, np.bool_)) or not isinstance(muscle, (int, np.integer)):
            raise ValueError(
                f"muscle must be a muscle name (str) or an integer index 0..{self.n - 1}, "
                f"got {muscle!r} ({type(muscle).__name__})"
            )
        i = int(muscle)
        if not 0 <= i < self.n:
            raise ValueError(f"muscle index {muscle} out of range 0..{self.n - 1}")
        return i

    def disable(self, muscle: int | str) -> None:
        """Muscle failure: set F_max of ``muscle`` (name or index) to 0."""
        f = self._f_max.copy()
        f[self.index(muscle)] = 0.0
        self.f_max = f

    def enable(self, muscle: int | str) -> None:
        """Restore ``muscle`` to the F_max given at construction."""
        i = self.index(muscle)
        f = self._f_max.copy()
        f[i] = self._f_max_nominal[i]
        self.f_max = f

    # ---------------------------------------------------------------- solving

    def solve(self, R, tau) -> Distribution:
        """Forces for moment arms R (n, 2) in m and joint torque tau (2,) in N m.

        Raises:
            ValueError: bad shapes or NaN.
            InfeasibleTorque: tau is not reachable with 0 <= F <= F_max (with
                ``on_infeasible="raise"``); carries the least-violation forces
                and the shortfall tau - R^T F per joint.
        """
        t0 = time.perf_counter()
        R, tau = checked_problem(R, tau, self.n, "f_max")
        answer = self.backend.solve(R, tau, self._f_max, self.tol)
        return self._finish(R, tau, answer, t0)

    def forces_unchecked(self, R: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The forces of ``solve`` for already checked (n, 2) and (2,) float64 arrays.

        The control loop's path (``Distributor.forces_unchecked``): the common
        case (the backend's warm-started answer verifies) returns the forces
        without input checks or a ``Distribution``; anything else continues
        through ``solve``'s own fallbacks, so the values and the
        ``InfeasibleTorque`` raised are the same.
        """
        answer = self.backend.solve(R, tau, self._f_max, self.tol)
        if answer[3]:  # ok: see QPAnswer
            return answer[0]
        return self._finish(R, tau, answer, time.perf_counter()).forces

    def _finish(self, R, tau, answer, t0) -> Distribution:
        """``solve`` after the backend's answer: the fallbacks when it failed, then the result."""
        forces, status, iters, ok = answer
        lower, upper = np.zeros(self.n), self._f_max.copy()
        if not ok:
            scale = self.tol * max(1.0, float(np.abs(tau).max()))
            if zonotope_excess(R, upper, float(tau[0]), float(tau[1])) > scale:
                return self._infeasible(R, tau, lower, upper, t0)
            forces, status, iters = self._fallback(R, tau, upper, iters, scale)
        return Distribution(
            forces=forces, R=R, tau=tau, lower=lower, upper=upper, status=status,
            iterations=iters, method=f"qp:{self.solver}", names=self.names,
            cost=float(self._c @ forces**2), solve_time=time.perf_counter() - t0,
        )  # fmt: skip

    def _fallback(self, R, tau, upper, iters: int, scale: float):
        """Steps 2-4 of the module docstring for a reachable torque: (forces, status, iters)."""

        def verifies(F) -> bool:
            return bool((np.abs(tau - R.T @ F) <= scale).all())

        x, status, iters2, ok = self.backend.solve_cold(R, tau, upper)
        iters = max(iters, 0) + max(iters2, 0)
        if ok:
            forces = np.minimum(np.maximum(x, 0.0), upper)
            if verifies(forces):
                return forces, f"{status} (re-solved)", iters
        exact = solve_box_qp(R, tau, self._c, upper)
        if exact.status == "solved" and verifies(exact.forces):
            return exact.forces, "solved (dual Newton)", iters
        forces, _ = self._least_violation.solve(R, tau, self._scaled_cost(), upper)
        return forces, "solved (least violation)", iters

    def _scaled_cost(self) -> np.ndarray:
        return self._c * self.backend.cost_scale()

    def _infeasible(self, R, tau, lower, upper, t0) -> Distribution:
        """The least-violation forces of an unreachable torque: raised or warned."""
        forces, shortfall = self._least_violation.solve(R, tau, self._scaled_cost(), upper)
        rank = numerical_rank(R, 1e-10)
        why = (f" (R has rank {rank} < 2 at this posture: the muscles span at most a line "
               "of the torque plane)" if rank < 2 else "")  # fmt: skip
        msg = (
            f"tau = [{tau[0]:.6g}, {tau[1]:.6g}] N m cannot be produced with 0 <= F <= F_max"
            f"{why}; the closest reachable torque falls short by {shortfall[0]:.6g} N m at the "
            f"{JOINT_NAMES[0]} and {shortfall[1]:.6g} N m at the {JOINT_NAMES[1]}"
        )
        saturated = [self.names[i] for i in range(self.n)
                     if upper[i] > 0 and forces[i] >= upper[i] * (1 - 1e-9)]  # fmt: skip
        if saturated:
            msg += f" (saturated: {', '.join(saturated)})"
        disabled = [self.names[i] for i in range(self.n) if upper[i] == 0]
        if disabled:
            msg += f" (disabled: {', '.join(disabled)})"
        if self.on_infeasible == "raise":
            raise InfeasibleTorque(msg, forces=forces, shortfall=shortfall, tau=tau)
        warnings.warn(msg + "; returning the least-violation forces", InfeasibleTorqueWarning,
                      stacklevel=3)  # fmt: skip
        return Distribution(
            forces=forces, R=R, tau=tau, lower=lower, upper=upper, status="infeasible",
            iterations=-1, method=f"qp:{self.solver}", names=self.names,
            cost=float(self._c @ forces**2), solve_time=time.perf_counter() - t0,
        )  # fmt: skip
