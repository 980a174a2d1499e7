"""Speed of ``biarticular.simulate``: whole runs and the stages of one control step.

    python -m benchmarks.simulation                  # about 2 minutes on 2 busy cores
    python -m benchmarks.simulation --quick          # shorter runs, fewer repeats
    python -m benchmarks.simulation --baseline-rev none   # no baseline tree

Baseline: the code before the speed-ups (git revision ``e5dfa22`` by default),
extracted with ``git archive`` into a temporary directory and imported as the
package ``biarticular_baseline``, so that both are timed in the same process,
interleaved run by run (the machine's load then affects both alike). Ratios
are baseline time / current time (larger is faster).

Tables (markdown, to paste into docs/control.md):

1. whole runs: wall time per simulated second and per control step, median
   of ``--repeats`` runs, for 1 kHz / 10 kHz x distribution none / pinv / qp x
   adaptation base (the default scenario) / paper (``Scenario.paper`` with
   ``switching="sat"``; as printed, with sgn, it diverges). The wall time
   includes loading the arm and muscles and the activations after the run.
2. stages, each function timed on the states recorded from one run (1 kHz,
   QP, base law): controller + adaptation, moment arms, distribution, plant
   RK4, activations after the run; the loop's fast path, the public
   (validating) path of this tree, and the baseline tree's public path (what
   its loop called); median of 3 x ``--repeats`` interleaved passes over the
   1001 recorded states.
"""

from __future__ import annotations

import argparse
import copy
import importlib
import io
import statistics
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

import biarticular
from biarticular import simulation as sim

ROOT = Path(__file__).resolve().parents[1]
BASELINE_REV = "e5dfa22"


# ------------------------------------------------------------------ baseline
def load_baseline(rev: str):
    """The package at git revision ``rev``, importable beside the current one."""
    tmp = Path(tempfile.mkdtemp(prefix="biarticular_baseline_"))
    archive = subprocess.run(
        ["git", "archive", rev, "biarticular", "urdf"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        try:
            tar.extractall(tmp, filter="data")
        except TypeError:  # Python < 3.10.12 / 3.11.4: no extraction filters (own archive)
            tar.extractall(tmp)
    (tmp / "biarticular").rename(tmp / "biarticular_baseline")
    sys.path.insert(0, str(tmp))
    return importlib.import_module("biarticular_baseline")


# ---------------------------------------------------------------- whole runs
def make_scenario(pkg, rate: float, distribution: str, law: str, duration: float):
    if law == "paper":
        return pkg.Scenario.paper(
            switching="sat", distribution=distribution, control_rate=rate, duration=duration
        )
    return pkg.Scenario(distribution=distribution, control_rate=rate, duration=duration)


def time_run(pkg, scenario) -> float:
    t0 = time.perf_counter()
    pkg.simulate(scenario, progress=False)
    return time.perf_counter() - t0


def whole_runs(baseline, repeats: int, d1k: float, d10k: float) -> list[list[str]]:
    rows = []
    for rate, duration in ((1000.0, d1k), (10000.0, d10k)):
        for dist in ("none", "pinv", "qp"):
            for law in ("base", "paper"):
                now = make_scenario(biarticular, rate, dist, law, duration)
                old = make_scenario(baseline, rate, dist, law, duration) if baseline else None
                t_now, t_old = [], []
                time_run(biarticular, now)  # warm-up (imports, first OSQP setup)
                if old is not None:
                    time_run(baseline, old)
                for _ in range(repeats):
                    t_now.append(time_run(biarticular, now))
                    if old is not None:
                        t_old.append(time_run(baseline, old))
                steps = round(duration * rate)
                m_now = statistics.median(t_now)
                row = [
                    f"{rate / 1000:g} kHz", dist, "paper (sat)" if law == "paper" else "base",
                    f"{m_now / duration:.2f}", f"{m_now / steps * 1e6:.0f}",
                ]  # fmt: skip
                if old is not None:
                    m_old = statistics.median(t_old)
                    row += [f"{m_old / duration:.2f}", f"{m_old / steps * 1e6:.0f}",
                            f"{m_old / m_now:.2f}"]  # fmt: skip
                rows.append(row)
                print("  " + " | ".join(row), file=sys.stderr)
    return rows


# -------------------------------------------------------------------- stages
class Recording:
    """States of one run and the objects its stages need, for one package."""

    def __init__(self, pkg, result, law_kind: str = "base") -> None:
        sc = make_scenario(pkg, 1000.0, "qp", law_kind, 1.0)
        self.pkg, self.scenario = pkg, sc
        self.arm = sc.load_arm()
        self.muscles = sc.load_muscles(self.arm)
        psim = importlib.import_module(pkg.__name__ + ".simulation")
        ptraj = importlib.import_module(pkg.__name__ + ".trajectory")
        self.sim = psim
        self.ctrl = psim.make_controller(sc, self.arm)
        self.law = psim.make_adaptation(sc, self.arm)
        self.traj = ptraj.BendStretch(amplitude=sc.amplitude, w=sc.w)
        self.dt = 1.0 / sc.control_rate
        self.q, self.v, self.tau = result.q, result.v, result.tau
        self.tau_cmd, self.forces = result.tau_cmd, result.forces
        self.t = result.t
        self.R = [self.muscles.moment_arms(q) for q in self.q]
        model, data = self.arm.model, self.arm.model.createData()
        padapt = importlib.import_module(pkg.__name__ + ".adaptation")
        self.samples = [
            padapt.PredictionSample(q, v, np.array(pin.aba(model, data, q, v, tau)), tau)
            for q, v, tau in zip(self.q, self.v, self.tau, strict=True)
        ]
        self.model, self.data = model, data


def per_call(fn, n: int, repeats: int) -> float:
    """Median over ``repeats`` of (time of fn() / n), fn doing n calls; in us."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times) * 1e6


def control_public(rec: Recording):
    """What the baseline loop called per step: sample, sliding, feedforward, torque,
    true values, update."""

    def run():
        law = copy.deepcopy(rec.law)
        ctrl, traj, p = rec.ctrl, rec.traj, rec.arm.params
        for k in range(len(rec.t)):
            q, v = rec.q[k], rec.v[k]
            q_d, v_d, a_d = traj.sample(rec.t[k])
            sv = ctrl.sliding(q, v, q_d, v_d, a_d)
            ctrl.torque(law.feedforward(q, v, sv.v_r, sv.a_r), sv.s)
            law.true_values(p, q, v)
            law.update(rec.dt, q, v, sv.v_r, sv.a_r, sv.s, rec.samples[k])

    return run


def control_fast(rec: Recording):
    """The current loop's calls (true values are batched after the run)."""

    def run():
        law = copy.deepcopy(rec.law)
        ctrl, traj = rec.ctrl, rec.traj
        for k in range(len(rec.t)):
            q, v = rec.q[k], rec.v[k]
            q_d, v_d, a_d = sim._desired_one(traj, rec.t[k])
            sv = ctrl._sliding_one(q.tolist(), v.tolist(), q_d, v_d, a_d)
            Y_r = law._regressor(q, v, sv.v_r, sv.a_r)
            ctrl._torque_one(Y_r @ law.estimate, sv.s)
            law._update(rec.dt, Y_r, sv.s, rec.samples[k])

    return run


def stages(baseline, repeats: int) -> list[list[str]]:
    result = biarticular.simulate(make_scenario(biarticular, 1000.0, "qp", "base", 1.0),
                                  progress=False)  # fmt: skip
    now = {law: Recording(biarticular, result, law) for law in ("base", "paper")}
    old = {law: Recording(baseline, result, law) for law in ("base", "paper")} if baseline else {}
    n = len(result.t)
    rows = []

    def add(name, fast, public, base_fn, calls=n):
        # Interleaved, one call of each per repeat, so that a burst of load from
        # other processes hits all three alike.
        fns = [fast, public] + ([base_fn] if base_fn is not None else [])
        times = [[] for _ in fns]
        for _ in range(repeats):
            for fn, acc in zip(fns, times, strict=True):
                acc.append(per_call(fn, calls, 1))
        f, p, *b = (statistics.median(acc) for acc in times)
        row = [name, f"{f:.1f}", f"{p:.1f}", f"{p / f:.2f}"]
        if b:
            row += [f"{b[0]:.1f}", f"{b[0] / f:.2f}"]
        rows.append(row)
        print("  " + " | ".join(row), file=sys.stderr)

    for law in ("base", "paper"):
        add(f"controller + adaptation ({law})", control_fast(now[law]), control_public(now[law]),
            control_public(old[law]) if old else None)  # fmt: skip

    r, o = now["base"], old.get("base")
    add("moment arms R(q)",
        lambda: [r.muscles._moment_arms_one(q) for q in r.q],
        lambda: [r.muscles.moment_arms(q) for q in r.q],
        (lambda: [o.muscles.moment_arms(q) for q in o.q]) if o else None)  # fmt: skip

    def qp_loop(pkg_rec, fast: bool):
        def run():
            d = pkg_rec.pkg.QPDistributor(pkg_rec.muscles.f_max, names=pkg_rec.muscles.names)
            solve = d._forces if fast else d.solve
            for R, tau in zip(pkg_rec.R, pkg_rec.tau_cmd, strict=True):
                solve(R, tau)

        return run

    def pinv_loop(pkg_rec, fast: bool):
        def run():
            d = pkg_rec.pkg.PseudoInverseDistributor()
            solve = d._forces if fast else d.solve
            for R, tau in zip(pkg_rec.R, pkg_rec.tau_cmd, strict=True):
                solve(R, tau)

        return run

    add("distribution qp", qp_loop(r, True), qp_loop(r, False), qp_loop(o, False) if o else None)
    add("distribution pinv", pinv_loop(r, True), pinv_loop(r, False),
        pinv_loop(o, False) if o else None)  # fmt: skip

    def rk4_public(pkg_rec):
        def run():
            for q, v, tau in zip(pkg_rec.q, pkg_rec.v, pkg_rec.tau, strict=True):
                pkg_rec.sim.rk4_step(pkg_rec.model, pkg_rec.data, q, v, pkg_rec.dt,
                                     lambda _q, t=tau: t)  # fmt: skip

        return run

    def rk4_fast():
        for q, v, tau in zip(r.q, r.v, r.tau, strict=True):
            sim._rk4_held(r.model, r.data, q, v, r.dt, tau)

    add("plant RK4 (1 substep)", rk4_fast, rk4_public(r), rk4_public(o) if o else None)

    def activations(pkg_rec):
        def run():
            pkg_rec.sim._activations(pkg_rec.muscles, pkg_rec.q, pkg_rec.v, pkg_rec.forces)

        return run

    act_rows_fast = activations(r)

    def act_public():
        hill = biarticular.hill
        L, V = r.muscles.lengths(r.q), r.muscles.velocities(r.q, r.v)
        hill.activation_from_force(r.forces, L, V, r.muscles)

    add("activations after the run (per sample)", act_rows_fast, act_public,
        activations(o) if o else None)  # fmt: skip
    return rows


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-rev", default=BASELINE_REV,
                    help="git revision of the baseline, or 'none'")  # fmt: skip
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration-1k", type=float, default=1.0, help="simulated s at 1 kHz")
    ap.add_argument("--duration-10k", type=float, default=0.2, help="simulated s at 10 kHz")
    ap.add_argument("--quick", action="store_true", help="3 repeats, 0.5 s / 0.1 s runs")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats, args.duration_1k, args.duration_10k = 3, 0.5, 0.1
    baseline = None if args.baseline_rev == "none" else load_baseline(args.baseline_rev)
    label = f"baseline {args.baseline_rev}" if baseline else ""

    print("whole runs ...", file=sys.stderr)
    runs = whole_runs(baseline, args.repeats, args.duration_1k, args.duration_10k)
    header = ["rate", "distribution", "adaptation", "s per simulated s", "us per step"]
    if baseline:
        header += [f"{label}: s per sim. s", "us per step", "speed-up"]
    print(f"\n### Whole runs (median of {args.repeats}; {args.duration_1k:g} s at 1 kHz, "
          f"{args.duration_10k:g} s at 10 kHz)\n")  # fmt: skip
    print(markdown(header, runs))

    print("stages ...", file=sys.stderr)
    rows = stages(baseline, max(3 * args.repeats, 9))
    header = ["stage (us per control step)", "fast path", "public path", "ratio"]
    if baseline:
        header += [label, "speed-up"]
    print("\n### Stages, timed on the states of a 1 s run at 1 kHz (QP, base law)\n")
    print(markdown(header, rows))


if __name__ == "__main__":
    main()
