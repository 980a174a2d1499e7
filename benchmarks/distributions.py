"""Compare distributions: pinv and the QP over the bend-stretch trajectory and a torque grid.

    python -m benchmarks.distributions            # full run (a few minutes on 2 busy cores)
    python -m benchmarks.distributions --quick    # short run (a few seconds)
    python -m benchmarks.distributions --criteria # only the static-optimization comparison

Tables and figures of docs/distribution.md ("Measured" and "Static optimization:
the criteria compared"). Two problem sets, both with
the "default" muscle preset
(``biarticular.load_muscles(arm)``):

* **bend-stretch**: the paper's motion q_d1 = q_d2 = (pi/4)(1 - cos 2 pi t),
  one 1 s period sampled at ``--rate`` Hz, torques from
  ``biarticular.dynamics.inverse_dynamics`` (gravity in the plane of motion).
* **grid**: postures on an n x n grid of the joint limits (shoulder -20..100
  deg, elbow 0..170 deg) x ``--directions`` torque directions x magnitudes
  given as fractions of the reach rho(u) of the muscles in that direction:
  0.2..0.95 rho (reachable) and 1.05, 1.5 rho (beyond). rho(u) is the
  distance from 0 to the boundary of the zonotope Z = {R^T F : 0 <= F <= F_max}
  along u, from its facets (normals +-perp(g_i), g_i = F_max,i R_i):
  rho(u) = min over normals n with u . n > 0 of h(n) / (u . n), with the
  support function h(n) = sum_i max(0, g_i . n). Every method is told nothing
  of this: the table counts as "infeasible" what it rejected, and a QP that
  disagrees with rho about reachability is reported.

Methods, each timed solve by solve in the same process, repetitions
interleaved so that load from other jobs hits them alike:

* ``pinv``: ``PseudoInverseDistributor()`` (eq. 25, k_c = ones), the paper's.
* ``QP``: ``QPDistributor(f_max)``, min sum (F_i / F_max,i)^2 (squared
  activation), one OSQP object reused and updated (``solver="osqp"``).
* ``QP volume``: ``QPDistributor(f_max, weights=l_opt / f_max)``: cost
  sum_i l_opt,i F_max,i (F_i / F_max,i)^2, i.e. squared activation weighted by
  muscle volume (volume = PCSA x fibre length, PCSA proportional to F_max), a
  proxy for metabolic cost that makes big muscles dearer to activate.
* ``QP solver=newton``: ``QPDistributor(f_max, solver="newton")``, the exact
  semismooth Newton method on the 2-D dual (``biarticular.box_qp``).
* ``QP solver=<s>``: ``QPDistributor(f_max, solver=s)`` for every other
  backend in ``qpsolvers.available_solvers`` (same problem, same checks).
* ``one-shot <s>``: ``qpsolvers.solve_qp(..., solver=s)`` on the same problem,
  built from scratch each call; ``one-shot osqp`` (same tolerances and
  polishing as ``QPDistributor``) is the baseline of the speed-up column.

**Static optimization** (``criteria_comparison``): on the bend-stretch motion,
the pseudo-inverse and the force QP (their activations the Hill inverse of their
forces, ``hill.activation_or_nan``, unclipped) against ``StaticOptimization``
with every criterion, at the state (q, q') of each sample, with reserves of
1 N m on both joints (so that every sample is solved and reserve use is a
column): peak and mean activation, co-contraction (the share of the muscles'
joint torque that cancels, (sum_i |F_i R_ij| - |tau_j|) / sum_i |F_i R_ij|,
mean over joints and samples), mean sum of squared activations, passive share
(sum |p_i| / sum |F_i|), reserve use (mean and peak |torque|, share of samples
above 0.01 N m), and the median solve time of the loop's path
(``solve_unchecked``), against the one-shot ``qpsolvers.solve_qp`` call
(osqp, the baseline, and daqp) on the same "activation2" problem, set up
outside the timing.

Columns, over the reachable samples (those with tau inside Z): share of samples
with a negative force (F_i < -1e-6 N: a push; solver round-off is not), the most
negative and the peak force, the share above some F_max, the sum of squared
activations sum (F_i / F_max,i)^2 (mean / max), the equality residual
max |R^T F - tau|, the largest difference from daqp on the same criterion,
the median solve time and baseline median / method median (larger is faster).
"""

from __future__ import annotations

import argparse
import gc
import itertools
import os
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import qpsolvers
import scipy.sparse as sp

import biarticular
from biarticular import (
    InfeasibleTorque,
    PseudoInverseDistributor,
    QPDistributor,
    StaticOptimization,
    hill,
)
from biarticular.dynamics import inverse_dynamics
from biarticular.static_optimization import CRITERIA, hill_terms

ROOT = Path(__file__).resolve().parent.parent
FIGURE = ROOT / "docs" / "figures" / "distributions.png"
CRITERIA_FIGURE = ROOT / "docs" / "figures" / "static_optimization.png"
#: Reserve actuators of the criteria comparison: 1 N m on each joint (dear to use).
RESERVES = {"shoulder": 1.0, "elbow": 1.0}
#: A force below -PUSH_TOL N counts as a push (solver round-off of 1e-13 N does not).
PUSH_TOL = 1e-6
#: Reach fractions of the grid: <= 1 reachable, > 1 beyond the muscles.
FRACTIONS = (0.2, 0.4, 0.6, 0.8, 0.95, 1.05, 1.5)
QUICK_FRACTIONS = (0.3, 0.7, 0.95, 1.05, 1.5)


@dataclass(frozen=True)
class ProblemSet:
    """Samples (R, tau) of one kind: R (N, 6, 2) m, tau (N, 2) N m, q (N, 2) rad."""

    name: str
    q: np.ndarray
    R: np.ndarray
    tau: np.ndarray
    reachable: np.ndarray  # (N,) bool, from the zonotope's facets
    t: np.ndarray | None = None  # (N,) s, for the trajectory

    def __len__(self) -> int:
        return int(self.tau.shape[0])


@dataclass(frozen=True)
class Method:
    label: str
    solve: Callable[[np.ndarray, np.ndarray], np.ndarray | None]  # None: rejected as infeasible
    criterion: str | None  # "activation" / "volume": compared with daqp on it; None for pinv
    qp: bool


# --------------------------------------------------------------------------- problems


def reach(R: np.ndarray, f_max: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Distance rho(u) (N m) from 0 to the boundary of Z along unit directions u (k, 2).

    R (6, 2) m, f_max (6,) N. Exact for a full-rank R (the default preset's
    everywhere): Z is the intersection of the half-planes n . x <= h(n) over
    its facet normals n = +-perp(g_i).
    """
    G = R * f_max[:, None]
    G = G[np.linalg.norm(G, axis=1) > 0]
    perp = np.column_stack([-G[:, 1], G[:, 0]])
    normals = np.vstack([perp, -perp]) / np.linalg.norm(np.vstack([perp, -perp]), axis=1)[:, None]
    h = np.maximum(normals @ G.T, 0.0).sum(axis=1)  # (m,)
    un = u @ normals.T  # (k, m)
    with np.errstate(divide="ignore"):
        ratio = np.where(un > 1e-12, h[None, :] / np.where(un > 1e-12, un, 1.0), np.inf)
    return ratio.min(axis=1)


def bend_stretch(arm, muscles, rate: float) -> ProblemSet:
    t = np.arange(0.0, 1.0, 1.0 / rate)
    w = 2 * np.pi
    q1 = np.pi / 4 * (1 - np.cos(w * t))
    v1 = np.pi / 4 * w * np.sin(w * t)
    a1 = np.pi / 4 * w**2 * np.cos(w * t)
    q, v, a = (np.stack([x, x], axis=-1) for x in (q1, v1, a1))
    tau = inverse_dynamics(arm.params, q, v, a)
    R = muscles.moment_arms(q)
    reachable = np.array([
        np.linalg.norm(tk) <= reach(Rk, muscles.f_max, tk[None] / np.linalg.norm(tk))[0]
        if np.linalg.norm(tk) > 0 else True
        for Rk, tk in zip(R, tau, strict=True)
    ])
    return ProblemSet("bend-stretch", q, R, tau, reachable, t)


def torque_grid(arm, muscles, n: int, directions: int, fractions) -> ProblemSet:
    q1 = np.linspace(arm.q_min[0], arm.q_max[0], n)
    q2 = np.linspace(arm.q_min[1], arm.q_max[1], n)
    ang = np.arange(directions) * 2 * np.pi / directions
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    qs, Rs, taus, ok = [], [], [], []
    for a in q1:
        for b in q2:
            q = np.array([a, b])
            R = muscles.moment_arms(q)
            rho = reach(R, muscles.f_max, u)
            for k in range(directions):
                for f in fractions:
                    qs.append(q)
                    Rs.append(R)
                    taus.append(f * rho[k] * u[k])
                    ok.append(f <= 1.0)
    return ProblemSet("grid", np.array(qs), np.array(Rs), np.array(taus), np.array(ok))


# --------------------------------------------------------------------------- methods


def qp_method(label, qp: QPDistributor, criterion: str) -> Method:
    def solve(R, tau):
        try:
            return qp.solve(R, tau).forces
        except InfeasibleTorque:
            return None

    return Method(label, solve, criterion, True)


def one_shot(solver: str, c: np.ndarray, f_max: np.ndarray) -> Method:
    lb, zero = np.zeros(c.size), np.zeros(c.size)
    if solver == "osqp":
        P = sp.diags(c, format="csc")
        settings = {"eps_abs": 1e-8, "eps_rel": 1e-8, "polishing": True, "max_iter": 20000}

        def solve(R, tau):
            return qpsolvers.solve_qp(P, zero, A=sp.csc_matrix(R.T), b=tau, lb=lb, ub=f_max,
                                      solver="osqp", **settings)
    else:
        P = np.diag(c)

        def solve(R, tau):
            return qpsolvers.solve_qp(P, zero, A=R.T, b=tau, lb=lb, ub=f_max, solver=solver)

    return Method(f"one-shot {solver}", solve, "activation", True)


def methods(muscles) -> list[Method]:
    f_max = np.asarray(muscles.f_max, dtype=float)
    volume_w = np.asarray(muscles.optimal_fiber_length) / f_max
    c = 1.0 / f_max**2
    c = c / c.max()  # the same O(1) scaling QPDistributor uses (the minimiser is unchanged)
    pinv = PseudoInverseDistributor()
    out = [
        one_shot("osqp", c, f_max),  # the baseline: first
        Method("pinv (eq. 25, k_c = 1)", lambda R, tau: pinv.solve(R, tau).forces, None, False),
        qp_method("QP (osqp, reused)", QPDistributor(f_max), "activation"),
        qp_method("QP volume (osqp, reused)", QPDistributor(f_max, weights=volume_w), "volume"),
        qp_method("QP solver=newton (dual Newton)", QPDistributor(f_max, solver="newton"),
                  "activation"),
    ]
    others = sorted(set(qpsolvers.available_solvers) - {"osqp"})
    out += [qp_method(f"QP solver={s}", QPDistributor(f_max, solver=s), "activation")
            for s in others]
    out += [one_shot(s, c, f_max) for s in others]
    return out


def daqp_reference(problems: ProblemSet, f_max, weights) -> np.ndarray:
    """Forces of the same QP by daqp, one-shot (NaN where it finds none)."""
    c = weights / weights.max()
    out = np.full((len(problems), f_max.size), np.nan)
    for k in np.flatnonzero(problems.reachable):
        x = qpsolvers.solve_qp(np.diag(c), np.zeros(f_max.size), A=problems.R[k].T,
                               b=problems.tau[k], lb=np.zeros(f_max.size), ub=f_max,
                               solver="daqp")
        if x is not None:
            out[k] = x
    return out


# --------------------------------------------------------------------------- running


@dataclass
class Run:
    method: Method
    forces: np.ndarray  # (N, 6), NaN where rejected
    times: np.ndarray  # (reps, N) s


def _time_pass(run: Run, R: np.ndarray, tau: np.ndarray, r: int) -> None:
    solve, times = run.method.solve, run.times[r]
    for k in range(tau.shape[0]):
        Rk, tk = R[k], tau[k]
        t0 = time.perf_counter()
        F = solve(Rk, tk)
        times[k] = time.perf_counter() - t0
        if r == 0 and F is not None:
            run.forces[k] = F


def run_all(problems: ProblemSet, ms: list[Method], reps: int) -> list[Run]:
    n = len(problems)
    runs = [Run(m, np.full((n, 6), np.nan), np.empty((reps, n))) for m in ms]
    R, tau = problems.R, problems.tau
    gc_was = gc.isenabled()
    gc.disable()  # a collection inside one timed solve would be charged to that method
    try:
        with warnings.catch_warnings():
            # qpsolvers warns on every infeasible one-shot OSQP call; the table counts them.
            warnings.simplefilter("ignore", UserWarning)
            for r in range(reps):
                for run in runs:
                    _time_pass(run, R, tau, r)
    finally:
        if gc_was:
            gc.enable()
    return runs


def summarize(problems: ProblemSet, runs: list[Run], f_max, refs: dict) -> list[dict]:
    ok = problems.reachable
    base = float(np.median(runs[0].times[:, ok]))
    rows = []
    for run in runs:
        F = run.forces
        solved = np.all(np.isfinite(F), axis=1)
        Fr = F[ok & solved]
        Rr, tr = problems.R[ok & solved], problems.tau[ok & solved]
        act = ((Fr / f_max) ** 2).sum(axis=1)
        res = np.abs(np.einsum("nij,ni->nj", Rr, Fr) - tr)
        crit = run.method.criterion
        diff = (float(np.nanmax(np.abs(Fr - refs[crit][ok & solved])))
                if crit is not None and Fr.size else float("nan"))
        med = float(np.median(run.times[:, ok]))
        rows.append({
            "label": run.method.label,
            "rejected": int(np.sum(~solved)),
            "wrong_reach": int(np.sum(solved != ok)) if run.method.qp else 0,
            "missing": int(np.sum(ok & ~solved)),
            "neg_share": float(np.mean(np.any(Fr < -PUSH_TOL, axis=1))) if Fr.size else np.nan,
            "min_f": float(Fr.min()) if Fr.size else np.nan,
            "peak_f": float(Fr.max()) if Fr.size else np.nan,
            "over_share": (float(np.mean(np.any(Fr > f_max + PUSH_TOL, axis=1)))
                           if Fr.size else np.nan),
            "act_mean": float(act.mean()) if act.size else np.nan,
            "act_max": float(act.max()) if act.size else np.nan,
            "res": float(res.max()) if res.size else np.nan,
            "vs_daqp": diff,
            "median_us": 1e6 * med,
            "median_out_us": (1e6 * float(np.median(run.times[:, ~ok])) if np.any(~ok)
                              else float("nan")),
            "speedup": base / med,
            "forces": F,
        })
    return rows


def print_table(problems: ProblemSet, rows: list[dict], reps: int, f_max: np.ndarray) -> None:
    n, out = len(problems), int(np.sum(~problems.reachable))
    print(f"\n{problems.name}: {n} samples ({n - out} reachable, {out} beyond the muscles), "
          f"{reps} repetitions; statistics over the reachable samples")
    head = (f"{'method':26s} {'rejected':>8s} {'neg %':>6s} {'min F':>8s} {'peak F':>7s} "
            f"{'>Fmax %':>7s} {'sum a^2 mean/max':>16s} {'max|R^T F-tau|':>14s} "
            f"{'vs daqp':>8s} {'median us':>9s} {'speed-up':>8s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        vs = ("ref" if r["label"] == "one-shot daqp" else
              "-" if np.isnan(r["vs_daqp"]) else f"{r['vs_daqp']:.1e}")
        print(f"{r['label']:26s} {r['rejected']:8d} {100 * r['neg_share']:6.1f} "
              f"{r['min_f']:8.3g} {r['peak_f']:7.1f} {100 * r['over_share']:7.1f} "
              f"{r['act_mean']:7.4f} / {r['act_max']:6.4f} {r['res']:14.1e} "
              f"{vs:>8s} {r['median_us']:9.1f} {r['speedup']:7.1f}x")
    wrong = [r for r in rows if r["wrong_reach"]]
    if not wrong:
        print("  every QP row accepts exactly the samples inside Z (rho(u) from the facets)")
    for r in wrong:
        if r["wrong_reach"]:
            print(f"  ! {r['label']}: {r['missing']} reachable samples rejected, "
                  f"{r['wrong_reach'] - r['missing']} unreachable ones accepted")
    if out:
        print("  unreachable samples: every QP row rejects them (InfeasibleTorque / None); "
              "median time of a rejection: " + ", ".join(
                  f"{r['label']} {r['median_out_us']:.0f} us" for r in rows if r["rejected"]))
        F = rows[1]["forces"][~problems.reachable]  # pinv, always "solves"
        print(f"  pinv on them: a push on {100 * np.mean(np.any(F < -PUSH_TOL, axis=1)):.0f} %, "
              f"above some F_max on {100 * np.mean(np.any(F > f_max + PUSH_TOL, axis=1)):.0f} %, "
              f"peak {F.max():.0f} N, most negative {F.min():.0f} N")



# --------------------------------------------------------------------------- figure


def hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, closed) of 2-D points by the monotone chain."""
    pts = sorted(map(tuple, np.round(points, 12)))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    ring = lower[:-1] + upper[:-1]
    return np.array(ring + ring[:1])


def figure(traj: ProblemSet, traj_rows, grid: ProblemSet, grid_rows, muscles, path: Path):
    names = muscles.names
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]

    ax = axes[0, 0]
    F = traj_rows[1]["forces"]
    for i in range(6):
        ax.plot(traj.t, F[:, i], color=colors[i], label=names[i])
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(title="bend-stretch: pinv, eq. (25), k_c = 1", xlabel="t (s)", ylabel="F (N)")
    ax.fill_between(traj.t, F.min() * 1.05, 0.0, color="r", alpha=0.06, lw=0)
    ax.legend(fontsize=7, ncol=2)

    ax = axes[0, 1]
    Fq, Fv = traj_rows[2]["forces"], traj_rows[3]["forces"]
    for i in range(6):
        ax.plot(traj.t, Fq[:, i], color=colors[i], label=names[i])
        ax.plot(traj.t, Fv[:, i], color=colors[i], ls="--", lw=1)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(title="bend-stretch: QP, squared activation (solid) and volume-weighted (dashed)",
           xlabel="t (s)", ylabel="F (N)")
    ax.title.set_fontsize(9)

    ax = axes[1, 0]
    labels = [r["label"] for r in traj_rows]
    x = np.arange(len(labels))
    ax.bar(x - 0.2, [r["median_us"] for r in traj_rows], 0.4, label="bend-stretch")
    ax.bar(x + 0.2, [r["median_us"] for r in grid_rows], 0.4, label="grid (reachable)")
    ax.set_yscale("log")
    ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
    ax.set(ylabel="median solve time (us)", title="solve time per method (same run)")
    ax.legend(fontsize=8)

    ax = axes[1, 1]
    q_show = np.radians([40.0, 85.0])
    k = np.argmin(np.linalg.norm(grid.q - q_show, axis=1))
    at = np.all(np.isclose(grid.q, grid.q[k]), axis=1)
    R = grid.R[k]
    corners = np.array([[(b >> i) & 1 for i in range(6)] for b in range(64)]) * muscles.f_max
    ax.plot(*hull(corners @ R).T, "k-", lw=1, label="reachable set Z")
    solved = np.all(np.isfinite(grid_rows[2]["forces"]), axis=1)
    tau = grid.tau
    ax.plot(*tau[at & solved].T, "o", ms=4, color=colors[2], label="QP solved")
    ax.plot(*tau[at & ~solved].T, "x", ms=5, color=colors[3], label="QP: InfeasibleTorque")
    ax.set(xlabel="shoulder torque (N m)", ylabel="elbow torque (N m)", aspect="equal",
           title=f"grid samples at q = ({np.degrees(grid.q[k][0]):.0f}, "
                 f"{np.degrees(grid.q[k][1]):.0f}) deg")
    ax.legend(fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- criteria


@dataclass
class CriterionRun:
    label: str
    forces: np.ndarray  # (N, 6) N
    activations: np.ndarray  # (N, 6), NaN where the Hill inverse has none
    reserve: np.ndarray  # (N, 2) N m
    times: np.ndarray  # (reps, N) s


def motion(arm, rate: float):
    """q, q', tau (N, 2) of one period of the bend-stretch motion at ``rate`` Hz."""
    t = np.arange(0.0, 1.0, 1.0 / rate)
    w = 2 * np.pi
    q1 = np.pi / 4 * (1 - np.cos(w * t))
    q, v, a = (np.stack([x, x], axis=-1) for x in (q1, np.pi / 4 * w * np.sin(w * t),
                                                      np.pi / 4 * w**2 * np.cos(w * t)))
    return t, q, v, inverse_dynamics(arm.params, q, v, a)


def _timed(solvers: dict, q, v, tau, reps: int) -> dict:
    """{label: (outputs of the first pass, (reps, N) times)}: each call timed alone, gc
    off, passes interleaved across the solvers so that load from other jobs hits them
    alike (``solve(q, v, tau)`` each)."""
    n = q.shape[0]
    result = {label: ([], np.empty((reps, n))) for label in solvers}
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for r in range(reps):
            for label, solve in solvers.items():
                outs, times = result[label]
                row = times[r]
                for k in range(n):
                    qk, vk, tk = q[k], v[k], tau[k]
                    t0 = time.perf_counter()
                    out = solve(qk, vk, tk)
                    row[k] = time.perf_counter() - t0
                    if r == 0:
                        outs.append(out)
    finally:
        if gc_was:
            gc.enable()
    return result


def criteria_comparison(arm, muscles, rate: float, reps: int):
    """Every method on the bend-stretch motion (module docstring): runs and the baseline."""
    _, q, v, tau = motion(arm, rate)
    q, v, tau = (np.ascontiguousarray(x) for x in (q, v, tau))
    lengths, R = muscles.lengths_and_moment_arms(q)
    velocities = muscles.velocities(q, v)
    solvers = {}

    def distributor(dist):
        def solve(qk, vk, tk):
            return dist.forces_unchecked(muscles.moment_arms_unchecked(qk), tk)

        return solve

    solvers["pinv, eq. (25)"] = distributor(PseudoInverseDistributor())
    solvers["force QP (F/F_max)^2, no Hill"] = distributor(
        QPDistributor(muscles.f_max, solver="newton"))
    for criterion in CRITERIA:
        so = StaticOptimization(muscles, criterion, reserves=RESERVES)
        so.solve_unchecked(q[0], v[0], tau[0])  # compile / load the kernels outside the timing
        solvers[f"SO {criterion}"] = so.solve_unchecked
    # The checked path, for scale, and the one-shot qpsolvers calls on the same
    # activation2 problem (min sum a^2 + sum a_r^2, passive force on the right-hand
    # side), set up before the timing: only the call is timed.
    solvers["checked"] = StaticOptimization(muscles, reserves=RESERVES).solve
    problems = []
    for k in range(q.shape[0]):
        terms = hill_terms(muscles, lengths[k], velocities[k])
        A = np.hstack([(R[k] * terms.gains[:, None]).T, np.eye(2)])
        problems.append((A, tau[k] - R[k].T @ terms.passive))
    lb, ub = np.r_[np.zeros(6), -np.inf, -np.inf], np.r_[np.ones(6), np.inf, np.inf]
    for solver, P in (("osqp", sp.identity(8, format="csc")), ("daqp", np.eye(8))):
        settings = ({"eps_abs": 1e-8, "eps_rel": 1e-8, "polishing": True, "max_iter": 20000}
                    if solver == "osqp" else {})
        index = itertools.cycle(range(len(problems)))  # the samples in order, each pass

        def one_shot(qk, vk, tk, solver=solver, P=P, settings=settings, index=index):
            A, b = problems[next(index)]
            A = sp.csc_matrix(A) if solver == "osqp" else A
            return qpsolvers.solve_qp(P, np.zeros(8), A=A, b=b, lb=lb, ub=ub, solver=solver,
                                      **settings)  # fmt: skip

        solvers[f"one-shot {solver}"] = one_shot
    timed = _timed(solvers, q, v, tau, reps)

    zero = np.zeros((q.shape[0], 2))
    runs = []
    for label in list(solvers)[:2]:
        outs, times = timed[label]
        F = np.array(outs)
        a = hill.activation_or_nan(F, lengths, velocities, muscles)
        runs.append(CriterionRun(label, F, a, zero, times))
    for criterion in CRITERIA:
        outs, times = timed[f"SO {criterion}"]
        F, a, reserve = (np.array([o[i] for o in outs]) for i in range(3))
        runs.append(CriterionRun(f"SO {criterion}", F, a, reserve, times))
    checked = 1e6 * float(np.median(timed["checked"][1]))
    baselines = {}
    for solver in ("osqp", "daqp"):
        outs, times = timed[f"one-shot {solver}"]
        diff = float(np.max(np.abs(np.array(outs)[:, :6] - runs[2].activations)))
        baselines[solver] = (1e6 * float(np.median(times)), diff)
    return runs, baselines, checked, (q, v, tau, lengths, velocities, R)


def criteria_rows(runs, data, muscles) -> list[dict]:
    q, _, tau, lengths, velocities, R = data
    passive = np.array([hill_terms(muscles, lengths[k], velocities[k]).passive
                        for k in range(q.shape[0])])  # fmt: skip
    rows = []
    for run in runs:
        F, a = run.forces, run.activations
        joint = np.abs(F[:, :, None] * R)  # (N, 6, 2) |F_i R_ij|
        total = joint.sum(axis=1)
        muscle_tau = np.abs(np.einsum("nij,ni->nj", R, F))
        cocon = np.where(total > 0, (total - muscle_tau) / np.where(total > 0, total, 1.0), 0.0)
        reserve = np.abs(run.reserve)
        rows.append({
            "label": run.label,
            "peak_a": float(np.nanmax(a)), "min_a": float(np.nanmin(a)),
            "mean_a": float(np.nanmean(a)),
            "outside": float(np.mean(np.any((a < -1e-9) | (a > 1 + 1e-9) | np.isnan(a), axis=1))),
            "cocon": float(cocon.mean()),
            "sum_a2": float(np.nanmean(np.nansum(a**2, axis=1))),
            # of the force; meaningless for the methods without the Hill model, whose
            # forces can be below the passive force (an activation < 0)
            "passive": (float(np.abs(passive).sum() / np.abs(F).sum())
                        if run.label.startswith("SO") else float("nan")),
            "reserve_mean": float(reserve.max(axis=1).mean()),
            "reserve_peak": float(reserve.max()),
            "reserve_share": float(np.mean(reserve.max(axis=1) > 0.01)),
            "median_us": 1e6 * float(np.median(run.times)),
            "residual": float(np.max(np.abs(np.einsum("nij,ni->nj", R, F) + run.reserve - tau))),
        })
    return rows


def print_criteria(rows, baselines, checked, infeasible_alone: int, n: int) -> None:
    base = baselines["osqp"][0]
    print(f"\nstatic optimization on the bend-stretch motion: {n} samples, reserves "
          f"{RESERVES} N m; without reserves {infeasible_alone} samples are beyond the muscles")
    head = (f"{'method':30s} {'min a':>7s} {'peak a':>7s} {'mean a':>7s} {'a out %':>7s} "
            f"{'cocon':>6s} "
            f"{'sum a^2':>8s} {'passive':>7s} {'res mean':>8s} {'res peak':>8s} {'res %':>6s} "
            f"{'max|res|':>8s} {'median us':>9s} {'speed-up':>8s}")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{r['label']:30s} {r['min_a']:7.3f} {r['peak_a']:7.3f} {r['mean_a']:7.4f} "
              f"{100 * r['outside']:7.1f} "
              f"{r['cocon']:6.3f} {r['sum_a2']:8.4f} {r['passive']:7.3f} {r['reserve_mean']:8.3f} "
              f"{r['reserve_peak']:8.3f} {100 * r['reserve_share']:6.1f} {r['residual']:8.1e} "
              f"{r['median_us']:9.1f} {base / r['median_us']:7.1f}x")
    for solver, (us, diff) in baselines.items():
        print(f"{'one-shot qpsolvers ' + solver:30s} activation2 problem: median {us:.1f} us "
              f"({base / us:.1f}x), largest |a - SO activation2| {diff:.1e}")
    print(f"{'SO activation2 .solve':30s} (checked, Hill through biarticular.hill): "
          f"median {checked:.0f} us")
    for r in rows:
        name = r["label"].removeprefix("SO ")
        if name in ("activation2", "force2"):
            verdict = "meets" if r["median_us"] <= 10.0 else "MISSES"
            print(f"{name} in the loop (solve_unchecked): {r['median_us']:.1f} us median "
                  f"({verdict} the <= 10 us goal; load average {os.getloadavg()[0]:.1f} on "
                  f"{os.cpu_count()} cores)")


def criteria_figure(runs, rows, baselines, t, muscles, path: Path) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), constrained_layout=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    by = {r.label: r for r in runs}
    ax = axes[0, 0]
    for i, name in enumerate(muscles.names):
        ax.plot(t, by["SO activation2"].activations[:, i], color=colors[i], label=name)
        ax.plot(t, by["SO minmax"].activations[:, i], color=colors[i], ls="--", lw=1)
    ax.set(title="activations: SO activation2 (solid) and minmax (dashed), reserves 1 N m",
           xlabel="t (s)", ylabel="a", ylim=(-0.02, 1.02))
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7, ncol=2)
    ax = axes[0, 1]
    for j, run in enumerate(runs):
        color = colors[j % len(colors)]
        ax.plot(t, np.nanmax(run.activations, axis=1), color=color, label=run.label, lw=1)
        ax.plot(t, np.nanmin(run.activations, axis=1), color=color, ls=":", lw=1)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(title="activation per sample, max (solid) and min (dotted); pinv, force QP: "
                 "Hill inverse", xlabel="t (s)", ylabel="a")
    ax.title.set_fontsize(9)
    ax.legend(fontsize=7)
    ax = axes[1, 0]
    labels = [r["label"] for r in rows]
    x = np.arange(len(labels))
    for k, (key, name) in enumerate((("cocon", "co-contraction"), ("passive", "passive share"),
                                     ("mean_a", "mean activation"),
                                     ("reserve_share", "samples using a reserve"))):
        ax.bar(x + (k - 1.5) * 0.2, [r[key] for r in rows], 0.2, label=name)
    ax.set_xticks(x, labels, rotation=25, ha="right", fontsize=8)
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set(title="effort and its distribution (passive share: SO rows only)", ylim=(-0.25, 1))
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    times = [r["median_us"] for r in rows] + [us for us, _ in baselines.values()]
    names = labels + [f"one-shot {s}" for s in baselines]
    ax.bar(np.arange(len(times)), times, color=[colors[0]] * len(rows) + [colors[3]] * 2)
    ax.axhline(10.0, color="k", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(times)), names, rotation=25, ha="right", fontsize=8)
    ax.set(ylabel="median solve time (us)",
           title="solve time: the loop's path; one-shot calls on the activation2 problem")
    ax.title.set_fontsize(9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_criteria(arm, muscles, rate: float, reps: int, out: Path | None) -> None:
    runs, baselines, checked, data = criteria_comparison(arm, muscles, rate, reps)
    q, v, tau = data[:3]
    alone = StaticOptimization(muscles)
    infeasible = 0
    for k in range(q.shape[0]):
        try:
            alone.solve(q[k], v[k], tau[k])
        except InfeasibleTorque:
            infeasible += 1
    rows = criteria_rows(runs, data, muscles)
    print_criteria(rows, baselines, checked, infeasible, q.shape[0])
    if out is not None:
        criteria_figure(runs, rows, baselines, motion(arm, rate)[0], muscles, out)
        print(f"figure: {out}")


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="short run: 100 Hz trajectory, 3 x 3 postures, 8 directions, 1 rep")
    parser.add_argument("--reps", type=int, default=None, help="repetitions (default 3; quick 1)")
    parser.add_argument("--rate", type=float, default=None,
                        help="trajectory samples per second, Hz (default 1000; quick 100)")
    parser.add_argument("--postures", type=int, default=None,
                        help="grid postures per joint (default 5; quick 3)")
    parser.add_argument("--directions", type=int, default=None,
                        help="torque directions of the grid (default 12; quick 8)")
    parser.add_argument("--out", type=Path, default=FIGURE, help="figure path (PNG)")
    parser.add_argument("--no-plot", action="store_true", help="skip the figures")
    parser.add_argument("--criteria", action="store_true",
                        help="only the static-optimization comparison of criteria")
    parser.add_argument("--criteria-out", type=Path, default=CRITERIA_FIGURE,
                        help="figure path of the criteria comparison (PNG)")
    args = parser.parse_args(argv)
    quick = args.quick
    reps = args.reps or (1 if quick else 3)
    rate = args.rate or (100.0 if quick else 1000.0)
    n_post = args.postures or (3 if quick else 5)
    n_dir = args.directions or (8 if quick else 12)
    if reps < 1 or rate <= 0 or n_post < 2 or n_dir < 1:
        parser.error("--reps, --directions >= 1, --rate > 0, --postures >= 2")

    arm = biarticular.load_arm()
    muscles = biarticular.load_muscles(arm)
    if args.criteria:
        run_criteria(arm, muscles, rate, reps, None if args.no_plot else args.criteria_out)
        return
    f_max = np.asarray(muscles.f_max, dtype=float)
    traj = bend_stretch(arm, muscles, rate)
    grid = torque_grid(arm, muscles, n_post, n_dir, QUICK_FRACTIONS if quick else FRACTIONS)
    print(f"muscles: {muscles.source.name}, F_max = {f_max.tolist()} N; "
          f"qpsolvers backends: {sorted(qpsolvers.available_solvers)}")

    volume_w = np.asarray(muscles.optimal_fiber_length) / f_max
    all_rows = []
    for problems in (traj, grid):
        refs = {"activation": daqp_reference(problems, f_max, 1.0 / f_max**2),
                "volume": daqp_reference(problems, f_max, volume_w)}
        runs = run_all(problems, methods(muscles), reps)
        rows = summarize(problems, runs, f_max, refs)
        print_table(problems, rows, reps, f_max)
        all_rows.append(rows)

    for problems, rows in zip((traj, grid), all_rows, strict=True):
        qp_row = next(r for r in rows if r["label"].startswith("QP (osqp"))
        verdict = "meets" if qp_row["speedup"] >= 10 else "MISSES"
        print(f"{problems.name}: QPDistributor.solve {qp_row['median_us']:.0f} us vs one-shot "
              f"qpsolvers osqp {rows[0]['median_us']:.0f} us: {qp_row['speedup']:.1f}x "
              f"({verdict} the >= 10x goal)")
    if not args.no_plot:
        figure(traj, all_rows[0], grid, all_rows[1], muscles, args.out)
        print(f"figure: {args.out}")
    run_criteria(arm, muscles, rate, reps, None if args.no_plot else args.criteria_out)


if __name__ == "__main__":
    main()
