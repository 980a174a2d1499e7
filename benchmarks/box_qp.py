"""Median solve time of the semismooth-Newton box QP against OSQP and daqp.

    python -m benchmarks.box_qp              # 1 s of the bend-stretch motion at 1 kHz
    python -m benchmarks.box_qp --quick      # 200 samples, fewer repeats

Problem: the muscle-force QP of ``QPDistributor`` (min sum (F_i / F_max,i)^2,
R^T F = tau, 0 <= F <= F_max) with the "default" muscle preset along the
paper's bend-stretch motion q_d = (pi/4)(1 - cos 2 pi t) (both joints), torques
from ``biarticular.dynamics.inverse_dynamics``, sampled at ``--rate`` Hz.

Methods, timed solve by solve in the same process, passes interleaved so that
load from other jobs hits them alike:

* ``QPDistributor newton forces_unchecked``:
  ``QPDistributor(F_max, solver="newton").forces_unchecked``,
  the control loop's path: the compiled kernel ``box_qp.dual_newton_kernel`` called with
  the stored weights, bounds and warm-start multiplier, no ``Distribution``;
* ``kernel dual_newton_kernel warm``: the compiled kernel alone, warm-started (the floor:
  numba's call overhead plus the arithmetic);
* ``newton cold`` / ``newton warm``: the public ``solve_box_qp(R, tau, w, F_max)``
  (input checks and a ``BoxQPResult``), from the multiplier without bounds or
  from the previous sample's;
* ``QPDistributor osqp forces_unchecked``: ``QPDistributor(F_max).forces_unchecked`` (one OSQP
  object reused and warm-started, polished; the loop's path with OSQP), the
  baseline of the ratio column;
* ``QPDistributor osqp solve``: the same through ``.solve`` (checks and a
  ``Distribution``);
* ``one-shot daqp``: ``qpsolvers.solve_qp(..., solver="daqp")`` built each call.

The first call of each method (numba's compilation, or loading its cache) is
outside the timing. Each timing includes one ``time.perf_counter`` call (about
0.05-0.1 us).

Columns: median time per solve over all passes (us), ratio of the OSQP
``forces_unchecked`` baseline to the method, mean / max Newton iterations, and the
largest force difference from daqp (N).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import qpsolvers

import biarticular
from biarticular import QPDistributor
from biarticular.box_qp import dual_newton_kernel, solve_box_qp
from biarticular.dynamics import inverse_dynamics


def problems(rate: float, duration: float):
    arm = biarticular.load_arm()
    muscles = biarticular.load_muscles(arm)
    t = np.arange(round(duration * rate) + 1) / rate
    q = np.stack([np.pi / 4 * (1 - np.cos(2 * np.pi * t))] * 2, axis=-1)
    v = np.stack([np.pi**2 / 2 * np.sin(2 * np.pi * t)] * 2, axis=-1)
    a = np.stack([np.pi**3 * np.cos(2 * np.pi * t)] * 2, axis=-1)
    tau = inverse_dynamics(arm.params, q, v, a)
    return muscles.f_max, list(muscles.moment_arms(q)), list(tau)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="samples per second (Hz)")
    ap.add_argument("--duration", type=float, default=1.0, help="seconds of motion (s)")
    ap.add_argument("--passes", type=int, default=7, help="timed passes per method")
    ap.add_argument("--quick", action="store_true", help="200 samples, 3 passes")
    args = ap.parse_args(argv)
    if args.quick:
        args.rate, args.duration, args.passes = 200.0, 1.0, 3
    f_max, Rs, taus = problems(args.rate, args.duration)
    w = 1.0 / f_max**2
    n = len(taus)
    P = np.diag(w / w.max())
    zeros, lb = np.zeros(6), np.zeros(6)
    qp = QPDistributor(f_max)
    qp_loop = QPDistributor(f_max)
    newton_qp = QPDistributor(f_max, solver="newton")

    def newton_forces(k):
        return newton_qp.forces_unchecked(Rs[k], taus[k])

    state = [0.0, 0.0, False]  # the kernel's warm start, as QPDistributor keeps it
    out = np.empty(len(f_max))

    def kernel_warm(k):
        tau = taus[k]
        t0, t1 = tau.tolist()
        l0, l1, _, code, _, _ = dual_newton_kernel(
            Rs[k], w, f_max, t0, t1, state[0], state[1], state[2],
            1e-10 * max(1.0, abs(t0), abs(t1)), 50, out)
        state[:] = l0, l1, code == 0
        return out

    def newton_cold(k):
        return solve_box_qp(Rs[k], taus[k], w, f_max).forces

    lam = [None]

    def newton_warm(k):
        r = solve_box_qp(Rs[k], taus[k], w, f_max, lam0=lam[0])
        lam[0] = r.lam
        return r.forces

    def osqp(k):
        return qp.solve(Rs[k], taus[k]).forces

    def osqp_forces(k):
        return qp_loop.forces_unchecked(Rs[k], taus[k])

    def daqp(k):
        return qpsolvers.solve_qp(P, zeros, A=Rs[k].T, b=taus[k], lb=lb, ub=f_max,
                                  solver="daqp")

    methods = {"QPDistributor newton forces_unchecked": newton_forces,
               "kernel dual_newton_kernel warm": kernel_warm,
               "newton cold": newton_cold, "newton warm": newton_warm,
               "QPDistributor osqp forces_unchecked": osqp_forces,
               "QPDistributor osqp solve": osqp, "one-shot daqp": daqp}
    reference = [daqp(k) for k in range(n)]
    diff = {name: max(float(np.max(np.abs(fn(k) - reference[k]))) for k in range(n))
            for name, fn in methods.items()}
    times = {name: [] for name in methods}
    for _ in range(args.passes):
        for name, fn in methods.items():
            lam[0] = None
            state[2] = False
            for k in range(n):
                t0 = time.perf_counter()
                fn(k)
                times[name].append(time.perf_counter() - t0)
    cold_it = [solve_box_qp(Rs[k], taus[k], w, f_max).iterations for k in range(n)]
    warm_it, lam0 = [], None
    for k in range(n):
        r = solve_box_qp(Rs[k], taus[k], w, f_max, lam0=lam0)
        lam0 = r.lam
        warm_it.append(r.iterations)
    iters = {"newton cold": cold_it, "newton warm": warm_it}
    base = statistics.median(times["QPDistributor osqp forces_unchecked"])
    print(f"\n### Muscle-force QP, {n} bend-stretch samples at {args.rate:g} Hz, "
          f"{args.passes} passes (median per solve)\n")
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"(load average {load:.2f} on {os.cpu_count()} cores at the start of the table)\n")
    print("| method | median (us) | osqp forces_unchecked / method | iterations mean / max "
          "| max abs(F - daqp) (N) |")
    print("|---|---:|---:|---:|---:|")
    for name in methods:
        med = statistics.median(times[name])
        it = iters.get(name)
        it_s = f"{np.mean(it):.3f} / {max(it)}" if it else "-"
        print(f"| {name} | {med * 1e6:.1f} | {base / med:.2f} | {it_s} | {diff[name]:.2e} |")


if __name__ == "__main__":
    main()
