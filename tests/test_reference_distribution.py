"""The pseudo-inverse distribution and the torque zonotope against linear algebra and LPs.

References, none of them the project's kernels:

* eq. 25-26, F = (R^T)^+ tau + (I - (R^T)^+ R^T) k_c, with numpy's SVD
  pseudo-inverse; its two defining properties, R^T F = tau and F - k_c in the
  range of R (the correction is the least-norm one);
* the documented rank rule (``PseudoInverseDistributor``'s ``rank_tol``): R is
  rank-deficient when its smaller singular value is below rank_tol times the
  larger one;
* reachability of tau in Z = {R^T F : 0 <= F <= u}: a linear-programming
  feasibility problem solved by SciPy's HiGHS (``scipy.optimize.linprog``),
  including the degenerate sets (every generator parallel: a segment; every
  generator zero: the point 0);
* the support function h(n) = sum_i max(0, n . u_i r_i): tau is in Z iff
  n . tau <= h(n) for every direction n, checked on a dense fan.
"""

from __future__ import annotations

import numpy as np
import pytest
from helpers import moment_arms
from scipy.optimize import linprog

from biarticular import PseudoInverseDistributor
from biarticular.box_qp import in_zonotope
from biarticular.zonotope import weakest_torque


def _eq_25(R, tau, k_c):
    pinv_rt = np.linalg.pinv(R.T)
    return pinv_rt @ tau + (np.eye(R.shape[0]) - pinv_rt @ R.T) @ k_c


def test_pinv_forces_are_eq_25():
    rng = np.random.default_rng(0)
    for _ in range(100):
        R = moment_arms(rng)
        tau = rng.uniform(-30, 30, 2)
        k_c = rng.uniform(-20, 20, 6)
        dist = PseudoInverseDistributor(k_c)
        want = _eq_25(R, tau, k_c)
        F = dist.solve(R, tau).forces
        np.testing.assert_allclose(F, want, rtol=1e-10, atol=1e-9)
        # R^T F = tau, and F - k_c = R y for some y (the range of R)
        np.testing.assert_allclose(R.T @ F, tau, rtol=0, atol=1e-10)
        y, *_ = np.linalg.lstsq(R, F - k_c, rcond=None)
        np.testing.assert_allclose(R @ y, F - k_c, rtol=0, atol=1e-8)


def test_pinv_rank_rule_is_on_the_singular_value_ratio():
    """rank_tol = 1e-10 bounds the ratio of the singular values (not of the eigenvalues
    of R^T R): a ratio of 1e-6 is rank 2 and solved, 1e-11 is rank-deficient."""
    rng = np.random.default_rng(1)
    U, _ = np.linalg.qr(rng.normal(size=(6, 6)))
    V, _ = np.linalg.qr(rng.normal(size=(2, 2)))
    for ratio, solvable in ((1e-3, True), (1e-6, True), (1e-11, False)):
        R = 0.05 * U[:, :2] @ np.diag([1.0, ratio]) @ V.T
        assert np.linalg.svd(R, compute_uv=False)[1] / 0.05 == pytest.approx(ratio, rel=1e-4)
        dist = PseudoInverseDistributor(np.ones(6), rank_tol=1e-10)
        tau = R.T @ rng.uniform(0, 100, 6)  # producible, so eq. 25 is well defined
        if solvable:
            F = dist.solve(R, tau).forces
            # the normal equations lose cond(R)^2 ~ 1e12 of the 1e-16 precision here
            np.testing.assert_allclose(R.T @ F, tau, rtol=1e-4, atol=0)
        else:
            with pytest.raises(ValueError, match="rank 1 < 2"):
                dist.solve(R, tau)


# --------------------------------------------------------------------------- zonotope


def _lp_reachable(R, u, tau) -> bool:
    """Is there 0 <= F <= u with R^T F = tau? (HiGHS; a tiny slack for round-off.)"""
    m = R.shape[0]
    # minimise the total violation t >= |R^T F - tau| elementwise
    c = np.concatenate([np.zeros(m), np.ones(2)])
    A = np.block([[R.T, -np.eye(2)], [-R.T, -np.eye(2)]])
    b = np.concatenate([tau, -tau])
    res = linprog(c, A_ub=A, b_ub=b, bounds=[(0, ui) for ui in u] + [(0, None)] * 2,
                  method="highs")  # fmt: skip
    assert res.status == 0
    return res.fun <= 1e-9 * max(1.0, float(np.abs(tau).max()))


def _support_excess(R, u, tau, n_dirs=20000) -> float:
    """max over a fan of unit n of n . tau - h(n)."""
    ang = np.linspace(0.0, 2 * np.pi, n_dirs, endpoint=False)
    n = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    h = np.maximum(n @ (R * u[:, None]).T, 0.0).sum(axis=-1)
    return float((n @ tau - h).max())


def test_in_zonotope_agrees_with_an_lp_and_the_support_function():
    rng = np.random.default_rng(2)
    checked_inside = checked_outside = 0
    for _ in range(150):
        R = moment_arms(rng) if rng.random() < 0.7 else rng.normal(size=(6, 2)) * 0.03
        u = rng.uniform(100, 1000, 6)
        tau = rng.uniform(-60, 60, 2)
        excess = _support_excess(R, u, tau)
        if abs(excess) < 1e-2:  # too close to the boundary for the fan to decide
            continue
        want = _lp_reachable(R, u, tau)
        assert want == (excess < 0)
        assert in_zonotope(R, tau, u) == want
        checked_inside += want
        checked_outside += not want
    assert checked_inside > 20 and checked_outside > 20


def test_in_zonotope_of_parallel_generators_is_a_segment():
    """Every r_i along one line: Z is a segment, and a torque on that line beyond its
    ends, or off the line, is not reachable."""
    d = np.array([0.6, 0.8])
    a = np.array([0.04, -0.03, 0.02, -0.01, 0.05, -0.02])
    R = np.outer(a, d)
    u = np.full(6, 500.0)
    top = float(np.maximum(a, 0) @ u)  # N m along d
    bottom = float(np.minimum(a, 0) @ u)
    for x, inside in ((0.5 * top, True), (0.99 * top, True), (1.01 * top, False),
                      (2.0 * top, False), (0.5 * bottom, True), (1.5 * bottom, False)):  # fmt: skip
        tau = x * d
        assert _lp_reachable(R, u, tau) == inside
        # a segment has no interior: round-off decides at tol = 0, so allow 1e-9 N m
        assert in_zonotope(R, tau, u, tol=1e-9) == inside, (x, inside)
    off = 0.5 * top * d + 1.0 * np.array([-0.8, 0.6])
    assert not _lp_reachable(R, u, off)
    assert not in_zonotope(R, off, u, tol=1e-9)


def test_zero_moment_arms_reach_only_zero():
    R, u = np.zeros((6, 2)), np.full(6, 500.0)
    assert in_zonotope(R, np.zeros(2), u)
    for tau in ([1.0, 0.0], [0.0, -1e-3], [3.0, 4.0]):
        assert not _lp_reachable(R, u, np.array(tau))
        assert not in_zonotope(R, tau, u)
    assert weakest_torque(R, u) == 0.0


def test_weakest_torque_is_the_largest_disc_about_zero_inside_the_set():
    """weakest_torque = r, the radius of the largest disc about 0 in Z: every torque
    of norm 0.999 r is reachable (LP), some torque of norm 1.001 r is not."""
    rng = np.random.default_rng(3)
    for _ in range(10):
        R = moment_arms(rng)
        u = rng.uniform(200, 1000, 6)
        r = float(weakest_torque(R, u))
        assert r > 0
        ang = np.linspace(0, 2 * np.pi, 720, endpoint=False)
        dirs = np.stack([np.cos(ang), np.sin(ang)], axis=-1)
        h = np.maximum(dirs @ (R * u[:, None]).T, 0.0).sum(axis=-1)
        worst = dirs[np.argmin(h)]
        assert all(_lp_reachable(R, u, 0.999 * r * n) for n in dirs[::45])
        assert not _lp_reachable(R, u, 1.001 * h.min() * worst)
        assert r <= h.min() + 1e-9
