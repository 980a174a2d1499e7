"""The exciting multi-sine motion and the identifiability report of a run.

References: finite differences (derivatives), numpy's FFT (band limit), the
motion's own definition at shifted times (period), Pinocchio's joint-torque
regressor mapped onto the base parameters (the information matrix), and the
arm's joint limits.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from biarticular import MultiSine, Scenario, simulate
from biarticular.result import information_report

MOTION = MultiSine()  # the Scenario's default multi-sine


def test_default_multisine_is_the_scenarios():
    motion = Scenario(trajectory="multisine").desired_motion()
    assert (motion.period, motion.harmonics, motion.amplitudes) == (
        MOTION.period, MOTION.harmonics, MOTION.amplitudes)
    np.testing.assert_array_equal(motion.offset, MOTION.offset)
    assert MOTION.period == 5.0 and MOTION.bandwidth == pytest.approx(7 / 5.0)


def test_derivatives_match_finite_differences():
    t, h = np.linspace(0.0, 10.0, 301), 1e-5
    d = MOTION(t)
    np.testing.assert_allclose(d.v, (MOTION(t + h).q - MOTION(t - h).q) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(d.a, (MOTION(t + h).v - MOTION(t - h).v) / (2 * h), atol=1e-5)


def test_single_time_rows_are_the_batched_motion(rng):
    """The loop's compiled ``multisine_rows`` against the batched numpy form."""
    for t in rng.uniform(0.0, 20.0, 50):
        d = MOTION(t)
        np.testing.assert_allclose(MOTION.sample_rows(float(t)), np.array([d.q, d.v, d.a]),
                                   rtol=1e-13, atol=1e-12)  # fmt: skip
        rows = MOTION.sample_rows(float(t))
        for got, want in zip(MOTION.sample(t), rows, strict=True):
            np.testing.assert_array_equal(got, want)


def test_starts_at_rest_and_is_periodic():
    d0 = MOTION(0.0)
    np.testing.assert_array_equal(d0.q, MOTION.offset)
    np.testing.assert_array_equal(d0.v, np.zeros(2))
    t = np.linspace(0.0, MOTION.period, 97)
    for shift in (1, 3):
        later = MOTION(t + shift * MOTION.period)
        for got, want in zip((later.q, later.v, later.a), (MOTION(t).q, MOTION(t).v,
                                                          MOTION(t).a), strict=True):
            np.testing.assert_allclose(got, want, atol=1e-11)


def test_band_limited_to_its_harmonics():
    """Over one period, the FFT of q_d has its content exactly at the harmonics (and
    the mean), amplitude A / 2 each (a cosine of amplitude A / 2 per term)."""
    n = 1024
    t = np.arange(n) * MOTION.period / n
    spectrum = np.fft.rfft(MOTION(t).q, axis=0) / n * 2  # one-sided amplitudes
    for j in range(2):
        ks = set(MOTION.harmonics[j])
        for k in range(1, 64):
            want = dict(zip(MOTION.harmonics[j], MOTION.amplitudes[j], strict=True)).get(k, 0.0)
            assert abs(abs(spectrum[k, j]) - want / 2) < 1e-12, (j, k, ks)


def test_the_default_multisine_stays_in_the_joint_range(arm):
    low, high = MOTION.joint_range()
    t = np.linspace(0.0, MOTION.period, 200001)
    q = MOTION(t).q
    np.testing.assert_allclose(low, q.min(axis=0), atol=1e-5)
    np.testing.assert_allclose(high, q.max(axis=0), atol=1e-5)
    assert np.all(low >= arm.q_min) and np.all(high <= arm.q_max)
    MOTION.check_range(arm.q_min, arm.q_max)


@pytest.mark.parametrize(
    ("amplitudes", "joint"),
    [([[0.8, 0.4, 0.3], [2.6, 0.8, 0.5]], 2),  # above the elbow's 2.97 rad (3.12)
     ([[0.8, 0.4, 0.3], [1.2, -0.8, 0.5]], 2),  # below the elbow's 0 rad (-0.28)
     ([[1.2, 0.4, 0.3], [1.2, 0.8, 0.5]], 1)],  # above the shoulder's 1.75 rad (1.9)
)  # fmt: skip
def test_simulate_refuses_a_multisine_leaving_the_joint_range(amplitudes, joint):
    sc = Scenario(trajectory="multisine", multisine_amplitudes=amplitudes, duration=0.01)
    with pytest.raises(ValueError, match=rf"Scenario\.multisine_amplitudes: .* joint {joint} "):
        simulate(sc, progress=False)


@pytest.mark.parametrize(
    ("changes", "field"),
    [({"trajectory": "multi_sine"}, "trajectory"),
     ({"multisine_period": 0.0}, "multisine_period"),
     ({"multisine_period": True}, "multisine_period"),
     ({"multisine_harmonics": [[1, 2.5, 3], [2, 4, 7]]}, "multisine_harmonics"),
     ({"multisine_harmonics": [[1, 1, 3], [2, 4, 7]]}, "multisine_harmonics"),
     ({"multisine_harmonics": [[0, 1, 3], [2, 4, 7]]}, "multisine_harmonics"),
     ({"multisine_harmonics": [[1, 3, 5]]}, "multisine_harmonics"),
     ({"multisine_harmonics": [[True, 3, 5], [2, 4, 7]]}, "multisine_harmonics"),
     ({"multisine_amplitudes": [[0.8, 0.4], [1.2, 0.8, 0.5]]}, "multisine_amplitudes"),
     ({"multisine_amplitudes": [[0.8, 0.4, "x"], [1.2, 0.8, 0.5]]}, "multisine_amplitudes"),
     ({"multisine_amplitudes": [[0.8, 0.4, math.nan], [1.2, 0.8, 0.5]]},
      "multisine_amplitudes")],
)  # fmt: skip
def test_bad_multisine_fields_name_the_field(changes, field):
    with pytest.raises(ValueError, match=rf"Scenario\.{field}\b"):
        Scenario(**changes)


def test_multisine_fields_round_trip_through_toml():
    sc = Scenario(trajectory="multisine", multisine_period=4.0,
                  multisine_harmonics=[[1, 3], [2, 5]],
                  multisine_amplitudes=[[0.9, 0.5], [1.4, 0.8]])  # fmt: skip
    back = Scenario.from_toml(sc.to_toml())
    assert back == sc and back.multisine_harmonics == [[1, 3], [2, 5]]


# ------------------------------------------------------- identifiability report
def _unit_parameters(arm) -> dict[str, np.ndarray]:
    """Standard-parameter vectors (20,) (Pinocchio's ``toDynamicParameters``
    layout, bodies 1 and 2): a unit inertia about each joint's axis (J1, J2)
    and a unit first moment along each link line (mc1, mc2)."""
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    out = {}
    for k, jid in enumerate((1, 2)):
        R = data.oMi[jid].rotation
        axis = R.T @ (arm.normal * (1.0 if jid == 1 else arm.params.elbow_sign))
        moment, inertia = np.zeros(20), np.zeros(20)
        moment[10 * k + 1 : 10 * k + 4] = R.T @ arm.e1
        a0, a1, a2 = axis
        inertia[10 * k + 4 : 10 * k + 10] = [a0 * a0, a0 * a1, a1 * a1, a0 * a2, a1 * a2, a2 * a2]
        out[f"J{k + 1}"], out[f"mc{k + 1}"] = inertia, moment
    return out


def _pinocchio_information(arm, q, v, dt) -> np.ndarray:
    """G = sum Y^T Y of the base parameters, Y's columns from Pinocchio's
    joint-torque regressor R (2, 20) alone, with gravity (R) and without it
    (R0, the inertial part): theta = [J1 + J2 + m2 d1^2, m2 d1 c2, J2,
    g (m1 c1 + m2 d1), g m2 c2], so Y1 = R0 pi_J1, Y3 = R0 pi_J2 - Y1,
    Y2 = R0 pi_mc2 / d1, Y4 = (R - R0) pi_mc1 / g, Y5 = (R - R0) pi_mc2 / g."""
    unit, p = _unit_parameters(arm), arm.params
    model = arm.model
    model0 = pin.Model(model)
    model0.gravity.linear[:] = 0.0
    data, data0 = model.createData(), model0.createData()
    q_mid, v_mid, a = 0.5 * (q[1:] + q[:-1]), 0.5 * (v[1:] + v[:-1]), np.diff(v, axis=0) / dt
    G = np.zeros((5, 5))
    for k in range(len(a)):
        R = pin.computeJointTorqueRegressor(model, data, q_mid[k], v_mid[k], a[k]).copy()
        R0 = pin.computeJointTorqueRegressor(model0, data0, q_mid[k], v_mid[k], a[k])
        Y1 = R0 @ unit["J1"]
        Y = np.column_stack([Y1, R0 @ unit["mc2"] / p.d1, R0 @ unit["J2"] - Y1,
                             (R - R0) @ unit["mc1"] / p.g, (R - R0) @ unit["mc2"] / p.g])
        G += Y.T @ Y
    return G


@pytest.fixture(scope="module")
def two_runs() -> dict:
    """5 s at 1 kHz with ideal actuators: the bend-stretch and the multi-sine."""
    base = Scenario(duration=5.0, distribution="none")
    return {traj: simulate(base.replace(trajectory=traj), progress=False)
            for traj in ("bend_stretch", "multisine")}  # fmt: skip


def test_information_report_matches_pinocchios_regressor(arm, two_runs):
    for r in two_runs.values():
        s = r.summary()
        G = _pinocchio_information(arm, r.q, r.v, 1e-3)
        scale = np.sqrt(np.diag(G))
        w, V = np.linalg.eigh(G / np.outer(scale, scale))
        assert s["information_condition"] == pytest.approx(w[-1] / w[0], rel=1e-6)
        assert s["weakest_eigenvalue"] == pytest.approx(w[0], rel=1e-6)
        direction = np.asarray(s["weakest_direction"])
        np.testing.assert_allclose(np.abs(direction @ V[:, 0]), 1.0, atol=1e-8)
        assert np.linalg.norm(direction) == pytest.approx(1.0)
        assert np.abs(direction).argmax() == np.argmax(direction)  # the sign convention
        assert w.sum() == pytest.approx(5.0)


def test_multisine_is_far_better_conditioned_than_the_bend_stretch(two_runs):
    """The bend-stretch moves both joints in step: J2 and g m2 c2 are nearly
    collinear (docs/experiments.md); the multi-sine moves them independently."""
    bend = two_runs["bend_stretch"].summary()
    multi = two_runs["multisine"].summary()
    assert bend["information_condition"] > 200
    assert multi["information_condition"] < 20
    weakest = np.abs(bend["weakest_direction"])
    assert set(np.argsort(weakest)[-2:]) == {2, 4}  # J2 and g m2 c2
    assert two_runs["multisine"].check()["desired"] < 1e-12


def test_a_parameter_the_motion_never_excites_is_the_weakest_direction(arm):
    """At rest (q' = q'' = 0) only gravity acts: the inertial parameters are unseen."""
    q = np.tile([0.3, 0.5], (20, 1))
    report = information_report(arm.params, q, np.zeros_like(q), 1e-3)
    assert report["information_condition"] == math.inf
    assert report["weakest_eigenvalue"] == 0.0
    assert report["weakest_direction"] == [1.0, 0.0, 0.0, 0.0, 0.0]


def test_identifiability_is_none_when_the_arm_is_gone(two_runs, tmp_path):
    """A result whose URDF is not on this machine still has a summary."""
    r = two_runs["multisine"]
    r.scenario = r.scenario.replace(arm=str(tmp_path / "gone.urdf"))
    try:
        s = r.summary()
    finally:
        r.scenario = r.scenario.replace(arm=None)
    assert s["information_condition"] is None and s["weakest_direction"] is None
    assert s["max_tracking_error"] > 0
