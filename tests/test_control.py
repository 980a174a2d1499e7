"""Controller, trajectory and adaptation laws against independent references.

References: Pinocchio (crba, rnea, computeCoriolisMatrix, aba), finite
differences, and the Lyapunov identity of the Slotine-Li law.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from biarticular import dynamics
from biarticular.adaptation import (
    BaseAdaptation,
    PaperAdaptation,
    PredictionSample,
    paper_row,
    slotine_li_row,
)
from biarticular.control import SlidingModeController, default_phi, max_inverse_inertia
from biarticular.trajectory import BendStretch


def _pin_terms(arm, q, v):
    """(H, C_christoffel, G) from Pinocchio at one state."""
    model, data = arm.model, arm.data
    H = pin.crba(model, data, q)
    H = np.triu(H) + np.triu(H, 1).T
    C = pin.computeCoriolisMatrix(model, data, q, v).copy()
    G = pin.computeGeneralizedGravity(model, data, q).copy()
    return H, C, G


# ----------------------------------------------------------------- trajectory
def test_bend_stretch_derivatives_match_finite_differences():
    traj = BendStretch(amplitude=[math.pi / 2, 1.0], w=2 * math.pi, offset=[0.1, 0.2])
    t = np.linspace(0.0, 2.0, 41)
    h = 1e-5
    d = traj(t)
    v_fd = (traj(t + h).q - traj(t - h).q) / (2 * h)
    a_fd = (traj(t + h).v - traj(t - h).v) / (2 * h)
    np.testing.assert_allclose(d.v, v_fd, atol=1e-8)
    np.testing.assert_allclose(d.a, a_fd, atol=1e-6)
    # 0 -> A -> 0: starts at rest at the offset and peaks at half a period.
    np.testing.assert_allclose(traj(0.0).q, [0.1, 0.2], atol=1e-15)
    np.testing.assert_allclose(traj(0.5).q, [0.1 + math.pi / 2, 1.2], atol=1e-12)
    np.testing.assert_allclose(traj(0.0).v, 0.0, atol=1e-15)
    q, v, a = traj.sample(0.3)
    np.testing.assert_allclose(np.concatenate([q, v, a]), np.concatenate(
        [traj(0.3).q, traj(0.3).v, traj(0.3).a]), rtol=1e-14)  # fmt: skip


def test_bend_stretch_rejects_bad_frequency():
    with pytest.raises(ValueError, match="w must be a positive"):
        BendStretch(w=0.0)
    with pytest.raises(ValueError, match="amplitude"):
        BendStretch(amplitude=[1.0, float("nan")])


# ------------------------------------------------------------------ regressors
@pytest.mark.parametrize("elbow_sign", [1.0, -1.0])
def test_fast_regressor_rows_match_batched_versions(arm, rng, elbow_sign):
    p = replace(arm.params, elbow_sign=elbow_sign, gravity_angle=0.3)
    for _ in range(20):
        q, v, vr, ar = rng.normal(size=(4, 2))
        np.testing.assert_allclose(
            slotine_li_row(p, q, v, vr, ar),
            dynamics.slotine_li_regressor(p, q, v, vr, ar),
            atol=1e-13,
        )
        np.testing.assert_allclose(paper_row(v, ar), dynamics.paper_regressor(v, ar), atol=0)


def test_slotine_li_feedforward_matches_pinocchio(arm, rng):
    """Y_r theta = H(q) q_r'' + C(q, q') q_r' + G(q) with Pinocchio's H, C, G."""
    theta = dynamics.base_parameters(arm.params)
    for _ in range(20):
        q, v, vr, ar = rng.normal(size=(4, 2))
        H, C, G = _pin_terms(arm, q, v)
        np.testing.assert_allclose(
            slotine_li_row(arm.params, q, v, vr, ar) @ theta, H @ ar + C @ vr + G, atol=1e-10
        )


# --------------------------------------------------------------------- control
def test_max_inverse_inertia_matches_pinocchio_grid(arm):
    worst = 0.0
    for q2 in np.linspace(arm.q_min[1], arm.q_max[1], 301):
        H = pin.crba(arm.model, arm.data, np.array([0.0, q2]))
        H = np.triu(H) + np.triu(H, 1).T
        worst = max(worst, float(np.linalg.eigvalsh(np.linalg.inv(H)).max()))
    assert max_inverse_inertia(arm.params, arm.q_min, arm.q_max) == pytest.approx(worst, rel=1e-4)
    # docs/equations.md#discrete-time-boundary-layer: 134.6 for this arm, i.e. a phi
    # bound of about 1350 dt for K = 20.
    assert 130 < worst < 140


def test_default_phi_follows_control_rate(arm):
    phi1 = default_phi(arm.params, 20.0, 1000.0, arm.q_min, arm.q_max, margin=1.5)
    phi10 = default_phi(arm.params, 20.0, 10000.0, arm.q_min, arm.q_max, margin=1.5)
    lam = max_inverse_inertia(arm.params, arm.q_min, arm.q_max)
    np.testing.assert_allclose(phi1, 1.5 * 20 * lam * 1e-3 / 2)
    np.testing.assert_allclose(phi10, phi1 / 10)
    with pytest.raises(ValueError, match="margin"):
        default_phi(arm.params, 20.0, 1000.0, arm.q_min, arm.q_max, margin=0.9)


def test_sliding_variables_and_switching_terms():
    ctrl = SlidingModeController(Lambda=[2.0, 3.0], K=[20.0, 10.0], switching="sat", phi=[0.5, 0.5])
    sv = ctrl.sliding(
        np.array([0.1, -0.2]), np.array([1.0, 0.0]), np.zeros(2), np.zeros(2), np.ones(2)
    )
    np.testing.assert_allclose(sv.s, [1.0 + 0.2, -0.6])
    np.testing.assert_allclose(sv.s, np.array([1.0, 0.0]) - sv.v_r)  # s = q' - q_r'
    np.testing.assert_allclose(sv.a_r, [1.0 - 2.0, 1.0])
    np.testing.assert_allclose(ctrl.switching_term(np.array([0.1, -5.0])), [20 * 0.2, -10.0])
    lin = SlidingModeController(Lambda=2.0, K=20.0, switching="linear", phi=0.5)
    np.testing.assert_allclose(lin.switching_term(np.array([0.1, -5.0])), [4.0, -200.0])
    sgn = SlidingModeController(Lambda=2.0, K=20.0, switching="sgn")
    np.testing.assert_allclose(sgn.switching_term(np.array([1e-9, -3.0])), [20.0, -20.0])
    with pytest.raises(ValueError, match="needs phi"):
        SlidingModeController(Lambda=2.0, K=20.0, switching="sat")
    with pytest.raises(ValueError, match="switching must be one of"):
        SlidingModeController(Lambda=2.0, K=20.0, switching="tanh", phi=1.0)


# ----------------------------------------------------------------- Lyapunov
def test_lyapunov_derivative_identity_of_composite_law(arm, rng):
    """dV/dt = -s^T K_D s - 2 xi |Y theta~|^2 at random states (continuous time).

    V = 1/2 s^T H s + 1/2 theta~^T Gamma^-1 theta~. H' = C + C^T and the plant
    acceleration come from Pinocchio; theta^' from the law's own update.
    """
    p = arm.params
    theta = dynamics.base_parameters(p)
    gamma = np.array([0.5, 0.2, 0.1, 20.0, 5.0])
    xi = 0.3
    ctrl = SlidingModeController(Lambda=5.0, K=4.0, switching="linear", phi=0.5)
    K_D = np.diag(ctrl.K_D)
    for _ in range(10):
        q, v, qd, vd, ad = rng.normal(size=(5, 2))
        est = theta * rng.uniform(0.5, 1.5, 5)
        law = BaseAdaptation(p, est, gamma=gamma, xi=xi)
        sv = ctrl.sliding(q, v, qd, vd, ad)
        tau = ctrl.torque(law.feedforward(q, v, sv.v_r, sv.a_r), sv.s)
        a = pin.aba(arm.model, arm.data, q, v, tau)
        H, C, _ = _pin_terms(arm, q, v)
        s_dot = a - sv.a_r  # s = q' - q_r'
        dt = 1e-7
        law.update(dt, q, v, sv.v_r, sv.a_r, sv.s, PredictionSample(q, v, a, tau))
        theta_dot = (law.estimate - est) / dt
        err = est - theta
        dV = sv.s @ H @ s_dot + 0.5 * sv.s @ (C + C.T) @ sv.s + err @ (theta_dot / gamma)
        Y = dynamics.base_regressor(p, q, v, a)
        expected = -sv.s @ K_D @ sv.s - 2 * xi * np.sum((Y @ err) ** 2)
        assert dV == pytest.approx(expected, rel=1e-6, abs=1e-9)
        assert expected < 0


def test_paper_law_update_is_eq_18(arm, rng):
    """P^' = -Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau), entry by entry."""
    P0 = rng.normal(size=10)
    law = PaperAdaptation(arm.params, P0, gamma=0.0015, xi=0.001)
    q, v, vr, ar, s, a, tau = rng.normal(size=(7, 2))
    law.update(1e-3, q, v, vr, ar, s, PredictionSample(q, v, a, tau))
    S = dynamics.paper_regressor(v, a)
    Yr = dynamics.paper_regressor(vr, ar)
    rate = -0.0015 * Yr.T @ s - 2 * 0.001 * S.T @ (S @ P0 - tau)
    np.testing.assert_allclose(law.estimate, P0 + 1e-3 * rate, rtol=1e-13)
    # With the true entries and the true torque, the prediction term vanishes.
    P_true = dynamics.matrix_entries(arm.params, q, v)
    tau_true = dynamics.inverse_dynamics(arm.params, q, v, a)
    law = PaperAdaptation(arm.params, P_true, gamma=0.0, xi=0.001)
    law.update(1e-3, q, v, vr, ar, s, PredictionSample(q, v, a, tau_true))
    np.testing.assert_allclose(law.estimate, P_true, atol=1e-12)


def test_rls_equals_regularised_batch_least_squares(arm, rng):
    """The RLS step is exact recursive least squares: after N exact (Pinocchio
    rnea) samples it equals the batch solution with the prior P(0)^-1, and it
    converges to theta."""
    p = arm.params
    theta = dynamics.base_parameters(p)
    theta0, gamma, xi, dt = 0.5 * theta, np.full(5, 10.0), 100.0, 1e-3
    law = BaseAdaptation(p, theta0, gamma=gamma, xi=xi, rls=True)
    info = np.diag(1.0 / gamma)
    rhs = info @ theta0
    for _ in range(2000):
        q, v, a = rng.normal(size=(3, 2))
        tau = pin.rnea(arm.model, arm.data, q, v, a)
        law.update(dt, q, v, v, a, np.zeros(2), PredictionSample(q, v, a, tau))
        Y = dynamics.base_regressor(p, q, v, a)
        info += 2 * xi * dt * Y.T @ Y
        rhs += 2 * xi * dt * Y.T @ tau
    np.testing.assert_allclose(law.estimate, np.linalg.solve(info, rhs), rtol=1e-9)
    np.testing.assert_allclose(law.gain, np.linalg.inv(info), rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(law.estimate, theta, rtol=5e-4)


def test_projection_keeps_estimates_in_the_box(arm):
    theta = dynamics.base_parameters(arm.params)
    law = BaseAdaptation(arm.params, theta, gamma=np.full(5, 1e6), xi=0.0,
                         lower=0.5 * theta, upper=2 * theta)  # fmt: skip
    s = np.array([100.0, -100.0])
    law.update(1e-3, np.zeros(2), np.ones(2), np.ones(2), np.full(2, 10.0), s, None)
    assert np.all(law.estimate >= 0.5 * theta - 1e-15)
    assert np.all(law.estimate <= 2 * theta + 1e-15)
    with pytest.raises(ValueError, match=r"initial estimate \(base law\) must have shape"):
        BaseAdaptation(arm.params, np.ones(3))


# --------------------------------------------------- single-state entry points
@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda p: slotine_li_row(p, np.array([0.3]), [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
         r"q must have shape \(\.\.\., 2\)"),
        (lambda p: slotine_li_row(p, [0.0, 0.0], np.zeros((1, 2)), [0, 0], [0, 0]),
         r"v must have shape \(2,\)"),
        (lambda p: slotine_li_row(p, [0.0, 0.0], [0, 0], [0, np.nan], [0, 0]),
         "v_r has a non-finite entry"),
        (lambda p: paper_row([1.0], [3.0]), r"v must have shape \(\.\.\., 2\)"),
        (lambda p: paper_row([], []), "v must have shape"),
        (lambda p: paper_row([1.0, 2.0], "a"), "a must be a numeric array"),
    ],
)
def test_single_state_rows_name_bad_input(arm, call, match):
    """The compiled kernels index x[1] unchecked: the public rows check first."""
    with pytest.raises(ValueError, match=match):
        call(arm.params)


def test_single_state_rows_accept_lists_ints_and_float32(arm, rng):
    p = arm.params
    q, v, vr, ar = rng.normal(size=(4, 2))
    want = slotine_li_row(p, q, v, vr, ar)
    np.testing.assert_array_equal(
        slotine_li_row(p, q.tolist(), v.astype(np.float64)[::1], list(vr), tuple(ar)), want
    )
    np.testing.assert_array_equal(slotine_li_row(p, [0, 1], [1, 0], [0, 0], [2, 1]),
                                  slotine_li_row(p, [0.0, 1.0], [1.0, 0.0], [0.0, 0.0],
                                                 [2.0, 1.0]))  # fmt: skip
    strided = np.stack([q, v], axis=-1)[:, 0]  # a non-contiguous view of q
    np.testing.assert_array_equal(slotine_li_row(p, strided, v, vr, ar), want)
    np.testing.assert_allclose(paper_row(v.astype(np.float32), ar), paper_row(v, ar), atol=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"s": [0.1]}, r"s must have shape \(\.\.\., 2\)"),
        ({"s": [0.1, 0.2, 0.3]}, r"s must have shape \(\.\.\., 2\)"),
        ({"tau": np.ones(3)}, r"sample.tau must have shape"),
        ({"tau": np.ones(1)}, r"sample.tau must have shape"),
        ({"dt": 0.0}, "dt must be a positive"),
        ({"dt": "1e-3"}, "dt must be a number"),
    ],
)
def test_law_update_names_bad_input(arm, kwargs, match):
    """A wrong-length vector must raise, not be read past its end by a kernel."""
    theta = dynamics.base_parameters(arm.params)
    law = BaseAdaptation(arm.params, theta, gamma=np.full(5, 1.0), xi=1.0, rls=True)
    args = {"dt": 1e-3, "s": [0.1, -0.2], "tau": np.array([1.0, 2.0])} | kwargs
    sample = PredictionSample(np.zeros(2), np.zeros(2), np.ones(2), args["tau"])
    before = law.estimate.copy()
    with pytest.raises(ValueError, match=match):
        law.update(args["dt"], [0.1, 0.2], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], args["s"], sample)
    np.testing.assert_array_equal(law.estimate, before)  # nothing half-applied


def test_rebinding_bounds_and_params_takes_effect(arm, rng):
    """The kernels' constants follow the public fields when they are rebound."""
    theta = dynamics.base_parameters(arm.params)
    law = BaseAdaptation(arm.params, theta, gamma=np.full(5, 1.0), xi=0.0)
    law.upper = 0.5 * theta
    law.update(1e-3, [0.1, 0.2], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0], None)
    np.testing.assert_array_equal(law.estimate, 0.5 * theta)  # projected onto the new box
    law.lower = np.full(5, 1e3)
    with pytest.raises(ValueError, match=r"lower .* exceeds upper"):
        law.update(1e-3, [0.1, 0.2], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [0.0, 0.0], None)
    # a horizontal arm (gravity_angle = pi/2) set after construction changes Y_r's gravity columns
    p2 = replace(arm.params, gravity_angle=0.5 * math.pi)
    fixed = BaseAdaptation(arm.params, theta, xi=0.0)
    fixed.params = p2
    q, v, vr, ar = rng.normal(size=(4, 2))
    s = rng.normal(size=2)
    est = fixed.estimate.copy()
    fixed.update(1e-3, q, v, vr, ar, s, None)
    Y_r = dynamics.slotine_li_regressor(p2, q, v, vr, ar)
    np.testing.assert_allclose(fixed.estimate, est - 1e-3 * fixed.gamma * (Y_r.T @ s), rtol=1e-14)


def test_rebinding_gains_after_a_step_takes_effect(arm, rng):
    """The base law builds its kernels' constants once: rebinding xi, rls or
    forgetting after the first step must rebuild them (as if built with them)."""
    theta = dynamics.base_parameters(arm.params)
    built = BaseAdaptation(arm.params, 0.8 * theta, xi=2.0, rls=True, forgetting=0.99)
    rebound = BaseAdaptation(arm.params, 0.8 * theta, xi=0.0)
    q, v, vr, ar, s = rng.normal(size=(5, 2))
    for law in (built, rebound):  # no sample: xi, rls and forgetting play no part yet
        law.update(1e-3, q, v, vr, ar, s, None)
    np.testing.assert_array_equal(rebound.estimate, built.estimate)
    rebound.xi, rebound.rls, rebound.forgetting = 2.0, True, 0.99
    sample = PredictionSample(q, v, ar, rng.normal(size=2))
    for law in (built, rebound):
        law.update(1e-3, q, v, vr, ar, s, sample)
    np.testing.assert_array_equal(rebound.estimate, built.estimate)
    np.testing.assert_array_equal(rebound.gain, built.gain)


def test_period_of_any_float_type_gives_the_same_update(arm, rng):
    theta = dynamics.base_parameters(arm.params)
    results = []
    for dt in (1e-3, np.float64(1e-3), np.float32(1e-3).item()):
        law = BaseAdaptation(arm.params, 0.8 * theta, gamma=np.full(5, 10.0), xi=100.0, rls=1)
        sample = PredictionSample(np.array([0.2, 0.4]), np.ones(2), np.ones(2), np.ones(2))
        law.update(dt, [0.1, 0.2], [0.3, 0.1], [0.0, 0.0], [1.0, 1.0], [0.1, -0.1], sample)
        results.append(law.estimate)
    np.testing.assert_array_equal(results[0], results[1])
    np.testing.assert_allclose(results[2], results[0], rtol=1e-6)


def test_rebinding_the_paper_law_gains_takes_effect(arm):
    est = dynamics.matrix_entries(arm.params, np.zeros(2), np.zeros(2))
    rebound, built = PaperAdaptation(arm.params, est), PaperAdaptation(arm.params, est, gamma=0.5)
    rebound.gamma = 0.5  # a scalar set after construction, as the constructor accepts
    for law in (rebound, built):
        law.update(1e-3, [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [0.1, 0.2], None)
    np.testing.assert_array_equal(rebound.estimate, built.estimate)
    rebound.xi = -1.0
    sample = PredictionSample(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(ValueError, match="xi must be non-negative"):
        rebound.update(1e-3, [0.0, 0.0], [0.0, 0.0], [1.0, 1.0], [1.0, 1.0], [0.1, 0.2], sample)


def test_zero_gain_joint_gets_a_layer_that_keeps_w_defined(arm):
    """K = 0 on a joint: no switching term, no bound; phi 1 rad/s, the other joint's unchanged."""
    phi = default_phi(arm.params, [0.0, 20.0], 1000.0, arm.q_min, arm.q_max)
    ref = default_phi(arm.params, 20.0, 1000.0, arm.q_min, arm.q_max)
    assert phi[0] == 1.0 and phi[1] == ref[1]
    ctrl = SlidingModeController(Lambda=20.0, K=[0.0, 20.0], switching="sat", phi=phi)
    tau = ctrl.torque(np.zeros(2), np.array([0.3, -0.3]))
    assert tau[0] == 0.0 and np.isfinite(tau).all()


def test_a_scenario_with_zero_gain_runs():
    """K = 0 with the default boundary layer is a legal scenario, so it must simulate
    (the adaptive feed-forward alone), not fail at the controller's phi > 0 check."""
    from biarticular.scenario import Scenario
    from biarticular.simulation import simulate

    result = simulate(Scenario(K=0.0, switching="sat", duration=0.1), progress=False)
    assert np.isfinite(result.tau_cmd).all()
