"""Speed of the closed forms against the matching Pinocchio calls.

Two tables:

1. per call, one state: each closed form of ``biarticular.dynamics`` and the
   Pinocchio algorithm that computes the same quantity;
2. batched, N states: one vectorised closed-form call against a Python loop of
   ``pinocchio.rnea`` (and of ``computeJointTorqueRegressor``) over the same
   states, per state.

Times are medians over repeated runs, measured in this process, with ratios
against the Pinocchio baseline. Run from the repository root:
``python -m benchmarks.dynamics [--n N]``.
"""

from __future__ import annotations

import argparse
import statistics
import timeit

import numpy as np
import pinocchio as pin

import biarticular
from biarticular import dynamics as dyn


def median_time(fn, number: int, repeat: int) -> float:
    """Median over ``repeat`` runs of the time of one call (s)."""
    return statistics.median(t / number for t in timeit.repeat(fn, number=number, repeat=repeat))


def paired(ours, theirs, number: int, repeat: int) -> tuple[float, float, float]:
    """Median times of ``ours`` and ``theirs`` and the median of their ratio.

    The two are timed alternately, run after run, so that a load change on a
    shared machine hits both alike; the ratio is taken per run.
    """
    t_ours, t_theirs = [], []
    for _ in range(repeat):
        t_ours.append(timeit.timeit(ours, number=number) / number)
        t_theirs.append(timeit.timeit(theirs, number=number) / number)
    ratio = statistics.median(b / a for a, b in zip(t_ours, t_theirs, strict=True))
    return statistics.median(t_ours), statistics.median(t_theirs), ratio


def per_call(arm, repeat: int) -> list[tuple[str, float, float]]:
    p, model, data = arm.params, arm.model, arm.data
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.q_min, arm.q_max)
    v, a = rng.uniform(-3, 3, 2), rng.uniform(-10, 10, 2)
    theta = dyn.base_parameters(p)
    pairs = [
        (
            "H  (mass_matrix | crba)",
            lambda: dyn.mass_matrix(p, q),
            lambda: pin.crba(model, data, q),
        ),
        (
            "C  (coriolis christoffel | computeCoriolisMatrix)",
            lambda: dyn.coriolis_matrix(p, q, v, "christoffel"),
            lambda: pin.computeCoriolisMatrix(model, data, q, v),
        ),
        (
            "G  (gravity_torque | computeGeneralizedGravity)",
            lambda: dyn.gravity_torque(p, q),
            lambda: pin.computeGeneralizedGravity(model, data, q),
        ),
        (
            "ID (inverse_dynamics | rnea)",
            lambda: dyn.inverse_dynamics(p, q, v, a),
            lambda: pin.rnea(model, data, q, v, a),
        ),
        (
            "Y theta (base_regressor | computeJointTorqueRegressor)",
            lambda: np.einsum("...ij,j->...i", dyn.base_regressor(p, q, v, a), theta),
            lambda: pin.computeJointTorqueRegressor(model, data, q, v, a),
        ),
        (
            "S P (paper_regressor, matrix_entries | rnea)",
            lambda: dyn.paper_regressor(v, a) @ dyn.matrix_entries(p, q, v),
            lambda: pin.rnea(model, data, q, v, a),
        ),
    ]
    return [(name, *paired(ours, theirs, 2000, repeat)) for name, ours, theirs in pairs]


def batched(arm, n: int, repeat: int) -> list[tuple[str, float, float]]:
    p, model, data = arm.params, arm.model, arm.data
    rng = np.random.default_rng(1)
    q = rng.uniform(arm.q_min, arm.q_max, (n, 2))
    v, a = rng.uniform(-3, 3, (n, 2)), rng.uniform(-10, 10, (n, 2))
    theta = dyn.base_parameters(p)

    def rnea_loop():
        out = np.empty((n, 2))
        for i in range(n):
            out[i] = pin.rnea(model, data, q[i], v[i], a[i])
        return out

    def regressor_loop():
        out = np.empty((n, 2, 20))
        for i in range(n):
            out[i] = pin.computeJointTorqueRegressor(model, data, q[i], v[i], a[i])
        return out

    # correctness first: the batched closed form equals the loop it is timed against
    ref = rnea_loop()
    assert np.max(np.abs(dyn.inverse_dynamics(p, q, v, a) - ref)) < 1e-10

    pairs = [
        ("inverse_dynamics", lambda: dyn.inverse_dynamics(p, q, v, a), rnea_loop),
        (
            # einsum: numpy's matmul over a stack of 2 x 5 matrices is slower
            # than building the regressor
            "base_regressor, einsum with theta",
            lambda: np.einsum("...ij,j->...i", dyn.base_regressor(p, q, v, a), theta),
            rnea_loop,
        ),
        ("slotine_li_regressor", lambda: dyn.slotine_li_regressor(p, q, v, v, a), rnea_loop),
        (
            "paper_regressor @ matrix_entries",
            lambda: np.einsum(
                "...ij,...j->...i", dyn.paper_regressor(v, a), dyn.matrix_entries(p, q, v)
            ),
            rnea_loop,
        ),
        (
            "base_regressor vs computeJointTorqueRegressor loop",
            lambda: dyn.base_regressor(p, q, v, a),
            regressor_loop,
        ),
    ]
    rows = []
    for name, ours, theirs in pairs:
        t_ours, t_theirs, ratio = paired(ours, theirs, 1, repeat)
        rows.append((name, t_ours / n, t_theirs / n, ratio))
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000, help="states in the batched table")
    parser.add_argument("--repeat", type=int, default=7, help="runs per median")
    args = parser.parse_args()
    arm = biarticular.load_arm()

    print("Per call, one state (median of runs of 2000 calls)")
    print(f"{'quantity (ours | Pinocchio)':<58} {'ours us':>9} {'pin us':>9} {'pin/ours':>9}")
    for name, ours, theirs, ratio in per_call(arm, args.repeat):
        print(f"{name:<58} {ours * 1e6:9.2f} {theirs * 1e6:9.2f} {ratio:9.2f}")

    print(f"\nBatched, N = {args.n:,} states, per state (median of {args.repeat} runs)")
    print(f"{'closed form (one call)':<58} {'ours us':>9} {'loop us':>9} {'speed-up':>9}")
    for name, ours, theirs, ratio in batched(arm, args.n, args.repeat):
        print(f"{name:<58} {ours * 1e6:9.3f} {theirs * 1e6:9.3f} {ratio:9.1f}")


if __name__ == "__main__":
    main()
