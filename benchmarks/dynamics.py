"""Speed of the closed forms against the matching Pinocchio calls, at both ends.

Two tables (docs/dynamics.md#speed):

1. one state: each public function of ``biarticular.dynamics`` on float64 (2,)
   arrays and the Pinocchio algorithm it is verified against (``biarticular
   verify``), median time per call and the ratio ours / Pinocchio;
2. a batch of N states (default 1e6): one call of ours, per state, against a
   Python loop of our single-state call and a loop of the Pinocchio
   function, per state, with the peak memory of our call (tracemalloc)
   against the arrays it is given and returns.

Times are medians of repeated runs, ours and Pinocchio's timed alternately in
this process, run after run, in both tables (a load change on a shared machine
hits both alike); ratios are medians of the per-run ratios. The loops run over
the first ``--loop-n`` states (their cost per state does not depend on N). Run
from the repository root:
``python -m benchmarks.dynamics [--n N] [--loop-n M] [--repeat R]``.
"""

from __future__ import annotations

import argparse
import statistics
import timeit
import tracemalloc

import numpy as np
import pinocchio as pin

import biarticular
from biarticular import dynamics as dyn


def paired(ours, theirs, number: int, repeat: int) -> tuple[float, float, float]:
    """Median times of ``ours`` and ``theirs`` and the median of the ratio ours / theirs.

    The two are timed alternately, run after run; the ratio is taken per run.
    """
    t_ours, t_theirs = [], []
    for _ in range(repeat):
        t_ours.append(timeit.timeit(ours, number=number) / number)
        t_theirs.append(timeit.timeit(theirs, number=number) / number)
    ratio = statistics.median(a / b for a, b in zip(t_ours, t_theirs, strict=True))
    return statistics.median(t_ours), statistics.median(t_theirs), ratio


def peak_bytes(fn) -> int:
    """Peak memory allocated (tracemalloc, numpy's arrays included) while ``fn()`` runs."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


def single_state_pairs(arm, q, v, a):
    """(name, ours, Pinocchio's) for one state: each function and its verify reference."""
    p, model, data = arm.params, arm.model, arm.data
    return [
        ("mass_matrix | crba", lambda: dyn.mass_matrix(p, q), lambda: pin.crba(model, data, q)),
        (
            "coriolis_matrix christoffel | computeCoriolisMatrix",
            lambda: dyn.coriolis_matrix(p, q, v, "christoffel"),
            lambda: pin.computeCoriolisMatrix(model, data, q, v),
        ),
        (
            "gravity_torque | computeGeneralizedGravity",
            lambda: dyn.gravity_torque(p, q),
            lambda: pin.computeGeneralizedGravity(model, data, q),
        ),
        (
            "inverse_dynamics | rnea",
            lambda: dyn.inverse_dynamics(p, q, v, a),
            lambda: pin.rnea(model, data, q, v, a),
        ),
        (
            "base_regressor | computeJointTorqueRegressor",
            lambda: dyn.base_regressor(p, q, v, a),
            lambda: pin.computeJointTorqueRegressor(model, data, q, v, a),
        ),
        (
            "slotine_li_regressor | rnea",
            lambda: dyn.slotine_li_regressor(p, q, v, v, a),
            lambda: pin.rnea(model, data, q, v, a),
        ),
        (
            "matrix_entries | rnea",
            lambda: dyn.matrix_entries(p, q, v),
            lambda: pin.rnea(model, data, q, v, a),
        ),
        (
            "paper_regressor | rnea",
            lambda: dyn.paper_regressor(v, a),
            lambda: pin.rnea(model, data, q, v, a),
        ),
        (
            "mass_matrix_derivative | crba",
            lambda: dyn.mass_matrix_derivative(p, q, v),
            lambda: pin.crba(model, data, q),
        ),
        (
            "base_parameters | Inertia.toDynamicParameters",
            lambda: dyn.base_parameters(p),
            lambda: model.inertias[1].toDynamicParameters(),
        ),
    ]


def per_call(arm, repeat: int, number: int = 5000) -> list[tuple[str, float, float, float]]:
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.q_min, arm.q_max)
    v, a = rng.uniform(-3, 3, 2), rng.uniform(-10, 10, 2)
    rows = []
    for name, ours, theirs in single_state_pairs(arm, q, v, a):
        ours()  # numba loads the kernel on its first call
        rows.append((name, *paired(ours, theirs, number, repeat)))
    return rows


def batched(arm, n: int, loop_n: int, repeat: int) -> list[tuple]:
    """Per state: (name, ours batched, loop of ours, loop of Pinocchio, the median of the
    per-run ratios Pinocchio loop / ours batched, peak, io bytes)."""
    p, model, data = arm.params, arm.model, arm.data
    rng = np.random.default_rng(1)
    q = rng.uniform(arm.q_min, arm.q_max, (n, 2))
    v, a = rng.uniform(-3, 3, (n, 2)), rng.uniform(-10, 10, (n, 2))
    m = min(n, loop_n)
    ql, vl, al = q[:m], v[:m], a[:m]

    def loop(fn, *arrays):
        def run():
            for row in zip(*arrays, strict=True):
                fn(*row)
        return run

    cases = [
        (
            "inverse_dynamics | rnea",
            lambda: dyn.inverse_dynamics(p, q, v, a),
            loop(lambda *x: dyn.inverse_dynamics(p, *x), ql, vl, al),
            loop(lambda *x: pin.rnea(model, data, *x), ql, vl, al),
            (q, v, a),
        ),
        (
            "base_regressor | computeJointTorqueRegressor",
            lambda: dyn.base_regressor(p, q, v, a),
            loop(lambda *x: dyn.base_regressor(p, *x), ql, vl, al),
            loop(lambda *x: pin.computeJointTorqueRegressor(model, data, *x), ql, vl, al),
            (q, v, a),
        ),
        (
            "slotine_li_regressor | rnea",
            lambda: dyn.slotine_li_regressor(p, q, v, v, a),
            loop(lambda *x: dyn.slotine_li_regressor(p, x[0], x[1], x[1], x[2]), ql, vl, al),
            loop(lambda *x: pin.rnea(model, data, *x), ql, vl, al),
            (q, v, a),
        ),
        (
            "mass_matrix | crba",
            lambda: dyn.mass_matrix(p, q),
            loop(lambda x: dyn.mass_matrix(p, x), ql),
            loop(lambda x: pin.crba(model, data, x), ql),
            (q,),
        ),
        (
            "coriolis_matrix christoffel | computeCoriolisMatrix",
            lambda: dyn.coriolis_matrix(p, q, v, "christoffel"),
            loop(lambda *x: dyn.coriolis_matrix(p, *x, "christoffel"), ql, vl),
            loop(lambda *x: pin.computeCoriolisMatrix(model, data, *x), ql, vl),
            (q, v),
        ),
        (
            "gravity_torque | computeGeneralizedGravity",
            lambda: dyn.gravity_torque(p, q),
            loop(lambda x: dyn.gravity_torque(p, x), ql),
            loop(lambda x: pin.computeGeneralizedGravity(model, data, x), ql),
            (q,),
        ),
    ]
    # correctness first: the batched closed form equals the Pinocchio loop it is timed against
    ref = np.array([pin.rnea(model, data, *x) for x in zip(ql, vl, al, strict=True)])
    assert np.max(np.abs(dyn.inverse_dynamics(p, ql, vl, al) - ref)) < 1e-10

    rows = []
    for name, ours, our_loop, pin_loop, inputs in cases:
        result = ours()
        io = sum(x.nbytes for x in inputs) + result.nbytes
        del result
        peak = peak_bytes(ours)
        # the batch and the two loops timed in turn, run after run: the ratio of a run is
        # taken within it, so a change of the machine's load hits both of its sides
        t_ours, t_loop, t_pin = [], [], []
        for _ in range(repeat):
            t_ours.append(timeit.timeit(ours, number=1) / n)
            t_pin.append(timeit.timeit(pin_loop, number=1) / m)
            t_loop.append(timeit.timeit(our_loop, number=1) / m)
        ratio = statistics.median(b / a for a, b in zip(t_ours, t_pin, strict=True))
        rows.append((name, *(statistics.median(t) for t in (t_ours, t_loop, t_pin)), ratio,
                     peak, io))
    return rows


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1_000_000, help="states in the batched table")
    parser.add_argument(
        "--loop-n", type=int, default=100_000, help="states of the Python loops (per-state cost)"
    )
    parser.add_argument("--repeat", type=int, default=7, help="runs per median")
    args = parser.parse_args(argv)
    arm = biarticular.load_arm()

    print("One state, float64 (2,) arrays (median of runs of 5000 calls)")
    print(f"{'ours | Pinocchio':<54} {'ours us':>8} {'pin us':>8} {'ours/pin':>9}")
    for name, ours, theirs, ratio in per_call(arm, args.repeat):
        print(f"{name:<54} {ours * 1e6:8.3f} {theirs * 1e6:8.3f} {ratio:9.2f}")

    print(
        f"\nBatch of N = {args.n:,} states, per state (median of {args.repeat} runs; loops "
        f"over {min(args.n, args.loop_n):,} states); peak = our call's peak allocation, "
        "io = its inputs + output"
    )
    print(
        f"{'ours | Pinocchio':<54} {'batch us':>9} {'our loop':>9} {'pin loop':>9} "
        f"{'pin/batch':>10} {'peak MB':>8} {'io MB':>7}"
    )
    for name, t_ours, t_loop, t_pin, ratio, peak, io in batched(
        arm, args.n, args.loop_n, args.repeat
    ):
        print(
            f"{name:<54} {t_ours * 1e6:9.4f} {t_loop * 1e6:9.3f} {t_pin * 1e6:9.3f} "
            f"{ratio:10.1f} {peak / 1e6:8.1f} {io / 1e6:7.1f}"
        )


if __name__ == "__main__":
    main()
