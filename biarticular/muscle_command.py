"""The controller's side of muscle mode: activations it can reach, and their excitations.

A muscle's activation cannot follow an arbitrary command: over one control
period dt with the excitation held in [0, 1] it ends between

    a_lo = Phi(a, 0)   and   a_hi = Phi(a, 1),

Phi the RK4 map of the activation dynamics over the period
(``activation_dynamics.rk4_activation``, the plant's integrator), a the
controller's model of the activation now. A static optimization that ignores
this asks an antagonist to switch off at once, which it cannot (deactivation
takes tens of ms), and the torque the plant gets falls short of the command
by the antagonist's leftover force. So in muscle mode the loop solves the
static optimization with the bounds a_lo <= a_i <= a_hi instead of
0 <= a_i <= 1 (the idea of OpenSim's computed muscle control), at the measured
state and for the commanded torque; the activations it returns are reachable,
and ``activation_dynamics.excitation_kernel`` gives the excitations that reach
them exactly at the end of the period (docs/control.md, "Muscle mode").

``bounded_step_kernel`` is the fused compiled call for the quadratic criteria
with the exact solver (geometry, ``hill_terms_kernel``, ``fill_problem``, the
bounds, ``bounded_dual_newton_kernel``, ``recover``: the static
optimization's own kernels, as ``quadratic.quadratic_step_kernel`` chains
them). When it does not solve (the torque is out of the reach of one period,
another criterion), the loop falls back on the plain static optimization in
[0, 1] and the excitations saturate.
"""

from __future__ import annotations

import numpy as np

from ._jit import kernel
from .activation_dynamics import rk4_activation
from .box_qp_newton import DEFAULT_MAX_ITER, DEFAULT_TOL, bounded_dual_newton_kernel
from .muscle_kernel import one_posture_geometry
from .static_optimization.hill_terms import hill_terms_kernel
from .static_optimization.problem import ACTIVATION, fill_problem, recover
from .static_optimization.quadratic import SOLVED, UNDEFINED_FIBER

__all__ = ["bounded_step_kernel"]


@kernel
def bounded_step_kernel(q0: float, q1: float, v0: float, v1: float, t0: float, t1: float,
                        elbow_sign: float, elbow0_x: float, elbow0_y: float, seg_int, seg_real,
                        table, flags: int, state, a_now, t_act, t_deact, b: float, h: float,
                        steps: int, out) -> int:
    """The static optimization at one state with the activations bounded by what one
    control period can reach (module docstring), compiled.

    Args:
        (q0, q1), (v0, v1), (t0, t1): the measured q (rad), q' (rad/s) and the
            commanded torque (N m).
        elbow_sign ... seg_real: the controller's ``MuscleSet.kernel_tables``.
        table, flags, state: the static optimization's (``quadratic_step_kernel``).
        a_now: (n,) the controller's model of the activations now.
        t_act, t_deact: (n,) time constants (s); b: the tanh switch's smoothness.
        h, steps: the plant's RK4 step (s) and steps per control period.
        out: (2n + 2,) output: forces (N), activations, reserve torques (N m).

    Returns:
        ``quadratic.SOLVED`` or another status of the dual Newton solver
        (``UNDEFINED_FIBER`` for a fibre length <= 0): then ``out`` is unset.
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
    if hill_terms_kernel(lengths, R, v0, v1, table, (flags & 2) != 0, (flags & 4) != 0,
                         g, p) >= 0:
        return UNDEFINED_FIBER
    res_joint = np.empty(k, dtype=np.int64)
    res_torque = np.empty(k)
    res_cost = np.empty(k)
    for j in range(k):
        res_joint[j] = int(state[3 + 3 * j])
        res_torque[j] = state[4 + 3 * j]
        res_cost[j] = state[5 + 3 * j]
    rows = np.empty((m, 2))
    lo = np.empty(m)
    hi = np.empty(m)
    c = np.empty(m)
    x = np.empty(m)
    space = flags & 1
    b0, b1 = fill_problem(space, R, g, p, t0, t1, table[0], table[6], res_joint, res_torque,
                          res_cost, rows, lo, hi, c)
    for i in range(n):
        if table[0, i] > 0.0:  # a failed muscle keeps fill_problem's 0 <= x <= 0
            a_lo = max(rk4_activation(a_now[i], 0.0, t_act[i], t_deact[i], b, h, steps), 0.0)
            a_hi = min(rk4_activation(a_now[i], 1.0, t_act[i], t_deact[i], b, h, steps), 1.0)
            if space == ACTIVATION:
                lo[i], hi[i] = a_lo, a_hi
            else:
                lo[i], hi[i] = p[i] + a_lo * g[i], p[i] + a_hi * g[i]
    tol_abs = DEFAULT_TOL * max(1.0, abs(t0), abs(t1))
    l0, l1, _, code, _, _ = bounded_dual_newton_kernel(
        rows, c, lo, hi, b0, b1, state[0], state[1], state[2] != 0.0, tol_abs,
        DEFAULT_MAX_ITER, x)  # fmt: skip
    if code != SOLVED:
        return code
    state[0] = l0
    state[1] = l1
    state[2] = 1.0
    reserve_activation = np.empty(2)
    recover(space, x, g, p, res_joint, res_torque, out[:n], out[n:2 * n], out[2 * n:],
            reserve_activation)
    return SOLVED
