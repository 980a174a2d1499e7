"""The adaptation laws' single-state arithmetic, compiled (``biarticular._jit``).

One implementation, used by the laws' public methods (``biarticular.adaptation``)
and by the control loop alike: the regressors of one state, the update of each
law, and one control period in one call (eq. 9-11, then the update), composed
of these and ``biarticular.control``'s kernels in the order the public calls
make them. All inputs are float64 arrays, unchecked; the laws check theirs.
The batched forms of the regressors are ``dynamics.slotine_li_regressor`` and
``dynamics.paper_regressor`` (numpy over leading batch dimensions; these are
one state at a time, where numpy's per-call cost would dominate).

The laws' constants reach the kernels as one argument each: the paper law's
``gains`` = (Gamma^-1, Xi) diagonals (10,); the base law's ``law``, one flat
float64 array built by ``base_law_constants`` (its layout lives here, beside
the kernel that reads it: one array is one argument for numba's dispatcher to
type at every call, where a tuple of floats and arrays cost about a
microsecond more per control period) (the filtered prediction's kernels are
``biarticular.prediction_filter``'s); the controller's ``ctrl`` =
``SlidingModeController.kernel_constants`` ((4, 2): Lambda, K, phi, switching
index); a prediction sample = (q, q', q'',
tau), four (2,) arrays.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .control import sliding_rows, torque_one
from .prediction_filter import filter_start, filter_step

#: The prediction sample (q, q', q'', tau) of ``control_step`` when there is none.
NO_SAMPLE = (np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))

# Layout of the base law's constants (``base_law_constants``): scalars, then the
# projection box (lo, hi) and the restart gain Gamma (5, 5), row-major.
_SIGN, _GRAVITY, _XI, _RLS, _FORGETTING, _TRACE0, _FILTERED, _BANDWIDTH, _RESTART = range(9)
_LO, _HI, _GAIN0, _LAW_SIZE = 9, 14, 19, 44


def base_law_constants(sign: float, gravity_angle: float, xi: float, rls: bool,
                       forgetting: float, trace0: float, lo, hi, filtered: bool,
                       bandwidth: float, restart: bool, gain0) -> np.ndarray:  # fmt: skip
    """The base law's constants as the one (44,) float64 array its kernels read.

    sign, gravity_angle: the arm's elbow sign (+-1) and gravity angle (rad);
    xi: prediction weight (1 / (N m)^2 s); rls, filtered, restart: flags;
    forgetting in (0, 1]; trace0: trace of Gamma; lo, hi (5,): projection box
    (+-inf for an open side); bandwidth: the prediction filter's lambda
    (rad/s); gain0 (5, 5): Gamma, the gain a restart returns to.
    """
    law = np.empty(_LAW_SIZE)
    law[:_LO] = (sign, gravity_angle, xi, float(rls), forgetting, trace0, float(filtered),
                 bandwidth, float(restart))  # fmt: skip
    law[_LO:_HI], law[_HI:_GAIN0] = lo, hi
    law[_GAIN0:] = np.asarray(gain0, dtype=np.float64).reshape(25)
    return law


@kernel
def slotine_li_kernel(sign: float, gravity_angle: float, q, v, v_r, a_r) -> np.ndarray:
    """Y_r(q, q', q_r', q_r'') (2, 5) of one state, (2,) float64 inputs (compiled).

    ``dynamics.slotine_li_regressor`` for one state, in the arm's own joint
    convention (``sign`` = elbow sign; gravity angle in rad). Two implementations
    of one formula: this one state at a time for the loop, that one batched.
    """
    q1, q2 = q[0], sign * q[1]
    v1, v2 = v[0], sign * v[1]
    r1, r2 = v_r[0], sign * v_r[1]
    b1, b2 = a_r[0], sign * a_r[1]
    c, s = math.cos(q2), math.sin(q2)
    g1 = math.cos(q1 + gravity_angle)
    g12 = math.cos(q1 + q2 + gravity_angle)
    Y = np.zeros((2, 5))
    Y[0, 0] = b1
    Y[0, 1] = c * (2.0 * b1 + b2) - s * (v2 * r1 + (v1 + v2) * r2)
    Y[0, 2] = b2
    Y[0, 3] = g1
    Y[0, 4] = g12
    Y[1, 1] = sign * (c * b1 + s * v1 * r1)
    Y[1, 2] = sign * (b1 + b2)
    Y[1, 4] = sign * g12
    return Y


@kernel
def paper_kernel(v, a) -> np.ndarray:
    """S(q', q'') (2, 10) of eq. (13) for one state, (2,) float64 inputs (compiled).

    ``dynamics.paper_regressor`` for one state: this one state at a time for the
    loop, that one batched (numpy's per-call cost would dominate here).
    """
    S = np.zeros((2, 10))
    S[0, 0], S[0, 1], S[0, 4], S[0, 5], S[0, 8] = a[0], a[1], v[0], v[1], 1.0
    S[1, 2], S[1, 3], S[1, 6], S[1, 7], S[1, 9] = a[0], a[1], v[0], v[1], 1.0
    return S


@kernel
def _row_dot(M, i: int, x) -> float:
    """M[i] . x for a row of a small matrix."""
    acc = 0.0
    for j in range(x.shape[0]):
        acc += M[i, j] * x[j]
    return acc


@kernel
def paper_update(est, gains, Y_r, s, dt: float, measured: bool, sample) -> np.ndarray:
    """P^ + dt (-Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau)), eq. (18) (compiled), (10,).

    ``gains`` = (Gamma^-1, Xi) diagonals (10,); ``sample`` = (q, q', q'', tau)
    of the prediction sample, used if ``measured``.
    """
    gamma, xi = gains
    _, v, a, tau = sample
    n = est.shape[0]
    rate = np.empty(n)
    for i in range(n):
        rate[i] = -gamma[i] * (Y_r[0, i] * s[0] + Y_r[1, i] * s[1])
    if measured:
        S = paper_kernel(v, a)
        e0 = _row_dot(S, 0, est) - tau[0]
        e1 = _row_dot(S, 1, est) - tau[1]
        for i in range(n):
            rate[i] -= 2.0 * xi[i] * (S[0, i] * e0 + S[1, i] * e1)
    out = np.empty(n)
    for i in range(n):
        out[i] = est[i] + dt * rate[i]
    return out


@kernel
def project(theta, lo, hi) -> np.ndarray:
    """theta clipped to [lo, hi] elementwise (a NaN stays NaN: comparisons only)."""
    out = theta.copy()
    for i in range(out.shape[0]):
        if out[i] < lo[i]:
            out[i] = lo[i]
        if out[i] > hi[i]:
            out[i] = hi[i]
    return out


@kernel
def project_in_gain_metric(theta, P, lo, hi) -> np.ndarray:
    """theta moved onto the box [lo, hi] along the gain P's metric, then clipped.

    For each bound theta violates (the worst first, at most once each), the
    step theta -= P[:, i] (theta_i - bound_i) / P_ii: the point of the bound's
    face nearest in the norm of P^-1, the least-squares information, so that
    the other estimates move as the data correlate them with theta_i (a plain
    clip of theta_i leaves them where the unclipped theta_i put them). The
    final clip keeps the box exact where several bounds interact.
    """
    out = theta.copy()
    n = out.shape[0]
    done = np.zeros(n, dtype=np.bool_)
    for _ in range(n):
        worst, excess = -1, 0.0
        for i in range(n):
            over = max(lo[i] - out[i], out[i] - hi[i])
            if not done[i] and over > excess and P[i, i] > 0.0:
                worst, excess = i, over
        if worst < 0:
            break
        bound = lo[worst] if out[worst] < lo[worst] else hi[worst]
        step = (out[worst] - bound) / P[worst, worst]
        for j in range(n):
            out[j] -= P[j, worst] * step
        done[worst] = True
    return project(out, lo, hi)


#: The change detector of the base law (``restart_on_change``;
#: docs/equations.md#restart-on-a-detected-change): time constants (s) of the
#: short and the long mean of the squared prediction error, the ratio between
#: them that counts as a change, the relative error below which nothing counts
#: (a fraction of the torque's rms), and the time after a (re)start during
#: which the detector only learns the error's level (the estimates converge).
CHANGE_SHORT = 0.01
CHANGE_LONG = 0.5
CHANGE_RATIO = 100.0
CHANGE_FLOOR = 1e-3
CHANGE_HOLD = 0.5


@kernel
def changed(monitor, e0: float, e1: float, tau, dt: float) -> bool:
    """Update the change detector ``monitor`` (5,) in place; True: a change now.

    monitor = [short mean of |e|^2, long mean of |e|^2, long mean of |tau|^2
    (N^2 m^2), time since the last (re)start (s), restarts so far]; e the a
    priori prediction error (N m), tau the sample's torque (N m). The long
    mean (the error's usual level) learns from every sample during the
    CHANGE_HOLD s after a (re)start, then only from samples below
    CHANGE_RATIO x itself, so that a jump cannot raise it. A change is a short
    mean above CHANGE_RATIO x the long one plus (CHANGE_FLOOR x the torque's
    rms)^2, after the hold; the long mean then restarts from the short one.
    """
    eps = e0 * e0 + e1 * e1
    short, long_ = min(1.0, dt / CHANGE_SHORT), min(1.0, dt / CHANGE_LONG)
    learning = monitor[3] < CHANGE_HOLD
    monitor[0] += short * (eps - monitor[0])
    if learning or eps <= CHANGE_RATIO * monitor[1]:
        monitor[1] += long_ * (eps - monitor[1])
    monitor[2] += long_ * (tau[0] * tau[0] + tau[1] * tau[1] - monitor[2])
    monitor[3] += dt
    floor = CHANGE_FLOOR * CHANGE_FLOOR * monitor[2]
    if not learning and monitor[0] > CHANGE_RATIO * monitor[1] + floor:
        monitor[1] = monitor[0]
        monitor[3] = 0.0
        monitor[4] += 1.0
        return True
    return False


@kernel
def _rls_step(theta, gain, Y, e0: float, e1: float, w: float, forgetting: float,
              trace0: float) -> np.ndarray:  # fmt: skip
    """The discrete RLS step with measurement weight w = 2 xi dt: adds the gain
    times the error (e0, e1) to ``theta`` in place, returns the new gain P."""
    # The exact discretisation of P' = -2 xi P Y^T Y P, unconditionally stable
    # whatever |Y|^2 dt (unlike the explicit gradient step).
    n = theta.shape[0]
    shift = 1.0 / w
    PYt = np.empty((n, 2))
    for i in range(n):
        PYt[i, 0] = _row_dot(gain, i, Y[0])
        PYt[i, 1] = _row_dot(gain, i, Y[1])
    m00 = m01 = m10 = m11 = 0.0
    for j in range(n):
        m00 += Y[0, j] * PYt[j, 0]
        m01 += Y[0, j] * PYt[j, 1]
        m10 += Y[1, j] * PYt[j, 0]
        m11 += Y[1, j] * PYt[j, 1]
    m00 += shift
    m11 += shift
    det = m00 * m11 - m01 * m10
    i00, i01, i10, i11 = m11 / det, -m01 / det, -m10 / det, m00 / det
    K = np.empty((n, 2))
    for i in range(n):
        K[i, 0] = PYt[i, 0] * i00 + PYt[i, 1] * i10
        K[i, 1] = PYt[i, 0] * i01 + PYt[i, 1] * i11
        theta[i] += K[i, 0] * e0 + K[i, 1] * e1
    P = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            P[i, j] = gain[i, j] - (K[i, 0] * PYt[j, 0] + K[i, 1] * PYt[j, 1])
    trace = 0.0
    for i in range(n):
        trace += P[i, i]
        for j in range(i):
            sym = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = sym
            P[j, i] = sym
    # Bounded-gain forgetting (Slotine & Li 1991, §8.7): forget only while the
    # gain is below its initial size, so that directions the trajectory does
    # not excite cannot wind P up (docs/equations.md#bounded-gain-forgetting).
    if forgetting < 1.0 and trace < trace0:
        for i in range(n):
            for j in range(n):
                P[i, j] /= forgetting
    return P


@kernel
def _prediction(state, q, v, measured: bool, sample, law, dt: float):
    """(Y (2, 5), tau (2,)) of the prediction error at this sample: the sample's
    Y(q, q', q'') and tau, or, ``filtered``, the filter stepped (or started, when
    not ``measured``, at the measured q, v) and its W and tau_f."""
    sign, gravity, bandwidth = law[_SIGN], law[_GRAVITY], law[_BANDWIDTH]
    if law[_FILTERED] != 0.0:
        if measured:
            filter_step(state, sign, gravity, sample[0], sample[1], sample[3], bandwidth, dt)
        else:
            filter_start(state, sign, gravity, q, v, bandwidth, dt)
        return state[:, 0:5].copy(), state[:, 5].copy()
    return slotine_li_kernel(sign, gravity, sample[0], sample[1], sample[1],
                             sample[2]), sample[3]  # fmt: skip


@kernel
def base_update(est, gain, Y_r, s, dt: float, q, v, measured: bool, sample, law, state,
                monitor):  # fmt: skip
    """One period of the composite base-parameter law (module docstring), compiled.

    q, v (2,) the measured state; ``sample`` = (q, q', q'', tau) of the
    prediction sample, used if ``measured``; ``law`` the (44,) array of
    ``base_law_constants``; ``state`` (2, 11) the prediction
    filter's and ``monitor`` (5,) the change detector's, both updated in place.

    Returns (theta^ (5,), gain (5, 5)): the tracking step -dt Gamma Y_r^T s, the
    prediction-error step when ``measured`` (gradient, or the discrete RLS
    with weight 2 xi dt and bounded forgetting) on Y(q, q', q'') and tau, or,
    with the ``filtered`` prediction, on the filtered W and tau_f; a detected
    change (``restart_on_change``) instead restarts the gain at Gamma and the
    filter at this sample; then the projection onto [lo, hi] (in the gain's
    metric when ``filtered``).
    """
    xi, rls, forgetting, trace0 = law[_XI], law[_RLS] != 0.0, law[_FORGETTING], law[_TRACE0]
    filtered, restart = law[_FILTERED] != 0.0, law[_RESTART] != 0.0
    lo, hi = law[_LO:_HI], law[_HI:_GAIN0]
    n = est.shape[0]
    ys = np.empty(n)
    for j in range(n):
        ys[j] = Y_r[0, j] * s[0] + Y_r[1, j] * s[1]
    theta = np.empty(n)
    for i in range(n):
        theta[i] = est[i] - dt * _row_dot(gain, i, ys)
    P = gain
    if xi > 0.0 and (measured or filtered):
        Y, tau = _prediction(state, q, v, measured, sample, law, dt)
        if measured:
            e0 = tau[0] - _row_dot(Y, 0, est)  # a priori error: explicit Euler
            e1 = tau[1] - _row_dot(Y, 1, est)
            if restart and changed(monitor, e0, e1, tau, dt):
                P = law[_GAIN0:].copy().reshape((5, 5))
                if filtered:
                    filter_start(state, law[_SIGN], law[_GRAVITY], q, v, law[_BANDWIDTH], dt)
            elif rls:
                P = _rls_step(theta, gain, Y, e0, e1, 2.0 * xi * dt, forgetting, trace0)
            else:
                ye = np.empty(n)
                for j in range(n):
                    ye[j] = Y[0, j] * e0 + Y[1, j] * e1
                for i in range(n):
                    theta[i] += dt * 2.0 * xi * _row_dot(gain, i, ye)
    if filtered:
        return project_in_gain_metric(theta, P, lo, hi), P
    return project(theta, lo, hi), P


# One control period in one compiled call: eq. (9)-(11), then the update. Each
# composes the kernels above and control's, in the order a loop calling them one
# by one would use (tests/test_simulation_speedups.py compares the two paths).


@kernel
def _command(Y_r, est, rows, ctrl, out) -> None:
    """out[0] = Y_r est - K w(s) (eq. 11, N m), out[1] = s (rad/s) from ``rows``."""
    ff = np.empty(2)
    ff[0] = _row_dot(Y_r, 0, est)
    ff[1] = _row_dot(Y_r, 1, est)
    tau = torque_one(ff, rows[2], ctrl[1], ctrl[2], int(ctrl[3, 0]))
    out[0, 0], out[0, 1] = tau[0], tau[1]
    out[1, 0], out[1, 1] = rows[2, 0], rows[2, 1]


@kernel
def base_control_step(q, v, des, ctrl, est, gain, dt: float, measured: bool, sample, law,
                      state, monitor, out):  # fmt: skip
    """Base law: command into ``out`` (2, 2), returns the updated (theta^, gain).

    ``ctrl`` = ``SlidingModeController.kernel_constants``, ``law`` the (44,)
    array of ``base_law_constants``, ``state`` and ``monitor`` the law's
    prediction filter and change detector (updated in place).
    """
    rows = sliding_rows(q, v, des[0], des[1], des[2], ctrl[0])
    Y_r = slotine_li_kernel(law[_SIGN], law[_GRAVITY], q, v, rows[3], rows[4])
    _command(Y_r, est, rows, ctrl, out)
    return base_update(est, gain, Y_r, rows[2], dt, q, v, measured, sample, law, state, monitor)


@kernel
def paper_control_step(q, v, des, ctrl, est, gains, dt: float, measured: bool, sample, out):
    """Paper law, eq. (18): command into ``out`` (2, 2), returns the updated P^."""
    rows = sliding_rows(q, v, des[0], des[1], des[2], ctrl[0])
    Y_r = paper_kernel(rows[3], rows[4])
    _command(Y_r, est, rows, ctrl, out)
    return paper_update(est, gains, Y_r, rows[2], dt, measured, sample)


@kernel
def fixed_control_step(q, v, des, ctrl, est, geometry, out) -> None:
    """Fixed estimates: the command into ``out`` (2, 2); geometry = (elbow sign,
    gravity angle)."""
    rows = sliding_rows(q, v, des[0], des[1], des[2], ctrl[0])
    Y_r = slotine_li_kernel(geometry[0], geometry[1], q, v, rows[3], rows[4])
    _command(Y_r, est, rows, ctrl, out)
