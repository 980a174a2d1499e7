"""Speed and quality of the muscle-force distributions over the bend-stretch trajectory.

    python -m benchmarks.distribution            # default muscle preset, 1 s at 1 kHz
    python -m benchmarks.distribution --reps 5 --random

Problems: the paper's bend-stretch motion q_d1 = q_d2 = (pi/4)(1 - cos(2 pi t)),
one period (it repeats), sampled at 1 kHz; torques from
``biarticular.dynamics.inverse_dynamics`` (gravity in the plane of motion) and
moment arms from ``biarticular.load_muscles(arm)`` (the "default" preset).
With ``--random`` (or when ``load_muscles`` is missing) it uses random
feasible problems with the sign pattern of the paper's muscles instead.

Methods, all timed in the same process, each solve separately, median of every
solve of every repetition:

* pinv: ``PseudoInverseDistributor`` (eq. 25, k_c = ones), the paper's method;
* QPDistributor: one OSQP object reused and updated each step, polished;
* QPDistributor(daqp): the same class through qpsolvers' daqp backend;
* one-shot osqp: ``qpsolvers.solve_qp(..., solver="osqp")`` with the same
  tolerances and polishing: a new OSQP problem each call (the baseline);
* daqp: ``qpsolvers.solve_qp(..., solver="daqp")``, an active-set solver.

Ratios are baseline time / method time (larger is faster).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import qpsolvers
import scipy.sparse as sp

import biarticular
from biarticular import InfeasibleTorque, PseudoInverseDistributor, QPDistributor


def bend_stretch_problems(rate: float):
    arm = biarticular.load_arm()
    muscles = biarticular.load_muscles(arm)
    t = np.arange(0.0, 1.0, 1.0 / rate)
    w = 2 * np.pi
    q1 = np.pi / 4 * (1 - np.cos(w * t))
    v1 = np.pi / 4 * w * np.sin(w * t)
    a1 = np.pi / 4 * w**2 * np.cos(w * t)
    q, v, a = (np.stack([x, x], axis=-1) for x in (q1, v1, a1))
    tau = biarticular.dynamics.inverse_dynamics(arm.params, q, v, a)
    R = muscles.moment_arms(q)
    return list(zip(R, tau, strict=True)), np.asarray(muscles.f_max, dtype=float), "bend-stretch"


def random_problems(count: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    f_max = np.array([800.0, 800.0, 600.0, 600.0, 400.0, 500.0])
    out = []
    for _ in range(count):
        R = np.zeros((6, 2))
        R[0, 0], R[1, 0] = rng.uniform(0.02, 0.05), -rng.uniform(0.02, 0.05)
        R[2, 1], R[3, 1] = rng.uniform(0.02, 0.05), -rng.uniform(0.02, 0.05)
        R[4], R[5] = rng.uniform(0.01, 0.05, 2), -rng.uniform(0.01, 0.05, 2)
        out.append((R, R.T @ (rng.uniform(0.0, 0.7, 6) * f_max)))
    return out, f_max, "random feasible"


def run(name, solve, problems, reps):
    times, forces = [], None
    for _ in range(reps):
        forces = []
        for R, tau in problems:
            t0 = time.perf_counter()
            F = solve(R, tau)
            times.append(time.perf_counter() - t0)
            forces.append(F)
    F = np.array(forces)
    res = max(float(np.max(np.abs(R.T @ f - tau))) for (R, tau), f in zip(problems, F, strict=True))
    return {"name": name, "median_us": 1e6 * float(np.median(times)), "res": res,
            "min_force": float(F.min()), "forces": F}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reps", type=int, default=3, help="repetitions of the whole sequence")
    parser.add_argument("--rate", type=float, default=1000.0, help="samples per second (Hz)")
    parser.add_argument("--random", action="store_true", help="random feasible problems")
    args = parser.parse_args()

    if args.random or not hasattr(biarticular, "load_muscles"):
        problems, f_max, label = random_problems(int(args.rate))
    else:
        problems, f_max, label = bend_stretch_problems(args.rate)
    n = len(problems)

    # Steps the muscles cannot produce are reported, then left out of the timing.
    qp = QPDistributor(f_max)
    feasible = []
    for R, tau in problems:
        try:
            qp.solve(R, tau)
            feasible.append((R, tau))
        except InfeasibleTorque:
            pass
    print(f"problems: {label}, {n} steps, {n - len(feasible)} unreachable torques, "
          f"{args.reps} repetitions; F_max = {f_max.tolist()} N")
    problems = feasible

    c = 1.0 / f_max**2
    c = c / c.max()
    P_dense, P_csc = np.diag(c), sp.diags(c, format="csc")
    lb, ub, zero = np.zeros(6), f_max, np.zeros(6)
    pinv = PseudoInverseDistributor()
    qp = QPDistributor(f_max)
    qp_daqp = QPDistributor(f_max, solver="daqp")

    def oneshot_osqp(R, tau):
        return qpsolvers.solve_qp(P_csc, zero, A=sp.csc_matrix(R.T), b=tau, lb=lb, ub=ub,
                                  solver="osqp", eps_abs=1e-8, eps_rel=1e-8, polishing=True,
                                  max_iter=20000)

    def daqp(R, tau):
        return qpsolvers.solve_qp(P_dense, zero, A=R.T, b=tau, lb=lb, ub=ub, solver="daqp")

    rows = [
        run("one-shot qpsolvers osqp", oneshot_osqp, problems, args.reps),
        run("pinv (eq. 25, k_c = 1)", lambda R, tau: pinv.solve(R, tau).forces, problems,
            args.reps),
        run("QPDistributor (reused OSQP)", lambda R, tau: qp.solve(R, tau).forces, problems,
            args.reps),
        run("QPDistributor(solver='daqp')", lambda R, tau: qp_daqp.solve(R, tau).forces,
            problems, args.reps),
        run("qpsolvers daqp", daqp, problems, args.reps),
    ]
    base = rows[0]["median_us"]
    print(f"\n{'method':32s} {'median us':>10s} {'speed-up':>9s} {'max|R^T F - tau|':>17s} "
          f"{'min F (N)':>10s}")
    for r in rows:
        print(f"{r['name']:32s} {r['median_us']:10.1f} {base / r['median_us']:8.1f}x "
              f"{r['res']:17.2e} {r['min_force']:10.3g}")

    F_pinv, F_qp, F_daqp = rows[1]["forces"], rows[2]["forces"], rows[4]["forces"]
    neg = np.any(F_pinv < 0, axis=1)
    print(f"\npinv asks for a pushing (negative) force on {100 * neg.mean():.1f} % of the steps; "
          f"most negative {F_pinv.min():.1f} N; peak {F_pinv.max():.1f} N")
    act = (F_qp / f_max) ** 2
    print(f"QP: peak force {F_qp.max():.1f} N, sum of squared activations "
          f"max {act.sum(axis=1).max():.4g}, mean {act.sum(axis=1).mean():.4g}; "
          f"max |F_QP - F_daqp| = {np.max(np.abs(F_qp - F_daqp)):.2e} N")


if __name__ == "__main__":
    main()
