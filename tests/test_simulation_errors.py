"""Robustness of the simulation and the distribution: clear errors, no NaN, no noise.

Each test asserts the error type and that its message names the problem (the
field, muscle, time, file, array), or checks a result against an independent
source: finite differences of the muscle lengths, the Hill model called on one
muscle at a time, numpy re-computations of the record, the dense matrices of
the QP written out by hand, and the file bytes written by ``np.savez``.
"""

from __future__ import annotations

import inspect
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

import biarticular
from biarticular import distribution, hill, muscles
from biarticular.distribution import QPDistributor, distribute
from biarticular.distribution.osqp_backend import osqp_matrices
from biarticular.errors import InfeasibleTorque, ModelError
from biarticular.scenario import Scenario
from biarticular.simulation import RESULT_FORMAT_VERSION, Result, _activations, simulate
from biarticular.trajectory import BendStretch


def _flat_values(summary: dict):
    for value in summary.values():
        if isinstance(value, list):
            for x in value:
                yield from (x if isinstance(x, list) else [x])
        else:
            yield value


# ------------------------------------------------------------ 1. re-validation
@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("duration", -1, r"Scenario\.duration must be a number > 0 \(s\), got -1"),
        ("Lambda", [1, 2, 3], r"Scenario\.Lambda .* got 3 values: \[1, 2, 3\]"),
        ("control_rate", 0.0, r"Scenario\.control_rate must be a number > 0"),
        ("distribution", "lsq", r"Scenario\.distribution must be one of"),
        ("muscle_failures", {"biceps": 0.0}, r"biceps"),
    ],
)
def test_simulate_revalidates_a_mutated_scenario(field, value, match):
    sc = Scenario(duration=0.01)
    setattr(sc, field, value)
    with pytest.raises(ValueError, match=match):
        simulate(sc, progress=False)


# ------------------------------------------------------------ 2. summary window
@pytest.fixture(scope="module")
def short_runs():
    """Runs of 0.5 s (pinv), 1.0 s (no muscles) and 2.5 s (QP, 200 Hz)."""
    return {
        0.5: simulate(Scenario(distribution="pinv", duration=0.5), progress=False),
        1.0: simulate(Scenario(distribution="none", duration=1.0), progress=False),
        2.5: simulate(Scenario(duration=2.5, control_rate=200.0), progress=False),
    }


@pytest.mark.parametrize(("duration", "settle"), [(0.5, 0.25), (1.0, 0.5), (2.5, 1.0)])
def test_summary_window_and_no_nan(short_runs, duration, settle):
    r = short_runs[duration]
    s = r.summary()
    assert s["settle"] == settle
    # the window re-computed from the record and an independent trajectory
    des = BendStretch(amplitude=r.scenario.amplitude, w=r.scenario.w)(r.t)
    window = r.t >= settle - 1e-12
    err = np.abs(r.q - des.q)[window]
    assert window.sum() == round((duration - settle) * r.scenario.control_rate) + 1
    assert s["max_tracking_error"] == pytest.approx(err.max(), rel=1e-12, abs=1e-15)
    assert s["rms_tracking_error"] == pytest.approx(np.sqrt(np.mean(err**2)), rel=1e-12)
    np.testing.assert_allclose(s["max_tracking_error_per_joint"], err.max(axis=0), rtol=1e-12)
    assert not any(isinstance(x, float) and math.isnan(x) for x in _flat_values(s))
    json.dumps(s, allow_nan=False)  # raises on NaN / inf


def test_summary_without_muscles_has_none_not_nan(short_runs):
    s = short_runs[1.0].summary()
    assert s["min_force"] is None
    assert s["negative_force_share"] == 0.0 and s["undefined_activations"] == 0


def test_summary_explicit_settle(short_runs):
    r = short_runs[0.5]
    s = r.summary(settle=0.0)
    assert s["settle"] == 0.0
    assert s["max_tracking_error"] == pytest.approx(np.abs(r.q - r.q_des).max(), rel=1e-12)
    with pytest.raises(ValueError, match=r"settle = 0\.7 s leaves no sample: .* t = 0\.5 s"):
        r.summary(settle=0.7)
    with pytest.raises(ValueError, match="settle must be a finite number"):
        r.summary(settle=math.nan)


# ------------------------------------------------------------ 3. singular pinv
def test_paper_preset_is_singular_at_zero_by_finite_differences(arm):
    """The premise of the next two tests: R = -dL/dq = 0 at q = 0 for the paper's points."""
    m = biarticular.load_muscles(arm, "paper")
    h = 1e-6
    fd = np.stack([(m.lengths(h * e) - m.lengths(-h * e)) / (2 * h) for e in np.eye(2)], -1)
    np.testing.assert_allclose(fd, 0.0, atol=1e-8)


def test_pinv_on_the_paper_preset_names_time_posture_and_remedy():
    sc = Scenario(muscle_preset="paper", distribution="pinv", duration=0.05)
    with pytest.raises(ValueError) as info:
        simulate(sc, progress=False)
    msg = str(info.value)
    assert "t = 0 s" in msg
    assert "q = [0, 0] rad" in msg
    assert "muscle_preset='paper' is singular at q = 0" in msg
    assert "use the default preset, or distribution='qp' which records infeasible steps" in msg
    assert "rank 0 < 2" in msg  # the distributor's own diagnosis is kept
    assert isinstance(info.value.__cause__, ValueError)


def test_qp_on_the_paper_preset_records_infeasible_steps(capfd):
    r = simulate(Scenario(muscle_preset="paper", distribution="qp", duration=0.05), progress=False)
    assert r.infeasible[0]  # R = 0 at q = 0 and tau_cmd(0) != 0
    assert np.abs(r.tau_cmd[0]).max() > 1.0
    assert 0 < r.infeasible.sum() < len(r.t)
    # the flag matches what the forces did: tau = R^T F misses tau_cmd exactly there
    miss = np.abs(r.tau - r.tau_cmd).max(axis=1)
    scale = 1e-6 * np.maximum(1.0, np.abs(r.tau_cmd).max(axis=1))
    np.testing.assert_array_equal(miss > scale, r.infeasible)
    assert r.summary()["infeasible_steps"] == int(r.infeasible.sum())
    out, err = capfd.readouterr()
    assert out == "" and err == ""  # item 7: nothing from OSQP's polishing either


# ------------------------------------------------------------ 4. Result files
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    r = simulate(Scenario(distribution="qp", duration=0.05), progress=False)
    path = r.save(tmp_path_factory.mktemp("result") / "r.npz")
    with np.load(path) as z:
        data = {k: z[k] for k in z.files}
    return r, path, data


def test_saved_result_has_a_format_version_and_loads(saved):
    r, path, data = saved
    assert data["format_version"].shape == () and int(data["format_version"]) == 2
    assert RESULT_FORMAT_VERSION == 2  # 2 added status, message and sources_json
    back = Result.load(path)
    for name in Result._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))


def _tampered(tmp_path, data, **changes) -> Path:
    path = tmp_path / "tampered.npz"
    new = {k: v for k, v in {**data, **changes}.items() if v is not None}
    np.savez(path, **new)
    return path


@pytest.mark.parametrize(
    ("name", "bad", "expected"),
    [
        ("q", np.zeros((5, 2)), "(51, 2)"),
        ("v", np.zeros((51, 3)), "(51, 2)"),
        ("forces", np.zeros((51, 5)), "(51, 6)"),
        ("activations", np.zeros((50, 6)), "(51, 6)"),
        ("estimates", np.zeros((51, 10)), "(51, 5)"),
        ("true_values", np.zeros(51), "(51, 5)"),
        ("infeasible", np.zeros(52, dtype=bool), "(51,)"),
        ("phi", np.zeros(3), "(2,)"),
    ],
)
def test_load_checks_every_shape(saved, tmp_path, name, bad, expected):
    _, _, data = saved
    path = _tampered(tmp_path, data, **{name: bad})
    with pytest.raises(ModelError) as info:
        Result.load(path)
    msg = str(info.value)
    assert str(path) in msg and f"array {name!r}" in msg
    assert f"shape {bad.shape}" in msg and f"expected {expected}" in msg


def test_load_checks_t_and_dtypes(saved, tmp_path):
    _, _, data = saved
    path = _tampered(tmp_path, data, t=np.zeros((51, 1)))
    with pytest.raises(ModelError, match=r"array 't' has shape \(51, 1\), expected \(N,\)"):
        Result.load(path)
    path = _tampered(tmp_path, data, infeasible=np.zeros(51))
    with pytest.raises(ModelError, match=r"array 'infeasible' has dtype float64, expected bool"):
        Result.load(path)


def test_load_checks_the_format_version(saved, tmp_path):
    _, _, data = saved
    path = _tampered(tmp_path, data, format_version=None)
    with pytest.raises(ModelError, match=re.escape(str(path)) + r": a result without "
                       r"format_version .* reads format_version 1"):
        Result.load(path)
    path = _tampered(tmp_path, data, format_version=np.array(3))
    with pytest.raises(ModelError, match=r"format_version 3 is newer than this biarticular reads"):
        Result.load(path)
    path = _tampered(tmp_path, data, format_version=np.array("1"))
    with pytest.raises(ModelError, match=r"format_version must be an integer"):
        Result.load(path)


# ------------------------------------------------------------ 5. activations per muscle
def test_undefined_activation_blanks_only_that_muscle(arm, rng):
    m = biarticular.load_muscles(arm)
    q = rng.uniform(0.0, 1.5, size=(60, 2))
    v = rng.normal(size=(60, 2))
    v[::7] *= 200.0  # shortening beyond v_max on some muscles: f_V ~ 0
    F = rng.uniform(0.0, 300.0, size=(60, 6))
    got = _activations(m, q, v, F)
    L, V = m.lengths(q), m.velocities(q, v)
    # A state where every muscle has an activation, to host one muscle at a time.
    L0, V0, F0 = m.lengths(np.array([0.5, 0.5])), np.zeros(6), np.full(6, 10.0)
    hill.activation_from_force(F0, L0, V0, m)
    undefined = 0
    for k in range(60):
        for i in range(6):
            Fk, Lk, Vk = F0.copy(), L0.copy(), V0.copy()
            Fk[i], Lk[i], Vk[i] = F[k, i], L[k, i], V[k, i]
            try:
                want = hill.activation_from_force(Fk, Lk, Vk, m)[i]
            except ValueError as exc:
                assert m.names[i] in str(exc)
                undefined += 1
                assert math.isnan(got[k, i]), (k, i)
                continue
            assert got[k, i] == pytest.approx(want, rel=1e-13, abs=1e-15), (k, i)
    rows = np.isnan(got).any(axis=1)
    assert undefined == int(np.isnan(got).sum()) > 0
    assert np.isnan(got[rows]).sum() < 6 * rows.sum()  # mixed rows: the old code blanked them
    # and force_from_activation inverts every defined entry (eq. S1)
    ok = ~np.isnan(got)
    back = hill.force_from_activation(np.where(ok, got, 0.0), L, V, m)
    np.testing.assert_allclose(back[ok], F[ok], rtol=1e-10, atol=1e-9)


# ------------------------------------------------------------ 6. distribution input
def _R(arm):
    return biarticular.load_muscles(arm).moment_arms(np.array([0.4, 0.9]))


def test_pinv_names_k_c_and_its_length(arm):
    with pytest.raises(ValueError) as info:
        distribute(_R(arm), np.array([1.0, 2.0]), k_c=np.ones(5))
    msg = str(info.value)
    assert "R has 6 rows (muscles) but k_c has 5 entries" in msg
    assert "R must have shape (5, 2)" in msg and "(..." not in msg


def test_qp_names_f_max_and_its_length(arm):
    with pytest.raises(ValueError) as info:
        QPDistributor(np.ones(5)).solve(_R(arm), np.array([1.0, 2.0]))
    msg = str(info.value)
    assert "R has 6 rows (muscles) but f_max has 5 entries" in msg
    assert "R must have shape (5, 2)" in msg and "(..." not in msg


@pytest.mark.parametrize("method", ["pinv", "qp"])
@pytest.mark.parametrize("shape", [(3, 6, 2), (6, 3), (12,)])
def test_r_shape_is_one_posture(method, shape):
    options = {"f_max": np.full(6, 100.0)} if method == "qp" else {}
    with pytest.raises(ValueError) as info:
        distribute(np.ones(shape), np.array([1.0, 2.0]), method=method, **options)
    msg = str(info.value)
    assert f"R must have shape (6, 2) (one posture per solve, no batch), got shape {shape}" in msg


@pytest.mark.parametrize("bad", [True, False, np.bool_(True), 1.0, np.float64(2.0), None])
def test_disable_rejects_bools_and_floats(bad):
    qp = QPDistributor(np.full(6, 100.0))
    with pytest.raises(ValueError, match=r"muscle must be a muscle name \(str\) or an integer"):
        qp.disable(bad)
    np.testing.assert_array_equal(qp.f_max, np.full(6, 100.0))  # nothing disabled


def test_disable_accepts_names_and_integers():
    qp = QPDistributor(np.arange(1.0, 7.0) * 100)
    qp.disable(np.int64(1))
    qp.disable("elbow_extensor")
    np.testing.assert_array_equal(qp.f_max, [100.0, 0.0, 300.0, 0.0, 500.0, 600.0])
    with pytest.raises(ValueError, match=r"muscle index 6 out of range 0\.\.5"):
        qp.disable(6)


# ------------------------------------------------------------ 7. OSQP output
def test_least_violation_prints_nothing_and_stays_least_effort(arm, capfd):
    m = biarticular.load_muscles(arm, "paper")
    R = m.moment_arms(np.zeros(2))  # = 0 (see the finite-difference test)
    qp = QPDistributor(m.f_max)
    for tau in ([5.0, -1.0], [20.0, 3.0]):
        with pytest.raises(InfeasibleTorque, match=r"rank 0 < 2") as info:
            qp.solve(R, np.array(tau))
        # R = 0: every F gives the same torque; least effort among them is F = 0
        np.testing.assert_allclose(info.value.forces, 0.0, atol=1e-6)
        np.testing.assert_allclose(info.value.shortfall, tau, atol=1e-9)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


# ------------------------------------------------------------ 8. one definition
def test_muscle_names_have_one_definition():
    assert distribution.MUSCLE_NAMES is muscles.MUSCLE_NAMES
    source = inspect.getsource(distribution)
    assert "MUSCLE_NAMES: tuple" not in source


def test_osqp_matrices_are_the_written_out_problem(arm):
    """P = diag(c) scaled, A = [R^T; I]: the layout both OSQP set-ups share."""
    qp = QPDistributor(np.array([400.0, 300.0, 250.0, 350.0, 200.0, 220.0]))
    R = _R(arm)
    P, A = osqp_matrices(qp.weights / qp.weights.max(), R)
    c = 1.0 / np.array([400.0, 300.0, 250.0, 350.0, 200.0, 220.0]) ** 2
    np.testing.assert_allclose(P.toarray(), np.diag(c / c.max()), rtol=1e-15)
    np.testing.assert_array_equal(A.toarray(), np.vstack([R.T, np.eye(6)]))
    # the cold solve (which builds its own problem) agrees with the reused one
    tau = np.array([3.0, 1.5])
    x_fresh, _, _, ok = qp.backend.solve_cold(R, tau, qp.f_max)
    assert ok
    np.testing.assert_allclose(x_fresh, qp.solve(R, tau).forces, atol=1e-6)
    np.testing.assert_allclose(R.T @ x_fresh, tau, atol=1e-7)


@pytest.mark.parametrize("args, match", [
    (("scenario", "ARM"), "scenario must be a biarticular Scenario"),
    ((None, "arm"), "arm must be a biarticular Arm"),
    ((None, "ARM", "muscles"), "muscles must be a biarticular MuscleSet or None"),
])  # fmt: skip
def test_control_loop_names_a_part_of_the_wrong_type(arm, args, match):
    from biarticular.loop import ControlLoop
    from biarticular.scenario import Scenario

    parts = [Scenario() if a is None else arm if a == "ARM" else a for a in args]
    with pytest.raises(TypeError, match=match):
        ControlLoop(*parts)


def test_control_loop_needs_the_muscles_its_distribution_uses(arm):
    from biarticular.loop import ControlLoop
    from biarticular.scenario import Scenario

    with pytest.raises(ValueError, match="needs the muscles"):
        ControlLoop(Scenario(distribution="qp"), arm)
