"""A closed-loop run replayed step by step from the equations, not from a stored run.

``simulate`` composes compiled kernels (desired motion, sliding variables,
regressor, switching term, adaptation step, RK4) in one call per period. The
tests here take a short run's record and recompute every step from what the
documentation says happens in a period (docs/control.md "The loop"), with
references that are not those kernels:

* desired motion: q_d = (A / 2)(1 - cos w t) and its derivatives, typed here;
* eq. 9-11: s = q~' + Lambda q~, q_r' = q_d' - Lambda q~, q_r'' = q_d'' - Lambda q~',
  tau = feed-forward - K sat(s / phi);
* feed-forward with the true parameters ("none" law): H q_r'' + C q_r' + G from
  Pinocchio (crba, computeCoriolisMatrix, computeGeneralizedGravity); with
  estimates: Y_r theta^ (``dynamics.slotine_li_regressor``, checked against
  Pinocchio in tests/test_dynamics.py) or S(q_r', q_r'') P^ with S typed here;
* adaptation: textbook recursive least squares with bounded forgetting and the
  box projection, or eq. 18, on the prediction sample of the period, whose
  acceleration is Pinocchio's ABA at the applied torque of the period before;
* plant: the state after a period is SciPy's DOP853 solution of
  x' = (q', ABA(q, q', tau)) with the period's torque held.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import biarticular
from biarticular import dynamics
from biarticular.scenario import Scenario
from biarticular.simulation import simulate

PHI = [2.0, 2.0]  # rad/s, above the discrete bound K lambda_max(H^-1) dt / 2 = 1.35 at 1 kHz


def _run(**kw):
    sc = Scenario(distribution="none", duration=0.25, control_rate=1000.0, switching="sat",
                  phi=PHI, **kw)  # fmt: skip
    return sc, simulate(sc, progress=False)


def _pin_terms(arm, q, v):
    H = np.array(pin.crba(arm.model, arm.data, q))
    H = np.triu(H) + np.triu(H, 1).T
    C = np.array(pin.computeCoriolisMatrix(arm.model, arm.data, q, v))
    G = np.array(pin.computeGeneralizedGravity(arm.model, arm.data, q))
    return H, C, G


def _desired(sc, t):
    A, w = np.asarray(sc.amplitude), sc.w
    return (0.5 * A * (1 - math.cos(w * t)), 0.5 * A * w * math.sin(w * t),
            0.5 * A * w**2 * math.cos(w * t))  # fmt: skip


def _references(sc, r, k):
    """q_d, v_d, s, q_r', q_r'' at sample k from the record's measured state."""
    q_d, v_d, a_d = _desired(sc, r.t[k])
    lam = np.asarray(sc.Lambda)
    e, de = r.q[k] - q_d, r.v[k] - v_d
    return q_d, v_d, de + lam * e, v_d - lam * e, a_d - lam * de


def _check_plant(arm, r, k):
    def rhs(_t, x):
        return np.concatenate([x[2:], pin.aba(arm.model, arm.data, x[:2], x[2:], r.tau[k])])

    x0 = np.concatenate([r.q[k], r.v[k]])
    dt = r.t[1] - r.t[0]
    sol = solve_ivp(rhs, (0.0, dt), x0, method="DOP853", rtol=1e-12, atol=1e-13)
    # RK4's local error over one 1 ms period is below 1e-11 on these runs
    np.testing.assert_allclose(np.concatenate([r.q[k + 1], r.v[k + 1]]), sol.y[:, -1],
                               rtol=0, atol=1e-10)  # fmt: skip


def _check_commands(sc, r, k, feedforward):
    q_d, v_d, s, _, _ = _references(sc, r, k)
    np.testing.assert_allclose(r.q_des[k], q_d, rtol=0, atol=1e-13)
    np.testing.assert_allclose(r.v_des[k], v_d, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.s[k], s, rtol=0, atol=1e-11)
    want = feedforward - np.asarray(sc.K) * np.clip(s / np.asarray(PHI), -1.0, 1.0)
    np.testing.assert_allclose(r.tau_cmd[k], want, rtol=1e-10, atol=1e-10)
    np.testing.assert_array_equal(r.tau[k], r.tau_cmd[k])  # ideal joint actuators


def test_fixed_true_parameters_run_is_eq_9_11_with_pinocchio_and_dop853():
    sc, r = _run(adaptation="none", initial_estimates=1.0)
    arm = biarticular.load_arm()
    assert len(r.t) == 251
    for k in range(len(r.t)):
        _, _, _, v_r, a_r = _references(sc, r, k)
        H, C, G = _pin_terms(arm, r.q[k], r.v[k])
        _check_commands(sc, r, k, H @ a_r + C @ v_r + G)
        if k + 1 < len(r.t):
            _check_plant(arm, r, k)
    assert np.abs(r.q - r.q_des).max() < 0.05  # and it tracks (rad)


@pytest.mark.parametrize("forgetting", [1.0, 0.99])
def test_base_law_run_is_textbook_rls_step_by_step(forgetting):
    sc, r = _run(adaptation="base", forgetting=forgetting, gamma=10.0, xi=100.0, rls=True,
                 theta_bounds=[0.0, 10.0], initial_estimates=0.8)  # fmt: skip
    arm = biarticular.load_arm()
    p = arm.params
    theta = dynamics.base_parameters(p)
    lo, hi = 0.0 * theta, 10.0 * theta
    np.testing.assert_allclose(r.estimates[0], 0.8 * theta, rtol=1e-15)
    P = np.diag(np.full(5, 10.0))
    trace0, w = 50.0, 2 * 100.0 * 1e-3  # trace Gamma, measurement weight 2 xi dt
    dt = 1e-3
    for k in range(len(r.t) - 1):
        _, _, s, v_r, a_r = _references(sc, r, k)
        est = r.estimates[k]
        Y_r = dynamics.slotine_li_regressor(p, r.q[k], r.v[k], v_r, a_r)
        _check_commands(sc, r, k, Y_r @ est)
        new = est - dt * P @ Y_r.T @ s
        if k >= 1:  # the sample of the period before: its torque and ABA's acceleration
            tau = r.tau[k - 1]
            a = np.array(pin.aba(arm.model, arm.data, r.q[k], r.v[k], tau))
            Y = dynamics.base_regressor(p, r.q[k], r.v[k], a)
            gain = P @ Y.T @ np.linalg.inv(Y @ P @ Y.T + np.eye(2) / w)
            new = new + gain @ (tau - Y @ est)
            P = P - gain @ Y @ P
            P = 0.5 * (P + P.T)
            if forgetting < 1.0 and np.trace(P) < trace0:
                P = P / forgetting
        new = np.clip(new, lo, hi)
        np.testing.assert_allclose(r.estimates[k + 1], new, rtol=1e-9, atol=1e-12)
        _check_plant(arm, r, k)
    # the estimates moved towards theta
    assert np.abs(r.estimates[-1] / theta - 1).max() < 0.2


def test_paper_law_run_is_eq_18_step_by_step():
    gamma, xi = 0.0015, 0.001
    sc, r = _run(adaptation="paper", gamma=gamma, xi=xi, initial_estimates=0.8)
    arm = biarticular.load_arm()

    def S(v, a):  # eq. 13
        return np.array([[a[0], a[1], 0, 0, v[0], v[1], 0, 0, 1, 0],
                         [0, 0, a[0], a[1], 0, 0, v[0], v[1], 0, 1]])  # fmt: skip

    # 0.8 x the paper's P at rest in q = 0: H and G entries from Pinocchio, C = 0
    H0, _, G0 = _pin_terms(arm, np.zeros(2), np.zeros(2))
    P0 = np.concatenate([H0.ravel(), np.zeros(4), G0])
    np.testing.assert_allclose(r.estimates[0], 0.8 * P0, rtol=1e-12, atol=1e-15)
    dt = 1e-3
    for k in range(len(r.t) - 1):
        _, _, s, v_r, a_r = _references(sc, r, k)
        est = r.estimates[k]
        _check_commands(sc, r, k, S(v_r, a_r) @ est)
        rate = -gamma * S(v_r, a_r).T @ s
        if k >= 1:
            tau = r.tau[k - 1]
            a = np.array(pin.aba(arm.model, arm.data, r.q[k], r.v[k], tau))
            rate -= 2 * xi * S(r.v[k], a).T @ (S(r.v[k], a) @ est - tau)
        np.testing.assert_allclose(r.estimates[k + 1], est + dt * rate, rtol=1e-10, atol=1e-13)
        _check_plant(arm, r, k)
