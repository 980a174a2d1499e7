"""The experiments of docs/experiments.md, on their shipped scenario files.

Each test loads ``benchmarks/scenarios/<name>.toml`` with ``Scenario.load`` and
asserts the threshold docs/experiments.md states for it. Where a run is
shortened (``scenario.replace(duration=...)``) the docstring says why that
still checks the claim. References are independent of the code under test
where it matters: the loaded arm's theta from the parallel-axis closed form
(tested against Pinocchio in test_simulation.py), the applied torque recomputed
from the recorded forces with ``MuscleSet.torque``, the pseudo-inverse's
request for the failed muscle recomputed with eq. (25), the noise level
recovered from the recorded sliding variable.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biarticular import PseudoInverseDistributor, Result, Scenario, dynamics, simulate
from biarticular.simulation import params_with_payload

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "benchmarks" / "scenarios"


def _max_error(r: Result, start: float, stop: float = np.inf) -> float:
    inside = (r.t >= start - 1e-12) & (r.t < stop - 1e-12)
    return float(np.abs(r.tracking_error[inside]).max())


def _errors_in_variables_bias(sc: Scenario, r: Result) -> np.ndarray:
    """The closed-form least-squares bias under a noisy acceleration, from the
    benchmark script (one definition; it is not the code under test)."""
    from benchmarks.experiments import errors_in_variables_bias

    return errors_in_variables_bias(sc, r)


@pytest.mark.parametrize("name", ["payload", "muscle_failure", "noise"])
def test_shipped_scenarios_load_and_say_what_they_claim(name):
    sc = Scenario.load(SCENARIOS / f"{name}.toml")
    assert sc == Scenario.from_toml(sc.to_toml())
    if name == "payload":
        assert sc.payload == [(5.0, 1.0)] and sc.adaptation == "base"
    elif name == "muscle_failure":
        assert sc.muscle_failures == {"biarticular_flexor": 3.0} and sc.distribution == "qp"
    else:
        assert sc.noise["q"] > 0 and sc.noise["v"] > 0
        assert sc.measured_acceleration == "difference"


def test_payload_reidentified_and_tracking_recovers_to_the_loaded_arm_floor():
    """(a) 1 kg at the hand at 5 s, the controller not told.

    Shortened to 8 s (from 10): the pick-up at 5 s is kept and the claims are
    about t >= 7 s, 2 s after it (measured: back under 1e-3 rad after 1.1 s,
    theta within 1 % after 1.4 s). Thresholds: from t = 7 s on every theta_i
    within 1 % of the loaded arm's, and the tracking error at most 1.2 x that
    of a controller that knows the loaded arm from the start (the 1 kHz floor
    of the heavier arm; one period of it), and below 1e-3 rad.
    """
    sc = Scenario.load(SCENARIOS / "payload.toml").replace(duration=8.0)
    t_event, mass = sc.payload[0]
    p = sc.load_arm().params
    theta_unloaded = dynamics.base_parameters(p)
    theta_loaded = dynamics.base_parameters(params_with_payload(p, mass, p.d2))
    assert np.abs(theta_loaded / theta_unloaded - 1).max() > 0.4  # a real change

    r = simulate(sc, progress=False)
    late = r.t >= t_event + 2.0
    np.testing.assert_allclose(r.true_values[r.t < t_event], np.broadcast_to(
        theta_unloaded, r.true_values[r.t < t_event].shape))
    np.testing.assert_allclose(r.true_values[r.t >= t_event], np.broadcast_to(
        theta_loaded, r.true_values[r.t >= t_event].shape))
    rel = np.abs(r.estimates[late] / theta_loaded - 1.0)
    assert rel.max() < 0.01
    # the pick-up really disturbed the loop (otherwise "recovers" means nothing)
    assert _max_error(r, t_event, t_event + 1.0) > 10 * _max_error(r, 1.0, t_event)

    # The known-model run is periodic after its first second (measured: the
    # same 5.12e-4 rad in every period), so one period, 2-3 s, is its floor.
    floor = simulate(sc.replace(adaptation="none", initial_estimates=theta_loaded.tolist(),
                                payload=[(0.0, mass)], duration=3.0), progress=False)
    e_late = _max_error(r, t_event + 2.0)
    assert e_late <= 1.2 * _max_error(floor, 2.0)
    assert e_late < 1e-3
    assert r.summary()["infeasible_steps"] == 0


def test_biarticular_flexor_failure_qp_keeps_tracking_pinv_loses_its_share():
    """(b) the biarticular flexor fails at 3 s.

    Shortened to 5 s (from 10): the 2 s after the failure are two periods of
    the 1 s bend-stretch motion, every posture visited twice without the
    muscle. Thresholds, QP: the failed muscle's force exactly 0, no pushing
    force, no infeasible step, the applied torque R(q)^T F equal to the
    commanded one (1e-6 N m), max error after the failure <= 1.1 x before it
    and < 1e-3 rad. pinv (not told): the torque lost is exactly what eq. (25)
    asks of the failed muscle, and the error after the failure > 10 x QP's.
    """
    sc = Scenario.load(SCENARIOS / "muscle_failure.toml").replace(duration=5.0)
    (name, t_fail), = sc.muscle_failures.items()
    muscles = sc.load_muscles(sc.load_arm())
    i = muscles.names.index(name)

    qp = simulate(sc, progress=False)
    after = qp.t >= t_fail - 1e-12
    assert np.all(qp.forces[after, i] == 0.0)
    assert np.any(qp.forces[~after, i] > 100.0)  # it did work before failing
    assert qp.forces.min() >= -1e-9
    assert qp.infeasible.sum() == 0
    applied = np.einsum("nmj,nm->nj", muscles.moment_arms(qp.q), qp.forces)
    np.testing.assert_allclose(applied, qp.tau, atol=1e-9)
    np.testing.assert_allclose(qp.tau[after], qp.tau_cmd[after], atol=1e-6)
    e_qp = _max_error(qp, t_fail)
    assert e_qp <= 1.1 * _max_error(qp, 1.0, t_fail)
    assert e_qp < 1e-3

    pinv = simulate(sc.replace(distribution="pinv"), progress=False)
    after = pinv.t >= t_fail - 1e-12
    assert np.all(pinv.forces[after, i] == 0.0)
    solver = PseudoInverseDistributor()
    R = muscles.moment_arms(pinv.q)
    for k in np.flatnonzero(after)[::97]:
        F = np.asarray(solver.solve(R[k], pinv.tau_cmd[k]).forces, dtype=float)
        np.testing.assert_allclose(pinv.tau_cmd[k] - pinv.tau[k], R[k, i] * F[i], atol=1e-8)
    assert _max_error(pinv, t_fail) > 10 * e_qp


def test_noise_biases_identification_through_the_differenced_acceleration():
    """(c) sigma_q = 1e-4 rad, sigma_v = 1e-3 rad/s, difference acceleration.

    Shortened to 4 s (from 10): the bias builds up within the first second
    (docs/figures/experiment_noise.png) and then only creeps (measured 0.34 at
    4 s, 0.37 at 10 s), so a 4 s run shows it. Thresholds: tracking
    error after 1 s < 1e-3 rad; parameter error at the end > 0.1 with the
    differenced acceleration, equal within 15 % to the errors-in-variables
    bias predicted in closed form, but < 0.01 with the same noise and the exact
    acceleration; the noise actually applied is the file's (the recorded
    sliding variable, from the measured state, differs from the true one by
    n_v + Lambda n_q, std sqrt(sigma_v^2 + Lambda^2 sigma_q^2), within 5 %).
    """
    sc = Scenario.load(SCENARIOS / "noise.toml").replace(duration=4.0)
    r = simulate(sc, progress=False)
    s = r.summary()
    assert s["max_tracking_error"] < 1e-3
    assert max(s["parameter_error_per_estimate"]) > 0.1

    lam = np.asarray(sc.Lambda)
    s_true = (r.v - r.v_des) + lam * r.tracking_error
    expected = np.sqrt(sc.noise["v"] ** 2 + lam**2 * sc.noise["q"] ** 2)
    np.testing.assert_allclose((r.s - s_true).std(axis=0), expected, rtol=0.05)

    # The bias is the errors-in-variables bias of least squares with noise of
    # variance 2 sigma_v^2 / dt^2 on the acceleration column: predicted in
    # closed form from the true states alone (J2 and g m2 c2 are nearly
    # collinear on this trajectory, so the bias lands on them).
    measured = r.estimates[-1] / r.true_values[-1] - 1.0
    predicted = _errors_in_variables_bias(sc, r)
    big = np.abs(predicted) > 0.05
    assert big.sum() >= 2
    np.testing.assert_allclose(measured[big], predicted[big], rtol=0.15)

    exact = simulate(sc.replace(measured_acceleration="exact"), progress=False)
    assert max(exact.summary()["parameter_error_per_estimate"]) < 0.01
    assert exact.summary()["max_tracking_error"] < 1e-3


def test_cli_simulate_writes_a_result_that_loads(tmp_path):
    """``biarticular simulate benchmarks/scenarios/noise.toml --out TMP`` (the
    real CLI in a subprocess): exit 0, the .npz reads back with
    ``Result.load`` carrying the file's scenario, its printed JSON summary is
    the loaded result's, and its first 0.5 s equal an in-process run of the
    same seeded scenario."""
    path = SCENARIOS / "noise.toml"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    proc = subprocess.run(
        [sys.executable, "-m", "biarticular", "simulate", str(path), "--out", str(tmp_path),
         "--no-progress"],
        capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120, check=False,
    )
    assert proc.returncode == 0, proc.stderr
    files = sorted(tmp_path.glob("*.npz"))
    assert len(files) == 1
    back = Result.load(files[0])
    assert back.scenario == Scenario.load(path)
    n = round(back.scenario.duration * back.scenario.control_rate) + 1
    assert back.t.shape == (n,) and back.forces.shape == (n, 6)
    summary = json.loads(files[0].with_suffix(".json").read_text())
    assert summary["max_tracking_error"] == pytest.approx(back.summary()["max_tracking_error"])

    short = simulate(back.scenario.replace(duration=0.5), progress=False)
    m = len(short.t)
    for name in ("q", "v", "tau", "forces", "estimates"):
        np.testing.assert_allclose(getattr(back, name)[:m], getattr(short, name),
                                   rtol=1e-9, atol=1e-12, err_msg=name)
