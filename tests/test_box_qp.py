"""The semismooth-Newton box QP against independent references.

References: OSQP (``QPDistributor(solver="osqp")``, polished) and daqp (an
active-set solver, through qpsolvers) on the same problem; the KKT conditions
recomputed here from the returned forces and multiplier; scipy's ``linprog``
for reachability (the largest s with s tau reachable, an LP) and ``lsq_linear``
for the closest reachable torque; closed forms for the degenerate cases (a
vertex of the reachable set is its support point, two muscles left make
R^T F = tau a 2 x 2 system); and the same kernels run as plain Python
(``NUMBA_DISABLE_JIT=1``, in a subprocess) for the compiled code itself.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import qpsolvers
from helpers import moment_arms
from scipy.optimize import linprog, lsq_linear

import biarticular
from biarticular import InfeasibleTorque, QPDistributor
from biarticular.box_qp import BoxQPResult, in_zonotope, kkt_terms, solve_box_qp
from biarticular.dynamics import inverse_dynamics

F_MAX = np.array([800.0, 800.0, 600.0, 600.0, 400.0, 500.0])
W = 1.0 / F_MAX**2
ATOL_F = 1e-6  # N, agreement with OSQP / daqp
KKT_TOL = 1e-9


def daqp(R, tau, w, u, **settings):
    x = qpsolvers.solve_qp(np.diag(w / w.max()), np.zeros(len(w)), A=R.T, b=tau,
                           lb=np.zeros(len(w)), ub=u, solver="daqp", **settings)
    assert x is not None
    return x


def reach_factor(R, tau, u) -> float:
    """max s such that s tau = R^T F with 0 <= F <= u (linprog); tau reachable iff s >= 1."""
    m = len(u)
    A_eq = np.hstack([R.T, -tau[:, None]])
    c = np.zeros(m + 1)
    c[-1] = -1.0
    res = linprog(c, A_eq=A_eq, b_eq=np.zeros(2), bounds=[(0, ui) for ui in u] + [(0, None)],
                  method="highs")
    if res.status == 3:  # unbounded: tau = 0
        return np.inf
    assert res.status == 0, res.message
    return float(res.x[-1])


def independent_kkt(R, tau, w, u, F, lam) -> float:
    """KKT violation computed here: the multipliers of the bounds from stationarity,
    checked for sign and complementarity, plus the equality and the bounds."""
    grad = 2 * w * F - R @ lam  # = mu_lo - mu_up
    viol = [np.max(np.abs(R.T @ F - tau)), max(0.0, -F.min()), max(0.0, np.max(F - u))]
    for i in range(len(F)):
        if u[i] == 0.0:
            viol.append(abs(F[i]))  # both bounds active: any sign of the multiplier
        elif grad[i] > 0:  # lower-bound multiplier: F must be 0
            viol.append(min(grad[i] / (2 * w[i]), abs(F[i])))
        elif grad[i] < 0:  # upper-bound multiplier: F must be u
            viol.append(min(-grad[i] / (2 * w[i]), abs(u[i] - F[i])))
    return float(max(viol))


def trajectory(arm, n=201):
    muscles = biarticular.load_muscles(arm)
    t = np.linspace(0.0, 1.0, n)
    q = np.stack([np.pi / 4 * (1 - np.cos(2 * np.pi * t))] * 2, axis=-1)
    v = np.stack([np.pi**2 / 2 * np.sin(2 * np.pi * t)] * 2, axis=-1)
    a = np.stack([np.pi**3 * np.cos(2 * np.pi * t)] * 2, axis=-1)
    return muscles, muscles.moment_arms(q), inverse_dynamics(arm.params, q, v, a)


# --------------------------------------------------------------------------- agreement


def test_random_feasible_problems_match_osqp_and_daqp(rng):
    osqp = QPDistributor(F_MAX)
    worst_osqp = worst_daqp = worst_kkt = 0.0
    for _ in range(2000):
        R = moment_arms(rng)
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * F_MAX)
        res = solve_box_qp(R, tau, W, F_MAX)
        assert res.status == "solved"
        worst_osqp = max(worst_osqp, np.max(np.abs(res.forces - osqp.solve(R, tau).forces)))
        worst_daqp = max(worst_daqp, np.max(np.abs(res.forces - daqp(R, tau, W, F_MAX))))
        worst_kkt = max(worst_kkt, res.kkt_residual(),
                        independent_kkt(R, tau, W, F_MAX, res.forces, res.lam))
    assert worst_osqp <= ATOL_F
    assert worst_daqp <= ATOL_F
    assert worst_kkt <= KKT_TOL


def test_random_weights_and_bounds_match_daqp(rng):
    for _ in range(1000):
        R = moment_arms(rng)
        u = rng.uniform(50.0, 1500.0, 6)
        w = rng.uniform(0.1, 10.0, 6) / u**2
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * u)
        res = solve_box_qp(R, tau, w, u)
        assert res.status == "solved"
        np.testing.assert_allclose(res.forces, daqp(R, tau, w, u), atol=ATOL_F)
        assert independent_kkt(R, tau, w, u, res.forces, res.lam) <= KKT_TOL


def test_more_muscles_than_six(rng):
    """m is free: 15 random muscles against daqp."""
    for _ in range(200):
        R = rng.uniform(-0.05, 0.05, (15, 2))
        u = rng.uniform(100.0, 1000.0, 15)
        w = 1.0 / u**2
        tau = R.T @ (rng.uniform(0.0, 1.0, 15) * u)
        res = solve_box_qp(R, tau, w, u)
        assert res.status == "solved"
        np.testing.assert_allclose(res.forces, daqp(R, tau, w, u), atol=ATOL_F)


def test_real_muscles_along_the_bend_stretch_trajectory_warm_and_cold(arm):
    muscles, R, tau = trajectory(arm, 1001)  # 1 kHz, the default control rate
    u = muscles.f_max
    w = 1.0 / u**2
    osqp = QPDistributor(u, names=muscles.names)
    lam = None
    cold_iters, warm_iters = [], []
    for k in range(len(tau)):
        cold = solve_box_qp(R[k], tau[k], w, u)
        warm = solve_box_qp(R[k], tau[k], w, u, lam0=lam)
        lam = warm.lam
        assert cold.status == warm.status == "solved"
        np.testing.assert_allclose(warm.forces, cold.forces, atol=1e-9)
        np.testing.assert_allclose(cold.forces, osqp.solve(R[k], tau[k]).forces, atol=ATOL_F)
        np.testing.assert_allclose(cold.forces, daqp(R[k], tau[k], w, u), atol=ATOL_F)
        assert max(cold.kkt_residual(), warm.kkt_residual()) <= KKT_TOL
        cold_iters.append(cold.iterations)
        warm_iters.append(warm.iterations)
    # Finite active-set identification: from the previous multiplier, or from the
    # multiplier without bounds, one Newton step almost always lands on the optimum.
    assert np.median(warm_iters) == np.median(cold_iters) == 1
    assert np.mean(warm_iters) <= np.mean(cold_iters)
    assert max(warm_iters) <= 4 and max(cold_iters) <= 4


def test_grid_of_postures_and_torques_feasibility_matches_linprog(arm):
    muscles = biarticular.load_muscles(arm)
    u = muscles.f_max
    w = 1.0 / u**2
    q1, q2 = np.meshgrid(np.linspace(-0.3, 1.7, 6), np.linspace(0.05, 2.9, 6))
    angles = np.linspace(0.0, 2 * np.pi, 8, endpoint=False)
    for q in np.stack([q1.ravel(), q2.ravel()], axis=-1):
        R = muscles.moment_arms(q)
        for a in angles:
            direction = np.array([np.cos(a), np.sin(a)])
            s_max = reach_factor(R, direction, u)  # reach along the direction, N m
            for frac in (0.3, 0.9, 0.999, 1.001, 1.5):
                tau = frac * s_max * direction
                res = solve_box_qp(R, tau, w, u)
                if frac < 1:
                    assert res.status == "solved", (q, a, frac)
                    np.testing.assert_allclose(res.forces, daqp(R, tau, w, u), atol=ATOL_F)
                    assert res.kkt_residual() <= KKT_TOL
                else:
                    assert res.status == "infeasible", (q, a, frac, res)
                assert in_zonotope(R, tau, u) == (frac < 1)


# --------------------------------------------------------------------------- infeasible


def test_infeasible_torques_are_flagged_like_linprog(rng):
    counts = {True: 0, False: 0}
    for _ in range(600):
        R = moment_arms(rng)
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * F_MAX) * rng.uniform(0.3, 4.0)
        s = reach_factor(R, tau, F_MAX)
        if abs(s - 1.0) < 1e-6:
            continue  # within round-off of the boundary: either answer is right
        feasible = s > 1.0
        for lam0 in (None, rng.normal(0.0, 0.05, 2)):
            res = solve_box_qp(R, tau, W, F_MAX, lam0=lam0)
            assert res.status == ("solved" if feasible else "infeasible")
            assert np.all(res.forces >= 0) and np.all(res.forces <= F_MAX)
        assert in_zonotope(R, tau, F_MAX) == feasible
        counts[feasible] += 1
    assert min(counts.values()) > 100  # both kinds were really exercised


def test_never_solved_with_a_large_residual(rng):
    """Stopped early (max_iter=1) or infeasible, the status never lies."""
    statuses = set()
    for _ in range(500):
        R = moment_arms(rng)
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * F_MAX) * rng.uniform(0.5, 2.0)
        res = solve_box_qp(R, tau, W, F_MAX, max_iter=1)
        statuses.add(res.status)
        np.testing.assert_allclose(res.residual, tau - R.T @ res.forces, atol=1e-12)
        if res.status == "solved":
            assert np.max(np.abs(R.T @ res.forces - tau)) <= 1e-10 * max(1, np.abs(tau).max())
    assert statuses == {"solved", "infeasible", "max_iter"}


# --------------------------------------------------------------------------- degenerate


def test_disabled_muscles_get_exactly_zero(rng):
    for _ in range(300):
        R = moment_arms(rng)
        u = F_MAX.copy()
        off = rng.choice(6, size=rng.integers(1, 4), replace=False)
        u[off] = 0.0
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * u)
        res = solve_box_qp(R, tau, W, u)
        assert res.status == "solved"
        assert np.all(res.forces[off] == 0.0)
        np.testing.assert_allclose(res.forces, daqp(R, tau, W, u), atol=ATOL_F)
        assert independent_kkt(R, tau, W, u, res.forces, res.lam) <= KKT_TOL


def test_all_but_two_disabled_is_a_2x2_solve(rng):
    for _ in range(200):
        R = moment_arms(rng)
        keep = rng.choice(6, size=2, replace=False)
        if abs(np.linalg.det(R[keep])) < 1e-5:
            continue
        u = np.zeros(6)
        u[keep] = F_MAX[keep]
        F2 = rng.uniform(0.0, 1.0, 2) * u[keep]
        tau = R[keep].T @ F2
        res = solve_box_qp(R, tau, W, u)
        assert res.status == "solved"
        expected = np.zeros(6)
        expected[keep] = np.linalg.solve(R[keep].T, tau)
        np.testing.assert_allclose(res.forces, expected, atol=1e-9)


def test_zero_torque_needs_no_force(rng):
    res = solve_box_qp(moment_arms(rng), np.zeros(2), W, F_MAX)
    assert res.status == "solved" and res.iterations == 0
    assert np.all(res.forces == 0.0)


def test_zero_moment_arm_row_gets_zero_force(rng):
    for _ in range(100):
        R = moment_arms(rng)
        R[4] = 0.0
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * F_MAX)
        res = solve_box_qp(R, tau, W, F_MAX)
        assert res.status == "solved" and res.forces[4] == 0.0
        np.testing.assert_allclose(res.forces, daqp(R, tau, W, F_MAX), atol=ATOL_F)


def test_zero_R_reaches_only_zero_torque():
    R = np.zeros((6, 2))
    assert solve_box_qp(R, np.array([1.0, 0.0]), W, F_MAX).status == "infeasible"
    assert solve_box_qp(R, np.zeros(2), W, F_MAX).status == "solved"


def test_vertex_of_the_reachable_set_is_its_support_point(rng):
    """tau = the support point of Z in direction n: the only F reaching it is the vertex."""
    for _ in range(300):
        R = moment_arms(rng)
        n = rng.normal(size=2)
        vertex = np.where(R @ n > 0, F_MAX, 0.0)
        tau = R.T @ vertex
        for lam0 in (None, np.zeros(2)):
            res = solve_box_qp(R, tau, W, F_MAX, lam0=lam0)
            assert res.status == "solved"
            np.testing.assert_allclose(res.forces, vertex, atol=1e-6)
            assert res.kkt_residual() <= KKT_TOL
        assert solve_box_qp(R, tau * (1 + 1e-6), W, F_MAX).status == "infeasible"


def test_torque_inside_an_edge_of_the_reachable_set(rng):
    """n = perp(r_k): muscle k runs along the edge, the others are fixed at 0 or u."""
    for _ in range(300):
        R = moment_arms(rng)
        k = rng.integers(6)
        n = np.array([-R[k, 1], R[k, 0]]) * rng.choice([-1, 1])
        expected = np.where(R @ n > 0, F_MAX, 0.0)
        expected[k] = rng.uniform(0.1, 0.9) * F_MAX[k]
        # Another muscle parallel to r_k would share the edge: not generic, skip.
        if np.sum(np.abs(R @ n) < 1e-12 * np.linalg.norm(n)) > 1:
            continue
        tau = R.T @ expected
        res = solve_box_qp(R, tau, W, F_MAX)
        assert res.status == "solved"
        np.testing.assert_allclose(res.forces, expected, atol=1e-6)


def test_parallel_muscles_reach_a_segment(rng):
    direction = np.array([0.6, 0.8])
    R = np.outer(rng.uniform(-0.05, 0.05, 6), direction) * 1.0
    F = rng.uniform(0.0, 1.0, 6) * F_MAX
    tau = R.T @ F
    res = solve_box_qp(R, tau, W, F_MAX)
    assert res.status == "solved"
    np.testing.assert_allclose(res.forces, daqp(R, tau, W, F_MAX), atol=ATOL_F)
    off_line = tau + 1e-3 * np.array([-0.8, 0.6])
    assert solve_box_qp(R, off_line, W, F_MAX).status == "infeasible"
    reach = np.sum(np.maximum(R @ direction, 0) * F_MAX)  # end of the segment, N m
    assert solve_box_qp(R, 1.01 * reach * direction, W, F_MAX).status == "infeasible"
    assert solve_box_qp(R, 0.99 * reach * direction, W, F_MAX).status == "solved"


# --------------------------------------------------------------------------- result checks


def test_kkt_residual_detects_a_wrong_answer(rng):
    R = moment_arms(rng)
    tau = R.T @ (rng.uniform(0.0, 1.0, 6) * F_MAX)
    res = solve_box_qp(R, tau, W, F_MAX)
    assert res.kkt_residual() <= KKT_TOL
    # A feasible but non-optimal F: add a null-space direction of R^T.
    null = np.linalg.svd(R.T)[2][-1]
    F = res.forces + 1.0 * null
    if np.all(F >= 0) and np.all(F <= F_MAX):
        assert max(kkt_terms(R, tau, W, F_MAX, F, res.lam).values()) > 1e-3
    wrong = BoxQPResult(forces=res.forces * 1.01, lam=res.lam, iterations=0, status="solved",
                        residual=res.residual, R=R, tau=tau, weights=W, upper=F_MAX)
    terms = wrong.kkt_terms()
    assert terms["equality"] > 1e-3
    assert terms["complementarity"] > 1e-3 or terms["bounds"] > 0


# --------------------------------------------------------------------------- bad input


R0 = np.tile([[0.03, 0.02]], (6, 1)) * np.array([[1], [-1], [1], [-1], [1], [-1]])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"R": np.zeros((6, 3))}, r"R must have shape"),
        ({"R": np.zeros((0, 2))}, r"R must have shape"),
        ({"R": np.full((6, 2), np.nan)}, r"R has a non-finite entry"),
        ({"tau": np.zeros(3)}, r"tau must have shape \(2,\)"),
        ({"tau": [np.inf, 0.0]}, r"tau has a non-finite entry"),
        ({"weights": np.ones(5)}, r"weights must have shape \(6,\)"),
        ({"weights": -W}, r"weights\[0\] is .*must be > 0"),
        ({"weights": np.zeros(6)}, r"weights\[0\] is 0.0; weights must be > 0"),
        ({"upper": np.r_[F_MAX[:5], -1.0]}, r"upper\[5\] is -1.0 N"),
        ({"upper": np.r_[F_MAX[:5], np.nan]}, r"upper has a non-finite entry"),
        ({"lam0": np.zeros(3)}, r"lam0 must have shape \(2,\)"),
        ({"lam0": [np.nan, 0.0]}, r"lam0 has a non-finite entry"),
        ({"tol": 0.0}, r"tol must be a positive number"),
        ({"max_iter": 0}, r"max_iter must be an integer >= 1"),
        ({"R": "abc"}, r"R must be a numeric array"),
    ],
)
def test_bad_input_names_the_argument(kwargs, match):
    args = {"R": R0, "tau": np.array([1.0, 0.5]), "weights": W, "upper": F_MAX, **kwargs}
    R, tau, w, u = (args.pop(k) for k in ("R", "tau", "weights", "upper"))
    with pytest.raises(ValueError, match=match):
        solve_box_qp(R, tau, w, u, **args)


def test_lists_are_accepted_like_arrays(rng):
    R = moment_arms(rng)
    tau = R.T @ (0.5 * F_MAX)
    a = solve_box_qp(R, tau, W, F_MAX)
    b = solve_box_qp(R.tolist(), tuple(tau), W.tolist(), F_MAX.tolist(), lam0=[0.0, 0.0])
    np.testing.assert_allclose(a.forces, b.forces, atol=1e-9)


def test_a_posture_where_no_muscle_acts_keeps_the_next_warm_start_usable():
    # the paper preset has R = 0 exactly at q = (0, 0): solve there (tau = 0 is
    # the only reachable torque), then a reachable torque elsewhere with the
    # same distributor, whose warm start came from the R = 0 step
    arm = biarticular.load_arm()
    paper = biarticular.load_muscles(arm, "paper")
    R0 = paper.moment_arms([0.0, 0.0])
    assert np.all(R0 == 0.0)
    result = solve_box_qp(R0, [0.0, 0.0], np.ones(6), paper.f_max)
    assert result.status == "solved" and np.all(np.isfinite(result.lam))
    assert result.kkt_residual() == 0.0
    d = QPDistributor(paper.f_max, solver="newton")
    assert np.all(d.solve(R0, [0.0, 0.0]).forces == 0.0)
    R1, tau1 = paper.moment_arms([0.6, 0.9]), np.array([3.0, 1.0])
    ref = QPDistributor(paper.f_max).solve(R1, tau1)
    np.testing.assert_allclose(d.solve(R1, tau1).check().forces, ref.forces, atol=1e-5)


def test_kkt_residual_is_nan_when_a_term_is_nan():
    R = np.array([[0.03, 0.02], [-0.03, 0.02]])
    result = solve_box_qp(R, [0.3, 0.5], np.ones(2), [500.0, 500.0])  # F = (17.5, 7.5) N
    assert result.status == "solved"
    np.testing.assert_allclose(result.forces, [17.5, 7.5], atol=1e-9)
    import dataclasses

    broken = dataclasses.replace(result, lam=np.array([np.nan, 0.0]))
    assert np.isnan(broken.kkt_residual())
    assert result.kkt_residual() < 1e-9


# --------------------------------------------------------------------------- compiled kernels


def test_compiled_solver_matches_daqp_with_disabled_muscles_and_warm_starts(rng):
    """Random problems chained as a control loop would: each solve warm-started from
    the previous problem's multiplier (or a random one), a random subset of muscles
    disabled, random weights; daqp (active set, exact to round-off) is the reference."""
    lam = None
    kinds = {"cold": 0, "warm": 0, "random": 0}
    worst = {1e-10: 0.0, 1e-13: 0.0}
    for k in range(3000):
        R = moment_arms(rng)
        u = rng.uniform(100.0, 1200.0, 6)
        u[rng.random(6) < 0.2] = 0.0  # ~1.3 of 6 disabled on average
        w = rng.uniform(0.2, 5.0, 6) / np.maximum(u, 100.0) ** 2
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * u)
        kind = ("cold", "warm", "random")[(k // 2) % 3]
        lam0 = {"cold": None, "warm": lam, "random": rng.normal(0.0, 0.1, 2)}[kind]
        tol = (1e-10, 1e-13)[k % 2]
        res = solve_box_qp(R, tau, w, u, lam0=lam0, tol=tol)
        assert res.status == "solved", (k, kind)
        lam = res.lam
        kinds[kind] += 1
        ref = daqp(R, tau, w, u)
        worst[tol] = max(worst[tol], float(np.max(np.abs(res.forces - ref))))
        assert np.all(res.forces[u == 0.0] == 0.0)
        # the equality is met to the stopping test, tol max(1, |tau|_inf) N m
        assert independent_kkt(R, tau, w, u, res.forces, res.lam) <= max(
            KKT_TOL, tol * max(1.0, np.abs(tau).max()))
    # The default stops at |tau - R^T F| <= 1e-10 |tau|: with 2-5 cm moment arms
    # that leaves up to ~1e-8 N on a force; asked for 1e-13, it is exact to round-off.
    assert worst[1e-10] <= ATOL_F
    assert worst[1e-13] <= 1e-9
    assert min(kinds.values()) >= 800


def _trajectory_with_failure(arm, n=1001):
    """Bend-stretch R and tau at 1 kHz, F_max per step with the biarticular flexor
    disabled for the second half (the muscle-failure experiment, docs/experiments.md)."""
    muscles, R, tau = trajectory(arm, n)
    u = np.tile(muscles.f_max, (n, 1))
    u[n // 2:, 4] = 0.0
    # The flexors' work is then spread over the monoarticular ones: keep the torque
    # reachable by scaling it down where needed (decided by linprog, independent).
    for k in range(n // 2, n):
        s = reach_factor(R[k], tau[k], u[k])
        if s < 1.05:
            tau[k] *= s / 1.05
    return muscles, R, tau, u


def test_distributor_fast_path_matches_solve_and_daqp_along_a_run(arm):
    muscles, R, tau, u = _trajectory_with_failure(arm)
    fast = QPDistributor(muscles.f_max, solver="newton", names=muscles.names)
    public = QPDistributor(muscles.f_max, solver="newton", names=muscles.names)
    worst_solve = worst_daqp = 0.0
    for k in range(len(tau)):
        if k == len(tau) // 2:
            fast.disable(4)
            public.disable(4)
        Rk, tk = np.ascontiguousarray(R[k]), np.ascontiguousarray(tau[k])
        F = fast.forces_unchecked(Rk, tk)
        d = public.solve(Rk, tk)
        assert d.status == "solved"
        ref = daqp(Rk, tk, fast.weights, u[k])
        worst_solve = max(worst_solve, float(np.max(np.abs(F - d.forces))))
        worst_daqp = max(worst_daqp, float(np.max(np.abs(F - ref))))
        assert np.all(F >= 0.0) and np.all(F <= u[k])
        if k >= len(tau) // 2:
            assert F[4] == 0.0
    assert fast.backend.warm  # the chain stayed warm-started (no failure reset it)
    assert worst_solve <= 1e-9
    assert worst_daqp <= 1e-9


def test_distributor_fast_path_raises_infeasible_with_least_violation_forces(arm, rng):
    muscles = biarticular.load_muscles(arm)
    u = muscles.f_max
    d = QPDistributor(u, solver="newton", names=muscles.names)
    for _ in range(20):
        q = np.array([rng.uniform(-0.3, 1.7), rng.uniform(0.1, 2.8)])
        R = muscles.moment_arms(q)
        direction = rng.normal(size=2)
        direction /= np.linalg.norm(direction)
        s = reach_factor(R, direction, u)
        feasible_tau = 0.5 * s * direction
        d.forces_unchecked(R, feasible_tau)  # a warm start from a good step
        tau = 1.3 * s * direction  # out of reach (linprog)
        with pytest.raises(InfeasibleTorque) as info:
            d.forces_unchecked(R, tau)
        F = np.asarray(info.value.forces)
        assert np.all(F >= 0.0) and np.all(F <= u)
        # The closest reachable torque is unique: scipy's bounded least squares.
        closest = R.T @ lsq_linear(R.T, tau, bounds=(np.zeros(6), u), tol=1e-12).x
        np.testing.assert_allclose(R.T @ F, closest, atol=1e-5 * np.abs(tau).max())
        np.testing.assert_allclose(info.value.shortfall, tau - R.T @ F, atol=1e-12)
        assert not d.backend.warm  # the next step starts cold, not from a runaway multiplier
        # and that next step is solved exactly
        np.testing.assert_allclose(d.forces_unchecked(R, feasible_tau),
                                   daqp(R, feasible_tau, d.weights, u), atol=1e-9)


_INTERPRETED = """
import json, sys
import numpy as np
from biarticular.box_qp import dual_newton_kernel, solve_box_qp
assert not hasattr(dual_newton_kernel, "py_func"), "NUMBA_DISABLE_JIT=1 did not take effect"
out = []
for R, tau, w, u, lam0 in json.loads(sys.stdin.read()):
    r = solve_box_qp(np.array(R), np.array(tau), np.array(w), np.array(u),
                     lam0=None if lam0 is None else np.array(lam0))
    out.append([r.forces.tolist(), r.lam.tolist(), r.iterations, r.status])
print(json.dumps(out))
"""


def test_interpreted_kernels_give_the_compiled_answers(rng):
    """NUMBA_DISABLE_JIT=1 runs the same functions as Python: same status, same
    iterations, and forces equal to round-off (math.hypot is CPython's own)."""
    problems = []
    for k in range(60):
        R = moment_arms(rng)
        u = F_MAX.copy()
        if k % 4 == 1:
            u[rng.integers(6)] = 0.0
        scale = rng.uniform(1.5, 4.0) if k % 3 == 2 else 1.0  # most of these out of reach
        tau = R.T @ (rng.uniform(0.0, 1.0, 6) * u) * scale
        lam0 = rng.normal(0.0, 0.05, 2).tolist() if k % 2 else None
        problems.append([R.tolist(), tau.tolist(), W.tolist(), u.tolist(), lam0])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join([str(Path(__file__).parents[1]),
                                          os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run([sys.executable, "-c", _INTERPRETED], input=json.dumps(problems),
                         capture_output=True, text=True, env=env, timeout=300, check=True)
    interpreted = json.loads(run.stdout)
    statuses = set()
    for (R, tau, w, u, lam0), (F, lam, iters, status) in zip(problems, interpreted, strict=True):
        res = solve_box_qp(np.array(R), np.array(tau), np.array(w), np.array(u),
                           lam0=None if lam0 is None else np.array(lam0))
        assert (res.status, res.iterations) == (status, iters)
        np.testing.assert_allclose(res.forces, F, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(res.lam, lam, rtol=1e-9, atol=1e-15)
        statuses.add(status)
    assert statuses == {"solved", "infeasible"}
