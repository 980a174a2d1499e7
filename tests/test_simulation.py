"""Closed-loop simulation: integrator, plant events, laws and experiments.

Thresholds are the ones stated in docs/control.md; each run is short (<= 4 s
simulated, 1 kHz unless the property needs a finer step).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from biarticular import dynamics
from biarticular.errors import ModelError, SimulationDiverged
from biarticular.scenario import Scenario
from biarticular.simulation import (
    Result,
    params_with_payload,
    plant_with_payload,
    rk4_step,
    simulate,
)


def _energy(model, data, q, v) -> float:
    return pin.computeKineticEnergy(model, data, q, v) + pin.computePotentialEnergy(model, data, q)


# ------------------------------------------------------------------ integrator
def test_passive_arm_conserves_energy_under_rk4(arm):
    """No torque, no damping: |E(t) - E(0)| / (max KE) < 1e-6 over 2 s at 1 kHz,
    and the drift shrinks like h^4 (RK4)."""
    model, data = arm.model, arm.data
    zero = np.zeros(2)

    def drift(h: float) -> tuple[float, float]:
        q, v = np.array([0.3, 0.5]), np.zeros(2)
        e0 = _energy(model, data, q, v)
        worst, ke_max = 0.0, 0.0
        for _ in range(round(2.0 / h)):
            q, v = rk4_step(model, data, q, v, h, lambda _q: zero)
            worst = max(worst, abs(_energy(model, data, q, v) - e0))
            ke_max = max(ke_max, pin.computeKineticEnergy(model, data, q, v))
        return worst, ke_max

    d1, ke = drift(1e-3)
    d2, _ = drift(2e-3)
    assert ke > 1.0  # the arm really swings (J)
    assert d1 / ke < 1e-6
    assert 8.0 < d2 / d1 < 40.0  # 2^4 = 16


def test_payload_inertia_matches_closed_form(arm, rng):
    """Pinocchio's plant with a 1 kg hand mass == closed-form ArmParams with it."""
    model = plant_with_payload(arm, 1.0)
    data = model.createData()
    p1 = params_with_payload(arm.params, 1.0, arm.params.d2)
    for _ in range(10):
        q, v, a = rng.normal(size=(3, 2))
        np.testing.assert_allclose(
            pin.rnea(model, data, q, v, a), dynamics.inverse_dynamics(p1, q, v, a), atol=1e-10
        )
    # the original arm is untouched
    q, v, a = rng.normal(size=(3, 2))
    np.testing.assert_allclose(
        pin.rnea(arm.model, arm.data, q, v, a),
        dynamics.inverse_dynamics(arm.params, q, v, a),
        atol=1e-10,
    )


# ------------------------------------------------------------------ the paper
def test_paper_law_as_printed_diverges_within_20_ms():
    """docs/equations.md#paper-law: sgn + eq. 18 over the ten entries blows up in a
    sampled loop."""
    with pytest.raises(SimulationDiverged) as info:
        simulate(Scenario.paper(distribution="none", duration=0.5), progress=False)
    assert info.value.time < 0.02
    assert "diverged at t =" in str(info.value)
    assert set(info.value.state) == {"q", "v", "estimate", "tau_cmd"}


def test_paper_law_with_boundary_layer_is_stable_but_model_limited():
    r = simulate(Scenario.paper(distribution="none", duration=2.0, switching="sat"), progress=False)
    err = r.summary()["max_tracking_error"]
    assert 1e-3 < err < 5e-2  # the ten entries move with the posture (about 2e-2 rad)


# ------------------------------------------------------------ closed loop
def test_known_model_converges_from_an_initial_error():
    sc = Scenario(distribution="none", adaptation="none", initial_estimates=1.0,
                  q0=[0.2, 0.3], duration=2.0)  # fmt: skip
    r = simulate(sc, progress=False)
    e = np.abs(r.tracking_error).max(axis=1)
    assert e[0] == pytest.approx(0.3)
    assert r.summary()["max_tracking_error"] < 5e-4
    # |s| decays: the sliding surface is reached and kept
    s = np.abs(r.s).max(axis=1)
    assert s[r.t >= 0.5].max() < 1e-2 * s[0]
    chk = r.check()
    assert chk["desired"] < 1e-12 and chk["sliding"] < 1e-12 and chk["finite"]


def test_lyapunov_function_decreases_along_a_run(arm):
    """Slotine-Li law (linear switching, gradient adaptation, no composite term):
    V = 1/2 s^T H s + 1/2 theta~^T Gamma^-1 theta~ never increases, and
    V(T) - V(0) = -int s^T K_D s dt within 2 % (sampled at 20 kHz, K_D 1/20 of
    the discrete limit: the sampled loop is then close to the continuous one;
    at 5 kHz the identity is off by 6 %)."""
    gamma = 0.05
    sc = Scenario(distribution="none", switching="linear", rls=False, xi=0.0, gamma=gamma,
                  theta_bounds=None, q0=[0.1, 0.2], control_rate=20000.0, duration=0.3,
                  phi_margin=20.0)  # fmt: skip
    r = simulate(sc, progress=False)
    theta = dynamics.base_parameters(arm.params)
    K_D = np.asarray(sc.K) / r.phi
    V = np.empty(len(r.t))
    for k in range(len(r.t)):
        H = pin.crba(arm.model, arm.data, r.q[k])
        H = np.triu(H) + np.triu(H, 1).T
        err = r.estimates[k] - theta
        V[k] = 0.5 * r.s[k] @ H @ r.s[k] + 0.5 * err @ err / gamma
    # sampled-data residue: a step may not raise V by more than 1e-6 V(0)
    assert np.diff(V).max() <= 1e-6 * V[0]
    dissipation = np.sum(K_D * r.s**2, axis=1)
    integral = np.sum(0.5 * (dissipation[1:] + dissipation[:-1])) / sc.control_rate
    assert V[0] - V[-1] == pytest.approx(integral, rel=0.02)
    assert V[-1] < 0.95 * V[0]


def test_base_law_identifies_theta_under_the_paper_trajectory():
    r = simulate(Scenario(distribution="none", duration=3.0), progress=False)
    s = r.summary()
    assert max(s["parameter_error_per_estimate"]) < 0.02
    assert s["max_tracking_error"] < 5e-4
    assert s["infeasible_steps"] == 0


def test_payload_is_reidentified_and_tracking_recovers():
    """1 kg at the hand at t = 1 s (the controller is not told); bounded-gain
    forgetting 0.995 per step: theta within 1 % of the loaded arm's and
    the error in the last second below 2e-3 rad."""
    sc = Scenario(distribution="none", duration=4.0, payload=[(1.0, 1.0)], forgetting=0.995)
    r = simulate(sc, progress=False)
    s = r.summary()
    assert max(s["parameter_error_per_estimate"]) < 0.01
    assert np.abs(r.tracking_error[r.t >= 3.0]).max() < 2e-3
    # the loaded arm really differs: the true theta moved at t = 1 s by > 10 %
    jump = np.abs(r.true_values[-1] / r.true_values[0] - 1.0)
    assert jump.max() > 0.1


def test_biarticular_flexor_failure_qp_keeps_tracking():
    """The biarticular flexor fails at 0.5 s: with the QP the other five keep
    the error below 1e-3 rad and the failed muscle makes exactly no force."""
    sc = Scenario(distribution="qp", duration=1.5, muscle_failures={"biarticular_flexor": 0.5})
    r = simulate(sc, progress=False)
    i = r.muscle_names.index("biarticular_flexor")
    assert np.all(r.forces[r.t >= 0.5, i] == 0.0)
    assert np.abs(r.tracking_error[r.t >= 0.6]).max() < 1e-3
    assert r.summary()["min_force"] >= -1e-6  # the QP never pushes
    # the torque actually applied is R(q)^T F of the recorded forces
    from biarticular.muscles import load_muscles

    muscles = load_muscles(sc.load_arm(), preset=sc.muscle_preset)
    k = len(r.t) // 2
    np.testing.assert_allclose(muscles.torque(r.q[k], r.forces[k]), r.tau[k], atol=1e-9)


# ------------------------------------------------------------------------ I/O
def test_scenario_toml_round_trip(tmp_path):
    sc = Scenario.paper(payload=[(5.0, 1.0)], muscle_failures={"biarticular_flexor": 3.0},
                        noise={"q": 1e-5, "v": 1e-4})  # fmt: skip
    path = sc.save(tmp_path / "s.toml")
    back = Scenario.load(path)
    assert back == sc
    assert Scenario.from_toml(sc.to_toml()) == sc


def test_scenario_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match=r"Scenario\.switching"):
        Scenario(switching="tanh")
    with pytest.raises(ValueError, match="unknown scenario field"):
        Scenario.from_dict({"lamda": 3})
    with pytest.raises(ValueError, match=r"Scenario\.noise"):
        Scenario(noise={"a": 1.0})
    with pytest.raises(ValueError, match="needs 10 values"):
        Scenario(adaptation="paper", initial_estimates=[1.0] * 5)
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = [")
    with pytest.raises(ModelError, match="not valid TOML"):
        Scenario.load(bad)
    with pytest.raises(ValueError, match="unknown muscle 'biceps'"):
        simulate(Scenario(duration=0.01, muscle_failures={"biceps": 0.0}), progress=False)


def test_result_save_load_round_trip(tmp_path):
    r = simulate(Scenario(distribution="pinv", duration=0.05), progress=False)
    path = r.save(tmp_path / "r.npz")
    back = Result.load(path)
    assert back.scenario == r.scenario
    assert back.labels == r.labels and back.muscle_names == r.muscle_names
    for name in Result._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(r, name))
    with pytest.raises(ModelError, match="no such result file"):
        Result.load(tmp_path / "missing.npz")
