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
with the exact solver: the static optimization's own set-up
(``quadratic.problem_at_state``), these bounds, then its solve and recovery
(``quadratic.solve_problem``), as ``quadratic.quadratic_step_kernel`` chains
them without the bounds. When it does not solve (the torque is out of the reach of one period,
another criterion), the loop falls back on the plain static optimization in
[0, 1] and the excitations saturate.
"""

from __future__ import annotations

from numba import float64, int64, types

from ._jit import EntryPoint, kernel
from .activation_dynamics import rk4_activation
from .static_optimization.problem import ACTIVATION
from .static_optimization.quadratic import UNDEFINED_FIBER, problem_at_state, solve_problem

__all__ = ["bounded_step_entry", "bounded_step_kernel"]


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
    problem = problem_at_state(q0, q1, v0, v1, t0, t1, elbow_sign, elbow0_x, elbow0_y,
                               seg_int, seg_real, table, flags, state)  # fmt: skip
    if problem[0] >= 0:
        return UNDEFINED_FIBER
    lo, hi, g, p = problem[2], problem[3], problem[5], problem[6]
    space = flags & 1
    for i in range(table.shape[1]):
        if table[0, i] > 0.0:  # a failed muscle keeps fill_problem's 0 <= x <= 0
            a_lo = max(rk4_activation(a_now[i], 0.0, t_act[i], t_deact[i], b, h, steps), 0.0)
            a_hi = min(rk4_activation(a_now[i], 1.0, t_act[i], t_deact[i], b, h, steps), 1.0)
            if space == ACTIVATION:
                lo[i], hi[i] = a_lo, a_hi
            else:
                lo[i], hi[i] = p[i] + a_lo * g[i], p[i] + a_hi * g[i]
    code, _ = solve_problem(problem, flags, t0, t1, state, out)
    return code


#: ``bounded_step_kernel`` for the control loop's types (``_jit.EntryPoint``: no
#: per-call typing, once a period in muscle mode): the state and torque as floats,
#: the geometry as ``muscle_kernel.segment_tables`` makes it, C tables and state,
#: a_now, t_act, t_deact (n,) float64 of any layout, a C output.
bounded_step_entry = EntryPoint(bounded_step_kernel, int64(
    float64, float64, float64, float64, float64, float64, float64, float64, float64,
    types.Array(int64, 2, "C"), types.Array(float64, 2, "C"), types.Array(float64, 2, "C"),
    int64, float64[::1], float64[:], float64[:], float64[:], float64, float64, int64,
    float64[::1]))
