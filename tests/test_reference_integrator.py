"""``plant.rk4_step`` against a second solver and physical invariants.

References, none of them the project's integrator:

* SciPy's ``solve_ivp`` (DOP853, an 8th-order Dormand-Prince method, at
  rtol = 1e-13) on the same ODE x' = (q', ABA(q, q', tau)): the global error of
  ``rk4_step`` at h, h/2, h/4, ... must fall like h^4 (classical RK4), for a
  held torque and for a torque that is a function of q (evaluated at each stage);
* Richardson's estimate, which needs no reference at all:
  |x_h - x_{h/2}| / |x_{h/2} - x_{h/4}| -> 2^4 = 16;
* conservation of energy: without gravity, damping or torque
  (``load_arm(gravity=False)``), the kinetic energy 1/2 q'^T H(q) q' (H from
  Pinocchio's CRBA) is constant along the exact motion, and RK4 drifts from it
  by O(h^4).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

import biarticular
from biarticular.plant import Plant, rk4_step


def _order(errors) -> np.ndarray:
    """Observed orders log2(e(h) / e(h/2)) of a sequence of errors at halving steps."""
    e = np.asarray(errors)
    return np.log2(e[:-1] / e[1:])


def _reference(model, data, q0, v0, T, torque) -> np.ndarray:
    def rhs(_t, x):
        tau = torque(x[:2]) if callable(torque) else torque
        return np.concatenate([x[2:], pin.aba(model, data, x[:2], x[2:], tau)])

    sol = solve_ivp(rhs, (0.0, T), np.concatenate([q0, v0]), method="DOP853",
                    rtol=1e-13, atol=1e-14)  # fmt: skip
    assert sol.success
    return sol.y[:, -1]


@pytest.fixture(scope="module")
def arm():
    return biarticular.load_arm()


def test_held_torque_global_error_is_fourth_order(arm):
    model, data = arm.model, arm.data
    q0, v0, T = np.array([0.3, 0.8]), np.array([1.0, -1.5]), 0.5
    tau = np.array(pin.computeGeneralizedGravity(model, data, q0)) + [0.3, 0.1]  # N m, held
    ref = _reference(model, data, q0, v0, T, tau)
    errors = []
    for n in (32, 64, 128, 256):
        q, v = rk4_step(model, data, q0, v0, T / n, tau, steps=n)
        errors.append(np.linalg.norm(np.concatenate([q, v]) - ref))
    orders = _order(errors)
    assert np.all((orders >= 3.5) & (orders <= 4.5)), orders
    assert errors[-1] < 1e-6
    # the Plant's step is the same integrator on the same model
    plant = Plant(arm)
    q, v = plant.step(q0, v0, tau, T / 256, steps=256)
    np.testing.assert_allclose(np.concatenate([q, v]), ref, rtol=0, atol=1e-6)


def test_richardson_ratio_of_the_held_torque_step_is_sixteen(arm):
    model, data = arm.model, arm.data
    q0, v0, T = np.array([0.3, 0.8]), np.array([1.0, -1.5]), 0.5
    tau = np.array(pin.computeGeneralizedGravity(model, data, q0)) + [0.3, 0.1]
    x = {}
    for n in (64, 128, 256):
        q, v = rk4_step(model, data, q0, v0, T / n, tau, steps=n)
        x[n] = np.concatenate([q, v])
    ratio = np.linalg.norm(x[64] - x[128]) / np.linalg.norm(x[128] - x[256])
    assert 2**3.5 <= ratio <= 2**4.5, ratio


def test_torque_evaluated_at_each_stage_keeps_fourth_order(arm):
    """A callable torque tau(q) = G(q) - K (q - q*) (a spring about q*), evaluated at
    the four stage postures: still fourth order against DOP853."""
    model, data = arm.model, arm.data
    K, q_star = np.diag([30.0, 10.0]), np.array([0.5, 1.0])

    def torque(q):
        return np.array(pin.computeGeneralizedGravity(model, data, q)) - K @ (q - q_star)

    q0, v0, T = np.array([0.3, 0.8]), np.array([1.0, -1.5]), 1.0
    ref = _reference(model, data, q0, v0, T, torque)
    errors = []
    for n in (128, 256, 512):
        q, v = rk4_step(model, data, q0, v0, T / n, torque, steps=n)
        errors.append(np.linalg.norm(np.concatenate([q, v]) - ref))
    orders = _order(errors)
    assert np.all((orders >= 3.5) & (orders <= 4.5)), orders


def test_free_arm_without_gravity_conserves_kinetic_energy_to_fourth_order():
    arm = biarticular.load_arm(gravity=False)
    model, data = arm.model, arm.data
    assert arm.params.g == 0.0

    def kinetic(q, v):
        H = np.array(pin.crba(model, data, q))
        H = np.triu(H) + np.triu(H, 1).T
        return 0.5 * v @ H @ v

    drifts = []
    for h in (0.02, 0.01, 0.005):
        q, v = np.array([0.3, 0.8]), np.array([2.0, -3.0])
        e0 = kinetic(q, v)
        worst = 0.0
        for _ in range(round(2.0 / h)):
            q, v = rk4_step(model, data, q, v, h, np.zeros(2))
            worst = max(worst, abs(kinetic(q, v) - e0))
        drifts.append(worst / e0)
    assert drifts[1] < 1e-7  # relative, 2 s at 100 Hz
    orders = _order(drifts)
    assert np.all((orders >= 3.5) & (orders <= 4.5)), orders
    # several steps per call are the same steps one by one
    q1, v1 = rk4_step(model, data, [0.3, 0.8], [2.0, -3.0], 0.01, np.zeros(2), steps=7)
    q2, v2 = np.array([0.3, 0.8]), np.array([2.0, -3.0])
    for _ in range(7):
        q2, v2 = rk4_step(model, data, q2, v2, 0.01, np.zeros(2))
    np.testing.assert_allclose(np.concatenate([q1, v1]), np.concatenate([q2, v2]), rtol=0,
                               atol=1e-15)  # fmt: skip
