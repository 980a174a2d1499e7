"""Adaptation laws through their public ``update``, against textbook formulas and Pinocchio.

References, none of them the library's kernels:

* bounded-gain forgetting (docs/control.md "Adaptation laws"): with a sample
  that excites only some directions, the RLS gain must stay bounded by its
  initial size trace(Gamma) and stay symmetric positive definite, however
  long it runs; plain forgetting would grow it like forgetting^-k;
* recursive least squares as in a textbook (Ljung; Slotine & Li 1991 §8.7),
  written here in numpy: K = P Y^T (Y P Y^T + W^-1)^-1, theta += K e,
  P -= K Y P, then P / lambda while trace P < trace Gamma, with measurement
  weight W = 2 xi dt I;
* the gradient law theta^' = -Gamma (Y_r^T s + 2 xi Y^T (Y theta^ - tau)) and
  the paper's eq. 18 over the ten entries with S(q', q'') typed here;
* the Slotine-Li regressor Y_r with Y_r theta = H q_r'' + C q_r' + G from
  Pinocchio (crba, computeCoriolisMatrix, computeGeneralizedGravity) on arms
  with a flipped elbow axis and a non-zero gravity angle too;
* convergence: with exciting exact samples (tau from ``pinocchio.rnea``) the
  estimate converges to the base parameters computed from Table 1 of the paper.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import biarticular
from biarticular import dynamics
from biarticular.adaptation import (
    BaseAdaptation,
    PaperAdaptation,
    PredictionSample,
    slotine_li_row,
)

DT = 1e-3  # s, the control period used throughout


def _table_1_theta(g: float = 9.81) -> np.ndarray:
    """Base parameters from Table 1 of the paper, typed here (docs/dynamics.md)."""
    m1, m2, c1, c2, d1, I1, I2 = 1.98, 1.18, 0.1626, 0.1230, 0.2817, 0.011, 0.006
    J1, J2 = m1 * c1**2 + I1, m2 * c2**2 + I2
    return np.array([J1 + J2 + m2 * d1**2, m2 * d1 * c2, J2, g * (m1 * c1 + m2 * d1), g * m2 * c2])


def _pin_terms(arm, q, v):
    model, data = arm.model, arm.data
    H = np.array(pin.crba(model, data, q))
    H = np.triu(H) + np.triu(H, 1).T
    C = np.array(pin.computeCoriolisMatrix(model, data, q, v))
    G = np.array(pin.computeGeneralizedGravity(model, data, q))
    return H, C, G


def _flipped_elbow_arm(tmp_path: Path):
    text = biarticular.default_urdf().read_text()
    head, sep, tail = text.partition('<joint name="elbow"')
    path = tmp_path / "flipped_elbow.urdf"
    path.write_text(head + sep + tail.replace('<axis xyz="0 -1 0"/>', '<axis xyz="0 1 0"/>', 1))
    return biarticular.load_arm(path)


@pytest.fixture(scope="module")
def arm():
    return biarticular.load_arm()


def test_table_1_base_parameters(arm):
    np.testing.assert_allclose(dynamics.base_parameters(arm.params), _table_1_theta(), rtol=1e-14)


# ------------------------------------------------------------ bounded-gain forgetting


@pytest.mark.parametrize("forgetting", [0.99, 0.999])
def test_forgetting_gain_stays_bounded_without_excitation(arm, forgetting):
    """A constant posture at rest excites only the gravity columns of Y: 3000 steps
    of forgetting must not wind the gain up (bound: trace Gamma, plus at most one
    division by the forgetting factor past it), and it stays symmetric positive
    definite. Without the bound the trace grows like forgetting^-k (1e13 for 0.99)."""
    gamma = np.full(5, 1.0)
    trace0 = 5.0
    theta = _table_1_theta()
    law = BaseAdaptation(arm.params, 0.8 * theta, gamma=gamma, xi=100.0, rls=True,
                         forgetting=forgetting)  # fmt: skip
    q, zero = np.array([0.4, 0.3]), np.zeros(2)
    _, _, G = _pin_terms(arm, q, zero)
    sample = PredictionSample(q, zero, zero, G)  # at rest: tau = G(q)
    worst = 0.0
    for _ in range(3000):
        law.update(DT, q, zero, zero, zero, zero, sample)
        worst = max(worst, float(np.trace(law.gain)))
        assert np.all(np.isfinite(law.gain))
    assert worst <= trace0 / forgetting * (1 + 1e-12)
    np.testing.assert_allclose(law.gain, law.gain.T, rtol=0, atol=1e-15)
    assert np.linalg.eigvalsh(law.gain).min() > 0.0
    # and the directions the sample does excite are being learnt: the prediction
    # error of the gravity torque at this posture (0.2 G at the start) shrinks
    Y = dynamics.base_regressor(arm.params, q, zero, zero)
    assert np.abs(Y @ law.estimate - G).max() < 1e-2 * np.abs(0.2 * G).max()


def test_forgetting_keeps_the_gain_alive_under_excitation(arm):
    """Bounded forgetting does forget: under rich excitation plain RLS shrinks the
    gain like 1 / k (trace 0.013 after 2000 samples here), forgetting 0.99 holds it
    where forgetting balances learning (trace 0.26), and tracks theta far better."""
    rng = np.random.default_rng(0)
    theta = _table_1_theta()
    laws = {f: BaseAdaptation(arm.params, 0.8 * theta, gamma=np.full(5, 1.0), xi=100.0, rls=True,
                              forgetting=f) for f in (1.0, 0.99)}  # fmt: skip
    for _ in range(2000):
        q, v, a = rng.uniform(-2, 2, (3, 2))
        tau = np.array(pin.rnea(arm.model, arm.data, q, v, a))
        for law in laws.values():
            law.update(DT, q, v, v, a, np.zeros(2), PredictionSample(q, v, a, tau))
    assert np.trace(laws[1.0].gain) < 0.05
    assert 0.1 < np.trace(laws[0.99].gain) <= 5.0
    for law in laws.values():
        assert np.linalg.eigvalsh(law.gain).min() > 0.0
    np.testing.assert_allclose(laws[1.0].estimate, theta, rtol=1e-2)
    np.testing.assert_allclose(laws[0.99].estimate, theta, rtol=1e-8)


@pytest.mark.parametrize(("forgetting", "rtol"), [(1.0, 1e-3), (0.99, 1e-8)])
def test_exciting_samples_converge_to_the_true_base_parameters(arm, forgetting, rtol):
    """Exact samples (Pinocchio's rnea) at random states: theta^ -> theta of Table 1;
    plain RLS forgets its prior like 1 / k, forgetting exponentially."""
    rng = np.random.default_rng(1)
    theta = _table_1_theta()
    law = BaseAdaptation(arm.params, 0.5 * theta, gamma=np.full(5, 10.0), xi=100.0, rls=True,
                         forgetting=forgetting)  # fmt: skip
    for _ in range(3000):
        q = rng.uniform(arm.q_min, arm.q_max)
        v, a = rng.uniform(-5, 5, 2), rng.uniform(-20, 20, 2)
        tau = np.array(pin.rnea(arm.model, arm.data, q, v, a))
        law.update(DT, q, v, v, a, np.zeros(2), PredictionSample(q, v, a, tau))
    np.testing.assert_allclose(law.estimate, theta, rtol=rtol)


# ------------------------------------------------------------ textbook RLS / gradient


def _textbook_rls(theta, P, Y, tau, w, forgetting, trace0):
    """One RLS step, a priori error, measurement weight w; bounded forgetting."""
    e = tau - Y @ theta
    K = P @ Y.T @ np.linalg.inv(Y @ P @ Y.T + np.eye(2) / w)
    theta = theta + K @ e
    P = P - K @ Y @ P
    P = 0.5 * (P + P.T)
    if forgetting < 1.0 and np.trace(P) < trace0:
        P = P / forgetting
    return theta, P


@pytest.mark.parametrize("forgetting", [1.0, 0.95])
def test_rls_steps_equal_textbook_recursive_least_squares(arm, forgetting):
    """Step by step, with the tracking term on: theta+ = theta - dt P Y_r^T s + K e."""
    rng = np.random.default_rng(2)
    p = arm.params
    gamma = np.array([0.5, 0.2, 0.1, 20.0, 5.0])
    xi = 3.0
    theta_hat = _table_1_theta() * rng.uniform(0.5, 1.5, 5)
    law = BaseAdaptation(p, theta_hat, gamma=gamma, xi=xi, rls=True, forgetting=forgetting)
    P = np.diag(gamma)
    for k in range(300):
        q, v, vr, ar, s, a = rng.uniform(-2, 2, (6, 2))
        if k % 3 == 0:  # a poorly exciting sample now and then: forgetting switches on and off
            v, a = np.zeros(2), np.zeros(2)
        tau = np.array(pin.rnea(arm.model, arm.data, q, v, a)) + rng.normal(0, 0.1, 2)
        Y = dynamics.base_regressor(p, q, v, a)
        Y_r = dynamics.slotine_li_regressor(p, q, v, vr, ar)
        law.update(DT, q, v, vr, ar, s, PredictionSample(q, v, a, tau))
        tracked = theta_hat - DT * P @ Y_r.T @ s
        updated, P = _textbook_rls(theta_hat, P, Y, tau, 2 * xi * DT, forgetting, gamma.sum())
        theta_hat = tracked + (updated - theta_hat)
        np.testing.assert_allclose(law.estimate, theta_hat, rtol=1e-10, atol=1e-13)
        np.testing.assert_allclose(law.gain, P, rtol=1e-10, atol=1e-14)


def test_gradient_step_equals_the_composite_law(arm):
    """theta+ = theta - dt Gamma (Y_r^T s + 2 xi Y^T (Y theta - tau)), Gamma constant."""
    rng = np.random.default_rng(3)
    p = arm.params
    gamma = np.array([0.5, 0.2, 0.1, 20.0, 5.0])
    xi = 0.7
    theta_hat = _table_1_theta() * 0.7
    law = BaseAdaptation(p, theta_hat, gamma=gamma, xi=xi)
    for _ in range(50):
        q, v, vr, ar, s, a = rng.uniform(-2, 2, (6, 2))
        tau = np.array(pin.rnea(arm.model, arm.data, q, v, a))
        H, C, G = _pin_terms(arm, q, v)
        # the regressors, checked here through their products with theta against Pinocchio
        Y = dynamics.base_regressor(p, q, v, a)
        Y_r = dynamics.slotine_li_regressor(p, q, v, vr, ar)
        np.testing.assert_allclose(Y @ _table_1_theta(), tau, atol=1e-10)
        np.testing.assert_allclose(Y_r @ _table_1_theta(), H @ ar + C @ vr + G, atol=1e-10)
        law.update(DT, q, v, vr, ar, s, PredictionSample(q, v, a, tau))
        theta_hat = theta_hat - DT * gamma * (Y_r.T @ s + 2 * xi * Y.T @ (Y @ theta_hat - tau))
        np.testing.assert_allclose(law.estimate, theta_hat, rtol=1e-12, atol=1e-14)
    # without a sample only the tracking term acts
    q, v, vr, ar, s = rng.uniform(-2, 2, (5, 2))
    Y_r = dynamics.slotine_li_regressor(p, q, v, vr, ar)
    before = law.estimate.copy()
    law.update(DT, q, v, vr, ar, s, None)
    np.testing.assert_allclose(law.estimate, before - DT * gamma * (Y_r.T @ s), rtol=1e-13)


def test_projection_clips_each_parameter_to_its_box(arm):
    theta = _table_1_theta()
    lo, hi = 0.9 * theta, 1.1 * theta
    law = BaseAdaptation(arm.params, theta, gamma=np.full(5, 1e3), xi=0.0, lower=lo, upper=hi)
    q, v, vr, ar = np.array([0.3, 0.8]), np.ones(2), np.ones(2), np.full(2, 10.0)
    s = np.array([3.0, -2.0])
    Y_r = dynamics.slotine_li_regressor(arm.params, q, v, vr, ar)
    law.update(DT, q, v, vr, ar, s, None)
    np.testing.assert_allclose(law.estimate, np.clip(theta - DT * 1e3 * (Y_r.T @ s), lo, hi),
                               rtol=1e-14)  # fmt: skip


def test_paper_law_step_is_eq_18_with_S_typed_here(arm):
    """P^+ = P^ + dt (-Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau)), Y_r = S(q_r', q_r'')."""
    rng = np.random.default_rng(4)

    def S(v, a):  # eq. 13
        return np.array([[a[0], a[1], 0, 0, v[0], v[1], 0, 0, 1, 0],
                         [0, 0, a[0], a[1], 0, 0, v[0], v[1], 0, 1]])  # fmt: skip

    gamma = rng.uniform(0.0005, 0.005, 10)
    xi = rng.uniform(0.0005, 0.005, 10)
    P_hat = rng.normal(size=10)
    law = PaperAdaptation(arm.params, P_hat, gamma=gamma, xi=xi)
    for k in range(30):
        q, v, vr, ar, s, a, tau = rng.uniform(-3, 3, (7, 2))
        sample = PredictionSample(q, v, a, tau) if k % 4 else None
        law.update(DT, q, v, vr, ar, s, sample)
        rate = -gamma * (S(vr, ar).T @ s)
        if sample is not None:
            rate -= 2 * xi * (S(v, a).T @ (S(v, a) @ P_hat - tau))
        P_hat = P_hat + DT * rate
        np.testing.assert_allclose(law.estimate, P_hat, rtol=1e-12, atol=1e-15)
    # the law's feed-forward is S(q_r', q_r'') P^
    q, v, vr, ar = rng.uniform(-3, 3, (4, 2))
    np.testing.assert_allclose(law.feedforward(q, v, vr, ar), S(vr, ar) @ law.estimate,
                               rtol=1e-14)  # fmt: skip


# ------------------------------------------------------------ Slotine-Li regressor


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    return {
        "paper_arm": biarticular.load_arm(),
        "flipped_elbow": _flipped_elbow_arm(tmp_path_factory.mktemp("urdf")),
        "pendulum": biarticular.load_arm(biarticular.example_robot_urdf(
            "double_pendulum_description/urdf/double_pendulum_simple.urdf")),
    }


@pytest.mark.parametrize("name", ["paper_arm", "flipped_elbow", "pendulum"])
def test_slotine_li_row_times_theta_equals_pinocchio(arms, name):
    """Y_r(q, q', q_r', q_r'') theta = H q_r'' + C(q, q') q_r' + G (Christoffel C), the
    single-state row of the loop and the laws' feed-forward alike."""
    arm = arms[name]
    theta = dynamics.base_parameters(arm.params)
    rng = np.random.default_rng(5)
    law = BaseAdaptation(arm.params, theta, xi=0.0)
    for _ in range(100):
        q = rng.uniform(arm.q_min, arm.q_max)
        v, vr = rng.uniform(-10, 10, (2, 2))
        ar = rng.uniform(-50, 50, 2)
        H, C, G = _pin_terms(arm, q, v)
        want = H @ ar + C @ vr + G
        np.testing.assert_allclose(slotine_li_row(arm.params, q, v, vr, ar) @ theta, want,
                                   rtol=0, atol=1e-10)  # fmt: skip
        np.testing.assert_allclose(law.feedforward(q, v, vr, ar), want, rtol=0, atol=1e-10)
        # with q_r' = q', q_r'' = q'' the row is the inverse dynamics
        np.testing.assert_allclose(slotine_li_row(arm.params, q, v, v, ar) @ theta,
                                   pin.rnea(arm.model, arm.data, q, v, ar), rtol=0,
                                   atol=1e-10)  # fmt: skip
