"""The torque zonotope's support function (biarticular.zonotope).

Independent references: the support function h(n) = sum_i max(0, n . g_i)
evaluated directly by numpy over a dense fan of directions (the distance from
0 to the boundary is its minimum), and per-posture calls for batches. The
convex-hull check of the weakest torque lives in tests/test_muscles.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from biarticular.zonotope import weakest_torque


def _support_min(R, u, n_dirs=200_000):
    """min over a dense fan of unit n of h(n), and the h of each direction."""
    ang = np.linspace(0.0, 2.0 * np.pi, n_dirs, endpoint=False)
    n = np.stack([np.cos(ang), np.sin(ang)], axis=-1)  # (D, 2)
    G = R * u[:, None]  # (m, 2)
    h = np.maximum(n @ G.T, 0.0).sum(axis=-1)
    return h.min()


def test_weakest_torque_is_the_minimum_of_the_support_function(rng):
    for _ in range(20):
        R = rng.normal(size=(6, 2)) * 0.03
        u = rng.uniform(100.0, 1500.0, size=6)
        got = weakest_torque(R, u)
        fan = _support_min(R, u)
        # the fan samples h at finitely many directions: its minimum is >= the true
        # one and within |g| (2 pi / D) of it
        slack = np.abs(R * u[:, None]).sum() * 2.0 * np.pi / 200_000
        assert got <= fan + 1e-12
        assert got >= fan - slack


def test_weakest_torque_is_zero_without_positive_span(rng):
    R = np.abs(rng.normal(size=(6, 2))) * 0.03  # every moment arm in one quadrant
    assert weakest_torque(R, np.full(6, 500.0)) == 0.0
    assert weakest_torque(np.zeros((6, 2)), np.full(6, 500.0)) == 0.0


def test_weakest_torque_batches_like_single_calls(rng):
    R = rng.normal(size=(3, 4, 6, 2)) * 0.03
    u = rng.uniform(100.0, 1500.0, size=(4, 6))
    got = weakest_torque(R, u)
    assert got.shape == (3, 4)
    for i in range(3):
        for j in range(4):
            assert got[i, j] == weakest_torque(R[i, j], u[j])


@pytest.mark.parametrize(
    ("R", "f_max", "match"),
    [
        (np.ones((6, 2)), -np.ones(6), "f_max has a negative entry"),
        (np.full((6, 2), np.nan), np.ones(6), "R has a non-finite entry"),
        (np.ones((6, 2)), np.ones(5), "f_max of shape"),
        (np.ones(3), np.ones(3), "R must have shape"),
    ],
)
def test_weakest_torque_names_bad_input(R, f_max, match):
    with pytest.raises(ValueError, match=match):
        weakest_torque(R, f_max)
