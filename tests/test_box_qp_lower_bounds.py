"""The box QP with lower bounds, l <= F <= u (infinite bounds included), and the
interval zonotope, against independent references.

References: daqp (an active-set solver, through qpsolvers) on the same problem
with ``lb = l``; the KKT conditions recomputed here from the returned forces
and multiplier; scipy's ``linprog`` (HiGHS) for reachability; the change of
variables F = l + F' that turns l <= F <= u into the box 0 <= F' <= u - l
with a linear cost term, solved by daqp. That the box 0 <= F <= u is solved
exactly as before lower bounds existed is tests/test_box_qp.py's business.
"""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers
from scipy.optimize import linprog

from biarticular.box_qp import kkt_terms, solve_box_qp
from biarticular.zonotope import interval_excess, zonotope_excess

BIG = 1e12  # daqp's stand-in for an infinite bound


def daqp_bounded(R, tau, w, lo, hi):
    lb = np.where(np.isfinite(lo), lo, -BIG)
    ub = np.where(np.isfinite(hi), hi, BIG)
    return qpsolvers.solve_qp(np.diag(2.0 * w), np.zeros(len(w)), A=R.T, b=tau, lb=lb, ub=ub,
                              solver="daqp")


def independent_kkt(R, tau, w, lo, hi, F, lam) -> float:
    """Stationarity residual split into bound multipliers, checked for sign and
    complementarity against the bound each one belongs to, plus feasibility."""
    s = 2 * w * F - R @ lam  # = mu_lo - mu_up
    viol = [np.max(np.abs(R.T @ F - tau)), max(0.0, np.max(lo - F)), max(0.0, np.max(F - hi))]
    for i in range(len(F)):
        if lo[i] == hi[i]:
            viol.append(abs(F[i] - lo[i]))
        elif s[i] > 0:  # lower-bound multiplier: F must sit on l (impossible if l = -inf)
            viol.append(min(s[i] / (2 * w[i]), abs(F[i] - lo[i])))
        elif s[i] < 0:
            viol.append(min(-s[i] / (2 * w[i]), abs(hi[i] - F[i])))
    return float(max(viol))


def reachable(R, tau, lo, hi) -> bool:
    """Whether tau = R^T F for some l <= F <= u, by linprog (a feasibility LP)."""
    bounds = [(None if np.isinf(a) else a, None if np.isinf(b) else b)
              for a, b in zip(lo, hi, strict=True)]
    res = linprog(np.zeros(len(lo)), A_eq=R.T, b_eq=tau, bounds=bounds, method="highs")
    return res.status == 0


def random_problem(rng, m=8, free=0, fixed=0):
    R = rng.normal(0.0, 1.0, (m, 2))
    lo = rng.uniform(-1.0, 0.5, m)
    hi = lo + rng.uniform(0.1, 2.0, m)
    lo[m - free:], hi[m - free:] = -np.inf, np.inf
    hi[:fixed] = lo[:fixed]
    w = rng.uniform(0.5, 2.0, m)
    return R, lo, hi, w


@pytest.mark.parametrize("free, fixed", [(0, 0), (2, 0), (1, 1), (0, 2)])
def test_lower_bounds_match_daqp_and_the_kkt_conditions(rng, free, fixed):
    worst = 0.0
    for _ in range(300):
        R, lo, hi, w = random_problem(rng, free=free, fixed=fixed)
        x0 = np.clip(rng.normal(0.0, 1.0, 8), np.where(np.isfinite(lo), lo, -3),
                     np.where(np.isfinite(hi), hi, 3))
        tau = R.T @ x0
        res = solve_box_qp(R, tau, w, hi, lower=lo)
        assert res.status == "solved"
        x = daqp_bounded(R, tau, w, lo, hi)
        worst = max(worst, np.max(np.abs(res.forces - x)))
        assert independent_kkt(R, tau, w, lo, hi, res.forces, res.lam) <= 1e-9
        assert res.kkt_residual() <= 1e-9
    assert worst <= 1e-6


def test_lower_bounds_equal_the_shifted_box_with_a_linear_term(rng):
    """F = l + F', 0 <= F' <= u - l: min sum w (l + F')^2 is a box QP with the linear
    term 2 w l F', solved independently by daqp; same forces."""
    for _ in range(200):
        R, lo, hi, w = random_problem(rng)
        tau = R.T @ rng.uniform(lo, hi)
        res = solve_box_qp(R, tau, w, hi, lower=lo)
        Fp = qpsolvers.solve_qp(np.diag(2.0 * w), 2.0 * w * lo, A=R.T, b=tau - R.T @ lo,
                                lb=np.zeros(8), ub=hi - lo, solver="daqp")
        np.testing.assert_allclose(res.forces, lo + Fp, atol=1e-7)


def test_unreachable_torques_are_flagged_like_linprog(rng):
    agree = 0
    for _ in range(300):
        R, lo, hi, w = random_problem(rng, m=6, free=int(rng.integers(0, 2)))
        tau = R.T @ rng.uniform(np.where(np.isfinite(lo), lo, -2), np.where(np.isfinite(hi),
                                                                              hi, 2))
        tau = tau * rng.choice([0.5, 1.0, 3.0, 10.0])
        res = solve_box_qp(R, tau, w, hi, lower=lo)
        expected = reachable(R, tau, lo, hi)
        assert res.status == ("solved" if expected else "infeasible")
        assert (interval_excess(R, lo, hi, float(tau[0]), float(tau[1])) <= 1e-9) == expected
        agree += 1
    assert agree == 300


def test_interval_excess_equals_the_zonotope_test_for_zero_lower_bounds(rng):
    for _ in range(300):
        R = rng.normal(0.0, 0.05, (6, 2))
        u = rng.uniform(0.0, 1000.0, 6)
        tau = rng.normal(0.0, 30.0, 2)
        a = interval_excess(R, np.zeros(6), u, float(tau[0]), float(tau[1]))
        b = zonotope_excess(R, u, float(tau[0]), float(tau[1]))
        assert (a <= 0) == (b <= 0)
        # same excess up to the normals' scaling: both are distances along unit normals
        assert a == pytest.approx(b, rel=1e-9, abs=1e-9)


def test_two_free_variables_spanning_the_plane_reach_everything(rng):
    R = np.vstack([rng.normal(0.0, 0.05, (6, 2)), np.eye(2)])
    lo = np.r_[np.zeros(6), -np.inf, -np.inf]
    hi = np.r_[np.full(6, 100.0), np.inf, np.inf]
    assert interval_excess(R, lo, hi, 1e6, -1e6) == -np.inf
    res = solve_box_qp(R, np.array([1e4, -3e4]), np.ones(8), hi, lower=lo)
    assert res.status == "solved" and res.kkt_residual() <= 1e-6


def test_all_fixed_variables_reach_only_their_torque(rng):
    R = rng.normal(0.0, 1.0, (4, 2))
    lo = hi = rng.normal(0.0, 1.0, 4)
    tau = R.T @ lo
    res = solve_box_qp(R, tau, np.ones(4), hi, lower=lo)
    assert res.status == "solved" and np.array_equal(res.forces, lo)
    assert solve_box_qp(R, tau + 1.0, np.ones(4), hi, lower=lo).status == "infeasible"


def test_kkt_terms_with_lower_bounds_detect_a_wrong_answer(rng):
    R, lo, hi, w = random_problem(rng)
    tau = R.T @ rng.uniform(lo, hi)
    res = solve_box_qp(R, tau, w, hi, lower=lo)
    assert max(kkt_terms(R, tau, w, hi, res.forces, res.lam, lower=lo).values()) <= 1e-9
    wrong = res.forces.copy()
    wrong[0] = lo[0] - 0.1
    assert kkt_terms(R, tau, w, hi, wrong, res.lam, lower=lo)["bounds"] == pytest.approx(0.1)


@pytest.mark.parametrize("kwargs, match", [
    ({"lower": np.full(3, np.nan)}, "lower"),
    ({"lower": np.zeros(2)}, r"lower must have shape \(3,\)"),
    ({"lower": np.full(3, 2.0)}, "exceeds upper"),
    ({"lower": np.full(3, np.inf)}, "lower"),
])
def test_bad_lower_bounds_name_the_argument(kwargs, match):
    R = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    with pytest.raises(ValueError, match=match):
        solve_box_qp(R, [1.0, 1.0], np.ones(3), np.ones(3), **kwargs)
