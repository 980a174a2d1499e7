"""``biarticular.hill`` against the published De Groote et al. (2016) curves, typed here.

Source: F. De Groote, A. L. Kinney, A. V. Rao, B. J. Fregly, "Evaluation of
direct collocation optimal control problem formulations for solving the muscle
redundancy problem", Ann. Biomed. Eng. 44(10):2922-2936, 2016, supplementary
eq. S1-S4; full-precision constants as in OpenSim's ``DeGrooteFregly2016Muscle``
(opensim-core, OpenSim/Actuators/DeGrooteFregly2016Muscle.h), whose d1, d4 are
re-solved so that f_V(-1) = 0 and f_V(0) = 1 hold exactly (docs/hill.md).

Nothing here reads the module's constants to build an expected value: the
constants, the curve formulas and a few values worked out by hand are literals
of this file. The passive curve is the published, unshifted one (docs/hill.md
"Passive curve"): f_PE(l) = (exp(kPE (l - 1) / e0) - 1) / (exp(kPE) - 1).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biarticular import hill

# Active force-length, eq. S2: (b1i, b2i, b3i, b4i), i = 1, 2, 3.
B = (
    (0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
    (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
    (0.1, 1.0, 0.353553390593274, 0.0),
)
# As printed in the supplement (3 digits).
B_PRINTED = (
    (0.815, 1.055, 0.162, 0.063),
    (0.433, 0.717, -0.030, 0.200),
    (0.100, 1.000, 0.354, 0.000),
)
# Passive force-length, eq. S3.
KPE, E0 = 4.0, 0.6
# Force-velocity, eq. S4: d2, d3 as printed; d1, d4 re-solved (printed: -0.318, 0.886).
D = (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912)
D_PRINTED = (-0.318, -8.149, -0.374, 0.886)


def f_l(x):
    return sum(b1 * np.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2) for b1, b2, b3, b4 in B)


def f_pe(x):
    return (np.exp(KPE * (x - 1.0) / E0) - 1.0) / (math.exp(KPE) - 1.0)


def f_v(v, d=D):
    d1, d2, d3, d4 = d
    return d1 * np.log(d2 * v + d3 + np.sqrt((d2 * v + d3) ** 2 + 1.0)) + d4


def test_module_constants_are_the_published_ones():
    assert hill.ACTIVE_FORCE_LENGTH_PARAMS == B
    assert hill.PASSIVE_KPE == 4.0
    assert hill.PASSIVE_E0 == 0.6
    assert hill.FORCE_VELOCITY_PARAMS == D
    # the full-precision values round to the printed ones (b33 = sqrt(0.5) / 2)
    for full, printed in zip(B, B_PRINTED, strict=True):
        np.testing.assert_allclose(full, printed, rtol=0, atol=5e-4)
    assert B[2][2] == pytest.approx(math.sqrt(0.5) / 2, abs=1e-15)
    assert D[1:3] == D_PRINTED[1:3]


def test_curves_equal_the_published_formulas():
    x = np.linspace(0.2, 1.8, 1601)
    np.testing.assert_allclose(hill.active_force_length(x), f_l(x), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(hill.passive_force_length(x), f_pe(x), rtol=1e-12, atol=1e-15)
    v = np.linspace(-1.0, 1.0, 2001)
    np.testing.assert_allclose(hill.force_velocity(v), f_v(v), rtol=1e-14, atol=1e-15)
    f = np.linspace(0.0, 1.79, 180)
    # inverse as in OpenSim (the supplement misses the "- d3"): v = (sinh((f - d4) / d1) - d3) / d2
    d1, d2, d3, d4 = D
    want = (np.sinh((f - d4) / d1) - d3) / d2
    np.testing.assert_allclose(hill.force_velocity_inverse(f), want, rtol=1e-14, atol=1e-15)


def test_passive_curve_by_hand():
    # f_PE(1) = 0 and f_PE(1 + e0) = 1 by construction of eq. S3
    assert hill.passive_force_length(1.0) == 0.0
    assert hill.passive_force_length(1.6) == pytest.approx(1.0, rel=1e-14)
    # f_PE(1.3) = (e^2 - 1) / (e^4 - 1) = 1 / (1 + e^2)
    assert hill.passive_force_length(1.3) == pytest.approx(0.11920292202211757, rel=1e-13)
    # f_PE(0.7) = (e^-2 - 1) / (e^4 - 1): slightly negative below the optimum (unshifted)
    assert hill.passive_force_length(0.7) == pytest.approx(-0.016132361214495138, rel=1e-13)
    # floor as l -> 0 (almost reached at 0): -1 / (e^4 - 1)
    assert hill.passive_force_length(-5.0) == pytest.approx(-0.01865736036377405, rel=1e-6)
    # slope at the optimum: (kPE / e0) / (e^4 - 1)
    assert hill.passive_force_length_derivative(1.0) == pytest.approx(0.12438240242516035,
                                                                      rel=1e-13)  # fmt: skip


def test_active_and_force_velocity_anchors():
    # b11 was chosen so that the active curve is 1 at the optimal length
    assert hill.active_force_length(1.0) == pytest.approx(1.0, abs=1e-9)
    # its peak, slightly above l = 1, is barely above 1
    x = np.linspace(0.9, 1.1, 20001)
    f = hill.active_force_length(x)
    assert 1.0 < f.max() < 1.002
    assert 1.005 < x[np.argmax(f)] < 1.02
    # force-velocity: isometric 1, maximum shortening 0, eccentric plateau 1.794
    assert hill.force_velocity(0.0) == pytest.approx(1.0, abs=1e-13)
    assert hill.force_velocity(-1.0) == pytest.approx(0.0, abs=1e-13)
    assert hill.force_velocity(1.0) == pytest.approx(1.794, abs=5e-4)
    # the printed d1, d4 miss the anchors by a few 1e-3: the refinement is real
    assert abs(f_v(0.0, D_PRINTED) - 1.0) > 1e-3


def test_force_from_activation_is_eq_S1_with_these_curves():
    """F = F_max (a f_L f_V + f_PE) cos(alpha), rigid tendon, constant-thickness pennation."""
    f_max = np.array([800.0, 500.0, 300.0])
    l_opt = np.array([0.10, 0.12, 0.08])
    l_s = np.array([0.05, 0.20, 0.10])
    alpha0 = np.array([0.0, 0.2, 0.4])
    v_max = 10.0 * l_opt
    m = hill.MuscleProperties(f_max=f_max, optimal_fiber_length=l_opt, tendon_slack_length=l_s,
                              pennation_angle=alpha0)  # fmt: skip
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.uniform(0.0, 1.0, 3)
        length = l_s + l_opt * rng.uniform(0.6, 1.4, 3)
        velocity = v_max * rng.uniform(-0.8, 0.8, 3)
        along = length - l_s
        l_m = np.sqrt(along**2 + (l_opt * np.sin(alpha0)) ** 2)
        cos_a = along / l_m
        l_n, v_n = l_m / l_opt, velocity * cos_a / v_max
        want = f_max * (a * f_l(l_n) * f_v(v_n) + f_pe(l_n)) * cos_a
        np.testing.assert_allclose(hill.force_from_activation(a, length, velocity, m), want,
                                   rtol=1e-12, atol=1e-9)  # fmt: skip
