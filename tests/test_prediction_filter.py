"""The filtered prediction error: regressors, filter, bad input, and the law's two paths.

References independent of the code under test: Pinocchio's CRBA, Coriolis
matrix and gravity for the momentum regressors; ``dynamics.base_regressor``
(the batched numpy regressor) with finite differences for d/dt Y1 + Y2 = Y;
``scipy.signal`` (``cont2discrete``, ``lfilter``) for the filter applied to a
recorded run; the physics of the plant (tau = Y theta) for the prediction
error on the true parameters.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from scipy import signal

from biarticular import BaseAdaptation, Scenario, dynamics
from biarticular.adaptation import PredictionSample
from biarticular.control import SlidingModeController
from biarticular.loop import ControlLoop
from biarticular.model import ArmParams
from biarticular.plant import Plant
from biarticular.prediction_filter import filter_coefficients, momentum_regressors


def test_momentum_regressors_match_pinocchio(arm, rng):
    """Y1 theta = H(q) q' (CRBA) and Y2 theta = -C(q, q')^T q' + G(q) (Pinocchio's
    Coriolis matrix, whose H' = C + C^T, and generalised gravity), at random states."""
    p = arm.params
    theta = dynamics.base_parameters(p)
    model, data = arm.model, arm.model.createData()
    for _ in range(50):
        q = rng.uniform(arm.q_min, arm.q_max)
        v = rng.normal(size=2) * 3.0
        Y1, Y2 = momentum_regressors(float(p.elbow_sign), float(p.gravity_angle), q, v)
        H = pin.crba(model, data, q)
        H = np.triu(H) + np.triu(H, 1).T
        C = pin.computeCoriolisMatrix(model, data, q, v)
        G = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(Y1 @ theta, H @ v, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(Y2 @ theta, -C.T @ v + G, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("elbow_sign", [1.0, -1.0])
def test_momentum_regressor_derivative_plus_second_is_the_base_regressor(arm, rng, elbow_sign):
    """d/dt Y1(q(t), q'(t)) + Y2 = Y(q, q', q'') column by column (so for any theta),
    d/dt by central differences along q(t) = q + q' t + q'' t^2 / 2, against
    ``dynamics.base_regressor``; both elbow conventions and a gravity angle."""
    p = ArmParams(**{**arm.params.__dict__, "elbow_sign": elbow_sign, "gravity_angle": 0.3})
    h = 1e-6
    for _ in range(20):
        q, v, a = rng.uniform(-1.0, 1.0, 2), rng.normal(size=2) * 2.0, rng.normal(size=2) * 20.0

        def Y1(t, q=q, v=v, a=a):
            return momentum_regressors(elbow_sign, 0.3, q + v * t + 0.5 * a * t * t, v + a * t)[0]

        Y2 = momentum_regressors(elbow_sign, 0.3, q, v)[1]
        dY1 = (Y1(h) - Y1(-h)) / (2 * h)
        np.testing.assert_allclose(dY1 + Y2, dynamics.base_regressor(p, q, v, a), atol=2e-7)


def test_filter_coefficients_are_scipys_zoh_and_foh_discretisations():
    """(a, 1 - a) is scipy's zero-order-hold discretisation of lambda / (s + lambda),
    and (b0, b1) its first-order-hold (triangle) discretisation's numerator."""
    for lam, dt in ((10.0, 1e-3), (10.0, 1e-4), (200.0, 1e-3), (3.0, 0.05)):
        a, one_minus_a, b0, b1 = filter_coefficients(lam, dt)
        num, den, _ = signal.cont2discrete(([lam], [1.0, lam]), dt, method="zoh")
        np.testing.assert_allclose(den, [1.0, -a], rtol=1e-12)
        np.testing.assert_allclose(num.ravel(), [0.0, one_minus_a], rtol=1e-12, atol=1e-15)
        num, den, _ = signal.cont2discrete(([lam], [1.0, lam]), dt, method="foh")
        np.testing.assert_allclose(den, [1.0, -a], rtol=1e-12)
        np.testing.assert_allclose(num.ravel(), [b0, b1], rtol=1e-9)


def _record(scenario: Scenario) -> dict:
    """Step the control loop and the plant as ``simulate`` does, recording the true
    state, the applied torque and the law's filtered regressor W and torque tau_f
    after each step (what the law used there)."""
    arm = scenario.load_arm()
    muscles = scenario.load_muscles(arm) if scenario.distribution != "none" else None
    loop, plant = ControlLoop(scenario, arm, muscles), Plant(arm)
    n = round(scenario.duration * scenario.control_rate) + 1
    out = {k: np.empty((n, 2)) for k in ("q", "v", "tau", "tau_f")}
    out["W"], out["estimate"] = np.empty((n, 2, 5)), np.empty((n, 5))
    q, v = loop.trajectory.offset.copy(), np.zeros(2)
    for k in range(n):
        tau = loop.step(k * loop.dt, q, v, plant)
        out["q"][k], out["v"][k], out["tau"][k] = q, v, tau
        out["W"][k], out["tau_f"][k] = loop.law.filtered_regressor, loop.law.filtered_torque
        out["estimate"][k] = loop.law.estimate
        q, v = plant.step(q, v, tau, loop.dt, 1)
    return {**out, "arm": arm, "plant": plant, "dt": loop.dt, "law": loop.law}


@pytest.fixture(scope="module")
def filtered_run() -> dict:
    """2 s at 1 kHz, QP muscles, noise-free, the filtered law (lambda = 10 rad/s)."""
    return _record(Scenario(duration=2.0, prediction="filtered", xi=1e4))


def _regressor_filtered_offline(r: dict, lam: float, substeps: int = 10) -> np.ndarray:
    """F[Y(q, q', q'')] at the samples, (n, 2, 5), from the recorded run alone.

    Each period is re-integrated from its recorded state under its held torque
    (RK4 on Pinocchio's ABA, ``substeps`` steps), Y evaluated at every
    sub-step with the acceleration there, and F = lambda / (s + lambda)
    applied on that grid with scipy's bilinear (Tustin) discretisation. The
    torque steps between periods, so each period uses its own one-sided
    values (no averaging across a step)."""
    arm, dt = r["arm"], r["dt"]
    model, data = arm.model, arm.model.createData()
    h = dt / substeps
    num, den, _ = signal.cont2discrete(([lam], [1.0, lam]), h, method="bilinear")
    b0, b1 = num.ravel()
    d1 = float(np.asarray(den)[1])
    n = len(r["q"])
    out = np.zeros((n, 2, 5))
    y = np.zeros((2, 5))
    for k in range(n - 1):
        q, v, tau = r["q"][k].copy(), r["v"][k].copy(), r["tau"][k]
        points = [(q.copy(), v.copy())]
        for _ in range(substeps):
            def f(q, v, tau=tau):
                return v, pin.aba(model, data, q, v, tau)
            k1 = f(q, v)
            k2 = f(q + 0.5 * h * k1[0], v + 0.5 * h * k1[1])
            k3 = f(q + 0.5 * h * k2[0], v + 0.5 * h * k2[1])
            k4 = f(q + h * k3[0], v + h * k3[1])
            q = q + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v = v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            points.append((q.copy(), v.copy()))
        qs, vs = np.array([p[0] for p in points]), np.array([p[1] for p in points])
        acc = np.array([pin.aba(model, data, qj, vj, tau) for qj, vj in points])
        Y = dynamics.base_regressor(arm.params, qs, vs, acc)
        for j in range(substeps):
            y = -d1 * y + b0 * Y[j + 1] + b1 * Y[j]
        out[k + 1] = y
    return out


def test_filtered_regressor_is_the_filter_of_the_regressor_at_the_true_acceleration(
    filtered_run,
):
    """W (from q, q' only, in the loop) against the filter applied offline to
    Y(q, q', q'') along the recorded run, q'' from Pinocchio's ABA under the
    applied torque (``_regressor_filtered_offline``), column by column, so W
    equals F[Y] itself and not only for one theta; and tau_f against scipy's
    zero-order-hold filter of the held torque (``lfilter``)."""
    r = filtered_run
    lam = r["law"].filter_bandwidth
    W_ref = _regressor_filtered_offline(r, lam)
    scale = np.abs(W_ref).max(axis=(0, 1))
    worst = np.abs(r["W"] - W_ref).max(axis=(0, 1))
    assert np.all(worst < 2e-5 * scale), (worst, scale)  # measured: 2e-6 to 6e-6

    num, den, _ = signal.cont2discrete(([lam], [1.0, lam]), r["dt"], method="zoh")
    tau_ref = signal.lfilter(num.ravel(), np.asarray(den), r["tau"], axis=0)
    np.testing.assert_allclose(r["tau_f"], tau_ref, rtol=0, atol=1e-12 * np.abs(r["tau"]).max())


def test_filtered_prediction_error_vanishes_on_the_true_parameters(filtered_run):
    """The plant obeys tau = Y theta, so tau_f - W theta (true theta) is only the
    discretisation's: below 1e-5 of the filtered torque's rms."""
    r = filtered_run
    theta = dynamics.base_parameters(r["arm"].params)
    e = r["tau_f"] - r["W"] @ theta
    assert np.abs(e).max() < 1e-5 * np.sqrt(np.mean(r["tau_f"] ** 2))
    assert np.abs(r["estimate"][-1] / theta - 1).max() < 1e-3


def test_one_call_control_step_is_the_step_by_step_path_for_the_filtered_law(arm, rng):
    """``control_step`` (one compiled call) against ``ctrl.sliding``, ``feedforward``,
    ``ctrl.torque`` and ``update`` one by one, for the filtered law with the change
    detector on: 300 chained steps of random states (a torque jump at step 150
    makes the detector restart), the estimate, the gain, the filter state and
    the detector compared after every step."""
    p = arm.params
    theta = dynamics.base_parameters(p)

    def make():
        return BaseAdaptation(p, 0.8 * theta, gamma=np.full(5, 10.0), xi=1e4, rls=True,
                              lower=0 * theta, upper=10 * theta, prediction="filtered",
                              filter_bandwidth=20.0, restart_on_change=True)  # fmt: skip

    fused, stepwise = make(), make()
    ctrl = SlidingModeController(Lambda=20.0, K=20.0, switching="sat", phi=2.0)
    dt = 1e-3
    for k in range(1200):
        t = k * dt
        q = np.array([0.5 + 0.4 * math.sin(3 * t), 1.0 + 0.5 * math.cos(5 * t)])
        v = np.array([1.2 * math.cos(3 * t), -2.5 * math.sin(5 * t)]) + rng.normal(size=2) * 1e-3
        des = np.array([q + 1e-3, v, -q])
        tau = rng.normal(size=2) * 1e-3 + (5.0 if k >= 800 else 0.0)
        sample = PredictionSample(q, v, np.zeros(2), tau) if k else None
        command = fused.control_step(ctrl, dt, q, v, des, k > 0, (q, v, np.zeros(2), tau))
        sv = ctrl.sliding(q, v, *des)
        want = ctrl.torque(stepwise.feedforward(q, v, sv.v_r, sv.a_r), sv.s)
        stepwise.update(dt, q, v, sv.v_r, sv.a_r, sv.s, sample)
        np.testing.assert_allclose(command[0], want, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(fused.estimate, stepwise.estimate, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(fused.gain, stepwise.gain, rtol=1e-12,
                                   atol=1e-13 * np.abs(stepwise.gain).max())  # fmt: skip
        np.testing.assert_array_equal(fused.filter_state, stepwise.filter_state)
        np.testing.assert_array_equal(fused.monitor, stepwise.monitor)
    assert fused.restarts == 1  # the torque jump at step 800 (0.3 s after the hold)


def test_acceleration_prediction_leaves_the_filter_untouched(arm, rng):
    """The default law (``prediction="acceleration"``) never runs the filter."""
    p = arm.params
    law = BaseAdaptation(p, dynamics.base_parameters(p), rls=True)
    ctrl = SlidingModeController(Lambda=20.0, K=20.0, switching="sat", phi=2.0)
    for k in range(20):
        q, v, a, tau = rng.normal(size=(4, 2))
        law.control_step(ctrl, 1e-3, q, v, np.array([q, v, a]), k > 0, (q, v, a, tau))
    assert not law.filter_state.any() and not law.monitor.any() and law.restarts == 0


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("value", [0.0, -1.0, math.inf, math.nan, True, "10"])
def test_scenario_filter_bandwidth_must_be_positive(value):
    with pytest.raises(ValueError, match=r"Scenario\.filter_bandwidth"):
        Scenario(filter_bandwidth=value, prediction="filtered")


def test_scenario_filter_bandwidth_must_be_below_the_nyquist_rate():
    """pi x control_rate (rad/s) is the loop's Nyquist rate: 3142 rad/s at 1 kHz."""
    Scenario(prediction="filtered", filter_bandwidth=3141.0)
    with pytest.raises(ValueError, match=r"Scenario\.filter_bandwidth .*Nyquist.*3141\.59"):
        Scenario(prediction="filtered", filter_bandwidth=3142.0)
    with pytest.raises(ValueError, match=r"Scenario\.filter_bandwidth .*Nyquist"):
        Scenario.recommended(filter_bandwidth=1e5)  # 10 kHz: pi x 1e4 = 31416 rad/s
    Scenario(filter_bandwidth=1e5)  # unused without the filtered prediction


def test_scenario_prediction_choices():
    with pytest.raises(ValueError, match=r"Scenario\.prediction .*did you mean 'filtered'"):
        Scenario(prediction="filtred")
    with pytest.raises(ValueError, match=r"Scenario\.prediction = 'filtered' needs adaptation"):
        Scenario(prediction="filtered", adaptation="paper", gamma=0.0015, xi=0.001)
    with pytest.raises(ValueError, match=r"Scenario\.restart_on_change"):
        Scenario(restart_on_change=1)
    Scenario(prediction="filtered", adaptation="none")  # no prediction error at all


def test_law_bandwidth_and_nyquist_are_checked(arm):
    p = arm.params
    theta = dynamics.base_parameters(p)
    for bad in (0.0, -2.0, math.nan, True):
        with pytest.raises(ValueError, match="filter_bandwidth"):
            BaseAdaptation(p, theta, prediction="filtered", filter_bandwidth=bad)
    with pytest.raises(ValueError, match="prediction must be one of"):
        BaseAdaptation(p, theta, prediction="filtering")
    law = BaseAdaptation(p, theta, prediction="filtered", filter_bandwidth=4000.0)
    zero = np.zeros(2)
    with pytest.raises(ValueError, match="filter_bandwidth = 4000 rad/s is not below the Nyquist"):
        law.update(1e-3, zero, zero, zero, zero, zero, None)
    law.update(1e-4, zero, zero, zero, zero, zero, None)  # pi / dt = 31416 rad/s


def test_recommended_is_filtered_and_the_default_is_unchanged():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sc = Scenario.recommended()
    assert (sc.prediction, sc.restart_on_change, sc.xi) == ("filtered", True, 1e4)
    default = Scenario()
    assert (default.prediction, default.restart_on_change, default.xi) == (
        "acceleration", False, 100.0)
    assert default.trajectory == "bend_stretch"
