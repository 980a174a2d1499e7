"""Scenario checks every field with an error naming it, and keeps its TOML form exact.

Every rejection asserts the error type and that the message names
``Scenario.<field>`` and the bad value (and, for files, the file). The positive
cases check the normalised values against the input, the adaptation laws and
``tomllib``'s own reading of the files.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from biarticular.adaptation import BaseAdaptation, PaperAdaptation
from biarticular.errors import ModelError
from biarticular.model import data_file
from biarticular.muscles import MUSCLE_NAMES, PRESETS, load_muscles
from biarticular.scenario import Scenario
from biarticular.simulation import make_adaptation

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "benchmarks" / "scenarios").glob("*.toml"))


def _rejects(field: str, value, error=ValueError, **others) -> str:
    """Scenario(field=value) raises ``error`` naming the field and the value."""
    with pytest.raises(error) as info:
        Scenario(**{field: value}, **others)
    message = str(info.value)
    assert f"Scenario.{field}" in message, message
    assert repr(value) in message, message
    return message


# -------------------------------------------------------------- per-joint pairs
@pytest.mark.parametrize("field", ["Lambda", "q0", "K", "amplitude", "phi"])
def test_pair_fields_take_a_scalar_or_two_values_only(field):
    message = _rejects(field, [1.0, 2.0, 3.0])
    assert "2 numbers" in message and "3 values" in message
    assert "broadcast" not in message
    _rejects(field, [[1.0, 2.0]])  # a (1, 2) nesting is not 2 numbers either
    _rejects(field, "1.0")  # numpy would silently parse the string


@pytest.mark.parametrize("field", ["Lambda", "q0", "K", "amplitude", "phi"])
def test_a_scalar_pair_is_broadcast_to_both_joints(field):
    sc = Scenario(**{field: 3.25})
    assert getattr(sc, field) == [3.25, 3.25]
    assert all(type(x) is float for x in getattr(sc, field))
    assert getattr(Scenario(**{field: np.array([1.5, 2.5])}), field) == [1.5, 2.5]


# --------------------------------------------------------------------- booleans
@pytest.mark.parametrize("field", ["gravity", "rls"])
@pytest.mark.parametrize("value", ["no", "yes", "false", 0, 1, None])
def test_boolean_fields_take_real_bools_only(field, value):
    message = _rejects(field, value)
    assert "bool" in message


def test_numpy_bools_are_accepted_as_python_bools():
    sc = Scenario(gravity=np.bool_(False), rls=np.bool_(True))
    assert sc.gravity is False and sc.rls is True
    assert sc.load_arm().params.g == 0.0  # really the horizontal-plane arm


def test_a_toml_string_false_for_gravity_is_a_model_error_naming_the_file(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text('gravity = "false"\n', encoding="utf-8")
    with pytest.raises(ModelError) as info:
        Scenario.load(path)
    message = str(info.value)
    assert str(path) in message and "Scenario.gravity" in message and "'false'" in message


# ---------------------------------------------------------------------- numbers
def test_numpy_integer_rate_is_accepted_and_equal_to_the_int():
    sc = Scenario(control_rate=np.int64(1000))
    assert sc.control_rate == 1000 and type(sc.control_rate) is float
    assert sc == Scenario(control_rate=1000)
    assert Scenario(substeps=np.int32(3)).substeps == 3
    assert Scenario(seed=np.uint8(7)).seed == 7
    # a numpy scalar must not leak into the TOML text
    assert tomllib.loads(sc.to_toml())["control_rate"] == 1000.0


@pytest.mark.parametrize(
    "field",
    ["w", "duration", "control_rate", "phi_margin", "forgetting", "xi", "gamma",
     "initial_estimates", "substeps", "seed", "Lambda", "K", "amplitude"],
)  # fmt: skip
def test_bool_is_not_a_number(field):
    _rejects(field, True)


@pytest.mark.parametrize(
    ("field", "value"),
    [("phi_margin", "x"), ("forgetting", "x"), ("theta_bounds", ["a", "b"]), ("seed", "a"),
     ("duration", "10"), ("w", None), ("xi", "1"), ("gamma", "a"), ("initial_estimates", "0.8"),
     ("substeps", 2.0), ("seed", 1.5)],
)  # fmt: skip
def test_non_numbers_name_the_field(field, value):
    _rejects(field, value)


@pytest.mark.parametrize(
    ("field", "value", "expected"),
    [("duration", 0.0, "> 0"), ("control_rate", -1.0, "> 0"), ("w", math.nan, "> 0"),
     ("phi_margin", 1.0, "> 1"), ("forgetting", 0.0, "(0, 1]"), ("forgetting", 1.5, "(0, 1]"),
     ("xi", -1.0, ">= 0"), ("gamma", -0.1, ">= 0"), ("seed", -1, ">= 0"),
     ("substeps", 0, ">= 1"), ("Lambda", 0.0, "> 0"), ("K", -1.0, ">= 0"),
     ("theta_bounds", [2.0, 1.0], "lower <= upper"), ("control_rate", math.inf, "> 0")],
)  # fmt: skip
def test_out_of_range_numbers_say_the_range(field, value, expected):
    assert expected in _rejects(field, value)


def test_noise_entries_must_be_standard_deviations():
    with pytest.raises(ValueError) as info:
        Scenario(noise={"q": "a"})
    message = str(info.value)
    assert "Scenario.noise['q']" in message and "'a'" in message
    with pytest.raises(ValueError, match=r"Scenario\.noise\['v'\].*-1\.0"):
        Scenario(noise={"v": -1.0})
    _rejects("noise", [0.1, 0.2])
    assert Scenario(noise={"q": 1e-4}).noise == {"q": 1e-4, "v": 0.0}


# ---------------------------------------------------------- payload and failures
def test_payload_must_be_a_list_of_time_mass_pairs():
    message = _rejects("payload", 5)
    assert "(time s, mass kg)" in message
    for bad in ([("a", 1)], [(1.0,)], [(1.0, -1.0)], [(-1.0, 1.0)], [(1.0, math.nan)],
                [(True, 1.0)], [5.0]):  # fmt: skip
        with pytest.raises(ValueError) as info:
            Scenario(payload=bad)
        message = str(info.value)
        assert "Scenario.payload[0]" in message and repr(bad[0]) in message, message
        assert "time >= 0 and mass >= 0" in message


def test_payload_is_sorted_and_two_masses_at_one_time_are_rejected():
    sc = Scenario(payload=[[2, 0.0], (1.0, 1.5)])
    assert sc.payload == [(1.0, 1.5), (2.0, 0.0)]
    with pytest.raises(ValueError, match=r"Scenario\.payload has two masses at t = 1\.0 s"):
        Scenario(payload=[(1.0, 1.0), (1.0, 2.0)])


def test_muscle_failures_must_be_a_mapping_of_muscle_to_time():
    message = _rejects("muscle_failures", ["elbow_flexor"])
    assert "{muscle name: time s}" in message
    with pytest.raises(ValueError) as info:
        Scenario(muscle_failures={"elbow_flexor": "soon"})
    assert "Scenario.muscle_failures['elbow_flexor']" in str(info.value)
    assert "'soon'" in str(info.value)
    with pytest.raises(ValueError, match=r"Scenario\.muscle_failures\['elbow_flexor'\].*-1"):
        Scenario(muscle_failures={"elbow_flexor": -1})


def test_an_unknown_muscle_is_rejected_at_construction_not_in_simulate():
    with pytest.raises(ValueError) as info:
        Scenario(muscle_failures={"biceps": 1.0})
    message = str(info.value)
    assert "Scenario.muscle_failures" in message and "unknown muscle 'biceps'" in message
    assert all(name in message for name in MUSCLE_NAMES)
    with pytest.raises(ValueError, match="did you mean 'elbow_flexor'"):
        Scenario(muscle_failures={"elbow_flexer": 1.0})
    # the names Scenario accepts are exactly the muscles the presets build
    arm = Scenario().load_arm()
    for preset in PRESETS:
        assert load_muscles(arm, preset).names == MUSCLE_NAMES
    sc = Scenario(muscle_failures=dict.fromkeys(MUSCLE_NAMES, 1))
    assert sc.muscle_failures == dict.fromkeys(MUSCLE_NAMES, 1.0)


def test_muscle_preset_is_a_known_name_or_an_existing_toml_file(tmp_path):
    message = _rejects("muscle_preset", "nope")
    assert "'default'" in message and "'paper'" in message and ".toml" in message
    assert "did you mean 'paper'" in _rejects("muscle_preset", "papr")
    missing = str(tmp_path / "missing.toml")
    assert "no such muscle file" in _rejects("muscle_preset", missing)
    _rejects("muscle_preset", 3)
    path = data_file(PRESETS["paper"])
    sc = Scenario(muscle_preset=path)  # a Path is kept as its text (TOML has no path type)
    assert sc.muscle_preset == str(path)
    arm = sc.load_arm()
    np.testing.assert_array_equal(sc.load_muscles(arm).f_max, load_muscles(arm, "paper").f_max)


# -------------------------------------------------- lengths of the adaptation law
@pytest.mark.parametrize(
    ("field", "adaptation", "k"),
    [("gamma", "base", 5), ("gamma", "none", 5), ("gamma", "paper", 10),
     ("initial_estimates", "base", 5), ("initial_estimates", "none", 5),
     ("initial_estimates", "paper", 10), ("xi", "paper", 10)],
)  # fmt: skip
def test_per_estimate_vectors_must_match_the_adaptation_law(field, adaptation, k):
    for n in (2, 3, 5, 10, 11):
        values = [0.5] * n
        if n == k:
            assert getattr(Scenario(adaptation=adaptation, **{field: values}), field) == values
            continue
        with pytest.raises(ValueError) as info:
            Scenario(adaptation=adaptation, **{field: values})
        message = str(info.value)
        assert f"Scenario.{field}" in message and repr(values) in message
        assert f"needs {k} values" in message and f"adaptation={adaptation!r}" in message


def test_the_base_law_takes_one_xi_weight(arm):
    for adaptation in ("base", "none"):
        message = _rejects("xi", [1.0] * 5, adaptation=adaptation)
        assert "a number >= 0" in message
    # BaseAdaptation itself cannot take a vector xi
    with pytest.raises((TypeError, ValueError)):
        BaseAdaptation(arm.params, np.ones(5), xi=np.ones(5))


@pytest.mark.parametrize(("adaptation", "law", "k"), [("base", BaseAdaptation, 5),
                                                      ("paper", PaperAdaptation, 10)])  # fmt: skip
def test_the_accepted_lengths_are_the_ones_the_laws_take(arm, adaptation, law, k):
    gamma = [0.1 * (i + 1) for i in range(k)]
    estimates = [1.0 + i for i in range(k)]
    xi = gamma if adaptation == "paper" else 2.5
    # no projection box, so that the law keeps the estimates as given
    sc = Scenario(adaptation=adaptation, gamma=gamma, xi=xi, initial_estimates=estimates,
                  theta_bounds=None)  # fmt: skip
    built = make_adaptation(sc, arm)
    assert isinstance(built, law)
    np.testing.assert_array_equal(built.gamma, gamma)
    np.testing.assert_array_equal(built.xi, xi)
    np.testing.assert_array_equal(built.estimate, estimates)
    # a length Scenario rejects is one the law itself rejects
    with pytest.raises(ValueError):
        law(arm.params, np.ones(k + 1))
    with pytest.raises(ValueError):
        law(arm.params, np.ones(k), gamma=np.ones(k + 1))


# ------------------------------------------------------------ events after the end
def test_events_after_the_end_warn_with_the_event_and_the_duration():
    with pytest.warns(UserWarning) as record:
        sc = Scenario(duration=2.0, payload=[(5.0, 1.0)], muscle_failures={"elbow_flexor": 3.0})
    messages = [str(w.message) for w in record]
    assert any("Scenario.payload" in m and "(5.0 s, 1.0 kg)" in m and "2.0 s" in m
               for m in messages), messages  # fmt: skip
    assert any("Scenario.muscle_failures['elbow_flexor']" in m and "3.0 s" in m and "2.0 s" in m
               for m in messages), messages  # fmt: skip
    assert record[0].filename == __file__  # points at the caller, not at scenario.py
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        longer = sc.replace(duration=5.0)  # at t = duration exactly: the last sample
    assert longer.payload == [(5.0, 1.0)]


def test_a_file_with_a_late_event_warns_with_the_file(tmp_path):
    path = tmp_path / "late.toml"
    path.write_text("duration = 1.0\npayload = [[4.0, 0.5]]\n", encoding="utf-8")
    expected = r"late\.toml: Scenario\.payload event \(4\.0 s, 0\.5 kg\).*duration = 1\.0 s"
    with pytest.warns(UserWarning, match=expected):
        Scenario.load(path)


# ------------------------------------------------------------------------ files
def test_an_unknown_toml_key_names_the_file_the_key_and_close_matches(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text("contol_rate = 2000.0\nduration = 1.0\n", encoding="utf-8")
    with pytest.raises(ModelError) as info:
        Scenario.load(path)
    message = str(info.value)
    assert str(path) in message and "'contol_rate'" in message
    assert "did you mean 'control_rate'" in message
    # a dict (no file) keeps raising ValueError, with the same hint
    with pytest.raises(ValueError, match="did you mean 'Lambda'") as info:
        Scenario.from_dict({"lamda": 3.0})
    assert not isinstance(info.value, ModelError)


def test_a_bad_value_in_a_file_is_a_model_error_naming_the_file_field_and_value(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("Lambda = [1.0, 2.0, 3.0]\n", encoding="utf-8")
    with pytest.raises(ModelError) as info:
        Scenario.load(path)
    message = str(info.value)
    assert str(path) in message and "Scenario.Lambda" in message and "[1.0, 2.0, 3.0]" in message
    path.write_text("payload = 5\n", encoding="utf-8")
    with pytest.raises(ModelError, match=r"bad\.toml: Scenario\.payload must be a list"):
        Scenario.load(path)
    with pytest.raises(ModelError, match="a scenario must be a mapping"):
        Scenario._from_mapping([1, 2], "x.toml", ModelError)


def test_toml_round_trip_is_exact(tmp_path):
    sc = Scenario(
        q0=[0.1, -0.2], phi=[0.3, 0.4], gamma=[0.1, 0.2, 0.3, 0.4, 0.5],
        initial_estimates=[1.0, 2.0, 3.0, 4.0, 5.0], theta_bounds=None,
        payload=[(0.5, 1.0), (0.25, 0.3)], muscle_failures={"elbow_extensor": 0.7},
        noise={"q": 1e-5, "v": 1e-4}, seed=np.int64(11), control_rate=np.int64(2000),
    )  # fmt: skip
    back = Scenario.load(sc.save(tmp_path / "s.toml"))
    assert back == sc
    # the file holds exactly the normalised fields (tomllib, not our reader)
    raw = tomllib.loads((tmp_path / "s.toml").read_text(encoding="utf-8"))
    assert raw["payload"] == [[0.25, 0.3], [0.5, 1.0]]
    assert raw["theta_bounds"] == [] and "arm" not in raw
    assert raw["seed"] == 11 and raw["control_rate"] == 2000.0


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(1e-6, 1e6), min_size=2, max_size=2),
    st.floats(1e-3, 1e5),
    st.lists(st.tuples(st.floats(0, 10), st.floats(0, 5)), max_size=3,
             unique_by=lambda e: e[0]),
)  # fmt: skip
def test_toml_round_trip_is_exact_for_any_valid_floats(Lambda, rate, payload):
    sc = Scenario(Lambda=Lambda, control_rate=rate, payload=payload, duration=10.0)
    assert Scenario.from_toml(sc.to_toml()) == sc


def test_presets_are_valid_and_revalidate_to_themselves():
    for sc in (Scenario(), Scenario.paper(), Scenario.recommended()):
        again = sc.replace()
        again.validate()
        assert again == sc
    assert Scenario.paper().gamma == 0.0015 and Scenario.paper().theta_bounds is None
    assert Scenario.recommended().control_rate == 10000.0


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_scenario_files_load_with_the_values_they_hold(path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no late events in the shipped files either
        sc = Scenario.load(path)
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    for key, value in raw.items():
        got = getattr(sc, key)
        if key == "payload":
            got = [list(item) for item in got]
        assert got == value, key


def test_the_experiment_scenario_files_are_shipped():
    """Each experiment in force mode, and each with the reproduction in muscle mode."""
    experiments = ["muscle_failure", "noise", "payload"]
    muscle_mode = [f"{name}_muscle" for name in [*experiments, "reproduction"]]
    assert [p.stem for p in SHIPPED] == sorted(experiments + muscle_mode)
    for path in SHIPPED:
        expected = "muscle" if path.stem.endswith("_muscle") else "force"
        assert Scenario.load(path).actuation == expected, path.name


def test_an_imported_model_as_arm_is_refused_naming_the_field():
    """Scenario.arm takes a URDF; an .osim (or an imported muscle TOML) gets a message that
    says what an imported model works with, not a URDF parser's error."""
    for path in ("tests/data/arm26.osim", "out/arm26_muscles.toml"):
        with pytest.raises(ValueError, match=r"Scenario\.arm: .*closed loop runs on a planar"):
            Scenario(arm=path)
