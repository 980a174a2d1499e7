"""The paper's ten matrix entries P (both C forms) and H' - 2C, against Pinocchio.

``dynamics.matrix_entries(p, q, v, form)`` returns
P = [H11 H12 H21 H22 | C11 C12 C21 C22 | G1 G2] (docs/dynamics.md "The two
regressors"). Independent references, per entry block:

* H: ``pinocchio.crba``; G: ``pinocchio.computeGeneralizedGravity``;
* C, ``form="christoffel"``: ``pinocchio.computeCoriolisMatrix``, entry by entry;
* C, ``form="paper"``: the factorization printed in eq. 2 is not Pinocchio's,
  but both give the same Coriolis/centrifugal torque, so C q' must equal
  ``nonLinearEffects - computeGeneralizedGravity``; and its entries must be the
  printed ones, C11 = -2 h q2', C12 = -h q2', C21 = h q1', C22 = 0, with
  h = m2 d1 c2 sin q2 from the numbers of Table 1 typed here;
* H' - 2C skew-symmetric for the Christoffel C, with H' a central difference
  of Pinocchio's CRBA along q' (not the library's closed-form H').

The arm's joint angles are Pinocchio's own coordinates (both axes -y, q = 0
straight and horizontal, docs/dynamics.md "The arm and its conventions"), so
q, q' go to Pinocchio unchanged. A copy of the arm with its elbow axis flipped
(elbow_sign = -1) and the double pendulum (gravity angle pi/2) cover the sign
and gravity-angle branches.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import biarticular
from biarticular import dynamics as dyn

ATOL = 1e-10  # N m, kg m^2, N m s: what "equal to Pinocchio" means in this file

# Table 1 of the paper (forearm mass, upper-arm length, forearm centre of mass), typed here.
M2, D1, C2 = 1.18, 0.2817, 0.1230


def _flipped_elbow_arm(tmp_path: Path):
    """The project's arm with the elbow axis +y instead of -y (elbow_sign = -1)."""
    text = biarticular.default_urdf().read_text()
    head, sep, tail = text.partition('<joint name="elbow"')
    tail = tail.replace('<axis xyz="0 -1 0"/>', '<axis xyz="0 1 0"/>', 1)
    path = tmp_path / "flipped_elbow.urdf"
    path.write_text(head + sep + tail)
    arm = biarticular.load_arm(path)
    assert arm.params.elbow_sign == -1.0
    return arm


@pytest.fixture(scope="module")
def arms(tmp_path_factory):
    pendulum = biarticular.load_arm(
        biarticular.example_robot_urdf(
            "double_pendulum_description/urdf/double_pendulum_simple.urdf"
        )
    )
    return {
        "paper_arm": biarticular.load_arm(),
        "flipped_elbow": _flipped_elbow_arm(tmp_path_factory.mktemp("urdf")),
        "pendulum": pendulum,
    }


def _states(arm, n: int, seed: int):
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.q_min, arm.q_max, (n, 2))
    v = rng.uniform(-10.0, 10.0, (n, 2))
    return q, v


def _crba(arm, q) -> np.ndarray:
    M = np.array(pin.crba(arm.model, arm.data, q))
    return np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle


@pytest.mark.parametrize("name", ["paper_arm", "flipped_elbow", "pendulum"])
@pytest.mark.parametrize("form", ["christoffel", "paper"])
def test_matrix_entries_H_and_G_blocks_equal_crba_and_generalized_gravity(arms, name, form):
    arm = arms[name]
    q, v = _states(arm, 200, seed=1)
    P = dyn.matrix_entries(arm.params, q, v, form=form)
    assert P.shape == (200, 10)
    for i in range(len(q)):
        H = _crba(arm, q[i])
        G = np.array(pin.computeGeneralizedGravity(arm.model, arm.data, q[i]))
        np.testing.assert_allclose(P[i, 0:4], H.ravel(), rtol=0, atol=ATOL)
        np.testing.assert_allclose(P[i, 8:10], G, rtol=0, atol=ATOL)


@pytest.mark.parametrize("name", ["paper_arm", "flipped_elbow", "pendulum"])
def test_christoffel_entries_equal_pinocchio_coriolis_matrix(arms, name):
    arm = arms[name]
    q, v = _states(arm, 200, seed=2)
    P = dyn.matrix_entries(arm.params, q, v, form="christoffel")
    for i in range(len(q)):
        C = np.array(pin.computeCoriolisMatrix(arm.model, arm.data, q[i], v[i]))
        np.testing.assert_allclose(P[i, 4:8], C.ravel(), rtol=0, atol=ATOL)
    # one state at a time gives the same entries as the batch (no batch-only path)
    np.testing.assert_allclose(
        dyn.matrix_entries(arm.params, q[7], v[7], form="christoffel"), P[7], rtol=0, atol=0
    )


@pytest.mark.parametrize("name", ["paper_arm", "flipped_elbow", "pendulum"])
@pytest.mark.parametrize("form", ["christoffel", "paper"])
def test_both_forms_give_pinocchio_coriolis_torque_and_inverse_dynamics(arms, name, form):
    """C q' = nonLinearEffects - G for either factorization; S P = rnea with S typed here."""
    arm = arms[name]
    q, v = _states(arm, 200, seed=3)
    a = np.random.default_rng(4).uniform(-50.0, 50.0, (200, 2))
    P = dyn.matrix_entries(arm.params, q, v, form=form)
    for i in range(len(q)):
        nle = np.array(pin.nonLinearEffects(arm.model, arm.data, q[i], v[i]))
        G = np.array(pin.computeGeneralizedGravity(arm.model, arm.data, q[i]))
        C = P[i, 4:8].reshape(2, 2)
        np.testing.assert_allclose(C @ v[i], nle - G, rtol=0, atol=ATOL)
        # eq. 13 typed here: S(q', q'') with tau = S P
        v1, v2, a1, a2 = v[i, 0], v[i, 1], a[i, 0], a[i, 1]
        S = np.array(
            [
                [a1, a2, 0, 0, v1, v2, 0, 0, 1, 0],
                [0, 0, a1, a2, 0, 0, v1, v2, 0, 1],
            ]
        )
        tau = np.array(pin.rnea(arm.model, arm.data, q[i], v[i], a[i]))
        np.testing.assert_allclose(S @ P[i], tau, rtol=0, atol=ATOL)


def test_paper_form_entries_are_the_printed_eq_2():
    """C11 = -2 h q2', C12 = -h q2', C21 = h q1', C22 = 0, h = m2 d1 c2 sin q2 (Table 1)."""
    arm = biarticular.load_arm()
    q, v = _states(arm, 300, seed=5)
    P = dyn.matrix_entries(arm.params, q, v, form="paper")
    h = M2 * D1 * C2 * np.sin(q[:, 1])
    np.testing.assert_allclose(P[:, 4], -2.0 * h * v[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(P[:, 5], -h * v[:, 1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(P[:, 6], h * v[:, 0], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(P[:, 7], 0.0)
    # and the coriolis_matrix function returns the same factorization
    C = dyn.coriolis_matrix(arm.params, q, v, form="paper")
    np.testing.assert_allclose(C.reshape(-1, 4), P[:, 4:8], rtol=0, atol=1e-14)


def test_the_two_forms_differ_where_the_elbow_is_bent_and_moving():
    """They are different matrices (same torque): C11 and C12 differ by h q2' and h q1'."""
    arm = biarticular.load_arm()
    q, v = np.array([0.3, 1.0]), np.array([1.5, -2.0])
    Pp = dyn.matrix_entries(arm.params, q, v, form="paper")
    Pc = dyn.matrix_entries(arm.params, q, v, form="christoffel")
    h = M2 * D1 * C2 * np.sin(1.0)
    np.testing.assert_allclose(Pp[4] - Pc[4], -h * v[1], atol=1e-12)
    np.testing.assert_allclose(Pp[5] - Pc[5], h * v[0], atol=1e-12)
    np.testing.assert_allclose(Pp[[0, 1, 2, 3, 6, 7, 8, 9]], Pc[[0, 1, 2, 3, 6, 7, 8, 9]], atol=0)


@pytest.mark.parametrize("name", ["paper_arm", "flipped_elbow", "pendulum"])
def test_hdot_minus_two_c_is_skew_with_finite_difference_hdot(arms, name):
    """N = H' - 2C, H' = (H(q + eps q') - H(q - eps q')) / (2 eps) from Pinocchio's CRBA:
    N + N^T = 0 for the Christoffel C (from matrix_entries and coriolis_matrix alike).
    The paper's C fails it by 4 h q2' in the (1,1) entry (docs/dynamics.md)."""
    arm = arms[name]
    q, v = _states(arm, 100, seed=6)
    eps = 1e-6
    P_ch = dyn.matrix_entries(arm.params, q, v, form="christoffel")
    P_pa = dyn.matrix_entries(arm.params, q, v, form="paper")
    C_ch = dyn.coriolis_matrix(arm.params, q, v, form="christoffel")
    worst_paper = 0.0
    for i in range(len(q)):
        Hdot = (_crba(arm, q[i] + eps * v[i]) - _crba(arm, q[i] - eps * v[i])) / (2 * eps)
        for C in (P_ch[i, 4:8].reshape(2, 2), C_ch[i]):
            N = Hdot - 2.0 * C
            # the central difference is accurate to ~1e-9 here (|q'| <= 10 rad/s)
            np.testing.assert_allclose(N + N.T, 0.0, rtol=0, atol=1e-7)
        Np = Hdot - 2.0 * P_pa[i, 4:8].reshape(2, 2)
        worst_paper = max(worst_paper, float(np.abs(Np + Np.T).max()))
    assert worst_paper > 0.1  # N m s: the paper's C really is not skew


def test_mass_matrix_derivative_is_the_finite_difference_of_crba():
    arm = biarticular.load_arm()
    q, v = _states(arm, 50, seed=7)
    eps = 1e-6
    Hdot = dyn.mass_matrix_derivative(arm.params, q, v)
    for i in range(len(q)):
        fd = (_crba(arm, q[i] + eps * v[i]) - _crba(arm, q[i] - eps * v[i])) / (2 * eps)
        np.testing.assert_allclose(Hdot[i], fd, rtol=0, atol=1e-7)
