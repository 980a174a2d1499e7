"""The static optimization at one state as a separable problem in m = n + k variables.

With the Hill terms of ``hill_terms`` (F_i = a_i g_i + p_i) and reserve actuators
on some joints (reserve j on joint k_j with optimal torque T_j, N m: torque
a_j T_j along e_k, a_j unbounded, as OpenSim's CoordinateActuator), every
criterion is

    minimise   sum_i c_i phi(x_i)    (phi(x) = x^2, |x|^3, or the peak max_i c_i |x_i|)
    subject to M^T x = b,   lo_i <= x_i <= u_i

in one of two sets of variables:

* **activations** (``ACTIVATION``, every criterion but "force2"): x_i = a_i,
  row M_i = g_i r_i (N m per unit activation), 0 <= a_i <= 1 (0 <= a_i <= 0
  for a failed muscle), b = tau - R^T p (the passive torque moved to the
  right-hand side); a reserve's x_j = a_j with row T_j e_k, unbounded.
* **forces** (``FORCE``, "force2": sum (F_i / F_max,i)^2 with passive force):
  x_i = F_i, row r_i, p_i <= F_i <= p_i + g_i (the force at a = 0 and a = 1),
  b = tau; a reserve's x_j = a_j T_j (its torque, N m) with row e_k and cost
  c_j = 1 / T_j^2. In activations the same cost would be
  ``sum c_i (a_i g_i + p_i)^2 / F_max,i^2``, a quadratic with a linear term:
  in forces it is a plain sum of squares, and the passive force a lower bound,
  which the dual Newton solver handles (``box_qp``, "Lower bounds").

``fill_problem`` writes M, lo, u, c and returns b; ``recover`` turns a solution
x back into forces, activations (clipped to [0, 1] against round-off) and reserve
torques. Both are compiled kernels: the checked ``StaticOptimization.solve``
calls them from Python, and the control loop's fused kernel
(``quadratic.quadratic_step_kernel``) calls them inside compiled code, so the two
paths share one implementation.
"""

from __future__ import annotations

import math

from .._jit import kernel

__all__ = ["ACTIVATION", "FORCE", "fill_problem", "recover"]

#: The two sets of variables (module docstring).
ACTIVATION, FORCE = 0, 1


@kernel
def fill_problem(space: int, R, g, p, t0: float, t1: float, f_max, cost, res_joint, res_torque,
                 res_cost, rows, lo, hi, c):
    """Rows M (m, 2), bounds lo, hi (m,) and weights c (m,) of the problem; returns b.

    Args:
        space: ``ACTIVATION`` or ``FORCE``.
        R: (n, 2) moment arms (m); g, p: (n,) gains (N) and passive forces (N);
            (t0, t1): tau (N m); f_max: (n,) N (0: a failed muscle).
        cost: (n,) the criterion's weight per muscle (module docstring).
        res_joint: (k,) int64 joint of each reserve (0 shoulder, 1 elbow);
            res_torque: (k,) optimal torques T_j (N m); res_cost: (k,) weights
            of their activations (1: "like a muscle's").
        rows, lo, hi, c: (m,) / (m, 2) float64 outputs, m = n + k.

    Returns:
        (b0, b1): the right-hand side b (N m).
    """
    n = g.shape[0]
    b0 = t0
    b1 = t1
    for i in range(n):
        c[i] = cost[i]
        if space == ACTIVATION:
            rows[i, 0] = g[i] * R[i, 0]
            rows[i, 1] = g[i] * R[i, 1]
            lo[i] = 0.0
            hi[i] = 1.0 if f_max[i] > 0.0 else 0.0
            b0 -= R[i, 0] * p[i]
            b1 -= R[i, 1] * p[i]
        else:
            rows[i, 0] = R[i, 0]
            rows[i, 1] = R[i, 1]
            lo[i] = p[i]
            hi[i] = p[i] + g[i]
    for j in range(res_joint.shape[0]):
        k = n + j
        torque = res_torque[j]
        unit = torque if space == ACTIVATION else 1.0
        rows[k, 0] = unit if res_joint[j] == 0 else 0.0
        rows[k, 1] = unit if res_joint[j] == 1 else 0.0
        lo[k] = -math.inf
        hi[k] = math.inf
        c[k] = res_cost[j] if space == ACTIVATION else res_cost[j] / (torque * torque)
    return b0, b1


@kernel
def recover(space: int, x, g, p, res_joint, res_torque, F, a, reserve_torque,
            reserve_activation) -> None:
    """Forces F (n,) N, activations a (n,) and reserve torque / activation per joint (2,).

    ``ACTIVATION``: a_i = clip(x_i, 0, 1), F_i = a_i g_i + p_i. ``FORCE``:
    F_i = x_i, a_i = clip((F_i - p_i) / g_i, 0, 1) (0 where g_i = 0: the
    activation cannot change the force). A reserve's torque is x_j T_j or
    x_j; its activation x_j or x_j / T_j. Joints without a reserve get 0.
    """
    n = g.shape[0]
    for i in range(n):
        if space == ACTIVATION:
            ai = min(max(x[i], 0.0), 1.0)
            a[i] = ai
            F[i] = ai * g[i] + p[i]
        else:
            F[i] = x[i]
            ai = (x[i] - p[i]) / g[i] if g[i] > 0.0 else 0.0
            a[i] = min(max(ai, 0.0), 1.0)
    reserve_torque[0] = 0.0
    reserve_torque[1] = 0.0
    reserve_activation[0] = 0.0
    reserve_activation[1] = 0.0
    for j in range(res_joint.shape[0]):
        xj = x[n + j]
        torque = res_torque[j]
        joint = res_joint[j]
        if space == ACTIVATION:
            reserve_torque[joint] = xj * torque
            reserve_activation[joint] = xj
        else:
            reserve_torque[joint] = xj
            reserve_activation[joint] = xj / torque
