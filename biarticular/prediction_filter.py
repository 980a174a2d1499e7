"""The filtered prediction sample: regressor and torque through one low-pass, no q''.

The composite law's prediction error needs Y(q, q', q'') theta = tau, i.e. the
joint acceleration. Written with the generalised momentum H(q) q' (Lagrange,
Christoffel C, so that H' = C + C^T), the same dynamics read

    tau = d/dt (H(q) q') - C(q, q')^T q' + G(q)
        = d/dt (Y1(q, q') theta) + Y2(q, q') theta

with two regressors of q and q' only (elbow sign +1, c = cos q2, s = sin q2,
phi the gravity angle; docs/equations.md#filtered-prediction-error):

    Y1 row 1: [q1', c (2 q1' + q2'), q2',      0,             0]
    Y1 row 2: [0,   c q1',           q1' + q2', 0,             0]
    Y2 row 1: [0,   0,               0, cos(q1 + phi), cos(q1 + q2 + phi)]
    Y2 row 2: [0,   s q1' (q1' + q2'), 0, 0,             cos(q1 + q2 + phi)]

Filtering both sides with F(s) = lambda / (s + lambda) (bandwidth lambda in
rad/s) gives a relation without q'':

    tau_f = W theta,    tau_f = F[tau],
    W = F[Y] = lambda Y1 + F[Y2 - lambda Y1]

(F[Y1'] = lambda (Y1 - F[Y1]) when the filter of Y1 starts at Y1(0)). The
filter starts with tau_f = 0 and F[Y2 - lambda Y1] = -lambda Y1(0), i.e.
W(0) = 0: then W theta = tau_f holds from the first sample on, at any initial
velocity.

Discretisation, exact for the signals the loop has, per control period dt
(a = exp(-lambda dt)):

* tau is held over each period (zero-order hold), so
  tau_f,k = a tau_f,k-1 + (1 - a) tau_held: exact;
* u = Y2 - lambda Y1 is known at the samples and taken linear in between
  (first-order hold), which the filter integrates exactly:
  x_k = a x_k-1 + b1 u_k-1 + b0 u_k with b0 = 1 - (1 - a) / (lambda dt),
  b1 = (1 - a) - b0 (stored as the carry z = a x + b1 u).

The state of one filter is a (2, 11) float64 array: W (columns 0-4), tau_f
(column 5) and the carry z (columns 6-10). ``BaseAdaptation`` owns it and its
compiled update runs these kernels in the same call as the control step.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel

#: Columns of the (2, 11) filter state.
W_COLUMNS = slice(0, 5)
TAU_COLUMN = 5
CARRY_COLUMNS = slice(6, 11)
STATE_SHAPE = (2, 11)


@kernel
def momentum_regressors(sign: float, gravity_angle: float, q, v):
    """(Y1, Y2), each (2, 5), of one state q, v (2,) float64 (rad, rad/s) (compiled).

    Y1 theta = H(q) q' (the generalised momentum, N m s) and
    Y2 theta = -C(q, q')^T q' + G(q) (N m), in the arm's joint convention
    (``sign`` the elbow sign, the gravity angle in rad), as in
    ``adaptation_kernels.slotine_li_kernel``: row 2 carries the elbow sign.
    d/dt (Y1) + Y2 = Y(q, q', q'') (module docstring; tests check it against
    Pinocchio's CRBA and Coriolis matrix).
    """
    q1, q2 = q[0], sign * q[1]
    v1, v2 = v[0], sign * v[1]
    c, s = math.cos(q2), math.sin(q2)
    g12 = math.cos(q1 + q2 + gravity_angle)
    Y1 = np.zeros((2, 5))
    Y1[0, 0] = v1
    Y1[0, 1] = c * (2.0 * v1 + v2)
    Y1[0, 2] = v2
    Y1[1, 1] = sign * (c * v1)
    Y1[1, 2] = sign * (v1 + v2)
    Y2 = np.zeros((2, 5))
    Y2[0, 3] = math.cos(q1 + gravity_angle)
    Y2[0, 4] = g12
    Y2[1, 1] = sign * (s * v1 * (v1 + v2))
    Y2[1, 4] = sign * g12
    return Y1, Y2


@kernel
def filter_coefficients(bandwidth: float, dt: float):
    """(a, 1 - a, b0, b1) of the filter of bandwidth lambda (rad/s) at period dt (s).

    a = exp(-lambda dt); b0, b1 the first-order-hold weights of the newest and
    the previous sample (module docstring); b0 + b1 = 1 - a.
    """
    x = bandwidth * dt
    one_minus_a = -math.expm1(-x)  # 1 - a to full precision when lambda dt is small
    b0 = 1.0 - one_minus_a / x
    return 1.0 - one_minus_a, one_minus_a, b0, one_minus_a - b0


@kernel
def filter_start(state, sign: float, gravity_angle: float, q, v, bandwidth: float, dt: float):
    """(Re)start the filter ``state`` (2, 11) in place at the measurement q, v (2,).

    W = 0, tau_f = 0 and F[Y2 - lambda Y1] = -lambda Y1(q, q'), so that
    W theta = tau_f holds from here on (module docstring).
    """
    a, _, _, b1 = filter_coefficients(bandwidth, dt)
    Y1, Y2 = momentum_regressors(sign, gravity_angle, q, v)
    for i in range(2):
        state[i, 5] = 0.0
        for j in range(5):
            x = -bandwidth * Y1[i, j]
            u = Y2[i, j] - bandwidth * Y1[i, j]
            state[i, j] = 0.0
            state[i, 6 + j] = a * x + b1 * u


@kernel
def filter_step(state, sign: float, gravity_angle: float, q, v, tau, bandwidth: float,
                dt: float) -> None:  # fmt: skip
    """One period of the filter ``state`` (2, 11), in place (compiled).

    q, v (2,) the new measurement (rad, rad/s), tau (2,) the torque held over
    the period that ends here (N m). Afterwards state[:, 0:5] is W and
    state[:, 5] is tau_f at this sample (module docstring's recursions).
    """
    a, one_minus_a, b0, b1 = filter_coefficients(bandwidth, dt)
    Y1, Y2 = momentum_regressors(sign, gravity_angle, q, v)
    for i in range(2):
        state[i, 5] = a * state[i, 5] + one_minus_a * tau[i]
        for j in range(5):
            u = Y2[i, j] - bandwidth * Y1[i, j]
            x = state[i, 6 + j] + b0 * u
            state[i, 6 + j] = a * x + b1 * u
            state[i, j] = bandwidth * Y1[i, j] + x


def new_state() -> np.ndarray:
    """A zero (2, 11) filter state (``filter_start`` fills it on the first sample)."""
    return np.zeros(STATE_SHAPE)


__all__ = [
    "CARRY_COLUMNS",
    "STATE_SHAPE",
    "TAU_COLUMN",
    "W_COLUMNS",
    "filter_coefficients",
    "filter_start",
    "filter_step",
    "momentum_regressors",
    "new_state",
]
