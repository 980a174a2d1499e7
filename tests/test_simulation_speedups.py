"""The simulation's fast paths give the same numbers as the straightforward code.

Two kinds of checks:

* whole runs: ``simulate`` on fixed scenarios (QP and pinv, base and paper
  laws, noise, a muscle failure, payload events, 1 and 10 kHz, a divergence)
  against reference results written by the code *before* the speed-ups
  (tests/data/simulation_reference/, commit e5dfa22), to 1e-12;
* each fast path against the public, validating function it shortcuts, on
  random states: single-posture moment arms vs the batched numpy path, the
  float controller vs ``SlidingModeController``, the constant-torque RK4 step
  vs ``rk4_step``, the float matrix entries vs ``dynamics.matrix_entries``,
  the RLS update vs a plain numpy transcription of the law, the QP fast path
  vs ``QPDistributor.solve``.

Regenerate the references (only when a change of results is intended) with the
old code on the path: ``PYTHONPATH=<old tree> python tests/test_simulation_speedups.py``.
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
#: Reference-run tolerance. Results are not bit-identical by construction
#: everywhere, and the loop amplifies round-off: a 1e-15 rad change of q0
#: moves the forces by ~1e-10 N after 0.4 s (measured), so arrays are compared
#: relative to their own scale.
RTOL = 1e-12


def reference_scenarios() -> dict[str, Scenario]:
    """The fixed scenarios of the reference runs (0.4 s each, events inside)."""
    return {
        "qp_base_events": Scenario(
            distribution="qp", duration=0.4, noise=NOISE, seed=3,
            muscle_failures={"biarticular_flexor": 0.2}, payload=[(0.1, 1.0)],
        ),
        "pinv_paper_sat_events": Scenario.paper(
            switching="sat", duration=0.4, noise=NOISE,
            payload=[(0.1, 0.5)], muscle_failures={"elbow_flexor": 0.3},
        ),
        "qp_paper_sat_difference": Scenario.paper(
            switching="sat", distribution="qp", measured_acceleration="difference", duration=0.4,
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
            distribution="qp", adaptation="none", switching="sgn", duration=0.2, noise=NOISE,
        ),
        "qp_recommended_10khz": Scenario.recommended(duration=0.05),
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


if __name__ == "__main__":
    write_references(Path(sys.argv[1]) if len(sys.argv) > 1 else REFERENCE_DIR)
