"""Joint torque -> muscle forces: the paper's pseudo-inverse and a bounded QP.

Both solve the torque equation ``R^T F = tau`` for the n muscle tensions F
(N), given the moment-arm matrix R = -dL/dq (n x 2, m) at one posture and the
joint torque tau (2,) in N m (EQUATIONS.md §6):

* ``PseudoInverseDistributor``: eq. (25)-(26) of Dong, Luo & Nagano 2011,
  ``F = (R^T)^+ tau + (I - (R^T)^+ R^T) k_c`` with ``(R^T)^+ = R (R^T R)^-1``.
  Exact, instantaneous, and free to return negative (pushing) forces.
* ``QPDistributor``: ``min sum_i c_i F_i^2  s.t.  R^T F = tau, 0 <= F <= F_max``
  with ``c_i = 1 / F_max,i^2`` (the squared-activation criterion of OpenSim
  static optimization for a rigid tendon at optimal length and zero velocity)
  or user weights ``c_i = w_i``. One ``osqp.OSQP`` object is set up once and
  updated in place each call (matrix values, bounds, warm start), with
  polishing, so a solve costs tens of microseconds instead of the
  ~0.5 ms of a one-shot ``qpsolvers.solve_qp`` call.

``distribute(R, tau, method=...)`` is the one-call convenience. Every solve
returns a ``Distribution`` that can verify itself (``.check()``).

A torque outside the reachable set ``{R^T F : 0 <= F <= F_max}`` raises
``InfeasibleTorque`` carrying the least-violation forces (within bounds,
minimising |R^T F - tau|) and the shortfall per joint; ``on_infeasible="warn"``
returns that best effort with an ``InfeasibleTorqueWarning`` instead.
"""

from __future__ import annotations

import contextlib
import io
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from ._validation import as_array
from .box_qp import DEFAULT_MAX_ITER as NEWTON_MAX_ITER
from .box_qp import DEFAULT_TOL as NEWTON_TOL
from .box_qp import STATUSES, _newton, solve_box_qp
from .errors import ConstraintViolation, InfeasibleTorque
from .muscles import MUSCLE_NAMES  # the one definition; re-exported here for convenience
from .zonotope import zonotope_excess

__all__ = [
    "JOINT_NAMES",
    "MUSCLE_NAMES",
    "Distribution",
    "InfeasibleTorqueWarning",
    "PseudoInverseDistributor",
    "QPDistributor",
    "distribute",
]

#: Joint names used in messages.
JOINT_NAMES: tuple[str, str] = ("shoulder", "elbow")

#: Default relative tolerance of the torque equation (see ``Distribution.check``).
DEFAULT_TOL = 1e-6


class InfeasibleTorqueWarning(UserWarning):
    """Emitted with ``on_infeasible="warn"`` when a best-effort distribution is returned."""


class _RankDeficient(ValueError):
    """The pseudo-inverse's R has rank < 2 (a ``ValueError``, so callers that catch
    that keep working); lets the simulation tell it from other bad input."""


# --------------------------------------------------------------------------- result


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


# --------------------------------------------------------------------------- input checks


def _names(names, n: int) -> tuple[str, ...]:
    if names is None:
        return MUSCLE_NAMES if n == len(MUSCLE_NAMES) else tuple(f"muscle {i}" for i in range(n))
    names = tuple(str(s) for s in names)
    if len(names) != n:
        raise ValueError(f"names has {len(names)} entries for {n} muscles")
    if len(set(names)) != n:
        raise ValueError(f"names are not unique: {names}")
    return names


def _check_problem(R, tau, n: int, source: str) -> tuple[np.ndarray, np.ndarray]:
    """R (n, 2) and tau (2,) as checked, C-contiguous float arrays (the input itself
    when it already is one); ``source`` names what set n."""
    # Fast path for the common case (float arrays of the right shape, finite): skip
    # the generic checks when nothing is wrong. C-contiguous only: the compiled
    # kernels would compile again for each other memory layout.
    if (type(R) is np.ndarray and type(tau) is np.ndarray and R.dtype == np.float64
            and tau.dtype == np.float64 and R.shape == (n, 2) and tau.shape == (2,)
            and R.flags.c_contiguous and tau.flags.c_contiguous
            and np.isfinite(R).all() and np.isfinite(tau).all()):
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


def _rank(R: np.ndarray, rank_tol: float) -> int:
    """Numerical rank of the (n, 2) R: singular values below rank_tol * s_max count as 0."""
    s = np.linalg.svd(R, compute_uv=False)
    if s[0] == 0.0:
        return 0
    return int(np.sum(s > rank_tol * s[0]))


# --------------------------------------------------------------------------- pseudo-inverse


class PseudoInverseDistributor:
    """The paper's distribution, eq. (25)-(26): minimum norm plus a null-space term.

    ``F = (R^T)^+ tau + (I - (R^T)^+ R^T) k_c``, ``(R^T)^+ = R (R^T R)^-1``;
    computed as ``F = k_c + R (R^T R)^-1 (tau - R^T k_c)`` (same value, one
    2 x 2 solve). The result satisfies R^T F = tau exactly and is returned as
    it is: negative (pushing) forces included, no bounds.

    Args:
        k_c: (n,) null-space preference (N); the paper's [1 1 1 1 1 1]. With
            k_c = 0 the result is the least-norm solution of R^T F = tau.
        names: muscle names for messages (default: the paper's six).
        rank_tol: R counts as rank-deficient when its smaller singular value is
            below rank_tol times the larger one (R^T R is then not invertible).
    """

    def __init__(self, k_c=None, *, names: Sequence[str] | None = None, rank_tol: float = 1e-10):
        k_c = np.ones(len(MUSCLE_NAMES)) if k_c is None else as_array("k_c", k_c)
        if k_c.ndim != 1:
            raise ValueError(f"k_c must have shape (n,), got shape {k_c.shape}")
        self.k_c = k_c
        self.names = _names(names, k_c.shape[0])
        self.rank_tol = float(rank_tol)

    def solve(self, R, tau) -> Distribution:
        """Forces for moment arms R (n, 2) in m and joint torque tau (2,) in N m.

        Raises:
            ValueError: bad shapes or NaN; R of rank < 2 (e.g. the paper's
                geometry at q = 0), where eq. (26) is undefined.
        """
        t0 = time.perf_counter()
        n = self.k_c.shape[0]
        R, tau = _check_problem(R, tau, n, "k_c")
        forces = self._forces(R, tau)
        n_inf = np.full(n, np.inf)
        return Distribution(
            forces=forces, R=R, tau=tau, lower=-n_inf, upper=n_inf, status="solved",
            iterations=0, method="pinv", names=self.names, cost=float(forces @ forces),
            solve_time=time.perf_counter() - t0,
        )

    def _forces(self, R: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The forces of ``solve`` for already checked (n, 2) and (2,) float arrays.

        A control loop's path: no input checks, no ``Distribution`` (a few
        microseconds each, as much as the solve); same arithmetic.
        """
        forces = np.empty(R.shape[0])
        if not _pinv_kernel(R, tau, self.k_c, self.rank_tol, forces):
            raise _RankDeficient(
                f"pinv: R has rank {_rank(R, self.rank_tol)} < 2 at this posture (singular "
                f"values {np.linalg.svd(R, compute_uv=False)} m): (R^T)^+ = R (R^T R)^-1 of "
                "eq. (26) does not exist and some joint torques need no or infinite force"
            )
        return forces


@kernel
def _pinv_kernel(R, tau, k_c, rank_tol: float, out) -> bool:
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
    disc = max(half_tr * half_tr - det, 0.0) ** 0.5
    l_max, l_min = half_tr + disc, half_tr - disc
    if not l_min > rank_tol**2 * l_max:
        return False
    b0, b1 = tau[0] - b0, tau[1] - b1
    y0 = (m11 * b0 - m01 * b1) / det
    y1 = (m00 * b1 - m01 * b0) / det
    for i in range(n):
        out[i] = k_c[i] + (R[i, 0] * y0 + R[i, 1] * y1)
    return True


def _osqp_quiet() -> contextlib.AbstractContextManager:
    """Swallow what OSQP prints during a solve despite ``verbose=False``.

    With polishing on and no bound active at the optimum (e.g. the paper's
    geometry at q = 0, R = 0), OSQP writes "Polishing not needed - no active
    set detected at optimal point" through Python's ``sys.stdout``. Turning
    polishing off instead would change the least-violation forces (by up to
    hundreds of N where R is singular: the minimiser is then not unique and
    polishing is what lands on the least-effort one). Used on the fallback
    solves only, never on the per-step warm-started one.
    """
    return contextlib.redirect_stdout(io.StringIO())


class _OSQPHandle:
    """One ``osqp.OSQP`` problem, updated and solved through the lightest calls available.

    The public wrapper of osqp 1.x spends more time in Python per call (constant
    look-ups, a derivative cache, an info dict) than the 6-variable solve itself;
    when the compiled solver object is there (``OSQP._solver``), updates and
    solves go to it directly; otherwise through the public API.
    """

    def __init__(self, P, q, A, l, u, settings: dict) -> None:
        import osqp

        self.wrapper = osqp.OSQP()
        self.wrapper.setup(P, q, A, l, u, **settings)
        self.solved = int(osqp.SolverStatus.OSQP_SOLVED)
        self.fast = getattr(self.wrapper, "_solver", None)
        if self.fast is not None and not all(
            hasattr(self.fast, a) for a in ("update_data_vec", "update_data_mat", "solve", "info")
        ):
            self.fast = None

    def update(self, *, Px=None, Ax=None, q=None, l=None, u=None) -> None:
        if self.fast is None:
            kw = {k: v for k, v in {"Px": Px, "Ax": Ax, "q": q, "l": l, "u": u}.items()
                  if v is not None}
            self.wrapper.update(**kw)
            return
        if q is not None or l is not None or u is not None:
            self.fast.update_data_vec(q=q, l=l, u=u)
        if Px is not None or Ax is not None:
            self.fast.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None)

    def warm_start(self, x, y) -> None:
        self.wrapper.warm_start(x=x, y=y)

    def solve(self) -> tuple[np.ndarray, np.ndarray, str, int, bool]:
        """(x, y, status, iterations, solved)."""
        if self.fast is None:
            res = self.wrapper.solve(raise_error=False)
            info, x, y = res.info, res.x, res.y
        else:
            self.fast.solve()
            info, x, y = self.fast.info, self.fast.solution.x, self.fast.solution.y
        return (np.array(x, dtype=float), np.array(y, dtype=float), str(info.status),
                int(info.iter), int(info.status_val) == self.solved)


# --------------------------------------------------------------------------- QP


class QPDistributor:
    """Non-negative, bounded muscle forces of least effort, by a QP.

    ``min_F sum_i c_i F_i^2  s.t.  R^T F = tau,  0 <= F <= F_max``, with
    ``c_i = 1 / F_max,i^2`` by default (sum of squared activations, OpenSim
    static optimization) or ``c_i = w_i``.

    With ``solver="osqp"`` one OSQP problem is set up here, once, and each
    ``solve`` only updates its matrix values (Ax), bounds and cost (Px, when
    F_max changed), warm-starting from the previous solution; polishing makes
    the answer exact to the active set. With ``solver="newton"`` the exact
    semismooth Newton method on the problem's two-dimensional dual
    (``biarticular.box_qp``) solves it, warm-started from the previous step's
    multiplier, compiled with numba: about 4 us per control-loop call
    (``_forces``) against ~60 us for the reused OSQP object, and exact to
    machine precision (tested against OSQP and daqp). Any other name runs the
    same problem through ``qpsolvers.solve_problem`` with that backend, for
    comparison. Whatever the solver, an answer is kept only if it verifies
    (R^T F = tau within ``tol``); otherwise reachability is decided by the
    least-violation problem and the torque re-solved cold with OSQP.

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
        self.names = _names(names, self.n)
        self._f_max = self._checked_f_max(f_max)
        self._f_max_nominal = self._f_max.copy()
        if weights is None:
            self._weights = None
        else:
            w = as_array("weights", weights)
            if w.shape != (self.n,):
                raise ValueError(f"weights must have shape ({self.n},), got shape {w.shape}")
            bad = np.flatnonzero(w <= 0)
            if bad.size:
                raise ValueError(
                    f"weights of {self.names[bad[0]]} is {w[bad[0]]}; weights must be > 0"
                )
            self._weights = w.copy()
        self._c = self._cost_diagonal()
        if on_infeasible not in ("raise", "warn"):
            raise ValueError(f"on_infeasible must be 'raise' or 'warn', got {on_infeasible!r}")
        self.on_infeasible = on_infeasible
        self.tol = float(tol)
        self.solver = str(solver)
        self._settings = {**self.OSQP_DEFAULTS, **(osqp_settings or {})}
        if self.solver not in ("osqp", "newton"):
            import qpsolvers

            if self.solver not in qpsolvers.available_solvers:
                raise ValueError(
                    f"solver {self.solver!r} is not installed; qpsolvers has "
                    f"{sorted(qpsolvers.available_solvers)} (and 'osqp' is the reused OSQP "
                    "object, 'newton' the exact dual Newton solver of biarticular.box_qp)"
                )
        self._osqp = None  # main problem, built on first use of solver="osqp"
        self._lv = None  # least-violation problem, built on first infeasible torque
        self._last = None  # (x, y) of the last successful OSQP solve, to warm-start after failures
        # Dual multiplier of the last solver="newton" step, its warm start (floats:
        # the compiled kernel takes them as they are); _warm is False for a cold start.
        self._lam0 = self._lam1 = 0.0
        self._warm = False

    # ---------------------------------------------------------------- properties

    def _checked_f_max(self, f_max) -> np.ndarray:
        f_max = as_array("f_max", f_max)
        if f_max.shape != (self.n,):
            raise ValueError(f"f_max must have shape ({self.n},), got shape {f_max.shape}")
        bad = np.flatnonzero(f_max < 0)
        if bad.size:
            raise ValueError(f"f_max of {self.names[bad[0]]} is {f_max[bad[0]]} N; it must be >= 0")
        return f_max.astype(float, copy=True)

    @property
    def f_max(self) -> np.ndarray:
        """(n,) current maximum forces (N); 0 for disabled muscles. Settable."""
        return self._f_max.copy()

    @f_max.setter
    def f_max(self, value) -> None:
        self._f_max = self._checked_f_max(value)
        self._c = self._cost_diagonal()
        if self._osqp is not None:
            # Bounds are rewritten by every solve; the cost depends on F_max by default.
            self._osqp.update(Px=self._c * self._cost_scale())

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

    def _cost_scale(self) -> float:
        # The minimiser does not change with a positive factor on the cost; bringing
        # the weights to O(1) keeps OSQP's scaling and its dual tolerances sensible.
        return 1.0 / float(np.max(self._c))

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
        R, tau = _check_problem(R, tau, self.n, "f_max")
        forces, status, iters, ok = self._first_solve(R, tau)
        return self._finish(R, tau, forces, status, iters, ok, t0)

    def _forces(self, R: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The forces of ``solve`` for already checked (n, 2) and (2,) float arrays.

        A control loop's path: the common case (the warm-started solve verifies)
        returns the forces without input checks or a ``Distribution``; anything
        else continues through ``solve``'s own fallbacks, so the values and the
        ``InfeasibleTorque`` raised are the same.
        """
        if self.solver == "newton":
            # The compiled solve already verified R^T F = tau and 0 <= F <= F_max.
            forces, status, iters, ok = self._solve_newton(R, tau)
        else:
            forces, status, iters, ok = self._first_solve(R, tau)
        if ok:
            return forces
        return self._finish(R, tau, forces, status, iters, ok, time.perf_counter()).forces

    def _first_solve(self, R, tau) -> tuple[np.ndarray | None, str, int, bool]:
        """The reused solver's answer, clipped and verified: (forces, status, iterations, ok)."""
        if self.solver == "newton":
            return self._solve_newton(R, tau)
        if self.solver == "osqp":
            x, status, iters, ok = self._solve_osqp(R, tau)
        else:
            x, status, iters, ok = self._solve_qpsolvers(R, tau)
        forces = None
        if ok:
            # Polishing lands on the bounds to ~1e-15; clip that dust so that a
            # disabled muscle is exactly 0. Anything larger shows in the residual check.
            forces = np.minimum(np.maximum(x, 0.0), self._f_max)
            # |tau - R^T F| <= tol max(1, |tau|_inf) per joint, in floats (runs every step).
            t1, t2 = tau.tolist()
            r1, r2 = (R.T @ forces).tolist()
            scale = self.tol * max(1.0, abs(t1), abs(t2))
            ok = abs(t1 - r1) <= scale and abs(t2 - r2) <= scale
        return forces, status, iters, ok

    def _finish(self, R, tau, forces, status, iters, ok, t0) -> Distribution:
        """``solve`` after the first attempt: fallbacks when it failed, then the result."""
        lower, upper = np.zeros(self.n), self._f_max.copy()
        scale = self.tol * max(1.0, float(np.abs(tau).max()))
        if not ok:
            # The solver reported infeasible, stalled, or returned an inexact point.
            # Reachability is decided by the closed-form support-function test of
            # the zonotope {R^T F : 0 <= F <= F_max} (biarticular.zonotope), not by an iterative
            # solve: an unconverged least-violation solve once declared reachable
            # boundary torques infeasible.
            excess = zonotope_excess(R, upper, float(tau[0]), float(tau[1]))
            if excess > scale:
                lv_forces, shortfall = self._least_violation(R, tau)
                return self._infeasible(R, tau, lv_forces, shortfall, lower, upper, t0)
            # Reachable: solve once more from scratch with tight tolerances and keep
            # that answer only if it verifies; then the exact dual Newton method,
            # which also handles torques on the boundary, where ADMM can stall.
            x, status2, iters2, ok = self._solve_fresh(R, tau)
            iters = max(iters, 0) + max(iters2, 0)
            if ok:
                forces = np.minimum(np.maximum(x, lower), upper)
                ok = bool((np.abs(tau - R.T @ forces) <= scale).all())
                status = f"{status2} (re-solved)"
            if not ok:
                exact = solve_box_qp(R, tau, self._c, upper)
                if exact.status == "solved":
                    forces = exact.forces
                    ok = bool((np.abs(tau - R.T @ forces) <= scale).all())
                    status = "solved (dual Newton)"
            if not ok:
                # Last resort: the least-violation point satisfies every bound and,
                # with its tiny effort regulariser, R^T F = tau to about the tolerance.
                forces, _ = self._least_violation(R, tau)
                status = "solved (least violation)"
        c = self._c
        return Distribution(
            forces=forces, R=R, tau=tau, lower=lower, upper=upper, status=status,
            iterations=iters, method=f"qp:{self.solver}", names=self.names,
            cost=float(c @ forces**2), solve_time=time.perf_counter() - t0,
        )

    def _infeasible(self, R, tau, forces, shortfall, lower, upper, t0) -> Distribution:
        rank = _rank(R, 1e-10)
        why = (f" (R has rank {rank} < 2 at this posture: the muscles span at most a line "
               "of the torque plane)" if rank < 2 else "")
        msg = (
            f"tau = [{tau[0]:.6g}, {tau[1]:.6g}] N m cannot be produced with 0 <= F <= F_max"
            f"{why}; the closest reachable torque falls short by {shortfall[0]:.6g} N m at the "
            f"{JOINT_NAMES[0]} and {shortfall[1]:.6g} N m at the {JOINT_NAMES[1]}"
        )
        saturated = [self.names[i] for i in range(self.n)
                     if upper[i] > 0 and forces[i] >= upper[i] * (1 - 1e-9)]
        if saturated:
            msg += f" (saturated: {', '.join(saturated)})"
        disabled = [self.names[i] for i in range(self.n) if upper[i] == 0]
        if disabled:
            msg += f" (disabled: {', '.join(disabled)})"
        if self.on_infeasible == "raise":
            raise InfeasibleTorque(msg, forces=forces, shortfall=shortfall, tau=tau)
        warnings.warn(msg + "; returning the least-violation forces", InfeasibleTorqueWarning,
                      stacklevel=3)
        return Distribution(
            forces=forces, R=R, tau=tau, lower=lower, upper=upper, status="infeasible",
            iterations=-1, method=f"qp:{self.solver}", names=self.names,
            cost=float(self._c @ forces**2), solve_time=time.perf_counter() - t0,
        )

    # OSQP data layout. Variables F (n). Constraints A = [R^T; I] (2 + n rows), in CSC
    # order column i holds (R[i, 0], R[i, 1], 1), so Ax = [R | 1].ravel() updates R
    # without touching the sparsity pattern; P is the diagonal of the cost.

    def _osqp_matrices(self, R: np.ndarray):
        """(P, A) of the main problem in OSQP's CSC form, in the layout above."""
        import scipy.sparse as sp  # OSQP's API takes scipy CSC matrices (osqp depends on scipy)

        n = self.n
        P = sp.diags(self._c * self._cost_scale(), format="csc")
        rows = np.column_stack([np.zeros(n, int), np.ones(n, int), 2 + np.arange(n)]).ravel()
        A = sp.csc_matrix((self._ax(R), rows, 3 * np.arange(n + 1)), shape=(2 + n, n))
        return P, A

    def _setup_osqp(self, R: np.ndarray) -> None:
        P, A = self._osqp_matrices(R)
        l, u = self._bounds(np.zeros(2))
        self._osqp = _OSQPHandle(P, np.zeros(self.n), A, l, u, self._settings)

    def _ax(self, R: np.ndarray) -> np.ndarray:
        buf = np.ones((self.n, 3))
        buf[:, :2] = R
        return buf.ravel()

    def _bounds(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        l, u = np.zeros(2 + self.n), np.empty(2 + self.n)
        l[:2] = u[:2] = tau
        u[2:] = self._f_max
        return l, u

    def _solve_osqp(self, R, tau):
        if self._osqp is None:
            self._setup_osqp(R)
            self._ax_buf = self._ax(R)
            self._l_buf, self._u_buf = self._bounds(tau)
        else:
            # Reused buffers instead of new arrays per call (OSQP copies the data).
            self._ax_buf.reshape(self.n, 3)[:, :2] = R
            self._osqp.update(Ax=self._ax_buf)
        self._l_buf[:2] = self._u_buf[:2] = tau
        self._u_buf[2:] = self._f_max
        l, u = self._l_buf, self._u_buf
        self._osqp.update(l=l, u=u)
        x, y, status, iters, ok = self._osqp.solve()
        ok = ok and bool(np.isfinite(x).all())
        if ok:
            self._last = (x, y)
        elif self._last is not None:
            # An infeasible or stalled run leaves OSQP's iterate far off (diverging
            # duals); restart the next solve from the last good point instead.
            self._osqp.warm_start(*self._last)
        else:
            self._osqp.warm_start(np.zeros(self.n), np.zeros(self.n + 2))
        return x, status, iters, ok

    def _solve_newton(self, R, tau) -> tuple[np.ndarray, str, int, bool]:
        """The exact dual Newton solve, warm-started: (forces, status, iterations, ok).

        Calls the compiled kernel of ``box_qp.solve_box_qp`` directly on the
        checked float64 R (n, 2) and tau (2,), with the stored cost diagonal,
        bounds (0 for a disabled muscle) and multiplier; same defaults (tol
        1e-10 relative, 50 iterations). Its forces lie in 0 <= F <= F_max
        exactly (box minimiser of the Lagrangian), and ``ok`` also requires
        |tau - R^T F| <= tol max(1, |tau|_inf) per joint, the check
        ``_first_solve`` makes for the other solvers.
        """
        t0, t1 = tau.tolist()
        scale = max(1.0, abs(t0), abs(t1))
        forces = np.empty(self.n)
        l0, l1, iters, code, e0, e1 = _newton(
            R, self._c, self._f_max, t0, t1, self._lam0, self._lam1, self._warm,
            NEWTON_TOL * scale, NEWTON_MAX_ITER, forces)
        ok = STATUSES[code] == "solved"
        # A failed solve's multiplier can be huge (tau outside the reachable set):
        # the next step starts cold instead.
        self._warm = ok
        if ok:
            self._lam0, self._lam1 = l0, l1
            tol = self.tol * scale
            ok = abs(e0) <= tol and abs(e1) <= tol
        return forces, STATUSES[code], int(iters), ok

    def _solve_fresh(self, R, tau):
        """One cold OSQP solve with tight tolerances (fallback path only)."""
        if self.solver not in ("osqp", "newton"):
            return self._solve_qpsolvers(R, tau)
        P, A = self._osqp_matrices(R)
        l, u = self._bounds(tau)
        settings = {**self._settings, "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 100000,
                    "warm_starting": False, "check_termination": 25}
        with _osqp_quiet():
            x, _, status, iters, ok = _OSQPHandle(P, np.zeros(self.n), A, l, u, settings).solve()
        return x, status, iters, ok and bool(np.isfinite(x).all())

    def _solve_qpsolvers(self, R, tau):
        import qpsolvers

        problem = qpsolvers.Problem(
            P=np.diag(self._c * self._cost_scale()), q=np.zeros(self.n),
            A=R.T.copy(), b=tau.copy(), lb=np.zeros(self.n), ub=self._f_max.copy(),
        )
        sol = qpsolvers.solve_problem(problem, solver=self.solver)
        x = sol.x if sol.x is not None else np.full(self.n, np.nan)
        ok = bool(sol.found) and np.all(np.isfinite(x))
        iters = sol.extras.get("iter", sol.extras.get("iterations", -1)) if sol.extras else -1
        try:
            iters = int(iters)
        except (TypeError, ValueError):
            iters = -1
        return np.array(x, dtype=float), "solved" if ok else "not found", iters, ok

    def _least_violation(self, R, tau) -> tuple[np.ndarray, np.ndarray]:
        """Forces within bounds minimising |R^T F - tau|^2, and tau - R^T F.

        Solved as ``min 1/2 |R^T F - tau|^2 + 1/2 delta sum c_i F_i^2`` over the
        box with its own OSQP object: the tiny delta picks the least-effort point
        among the minimisers (the torque R^T F itself is unique) and biases the
        shortfall by ~delta only.
        """
        import osqp
        import scipy.sparse as sp  # see _osqp_matrices

        n = self.n
        c = self._c * self._cost_scale()
        rr = R @ R.T
        delta = 1e-10 * max(float(np.trace(rr)), 1e-12)
        H = rr + delta * np.diag(c)
        f_max = self._f_max
        if self._lv is None:
            rows, cols = np.triu_indices(n)
            order = np.lexsort((rows, cols))  # CSC order: by column, then row
            self._lv_idx = (rows[order], cols[order])
            P = sp.csc_matrix((H[self._lv_idx], self._lv_idx), shape=(n, n))
            settings = {**self._settings, "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 50000}
            self._lv = osqp.OSQP()
            box = sp.identity(n, format="csc")
            self._lv.setup(P, -R @ tau, box, np.zeros(n), f_max, **settings)
        else:
            self._lv.update(Px=H[self._lv_idx], q=-R @ tau, l=np.zeros(n), u=f_max)
        with _osqp_quiet():
            res = self._lv.solve(raise_error=False)
        forces = np.clip(np.asarray(res.x, dtype=float), 0.0, f_max)
        if not np.all(np.isfinite(forces)):
            # Cannot happen for a box-constrained convex QP unless OSQP breaks; never
            # return NaN silently.
            raise RuntimeError(f"least-violation OSQP solve failed: {res.info.status}")
        return forces, tau - R.T @ forces


# --------------------------------------------------------------------------- convenience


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
    if method == "pinv":
        return PseudoInverseDistributor(**options).solve(R, tau)
    if method == "qp":
        if "f_max" not in options:
            raise ValueError("distribute(method='qp') needs f_max=(n,) maximum forces in N")
        return QPDistributor(**options).solve(R, tau)
    raise ValueError(f"method must be 'pinv' or 'qp', got {method!r}")
