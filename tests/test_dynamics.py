"""Closed forms of biarticular.dynamics against Pinocchio, batch shapes, bad arrays."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import biarticular
from biarticular import dynamics as dyn
from biarticular.verification import pinocchio_mass_matrix, theta_from_dynamic_parameters

ATOL = 1e-10
ARM = biarticular.load_arm()
PENDULUM = biarticular.load_arm(
    biarticular.example_robot_urdf("double_pendulum_description/urdf/double_pendulum_simple.urdf")
)


def joint_vectors(lo, hi):
    return st.tuples(
        st.floats(lo[0], hi[0], allow_nan=False), st.floats(lo[1], hi[1], allow_nan=False)
    ).map(np.array)


def states(arm):
    return st.tuples(
        joint_vectors(arm.q_min, arm.q_max),
        joint_vectors((-10, -10), (10, 10)),
        joint_vectors((-50, -50), (50, 50)),
        joint_vectors((-10, -10), (10, 10)),
        joint_vectors((-50, -50), (50, 50)),
    )


def pin_reference(arm, q, v, a):
    model, data = arm.model, arm.data
    return {
        "H": pinocchio_mass_matrix(arm, q),
        "C": np.array(pin.computeCoriolisMatrix(model, data, q, v)),
        "G": np.array(pin.computeGeneralizedGravity(model, data, q)),
        "nle": np.array(pin.nonLinearEffects(model, data, q, v)),
        "tau": np.array(pin.rnea(model, data, q, v, a)),
    }


@pytest.mark.parametrize("arm", [ARM, PENDULUM], ids=["paper_arm", "double_pendulum_simple"])
@settings(max_examples=150, deadline=None)
@given(state=st.data())
def test_closed_forms_equal_pinocchio(arm, state):
    q, v, a, vr, ar = state.draw(states(arm))
    p = arm.params
    ref = pin_reference(arm, q, v, a)
    np.testing.assert_allclose(dyn.mass_matrix(p, q), ref["H"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(
        dyn.coriolis_matrix(p, q, v, "christoffel"), ref["C"], rtol=0, atol=ATOL
    )
    np.testing.assert_allclose(
        dyn.coriolis_matrix(p, q, v, "paper") @ v, ref["nle"] - ref["G"], rtol=0, atol=ATOL
    )
    np.testing.assert_allclose(dyn.gravity_torque(p, q), ref["G"], rtol=0, atol=ATOL)
    np.testing.assert_allclose(dyn.inverse_dynamics(p, q, v, a), ref["tau"], rtol=0, atol=ATOL)
    S, P = dyn.paper_regressor(v, a), dyn.matrix_entries(p, q, v)
    np.testing.assert_allclose(S @ P, ref["tau"], rtol=0, atol=ATOL)
    theta = dyn.base_parameters(p)
    np.testing.assert_allclose(
        dyn.base_regressor(p, q, v, a) @ theta, ref["tau"], rtol=0, atol=ATOL
    )
    tau_r = ref["H"] @ ar + ref["C"] @ vr + ref["G"]
    np.testing.assert_allclose(
        dyn.slotine_li_regressor(p, q, v, vr, ar) @ theta, tau_r, rtol=0, atol=ATOL
    )


@pytest.mark.parametrize("arm", [ARM, PENDULUM], ids=["paper_arm", "double_pendulum_simple"])
def test_base_parameters_equal_the_map_of_pinocchio_standard_parameters(arm):
    pi = np.concatenate([arm.model.inertias[j].toDynamicParameters() for j in (1, 2)])
    np.testing.assert_allclose(
        theta_from_dynamic_parameters(arm, pi), dyn.base_parameters(arm.params), rtol=0, atol=1e-14
    )
    # and Pinocchio's own regressor times pi is our regressor times theta
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, v, a = rng.uniform(-2, 2, (3, 2))
        Ypin = pin.computeJointTorqueRegressor(arm.model, arm.data, q, v, a)
        np.testing.assert_allclose(
            Ypin @ pi,
            dyn.base_regressor(arm.params, q, v, a) @ dyn.base_parameters(arm.params),
            rtol=0,
            atol=ATOL,
        )


def test_inertia_uses_com_distance_not_segment_length():
    # docs/equations.md#inertia-matrix: J_i = m_i c_i^2 + I_i. At q2 = pi/2 the coupling vanishes,
    # so H22 = J2 and H11 = J1 + J2 + m2 d1^2 with Table 1's numbers typed here.
    J1 = 1.98 * 0.1626**2 + 0.011
    J2 = 1.18 * 0.1230**2 + 0.006
    H = dyn.mass_matrix(ARM.params, np.array([0.3, np.pi / 2]))
    assert H[1, 1] == pytest.approx(J2, abs=1e-15)
    assert H[0, 0] == pytest.approx(J1 + J2 + 1.18 * 0.2817**2, abs=1e-15)
    Hpin = pinocchio_mass_matrix(ARM, np.array([0.3, np.pi / 2]))
    assert Hpin[0, 0] == pytest.approx(J1 + J2 + 1.18 * 0.2817**2, abs=1e-12)
    # the paper's printed J_i = m_i d_i^2 + I_i would be off by this much:
    assert abs(1.18 * 0.2689**2 + 0.006 - Hpin[1, 1]) > 0.05


@settings(max_examples=100, deadline=None)
@given(state=states(ARM))
def test_skew_symmetry_christoffel_and_not_paper(state):
    q, v, *_ = state
    p = ARM.params
    Hdot = dyn.mass_matrix_derivative(p, q, v)
    N = Hdot - 2 * dyn.coriolis_matrix(p, q, v, "christoffel")
    np.testing.assert_allclose(N + N.T, 0.0, atol=1e-13)
    # for the paper's C the defect is exactly H' - C - C^T, whose (1,1) entry is
    # 2 h q2' (h = m2 d1 c2 sin q2): nonzero whenever the elbow moves off q2 = 0, pi
    Np = Hdot - 2 * dyn.coriolis_matrix(p, q, v, "paper")
    h = p.m2 * p.d1 * p.c2 * np.sin(q[1])
    assert (Np + Np.T)[0, 0] == pytest.approx(4 * h * v[1], abs=1e-12)


def test_mass_matrix_derivative_against_finite_differences():
    rng = np.random.default_rng(7)
    for _ in range(20):
        q, v = rng.uniform(0, 1.5, 2), rng.uniform(-3, 3, 2)
        eps = 1e-6
        fd = (pinocchio_mass_matrix(ARM, q + eps * v) - pinocchio_mass_matrix(ARM, q - eps * v)) / (
            2 * eps
        )
        np.testing.assert_allclose(dyn.mass_matrix_derivative(ARM.params, q, v), fd, atol=1e-8)


def test_mass_matrix_is_positive_definite_over_the_range():
    q = np.stack(
        np.meshgrid(
            np.linspace(*ARM.q_min[[0]], *ARM.q_max[[0]], 15),
            np.linspace(ARM.q_min[1], ARM.q_max[1], 15),
        ),
        -1,
    )
    eig = np.linalg.eigvalsh(dyn.mass_matrix(ARM.params, q))
    assert eig.min() > 0


def test_batch_shapes_and_broadcasting():
    p = ARM.params
    rng = np.random.default_rng(0)
    q = rng.uniform(0, 1, (3, 4, 2))
    v = rng.uniform(-1, 1, (3, 4, 2))
    a = rng.uniform(-1, 1, (4, 2))  # broadcasts against (3, 4)
    assert dyn.mass_matrix(p, q).shape == (3, 4, 2, 2)
    assert dyn.coriolis_matrix(p, q, v).shape == (3, 4, 2, 2)
    assert dyn.gravity_torque(p, q).shape == (3, 4, 2)
    assert dyn.inverse_dynamics(p, q, v, a).shape == (3, 4, 2)
    assert dyn.matrix_entries(p, q, v).shape == (3, 4, 10)
    assert dyn.paper_regressor(v, a).shape == (3, 4, 2, 10)
    assert dyn.base_regressor(p, q, v, a).shape == (3, 4, 2, 5)
    assert dyn.slotine_li_regressor(p, q, v, v, a).shape == (3, 4, 2, 5)
    assert dyn.base_parameters(p).shape == (5,)
    tau = dyn.inverse_dynamics(p, q, v, a)
    for i in range(3):
        for j in range(4):
            ref = pin.rnea(ARM.model, ARM.data, q[i, j], v[i, j], a[j])
            np.testing.assert_allclose(tau[i, j], ref, atol=ATOL)
    # a single state gives unbatched shapes
    assert dyn.mass_matrix(p, [0.1, 0.2]).shape == (2, 2)


@pytest.mark.parametrize(
    ("call", "arg"),
    [
        (lambda p: dyn.mass_matrix(p, [np.nan, 0.0]), "q"),
        (lambda p: dyn.coriolis_matrix(p, [0.0, 0.0], [0.0, np.inf]), "v"),
        (lambda p: dyn.inverse_dynamics(p, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0, 0.0]), "a"),
        (lambda p: dyn.slotine_li_regressor(p, [0, 0], [0, 0], [[0, 0, 0]], [0, 0]), "v_r"),
        (lambda p: dyn.gravity_torque(p, "abc"), "q"),
        (lambda p: dyn.paper_regressor([0.0, 0.0], [[1.0], [2.0]]), "a"),
    ],
)
def test_bad_arrays_name_the_argument(call, arg):
    with pytest.raises(ValueError, match=rf"^{arg} "):
        call(ARM.params)


def test_bad_form():
    with pytest.raises(ValueError, match="form must be one of"):
        dyn.coriolis_matrix(ARM.params, [0, 0], [0, 0], form="christofel")


def test_batch_shapes_that_do_not_broadcast_raise_value_error():
    with pytest.raises(
        ValueError, match=r"batch shapes do not broadcast \(q: \(3, 2\), v: \(4, 2\)"
    ):
        dyn.inverse_dynamics(ARM.params, np.zeros((3, 2)), np.zeros((4, 2)), np.zeros(2))
    with pytest.raises(ValueError, match=r"batch shapes do not broadcast .*v_r: \(5, 2\)"):
        dyn.slotine_li_regressor(
            ARM.params, np.zeros(2), np.zeros((3, 2)), np.zeros((5, 2)), np.zeros(2)
        )


def test_params_of_the_wrong_type_are_named():
    with pytest.raises(TypeError, match=r"p must be an ArmParams \(use arm.params\), got Arm"):
        dyn.mass_matrix(ARM, [0.0, 0.0])
    with pytest.raises(TypeError, match="p must be an ArmParams, got dict"):
        dyn.base_parameters({"m1": 1.0})
