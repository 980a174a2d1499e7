"""The tracking law, eq. 9-11, and the bend-stretch motion, against formulas typed here.

The control loop runs compiled single-state kernels (``control.sliding_rows``,
``control.torque_one``, ``trajectory.bend_stretch_rows``) next to the public
methods they mirror; elsewhere the two are compared with each other. Here both
are compared with the equations themselves (docs/control.md), written out in
this file:

    q~ = q - q_d,  s = q~' + Lambda q~,  q_r' = q_d' - Lambda q~,  q_r'' = q_d'' - Lambda q~'
    tau = feed-forward - K w(s),  w = sgn(s) | sat(s / phi) | s / phi            (eq. 9-11)
    q_d(t) = q_0 + (A / 2)(1 - cos w t)                                          (bend-stretch)

and the trajectory's derivatives against central finite differences of its
position (and the exact ones written here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biarticular.control import SWITCHING, SlidingModeController, sliding_rows, torque_one
from biarticular.trajectory import BendStretch, bend_stretch_rows

LAM = np.array([7.0, 13.0])  # 1/s
K = np.array([20.0, 8.0])  # N m
PHI = np.array([0.4, 0.25])  # rad/s


def _eq_9_10(q, v, q_d, v_d, a_d, lam):
    e, de = q - q_d, v - v_d
    return e, de, de + lam * e, v_d - lam * e, a_d - lam * de


def _w(s, switching):
    if switching == "sgn":
        return np.sign(s)
    if switching == "sat":
        return np.clip(s / PHI, -1.0, 1.0)
    return s / PHI


def test_sliding_rows_and_sliding_are_eq_9_10():
    rng = np.random.default_rng(0)
    ctrl = SlidingModeController(Lambda=LAM, K=K, switching="sat", phi=PHI)
    for _ in range(200):
        q, v, q_d, v_d, a_d = rng.uniform(-3, 3, (5, 2))
        want = _eq_9_10(q, v, q_d, v_d, a_d, LAM)
        rows = sliding_rows(q, v, q_d, v_d, a_d, LAM)
        sv = ctrl.sliding(q, v, q_d, v_d, a_d)
        for got in (rows, (sv.q_err, sv.v_err, sv.s, sv.v_r, sv.a_r)):
            np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-15, atol=1e-15)
        # s = q' - q_r', as the control module states
        np.testing.assert_allclose(rows[2], v - rows[3], rtol=0, atol=1e-14)


@pytest.mark.parametrize("switching", SWITCHING)
def test_torque_one_and_torque_are_eq_11(switching):
    rng = np.random.default_rng(1)
    ctrl = SlidingModeController(Lambda=LAM, K=K, switching=switching,
                                 phi=None if switching == "sgn" else PHI)  # fmt: skip
    # the kernel's arguments as documented: (2,) K and phi (unused by sgn), mode = index
    k, mode = K, SWITCHING.index(switching)
    phi = PHI if switching != "sgn" else np.full(2, np.nan)
    # inside and outside the boundary layer, both signs, and s = 0 exactly
    s_values = np.concatenate([rng.uniform(-2, 2, (100, 2)), [[0.0, 0.0], [0.1, -0.1]]])
    for s in s_values:
        ff = rng.uniform(-10, 10, 2)
        want = ff - K * _w(s, switching)
        np.testing.assert_allclose(torque_one(ff, s, k, phi, mode), want, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(ctrl.torque(ff, s), want, rtol=1e-15, atol=1e-15)


def test_saturation_is_plus_minus_k_outside_the_layer():
    k, phi, mode = K, PHI, SWITCHING.index("sat")
    ff = np.zeros(2)
    np.testing.assert_array_equal(torque_one(ff, np.array([5.0, -5.0]), k, phi, mode), [-20.0, 8.0])
    np.testing.assert_array_equal(torque_one(ff, np.array([-5.0, 5.0]), k, phi, mode), [20.0, -8.0])
    # half-way into the layer: half the gain
    np.testing.assert_allclose(torque_one(ff, 0.5 * PHI, k, phi, mode), -0.5 * K, rtol=1e-15)


# ------------------------------------------------------------------ bend-stretch


def _bend_stretch(t, q0, A, w):
    """q_d, q_d', q_d'' written out for scalar t, (2,) q0 and A."""
    return (q0 + 0.5 * A * (1 - math.cos(w * t)), 0.5 * A * w * math.sin(w * t),
            0.5 * A * w**2 * math.cos(w * t))  # fmt: skip


def test_bend_stretch_every_path_is_the_formula():
    q0, A, w = np.array([0.1, 0.3]), np.array([math.pi / 2, 1.2]), 2 * math.pi * 0.8
    traj = BendStretch(amplitude=A, w=w, offset=q0)
    for t in np.linspace(0.0, 3.0, 61):
        want = _bend_stretch(t, q0, A, w)
        rows = bend_stretch_rows(float(t), w, q0, A)
        sample = traj.sample(t)
        called = traj(t)
        for got in (rows, sample, (called.q, called.v, called.a)):
            np.testing.assert_allclose(np.asarray(got), np.asarray(want), rtol=1e-14, atol=1e-14)


def test_bend_stretch_derivatives_are_finite_differences_of_the_position():
    """Central differences of q_d (and of q_d') at step 1e-5 s, O(h^2) accurate."""
    traj = BendStretch(amplitude=[math.pi / 2, 0.7], w=2 * math.pi, offset=[0.2, -0.1])
    h = 1e-5
    for t in np.linspace(0.05, 1.95, 39):
        q_minus = bend_stretch_rows(t - h, traj.w, traj.offset, traj.amplitude)
        q_plus = bend_stretch_rows(t + h, traj.w, traj.offset, traj.amplitude)
        rows = bend_stretch_rows(t, traj.w, traj.offset, traj.amplitude)
        np.testing.assert_allclose(rows[1], (q_plus[0] - q_minus[0]) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(rows[2], (q_plus[1] - q_minus[1]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(rows[2], (q_plus[0] - 2 * rows[0] + q_minus[0]) / h**2,
                                   atol=5e-4)  # fmt: skip
        _, v, a = traj.sample(t)
        qm, qp = traj.sample(t - h)[0], traj.sample(t + h)[0]
        np.testing.assert_allclose(v, (qp - qm) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(a, (traj.sample(t + h)[1] - traj.sample(t - h)[1]) / (2 * h),
                                   atol=1e-6)  # fmt: skip
    # 0 -> A -> 0 over one period, starting and turning at rest
    np.testing.assert_allclose(traj.sample(0.0)[0], [0.2, -0.1], atol=0)
    np.testing.assert_allclose(traj.sample(0.5)[0], [0.2 + math.pi / 2, 0.6], atol=1e-15)
    np.testing.assert_allclose(traj.sample(0.5)[1], 0.0, atol=1e-14)
    np.testing.assert_allclose(traj.sample(1.0)[0], [0.2, -0.1], atol=1e-15)
