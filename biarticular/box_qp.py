"""An exact, fast solver for the muscle-force QP: semismooth Newton on its 2-D dual.

The problem solved at every control step by ``QPDistributor`` (docs/distribution.md)
is

    minimise    sum_i w_i F_i^2                     (w_i > 0, 1/N^2; 1 / F_max,i^2 by default)
    subject to  R^T F = tau                         (R: (m, 2) moment arms in m, tau: (2,) N m)
                0 <= F_i <= u_i                     (u_i = F_max,i in N; 0 for a disabled muscle)

It has only two equality constraints, so its Lagrange dual lives in R^2. For a
multiplier lambda (2,) (units 1/(N m)) the Lagrangian
``sum_i w_i F_i^2 - lambda . (R^T F - tau)`` separates per muscle and its minimiser
over the box is a clipped linear function:

    F_i(lambda) = clip((r_i . lambda) / (2 w_i), 0, u_i)                 (r_i = R[i, :])
    g(lambda)   = sum_i phi_i(r_i . lambda) + lambda . tau
    phi_i(z)    = min_{0 <= F <= u_i} (w_i F^2 - z F)
    grad g      = tau - R^T F(lambda)

g is concave, continuously differentiable and piecewise quadratic (each phi_i is
0, -z^2 / (4 w_i) or w_i u_i^2 - z u_i on three intervals of z).

**Why the answer is exact.** If grad g(lambda) = 0, then F = F(lambda) is inside
the box, satisfies R^T F = tau, and minimises the Lagrangian over the box for
that lambda; writing ``2 w_i F_i - r_i . lambda = mu_lower,i - mu_upper,i`` gives
multipliers mu_lower = max(., 0) (nonzero only where F_i = 0) and mu_upper
(nonzero only where F_i = u_i): the KKT conditions of the primal hold, and the
problem is strictly convex, so F is its unique minimiser. Nothing is
approximated: the only error is the stopping test |tau - R^T F|_inf <= tol
max(1 N m, |tau|_inf), and ``BoxQPResult.kkt_residual()`` re-checks all four
conditions from the returned numbers.

**Convergence.** The generalised Hessian of -g is ``H = sum_{i free} r_i r_i^T / (2 w_i)``
over the muscles strictly inside their bounds at lambda. The step
``lambda += t (H + mu I)^-1 grad g`` is an ascent direction (``H + mu I`` is
positive definite; mu > 0 only when H is near-singular, a Levenberg shift),
and every step increases g: the full step t = 1 when it passes an Armijo test
on g, else t from an exact line search (g is piecewise quadratic along a line:
the root of its monotone, piecewise-affine derivative, found by walking the
kinks where a muscle reaches a bound), which also gives the long steps needed
along the null space of a rank-deficient H, where g is linear up to a kink;
so the iterates converge to a maximiser whenever g is bounded above. g has
finitely many quadratic pieces (one per active set), and near a maximiser with
a non-singular H, the full step t = 1 is taken and lands exactly on the
maximiser of the quadratic piece of the current active set; once the active
set is the optimal one (finite identification) that is the optimum itself, up
to round-off: semismooth Newton on a piecewise quadratic converges in finitely
many steps. From the previous control step's lambda (warm start) the active set
is usually already right, and the solve takes one or two iterations.

**Infeasible torques.** A torque outside the zonotope Z = {R^T F : 0 <= F <= u}
makes g unbounded above (the iterates run away along a normal of Z). When the
iteration stalls (a rank-deficient free set at three successive iterates, an
unbounded or stalled line search, or more than a few iterations) one closed-form
support-function test decides: with generators g_i = u_i r_i, tau is in Z iff
``n . tau <= h(n) = sum_i max(0, n . g_i)`` for every unit normal n of an edge of
Z, and in 2-D those normals are +-perp(g_i) (plus +-g_i / |g_i|, which matter
only when all g_i are parallel and Z is a segment). tau outside Z by more than
the tolerance gives status "infeasible"; a "solved" status always carries the
residual it was accepted with, so it is never wrong.

**Lower bounds.** ``bounded_dual_newton_kernel`` (and ``solve_box_qp(...,
lower=l)``) solves the same problem over l <= F <= u: the Lagrangian still
separates, its minimiser per coordinate is ``clip((r_i . lambda) / (2 w_i),
l_i, u_i)`` and phi_i(z) = w_i l_i^2 - z l_i below the lower kink; the Newton
step, the line search (kinks at both bounds) and the convergence argument are
unchanged. Bounds may be infinite (a free variable, e.g. a reserve actuator's
activation: no kink on that side), and the reachability test is that of the
shifted zonotope {R^T F : l <= F <= u} = R^T l + {R^T F' : 0 <= F' <= u - l}
(``zonotope.interval_excess``, infinite bounds included). A linear cost term
needs no extension: ``sum c_i (F_i + s_i)^2`` is a shift of the variable and
its bounds, F'_i = F_i + s_i, and the equality's right-hand side moves by
R^T s. With l = 0 and a finite u, ``dual_newton_kernel`` is that kernel with
its lower-bound terms skipped: bit for bit the arithmetic it had before lower
bounds existed.

The core loop (``dual_newton_kernel`` and the functions it calls) is compiled with numba
(``biarticular._jit.kernel``) and works on float64 arrays, element by element:
with m = 6, numpy's per-call overhead (about a microsecond per operation)
would cost far more than the arithmetic, and interpreted Python floats cost
~25 us a solve; compiled, a warm-started solve takes about a microsecond
plus the call. ``solve_box_qp`` checks the input and wraps the kernel's
answer in a ``BoxQPResult``; a control loop that already holds checked arrays
(``QPDistributor(solver="newton")``) calls ``dual_newton_kernel`` directly. With
``NUMBA_DISABLE_JIT=1`` the same functions run as plain Python. It works for
any number of muscles m (it is O(m) per iteration).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._jit import kernel
from ._validation import as_array, as_vector
from .box_qp_newton import (
    DEFAULT_MAX_ITER,
    DEFAULT_TOL,
    STATUSES,
    bounded_dual_newton_kernel,
    dual_newton_kernel,
)
from .zonotope import zonotope_excess as _zonotope_excess

__all__ = [
    "BoxQPResult",
    "bounded_dual_newton_kernel",
    "dual_newton_kernel",
    "in_zonotope",
    "kkt_terms",
    "solve_box_qp",
]

_F64 = np.dtype(np.float64)


@dataclass(frozen=True, slots=True)
class BoxQPResult:
    """The solution of ``solve_box_qp``, with what is needed to check it.

    Attributes:
        forces: (m,) muscle tensions F (N), always within 0 <= F <= u. Meaningful
            (the unique minimiser) when ``status == "solved"``; otherwise the
            box minimiser of the Lagrangian at the last multiplier.
        lam: (2,) the equality multiplier lambda (1/(N m)), the dual variable.
        iterations: Newton iterations taken (0: the start point was optimal).
        status: "solved", "infeasible" (tau outside the reachable set) or
            "max_iter".
        residual: (2,) tau - R^T F (N m).
        R, tau, weights, upper: the problem, (m, 2) m, (2,) N m, (m,) 1/N^2, (m,) N.
        lower: (m,) lower bounds (N), None for 0 (the box 0 <= F <= u).
    """

    forces: np.ndarray
    lam: np.ndarray
    iterations: int
    status: str
    residual: np.ndarray
    R: np.ndarray
    tau: np.ndarray
    weights: np.ndarray
    upper: np.ndarray
    lower: np.ndarray | None = None

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    def kkt_terms(self) -> dict[str, float]:
        """The four KKT violations of (forces, lam); see ``kkt_terms`` (the function)."""
        return kkt_terms(self.R, self.tau, self.weights, self.upper, self.forces, self.lam,
                         lower=self.lower)

    def kkt_residual(self) -> float:
        """Largest KKT violation (N and N m mixed, both absolute); 0 at an exact optimum.

        NaN if any term is NaN (never hidden by ``max``'s order dependence).
        """
        return float(np.max(np.array(list(self.kkt_terms().values()), dtype=float)))


def kkt_terms(R, tau, weights, upper, forces, lam, *, lower=None) -> dict[str, float]:
    """KKT violations of ``min sum w F^2, R^T F = tau, l <= F <= u`` at (forces, lam).

    With the Lagrangian ``sum w F^2 - lam . (R^T F - tau) - mu_lo . F + mu_up . (F - u)``,
    stationarity reads ``2 w_i F_i - r_i . lam = mu_lo,i - mu_up,i``; its left side
    s_i, split by sign, defines mu_lo = max(s, 0) and mu_up = max(-s, 0) (so dual
    feasibility mu >= 0 holds and stationarity is exact). What remains, all
    computed from the arguments alone:

    * ``"equality"``: max_j |(R^T F - tau)_j| (N m);
    * ``"bounds"``: max_i max(0, l_i - F_i, F_i - u_i) (N);
    * ``"complementarity"``: max_i of min(mu_lo,i / (2 w_i), |F_i|) and
      min(mu_up,i / (2 w_i), |u_i - F_i|) (N), with |F_i - l_i| for |F_i| when
      lower bounds are given: a multiplier pushing a force
      off a bound it is not on. Dividing by 2 w_i expresses it as a force: it
      is how far F_i is from the Lagrangian's unconstrained minimiser
      (r_i . lam) / (2 w_i);
    * ``"stationarity"``: max_i |2 w_i F_i - r_i . lam - (mu_lo,i - mu_up,i)| / (2 w_i)
      (N): zero up to round-off by the split, kept so that a caller sees all
      four.

    Args: R (m, 2) m, tau (2,) N m, weights (m,) 1/N^2, upper (m,) N,
    forces (m,) N, lam (2,) 1/(N m); lower (m,) N, None for 0. Infinite bounds
    are allowed (a free variable: its multiplier must be 0).
    """
    R = np.asarray(R, dtype=float)
    tau = np.asarray(tau, dtype=float)
    w = np.asarray(weights, dtype=float)
    u = np.asarray(upper, dtype=float)
    F = np.asarray(forces, dtype=float)
    lam = np.asarray(lam, dtype=float)
    lo = np.zeros_like(F) if lower is None else np.asarray(lower, dtype=float)
    s = 2.0 * w * F - R @ lam
    mu_lo, mu_up = np.maximum(s, 0.0), np.maximum(-s, 0.0)
    two_w = 2.0 * w
    # |F - bound| is inf for an infinite bound: min() then keeps the multiplier itself
    with np.errstate(invalid="ignore"):
        return {
            "equality": float(np.max(np.abs(R.T @ F - tau))),
            "bounds": float(max(0.0, np.max(lo - F), np.max(F - u))),
            "complementarity": float(max(np.max(np.minimum(mu_lo / two_w, np.abs(F - lo))),
                                         np.max(np.minimum(mu_up / two_w, np.abs(u - F))))),
            "stationarity": float(np.max(np.abs(s - (mu_lo - mu_up)) / two_w)),
        }


# --------------------------------------------------------------------------- feasibility


def in_zonotope(R, tau, upper, tol: float = 0.0) -> bool:
    """Whether tau (2,) N m is in {R^T F : 0 <= F <= upper}, to ``tol`` N m (closed form).

    The support-function test of ``biarticular.zonotope``; R (m, 2) m, upper (m,) N.
    """
    R = as_array("R", R, (2,))
    if R.ndim != 2:
        raise ValueError(f"R must have shape (m, 2), got shape {R.shape}")
    tau = as_vector("tau", tau, 2)
    u = as_vector("upper", upper, R.shape[0])
    excess = _zonotope_excess(np.ascontiguousarray(R), np.ascontiguousarray(u), float(tau[0]),
                              float(tau[1]))  # fmt: skip
    return bool(excess <= tol)


# --------------------------------------------------------------------------- public


def solve_box_qp(R, tau, weights, upper, *, lower=None, lam0=None, tol: float = DEFAULT_TOL,
                 max_iter: int = DEFAULT_MAX_ITER) -> BoxQPResult:
    """Solve ``min sum_i w_i F_i^2  s.t.  R^T F = tau, l <= F <= u`` exactly (l = 0 by default).

    Semismooth Newton on the 2-D dual (module docstring): F_i(lambda) =
    clip((r_i . lambda) / (2 w_i), l_i, u_i), lambda updated by
    ``lambda += t (H + mu I)^-1 (tau - R^T F(lambda))`` with
    ``H = sum_{free i} r_i r_i^T / (2 w_i)``; t = 1 if it passes an Armijo test
    on the dual g, else the exact maximiser of g along the step.

    Args:
        R: (m, 2) moment arms r_i = R[i, :] (m), R = -dL/dq.
        tau: (2,) joint torque (N m).
        weights: (m,) cost weights w_i > 0 (1/N^2), e.g. 1 / F_max^2.
        upper: (m,) upper bounds u_i >= 0 (N); 0 disables a muscle (its force
            is then exactly 0.0).
        lower: (m,) lower bounds l_i <= u_i (N), or None for 0 (the muscle-force
            box 0 <= F <= u, solved exactly as before lower bounds existed).
            With ``lower`` given, l_i may be -inf and u_i +inf (a free
            variable, e.g. a reserve actuator's activation) and u_i may be
            negative; l_i = u_i fixes F_i.
        lam0: (2,) start multiplier (1/(N m)), e.g. the previous control step's
            ``result.lam``; None starts from the multiplier of the problem
            without bounds, lambda = (R^T W^-1 R / 2)^-1 tau over the enabled
            muscles (the answer itself when no bound is active).
        tol: stopping tolerance, |tau - R^T F|_inf <= tol max(1 N m, |tau|_inf).
        max_iter: maximum number of Newton iterations.

    Returns:
        ``BoxQPResult`` with status "solved", "infeasible" (tau outside the
        reachable set {R^T F : 0 <= F <= u}) or "max_iter".

    Raises:
        ValueError: naming the argument: wrong shape, NaN/inf, weights <= 0,
            upper < 0 (without ``lower``), lower > upper, tol <= 0, max_iter < 1.
    """
    if lower is not None:
        R, tau, weights, lower, upper = _checked_bounds(R, tau, weights, lower, upper)
    elif not _valid_arrays(R, tau, weights, upper):
        R, tau, weights, upper = _checked(R, tau, weights, upper)
    if lam0 is None:
        warm, l0, l1 = False, 0.0, 0.0
    elif (type(lam0) is np.ndarray and lam0.shape == (2,) and lam0.dtype == np.float64
          and math.isfinite(lam0[0] + lam0[1])):
        warm, (l0, l1) = True, lam0.tolist()
    else:
        lam = as_vector("lam0", lam0, 2)
        warm, l0, l1 = True, float(lam[0]), float(lam[1])
    if not (isinstance(tol, (int, float)) and tol > 0.0 and math.isfinite(tol)):
        raise ValueError(f"tol must be a positive number, got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    t0, t1 = tau.tolist()
    tol_abs = float(tol) * max(1.0, abs(t0), abs(t1))
    F = np.empty(R.shape[0])
    if lower is None:
        l0, l1, k, code, e0, e1 = dual_newton_kernel(R, weights, upper, t0, t1, l0, l1, warm,
                                                     tol_abs, int(max_iter), F)
    else:
        l0, l1, k, code, e0, e1 = bounded_dual_newton_kernel(
            R, weights, lower, upper, t0, t1, l0, l1, warm, tol_abs, int(max_iter), F)
    return BoxQPResult(
        forces=F, lam=np.array([l0, l1]), iterations=int(k), status=STATUSES[code],
        residual=np.array([e0, e1]), R=R, tau=tau, weights=weights, upper=upper, lower=lower,
    )


def _valid_arrays(R, tau, weights, upper) -> bool:
    """Whether the input is already what the kernel takes: float64 arrays, right shapes,
    finite, weights > 0, upper >= 0 (then no copy is made).

    The control loop's path; anything else goes through ``_checked``, which
    converts or raises.
    """
    # ``is`` on the native float64 dtype: cheaper than ``==``, and a miss (another
    # byte order) only sends the input through the full checks.
    if not (type(R) is np.ndarray and type(tau) is np.ndarray and type(weights) is np.ndarray
            and type(upper) is np.ndarray and R.dtype is _F64 and tau.dtype is _F64
            and weights.dtype is _F64 and upper.dtype is _F64 and R.ndim == 2):
        return False
    m = R.shape[0]
    if m == 0 or R.shape[1] != 2 or tau.shape != (2,) or weights.shape != (m,) \
            or upper.shape != (m,):
        return False
    # C-contiguous only: each other memory layout would compile the kernels again.
    if not (R.flags.c_contiguous and tau.flags.c_contiguous and weights.flags.c_contiguous
            and upper.flags.c_contiguous):
        return False
    return _valid_values(R, tau, weights, upper)


@kernel
def _valid_values(R, tau, w, u) -> bool:
    """All entries finite, w > 0 and u >= 0 (float64 arrays of checked shapes)."""
    for i in range(u.shape[0]):
        # NaN fails every comparison, so each test also rejects NaN.
        if not (abs(R[i, 0]) < math.inf and abs(R[i, 1]) < math.inf
                and 0.0 < w[i] < math.inf and 0.0 <= u[i] < math.inf):
            return False
    return abs(tau[0]) < math.inf and abs(tau[1]) < math.inf


def _checked(R, tau, weights, upper):
    """Float arrays of the four inputs, or a ValueError naming the first bad argument."""
    R, tau, w = _checked_problem(R, tau, weights)
    u = as_vector("upper", upper, R.shape[0])
    bad = np.flatnonzero(u < 0.0)
    if bad.size:
        raise ValueError(f"upper[{bad[0]}] is {u[bad[0]]} N; upper bounds must be >= 0")
    return R, tau, w, np.ascontiguousarray(u)


def _checked_problem(R, tau, weights):
    """C-contiguous float R (m, 2), tau (2,), weights (m,) > 0, or a ValueError naming one."""
    R = as_array("R", R, (2,))
    if R.ndim != 2 or R.shape[0] == 0:
        raise ValueError(f"R must have shape (m, 2) with m >= 1, got shape {R.shape}")
    m = R.shape[0]
    tau = as_vector("tau", tau, 2)
    w = as_vector("weights", weights, m)
    bad = np.flatnonzero(w <= 0.0)
    if bad.size:
        raise ValueError(f"weights[{bad[0]}] is {w[bad[0]]}; weights must be > 0")
    contiguous = np.ascontiguousarray
    return contiguous(R), contiguous(tau), contiguous(w)


def _checked_bounds(R, tau, weights, lower, upper):
    """``_checked`` for general bounds: lower and upper (m,) with lower <= upper, each
    finite or infinite on its open side only (lower < inf, upper > -inf, no NaN)."""
    R, tau, w = _checked_problem(R, tau, weights)
    m = R.shape[0]
    bounds = []
    for name, value, wrong in (("lower", lower, math.inf), ("upper", upper, -math.inf)):
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name} must be a numeric array, got {value!r}") from exc
        if arr.shape != (m,):
            raise ValueError(f"{name} must have shape ({m},), got shape {arr.shape}")
        bad = np.flatnonzero(np.isnan(arr) | (arr == wrong))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}] is {arr[bad[0]]}; {name} bounds must be numbers "
                             f"({'-inf' if name == 'lower' else 'inf'} allowed, not "
                             f"{'inf' if name == 'lower' else '-inf'} or NaN)")
        bounds.append(np.ascontiguousarray(arr))
    lo, u = bounds
    bad = np.flatnonzero(lo > u)
    if bad.size:
        i = bad[0]
        raise ValueError(f"lower[{i}] = {lo[i]} exceeds upper[{i}] = {u[i]}; need lower <= upper")
    return R, tau, w, lo, u
