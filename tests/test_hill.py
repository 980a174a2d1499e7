"""Hill model of De Groote et al. 2016 against the publication, calculus and geometry."""

from __future__ import annotations

import numpy as np
import pytest

from biarticular import hill
from biarticular.hill import MuscleProperties

# The constants as printed in the supplement of De Groote et al. 2016 (3-4 digits):
# an independent source for the full-precision values the module uses.
PRINTED_B = (
    (0.815, 1.055, 0.162, 0.063),
    (0.433, 0.717, -0.030, 0.200),
    (0.100, 1.000, 0.354, 0.000),
)
PRINTED_D = (-0.318, -8.149, -0.374, 0.886)


def printed_f_l(x):
    return sum(b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2)
               for b1, b2, b3, b4 in PRINTED_B)


def printed_f_v(v):
    d1, d2, d3, d4 = PRINTED_D
    return d1 * np.log(d2 * v + d3 + np.sqrt((d2 * v + d3) ** 2 + 1)) + d4


def six(alpha0=None):
    return MuscleProperties(
        f_max=np.array([800.0, 800.0, 600.0, 600.0, 400.0, 500.0]),
        optimal_fiber_length=np.array([0.10, 0.12, 0.11, 0.09, 0.13, 0.10]),
        tendon_slack_length=np.array([0.05, 0.04, 0.10, 0.12, 0.20, 0.19]),
        pennation_angle=alpha0,
        names=("shoulder_flexor", "shoulder_extensor", "elbow_flexor", "elbow_extensor",
               "biarticular_flexor", "biarticular_extensor"),
    )


# --------------------------------------------------------------------------- curves


def test_active_force_length_matches_published_constants_and_peaks_at_one():
    x = np.linspace(0.3, 1.8, 1501)
    f = hill.active_force_length(x)
    # Rounding of the printed constants moves the curve by at most ~1e-2.
    assert np.max(np.abs(f - printed_f_l(x))) < 1.5e-2
    assert hill.active_force_length(1.0) == pytest.approx(1.0, abs=1e-4)
    assert abs(x[np.argmax(f)] - 1.0) < 0.02
    assert np.all(f > 0)
    # Rising limb below the optimum, falling limb above it.
    assert np.all(np.diff(f[x < 0.95]) > 0)
    assert np.all(np.diff(f[x > 1.05]) < 0)


def test_passive_force_length_published_points_and_monotone():
    assert hill.passive_force_length(1.0) == 0.0
    assert hill.passive_force_length(1.0 + hill.PASSIVE_E0) == pytest.approx(1.0, rel=1e-14)
    x = np.linspace(0.2, 1.8, 801)
    assert np.all(np.diff(hill.passive_force_length(x)) > 0)
    # Published form: the floor is -1 / (e^kPE - 1).
    assert hill.passive_force_length(0.0) == pytest.approx(
        (np.exp(-hill.PASSIVE_KPE / hill.PASSIVE_E0) - 1) / (np.exp(hill.PASSIVE_KPE) - 1))


def test_force_velocity_passes_through_its_anchor_points():
    assert hill.force_velocity(0.0) == pytest.approx(1.0, abs=1e-13)
    assert hill.force_velocity(-1.0) == pytest.approx(0.0, abs=1e-13)
    v = np.linspace(-1.0, 1.0, 2001)
    f = hill.force_velocity(v)
    assert np.all(np.diff(f) > 0)
    # Eccentric plateau of about 1.8 F_max (De Groote et al. Fig. S1).
    assert 1.7 < f[-1] < 1.9
    # The printed 3-digit d1, d4 miss the anchors by ~1e-2 (why the module uses
    # OpenSim's refined pair); otherwise the curves agree to that level.
    assert np.max(np.abs(f - printed_f_v(v))) < 1.5e-2
    assert abs(printed_f_v(-1.0)) > 1e-3


def test_force_velocity_inverse_round_trip():
    v = np.linspace(-1.2, 1.2, 241)
    np.testing.assert_allclose(hill.force_velocity_inverse(hill.force_velocity(v)), v, atol=1e-12)
    f = np.linspace(0.0, 1.79, 100)
    np.testing.assert_allclose(hill.force_velocity(hill.force_velocity_inverse(f)), f, atol=1e-12)


@pytest.mark.parametrize(
    ("curve", "derivative", "lo", "hi"),
    [
        (hill.active_force_length, hill.active_force_length_derivative, 0.4, 1.8),
        (hill.passive_force_length, hill.passive_force_length_derivative, 0.2, 1.8),
        (hill.force_velocity, hill.force_velocity_derivative, -1.0, 1.0),
    ],
)
def test_derivatives_match_central_differences(curve, derivative, lo, hi):
    x = np.linspace(lo, hi, 97)
    h = 1e-6
    fd = (curve(x + h) - curve(x - h)) / (2 * h)
    np.testing.assert_allclose(derivative(x), fd, rtol=1e-6, atol=1e-7)


# --------------------------------------------------------------------------- muscles


def test_force_at_optimal_length_isometric_is_a_times_f_max():
    m = six()
    length = m.tendon_slack_length + m.optimal_fiber_length
    a = np.array([0.0, 0.1, 0.3, 0.5, 0.9, 1.0])
    force = hill.force_from_activation(a, length, np.zeros(6), m)
    np.testing.assert_allclose(force, a * m.f_max * hill.active_force_length(1.0), rtol=1e-14,
                               atol=1e-9)


def test_pennation_geometry():
    alpha0 = np.deg2rad([0.0, 5.0, 10.0, 15.0, 20.0, 25.0])
    m = six(alpha0)
    # Fibre at l_opt: the tendon-direction projection is l_opt cos(alpha0).
    length = m.tendon_slack_length + m.optimal_fiber_length * np.cos(alpha0)
    s = hill.fiber_state(length, np.zeros(6), m)
    np.testing.assert_allclose(s.l_norm, 1.0, rtol=1e-14)
    np.testing.assert_allclose(s.cos_pennation, np.cos(alpha0), rtol=1e-14)
    force = hill.force_from_activation(np.ones(6), length, np.zeros(6), m)
    np.testing.assert_allclose(force, m.f_max * hill.active_force_length(1.0) * np.cos(alpha0),
                               rtol=1e-14)
    # Rigid tendon: fibre velocity is the time derivative of the fibre length.
    v_mt, dt = np.full(6, 0.05), 1e-7
    fd = (hill.fiber_state(length + v_mt * dt, np.zeros(6), m).fiber_length
          - hill.fiber_state(length - v_mt * dt, np.zeros(6), m).fiber_length) / (2 * dt)
    np.testing.assert_allclose(hill.fiber_state(length, v_mt, m).fiber_velocity, fd, rtol=1e-7)


def test_default_max_contraction_velocity_is_ten_optimal_lengths_per_second():
    m = six()
    length = m.tendon_slack_length + m.optimal_fiber_length
    s = hill.fiber_state(length, -10.0 * m.optimal_fiber_length, m)
    np.testing.assert_allclose(s.v_norm, -1.0, rtol=1e-14)


@pytest.mark.parametrize("alpha0", [None, np.deg2rad([3.0, 0.0, 12.0, 8.0, 0.0, 20.0])])
def test_activation_force_round_trip(rng, alpha0):
    m = six(alpha0)
    n = 200
    l_norm = rng.uniform(0.5, 1.5, (n, 6))
    cos_guess = np.cos(m.pennation_angle) if alpha0 is not None else 1.0
    length = m.tendon_slack_length + l_norm * m.optimal_fiber_length * cos_guess
    velocity = rng.uniform(-0.8, 0.8, (n, 6)) * 10 * m.optimal_fiber_length
    a = rng.uniform(0.0, 1.0, (n, 6))
    force = hill.force_from_activation(a, length, velocity, m)
    back = hill.activation_from_force(force, length, velocity, m)
    np.testing.assert_allclose(back, a, atol=1e-12)
    np.testing.assert_allclose(hill.force_from_activation(back, length, velocity, m), force,
                               rtol=1e-12, atol=1e-9)


def test_activation_outside_unit_interval_is_returned_unclipped():
    m = six()
    length = m.tendon_slack_length + 1.3 * m.optimal_fiber_length  # passive force > 0
    zero_v = np.zeros(6)
    full = hill.force_from_activation(np.ones(6), length, zero_v, m)
    passive = hill.force_from_activation(np.zeros(6), length, zero_v, m)
    assert np.all(passive > 0)
    a_hi = hill.activation_from_force(1.5 * full, length, zero_v, m)
    a_lo = hill.activation_from_force(0.5 * passive, length, zero_v, m)
    assert np.all(a_hi > 1) and np.all(a_lo < 0)
    assert np.all(np.isfinite(a_hi)) and np.all(np.isfinite(a_lo))
    # Linear in force, so an exact value is known without the module's formula:
    np.testing.assert_allclose(a_hi, 1.0 + 0.5 * (full / (full - passive)), rtol=1e-12)


def test_disabled_muscle_gets_zero_activation_for_zero_force():
    m = six()
    f_max = m.f_max.copy()
    f_max[2] = 0.0
    m0 = MuscleProperties(f_max, m.optimal_fiber_length, m.tendon_slack_length, names=m.names)
    length = m.tendon_slack_length + m.optimal_fiber_length
    force = np.array([100.0, 50.0, 0.0, 20.0, 10.0, 5.0])
    a = hill.activation_from_force(force, length, np.zeros(6), m0)
    assert a[2] == 0.0
    force[2] = 1.0
    with pytest.raises(ValueError, match="elbow_flexor is disabled"):
        hill.activation_from_force(force, length, np.zeros(6), m0)


# --------------------------------------------------------------------------- bad input


def test_state_without_active_force_raises_naming_the_muscle():
    m = six()
    length = m.tendon_slack_length + m.optimal_fiber_length
    velocity = np.zeros(6)
    velocity[4] = -10.0 * m.optimal_fiber_length[4]  # maximum shortening velocity: f_V = 0
    with pytest.raises(ValueError, match="biarticular_flexor cannot produce active force"):
        hill.activation_from_force(np.full(6, 10.0), length, velocity, m)


def test_slack_tendon_raises_naming_the_muscle():
    m = six()
    length = m.tendon_slack_length + m.optimal_fiber_length
    length[3] = m.tendon_slack_length[3] - 0.01
    with pytest.raises(ValueError, match=r"elbow_extensor.*tendon slack length"):
        hill.force_from_activation(np.ones(6), length, np.zeros(6), m)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"activation": np.ones(5)}, r"activation must have shape \(\.\.\., 6\)"),
        ({"length": np.full(6, np.nan)}, "length has a non-finite entry"),
        ({"velocity": "fast"}, "velocity must be a numeric array"),
    ],
)
def test_bad_arrays_name_the_argument(kwargs, match):
    m = six()
    args = {"activation": np.ones(6), "length": m.tendon_slack_length + m.optimal_fiber_length,
            "velocity": np.zeros(6)}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        hill.force_from_activation(args["activation"], args["length"], args["velocity"], m)


def test_bad_muscle_parameters_name_field_and_muscle():
    m = six()
    with pytest.raises(ValueError, match="optimal_fiber_length of elbow_flexor"):
        MuscleProperties(m.f_max, np.array([0.1, 0.1, -0.1, 0.1, 0.1, 0.1]),
                         m.tendon_slack_length, names=m.names)
    with pytest.raises(ValueError, match=r"tendon_slack_length must have shape \(6,\)"):
        MuscleProperties(m.f_max, m.optimal_fiber_length, np.ones(5))
    with pytest.raises(ValueError, match="pennation_angle of muscle 1"):
        MuscleProperties(m.f_max, m.optimal_fiber_length, m.tendon_slack_length,
                         pennation_angle=np.array([0, 2.0, 0, 0, 0, 0]))

    class NoSlack:
        f_max = m.f_max
        optimal_fiber_length = m.optimal_fiber_length

    with pytest.raises(ValueError, match="no attribute 'tendon_slack_length'"):
        hill.force_from_activation(np.ones(6), np.ones(6), np.zeros(6), NoSlack())


def test_curves_reject_nan():
    with pytest.raises(ValueError, match="l_norm has a non-finite entry"):
        hill.active_force_length([1.0, np.nan])


def test_real_muscle_set_round_trip(arm):
    import biarticular

    muscles = biarticular.load_muscles(arm)
    rng = np.random.default_rng(7)
    q = rng.uniform(arm.q_min, arm.q_max, (50, 2))
    v = rng.uniform(-2.0, 2.0, (50, 2))
    length, velocity = muscles.lengths(q), muscles.velocities(q, v)
    a = rng.uniform(0.0, 1.0, (50, 6))
    force = hill.force_from_activation(a, length, velocity, muscles)
    np.testing.assert_allclose(hill.activation_from_force(force, length, velocity, muscles), a,
                               atol=1e-10)
    # Zero activation leaves only the passive force, which is >= -1.9 % of F_max.
    passive = hill.force_from_activation(np.zeros(6), length, velocity, muscles)
    assert np.all(passive >= -0.0187 * muscles.f_max)


# --------------------------------------------------------------------------- OpenSim's form


def opensim_f_pe(x, e0=0.6, k_pe=4.0, l_min=0.2):
    """OpenSim's passive curve written out (DeGrooteFregly2016Muscle.h,
    calcPassiveForceMultiplier): (exp(kPE (x - 1) / e0) - c) / (exp(kPE) - c),
    c = exp(kPE (l_min - 1) / e0), l_min = 0.2."""
    c = np.exp(k_pe * (l_min - 1.0) / e0)
    return (np.exp(k_pe * (x - 1.0) / e0) - c) / (np.exp(k_pe) - c)


def test_opensim_passive_form_is_the_written_out_formula_and_its_anchors():
    x = np.linspace(0.0, 2.0, 401)
    np.testing.assert_allclose(hill.passive_force_length(x, form="opensim"), opensim_f_pe(x),
                               rtol=1e-14, atol=1e-16)
    assert abs(float(hill.passive_force_length(0.2, form="opensim"))) < 1e-16
    np.testing.assert_allclose(hill.passive_force_length(1.6, form="opensim"), 1.0, rtol=1e-14)
    # (exp - 1)/(e^4 - 1) against (exp - c)/(e^4 - c): OpenSim's curve lies about 0.018 above
    # the published one up to the optimal length, crosses it at l~ = 1.6 (both 1) and is
    # below it beyond
    published = (np.exp(4.0 * (x - 1.0) / 0.6) - 1.0) / (np.exp(4.0) - 1.0)
    np.testing.assert_allclose(hill.passive_force_length(x), published, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(hill.passive_force_length(x, form="degroote2016"), published,
                               rtol=1e-12, atol=1e-15)
    gap = opensim_f_pe(x) - published
    short = (x >= 0.2) & (x <= 1.0)
    assert np.all((gap[short] > 0.0182) & (gap[short] < 0.0186))
    assert np.all(gap[x < 1.6 - 1e-9] > 0) and np.all(gap[x > 1.6 + 1e-9] < 0)
    h = 1e-6
    fd = (opensim_f_pe(x + h) - opensim_f_pe(x - h)) / (2 * h)
    np.testing.assert_allclose(hill.passive_force_length_derivative(x, form="opensim"), fd,
                               rtol=1e-7)
    with pytest.raises(ValueError, match="passive form must be one of 'degroote2016', 'opensim'"):
        hill.passive_force_length(1.0, form="thelen")


def test_force_with_pennation_is_eq_s1_written_out(rng):
    """F = a F_max f_L f_V cos(alpha) + F_max f_PE cos(alpha), with the constant-thickness
    fibre typed here: width w = l_opt sin(alpha0), l_M = hypot(L - l_s, w),
    cos(alpha) = (L - l_s) / l_M, v_M = v_MT cos(alpha); both passive forms."""
    alpha0 = np.deg2rad([0.0, 7.0, 12.0, 20.0, 30.0, 45.0])
    n = 300
    for form in hill.PASSIVE_FORMS:
        base = six(alpha0)
        m = MuscleProperties(base.f_max, base.optimal_fiber_length, base.tendon_slack_length,
                             pennation_angle=alpha0, names=base.names, passive_form=form)
        along = rng.uniform(0.4, 1.6, (n, 6)) * m.optimal_fiber_length
        length, velocity = m.tendon_slack_length + along, rng.uniform(-0.5, 0.5, (n, 6))
        a = rng.uniform(0.0, 1.0, (n, 6))
        width = m.optimal_fiber_length * np.sin(alpha0)
        l_m = np.hypot(along, width)
        cos_a = along / l_m
        l_norm, v_norm = l_m / m.optimal_fiber_length, velocity * cos_a / (
            10.0 * m.optimal_fiber_length)
        f_pe = opensim_f_pe(l_norm) if form == "opensim" else (
            np.exp(4.0 * (l_norm - 1.0) / 0.6) - 1.0) / (np.exp(4.0) - 1.0)
        want = (a * m.f_max * printed_f_l(l_norm) * printed_f_v(v_norm) * cos_a
                + m.f_max * f_pe * cos_a)
        got = hill.force_from_activation(a, length, velocity, m)
        # the printed 3-4 digit constants: f_L to 2e-3, f_V to 1.5e-2 (test above)
        np.testing.assert_allclose(got, want, rtol=0, atol=0.02 * m.f_max.max())
        exact = (a * m.f_max * hill.active_force_length(l_norm) * hill.force_velocity(v_norm)
                 * cos_a + m.f_max * hill.passive_force_length(l_norm, form) * cos_a)
        np.testing.assert_allclose(got, exact, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(hill.isometric_capacity(length, m),
                                   m.f_max * hill.active_force_length(l_norm) * cos_a, rtol=1e-13)
        np.testing.assert_allclose(hill.passive_force(length, m),
                                   m.f_max * f_pe * cos_a, rtol=1e-10, atol=1e-9)
        back = hill.activation_from_force(got, length, velocity, m)
        np.testing.assert_allclose(back, a, atol=1e-11)


def test_passive_form_of_a_muscle_set_is_checked():
    base = six()
    with pytest.raises(ValueError, match="passive_form must be one of"):
        MuscleProperties(base.f_max, base.optimal_fiber_length, base.tendon_slack_length,
                         passive_form="published")


def test_muscle_set_passive_form_follows_load_muscles(arm):
    import biarticular

    ours = biarticular.load_muscles(arm)
    theirs = biarticular.load_muscles(arm, passive_form="opensim")
    assert ours.passive_form == "degroote2016" and theirs.passive_form == "opensim"
    q = np.radians([[10.0, 20.0], [60.0, 120.0]])
    length = ours.lengths(q)
    l_norm = (length - ours.tendon_slack_length) / ours.optimal_fiber_length
    gap = hill.passive_force(length, theirs) - hill.passive_force(length, ours)
    want = ours.f_max * (opensim_f_pe(l_norm) - hill.passive_force_length(l_norm))
    np.testing.assert_allclose(gap, want, rtol=1e-10)
    with pytest.raises(ValueError, match="passive_form must be one of"):
        biarticular.load_muscles(arm, passive_form="Opensim")


# --------------------------------------------------------------------------- OpenSim itself


def test_curves_and_force_agree_with_opensim():
    """Against OpenSim's own DeGrooteFregly2016Muscle (skipped without the opensim package):
    its curves, and the tendon force of a rigid-tendon, pennated muscle on a slider,
    whose path length is the slider's coordinate."""
    osim = pytest.importorskip("opensim")
    dgf = osim.DeGrooteFregly2016Muscle()
    x = np.linspace(0.2, 1.8, 33)
    v = np.linspace(-1.0, 1.0, 21)
    np.testing.assert_allclose([dgf.calcPassiveForceMultiplier(float(k)) for k in x],
                               hill.passive_force_length(x, form="opensim"), rtol=1e-13,
                               atol=1e-15)
    np.testing.assert_allclose([dgf.calcActiveForceLengthMultiplier(float(k)) for k in x],
                               hill.active_force_length(x), rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose([dgf.calcForceVelocityMultiplier(float(k)) for k in v],
                               hill.force_velocity(v), rtol=1e-13, atol=1e-15)

    model = osim.Model()
    body = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(1))
    model.addBody(body)
    slider = osim.SliderJoint("slider", model.getGround(), body)
    model.addJoint(slider)
    muscle = osim.DeGrooteFregly2016Muscle()
    muscle.setName("muscle")
    muscle.set_max_isometric_force(800.0)
    muscle.set_optimal_fiber_length(0.1)
    muscle.set_tendon_slack_length(0.2)
    muscle.set_pennation_angle_at_optimal(0.3)
    muscle.set_max_contraction_velocity(10.0)  # optimal fibre lengths per second
    muscle.set_ignore_tendon_compliance(True)
    muscle.addNewPathPoint("origin", model.getGround(), osim.Vec3(0))
    muscle.addNewPathPoint("insertion", body, osim.Vec3(0))
    model.addForce(muscle)
    state = model.initSystem()
    ours = MuscleProperties(np.array([800.0]), np.array([0.1]), np.array([0.2]),
                            max_contraction_velocity=np.array([1.0]),
                            pennation_angle=np.array([0.3]), passive_form="opensim")
    coordinate = slider.getCoordinate()
    for length, velocity, a in [(0.29, 0.1, 0.4), (0.33, -0.3, 0.9), (0.27, 0.0, 0.05),
                                (0.35, 0.6, 1.0)]:
        coordinate.setValue(state, length)
        coordinate.setSpeedValue(state, velocity)
        muscle.setActivation(state, a)
        model.realizeDynamics(state)
        assert muscle.getLength(state) == pytest.approx(length, abs=1e-15)
        got = hill.force_from_activation(np.array([a]), np.array([length]), np.array([velocity]),
                                         ours)
        np.testing.assert_allclose(got, muscle.getTendonForce(state), rtol=1e-12)
        s = hill.fiber_state(np.array([length]), np.array([velocity]), ours)
        np.testing.assert_allclose(s.fiber_length, muscle.getFiberLength(state), rtol=1e-13)
        np.testing.assert_allclose(s.cos_pennation, muscle.getCosPennationAngle(state),
                                   rtol=1e-13)
