"""Muscle-force distribution against independent references.

References: the closed form of eq. (25) through numpy.linalg.pinv / lstsq, the
KKT conditions of the QP with multipliers recovered by least squares, a second
QP solver (daqp through qpsolvers), and a bounded least-squares solver (scipy's
BVLS) for the least-violation forces of unreachable torques.
"""

from __future__ import annotations

import numpy as np
import pytest
import qpsolvers
from helpers import moment_arms
from scipy.optimize import lsq_linear

import biarticular
from biarticular import (
    ConstraintViolation,
    Distribution,
    InfeasibleTorque,
    PseudoInverseDistributor,
    QPDistributor,
    distribute,
)
from biarticular.distribution import MUSCLE_NAMES, InfeasibleTorqueWarning

F_MAX = np.array([800.0, 800.0, 600.0, 600.0, 400.0, 500.0])


def feasible_problems(rng, count: int, f_max=F_MAX):
    """(R, tau) pairs with tau = R^T F for a random admissible F: reachable by construction."""
    out = []
    for _ in range(count):
        R = moment_arms(rng)
        F = rng.uniform(0.0, 0.7, 6) * f_max
        out.append((R, R.T @ F))
    return out


def daqp_forces(R, tau, f_max=F_MAX, weights=None):
    w = 1.0 / np.where(f_max > 0, f_max, f_max.max()) ** 2 if weights is None else weights
    x = qpsolvers.solve_qp(np.diag(w / w.max()), np.zeros(6), A=R.T, b=tau, lb=np.zeros(6),
                           ub=f_max, solver="daqp")
    assert x is not None
    return x


def kkt_violation(R, tau, F, f_max, c, bound_tol=1e-7):
    """Max violation of the KKT conditions of min sum c F^2, R^T F = tau, 0 <= F <= f_max.

    Multipliers are recovered by least squares from stationarity
    2 c F + R lam - mu_lo + mu_up = 0, with mu only on the active bounds
    (complementarity); their signs must be >= 0 (dual feasibility).
    """
    lo = F <= bound_tol * f_max.max()
    up = F >= f_max - bound_tol * f_max.max()
    grad = 2 * c * F
    cols = [R, -np.eye(6)[:, lo], np.eye(6)[:, up]]
    M = np.hstack(cols)
    z, *_ = np.linalg.lstsq(M, -grad, rcond=None)
    stationarity = np.max(np.abs(M @ z + grad)) / max(np.max(np.abs(grad)), 1e-300)
    mu = z[2:]
    dual = max(0.0, -float(mu.min())) / max(np.max(np.abs(grad)), 1e-300) if mu.size else 0.0
    primal = max(np.max(np.abs(R.T @ F - tau)), -float(F.min()), float(np.max(F - f_max)))
    return stationarity, dual, primal


# --------------------------------------------------------------------------- pseudo-inverse


def test_pinv_is_equation_25(rng):
    for _ in range(50):
        R = moment_arms(rng)
        tau = rng.uniform(-20, 20, 2)
        k_c = rng.uniform(-5, 5, 6)
        pinv_rt = np.linalg.pinv(R.T)
        expected = pinv_rt @ tau + (np.eye(6) - pinv_rt @ R.T) @ k_c
        d = PseudoInverseDistributor(k_c).solve(R, tau)
        np.testing.assert_allclose(d.forces, expected, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(d.torque, tau, rtol=1e-12, atol=1e-12)
        d.check()


def test_pinv_with_zero_kc_is_the_least_norm_solution(rng):
    for _ in range(50):
        R = moment_arms(rng)
        tau = rng.uniform(-20, 20, 2)
        d = PseudoInverseDistributor(np.zeros(6)).solve(R, tau)
        x, *_ = np.linalg.lstsq(R.T, tau, rcond=None)
        np.testing.assert_allclose(d.forces, x, rtol=1e-10, atol=1e-9)


def test_pinv_null_space_term_is_orthogonal_and_torque_free(rng):
    R = moment_arms(rng)
    tau = np.array([12.0, -3.0])
    f0 = PseudoInverseDistributor(np.zeros(6)).solve(R, tau).forces
    f1 = PseudoInverseDistributor().solve(R, tau).forces  # the paper's k_c = ones
    null = f1 - f0
    assert np.linalg.norm(null) > 0.1
    assert abs(null @ f0) < 1e-9 * np.linalg.norm(null) * np.linalg.norm(f0)
    np.testing.assert_allclose(R.T @ null, 0.0, atol=1e-12)


def test_pinv_returns_negative_forces_as_they_are():
    R = np.array([[0.04, 0], [-0.04, 0], [0, 0.03], [0, -0.03], [0.02, 0.02], [-0.02, -0.02]])
    d = distribute(R, [20.0, 0.0], method="pinv")
    assert np.any(d.negative) and d.forces.min() < 0
    assert not np.any(d.at_lower) and not np.any(d.at_upper)  # unbounded method
    d.check()


@pytest.mark.parametrize("R", [np.zeros((6, 2)),
                               np.outer([1.0, -1.0, 0.5, -0.5, 2.0, -2.0], [0.03, 0.01])])
def test_pinv_rank_deficient_R_raises_clearly(R):
    rank = np.linalg.matrix_rank(R)
    with pytest.raises(ValueError, match=rf"pinv: R has rank {rank} < 2"):
        PseudoInverseDistributor().solve(R, [1.0, 1.0])


# --------------------------------------------------------------------------- QP


def test_qp_satisfies_kkt_conditions(rng):
    qp = QPDistributor(F_MAX)
    c = 1.0 / F_MAX**2
    active = 0
    for R, tau in feasible_problems(rng, 60):
        d = qp.solve(R, tau).check(tol=1e-9)
        stat, dual, primal = kkt_violation(R, tau, d.forces, F_MAX, c)
        assert stat < 1e-8 and dual < 1e-8 and primal < 1e-9
        active += int(d.at_lower.sum() + d.at_upper.sum())
    assert active > 0  # the bounds were exercised, not just the equality


def test_qp_weighted_satisfies_kkt_conditions(rng):
    w = np.array([1.0, 2.0, 0.5, 4.0, 1.0, 3.0]) * 1e-4
    qp = QPDistributor(F_MAX, weights=w)
    np.testing.assert_array_equal(qp.weights, w)
    for R, tau in feasible_problems(rng, 30):
        d = qp.solve(R, tau)
        stat, dual, primal = kkt_violation(R, tau, d.forces, F_MAX, w)
        assert stat < 1e-8 and dual < 1e-8 and primal < 1e-9
        np.testing.assert_allclose(d.forces, daqp_forces(R, tau, weights=w),
                                   atol=1e-6 * F_MAX.max())


def test_qp_agrees_with_daqp(rng):
    qp = QPDistributor(F_MAX)
    qp_daqp = QPDistributor(F_MAX, solver="daqp")
    for R, tau in feasible_problems(rng, 100):
        d = qp.solve(R, tau)
        ref = daqp_forces(R, tau)
        np.testing.assert_allclose(d.forces, ref, atol=1e-6 * F_MAX.max())
        d2 = qp_daqp.solve(R, tau)
        assert d2.method == "qp:daqp"
        np.testing.assert_allclose(d2.forces, ref, atol=1e-9 * F_MAX.max())
        # R^T F = tau to 1e-6 relative, as promised (polished: far better).
        assert np.max(np.abs(d.residual)) <= 1e-6 * max(1.0, np.max(np.abs(tau)))


def test_qp_forces_non_negative_where_pinv_pushes(rng):
    pushes = 0
    qp = QPDistributor(F_MAX)
    for R, tau in feasible_problems(rng, 50):
        pushes += int(np.any(distribute(R, tau).forces < 0))
        d = qp.solve(R, tau)
        assert d.forces.min() >= 0.0 and np.all(d.forces <= F_MAX)
    assert pushes > 0


def test_reused_osqp_object_matches_fresh_solves(rng):
    qp = QPDistributor(F_MAX)
    problems = []
    R0 = moment_arms(rng)
    for t in np.linspace(0.0, 1.0, 80):  # a smooth sequence, as in a control loop
        R = R0 * (1 + 0.2 * np.sin(2 * np.pi * t))
        problems.append((R, np.array([10 * np.sin(2 * np.pi * t) + 5, 3 * np.cos(2 * np.pi * t)])))
    qp.solve(*problems[0])
    handle = qp.backend.handle.wrapper
    for R, tau in problems:
        d_reused = qp.solve(R, tau)
        d_fresh = QPDistributor(F_MAX).solve(R, tau)
        np.testing.assert_allclose(d_reused.forces, d_fresh.forces, atol=1e-9 * F_MAX.max())
    assert qp.backend.handle.wrapper is handle  # one OSQP problem, set up once


# --------------------------------------------------------------------------- infeasible


def infeasible_case(rng):
    R = moment_arms(rng)
    reach = np.abs(R).T @ F_MAX  # no torque beyond this is reachable on either joint
    return R, np.array([1.5 * reach[0], -0.2 * reach[1]])


def test_infeasible_torque_raises_with_least_violation_forces(rng):
    for _ in range(20):
        R, tau = infeasible_case(rng)
        with pytest.raises(InfeasibleTorque, match="cannot be produced") as info:
            QPDistributor(F_MAX).solve(R, tau)
        e = info.value
        np.testing.assert_array_equal(e.tau, tau)
        np.testing.assert_allclose(e.shortfall, tau - R.T @ e.forces, atol=1e-12)
        assert np.all(e.forces >= 0) and np.all(e.forces <= F_MAX)
        # No admissible F does better: a bounded least-squares solver (BVLS) agrees.
        best = lsq_linear(R.T, tau, bounds=(np.zeros(6), F_MAX), method="bvls", tol=1e-14)
        best_norm = np.linalg.norm(tau - R.T @ best.x)
        assert np.linalg.norm(e.shortfall) <= best_norm + 1e-7 * np.linalg.norm(tau)
        assert np.linalg.norm(e.shortfall) > 1.0


def test_infeasible_is_detected_by_daqp_backend_too(rng):
    R, tau = infeasible_case(rng)
    with pytest.raises(InfeasibleTorque) as info:
        QPDistributor(F_MAX, solver="daqp").solve(R, tau)
    np.testing.assert_allclose(info.value.shortfall, tau - R.T @ info.value.forces, atol=1e-12)


def test_infeasible_warn_returns_best_effort_that_fails_its_check(rng):
    R, tau = infeasible_case(rng)
    qp = QPDistributor(F_MAX, on_infeasible="warn")
    with pytest.warns(InfeasibleTorqueWarning, match="least-violation"):
        d = qp.solve(R, tau)
    assert d.status == "infeasible"
    assert np.all(d.forces >= 0) and np.all(d.forces <= F_MAX)
    with pytest.raises(ConstraintViolation, match="shoulder torque"):
        d.check()


def test_solver_recovers_after_an_infeasible_torque(rng):
    qp = QPDistributor(F_MAX)
    R, tau = feasible_problems(rng, 1)[0]
    before = qp.solve(R, tau).forces
    R_bad, tau_bad = infeasible_case(rng)
    with pytest.raises(InfeasibleTorque):
        qp.solve(R_bad, tau_bad)
    np.testing.assert_allclose(qp.solve(R, tau).forces, before, atol=1e-9 * F_MAX.max())


def test_torque_on_the_boundary_of_the_reachable_set(rng):
    # A vertex of the reachable zonotope: every muscle at a bound. Reachable, but
    # only just; the answer must verify (and is unique: that vertex's forces).
    R = moment_arms(rng)
    F = np.where(np.sign(R[:, 0]) > 0, F_MAX, 0.0)
    d = QPDistributor(F_MAX).solve(R, R.T @ F).check()
    np.testing.assert_allclose(d.forces, F, atol=1e-5 * F_MAX.max())


def test_rank_deficient_R_is_infeasible_with_a_clear_message():
    with pytest.raises(InfeasibleTorque, match=r"R has rank 0 < 2"):
        QPDistributor(F_MAX).solve(np.zeros((6, 2)), [5.0, 1.0])
    # Rank 1 but tau on the one reachable line: a valid QP, solved.
    R = np.outer([1.0, -1.0, 0.5, -0.5, 2.0, -2.0], [0.03, 0.01])
    d = QPDistributor(F_MAX).solve(R, R.T @ np.array([100, 0, 50, 0, 10, 0.0])).check()
    np.testing.assert_allclose(d.forces, daqp_forces(R, d.tau), atol=1e-6 * F_MAX.max())
    with pytest.raises(InfeasibleTorque, match=r"R has rank 1 < 2"):
        QPDistributor(F_MAX).solve(R, [1.0, -3.0])


# --------------------------------------------------------------------------- muscle failure


def test_disabled_muscle_gets_exactly_zero_and_the_rest_redistribute(rng):
    qp = QPDistributor(F_MAX, names=MUSCLE_NAMES)
    qp.disable("biarticular_flexor")
    assert np.all(np.isfinite(qp.weights)) and qp.f_max[4] == 0.0
    f_max = F_MAX.copy()
    f_max[4] = 0.0
    for R, tau in feasible_problems(rng, 40, f_max=f_max):
        d = qp.solve(R, tau).check()
        assert d.forces[4] == 0.0 and d.at_lower[4] and d.at_upper[4]
        np.testing.assert_allclose(d.forces, daqp_forces(R, tau, f_max), atol=1e-6 * F_MAX.max())
    qp.enable("biarticular_flexor")
    np.testing.assert_array_equal(qp.f_max, F_MAX)


def test_disable_by_index_and_f_max_setter(rng):
    (R, tau), = feasible_problems(rng, 1, f_max=F_MAX * np.array([1, 1, 0, 1, 1, 1]))
    qp = QPDistributor(F_MAX)
    qp.solve(R, tau)  # set up first, so the updates go to the live OSQP problem
    qp.disable(2)
    assert qp.solve(R, tau).forces[2] == 0.0
    qp.f_max = F_MAX * 0.5
    d = qp.solve(R, 0.1 * tau).check()
    assert np.all(d.forces <= 0.5 * F_MAX)
    np.testing.assert_allclose(d.forces, daqp_forces(R, 0.1 * tau, 0.5 * F_MAX),
                               atol=1e-6 * F_MAX.max())


def test_losing_muscles_can_make_a_torque_unreachable(rng):
    R = moment_arms(rng)
    qp = QPDistributor(F_MAX)
    for name in ("shoulder_flexor", "biarticular_flexor"):
        qp.disable(name)
    with pytest.raises(InfeasibleTorque, match="disabled: shoulder_flexor, biarticular_flexor"):
        qp.solve(R, np.array([10.0, 0.0]))


# --------------------------------------------------------------------------- result object


def test_check_names_the_failing_muscle_and_joint():
    R = np.array([[0.04, 0], [-0.04, 0], [0, 0.03], [0, -0.03], [0.02, 0.02], [-0.02, -0.02]])
    F = np.array([100.0, 0, 50, 0, 900, 0])  # biarticular_flexor above its 400 N
    d = Distribution(forces=F, R=R, tau=R.T @ F, lower=np.zeros(6), upper=F_MAX, status="x",
                     iterations=0, method="test", names=MUSCLE_NAMES, cost=0.0)
    with pytest.raises(ConstraintViolation, match="biarticular_flexor force 900 N exceeds"):
        d.check()
    d = Distribution(forces=F * 0.1, R=R, tau=np.array([2.2, 2.0]), lower=np.zeros(6),
                     upper=F_MAX, status="x", iterations=0, method="test", names=MUSCLE_NAMES,
                     cost=0.0)
    with pytest.raises(ConstraintViolation, match="elbow torque"):
        d.check()


def test_distribute_matches_the_classes(rng):
    R, tau = feasible_problems(rng, 1)[0]
    np.testing.assert_array_equal(distribute(R, tau).forces,
                                  PseudoInverseDistributor().solve(R, tau).forces)
    d = distribute(R, tau, method="qp", f_max=F_MAX)
    np.testing.assert_allclose(d.forces, QPDistributor(F_MAX).solve(R, tau).forces, atol=1e-9)
    assert d.method == "qp:osqp" and d.status == "solved" and d.iterations > 0
    assert d.cost == pytest.approx(np.sum((d.forces / F_MAX) ** 2))


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("R", "tau", "match"),
    [
        (np.zeros((5, 2)), [1.0, 0.0], r"R has 5 rows \(muscles\) but (k_c|f_max) has 6 entries"),
        (np.zeros((6, 3)), [1.0, 0.0], r"R must have shape \(6, 2\)"),
        (np.zeros((3, 6, 2)), [1.0, 0.0], r"one posture per solve"),
        (np.ones((6, 2)), [1.0, 0.0, 2.0], r"tau must have shape \(\.\.\., 2\)"),
        (np.ones((6, 2)), [1.0, np.nan], r"tau has a non-finite entry"),
        (np.full((6, 2), np.inf), [1.0, 0.0], r"R has a non-finite entry"),
    ],
)
@pytest.mark.parametrize("method", ["pinv", "qp"])
def test_bad_shapes_name_the_argument(R, tau, match, method):
    options = {"f_max": F_MAX} if method == "qp" else {}
    with pytest.raises(ValueError, match=match):
        distribute(R, tau, method=method, **options)


def test_bad_options_are_named():
    with pytest.raises(ValueError, match="f_max of elbow_extensor is -1"):
        QPDistributor(np.array([1.0, 1, 1, -1, 1, 1]))
    with pytest.raises(ValueError, match="weights of shoulder_flexor is 0"):
        QPDistributor(F_MAX, weights=np.array([0.0, 1, 1, 1, 1, 1]))
    with pytest.raises(ValueError, match=r"weights must have shape \(6,\)"):
        QPDistributor(F_MAX, weights=np.ones(4))
    with pytest.raises(ValueError, match="solver 'nope' is not installed"):
        QPDistributor(F_MAX, solver="nope")
    with pytest.raises(ValueError, match="on_infeasible must be"):
        QPDistributor(F_MAX, on_infeasible="ignore")
    with pytest.raises(ValueError, match="no muscle named 'biceps'"):
        QPDistributor(F_MAX).disable("biceps")
    with pytest.raises(ValueError, match="muscle index 6 out of range"):
        QPDistributor(F_MAX).disable(6)
    with pytest.raises(ValueError, match="needs f_max"):
        distribute(np.ones((6, 2)), [0.0, 0.0], method="qp")
    with pytest.raises(ValueError, match="method must be 'pinv' or 'qp'"):
        distribute(np.ones((6, 2)), [0.0, 0.0], method="lsq")


# --------------------------------------------------------------------------- real muscles


def test_real_muscle_set_along_the_bend_stretch_trajectory(arm):
    muscles = biarticular.load_muscles(arm)
    from biarticular.dynamics import inverse_dynamics

    t = np.linspace(0.0, 1.0, 101)
    q = np.stack([np.pi / 4 * (1 - np.cos(2 * np.pi * t))] * 2, axis=-1)
    v = np.stack([np.pi / 2 * np.pi * np.sin(2 * np.pi * t)] * 2, axis=-1)
    a = np.stack([np.pi**3 * np.cos(2 * np.pi * t)] * 2, axis=-1)
    tau = inverse_dynamics(arm.params, q, v, a)
    R = muscles.moment_arms(q)
    qp = QPDistributor(muscles.f_max, names=muscles.names)
    for k in range(t.size):
        d = qp.solve(R[k], tau[k]).check()
        np.testing.assert_allclose(d.forces, daqp_forces(R[k], tau[k], muscles.f_max),
                                   atol=1e-6 * muscles.f_max.max())


@pytest.mark.parametrize("solver", ["osqp", *sorted(set(qpsolvers.available_solvers) - {"osqp"})])
def test_paper_preset_at_rest_is_rejected_clearly_by_both_methods(arm, solver):
    """The paper's geometry at q = 0 has R = 0 (all points on one line;
    docs/equations.md#muscle-geometry)."""
    muscles = biarticular.load_muscles(arm, "paper")
    R = muscles.moment_arms(np.zeros(2))
    assert np.linalg.matrix_rank(R) == 0  # numpy's SVD, not the library's rank test
    tau = np.array([5.0, -1.0])
    with pytest.raises(ValueError, match=r"pinv: R has rank 0 < 2 at this posture"):
        PseudoInverseDistributor().solve(R, tau)
    qp = QPDistributor(muscles.f_max, solver=solver, names=muscles.names)
    with pytest.raises(InfeasibleTorque, match=r"R has rank 0 < 2 at this posture") as err:
        qp.solve(R, tau)
    # With R = 0 no force produces any torque, so the shortfall is the whole torque.
    np.testing.assert_allclose(err.value.shortfall, tau, atol=1e-12)
    assert np.all(err.value.forces >= 0) and np.all(err.value.forces <= muscles.f_max)
    # Zero torque is the one torque R = 0 can produce; least effort is then F = 0.
    np.testing.assert_allclose(qp.solve(R, np.zeros(2)).check().forces, 0.0, atol=1e-9)


def test_newton_solver_agrees_with_osqp_along_the_trajectory_and_when_infeasible(arm):
    muscles = biarticular.load_muscles(arm)
    from biarticular.dynamics import inverse_dynamics

    t = np.linspace(0.0, 1.0, 201)
    q = np.stack([np.pi / 4 * (1 - np.cos(2 * np.pi * t))] * 2, axis=-1)
    v = np.stack([np.pi**2 / 2 * np.sin(2 * np.pi * t)] * 2, axis=-1)
    a = np.stack([np.pi**3 * np.cos(2 * np.pi * t)] * 2, axis=-1)
    tau = inverse_dynamics(arm.params, q, v, a)
    R = muscles.moment_arms(q)
    newton = QPDistributor(muscles.f_max, solver="newton", names=muscles.names)
    osqp = QPDistributor(muscles.f_max, solver="osqp", names=muscles.names)
    for k in range(len(t)):
        a_sol, b_sol = newton.solve(R[k], tau[k]).check(), osqp.solve(R[k], tau[k])
        np.testing.assert_allclose(a_sol.forces, b_sol.forces, atol=1e-6)
        assert a_sol.status == "solved"
    # a failed muscle is exactly zero, the others redistribute like OSQP's
    for d in (newton, osqp):
        d.disable("biarticular_flexor")
    s_n, s_o = newton.solve(R[50], tau[50]), osqp.solve(R[50], tau[50])
    assert s_n.forces[4] == 0.0
    np.testing.assert_allclose(s_n.forces, s_o.forces, atol=1e-6)
    # unreachable: the same InfeasibleTorque, with the same shortfall
    big = np.array([400.0, -300.0])  # far beyond the ~30-50 N m the muscles reach
    with pytest.raises(InfeasibleTorque) as e_n:
        newton.solve(R[50], big)
    with pytest.raises(InfeasibleTorque) as e_o:
        osqp.solve(R[50], big)
    np.testing.assert_allclose(e_n.value.shortfall, e_o.value.shortfall, atol=1e-6)
    # and the next reachable torque is solved again (the warm start was reset)
    np.testing.assert_allclose(newton.solve(R[51], tau[51]).forces,
                               osqp.solve(R[51], tau[51]).forces, atol=1e-6)


def test_torques_on_the_boundary_of_the_reachable_set_are_solved_not_rejected(arm):
    # Support points of the zonotope {R^T F : 0 <= F <= F_max}: F_i = F_max,i
    # where r_i . n > 0, else 0, for a direction n. Such a torque is reachable by
    # construction (those forces produce it) and lies on the boundary, where
    # ADMM stalls; an unconverged least-violation solve once rejected 2 of
    # these 2048 for the paper preset.
    for preset in ("paper", "default"):
        muscles = biarticular.load_muscles(arm, preset)
        qp = QPDistributor(muscles.f_max, names=muscles.names)
        for q1 in np.linspace(0.2, 1.6, 8):
            for q2 in np.linspace(0.3, 2.8, 8):
                R = muscles.moment_arms([q1, q2])
                for angle in np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False):
                    n = np.array([np.cos(angle), np.sin(angle)])
                    F = np.where(R @ n > 0.0, muscles.f_max, 0.0)
                    for fraction in (1.0, 0.999999):
                        qp.solve(R, fraction * (R.T @ F)).check()
