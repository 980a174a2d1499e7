"""The force QP through one OSQP problem, set up once and updated in place.

Each solve only updates the matrix values (Ax), the bounds and, when F_max
changed, the cost (Px), warm-starting from the previous solution; polishing
makes the answer exact to the active set. Data layout: variables F (n);
constraints A = [R^T; I] (2 + n rows), in CSC order column i holds
(R[i, 0], R[i, 1], 1), so Ax = [R | 1].ravel() updates R without touching the
sparsity pattern; P is the diagonal of the cost.

This file also holds the two other OSQP problems ``QPDistributor`` falls back
on: a cold solve with tight tolerances, and the least-violation problem of an
unreachable torque. It is the one place that uses osqp's compiled solver
object (``OSQP._solver``) directly (``OSQPHandle``).
"""

from __future__ import annotations

import contextlib
import io

import numpy as np

from .backend import QPAnswer, QPBackend, verified


def osqp_quiet() -> contextlib.AbstractContextManager:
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


class OSQPHandle:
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
                  if v is not None}  # fmt: skip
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
                int(info.iter), int(info.status_val) == self.solved)  # fmt: skip


def osqp_matrices(c_scaled: np.ndarray, R: np.ndarray):
    """(P, A) of the force QP in OSQP's CSC form (module docstring's layout).

    Args:
        c_scaled: (n,) cost diagonal, scaled to O(1).
        R: (n, 2) moment arms (m).
    """
    import scipy.sparse as sp  # OSQP's API takes scipy CSC matrices (osqp depends on scipy)

    n = c_scaled.shape[0]
    P = sp.diags(c_scaled, format="csc")
    rows = np.column_stack([np.zeros(n, int), np.ones(n, int), 2 + np.arange(n)]).ravel()
    A = sp.csc_matrix((_ax(R), rows, 3 * np.arange(n + 1)), shape=(2 + n, n))
    return P, A


def _ax(R: np.ndarray) -> np.ndarray:
    buf = np.ones((R.shape[0], 3))
    buf[:, :2] = R
    return buf.ravel()


def _bounds(tau: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = upper.shape[0]
    l, u = np.zeros(2 + n), np.empty(2 + n)
    l[:2] = u[:2] = tau
    u[2:] = upper
    return l, u


def cold_solve(c_scaled, R, tau, upper, settings: dict) -> QPAnswer:
    """One cold OSQP solve of the force QP with tight tolerances (fallback path only);
    forces unclipped, ``ok`` = OSQP solved with a finite answer."""
    P, A = osqp_matrices(c_scaled, R)
    l, u = _bounds(tau, upper)
    tight = {**settings, "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 100000,
             "warm_starting": False, "check_termination": 25}  # fmt: skip
    with osqp_quiet():
        x, _, status, iters, ok = OSQPHandle(P, np.zeros(len(c_scaled)), A, l, u, tight).solve()
    return (x, status, iters, ok and bool(np.isfinite(x).all()))


class OSQPBackend(QPBackend):
    """The force QP through one reused, warm-started OSQP problem (module docstring).

    Args:
        n, c: see ``QPBackend``.
        settings: OSQP settings (``QPDistributor.OSQP_DEFAULTS`` and the user's).
    """

    name = "osqp"

    def __init__(self, n: int, c: np.ndarray, settings: dict) -> None:
        super().__init__(n, c)
        self.settings = settings
        self.handle: OSQPHandle | None = None  # set up on the first solve
        self._ax_buf = self._l_buf = self._u_buf = None
        self._last = None  # (x, y) of the last successful solve, to warm-start after failures

    def set_cost(self, c: np.ndarray) -> None:
        super().set_cost(c)
        if self.handle is not None:
            # Bounds are rewritten by every solve; the cost depends on F_max by default.
            self.handle.update(Px=self.c * self.cost_scale())

    def solve(self, R, tau, upper, tol) -> QPAnswer:
        if self.handle is None:
            P, A = osqp_matrices(self.c * self.cost_scale(), R)
            l, u = _bounds(np.zeros(2), upper)
            self.handle = OSQPHandle(P, np.zeros(self.n), A, l, u, self.settings)
            self._ax_buf = _ax(R)
            self._l_buf, self._u_buf = _bounds(tau, upper)
        else:
            # Reused buffers instead of new arrays per call (OSQP copies the data).
            self._ax_buf.reshape(self.n, 3)[:, :2] = R
            self.handle.update(Ax=self._ax_buf)
        self._l_buf[:2] = self._u_buf[:2] = tau
        self._u_buf[2:] = upper
        self.handle.update(l=self._l_buf, u=self._u_buf)
        x, y, status, iters, ok = self.handle.solve()
        ok = ok and bool(np.isfinite(x).all())
        if ok:
            self._last = (x, y)
        elif self._last is not None:
            # An infeasible or stalled run leaves OSQP's iterate far off (diverging
            # duals); restart the next solve from the last good point instead.
            self.handle.warm_start(*self._last)
        else:
            self.handle.warm_start(np.zeros(self.n), np.zeros(self.n + 2))
        if not ok:
            return (None, status, iters, False)
        forces, ok = verified(R, tau, x, upper, tol)
        return (forces, status, iters, ok)

    def solve_cold(self, R, tau, upper) -> QPAnswer:
        return cold_solve(self.c * self.cost_scale(), R, tau, upper, self.settings)


class LeastViolation:
    """Forces within 0 <= F <= u minimising |R^T F - tau|^2, with its own OSQP problem.

    Solved as ``min 1/2 |R^T F - tau|^2 + 1/2 delta sum c_i F_i^2`` over the
    box: the tiny delta picks the least-effort point among the minimisers (the
    torque R^T F itself is unique) and biases the shortfall by ~delta only.
    """

    def __init__(self, settings: dict) -> None:
        self.settings = settings
        self._problem = None  # set up on the first unreachable torque
        self._idx = None

    def solve(self, R, tau, c_scaled, upper) -> tuple[np.ndarray, np.ndarray]:
        """(forces (n,) N, shortfall tau - R^T F (2,) N m)."""
        import osqp
        import scipy.sparse as sp  # see osqp_matrices

        n = R.shape[0]
        rr = R @ R.T
        delta = 1e-10 * max(float(np.trace(rr)), 1e-12)
        H = rr + delta * np.diag(c_scaled)
        if self._problem is None:
            rows, cols = np.triu_indices(n)
            order = np.lexsort((rows, cols))  # CSC order: by column, then row
            self._idx = (rows[order], cols[order])
            P = sp.csc_matrix((H[self._idx], self._idx), shape=(n, n))
            tight = {**self.settings, "eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 50000}
            self._problem = osqp.OSQP()
            box = sp.identity(n, format="csc")
            self._problem.setup(P, -R @ tau, box, np.zeros(n), upper, **tight)
        else:
            self._problem.update(Px=H[self._idx], q=-R @ tau, l=np.zeros(n), u=upper)
        with osqp_quiet():
            res = self._problem.solve(raise_error=False)
        forces = np.clip(np.asarray(res.x, dtype=float), 0.0, upper)
        if not np.all(np.isfinite(forces)):
            # Cannot happen for a box-constrained convex QP unless OSQP breaks; never
            # return NaN silently.
            raise RuntimeError(f"least-violation OSQP solve failed: {res.info.status}")
        return forces, tau - R.T @ forces
