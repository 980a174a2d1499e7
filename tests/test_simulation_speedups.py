"""The simulation's fast paths give the same numbers as the straightforward code.

Two kinds of checks:

* whole runs: ``simulate`` on fixed scenarios (QP and pinv, base and paper
  laws, noise, a muscle failure, payload events, 1 and 10 kHz, a divergence)
  against reference results written by the code *before* the speed-ups
  (tests/data/simulation_reference/, commit e5dfa22), to 1e-8 relative;
* each fast path against the public, validating function it shortcuts, on
  random states: the compiled controller and desired sample vs
  ``SlidingModeController`` and ``BendStretch.sample`` (bit for bit), the
  held-torque RK4 vs ``rk4_step`` (bit for bit), single-posture moment arms
  vs the batched numpy path, the batched segment sums vs a per-segment loop,
  the base law's update vs a numpy transcription of the law (np.linalg.inv,
  np.clip), the paper law's split update vs ``update``, the QP and pinv fast
  paths vs ``solve`` (infeasible torques and a disabled muscle included), the
  one-call control step vs the public calls one by one, the interpreted
  kernels vs the compiled ones, the Hill model's undefined-activation mask vs
  what ``hill.activation_from_force`` refuses, and the cheap divergence test
  on NaN and huge estimates. (The activations of a run with undefined entries
  are checked muscle by muscle in tests/test_simulation_errors.py.)

Regenerate the references (only when a change of results is intended) with the
old code on the path: ``PYTHONPATH=<old tree> python tests/test_simulation_speedups.py``.
A change of the muscles' Hill parameters alone (optimal fibre and tendon slack
lengths, pennation: not the paths or F_max, so not the loop) moves only the
``activations``, which ``simulate`` computes after the run from the recorded
forces: ``PYTHONPATH=. python tests/test_simulation_speedups.py --activations``
rewrites those and keeps every other stored array as written (done when the
default preset's fibres were calibrated, docs/muscles.md "Fibre calibration").
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from biarticular.errors import SimulationDiverged
from biarticular.scenario import Scenario
from biarticular.simulation import Result, simulate

REFERENCE_DIR = Path(__file__).parent / "data" / "simulation_reference"
NOISE = {"q": 1e-5, "v": 1e-4}
#: Reference-run tolerance, relative to each array's largest value (and at
#: least 1). The loop's arrays are in fact bit-identical to the reference (the
#: fast paths repeat the same floating-point operations in the same order);
#: the activations, recomputed after the run by the batched muscle path, move
#: by < 2e-17. Sensitivity, measured by perturbing the desired trajectory in
#: the loop: a 1-ulp change passes, a relative change of 1e-14 fails one run
#: (the loop amplifies it), 1e-12 fails six of the eight. The tolerance is
#: 1e-8, not 1e-12: on this machine the runs agree bit for bit, but another
#: numpy/libm (a newer wheel, another CPU's SIMD sin/cos) may change last bits,
#: which the closed loop amplifies by orders of magnitude; a change of logic
#: (a dropped term, a wrong sign, a stale estimate) moves results far more.
RTOL = 1e-8


def reference_scenarios() -> dict[str, Scenario]:
    """The fixed scenarios of the reference runs (0.4 s each, events inside).

    The QP runs name ``qp_solver="osqp"``: the references were written when OSQP
    was the loop's default (the exact solver's runs are compared with these in
    ``test_exact_qp_solver_closes_the_loop_like_osqp``).
    """
    return {
        "qp_base_events": Scenario(
            distribution="qp", qp_solver="osqp", duration=0.4, noise=NOISE, seed=3,
            muscle_failures={"biarticular_flexor": 0.2}, payload=[(0.1, 1.0)],
        ),
        "pinv_paper_sat_events": Scenario.paper(
            switching="sat", duration=0.4, noise=NOISE,
            payload=[(0.1, 0.5)], muscle_failures={"elbow_flexor": 0.3},
        ),
        "qp_paper_sat_difference": Scenario.paper(
            switching="sat", distribution="qp", qp_solver="osqp",
            measured_acceleration="difference", duration=0.4,
        ),
        "none_base_gradient_linear_payload": Scenario(
            distribution="none", rls=False, duration=0.4, payload=[(0.15, 1.0)],
            switching="linear",
        ),
        "pinv_base_forgetting_substeps": Scenario(
            distribution="pinv", duration=0.4, forgetting=0.995, substeps=2,
            payload=[(0.1, 1.0), (0.3, 0.0)],
        ),
        "qp_none_sgn_noise": Scenario(
            distribution="qp", qp_solver="osqp", adaptation="none", switching="sgn", duration=0.2,
            noise=NOISE,
        ),
        # the preset as it was when the reference was written (since then it
        # also filters the prediction error, weighs it xi = 1e4 and restarts on
        # a change: tests/test_identification.py)
        "qp_recommended_10khz": Scenario.recommended(
            duration=0.05, qp_solver="osqp", xi=100.0, prediction="acceleration",
            restart_on_change=False,
        ),
        "paper_sgn_diverges": Scenario.paper(distribution="none", duration=0.05),
    }  # fmt: skip


def _run(scenario: Scenario) -> dict[str, np.ndarray]:
    """The arrays of a run, or of its divergence diagnostic."""
    try:
        r = simulate(scenario, progress=False)
    except SimulationDiverged as exc:
        state = {k: np.asarray(v) for k, v in exc.state.items()}
        return {"diverged_at": np.array(exc.time), **state}
    return {name: np.asarray(getattr(r, name)) for name in Result._ARRAYS}


def rewrite_activations(directory: Path = REFERENCE_DIR) -> None:
    """Replace the stored ``activations`` by a new run's; every other array stays.

    Refused where a new run's other arrays leave the reference tolerance: then the
    loop itself changed, and the whole reference needs the old code's rewrite.
    """
    for name, sc in reference_scenarios().items():
        path = directory / f"{name}.npz"
        with np.load(path) as z:
            ref = {k: z[k] for k in z.files}
        if "activations" not in ref:
            continue
        new = _run(sc)
        for key, want in ref.items():
            if key == "activations" or want.dtype == bool:
                continue
            finite = np.isfinite(want)
            scale = max(1.0, float(np.abs(want[finite]).max())) if finite.any() else 1.0
            worst = float(np.abs(new[key][finite] - want[finite]).max()) if finite.any() else 0.0
            if worst > RTOL * scale:
                raise SystemExit(f"{name}: {key} moved by {worst:.3g}: the loop changed")
        ref["activations"] = new["activations"]
        np.savez_compressed(path, **ref)
        print("rewrote the activations of", path)


def write_references(directory: Path = REFERENCE_DIR) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    for name, sc in reference_scenarios().items():
        np.savez_compressed(directory / f"{name}.npz", **_run(sc))
        print("wrote", directory / f"{name}.npz")


# ----------------------------------------------------------------- whole runs
@pytest.mark.parametrize("name", list(reference_scenarios()))
def test_simulate_matches_the_reference_run(name):
    path = REFERENCE_DIR / f"{name}.npz"
    with np.load(path) as z:
        ref = {k: z[k] for k in z.files}
    new = _run(reference_scenarios()[name])
    assert sorted(new) == sorted(ref)
    for key, want in ref.items():
        got = new[key]
        assert got.shape == want.shape, key
        if want.dtype == bool:
            np.testing.assert_array_equal(got, want, err_msg=key)
            continue
        np.testing.assert_array_equal(np.isnan(got), np.isnan(want), err_msg=key)
        finite = np.isfinite(want)
        if not finite.any():
            continue
        scale = max(1.0, float(np.abs(want[finite]).max()))
        worst = float(np.abs(got[finite] - want[finite]).max())
        assert worst <= RTOL * scale, f"{name}: {key} differs by {worst:.3g} (scale {scale:.3g})"



@pytest.mark.parametrize("name", [n for n, sc in reference_scenarios().items()
                                  if sc.distribution != "none"])
def test_reference_activations_are_the_hill_inverse_of_the_reference_forces(name, arm):
    """The stored activations against eq. S1 typed here (rigid tendon, no pennation, the
    published curves): a F_max f_L f_V + F_max f_PE = F with the stored forces, states and
    the scenario's muscle file; every stored activation defined (finite)."""
    from biarticular import hill

    with np.load(REFERENCE_DIR / f"{name}.npz") as z:
        q, v, forces, act = z["q"], z["v"], z["forces"], z["activations"]
    muscles = reference_scenarios()[name].load_muscles(arm)
    assert np.isfinite(act).all()
    l_norm = (muscles.lengths(q) - muscles.tendon_slack_length) / muscles.optimal_fiber_length
    v_norm = muscles.velocities(q, v) / muscles.max_contraction_velocity
    f_pe = (np.exp(4.0 * (l_norm - 1.0) / 0.6) - 1.0) / (np.exp(4.0) - 1.0)
    rebuilt = muscles.f_max * (act * hill.active_force_length(l_norm)
                               * hill.force_velocity(v_norm) + f_pe)
    np.testing.assert_allclose(rebuilt, forces, rtol=1e-9, atol=1e-7)
    # the recalibrated preset: fibres within 0.5..1.5 l_opt, as along the paper's motion
    assert 0.5 <= l_norm.min() and l_norm.max() <= 1.5


# ------------------------------------------------------------ the fast paths
@pytest.fixture(scope="module")
def muscles(arm):
    from biarticular import load_muscles

    return load_muscles(arm)


def _states(rng, n):
    return rng.uniform(-1.0, 1.0, size=(n, 5, 2)) * np.array([2.0, 5.0, 2.0, 5.0, 30.0])[:, None]


def _torque_constants(ctrl):
    """(K, phi, mode) of torque_one from the controller's (4, 2) kernel constants."""
    c = ctrl.kernel_constants
    return c[1], c[2], int(c[3, 0])


@pytest.mark.parametrize("switching", ["sgn", "sat", "linear"])
def test_float_controller_is_bit_identical_to_the_public_one(switching, rng):
    from biarticular.control import SlidingModeController, sliding_rows, torque_one

    ctrl = SlidingModeController(Lambda=[20.0, 15.0], K=[20.0, 12.0], switching=switching,
                                 phi=[0.01, 0.03])
    for q, v, q_d, v_d, a_d in _states(rng, 200):
        ref = ctrl.sliding(q, v, q_d, v_d, a_d)
        fast = sliding_rows(q, v, q_d, v_d, a_d, ctrl.Lambda)
        for row, name in enumerate(("q_err", "v_err", "s", "v_r", "a_r")):
            np.testing.assert_array_equal(fast[row], getattr(ref, name), err_msg=name)
        ff = rng.normal(size=2)
        np.testing.assert_array_equal(torque_one(ff, ref.s, *_torque_constants(ctrl)),
                                      ctrl.torque(ff, ref.s))  # fmt: skip
    # s exactly 0 (sgn's third value) and inside / outside the layer on each joint
    for s in ([0.0, -0.0], [0.005, -0.5], [-0.02, 0.02]):
        s = np.array(s)
        np.testing.assert_array_equal(torque_one(np.ones(2), s, *_torque_constants(ctrl)),
                                      ctrl.torque(np.ones(2), s))  # fmt: skip


def test_desired_sample_is_the_batched_trajectory(rng):
    from biarticular.trajectory import BendStretch

    traj = BendStretch(amplitude=[1.2, -0.7], w=5.0, offset=[0.1, 0.3])
    for t in rng.uniform(0.0, 20.0, 100):
        batched = traj(t)
        for fast, ref in zip(traj.sample_rows(t), (batched.q, batched.v, batched.a), strict=True):
            np.testing.assert_allclose(fast, ref, rtol=1e-14, atol=1e-14)


def test_held_torque_rk4_is_bit_identical_to_rk4_step(arm, rng):
    from biarticular.plant import plant_with_payload, rk4_step

    model = plant_with_payload(arm, 0.7)
    data = model.createData()
    for _ in range(50):
        q, v, tau = rng.normal(size=(3, 2)) * [[1.0], [3.0], [10.0]]
        h = rng.uniform(1e-5, 2e-3)
        want_q, want_v = q, v
        for _ in range(3):
            want_q, want_v = rk4_step(model, data, want_q, want_v, h, lambda _q, t=tau: t)
        got_q, got_v = rk4_step(model, data, q, v, h, tau, steps=3)
        np.testing.assert_array_equal(got_q, want_q)
        np.testing.assert_array_equal(got_v, want_v)


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_single_posture_moment_arms_match_the_batched_path(arm, rng, preset):
    from biarticular import load_muscles

    muscles = load_muscles(arm, preset)
    q = rng.uniform(-1.5, 3.0, size=(400, 2))  # wrapped and unwrapped segments
    batched = muscles.moment_arms(q)  # (400, 6, 2): the vectorized numpy path
    lengths = muscles.lengths(q)
    for qk, Rk, Lk in zip(q, batched, lengths, strict=True):
        np.testing.assert_allclose(muscles.moment_arms_unchecked(qk), Rk, rtol=0, atol=1e-14)
        np.testing.assert_allclose(muscles._evaluate_one(*qk)[0], Lk, rtol=0, atol=1e-14)


def test_batched_segment_sums_match_a_per_segment_loop(muscles, rng):
    """reduceat over each muscle's segments == summing wrapping.segment one by one."""
    from biarticular import wrapping

    q = rng.uniform(-0.5, 2.5, size=(40, 2))
    lengths, R = muscles.lengths_and_moment_arms(q)
    for k, qk in enumerate(q):
        want_L, want_g = np.zeros(6), np.zeros((6, 2))
        for m, muscle in enumerate(muscles._muscles):
            frames = muscles._body_frames(qk)
            pts, ders = muscles._points(muscle, frames)
            for seg in muscle.segs:
                if seg.wrap_joint is None:
                    C, dC, r, sense, active = np.zeros(2), np.zeros((2, 2)), 1.0, 1.0, False
                else:
                    C, dC = muscles._centre(seg.wrap_joint, frames)
                    r, sense, active = seg.radius, seg.sense, True
                L, g, _ = wrapping.segment(pts[seg.a], pts[seg.b], C, ders[seg.a], ders[seg.b],
                                           dC, r, sense, active)
                want_L[m] += L
                want_g[m] += g
        np.testing.assert_allclose(lengths[k], want_L, rtol=0, atol=1e-14)
        np.testing.assert_allclose(-R[k], want_g, rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    ("estimate", "match"),
    [([1.0, np.nan, 2.0], "estimate H12"), ([1.0, 2.0, -2e6], "estimate H21"),
     ([np.inf, 1.0, 1.0], "estimate H11")],
)
def test_divergence_check_sees_any_bad_estimate(estimate, match):
    """The cheap common-case test must not let a NaN or a huge estimate through."""
    from biarticular.adaptation import PAPER_LABELS
    from biarticular.simulation import check_divergence as _check_divergence

    with pytest.raises(SimulationDiverged, match=match):
        _check_divergence(0.5, np.zeros(2), np.zeros(2), np.array(estimate), np.zeros(2),
                          PAPER_LABELS)
    _check_divergence(0.5, np.zeros(2), np.zeros(2), np.ones(3), np.zeros(2), PAPER_LABELS)


def _composite_law_reference(theta, P, dt, Y_r, s, Y, tau, xi, rls, forgetting, trace0, lo, hi):
    """The base law's step written out with numpy (np.linalg.inv, np.eye, np.clip)."""
    theta_new = theta - dt * (P @ (Y_r.T @ s))
    err = tau - Y @ theta
    if rls:
        w = 2.0 * xi * dt
        K = P @ Y.T @ np.linalg.inv(np.eye(2) / w + Y @ P @ Y.T)
        theta_new = theta_new + K @ err
        P = P - K @ (P @ Y.T).T
        P = 0.5 * (P + P.T)
        if forgetting < 1.0 and np.trace(P) < trace0:
            P = P / forgetting
    else:
        theta_new = theta_new + dt * 2.0 * xi * (P @ (Y.T @ err))
    return np.clip(theta_new, lo, hi), P


@pytest.mark.parametrize("rls", [True, False])
def test_base_law_update_matches_a_numpy_transcription(arm, rng, rls):
    from biarticular import dynamics
    from biarticular.adaptation import BaseAdaptation, PredictionSample

    p = arm.params
    theta0 = dynamics.base_parameters(p)
    law = BaseAdaptation(p, 0.8 * theta0, gamma=np.full(5, 10.0), xi=100.0, rls=rls,
                         forgetting=0.99, lower=0.0 * theta0, upper=1.1 * theta0)
    dt, clipped = 1e-3, False
    for _ in range(300):
        q, v, v_r, a_r, a = rng.normal(size=(5, 2)) * [[1.0], [2.0], [2.0], [20.0], [20.0]]
        s, tau = rng.normal(size=2) * 0.1, rng.normal(size=2) * 5.0
        Y_r = dynamics.slotine_li_regressor(p, q, v, v_r, a_r)
        Y = dynamics.base_regressor(p, q, v, a)
        theta, P = law.estimate.copy(), law.gain.copy()  # one step from the same state
        law.update(dt, q, v, v_r, a_r, s, PredictionSample(q, v, a, tau))
        theta, P = _composite_law_reference(theta, P, dt, Y_r, s, Y, tau, law.xi, rls, 0.99,
                                            float(np.sum(law.gamma)), law.lower, law.upper)
        np.testing.assert_allclose(law.estimate, theta, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(law.gain, P, rtol=0, atol=1e-12 * np.abs(P).max())
        clipped |= bool(np.any(theta == law.upper) or np.any(theta == law.lower))
    assert clipped  # the projection was exercised


def test_exact_qp_solver_closes_the_loop_like_osqp():
    """The loop's default QP solver (the compiled dual Newton) against OSQP, an
    independent solver of the same QP, over a run with noise, a payload and a
    failing biarticular flexor (infeasible steps included): the forces agree to
    OSQP's accuracy (1e-6 N; measured 2e-10) and the trajectories to 1e-10 rad
    (measured 6e-15)."""
    sc = Scenario(duration=1.2, noise=NOISE, seed=5, payload=[(0.5, 1.0)],
                  muscle_failures={"biarticular_flexor": 1.0})  # fmt: skip
    assert sc.qp_solver == "newton"
    exact = simulate(sc, progress=False)
    osqp = simulate(sc.replace(qp_solver="osqp"), progress=False)
    np.testing.assert_allclose(exact.forces, osqp.forces, rtol=0, atol=1e-6)
    np.testing.assert_allclose(exact.q, osqp.q, rtol=0, atol=1e-10)
    np.testing.assert_array_equal(exact.infeasible, osqp.infeasible)
    assert exact.infeasible.any() and not exact.infeasible.all()
    assert np.all(exact.forces >= 0.0) and np.all(exact.forces[exact.t >= 1.0, 4] == 0.0)


@pytest.mark.parametrize("law_kind", ["base", "base_gradient", "paper", "none"])
@pytest.mark.parametrize("switching", ["sgn", "sat", "linear"])
def test_one_call_control_step_is_the_step_by_step_path(arm, rng, law_kind, switching):
    """``law.control_step`` (one compiled call: eq. 9-11, then the update) against the
    public calls made one by one: ``ctrl.sliding``, the law's ``feedforward``,
    ``ctrl.torque`` and ``update`` with a ``PredictionSample``; 200 chained steps
    with and without a sample, estimates and gains compared after every step."""
    from biarticular import dynamics
    from biarticular.adaptation import (
        BaseAdaptation,
        NoAdaptation,
        PaperAdaptation,
        PredictionSample,
    )
    from biarticular.control import SlidingModeController

    p = arm.params
    theta = dynamics.base_parameters(p)
    make = {
        "base": lambda: BaseAdaptation(p, 0.8 * theta, gamma=np.full(5, 10.0), xi=100.0,
                                       rls=True, forgetting=0.99, lower=0 * theta,
                                       upper=1.5 * theta),
        "base_gradient": lambda: BaseAdaptation(p, 0.8 * theta, gamma=np.full(5, 0.5), xi=2.0),
        "paper": lambda: PaperAdaptation(p, dynamics.matrix_entries(p, np.zeros(2), np.zeros(2))),
        "none": lambda: NoAdaptation(p, theta),
    }[law_kind]  # fmt: skip
    fused, stepwise = make(), make()
    ctrl = SlidingModeController(Lambda=[20.0, 15.0], K=[20.0, 12.0], switching=switching,
                                 phi=[0.05, 0.08])  # fmt: skip
    dt = 1e-3
    for k in range(200):
        q, v, q_d, v_d, a_d, a = rng.normal(size=(6, 2)) * [[1], [2], [1], [2], [20], [20]]
        tau = rng.normal(size=2) * 5.0
        sample = PredictionSample(q, v, a, tau) if k % 3 else None
        des = np.array([q_d, v_d, a_d])
        command = fused.control_step(ctrl, dt, q, v, des, sample is not None, (q, v, a, tau))
        sv = ctrl.sliding(q, v, q_d, v_d, a_d)
        want = ctrl.torque(stepwise.feedforward(q, v, sv.v_r, sv.a_r), sv.s)
        stepwise.update(dt, q, v, sv.v_r, sv.a_r, sv.s, sample)
        np.testing.assert_array_equal(command[1], sv.s)
        np.testing.assert_allclose(command[0], want, rtol=1e-13, atol=1e-12)
        np.testing.assert_allclose(fused.estimate, stepwise.estimate, rtol=1e-13, atol=1e-15)
        if law_kind.startswith("base"):
            np.testing.assert_allclose(fused.gain, stepwise.gain, rtol=1e-12,
                                       atol=1e-13 * np.abs(stepwise.gain).max())  # fmt: skip


def test_interpreted_kernels_close_the_loop_like_the_compiled_ones(tmp_path):
    """The loop with every kernel run as plain Python (``NUMBA_DISABLE_JIT=1``, in a
    subprocess) against the compiled loop in this process: numba's arithmetic is
    the Python code's (no fastmath), so a run with noise, a payload, a failing
    muscle and infeasible steps agrees to round-off (measured: 2e-16 rad,
    1e-11 N)."""
    import os
    import subprocess

    sc = Scenario(duration=0.25, noise=NOISE, seed=2, payload=[(0.05, 1.0)],
                  muscle_failures={"biarticular_flexor": 0.1}, forgetting=0.995)  # fmt: skip
    import biarticular
    from biarticular.adaptation import base_update

    path = tmp_path / "interpreted.npz"
    code = (
        "import sys, biarticular; from biarticular import Scenario, simulate; "
        "from biarticular.adaptation import base_update; "
        "assert not hasattr(base_update, 'py_func'), 'NUMBA_DISABLE_JIT=1 did not take effect'; "
        "print(biarticular.__file__); "
        f"simulate(Scenario.from_toml(sys.stdin.read()), progress=False).save({str(path)!r})"
    )
    # the subprocess must import the very copy under test (not another installed one)
    tree = str(Path(biarticular.__file__).resolve().parents[1])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join([tree, os.environ.get("PYTHONPATH", "")])}  # fmt: skip
    run = subprocess.run([sys.executable, "-c", code], input=sc.to_toml(), text=True, env=env,
                         check=True, capture_output=True, timeout=300)  # fmt: skip
    assert Path(run.stdout.split()[0]).resolve() == Path(biarticular.__file__).resolve()
    assert hasattr(base_update, "py_func")  # and this process runs the compiled kernels
    interpreted, compiled = Result.load(path), simulate(sc, progress=False)
    for name in ("q", "v", "tau_cmd", "forces", "estimates"):
        got, want = getattr(interpreted, name), getattr(compiled, name)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9 * max(1.0, np.abs(want).max()),
                                   err_msg=name)  # fmt: skip
    np.testing.assert_array_equal(interpreted.infeasible, compiled.infeasible)
    assert compiled.infeasible.any()  # the fallback chain is exercised (42 steps)


def _torque_sequence(muscles, rng, n=300):
    """Postures along a smooth path and torques, some far outside what the muscles reach."""
    t = np.linspace(0.0, 3.0, n)
    q = np.stack([0.6 + 0.5 * np.sin(2 * t), 0.9 + 0.6 * np.sin(3 * t)], axis=-1)
    tau = np.stack([8 * np.sin(5 * t), 4 * np.cos(4 * t)], axis=-1) + rng.normal(size=(n, 2))
    tau[::37] *= 200.0  # infeasible
    return [muscles.moment_arms_unchecked(qk) for qk in q], list(tau)


def test_qp_fast_path_gives_the_forces_of_solve(muscles, rng):
    """Two distributors fed the same sequence (warm starts included), one through the
    public solve, one through the loop's path: same forces, same infeasible steps."""
    from biarticular.distribution import QPDistributor
    from biarticular.errors import InfeasibleTorque

    public = QPDistributor(muscles.f_max, names=muscles.names)
    fast = QPDistributor(muscles.f_max, names=muscles.names)
    infeasible = 0
    for k, (R, tau) in enumerate(zip(*_torque_sequence(muscles, rng), strict=True)):
        if k == 150:
            public.disable("biarticular_flexor")
            fast.disable("biarticular_flexor")
        try:
            want = public.solve(R, tau).check().forces
        except InfeasibleTorque as exc:
            infeasible += 1
            with pytest.raises(InfeasibleTorque) as got:
                fast.forces_unchecked(R, tau)
            np.testing.assert_array_equal(got.value.forces, exc.forces)
            np.testing.assert_array_equal(got.value.shortfall, exc.shortfall)
            continue
        np.testing.assert_array_equal(fast.forces_unchecked(R, tau), want)
    assert infeasible >= 5


def test_pinv_fast_path_gives_the_forces_of_solve(muscles, rng):
    from biarticular.distribution import PseudoInverseDistributor

    pinv = PseudoInverseDistributor()
    for R, tau in zip(*_torque_sequence(muscles, rng), strict=True):
        want = pinv.solve(R, tau).check().forces
        np.testing.assert_array_equal(pinv.forces_unchecked(R, tau), want)
    with pytest.raises(ValueError, match="rank 1"):
        pinv.forces_unchecked(np.outer(np.ones(6), [1.0, 2.0]), np.ones(2))


def test_undefined_activation_mask_matches_what_the_public_function_refuses(rng):
    """Each of the three reasons (too short, no active force, disabled but pulled)."""
    from biarticular import hill

    props = hill.MuscleProperties(
        f_max=np.array([500.0, 0.0, 300.0]), optimal_fiber_length=np.array([0.1, 0.1, 0.12]),
        tendon_slack_length=np.array([0.2, 0.2, 0.25]),
    )
    n = 400
    length = rng.uniform(0.15, 0.45, size=(n, 3))  # some below the tendon slack length
    velocity = rng.normal(scale=1.0, size=(n, 3))  # some beyond v_max = 1 m/s
    force = rng.uniform(0.0, 200.0, size=(n, 3)) * (rng.uniform(size=(n, 3)) < 0.7)
    mask = hill._undefined_activation(force, length, velocity, props)
    for k in range(n):
        for i in range(3):
            one = hill.MuscleProperties(
                f_max=props.f_max[i : i + 1],
                optimal_fiber_length=props.optimal_fiber_length[i : i + 1],
                tendon_slack_length=props.tendon_slack_length[i : i + 1],
            )
            try:
                hill.activation_from_force(force[k, i : i + 1], length[k, i : i + 1],
                                           velocity[k, i : i + 1], one)
                refused = False
            except ValueError:
                refused = True
            assert mask[k, i] == refused, (k, i)
    assert mask.any(axis=0).all() and not mask.all()


if __name__ == "__main__":
    args = [a for a in sys.argv[1:] if a != "--activations"]
    target = Path(args[0]) if args else REFERENCE_DIR
    if "--activations" in sys.argv[1:]:
        rewrite_activations(target)
    else:
        write_references(target)
