"""Identification without acceleration, closed loop: the claims of docs/experiments.md.

Each test runs ``simulate`` and checks a threshold against an independent
reference: the true base parameters (the URDF's, or the loaded arm's from the
parallel-axis closed form, tested against Pinocchio in test_simulation.py), the
same scenario with the plant's exact acceleration, or a controller that knows
the loaded arm from the start (the tracking floor). Where a run is shorter than
the documented one, the docstring says why the claim still holds; the full
numbers come from ``python -m benchmarks.experiments --only identification``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biarticular import Result, Scenario, dynamics, simulate
from biarticular.simulation import params_with_payload

NOISE = Path(__file__).resolve().parent.parent / "benchmarks" / "scenarios" / "noise.toml"


def _theta_error(r: Result) -> float:
    """max_i |theta^_i / theta_i - 1| at the end of the run."""
    return float(np.abs(r.estimates[-1] / r.true_values[-1] - 1.0).max())


def _max_error(r: Result, start: float, stop: float = np.inf) -> float:
    inside = (r.t >= start - 1e-12) & (r.t < stop - 1e-12)
    return float(np.abs(r.tracking_error[inside]).max())


@pytest.fixture(scope="module")
def noise_runs() -> dict:
    """noise.toml (sigma_q = 1e-4 rad, sigma_v = 1e-3 rad/s, 1 kHz, 10 s) with the
    recommended identifier (filtered prediction, xi = 1e4, restart on change)
    and, for comparison, with the plant's exact acceleration; on the
    bend-stretch and on the multi-sine."""
    sc = Scenario.load(NOISE)
    filtered = sc.replace(prediction="filtered", xi=1e4, restart_on_change=True)
    exact = sc.replace(measured_acceleration="exact")
    return {
        (traj, kind): simulate(s.replace(trajectory=traj), progress=False)
        for traj in ("bend_stretch", "multisine")
        for kind, s in (("filtered", filtered), ("exact", exact))
    }


@pytest.mark.parametrize(("trajectory", "bound"), [("bend_stretch", 0.02), ("multisine", 0.01)])
def test_filtered_law_identifies_theta_under_noise_without_acceleration(
    noise_runs, trajectory, bound
):
    """theta within 2 % (bend-stretch) and 1 % (multi-sine) of the truth at 10 s,
    where the differenced acceleration ends 37 % off (docs/experiments.md), and
    tracking no worse than 1.2 x the run with the exact acceleration."""
    filtered = noise_runs[trajectory, "filtered"]
    exact = noise_runs[trajectory, "exact"]
    assert filtered.scenario.measured_acceleration == "difference"  # not used: filtered
    assert _theta_error(filtered) < bound
    s_filtered, s_exact = filtered.summary(), exact.summary()
    assert s_filtered["max_tracking_error"] <= 1.2 * s_exact["max_tracking_error"]
    assert s_filtered["infeasible_steps"] == 0


def test_recommended_reaches_the_papers_error_and_identifies_theta():
    """``Scenario.recommended()`` (filtered, 10 kHz, noise-free): max error after
    1 s <= 6e-6 rad and theta within 1e-3. 3 s instead of 10: the error is
    periodic after the first second and theta only improves (measured, 10 s:
    see docs/experiments.md; theta within 2e-4 from t = 2 s on)."""
    r = simulate(Scenario.recommended(duration=3.0), progress=False)
    assert r.scenario.prediction == "filtered"
    assert r.summary()["max_tracking_error"] <= 6e-6
    assert _theta_error(r) < 1e-3


def test_recommended_absorbs_a_payload_without_a_forgetting_factor():
    """1 kg at the hand at 5 s, ``Scenario.recommended()`` as it is (forgetting 1):
    from 2 s after the pick-up the error is within 1.2 x the floor of a
    controller that knows the loaded arm (10 kHz; its error is periodic after
    the first second, so 2-3 s of a 3 s run measure it), and theta within 1 %
    of the loaded arm's. 7.5 s: the claim is about 7-7.5 s."""
    sc = Scenario.recommended(payload=[(5.0, 1.0)], duration=7.5)
    assert sc.forgetting == 1.0
    p = sc.load_arm().params
    theta_loaded = dynamics.base_parameters(params_with_payload(p, 1.0, p.d2))
    r = simulate(sc, progress=False)
    floor = simulate(sc.replace(adaptation="none", initial_estimates=theta_loaded.tolist(),
                                payload=[(0.0, 1.0)], duration=3.0), progress=False)  # fmt: skip
    e_late, e_floor = _max_error(r, 7.0), _max_error(floor, 2.0)
    assert _max_error(r, 5.0, 6.0) > 10 * _max_error(r, 1.0, 5.0)  # the pick-up disturbed it
    assert e_late <= 1.2 * e_floor
    late = r.t >= 7.0
    assert np.abs(r.estimates[late] / theta_loaded - 1.0).max() < 0.01


def test_without_the_restart_the_payload_is_not_absorbed():
    """The same run with ``restart_on_change=False`` (and no forgetting): the old,
    unloaded data hold theta back, 2 s after the pick-up it is still > 10 % off
    (1 kHz, shorter: the mechanism does not depend on the rate)."""
    sc = Scenario.recommended(payload=[(2.0, 1.0)], duration=4.0, control_rate=1000.0,
                              restart_on_change=False)  # fmt: skip
    r = simulate(sc, progress=False)
    assert _theta_error(r) > 0.1
    restarted = simulate(sc.replace(restart_on_change=True), progress=False)
    assert _theta_error(restarted) < 0.01
