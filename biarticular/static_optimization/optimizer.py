"""``StaticOptimization``: muscle activations of least effort at a state (q, q'), tau given.

    minimise   criterion(a, reserves)
    subject to sum_i (a_i g_i + p_i) r_i + sum_j a_j T_j e_{k_j} = tau,   0 <= a_i <= 1

(a_lo,i <= a_i <= a_hi,i instead when the muscles give ``min_control`` /
``max_control``, OpenSim's activation bounds, as ``osim.OsimMuscleSet`` does)

with the Hill terms g_i = F_max f_L f_V cos(alpha), p_i = F_max f_PE cos(alpha)
at the fibre state of (q, q') (``hill_terms``), the criteria of ``criteria``
and optional reserve actuators (``reserves={"shoulder": T}``: a torque a_j T
on that joint, a_j unbounded and counted in the criterion like a muscle's
activation, as OpenSim's CoordinateActuator). docs/distribution.md, "Static
optimization", explains the criteria and when each is the right choice.

Two entry points, as a ``Distributor``'s:

* ``solve(q, v, tau)``: checked input, the Hill terms through
  ``biarticular.hill``, a ``StaticOptimizationResult`` that checks itself;
* ``solve_unchecked(q, v, tau)``: the control loop's declared fast path
  (docs/architecture.md, "Fast paths"): q, v, tau C-contiguous finite float64
  (2,) arrays, not checked; returns (forces, activations, reserve torques)
  without the record. For the quadratic criteria one compiled call
  (``quadratic.quadratic_step_kernel``); anything it does not solve (an
  unreachable torque, a fibre length <= 0, the other criteria) goes through
  ``solve``, so the values and exceptions are the same.

An unreachable torque (outside what activations in [0, 1] and the reserves can
make) raises ``InfeasibleTorque`` with the least-violation solution
(``least_violation``): its forces, activations, reserve torques and the
shortfall per joint.
"""

from __future__ import annotations

import difflib
import math
import time
from collections.abc import Mapping

import numpy as np

from .._validation import as_vector
from ..distribution import DEFAULT_TOL, JOINT_NAMES
from ..errors import InfeasibleTorque
from ..zonotope import interval_excess
from .criteria import CRITERIA, QUADRATIC, muscle_costs, space_of
from .cubic import cubic_multiplier_start, solve_cubic
from .hill_terms import curve_families, hill_terms, muscle_table
from .least_violation import least_violation
from .minmax import solve_minmax
from .problem import ACTIVATION, fill_problem, recover
from .quadratic import INFEASIBLE, SOLVED, WarmStart, quadratic_step_kernel, solve_quadratic
from .result import StaticOptimizationResult

__all__ = ["StaticOptimization"]

_STATUS_WORDS = {SOLVED: "solved", INFEASIBLE: "infeasible", 2: "max_iter"}


class StaticOptimization:
    """Static optimization of the muscle activations (module docstring).

    Args:
        muscles: a ``MuscleSet`` (lengths, moment arms, Hill parameters, and
            ``arm.joint_names`` for the reserves), or any set with that
            interface (``osim.OsimMuscleSet``); its optional ``curves`` picks
            each muscle's curve family (``hill_terms``). Without compiled
            geometry (``kernel_tables``), with Thelen curves or with
            activation bounds (``min_control`` / ``max_control``, (n,) in
            [0, 1]) other than [0, 1], ``solve_unchecked`` goes through ``solve``.
        criterion: "activation2" (default, OpenSim's), "force2", "volume2",
            "activation3" or "minmax" (``criteria``).
        passive: include the passive force p_i (True) or leave it out (False,
            as OpenSim's static optimization does).
        force_velocity: include f_V (True) or use the isometric f_L only.
        reserves: {joint name: optimal torque (N m, > 0)} of reserve actuators,
            joint names from ``muscles.arm.joint_names``; None for none.
        weights: (n,) positive weights w_i of the muscles' terms; None for ones.
        solver: "exact" (default), a qpsolvers backend name for the quadratic
            criteria, or "highs" for "minmax" (its peak by scipy's linprog).

    Raises:
        ValueError: naming the argument: an unknown criterion (with close
            matches), reserves on an unknown joint or with a torque that is not
            a positive number, weights of the wrong shape or not positive, an
            unknown solver, non-bool switches.
    """

    def __init__(self, muscles, criterion: str = "activation2", *, passive: bool = True,
                 force_velocity: bool = True, reserves: Mapping[str, float] | None = None,
                 weights=None, solver: str = "exact") -> None:
        for attr in ("f_max", "names", "lengths_and_moment_arms", "arm"):
            if not hasattr(muscles, attr):
                raise ValueError(f"muscles must be a MuscleSet (no attribute {attr!r}), "
                                 f"got {type(muscles).__name__}")
        if not (isinstance(criterion, str) and criterion in CRITERIA):
            close = difflib.get_close_matches(str(criterion), CRITERIA, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}{hint}")
        for name, flag in (("passive", passive), ("force_velocity", force_velocity)):
            if not isinstance(flag, (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {flag!r}")
        self.muscles = muscles
        self.criterion = criterion
        self.passive = bool(passive)
        self.force_velocity = bool(force_velocity)
        self.names = tuple(muscles.names)
        self.n = len(self.names)
        self.joint_names = tuple(muscles.arm.joint_names)
        if len(self.joint_names) != 2:
            raise ValueError(f"StaticOptimization solves for two joints; muscles.arm has "
                             f"{len(self.joint_names)}: {self.joint_names}")
        # the planar arm's joints by their words, an imported model's by its coordinates
        self._joint_words = JOINT_NAMES if hasattr(muscles, "kernel_tables") else self.joint_names
        self.reserves = self._checked_reserves(reserves)
        self.weights = self._checked_weights(weights)
        self.solver = self._checked_solver(solver)
        self._f_max_nominal = np.array(muscles.f_max, dtype=float)
        self._f_max = self._f_max_nominal.copy()
        self._l_opt = np.array(muscles.optimal_fiber_length, dtype=float)
        self._space = space_of(criterion)
        joints = [self.joint_names.index(j) for j in self.reserves]
        self._res_joint = np.array(joints, dtype=np.int64)
        self._res_torque = np.array(list(self.reserves.values()), dtype=float)
        self._res_cost = np.ones(len(joints))
        self._optimal = np.zeros(2)
        self._optimal[self._res_joint] = self._res_torque
        self._a_lo, self._a_hi = _activation_bounds(muscles, self.names)
        self._bounded = bool(np.any(self._a_lo != 0.0) or np.any(self._a_hi != 1.0))
        # the fused kernel computes the geometry from the set's compiled tables and the
        # De Groote curves, with activations in [0, 1]; any other set takes ``solve``
        degroote = curve_families(muscles) is None  # checks the set's curves
        self._fused = (criterion in QUADRATIC and self.solver == "exact"
                       and hasattr(muscles, "kernel_tables") and degroote
                       and not self._bounded)
        self._flags = self._space + 2 * self.passive + 4 * self.force_velocity
        self._out_size = 2 * self.n + 2
        if self._fused:
            self._geometry = muscles.kernel_tables
        self._warm = WarmStart(self._res_joint, self._res_torque, self._res_cost)
        self._lam_cubic: np.ndarray | None = None
        self._update_muscles()

    # ---------------------------------------------------------------- checks

    def _checked_reserves(self, reserves) -> dict[str, float]:
        if reserves is None:
            return {}
        if not isinstance(reserves, Mapping):
            raise ValueError(f"reserves must be a mapping {{joint name: optimal torque N m}}, "
                             f"got {reserves!r}")
        out = {}
        for joint, torque in reserves.items():
            if joint not in self.joint_names:
                close = difflib.get_close_matches(str(joint), self.joint_names, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ValueError(f"reserves names an unknown joint {joint!r}{hint}; the arm's "
                                 f"joints are {self.joint_names}")
            ok = (isinstance(torque, (int, float, np.integer, np.floating))
                  and not isinstance(torque, (bool, np.bool_)) and math.isfinite(torque)
                  and torque > 0)  # fmt: skip
            if not ok:
                raise ValueError(f"reserves[{joint!r}] must be an optimal torque > 0 (N m), "
                                 f"got {torque!r}")
            out[joint] = float(torque)
        # joint order: the reserve torques are reported per joint
        return {j: out[j] for j in self.joint_names if j in out}

    def _checked_weights(self, weights) -> np.ndarray:
        if weights is None:
            return np.ones(self.n)
        w = as_vector("weights", weights)
        if w.shape != (self.n,):
            raise ValueError(f"weights must have shape ({self.n},), one per muscle "
                             f"({', '.join(self.names)}), got shape {w.shape}")
        bad = np.flatnonzero(w <= 0)
        if bad.size:
            raise ValueError(f"weights of {self.names[bad[0]]} is {w[bad[0]]}; weights must be > 0")
        return w.copy()

    def _checked_solver(self, solver) -> str:
        if solver == "exact":
            return solver
        if self.criterion == "minmax":
            if solver != "highs":
                raise ValueError(f"solver for criterion 'minmax' must be 'exact' or 'highs', "
                                 f"got {solver!r}")
            return solver
        if self.criterion not in QUADRATIC:
            raise ValueError(f"solver for criterion {self.criterion!r} must be 'exact', "
                             f"got {solver!r}")
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise ValueError(f"solver {solver!r} is neither 'exact' nor an installed qpsolvers "
                             f"backend ({sorted(qpsolvers.available_solvers)})")
        return str(solver)

    # ---------------------------------------------------------------- muscles

    def _update_muscles(self) -> None:
        self._table = muscle_table(self.muscles, self._f_max)
        self._cost = muscle_costs(self.criterion, self.weights, self._f_max,
                                  self._f_max_nominal, self._l_opt)
        # the fused kernel's table: the Hill rows and the criterion's weights
        self._loop_table = np.ascontiguousarray(np.vstack([self._table, self._cost]))
        self._warm.reset()
        self._lam_cubic = None

    @property
    def f_max(self) -> np.ndarray:
        """(n,) current maximum isometric forces (N), 0 for a disabled muscle."""
        return self._f_max.copy()

    def index(self, muscle: int | str) -> int:
        """Index of a muscle given by name or index (``ValueError`` if unknown)."""
        if isinstance(muscle, str):
            if muscle not in self.names:
                raise ValueError(f"no muscle named {muscle!r}; muscles are {self.names}")
            return self.names.index(muscle)
        if isinstance(muscle, (bool, np.bool_)) or not isinstance(muscle, (int, np.integer)) \
                or not 0 <= int(muscle) < self.n:
            raise ValueError(f"muscle must be a muscle name or an index 0..{self.n - 1}, "
                             f"got {muscle!r}")
        return int(muscle)

    def disable(self, muscle: int | str) -> None:
        """Muscle failure: F_max of ``muscle`` set to 0 (no active or passive force)."""
        self._f_max[self.index(muscle)] = 0.0
        self._update_muscles()

    def enable(self, muscle: int | str) -> None:
        """Restore ``muscle`` to its nominal F_max."""
        i = self.index(muscle)
        self._f_max[i] = self._f_max_nominal[i]
        self._update_muscles()

    # ---------------------------------------------------------------- solving

    def solve(self, q, v, tau) -> StaticOptimizationResult:
        """Activations, forces and reserve torques at joint angles q (2,) rad, velocities
        v (2,) rad/s, for the joint torque tau (2,) N m.

        Raises:
            ValueError: bad shapes or NaN; a posture where a fibre length is
                <= 0 (the musculotendon not longer than its tendon), naming the
                muscle and q.
            InfeasibleTorque: tau cannot be made (module docstring).
        """
        t_start = time.perf_counter()
        q = as_vector("q", q, 2)
        v = as_vector("v", v, 2)
        tau = as_vector("tau", tau, 2)
        lengths, R = self.muscles.lengths_and_moment_arms(q)
        try:
            terms = hill_terms(self.muscles, lengths, -(R @ v), passive=self.passive,
                               force_velocity=self.force_velocity, f_max=self._f_max)
        except ValueError as exc:
            raise ValueError(
                f"StaticOptimization: q = [{q[0]:.6g}, {q[1]:.6g}] rad is outside the range "
                f"where every fibre is defined: {exc}") from None
        return self._optimize(q, v, np.ascontiguousarray(R), tau, terms.gains, terms.passive,
                              t_start)

    @property
    def fused_problem(self):
        """``(geometry tables, table, flags, warm-start state)``: the arguments of the
        compiled quadratic step after the state (``quadratic_step_kernel``), for a
        kernel that solves the same problem with other bounds (muscle mode's
        ``muscle_command``); None when the criterion or solver has no fused step."""
        if not self._fused:
            return None
        return self._geometry, self._loop_table, self._flags, self._warm.state

    def solve_unchecked(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray):
        """(forces (n,) N, activations (n,), reserve torques (2,) N m) of ``solve``, unchecked.

        The control loop's path (module docstring): q, v, tau must be
        C-contiguous, finite float64 (2,) arrays. Same values and exceptions
        as ``solve``.
        """
        if self._fused:
            out = np.empty(self._out_size)
            q0, q1 = q.tolist()
            v0, v1 = v.tolist()
            t0, t1 = tau.tolist()
            es, ex, ey, seg_int, seg_real = self._geometry
            code, _, _ = quadratic_step_kernel(q0, q1, v0, v1, t0, t1, es, ex, ey, seg_int,
                                               seg_real, self._loop_table, self._flags,
                                               self._warm.state, out)  # fmt: skip
            if code == SOLVED:
                n = self.n
                return out[:n], out[n:2 * n], out[2 * n:]
        r = self.solve(q, v, tau)
        return r.forces, r.activations, r.reserve_torques

    def _optimize(self, q, v, R, tau, g, p, t_start) -> StaticOptimizationResult:
        n, k = self.n, self._res_joint.shape[0]
        m = n + k
        rows, lo, hi, c = np.empty((m, 2)), np.empty(m), np.empty(m), np.empty(m)
        b0, b1 = fill_problem(self._space, R, g, p, float(tau[0]), float(tau[1]), self._f_max,
                              self._cost, self._res_joint, self._res_torque, self._res_cost,
                              rows, lo, hi, c)  # fmt: skip
        if self._bounded:
            self._narrow_bounds(lo, hi, g, p)
        b = np.array([b0, b1])
        scale = max(1.0, float(np.max(np.abs(tau))))
        x, code, iters = self._solve_problem(rows, b, lo, hi, c, scale)
        status = _STATUS_WORDS[code]
        if code != SOLVED:
            if interval_excess(rows, lo, hi, b0, b1) > DEFAULT_TOL * scale:
                self._infeasible(q, v, R, tau, g, p, rows, b, lo, hi, c)
            # reachable to the tolerance, but the solver stopped (a torque on the very
            # boundary of the reachable set): the least-violation point meets it
            x, status = least_violation(rows, b, lo, hi, c), "solved (least violation)"
        F, a, reserve, reserve_a = self._recover(x, g, p)
        return StaticOptimizationResult(
            forces=F, R=R, tau=tau, lower=p.copy(), upper=p + g, status=status,
            iterations=iters, method=f"so:{self.criterion}", names=self.names,
            cost=self._criterion_value(x, c), solve_time=time.perf_counter() - t_start,
            q=q, v=v, criterion=self.criterion, activations=a, passive_forces=p.copy(),
            active_gains=g.copy(), reserve_torques=reserve, reserve_activations=reserve_a,
            reserve_optimal_torques=self._optimal.copy(),
        )  # fmt: skip

    def _narrow_bounds(self, lo, hi, g, p) -> None:
        """The muscles' activation bounds [a_lo, a_hi] in place of [0, 1] in lo, hi (m,):
        in activations a_lo <= a <= a_hi, in forces p + a_lo g <= F <= p + a_hi g; a
        failed muscle (F_max = 0) keeps 0 <= a <= 0."""
        n = self.n
        alive = self._f_max > 0.0
        if self._space == ACTIVATION:
            lo[:n] = np.where(alive, self._a_lo, 0.0)
            hi[:n] = np.where(alive, self._a_hi, 0.0)
        else:
            lo[:n] = p + self._a_lo * g
            hi[:n] = p + self._a_hi * g

    def _solve_problem(self, rows, b, lo, hi, c, scale) -> tuple[np.ndarray, int, int]:
        """(x, status code, iterations) of the criterion on the problem's arrays."""
        if self.criterion in QUADRATIC:
            if self.solver != "exact":
                return self._qpsolvers(rows, b, lo, hi, c, scale)
            x, code, iters = solve_quadratic(rows, b, lo, hi, c, self._warm, scale)
            if code not in (SOLVED, INFEASIBLE):  # out of iterations: once more, cold and longer
                self._warm.reset()
                x, code, iters2 = solve_quadratic(rows, b, lo, hi, c, self._warm, scale, 500)
                iters += iters2
            return x, code, iters
        if interval_excess(rows, lo, hi, float(b[0]), float(b[1])) > 1e-10 * scale:
            return np.zeros(rows.shape[0]), INFEASIBLE, 0
        if self.criterion == "activation3":
            lam0 = (self._lam_cubic if self._lam_cubic is not None
                    else cubic_multiplier_start(rows, b, c))  # fmt: skip
            x, lam, code, iters = solve_cubic(rows, b, lo, hi, c, lam0, scale)
            self._lam_cubic = lam if code == SOLVED else None
            return x, code, iters
        t_star = self._linprog_peak(rows, b, lo, hi, c) if self.solver == "highs" else None
        x, _, code, iters = solve_minmax(rows, b, lo, hi, c, c, scale, t_star)
        return x, code, iters

    def _qpsolvers(self, rows, b, lo, hi, c, scale):
        """The quadratic criterion by a qpsolvers backend, one call (for comparison)."""
        import qpsolvers

        s = 1.0 / float(np.max(c))  # O(1) cost, as QPDistributor's backends
        x = qpsolvers.solve_qp(np.diag(2.0 * c * s), np.zeros(c.size), A=rows.T.copy(), b=b,
                               lb=lo, ub=hi, solver=self.solver)  # fmt: skip
        if x is None or not np.all(np.isfinite(x)):
            return np.zeros(c.size), INFEASIBLE, -1
        x = np.clip(x, lo, hi)
        ok = np.max(np.abs(rows.T @ x - b)) <= DEFAULT_TOL * scale
        return x, SOLVED if ok else 2, -1

    @staticmethod
    def _linprog_peak(rows, b, lo, hi, w) -> float:
        """min t s.t. M^T x = b, -t <= w x <= t, lo <= x <= hi, by scipy's HiGHS."""
        from scipy.optimize import linprog

        m = rows.shape[0]
        A_ub = np.vstack([np.hstack([np.diag(w), -np.ones((m, 1))]),
                          np.hstack([-np.diag(w), -np.ones((m, 1))])])  # fmt: skip
        res = linprog(np.r_[np.zeros(m), 1.0], A_ub=A_ub, b_ub=np.zeros(2 * m),
                      A_eq=np.hstack([rows.T, np.zeros((2, 1))]), b_eq=b,
                      bounds=[*zip(np.where(np.isinf(lo), None, lo),
                                   np.where(np.isinf(hi), None, hi), strict=True), (0, None)],
                      method="highs")  # fmt: skip
        return float(res.x[-1]) if res.status == 0 else math.inf

    def _recover(self, x, g, p):
        n = self.n
        F, a, reserve, reserve_a = np.empty(n), np.empty(n), np.empty(2), np.empty(2)
        recover(self._space, np.ascontiguousarray(x), g, p, self._res_joint, self._res_torque,
                F, a, reserve, reserve_a)  # fmt: skip
        return F, a, reserve, reserve_a

    def _criterion_value(self, x, c) -> float:
        if self.criterion == "activation3":
            return float(np.sum(c * np.abs(x) ** 3))
        if self.criterion == "minmax":
            return float(np.max(c * np.abs(x))) if x.size else 0.0
        return float(np.sum(c * x**2))

    def _infeasible(self, q, v, R, tau, g, p, rows, b, lo, hi, c):
        """Raise ``InfeasibleTorque`` with the least-violation solution."""
        x = least_violation(rows, b, lo, hi, c)
        F, a, reserve, _ = self._recover(x, g, p)
        shortfall = tau - (R.T @ F + reserve)
        made = "activations in [0, 1]" + (" and the reserves" if self.reserves else "")
        msg = (
            f"StaticOptimization ({self.criterion}): tau = [{tau[0]:.6g}, {tau[1]:.6g}] N m "
            f"cannot be produced at q = [{q[0]:.6g}, {q[1]:.6g}] rad, q' = [{v[0]:.6g}, "
            f"{v[1]:.6g}] rad/s with {made}; the closest reachable torque falls short by "
            f"{shortfall[0]:.6g} N m at the {self._joint_words[0]} and {shortfall[1]:.6g} N m "
            f"at the {self._joint_words[1]}"
        )
        saturated = [self.names[i] for i in range(self.n) if self._f_max[i] > 0 and a[i] >= 1.0]
        if saturated:
            msg += f" (fully activated: {', '.join(saturated)})"
        if not self.reserves:
            msg += "; reserves={joint: optimal torque} would make up the difference"
        raise InfeasibleTorque(msg, forces=F, shortfall=shortfall, tau=tau, activations=a,
                               reserve_torques=reserve)


def _activation_bounds(muscles, names) -> tuple[np.ndarray, np.ndarray]:
    """(a_lo, a_hi) (n,) of the muscles' optional ``min_control`` / ``max_control``
    (OpenSim's names; absent: 0 and 1), checked 0 <= a_lo <= a_hi <= 1."""
    n = len(names)
    out = []
    for attr, default in (("min_control", 0.0), ("max_control", 1.0)):
        value = getattr(muscles, attr, None)
        out.append(np.full(n, default) if value is None
                   else as_vector(f"muscles.{attr}", value, n).copy())
    lo, hi = out
    bad = np.flatnonzero((lo < 0.0) | (hi > 1.0) | (lo > hi))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"muscles.min_control / max_control of {names[i]} are {lo[i]!r}, "
                         f"{hi[i]!r}; they must satisfy 0 <= min_control <= max_control <= 1")
    return lo, hi
