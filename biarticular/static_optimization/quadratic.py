"""The quadratic criteria ("activation2", "force2", "volume2") by the exact dual Newton solver.

Each is ``min sum_i c_i x_i^2  s.t.  M^T x = b,  lo <= x <= u`` (``problem``),
solved by ``box_qp.bounded_dual_newton_kernel``: semismooth Newton on the
problem's two-dimensional dual, exact up to its stopping test
|b - M^T x|_inf <= 1e-10 max(1 N m, |tau|_inf) (``box_qp`` module docstring;
docs/distribution.md, "Static optimization"), warm-started from the previous
solve's multiplier:

* "activation2": c_i = w_i (1 by default): OpenSim's static optimization
  criterion, sum a_i^2 (Anderson & Pandy 2001);
* "volume2": c_i = w_i V_i / mean(V), V_i = F_max,i l_opt,i (muscle volume up
  to a constant, PCSA proportional to F_max): sum V_i a_i^2, a proxy of the
  metabolic cost of activating a muscle, larger for a bigger one; normalised
  by the mean volume so that a reserve counts as a muscle of mean volume;
* "force2": in forces, c_i = w_i / F_max,i^2: sum (F_i / F_max,i)^2, the
  criterion of ``QPDistributor`` with the Hill model's bounds.

``solve_quadratic`` is the checked path's call (Python, on the arrays of
``problem.fill_problem``); ``quadratic_step_kernel`` fuses the Hill terms, the
set-up, the solve and the recovery into one compiled call for the control
loop (``StaticOptimization.solve_unchecked``).
"""

from __future__ import annotations

import numpy as np

from .._jit import kernel
from ..box_qp_newton import DEFAULT_MAX_ITER, DEFAULT_TOL, bounded_dual_newton_kernel
from ..muscle_kernel import one_posture_geometry
from .hill_terms import hill_terms_kernel
from .problem import fill_problem, recover

__all__ = ["WarmStart", "problem_at_state", "quadratic_step_kernel", "solve_problem",
           "solve_quadratic"]

#: Status codes of the kernels (``box_qp.STATUSES``), and the fused kernel's own
#: code for a fibre length <= 0.
SOLVED, INFEASIBLE, MAX_ITER, UNDEFINED_FIBER = 0, 1, 2, 3


class WarmStart:
    """The multiplier of the last solved problem, and the fused kernel's reserve data.

    ``state`` (3 + 3k,) float64: ``[l0, l1, warm, joint_0, T_0, c_0, ...]``,
    the multiplier lambda, whether to start from it (a failed solve's
    multiplier can be huge, tau outside the reachable set: the next solve then
    starts cold), and per reserve its joint (0 or 1), optimal torque (N m) and
    weight. One array, because each array argument of a compiled call costs
    about as much as the arithmetic of a warm solve.
    """

    def __init__(self, res_joint=(), res_torque=(), res_cost=()) -> None:
        k = len(res_joint)
        self.state = np.zeros(3 + 3 * k)
        self.state[3:] = np.column_stack([np.asarray(res_joint, dtype=float),
                                          np.asarray(res_torque, dtype=float),
                                          np.asarray(res_cost, dtype=float)]).ravel()

    def reset(self) -> None:
        self.state[:3] = 0.0


def solve_quadratic(rows, b, lo, hi, c, warm: WarmStart, tau_scale: float,
                    max_iter: int = DEFAULT_MAX_ITER) -> tuple[np.ndarray, int, int]:
    """x (m,) of ``min sum c x^2, M^T x = b, lo <= x <= hi``, the status code, iterations.

    Args:
        rows: (m, 2) M; b: (2,) N m; lo, hi, c: (m,), C-contiguous float64.
        warm: the multiplier to start from, updated on success.
        tau_scale: max(1, |tau|_inf) (N m) of the stopping test.
    """
    x = np.empty(rows.shape[0])
    s = warm.state  # only its multiplier and flag: the reserves are in rows, lo, hi, c
    l0, l1, iters, code, _, _ = bounded_dual_newton_kernel(
        rows, c, lo, hi, float(b[0]), float(b[1]), s[0], s[1], s[2] != 0.0,
        DEFAULT_TOL * tau_scale, max_iter, x)  # fmt: skip
    if code == SOLVED:
        s[0], s[1], s[2] = l0, l1, 1.0
    else:
        s[2] = 0.0
    return x, int(code), int(iters)


@kernel
def quadratic_step_kernel(q0: float, q1: float, v0: float, v1: float, t0: float, t1: float,
                          elbow_sign: float, elbow0_x: float, elbow0_y: float, seg_int, seg_real,
                          table, flags: int, state, out):
    """One static optimization of a quadratic criterion at one state, compiled.

    ``muscle_kernel.one_posture_geometry`` (lengths and moment arms at q) ->
    ``hill_terms_kernel`` -> ``fill_problem`` -> ``bounded_dual_newton_kernel``
    (warm-started from ``state``, updated) -> ``recover``: one call, so that
    the control loop pays numba's call overhead once.

    Args:
        (q0, q1): q (rad); (v0, v1): q' (rad/s); (t0, t1): tau (N m).
        elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real: ``MuscleSet.kernel_tables``.
        table: (7, n) float64, the six rows of ``hill_terms.muscle_table`` and
            the criterion's weights ``cost``.
        flags: the variables (``problem.ACTIVATION`` or ``FORCE``) + 2 passive
            + 4 force_velocity.
        state: ``WarmStart.state`` (multiplier, warm flag, reserves).
        out: (2n + 2,) float64 output: forces (N), activations, the reserves'
            torque per joint (N m); meaningful only for ``SOLVED``.

    Returns:
        (status code, iterations, index of the muscle whose fibre length is
        <= 0 or -1).
    """
    problem = problem_at_state(q0, q1, v0, v1, t0, t1, elbow_sign, elbow0_x, elbow0_y,
                               seg_int, seg_real, table, flags, state)  # fmt: skip
    bad = problem[0]
    if bad >= 0:
        state[2] = 0.0
        return UNDEFINED_FIBER, 0, bad
    code, iters = solve_problem(problem, flags, t0, t1, state, out)
    if code != SOLVED:
        state[2] = 0.0  # a failed solve's multiplier can be huge: start cold next time
    return code, iters, -1


@kernel
def problem_at_state(q0: float, q1: float, v0: float, v1: float, t0: float, t1: float,
                     elbow_sign: float, elbow0_x: float, elbow0_y: float, seg_int, seg_real,
                     table, flags: int, state):
    """The problem of a quadratic criterion at one state (q, q', tau), compiled.

    ``muscle_kernel.one_posture_geometry`` (lengths L and dL/dq at q; R = -dL/dq)
    -> ``hill_terms_kernel`` (active gain g and passive force p at (q, q')) ->
    the reserves of ``state`` -> ``fill_problem``. The set-up of
    ``quadratic_step_kernel`` and of muscle mode's bounded step, written once.
    Arguments as ``quadratic_step_kernel``'s.

    Returns:
        (bad, rows (m, 2), lo (m,), hi (m,), c (m,), g (n,), p (n,),
        res_joint (k,), res_torque (k,), b0, b1): ``bad`` the index of a muscle
        whose fibre length is <= 0 (then the rest is unset) or -1; m = n + k
        variables (n muscles, k reserves); b = tau minus what no variable
        changes (N m).
    """
    n = table.shape[1]
    k = (state.shape[0] - 3) // 3
    m = n + k
    lengths = np.empty(n)
    R = np.empty((n, 2))
    one_posture_geometry(q0, q1, elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real, lengths, R)
    for i in range(n):
        R[i, 0] = -R[i, 0]
        R[i, 1] = -R[i, 1]
    g = np.empty(n)
    p = np.empty(n)
    res_joint = np.empty(k, dtype=np.int64)
    res_torque = np.empty(k)
    res_cost = np.empty(k)
    rows = np.empty((m, 2))
    lo = np.empty(m)
    hi = np.empty(m)
    c = np.empty(m)
    bad = hill_terms_kernel(lengths, R, v0, v1, table, (flags & 2) != 0, (flags & 4) != 0, g, p)
    if bad >= 0:
        return bad, rows, lo, hi, c, g, p, res_joint, res_torque, 0.0, 0.0
    for j in range(k):
        res_joint[j] = int(state[3 + 3 * j])
        res_torque[j] = state[4 + 3 * j]
        res_cost[j] = state[5 + 3 * j]
    b0, b1 = fill_problem(flags & 1, R, g, p, t0, t1, table[0], table[6], res_joint, res_torque,
                          res_cost, rows, lo, hi, c)  # fmt: skip
    return -1, rows, lo, hi, c, g, p, res_joint, res_torque, b0, b1


@kernel
def solve_problem(problem, flags: int, t0: float, t1: float, state, out):
    """Solve ``problem_at_state``'s problem (its lo, hi as they are now), compiled.

    ``bounded_dual_newton_kernel`` warm-started from ``state``'s multiplier
    (stopping test |b - M^T x|_inf <= 1e-10 max(1, |tau|_inf)), then
    ``recover`` into ``out`` (2n + 2,): forces (N), activations, the reserves'
    torque per joint (N m). On ``SOLVED`` the multiplier is stored in ``state``;
    otherwise ``state`` and ``out`` are left as they were (the caller decides
    whether the next solve starts cold).

    Returns:
        (status code, iterations).
    """
    _, rows, lo, hi, c, g, p, res_joint, res_torque, b0, b1 = problem
    n = g.shape[0]
    x = np.empty(rows.shape[0])
    tol_abs = DEFAULT_TOL * max(1.0, abs(t0), abs(t1))
    l0, l1, iters, code, _, _ = bounded_dual_newton_kernel(
        rows, c, lo, hi, b0, b1, state[0], state[1], state[2] != 0.0, tol_abs,
        DEFAULT_MAX_ITER, x)  # fmt: skip
    if code != SOLVED:
        return code, iters
    state[0] = l0
    state[1] = l1
    state[2] = 1.0
    reserve_activation = np.empty(2)
    recover(flags & 1, x, g, p, res_joint, res_torque, out[:n], out[n:2 * n], out[2 * n:],
            reserve_activation)  # fmt: skip
    return SOLVED, iters
