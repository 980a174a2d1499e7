"""Activation dynamics (De Groote et al. 2016): closed-form step responses, the
separable integral of the published smooth form, and the excitation inverse
against a forward simulation through the plant's RK4 (``plant.rk4_step``).

Independent sources: closed forms of the separable ODE (by hand, below),
scipy's adaptive quadrature of dt = da / r(a), and the plant's integrator
with a numpy rate function written here from the published equation.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import quad

import biarticular
from biarticular.activation_dynamics import (
    DEFAULT_TAU_ACT,
    DEFAULT_TAU_DEACT,
    SMOOTHING,
    activation_rate,
    excitation_kernel,
    step_activation,
)
from biarticular.plant import rk4_step

T_A, T_D = DEFAULT_TAU_ACT, DEFAULT_TAU_DEACT


def published_rate(u, a, t_a=T_A, t_d=T_D, b=SMOOTHING):
    """Eq. (1)-(2) of De Groote et al. 2016, written out here from the paper."""
    f = 0.5 * np.tanh(b * (u - a))
    return (1.0 / (t_a * (0.5 + 1.5 * a)) * (f + 0.5)
            + (0.5 + 1.5 * a) / t_d * (-f + 0.5)) * (u - a)  # fmt: skip


def test_defaults_are_the_published_ones():
    assert (T_A, T_D, SMOOTHING) == (0.015, 0.060, 0.1)


def test_rate_is_the_published_equation(rng):
    u, a = rng.uniform(0, 1, 50), rng.uniform(0, 1, 50)
    np.testing.assert_allclose(activation_rate(u, a), published_rate(u, a), rtol=1e-14, atol=0)
    assert np.all(activation_rate(a, a) == 0.0)


def test_step_up_matches_the_closed_form_of_the_sharp_switch():
    """With a sharp switch (b -> inf) and u = 1 the rate is (1 - a) / (tau_a (1/2 + 3/2 a)):
    t(a) = tau_a (2 ln((1 - a0) / (1 - a)) - 3/2 (a - a0)) (separable, by hand)."""
    a0, h, steps = 0.05, 1e-5, 2000  # 20 ms: a reaches about 0.6, 1 - a >> 1 / b
    a = step_activation(np.array([a0]), np.array([1.0]), h, steps, smoothing=1e4)[0]
    t = T_A * (2.0 * math.log((1 - a0) / (1 - a)) - 1.5 * (a - a0))
    assert abs(t - h * steps) < 1e-10
    assert 0.5 < a < 0.8


def test_step_down_matches_the_closed_form_of_the_sharp_switch():
    """u = 0: a' = -(1/2 + 3/2 a) a / tau_d, so a / (1/2 + 3/2 a) decays as exp(-t / (2 tau_d))."""
    a0, h, steps = 0.9, 1e-5, 5000  # 50 ms
    a = step_activation(np.array([a0]), np.array([0.0]), h, steps, smoothing=1e4)[0]
    r = a0 / (0.5 + 1.5 * a0) * math.exp(-h * steps / (2.0 * T_D))
    assert a == pytest.approx(0.5 * r / (1.0 - 1.5 * r), abs=1e-10)


@pytest.mark.parametrize(("a0", "u"), [(0.0, 1.0), (0.1, 0.7), (1.0, 0.0), (0.8, 0.3)])
def test_step_response_of_the_smooth_form_matches_the_separable_integral(a0, u):
    """b = 0.1: t(a) = int_a0^a da / r(u, a), by adaptive quadrature."""
    h, steps = 1e-5, 3000
    a = step_activation(np.array([a0]), np.array([u]), h, steps)[0]
    t, _err = quad(lambda x: 1.0 / published_rate(u, x), a0, a, epsabs=1e-13, epsrel=1e-12)
    assert abs(t - h * steps) < 1e-9
    assert min(a0, u) <= a <= max(a0, u)


def test_per_muscle_time_constants_give_each_its_response():
    a = step_activation(np.zeros(2), np.ones(2), 1e-4, 100, tau_act=[0.01, 0.04])
    for k, t_a in enumerate((0.01, 0.04)):
        t, _ = quad(lambda x, t_a=t_a: 1.0 / published_rate(1.0, x, t_a), 0.0, a[k],
                    epsrel=1e-12)
        assert t == pytest.approx(0.01, abs=1e-9)


def _forward(a0, u, h, steps):
    """The plant's RK4 (``plant.rk4_step``) on (q, q', a) with the published rate (numpy):
    a free arm, the activations carried beside it."""
    arm = biarticular.load_arm(gravity=False)
    data = arm.model.createData()

    def stage(q, v, a):
        return np.zeros(2), published_rate(u, a)

    _, _, a = rk4_step(arm.model, data, np.zeros(2), np.zeros(2), h, stage, steps, activations=a0)
    return a


@pytest.mark.parametrize("substeps", [1, 4])
def test_excitation_inverse_reaches_its_target_in_a_forward_simulation(rng, substeps):
    n, dt = 40, 1e-3
    h = dt / substeps
    a0 = rng.uniform(0, 1, n)
    lo, hi = (step_activation(a0, np.full(n, x), h, substeps) for x in (0.0, 1.0))
    target = lo + rng.uniform(0.01, 0.99, n) * (hi - lo)  # reachable in one period
    u, reached, flags = np.empty(n), np.empty(n), np.empty(n, dtype=bool)
    saturated = excitation_kernel(a0, target, np.full(n, T_A), np.full(n, T_D), SMOOTHING, h,
                                  substeps, np.ones(n, dtype=bool), u, reached,
                                  flags)  # fmt: skip
    assert not flags.any()
    assert saturated == 0
    assert np.all((u >= 0) & (u <= 1))
    np.testing.assert_allclose(_forward(a0, u, h, substeps), target, rtol=0, atol=1e-13)
    np.testing.assert_allclose(reached, target, rtol=0, atol=1e-13)


def test_unreachable_targets_saturate_at_the_bounds(rng):
    n, h = 6, 1e-3
    a0 = rng.uniform(0.2, 0.8, n)
    target = np.where(np.arange(n) % 2 == 0, 1.0, 0.0)  # neither reachable in 1 ms
    u, reached, flags = np.empty(n), np.empty(n), np.empty(n, dtype=bool)
    alive = np.ones(n, dtype=bool)
    alive[-1] = False
    count = excitation_kernel(a0, target, np.full(n, T_A), np.full(n, T_D), SMOOTHING, h, 1,
                              alive, u, reached, flags)  # fmt: skip
    np.testing.assert_array_equal(flags, alive)
    np.testing.assert_array_equal(u, np.where(target[:] > 0, 1.0, 0.0) * alive)
    assert count == n - 1
    np.testing.assert_allclose(reached, _forward(a0, u, h, 1), rtol=0, atol=1e-15)


def test_rk4_map_error_against_the_exact_ode():
    """What the plant's RK4 at 1 kHz costs against the ODE itself (the stated error of
    using the integrated model as the inverse's model): below 1e-6 over one period."""
    a0, u, dt = 0.1, 1.0, 1e-3
    a = step_activation(np.array([a0]), np.array([u]), dt, 1)[0]
    t, _ = quad(lambda x: 1.0 / published_rate(u, x), a0, a, epsrel=1e-13)
    assert abs(t - dt) < 1e-6 * dt / 1e-3


@pytest.mark.parametrize(("field", "value"), [
    ("activation_time_constant", "0.0"), ("activation_time_constant", "-0.01"),
    ("deactivation_time_constant", "0"), ("deactivation_time_constant", "inf"),
    ("deactivation_time_constant", '"fast"'),
])
def test_bad_time_constants_in_the_muscle_file_name_file_muscle_and_field(arm, tmp_path, field,
                                                                          value):
    text = biarticular.model.data_file("muscles_default.toml").read_text()
    old = 'name = "elbow_flexor"\n'
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, old + f"{field} = {value}\n", 1))
    with pytest.raises(biarticular.ModelError, match=rf"'elbow_flexor': field '{field}'") as info:
        biarticular.load_muscles(arm, path)
    assert str(path) in str(info.value)


def test_time_constants_from_the_file_and_their_defaults(arm, tmp_path):
    default = biarticular.load_muscles(arm)
    np.testing.assert_array_equal(default.activation_time_constant, np.full(6, 0.015))
    np.testing.assert_array_equal(default.deactivation_time_constant, np.full(6, 0.060))
    text = biarticular.model.data_file("muscles_default.toml").read_text()
    old = 'name = "elbow_flexor"\n'
    path = tmp_path / "slow.toml"
    path.write_text(text.replace(old, old + "activation_time_constant = 0.03\n"
                                 "deactivation_time_constant = 0.09\n", 1))
    ms = biarticular.load_muscles(arm, path)
    i = ms.names.index("elbow_flexor")
    assert (ms.activation_time_constant[i], ms.deactivation_time_constant[i]) == (0.03, 0.09)


def test_checked_step_refuses_bad_input():
    with pytest.raises(ValueError, match="tau_act must be > 0"):
        step_activation([0.1], [0.5], 1e-3, tau_act=0.0)
    with pytest.raises(ValueError, match="h must be a step > 0"):
        step_activation([0.1], [0.5], -1e-3)
    with pytest.raises(ValueError, match="u must have the shape"):
        step_activation([0.1, 0.2], [0.5], 1e-3)


def test_pinocchio_is_the_plant_of_the_forward_check():
    # the forward check above runs through the real Pinocchio model (a sanity guard)
    arm = biarticular.load_arm(gravity=False)
    assert isinstance(arm.model, pin.Model)
