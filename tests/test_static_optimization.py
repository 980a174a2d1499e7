"""Static optimization (``biarticular.StaticOptimization``) against independent references.

Every problem is rebuilt here from the public Hill model: the active gain and
passive force of each muscle are ``hill.force_from_activation`` at a = 1 minus
at a = 0, and at a = 0 (so the test does not share the package's set-up), the
constraint sum_i (a_i g_i + p_i) r_i + reserves = tau with the moment arms of
``MuscleSet``. References: daqp (active set, through qpsolvers) for the
quadratic criteria, written in activations with a linear term for "force2"
(the package solves it in forces); scipy's SLSQP for the cubic criterion and
for OpenSim's formulation (passive force left out); scipy's HiGHS LP for the
smallest peak; KKT conditions recomputed here (multipliers by least squares
over the variables strictly inside their bounds, then signs and
complementarity); L-BFGS-B for the least-violation point of an unreachable
torque; and, in the loop, the forces recomputed from the recorded activations
through ``hill`` and ``MuscleSet``.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import qpsolvers
from scipy.optimize import linprog, minimize

import biarticular
from biarticular import InfeasibleTorque, Scenario, StaticOptimization, hill, simulate
from biarticular.dynamics import inverse_dynamics
from biarticular.static_optimization import CRITERIA, hill_terms
from biarticular.static_optimization.hill_terms import hill_terms_kernel, muscle_table

KKT_TOL = 1e-8
RESERVES = {"shoulder": 1.0, "elbow": 1.0}


@pytest.fixture(scope="module")
def muscles(arm):
    return biarticular.load_muscles(arm)


@pytest.fixture(scope="module")
def motion(arm):
    """The paper's bend-stretch motion at 1 kHz, one period: q, q', tau (N, 2)."""
    t = np.arange(1000) / 1000.0
    q = np.stack([np.pi / 4 * (1 - np.cos(2 * np.pi * t))] * 2, axis=-1)
    v = np.stack([np.pi**2 / 2 * np.sin(2 * np.pi * t)] * 2, axis=-1)
    a = np.stack([np.pi**3 * np.cos(2 * np.pi * t)] * 2, axis=-1)
    return q, v, inverse_dynamics(arm.params, q, v, a)


# --------------------------------------------------------------------------- references


def hill_problem(muscles, q, v, passive=True):
    """(R (6, 2), g (6,), p (6,)) from the public Hill model (module docstring)."""
    L, R = muscles.lengths_and_moment_arms(q)
    Ld = muscles.velocities(q, v)
    F0 = hill.force_from_activation(np.zeros(6), L, Ld, muscles)
    F1 = hill.force_from_activation(np.ones(6), L, Ld, muscles)
    return R, F1 - F0, (F0 if passive else np.zeros(6))


def activation_problem(muscles, q, v, tau, reserves=None, passive=True):
    """Rows A (2, m) of the constraint A x = b in x = (a, reserve activations), b, bounds."""
    R, g, p = hill_problem(muscles, q, v, passive)
    cols = [R * g[:, None]]
    joints = [muscles.arm.joint_names.index(j) for j in (reserves or {})]
    for j, T in zip(joints, (reserves or {}).values(), strict=True):
        e = np.zeros((1, 2))
        e[0, j] = T
        cols.append(e)
    A = np.vstack(cols).T
    k = len(joints)
    lb = np.r_[np.zeros(6), np.full(k, -np.inf)]
    ub = np.r_[np.ones(6), np.full(k, np.inf)]
    return A, np.asarray(tau) - R.T @ p, lb, ub, g, p, R


def gradient(criterion, muscles, x, g, p):
    """d criterion / dx in activations (reserve terms like a muscle's)."""
    n = 6
    grad = np.empty_like(x)
    a, r = x[:n], x[n:]
    if criterion == "activation2":
        grad[:n], grad[n:] = 2 * a, 2 * r
    elif criterion == "volume2":
        V = muscles.f_max * muscles.optimal_fiber_length
        grad[:n], grad[n:] = 2 * V / V.mean() * a, 2 * r
    elif criterion == "force2":
        grad[:n], grad[n:] = 2 * g * (a * g + p) / muscles.f_max**2, 2 * r
    elif criterion == "activation3":
        grad[:n], grad[n:] = 3 * a**2, 3 * r * np.abs(r)
    return grad


def kkt_violation(grad, A, b, lb, ub, x, tol=1e-9) -> float:
    """Largest KKT violation of min f s.t. A x = b, lb <= x <= ub at x, from grad f(x)."""
    at_lo = x <= lb + tol
    at_hi = x >= ub - tol
    free = ~(at_lo | at_hi)
    lam = np.linalg.lstsq(A[:, free].T, grad[free], rcond=None)[0] if np.any(free) else \
        np.linalg.lstsq(A.T, grad, rcond=None)[0]
    mu = grad - A.T @ lam  # = mu_lo - mu_up
    viol = [np.max(np.abs(A @ x - b)), max(0.0, np.max(lb - x)), max(0.0, np.max(x - ub))]
    viol.append(np.max(np.abs(mu[free]), initial=0.0))
    viol.append(max(0.0, -np.min(mu[at_lo & ~at_hi], initial=0.0)))
    viol.append(max(0.0, np.max(mu[at_hi & ~at_lo], initial=0.0)))
    return float(max(viol))


def daqp_activations(criterion, muscles, A, b, lb, ub, g, p):
    m = A.shape[1]
    k = m - 6
    if criterion == "activation2":
        P, qv = np.eye(m), np.zeros(m)
    elif criterion == "volume2":
        V = muscles.f_max * muscles.optimal_fiber_length
        P, qv = np.diag(np.r_[V / V.mean(), np.ones(k)]), np.zeros(m)
    else:  # force2 in activations: sum ((a g + p) / F_max)^2, a linear term
        c = g**2 / muscles.f_max**2
        P, qv = np.diag(np.r_[c, np.ones(k)]), np.r_[g * p / muscles.f_max**2, np.zeros(k)]
    big = 1e9
    return qpsolvers.solve_qp(2 * P, 2 * qv, A=A, b=b, lb=np.maximum(lb, -big),
                              ub=np.minimum(ub, big), solver="daqp")


def slsqp(fun, jac, A, b, lb, ub, x0):
    bounds = [(None if np.isinf(lo) else lo, None if np.isinf(hi) else hi)
              for lo, hi in zip(lb, ub, strict=True)]
    res = minimize(fun, x0, jac=jac, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "eq", "fun": lambda x: A @ x - b, "jac": lambda x: A}],
                   options={"ftol": 1e-15, "maxiter": 1000})  # fmt: skip
    # status 8 ("positive directional derivative"): no further progress in floating
    # point, i.e. converged to the precision asked; the constraint still has to hold
    assert res.success or res.status == 8, res.message
    assert np.max(np.abs(A @ res.x - b)) <= 1e-9
    return res.x


def linprog_peak(A, b, lb, ub) -> float:
    m = A.shape[1]
    A_ub = np.vstack([np.hstack([np.eye(m), -np.ones((m, 1))]),
                      np.hstack([-np.eye(m), -np.ones((m, 1))])])
    bounds = [(None if np.isinf(lo) else lo, None if np.isinf(hi) else hi)
              for lo, hi in zip(lb, ub, strict=True)] + [(0, None)]
    res = linprog(np.r_[np.zeros(m), 1.0], A_ub=A_ub, b_ub=np.zeros(2 * m),
                  A_eq=np.hstack([A, np.zeros((2, 1))]), b_eq=b, bounds=bounds, method="highs",
                  options={"primal_feasibility_tolerance": 1e-10,
                           "dual_feasibility_tolerance": 1e-10})  # fmt: skip
    assert res.status == 0, res.message
    return float(res.fun)


def variables(r) -> np.ndarray:
    """x = (activations, reserve activations of the joints that have a reserve)."""
    return np.r_[r.activations, r.reserve_activations[r.reserve_optimal_torques > 0]]


def samples(motion, step=25):
    q, v, tau = motion
    return [(q[k], v[k], tau[k]) for k in range(0, len(q), step)]


# --------------------------------------------------------------------------- the Hill terms


def test_hill_terms_equal_force_from_activation(muscles, motion):
    for q, v, _ in samples(motion, 50):
        _, g, p = hill_problem(muscles, q, v)
        L = muscles.lengths(q)
        terms = hill_terms(muscles, L, muscles.velocities(q, v))
        np.testing.assert_allclose(terms.gains, g, rtol=1e-12, atol=1e-9)
        np.testing.assert_allclose(terms.passive, p, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("passive_form", ["degroote2016", "opensim"])
def test_compiled_hill_terms_match_the_hill_module_with_pennation(rng, passive_form):
    """The loop's compiled mirror of the curves against ``biarticular.hill`` (numpy),
    at random states of a pennate muscle set, with both switches and both passive
    curves; the passive force is also F_max f_PE cos(alpha), eq. S1 at a = 0."""
    n = 5
    props = hill.MuscleProperties(
        f_max=rng.uniform(200, 1500, n), optimal_fiber_length=rng.uniform(0.05, 0.15, n),
        tendon_slack_length=rng.uniform(0.02, 0.2, n),
        max_contraction_velocity=rng.uniform(0.5, 1.5, n),
        pennation_angle=rng.uniform(0.0, 0.4, n), passive_form=passive_form,
    )  # fmt: skip
    table = muscle_table(props)
    for _ in range(200):
        L = props.tendon_slack_length + props.optimal_fiber_length * rng.uniform(0.4, 1.7, n)
        R = rng.normal(0.0, 0.04, (n, 2))
        v = rng.normal(0.0, 3.0, 2)
        for passive in (True, False):
            for fv in (True, False):
                ref = hill_terms(props, L, -(R @ v), passive=passive, force_velocity=fv)
                g, p = np.empty(n), np.empty(n)
                assert hill_terms_kernel(L, R, v[0], v[1], table, passive, fv, g, p) == -1
                np.testing.assert_allclose(g, ref.gains, rtol=1e-12, atol=1e-10)
                np.testing.assert_allclose(p, ref.passive, rtol=1e-12, atol=1e-10)
        at_rest = hill.force_from_activation(np.zeros(n), L, -(R @ v), props)
        np.testing.assert_allclose(hill_terms(props, L, -(R @ v)).passive, at_rest, rtol=1e-12,
                                   atol=1e-10)  # fmt: skip


# --------------------------------------------------------------------------- criteria


@pytest.mark.parametrize("criterion", ["activation2", "force2", "volume2"])
@pytest.mark.parametrize("reserves", [None, RESERVES])
def test_quadratic_criteria_match_daqp_and_their_kkt_conditions(muscles, motion, criterion,
                                                                reserves):
    so = StaticOptimization(muscles, criterion, reserves=reserves)
    solved = 0
    for q, v, tau in samples(motion):
        A, b, lb, ub, g, p, _ = activation_problem(muscles, q, v, tau, reserves)
        try:
            r = so.solve(q, v, tau).check()
        except InfeasibleTorque:
            assert reserves is None and daqp_activations(criterion, muscles, A, b, lb, ub, g,
                                                         p) is None
            continue
        x = variables(r)
        ref = daqp_activations(criterion, muscles, A, b, lb, ub, g, p)
        np.testing.assert_allclose(x, ref, atol=1e-7)
        assert kkt_violation(gradient(criterion, muscles, x, g, p), A, b, lb, ub, x) <= KKT_TOL
        solved += 1
    assert solved >= 30


@pytest.mark.parametrize("reserves", [None, RESERVES])
def test_cubic_criterion_kkt_and_slsqp(muscles, motion, reserves):
    so = StaticOptimization(muscles, "activation3", reserves=reserves)
    solved = 0
    for q, v, tau in samples(motion):
        A, b, lb, ub, g, p, _ = activation_problem(muscles, q, v, tau, reserves)
        try:
            r = so.solve(q, v, tau).check()
        except InfeasibleTorque:
            assert reserves is None
            continue
        x = variables(r)
        assert kkt_violation(gradient("activation3", muscles, x, g, p), A, b, lb, ub, x) \
            <= KKT_TOL
        cost = lambda y: float(np.sum(np.abs(y) ** 3))  # noqa: E731
        ref = slsqp(cost, lambda y: 3 * y * np.abs(y), A, b, lb, ub, np.clip(x + 0.01, lb, ub))
        assert cost(x) <= cost(ref) * (1 + 1e-10) + 1e-12  # SLSQP meets A x = b to 1e-9 only
        np.testing.assert_allclose(x, ref, atol=1e-5)
        assert r.cost == pytest.approx(cost(x), rel=1e-12)
        solved += 1
    assert solved >= 30


@pytest.mark.parametrize("reserves", [None, RESERVES])
def test_minmax_peak_equals_the_lp_optimum(muscles, motion, reserves):
    so = StaticOptimization(muscles, "minmax", reserves=reserves)
    for q, v, tau in samples(motion):
        A, b, lb, ub, *_ = activation_problem(muscles, q, v, tau, reserves)
        try:
            r = so.solve(q, v, tau).check()
        except InfeasibleTorque:
            assert reserves is None
            res = linprog(np.zeros(6), A_eq=A, b_eq=b, bounds=[(0, 1)] * 6, method="highs")
            assert res.status == 2  # infeasible
            continue
        x = variables(r)
        peak = float(np.max(np.abs(x)))
        assert peak == pytest.approx(linprog_peak(A, b, lb, ub), abs=KKT_TOL)
        assert r.cost == pytest.approx(peak, rel=1e-12)
        assert np.max(np.abs(A @ x - b)) <= 1e-9
    # the tie-break: the least sum of squares among the minimisers (SLSQP with the peak fixed)
    q, v, tau = samples(motion)[3]
    A, b, lb, ub, *_ = activation_problem(muscles, q, v, tau, reserves)
    r = so.solve(q, v, tau)
    x = variables(r)
    t = float(np.max(np.abs(x)))
    ref = slsqp(lambda y: float(y @ y), lambda y: 2 * y, A, b, np.maximum(lb, -t),
                np.minimum(ub, t), np.clip(x, 0, t))
    assert float(x @ x) <= float(ref @ ref) + 1e-9


def test_activation2_without_passive_force_is_opensims_formulation(muscles, motion):
    """min sum a^2 s.t. sum_i a_i F_max f_L f_V R_i = tau, 0 <= a <= 1 (OpenSim's static
    optimization), solved by SLSQP from the curves of ``hill`` directly."""
    so = StaticOptimization(muscles, "activation2", passive=False)
    compared = 0
    for q, v, tau in samples(motion, 20):
        L, R = muscles.lengths_and_moment_arms(q)
        state = hill.fiber_state(L, muscles.velocities(q, v), muscles)
        gain = muscles.f_max * hill.active_force_length(state.l_norm) * hill.force_velocity(
            state.v_norm)
        A = (R * gain[:, None]).T
        try:
            r = so.solve(q, v, tau).check()
        except InfeasibleTorque:
            continue
        ref = slsqp(lambda a: float(a @ a), lambda a: 2 * a, A, tau, np.zeros(6), np.ones(6),
                    np.full(6, 0.1))
        np.testing.assert_allclose(r.activations, ref, atol=1e-8)
        assert np.array_equal(r.passive_forces, np.zeros(6))
        np.testing.assert_allclose(r.forces, r.activations * gain, rtol=1e-12, atol=1e-9)
        compared += 1
    assert compared >= 40


def test_other_solvers_and_weights_give_the_same_answers(muscles, motion):
    """solver="daqp" (one qpsolvers call) for a quadratic criterion and "highs" (scipy's
    linprog) for the peak of "minmax" against the exact methods; weights w_i against
    daqp on sum w_i a_i^2."""
    w = np.array([1.0, 2.0, 0.5, 1.5, 3.0, 1.0])
    pairs = [(StaticOptimization(muscles, "activation2", reserves=RESERVES, solver="daqp"),
              StaticOptimization(muscles, "activation2", reserves=RESERVES), 1e-6),
             (StaticOptimization(muscles, "minmax", reserves=RESERVES, solver="highs"),
              StaticOptimization(muscles, "minmax", reserves=RESERVES), 1e-6)]
    weighted = StaticOptimization(muscles, weights=w, reserves=RESERVES)
    for q, v, tau in samples(motion, 100):
        for other, exact, tol in pairs:
            np.testing.assert_allclose(other.solve(q, v, tau).check().activations,
                                       exact.solve(q, v, tau).activations, atol=tol)
        A, b, lb, ub, *_ = activation_problem(muscles, q, v, tau, RESERVES)
        ref = qpsolvers.solve_qp(2 * np.diag(np.r_[w, 1.0, 1.0]), np.zeros(8), A=A, b=b,
                                 lb=np.maximum(lb, -1e9), ub=np.minimum(ub, 1e9), solver="daqp")
        np.testing.assert_allclose(variables(weighted.solve(q, v, tau)), ref, atol=1e-7)


# --------------------------------------------------------------------------- reserves


def test_a_torque_beyond_the_muscles_is_met_by_the_reserves(muscles, motion):
    q, v, tau = samples(motion)[5]
    big = 4.0 * tau + np.array([30.0, -20.0])
    with pytest.raises(InfeasibleTorque):
        StaticOptimization(muscles).solve(q, v, big)
    so = StaticOptimization(muscles, reserves={"shoulder": 2.0, "elbow": 5.0})
    r = so.solve(q, v, big).check()
    assert r.reserve_used and abs(r.reserve_torques[0]) > 10.0
    np.testing.assert_allclose(r.reserve_torques, r.reserve_activations * [2.0, 5.0],
                               rtol=1e-14)  # fmt: skip
    np.testing.assert_allclose(r.muscle_torque + r.reserve_torques, big, atol=1e-9)
    # the criterion includes the reserves: sum a^2 + sum a_r^2, the optimum of daqp's problem
    reserves = {"shoulder": 2.0, "elbow": 5.0}
    A, b, lb, ub, g, p, _ = activation_problem(muscles, q, v, big, reserves)
    ref = daqp_activations("activation2", muscles, A, b, lb, ub, g, p)
    x = variables(r)
    np.testing.assert_allclose(x, ref, atol=1e-7)
    assert r.cost == pytest.approx(float(x @ x), rel=1e-12)
    assert r.cost > float(r.activations @ r.activations) + 1.0


def test_a_reserve_on_one_joint_only(muscles, motion):
    q, v, tau = samples(motion)[5]
    so = StaticOptimization(muscles, reserves={"elbow": 1.0})
    r = so.solve(q, v, tau + [0.0, 40.0]).check()
    assert r.reserve_torques[0] == 0.0 and r.reserve_torques[1] > 1.0
    with pytest.raises(InfeasibleTorque):
        so.solve(q, v, tau + [200.0, 0.0])  # the shoulder has no reserve


def test_reserves_make_up_the_shortfall_and_little_else(muscles, motion):
    """A quadratic criterion uses every variable a little (its marginal cost at 0 is 0),
    so with reserves of 1 N m they share a few per cent of the torque where the muscles
    alone suffice; where they do not, the reserves make at least the shortfall of the
    muscles' least-violation solution."""
    so, alone = StaticOptimization(muscles, reserves=RESERVES), StaticOptimization(muscles)
    short = 0
    # the motion's own torques (within reach of the calibrated preset) and the same
    # torques tripled (some beyond the muscles)
    cases = [(q, v, scale * tau) for q, v, tau in samples(motion, 5) for scale in (1.0, 3.0)]
    for q, v, tau in cases:
        r = so.solve(q, v, tau).check()
        try:
            alone.solve(q, v, tau)
        except InfeasibleTorque as exc:
            short += 1
            assert np.max(np.abs(r.reserve_torques)) >= np.max(np.abs(exc.shortfall)) * (1 - 1e-9)
            continue
        assert np.max(np.abs(r.reserve_torques)) <= 0.05 * np.max(np.abs(tau))
    assert short > 0


def test_an_unreachable_torque_raises_with_the_least_violation_solution(muscles, motion):
    q, v, tau = samples(motion)[5]
    big = 4.0 * tau + np.array([30.0, -20.0])
    with pytest.raises(InfeasibleTorque, match="reserves=") as info:
        StaticOptimization(muscles).solve(q, v, big)
    exc = info.value
    a = exc.activations
    assert np.all((a >= 0) & (a <= 1))
    R, g, p = hill_problem(muscles, q, v)
    np.testing.assert_allclose(exc.forces, a * g + p, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(exc.shortfall, big - R.T @ exc.forces, atol=1e-9)
    A, b, *_ = activation_problem(muscles, q, v, big)
    best = minimize(lambda y: float(np.sum((A @ y - b) ** 2)), np.full(6, 0.5),
                    jac=lambda y: 2 * A.T @ (A @ y - b), method="L-BFGS-B",
                    bounds=[(0, 1)] * 6, options={"ftol": 1e-15, "gtol": 1e-12})  # fmt: skip
    assert np.linalg.norm(exc.shortfall) <= np.sqrt(best.fun) + 1e-6


# --------------------------------------------------------------------------- the fast path


@pytest.mark.parametrize("criterion", CRITERIA)
def test_fast_path_equals_solve(muscles, motion, criterion):
    fast = StaticOptimization(muscles, criterion, reserves=RESERVES)
    checked = StaticOptimization(muscles, criterion, reserves=RESERVES)
    for q, v, tau in samples(motion, 10):
        F, a, reserve = fast.solve_unchecked(q.copy(), v.copy(), tau.copy())
        r = checked.solve(q, v, tau)
        np.testing.assert_allclose(F, r.forces, atol=1e-9)
        np.testing.assert_allclose(a, r.activations, atol=1e-12)
        np.testing.assert_allclose(reserve, r.reserve_torques, atol=1e-9)


def test_fast_path_raises_what_solve_raises(muscles, motion):
    q, v, tau = samples(motion)[5]
    so = StaticOptimization(muscles)
    with pytest.raises(InfeasibleTorque) as info:
        so.solve_unchecked(q.copy(), v.copy(), 4.0 * tau + np.array([30.0, -20.0]))
    assert info.value.activations is not None
    _, a, reserve = so.solve_unchecked(q.copy(), v.copy(), tau.copy())  # recovers
    assert np.all((a >= 0) & (a <= 1)) and np.array_equal(reserve, np.zeros(2))


def test_a_disabled_muscle_makes_no_force(muscles, motion):
    so = StaticOptimization(muscles, reserves=RESERVES)
    so.disable("biarticular_flexor")
    for q, v, tau in samples(motion, 100):
        r = so.solve(q, v, tau).check()
        F, a, _ = so.solve_unchecked(q.copy(), v.copy(), tau.copy())
        assert r.forces[4] == 0.0 and r.activations[4] == 0.0 and F[4] == 0.0 and a[4] == 0.0
    so.enable("biarticular_flexor")
    assert so.f_max[4] == muscles.f_max[4]


# --------------------------------------------------------------------------- bad input


def test_bad_input_names_the_problem(muscles):
    with pytest.raises(ValueError, match=r"criterion .*'activation2'"):
        StaticOptimization(muscles, "activaton2")
    with pytest.raises(ValueError, match="unknown joint 'wrist'"):
        StaticOptimization(muscles, reserves={"wrist": 10.0})
    with pytest.raises(ValueError, match=r"reserves\['elbow'\] must be an optimal torque > 0"):
        StaticOptimization(muscles, reserves={"elbow": -1.0})
    with pytest.raises(ValueError, match=r"weights must have shape \(6,\)"):
        StaticOptimization(muscles, weights=np.ones(5))
    with pytest.raises(ValueError, match="weights of shoulder_flexor"):
        StaticOptimization(muscles, weights=np.r_[0.0, np.ones(5)])
    with pytest.raises(ValueError, match="solver"):
        StaticOptimization(muscles, "activation3", solver="daqp")
    so = StaticOptimization(muscles)
    with pytest.raises(ValueError, match="tau"):
        so.solve([0.1, 0.2], [0.0, 0.0], [np.nan, 0.0])
    with pytest.raises(ValueError, match=r"q must have shape \(2,\)"):
        so.solve([0.1, 0.2, 0.3], [0.0, 0.0], [1.0, 0.0])


def test_a_posture_where_a_fibre_is_undefined_is_named(muscles):
    """Tendons 0.3 m longer than the muscle file's: every fibre length is <= 0."""
    short = copy.copy(muscles)
    short.tendon_slack_length = muscles.tendon_slack_length + 0.3
    so = StaticOptimization(short)
    with pytest.raises(ValueError, match=r"q = \[0\.1, 0\.2\] rad .*shoulder_flexor.*tendon slack"):
        so.solve([0.1, 0.2], [0.0, 0.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="shoulder_flexor"):
        so.solve_unchecked(np.array([0.1, 0.2]), np.zeros(2), np.array([1.0, 0.0]))


# --------------------------------------------------------------------------- in the loop


def loop_check(result, muscles):
    """Activations in [0, 1]; forces recomputed from them through hill and MuscleSet;
    the applied torque R^T F + reserves against the command (N m)."""
    a = result.activations
    assert np.all(np.isfinite(a)) and a.min() >= 0.0 and a.max() <= 1.0
    L, R = muscles.lengths_and_moment_arms(result.q)
    F = hill.force_from_activation(a, L, muscles.velocities(result.q, result.v), muscles)
    np.testing.assert_allclose(F, result.forces, rtol=1e-10, atol=1e-8)
    reserve = result.tau - np.einsum("nij,ni->nj", R, F)
    return reserve, np.max(np.abs(result.tau - result.tau_cmd))


@pytest.fixture(scope="module")
def so_run_with_reserves():
    return simulate(Scenario(distribution="so", duration=1.0, reserves=RESERVES), progress=False)


def test_in_the_loop_activations_are_the_optimizers_and_torques_are_met(
        so_run_with_reserves, muscles):
    r = so_run_with_reserves
    assert r.summary()["infeasible_steps"] == 0
    _, miss = loop_check(r, muscles)
    assert miss <= 1e-9


def test_in_the_loop_no_reserve_is_needed_on_the_papers_motion(muscles):
    """The paper's motion at 1 kHz with "activation2" and no reserve: every step
    feasible, activations in [0, 1], R^T F = tau to 1e-9 N m (recomputed)."""
    r = simulate(Scenario(distribution="so", duration=1.0), progress=False)
    _, miss = loop_check(r, muscles)  # activations in [0, 1] hold even where infeasible
    assert r.summary()["infeasible_steps"] == 0
    assert miss <= 1e-9


# --------------------------------------------------------------------------- the scenario


def test_scenario_fields_validate_and_round_trip():
    sc = Scenario(distribution="so", criterion="minmax", reserves={"shoulder": 2})
    assert sc.reserves == {"shoulder": 2.0}
    assert Scenario.from_toml(sc.to_toml()) == sc
    with pytest.raises(ValueError, match=r"Scenario.criterion .*did you mean 'minmax'"):
        Scenario(distribution="so", criterion="minimax")
    with pytest.raises(ValueError, match="need distribution='so'"):
        Scenario(distribution="qp", reserves={"shoulder": 1.0})
    with pytest.raises(ValueError, match=r"Scenario.reserves\['elbow'\]"):
        Scenario(distribution="so", reserves={"elbow": 0.0})
    with pytest.raises(ValueError, match="unknown joint 'wrist'"):
        simulate(Scenario(distribution="so", duration=0.01, reserves={"wrist": 1.0}),
                 progress=False)
