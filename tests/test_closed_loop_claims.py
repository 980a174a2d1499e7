"""Closed-loop claims of docs/control.md that no other test checked.

* the headline: ``Scenario.recommended()`` (10 kHz) tracks within the paper's
  6e-6 rad after the first second;
* the discrete stability bound of the boundary layer (docs/control.md,
  docs/equations.md#discrete-time-boundary-layer), phi > K lambda_max(H^-1) dt / 2,
  with lambda_max computed
  here from Pinocchio's CRBA, not from ``biarticular.control``;
* the bookkeeping of ``Result``: joint-limit violations against the Pinocchio
  model's limits applied to ``Result.q``, the negative-force share against a
  count over ``Result.forces``, and ``Arm.within_limits`` against a direct
  comparison with the model's limits.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from biarticular import Scenario, simulate

PAPER_TRACKING_ERROR = 6e-6  # rad, Fig. 4(c)-(d) of the paper


# ----------------------------------------------------------------- helpers
def mass_matrix(model: pin.Model, data: pin.Data, q: np.ndarray) -> np.ndarray:
    """H(q) from Pinocchio's CRBA (it fills the upper triangle only)."""
    H = pin.crba(model, data, np.asarray(q, dtype=float))
    return np.triu(H) + np.triu(H, 1).T


def max_inverse_inertia(model: pin.Model, data: pin.Data, q: np.ndarray) -> float:
    """lambda_max(H(q)^-1) in 1 / (kg m^2)."""
    return float(np.linalg.eigvalsh(np.linalg.inv(mass_matrix(model, data, q))).max())


def limits(arm) -> tuple[np.ndarray, np.ndarray]:
    """The joint range as Pinocchio read it from the URDF (not ``Arm.q_min/q_max``)."""
    return arm.model.lowerPositionLimit.copy(), arm.model.upperPositionLimit.copy()


# ------------------------------------------------------------ the headline
def test_recommended_scenario_reaches_the_papers_tracking_error():
    """``Scenario.recommended()``, 10 kHz, QP muscles: max |q - q_d| after the
    first second <= 6e-6 rad, the paper's number (docs/equations.md#bend-stretch-experiment).

    Slow: 13 000 control steps with the muscle geometry and a QP each, about
    4-15 s on a shared 2-core machine. 1.3 s is the shortest run with a
    window after the settling second that contains a full elbow-extension
    phase (q_d back at 0 at t = 1 s), where the error peaks.
    """
    sc = Scenario.recommended(duration=1.3)
    assert sc.control_rate == 10000.0 and sc.distribution == "qp"
    r = simulate(sc, progress=False)
    err = np.abs(r.q - r.q_des)[r.t >= 1.0]  # recomputed from the record
    assert err.size and err.max() <= PAPER_TRACKING_ERROR
    assert r.summary(settle=1.0)["max_tracking_error"] == err.max()
    # not trivially small: the first second holds the adaptation transient
    # (measured 9.9 x with the filtered prediction error of the preset, which
    # converges faster than the exact acceleration's 16 x)
    assert np.abs(r.q - r.q_des)[r.t < 1.0].max() > 5 * err.max()
    assert r.summary()["infeasible_steps"] == 0


# ------------------------------------------------- discrete stability bound
@pytest.fixture(scope="module")
def bound_runs(arm):
    """Known model (adaptation "none", estimates = truth), ideal actuators,
    sat switching, 1 kHz, 2 s; phi at 0.7 and 1.3 x the bound.

    The bound K lambda_max(H^-1) dt / 2 uses lambda_max over the joint range,
    from Pinocchio's CRBA on a grid (the maximum is at the extended elbow).
    """
    model, data = arm.model, arm.model.createData()
    lo, hi = limits(arm)
    grid = [np.array([q1, q2]) for q1 in np.linspace(lo[0], hi[0], 5)
            for q2 in np.linspace(lo[1], hi[1], 241)]  # fmt: skip
    mu_max = max(max_inverse_inertia(model, data, q) for q in grid)
    K, dt = 20.0, 1e-3
    bound = K * mu_max * dt / 2.0
    runs = {}
    for factor in (0.7, 1.3):
        phi = factor * bound
        sc = Scenario(distribution="none", adaptation="none", initial_estimates=1.0,
                      switching="sat", phi=[phi, phi], K=[K, K], control_rate=1.0 / dt,
                      duration=2.0)  # fmt: skip
        r = simulate(sc, progress=False)
        # Where the sampled linear zone is locally unstable: the s-map
        # s_{k+1} = (I - dt (K / phi) H(q)^-1) s_k has an eigenvalue below -1.
        local = np.array([max_inverse_inertia(model, data, q) for q in r.q])
        runs[factor] = (r, K * local * dt / (2.0 * phi) > 1.0)
    return runs, K


def _sign_flips(s: np.ndarray) -> np.ndarray:
    """(N,) bool: s changed sign on some joint between samples k-1 and k."""
    return np.r_[False, np.any(s[1:] * s[:-1] < 0.0, axis=1)]


def test_boundary_layer_below_the_discrete_bound_chatters_above_it_is_smooth(bound_runs):
    """phi = 0.7 x bound vs 1.3 x bound (docs/control.md,
    docs/equations.md#discrete-time-boundary-layer).

    Criterion, after a 0.1 s start-up:

    * 0.7 x: the bound is violated locally wherever lambda_max(H(q)^-1) >
      0.7 x its maximum (near the extended elbow, a large part of the
      bend-stretch cycle). There the sampled s-loop has an eigenvalue below -1,
      so s must flip sign on most steps (measured 80 %; required > 50 %) and
      the commanded torque must jump by a sizeable part of the switching gain
      from one step to the next (measured 15-40 N m; required > K / 2 = 10 N m).
    * 1.3 x: no posture violates the bound; s changes sign only where the
      forced (smooth) response crosses zero: on < 2 % of the steps (measured
      0.3 %), with stretches of > 100 steps of one sign, and the torque moves by
      less than 1 N m per step (measured 0.11 N m: the feed-forward of the
      trajectory itself).
    """
    runs, K = bound_runs
    thin, unstable_thin = runs[0.7]
    thick, unstable_thick = runs[1.3]
    after = thin.t >= 0.1

    assert unstable_thin[after].mean() > 0.2  # the bound is really violated, often
    flips = _sign_flips(thin.s)
    assert flips[after & unstable_thin].mean() > 0.5
    jitter_thin = np.abs(np.diff(thin.tau_cmd[after], axis=0)).max()
    assert jitter_thin > K / 2.0

    assert not unstable_thick.any()
    flips = _sign_flips(thick.s)
    assert flips[after].mean() < 0.02
    idx = np.flatnonzero(flips & after)
    assert np.diff(np.r_[np.flatnonzero(after)[0], idx, len(after) - 1]).max() > 100
    jitter_thick = np.abs(np.diff(thick.tau_cmd[after], axis=0)).max()
    assert jitter_thick < 1.0
    # and it tracks better: chatter costs accuracy
    assert thick.summary()["max_tracking_error"] < thin.summary()["max_tracking_error"]


# ------------------------------------------------------------ bookkeeping
def _outside(arm, q: np.ndarray) -> np.ndarray:
    lo, hi = limits(arm)
    return np.any((q < lo) | (q > hi), axis=1)


def test_limit_violations_are_recorded_at_the_samples_where_q_leaves_the_range(arm):
    """q0 starts the elbow 0.1 rad below its lower limit (0 rad), and the
    elbow's amplitude 3.2 rad takes q_d beyond its upper limit (2.967 rad)
    around t = 0.5 s: both are recorded, sample by sample, as Pinocchio's
    limits applied to ``Result.q`` say."""
    lo, hi = limits(arm)
    sc = Scenario(distribution="none", duration=1.0, q0=[0.0, lo[1] - 0.1],
                  amplitude=[np.pi / 2, 3.2])  # fmt: skip
    r = simulate(sc, progress=False)
    expected = _outside(arm, r.q)
    np.testing.assert_array_equal(r.limit_violation, expected)
    assert r.summary()["limit_violation_steps"] == int(expected.sum())
    assert r.limit_violation[0]  # the initial posture is outside
    below = r.q[:, 1] < lo[1]
    above = r.q[:, 1] > hi[1]
    assert below[0] and above.any()
    # the upper excursion is where the desired elbow angle is beyond the limit
    q_d2 = 1.6 * (1.0 - np.cos(2.0 * np.pi * r.t))  # independent of Result.q_des
    # (within the tracking error, < 1e-2 rad here after the initial 0.1 rad)
    assert np.all(q_d2[above] > hi[1] - 1e-2)
    assert np.all(above[(q_d2 > hi[1] + 1e-2) & (r.t > 0.2)])
    assert not r.limit_violation.all()  # and in between it is inside


def test_negative_force_share_counts_pushing_forces(arm):
    """pinv (eq. 25-26) pushes on a large share of (sample, muscle) pairs; the
    summary's share equals a direct count over ``Result.forces``. The QP
    never pushes: share 0 and every force >= 0."""
    pinv = simulate(Scenario(distribution="pinv", duration=1.0), progress=False)
    n_neg = sum(int(f < -1e-9) for row in pinv.forces for f in row)
    share = n_neg / pinv.forces.size
    s = pinv.summary()
    assert s["negative_force_share"] == pytest.approx(share, rel=0, abs=1e-15)
    assert 0.1 < share < 0.9  # pinv really pushes, and not always
    assert s["min_force"] == pinv.forces.min() < 0.0

    qp = simulate(Scenario(distribution="qp", duration=1.0), progress=False)
    assert qp.forces.min() >= -1e-9
    assert qp.summary()["negative_force_share"] == 0.0


def test_within_limits_matches_a_direct_comparison(arm, rng):
    """``Arm.within_limits`` on random postures spanning beyond the range, the
    limits themselves (inclusive) and batch shapes, against Pinocchio's limits."""
    lo, hi = limits(arm)
    span = hi - lo
    q = lo - 0.2 * span + rng.random((500, 2)) * 1.4 * span
    expected = np.array([all(lo[j] <= qi[j] <= hi[j] for j in range(2)) for qi in q])
    np.testing.assert_array_equal(arm.within_limits(q), expected)
    assert expected.any() and not expected.all()
    # the limits themselves are inside; a hair beyond is not
    assert arm.within_limits(lo) and arm.within_limits(hi)
    assert not arm.within_limits(lo - [1e-12, 0.0])
    assert not arm.within_limits(hi + [0.0, 1e-12])
    # batch shapes: (...,) out for (..., 2) in
    assert arm.within_limits(q.reshape(10, 50, 2)).shape == (10, 50)
    np.testing.assert_array_equal(arm.within_limits(q.reshape(10, 50, 2)).ravel(), expected)
    assert np.asarray(arm.within_limits(lo)).shape == ()
