"""Muscle mode (``Scenario.actuation = "muscle"``): excitations, activation dynamics and
Hill forces drive the plant (docs/control.md, "Muscle mode").

Independent sources: the applied torque recomputed from the recorded activations
through ``biarticular.hill`` and ``MuscleSet`` (numpy, not the compiled kernels
the plant runs); the force-mode run of the same scenario; the closed-loop
activations against the targets the controller's inverse aimed at.
"""

from __future__ import annotations

import numpy as np
import pytest

import biarticular
from biarticular import Scenario, hill, simulate
from biarticular.result import Result

RATE = 1000.0
DURATION = 3.0  # the tracking error is taken after the first second


def _scenario(**changes) -> Scenario:
    base = {"distribution": "so", "criterion": "activation2", "control_rate": RATE,
            "duration": DURATION}
    base.update(changes)
    return Scenario.recommended(**base)


@pytest.fixture(scope="module")
def force_run():
    return simulate(_scenario(actuation="force"), progress=False)


@pytest.fixture(scope="module")
def muscle_run():
    return simulate(_scenario(actuation="muscle"), progress=False)


def _error(result) -> float:
    return result.summary()["max_tracking_error"]


def test_excitations_and_activations_stay_in_the_unit_interval(muscle_run):
    r = muscle_run
    for name in ("excitations", "activations", "desired_activations"):
        x = getattr(r, name)
        assert x.shape == (len(r.t), 6)
        assert np.all((x >= 0.0) & (x <= 1.0)), name
    assert r.summary()["infeasible_steps"] == 0


def test_tracking_within_twice_force_mode_at_1khz(muscle_run, force_run):
    e_muscle, e_force = _error(muscle_run), _error(force_run)
    assert e_muscle <= 2.0 * e_force, (e_muscle, e_force)


def test_applied_torque_is_the_hill_torque_of_the_recorded_state(muscle_run, arm):
    """tau = R(q)^T F_hill(a, L(q), L'(q, q')), recomputed through ``biarticular.hill``
    and ``MuscleSet`` (numpy) from the recorded activations."""
    r = muscle_run
    muscles = r.scenario.load_muscles(arm)
    L = muscles.lengths(r.q)
    V = muscles.velocities(r.q, r.v)
    state = hill.fiber_state(L, V, muscles)
    assert np.all(state.v_norm > -1.0)  # where the plant's clip of f_V at 0 is inactive
    F = hill.force_from_activation(r.activations, L, V, muscles)
    tau = np.einsum("nmj,nm->nj", muscles.moment_arms(r.q), F)
    np.testing.assert_allclose(r.forces, F, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.tau, tau, rtol=0, atol=1e-9)
    np.testing.assert_allclose(r.fiber_lengths, state.fiber_length, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.fiber_velocities, state.fiber_velocity, rtol=0, atol=1e-12)
    # the controller's torque-only call (PlantMuscles.torque) is the same Hill torque
    from biarticular.muscle_plant import PlantMuscles

    pm = PlantMuscles(muscles)
    for k in range(0, len(r.t), 97):
        pm.activations = np.ascontiguousarray(r.activations[k])
        np.testing.assert_allclose(pm.torque(r.q[k], r.v[k]), tau[k], rtol=0, atol=1e-9)


def test_the_plant_reaches_the_activations_the_inverse_aimed_at(muscle_run):
    """Matched muscles: the plant's activation at t_k+1 is the target set at t_k (the
    excitation inverse is exact for the integrated model), bar saturated excitations."""
    r = muscle_run
    ok = ~r.saturated[:-1]
    gap = np.abs(r.activations[1:] - r.desired_activations[:-1])[ok]
    assert gap.max() < 1e-12
    assert r.summary()["saturated_excitation_share"] < 0.01


def test_summary_keys_of_muscle_mode(muscle_run, force_run):
    s = muscle_run.summary()
    assert 0.0 < s["peak_excitation"] <= 1.0
    assert 0.0 <= s["saturated_excitation_share"] <= 1.0
    gap = np.abs(muscle_run.tau_cmd - muscle_run.tau).max()
    assert s["max_torque_gap"] == pytest.approx(gap)
    assert len(s["max_torque_gap_per_joint"]) == 2
    for key in ("peak_excitation", "saturated_excitation_share", "max_torque_gap"):
        assert key not in force_run.summary()
    assert force_run.excitations is None


def test_muscle_records_survive_save_and_load(muscle_run, tmp_path):
    path = muscle_run.save(tmp_path / "run", with_json=True)
    back = Result.load(path)
    for name in Result._MUSCLE_ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(muscle_run, name))
    assert back.summary()["max_torque_gap"] == muscle_run.summary()["max_torque_gap"]
    assert back.scenario.actuation == "muscle"


def test_weaker_plant_muscles_track_within_three_times_matched(muscle_run, arm):
    weak = simulate(_scenario(actuation="muscle", plant_muscles={"f_max": 0.9}), progress=False)
    assert _error(weak) <= 3.0 * _error(muscle_run), (_error(weak), _error(muscle_run))
    # the plant's muscles, not the controller's, made the torque
    plant = weak.scenario.load_plant_muscles(arm, weak.scenario.load_muscles(arm))
    np.testing.assert_allclose(plant.f_max, 0.9 * biarticular.load_muscles(arm).f_max)
    L, V = plant.lengths(weak.q), plant.velocities(weak.q, weak.v)
    F = hill.force_from_activation(weak.activations, L, V, plant)
    np.testing.assert_allclose(weak.forces, F, rtol=0, atol=1e-9)


def test_failed_biarticular_flexor_tracks_within_twice_intact(muscle_run):
    failed = simulate(_scenario(actuation="muscle", muscle_failures={"biarticular_flexor": 0.5}),
                      progress=False)  # fmt: skip
    i = failed.muscle_names.index("biarticular_flexor")
    after = failed.t >= 0.5
    assert np.all(failed.forces[after, i] == 0.0)
    assert np.all(failed.excitations[after, i] == 0.0)
    assert _error(failed) <= 2.0 * _error(muscle_run), (_error(failed), _error(muscle_run))


@pytest.mark.parametrize(("changes", "message"), [
    ({"actuation": "muscle", "distribution": "pinv"},
     r"Scenario.actuation = 'muscle' needs distribution = 'so'.*Scenario.distribution = 'pinv'"),
    ({"actuation": "muscle", "distribution": "qp"}, r"Scenario.actuation.*'qp'"),
    ({"actuation": "muscles"}, r"Scenario.actuation must be one of.*did you mean 'muscle'"),
    ({"actuation": "muscle", "distribution": "so", "plant_muscles": {"fmax": 0.9}},
     r"Scenario.plant_muscles names an unknown muscle parameter 'fmax'.*did you mean 'f_max'"),
    ({"actuation": "muscle", "distribution": "so", "plant_muscles": {"f_max": 0.0}},
     r"Scenario.plant_muscles\['f_max'\] must be a scale > 0"),
    ({"actuation": "muscle", "distribution": "so",
      "plant_muscles": {"activation_time_constant": -1.0}},
     r"Scenario.plant_muscles\['activation_time_constant'\] must be a scale > 0"),
    ({"actuation": "muscle", "distribution": "so", "plant_muscles": "none.toml"},
     r"Scenario.plant_muscles: no such muscle file"),
    ({"distribution": "so", "plant_muscles": {"f_max": 0.9}},
     r"Scenario.plant_muscles.*needs actuation = 'muscle'"),
])
def test_bad_muscle_mode_input_names_the_field(changes, message):
    with pytest.raises(ValueError, match=message):
        Scenario(**changes)


def test_muscle_mode_scenario_round_trips_through_toml(tmp_path):
    sc = _scenario(actuation="muscle", plant_muscles={"f_max": 0.9})
    back = Scenario.from_toml(sc.to_toml())
    assert (back.actuation, back.plant_muscles) == ("muscle", {"f_max": 0.9})
    assert Scenario.from_toml(Scenario().to_toml()).actuation == "force"


def test_tracking_at_10khz_reaches_the_papers_order(tmp_path):
    """The recommended configuration at 10 kHz: max error after 1 s <= 1e-5 rad (the
    paper: 6e-6 rad with ideal actuators)."""
    r = simulate(_scenario(actuation="muscle", control_rate=10000.0, duration=1.5),
                 progress=False)  # fmt: skip
    assert _error(r) <= 1e-5
    assert r.summary()["infeasible_steps"] == 0
    assert np.all((r.excitations >= 0) & (r.excitations <= 1))


@pytest.mark.parametrize("name", ["payload", "muscle_failure", "noise", "reproduction"])
def test_shipped_muscle_mode_scenarios(name):
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "scenarios" / f"{name}_muscle.toml"
    sc = Scenario.load(path)
    assert (sc.actuation, sc.distribution, sc.criterion) == ("muscle", "so", "activation2")
    assert sc == Scenario.from_toml(sc.to_toml())
    if name == "muscle_failure":
        assert sc.muscle_failures == {"biarticular_flexor": 3.0}
    if name == "reproduction":
        assert sc.control_rate == 10000.0


def test_viewer_colours_a_muscle_mode_run_by_activation_and_says_so(arm, force_run,
                                                                    monkeypatch):
    viz = pytest.importorskip("biarticular.viz")
    import biarticular.viz.replay as replay_module

    legends = []
    real_legend = replay_module.show_legend
    monkeypatch.setattr(replay_module, "show_legend",
                        lambda v, q: (legends.append(q), real_legend(v, q)))
    short = simulate(_scenario(actuation="muscle", duration=0.3), progress=False)
    muscles = short.scenario.load_muscles(arm)
    viewer = viz.show_arm(arm, legend=None)
    try:
        replay = viz.show_result(viewer, short, muscles, play=False)
        assert replay.quantity == "activation"
        k = len(replay.t) // 2
        expected = [np.interp(replay.t[k], short.t, short.activations[:, i]) for i in range(6)]
        np.testing.assert_allclose(replay.levels[k], expected, atol=1e-12)
        replay = viz.show_result(viewer, short, muscles, color_by="excitation", play=False)
        assert replay.quantity == "excitation"
        assert legends == ["activation", "excitation"]  # the legend says which it shows
        with pytest.raises(ValueError, match="color_by='excitation' needs a muscle-mode result"):
            viz.show_result(viewer, force_run, muscles, color_by="excitation", play=False)
        assert viz.show_result(viewer, force_run, muscles, play=False).quantity == "force"
        assert legends == ["activation", "excitation"]  # a force-mode replay as before
    finally:
        viewer.close()
