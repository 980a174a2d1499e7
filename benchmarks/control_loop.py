"""Speed and accuracy of the control loop: one control step, whole 10 s runs, stages.

    python -m benchmarks.control_loop                  # about 7 minutes on 2 busy cores
    python -m benchmarks.control_loop --quick          # shorter runs, fewer repeats (~1.5 min)
    python -m benchmarks.control_loop --baseline-rev none   # no baseline tree

Configurations: adaptation ``base`` (the default scenario,
``Scenario()``), ``paper`` (``Scenario.paper(switching="sat")``: the ten-entry
law; as printed, with sgn, it diverges) and ``none`` (known model: fixed
estimates equal to the true theta) x distribution ``none`` (ideal joint
actuators), ``pinv`` (eq. 25-26) and ``qp`` (the scenario's default solver, the
exact compiled dual Newton of ``biarticular.box_qp``). Every other knob is the
scenario's default (sat switching, phi = 1.5 x the discrete bound at the
run's own rate, Lambda = K = 20, exact measured acceleration).

Tables (markdown, to paste into docs/control.md):

1. **control step**: the loop's work for one control period except the plant:
   the prediction sample (R(q)^T F of the last period and the acceleration
   from ABA), the desired sample, s, q_r', q_r'' and the control law
   (eq. 9-11), the adaptation step, R(q) and the distribution. Timed by
   replaying the states of a 1 s, 1 kHz run of the same configuration through
   the loop's own step object, ``biarticular.loop.ControlLoop.step``, the one
   ``simulate`` runs (the replay must reproduce the run's commanded torques,
   else the benchmark stops); median over ``3 x --repeats`` passes of 1001
   steps. Beside it, in brackets, the tree before the loop had a step object
   (``--step-baseline-rev``, ``7904bb6``), whose ``simulate`` ran the period
   inline: replayed through the same calls its body made, interleaved pass by
   pass in the same process.
2. **whole runs**: wall time of ``simulate`` for the 10 s scenario at 1 kHz
   (median of ``--repeats``) and at 10 kHz (median of ``--repeats-10k``;
   1 by default, a 10 s run at 10 kHz takes 10-30 s here), including loading
   the arm and muscles and the activations after the run, with the run's max
   tracking error after the first second.
3. **goals**, PASS / MISS: one control step with QP <= 50 us
   (median); the 10 s default scenario at 1 kHz < 2 s; at 10 kHz with the
   base law and a boundary layer, max tracking error after the first second
   <= 6e-6 rad (the paper's number).
4. **stages** of one control step on the states of a 1 s, 1 kHz run (QP, base
   law): the loop's fast path, the public (validating) path of this tree and,
   if available, the baseline tree's public path; the QP with the loop's
   solver and with OSQP, what OSQP costs alone (its update + solve call) and
   another backend (daqp through qpsolvers, and called directly).

Baseline (optional): the code before the speed-ups (git revision ``e5dfa22``
by default), extracted with ``git archive`` into a temporary directory and
imported as the package ``biarticular_baseline``, so that both are timed in
the same process, interleaved run by run (the machine's load then affects
both alike). It needs the git history; without it (a shallow clone, a
tarball) the baseline columns are left out with a note. Ratios are baseline
time / current time (larger is faster).
"""

from __future__ import annotations

import argparse
import copy
import importlib
import io
import os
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
from biarticular.distribution import osqp_backend
from biarticular.loop import ControlLoop
from biarticular.plant import Plant, rk4_step

ROOT = Path(__file__).resolve().parents[1]
BASELINE_REV = "e5dfa22"
#: The tree before the loop had its own step object: the step's speed is compared with it.
STEP_BASELINE_REV = "7904bb6"
LAWS = ("base", "paper", "none")
DISTRIBUTIONS = ("none", "pinv", "qp", "qp-osqp")  # qp-osqp: the same QP through OSQP
LAW_LABEL = {"base": "base", "paper": "paper (sat)", "none": "none (known model)"}

GOAL_STEP_US = 50.0  # one control step with QP, median (us)
GOAL_RUN_S = 2.0  # the 10 s default scenario at 1 kHz (s)
GOAL_ERROR = 6e-6  # max tracking error after 1 s at 10 kHz, base law, sat (rad)


# ------------------------------------------------------------------ baseline
def load_baseline(rev: str, name: str = "biarticular_baseline"):
    """The package at git revision ``rev``, importable beside the current one.

    Returns None (with a note on stderr) when the revision is not in this
    clone's history, so that CI's shallow clones still run the rest.
    """
    probe = subprocess.run(["git", "cat-file", "-e", f"{rev}^{{commit}}"], cwd=ROOT,
                           capture_output=True)  # fmt: skip
    if probe.returncode != 0:
        print(f"note: git revision {rev!r} is not available here (shallow clone or no git); "
              "baseline columns left out", file=sys.stderr)  # fmt: skip
        return None
    tmp = Path(tempfile.mkdtemp(prefix="biarticular_baseline_"))
    archive = subprocess.run(
        ["git", "archive", rev, "biarticular", "urdf"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        try:
            tar.extractall(tmp, filter="data")
        except TypeError:  # Python < 3.10.12 / 3.11.4: no extraction filters (own archive)
            tar.extractall(tmp)
    (tmp / "biarticular").rename(tmp / name)
    sys.path.insert(0, str(tmp))
    return importlib.import_module(name)


def load() -> str:
    """The 1-minute load average, to report how busy the machine was."""
    try:
        return f"load average {os.getloadavg()[0]:.2f}"
    except (AttributeError, OSError):  # not on every platform
        return "load average unknown"


def revision() -> str:
    """The current tree's short git revision (+ "-dirty" for uncommitted library edits)."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "biarticular"], cwd=ROOT,
                               capture_output=True, text=True).stdout.strip()  # fmt: skip
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


# ----------------------------------------------------------------- scenarios
def make_scenario(pkg, rate: float, distribution: str, law: str, duration: float):
    """The benchmarked configuration ``law`` x ``distribution`` in package ``pkg``."""
    common = {"distribution": distribution, "control_rate": rate, "duration": duration}
    if distribution == "qp-osqp":
        common.update(distribution="qp", qp_solver="osqp")
    if law == "paper":
        return pkg.Scenario.paper(switching="sat", **common)
    if law == "none":
        return pkg.Scenario(adaptation="none", initial_estimates=1.0, **common)
    return pkg.Scenario(**common)


def time_run(pkg, scenario):
    """(wall time in s, result) of one ``simulate`` call."""
    t0 = time.perf_counter()
    result = pkg.simulate(scenario, progress=False)
    return time.perf_counter() - t0, result


def markdown(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


# -------------------------------------------------------------- control step
class StepReplay:
    """Replays the states of a recorded run through ``ControlLoop.step``.

    Everything ``simulate`` does in one control period except the plant (RK4)
    and the records, by the loop's own step object: the prediction sample of
    the last period, the desired sample, the sliding variables, the control
    law, the adaptation step, R(q) and the distribution. Noise-free, so the
    measured state is the true one.
    """

    def __init__(self, law: str, distribution: str, duration: float = 1.0) -> None:
        sc = make_scenario(biarticular, 1000.0, distribution, law, duration)
        self.scenario = sc
        self.result = biarticular.simulate(sc, progress=False)
        self.arm = sc.load_arm()
        self.muscles = sc.load_muscles(self.arm) if sc.distribution != "none" else None
        self.plant = Plant(self.arm)

    def fresh(self) -> ControlLoop:
        """A loop in its initial state (estimates, warm starts, noise generator)."""
        return ControlLoop(self.scenario, self.arm, self.muscles)

    def run(self, loop: ControlLoop | None = None) -> np.ndarray:
        """One pass over the recorded states; returns the commanded torques (N, 2)."""
        loop = self.fresh() if loop is None else loop
        qs, vs, ts, plant = self.result.q, self.result.v, self.result.t, self.plant
        out = np.empty((len(ts), 2))
        for k in range(len(ts)):
            loop.step(float(ts[k]), qs[k], vs[k], plant)
            out[k] = loop.tau_cmd
        return out

    def timed(self) -> float:
        """Seconds of one pass, the loop built beforehand (its set-up is not a step)."""
        loop = self.fresh()
        t0 = time.perf_counter()
        self.run(loop)
        return time.perf_counter() - t0

    def check(self) -> None:
        """The replay must do what the loop did: the same commanded torques."""
        tau = self.run()
        err = float(np.abs(tau - self.result.tau_cmd).max())
        if not err <= 1e-9:
            raise SystemExit(
                f"control-step replay ({self.scenario.adaptation}, {self.scenario.distribution}) "
                f"differs from simulate by {err:.3g} N m"
            )


class BaselineStepReplay:
    """The same replay for the tree before the loop had its own step object.

    That tree's ``simulate`` ran the period inline; this replays it through
    the same private calls its body made, in the same order, and is checked
    against its own run like ``StepReplay``. Only for the speed comparison.
    """

    def __init__(self, pkg, law: str, distribution: str, duration: float = 1.0) -> None:
        psim = importlib.import_module(pkg.__name__ + ".simulation")
        sc = make_scenario(pkg, 1000.0, distribution, law, duration)
        self.psim, self.scenario = psim, sc
        self.result = pkg.simulate(sc, progress=False)
        self.arm = sc.load_arm()
        self.model, self.data = self.arm.model, self.arm.model.createData()
        self.muscles = sc.load_muscles(self.arm) if sc.distribution != "none" else None
        self.ctrl = psim.make_controller(sc, self.arm)
        self.law0 = psim.make_adaptation(sc, self.arm)
        ptraj = importlib.import_module(pkg.__name__ + ".trajectory")
        self.traj = ptraj.BendStretch(amplitude=sc.amplitude, w=sc.w)
        self.dt = 1.0 / sc.control_rate

    def run(self) -> np.ndarray:
        law, ctrl, traj, muscles, dt = copy.deepcopy(self.law0), self.ctrl, self.traj, \
            self.muscles, self.dt
        dist = self.psim._Distributor(self.scenario, muscles) if muscles is not None else None
        qs, vs, ts = self.result.q, self.result.v, self.result.t
        out, no_sample, F, tau_prev = np.empty((len(ts), 2)), self.psim._NO_SAMPLE, None, None
        for k in range(len(ts)):
            q, v = qs[k], vs[k]
            R = muscles._moment_arms_one(q) if dist is not None else None
            if k > 0:
                tau_now = R.T @ F if dist is not None else tau_prev
                a = pin.aba(self.model, self.data, q, v, tau_now)
            else:
                a = tau_now = no_sample
            tau_cmd, _ = law._control_step(ctrl, dt, q, v, traj._rows(ts[k]), k > 0, q, v, a,
                                           tau_now)  # fmt: skip
            if dist is not None:
                F, _ = dist.forces(R, tau_cmd)
                tau_prev = R.T @ F
            else:
                tau_prev = tau_cmd
            out[k] = tau_cmd
        return out

    def timed(self) -> float:
        t0 = time.perf_counter()
        self.run()
        return time.perf_counter() - t0

    check = StepReplay.check


def per_call(fn, n: int, repeats: int) -> float:
    """Median over ``repeats`` of (time of fn() / n), fn doing n calls; in us."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t0) / n)
    return statistics.median(times) * 1e6


def control_steps(repeats: int, baseline=None) -> tuple[dict, dict]:
    """Median us per control step for every law x distribution, passes interleaved:
    (this tree's ``ControlLoop.step``, the baseline tree's inline period or {})."""
    keys = [(law, d) for law in LAWS for d in DISTRIBUTIONS]
    replays = {key: StepReplay(*key) for key in keys}
    old = {}
    if baseline is not None:
        old = {key: BaselineStepReplay(baseline, *key) for key in keys}
    for rp in (*replays.values(), *old.values()):
        rp.check()
    times = {key: [] for key in keys}
    times_old = {key: [] for key in old}
    for _ in range(repeats):
        for key in keys:
            n = len(replays[key].result.t)
            times[key].append(replays[key].timed() / n * 1e6)
            if key in old:
                times_old[key].append(old[key].timed() / n * 1e6)
    median = {key: statistics.median(acc) for key, acc in times.items()}
    return median, {key: statistics.median(acc) for key, acc in times_old.items()}


# ---------------------------------------------------------------- muscle mode
GOAL_MUSCLE_STEP_US = 40.0  # one muscle-mode control step, median (us)
GOAL_MUSCLE_RATIO = 2.0  # a muscle-mode run's wall time over force mode's, at most


def muscle_scenario(actuation: str, duration: float, rate: float = 1000.0):
    """The paper's motion in the recommended configuration with the static
    optimization ("activation2"), at ``rate``, in force or muscle mode."""
    return biarticular.Scenario.recommended(distribution="so", criterion="activation2",
                                            actuation=actuation, control_rate=rate,
                                            duration=duration)  # fmt: skip


class MuscleStepReplay(StepReplay):
    """``StepReplay`` of a muscle-mode run: the recorded states and the plant's
    recorded activations, through ``ControlLoop.step`` (the controller, the
    adaptation, the bounded static optimization, the excitation inverse, and
    the plant muscles' forces at the state for the record)."""

    def __init__(self, duration: float = 1.0) -> None:
        from biarticular.muscle_plant import PlantMuscles

        sc = muscle_scenario("muscle", duration)
        self.scenario = sc
        self.result = biarticular.simulate(sc, progress=False)
        self.arm = sc.load_arm()
        self.muscles = sc.load_muscles(self.arm)
        self.plant = Plant(self.arm)
        self._plant_muscles = lambda: PlantMuscles(sc.load_plant_muscles(self.arm, self.muscles))

    def fresh(self) -> ControlLoop:
        return ControlLoop(self.scenario, self.arm, self.muscles, self._plant_muscles())

    def run(self, loop: ControlLoop | None = None) -> np.ndarray:
        loop = self.fresh() if loop is None else loop
        r, plant, pm = self.result, self.plant, loop.plant_muscles
        out = np.empty((len(r.t), 2))
        for k in range(len(r.t)):
            if k > 0:  # the plant's activations at t_k, as the run had them
                pm.activations = r.activations[k]
            loop.step(float(r.t[k]), r.q[k], r.v[k], plant)
            out[k] = loop.tau_cmd
        return out


def muscle_mode(repeats: int, duration: float) -> tuple[list[list[str]], dict]:
    """Muscle mode's rows: one control step (us) and whole runs, force vs muscle
    mode of the same scenario, interleaved in this process."""
    replay = MuscleStepReplay()
    replay.check()
    force_replay = StepReplay.__new__(StepReplay)
    sc_force = muscle_scenario("force", 1.0)
    force_replay.scenario, force_replay.result = sc_force, biarticular.simulate(sc_force,
                                                                               progress=False)
    force_replay.arm = sc_force.load_arm()
    force_replay.muscles = sc_force.load_muscles(force_replay.arm)
    force_replay.plant = Plant(force_replay.arm)
    force_replay.check()
    n = len(replay.result.t)
    step = {"muscle": [], "force": []}
    for _ in range(3 * repeats):
        step["muscle"].append(replay.timed() / n * 1e6)
        step["force"].append(force_replay.timed() / n * 1e6)
    step = {k: statistics.median(v) for k, v in step.items()}
    walls = {"force": [], "muscle": []}
    results = {}
    for act in walls:  # warm-up
        time_run(biarticular, muscle_scenario(act, 0.05))
    for _ in range(repeats):
        for act in walls:
            wall, results[act] = time_run(biarticular, muscle_scenario(act, duration))
            walls[act].append(wall)
    wall = {k: statistics.median(v) for k, v in walls.items()}
    rows = []
    for act in ("force", "muscle"):
        s = results[act].summary(settle=1.0 if duration > 1.0 else None)
        rows.append([act, f"{step[act]:.0f}", f"{wall[act]:.2f}",
                     f"{s['max_tracking_error']:.2e}", str(s["infeasible_steps"]),
                     f"{s.get('peak_excitation', float('nan')):.3f}" if act == "muscle" else "",
                     f"{s['saturated_excitation_share']:.2%}" if act == "muscle" else "",
                     f"{s['max_torque_gap']:.3g}" if act == "muscle" else ""])  # fmt: skip
    verdicts = {
        "step_us": step["muscle"], "ratio": wall["muscle"] / wall["force"],
    }
    return rows, verdicts


# ---------------------------------------------------------------- whole runs
def whole_runs(baseline, rate: float, duration: float, repeats: int) -> list[dict]:
    """One dict per configuration: medians (s) now and before, and the run's summary."""
    rows = []
    for law in LAWS:
        for dist in DISTRIBUTIONS:
            now = make_scenario(biarticular, rate, dist, law, duration)
            old = make_scenario(baseline, rate, dist, law, duration) if baseline else None
            # warm-up: imports, the first OSQP set-up, caches
            time_run(biarticular, now.replace(duration=0.05))
            if old is not None:
                time_run(baseline, make_scenario(baseline, rate, dist, law, 0.05))
            t_now, t_old, result = [], [], None
            for _ in range(repeats):
                wall, result = time_run(biarticular, now)
                t_now.append(wall)
                if old is not None:
                    t_old.append(time_run(baseline, old)[0])
            # the goal is about the error after the first second (None: the default window)
            summary = result.summary(settle=1.0 if duration > 1.0 else None)
            row = {
                "rate": rate, "law": law, "distribution": dist, "duration": duration,
                "steps": round(duration * rate), "now": statistics.median(t_now),
                "before": statistics.median(t_old) if t_old else None,
                "error": summary["max_tracking_error"],
                "infeasible": summary["infeasible_steps"],
            }  # fmt: skip
            rows.append(row)
            print(f"  {rate / 1000:g} kHz {law:>5} {dist:>4}: {row['now']:.2f} s"
                  + (f" (before {row['before']:.2f} s)" if row["before"] else "")
                  + f", error {row['error']:.2e} rad", file=sys.stderr)  # fmt: skip
    return rows


def whole_run_table(rows: list[dict], step_us: dict) -> tuple[list[str], list[list[str]]]:
    with_before = any(r["before"] is not None for r in rows)
    header = ["rate", "adaptation", "distribution", f"wall s ({rows[0]['duration']:g} s run)",
              "us per step",
              "of which control step", "max error after 1 s (rad)"]  # fmt: skip
    if with_before:
        header += ["before: wall s", "speed-up"]
    out = []
    for r in rows:
        row = [f"{r['rate'] / 1000:g} kHz", LAW_LABEL[r["law"]], r["distribution"],
               f"{r['now']:.2f}", f"{r['now'] / r['steps'] * 1e6:.0f}",
               f"{step_us[(r['law'], r['distribution'])]:.0f}" if r["rate"] == 1000.0 else "",
               f"{r['error']:.2e}"]  # fmt: skip
        if with_before:
            row += [f"{r['before']:.2f}", f"{r['before'] / r['now']:.2f}"] if r["before"] else [
                "", ""]  # fmt: skip
        out.append(row)
    return header, out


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
            q, v, smp = rec.q[k], rec.v[k], rec.samples[k]
            des = traj.sample_rows(rec.t[k])
            law.control_step(ctrl, rec.dt, q, v, des, True, (smp.q, smp.v, smp.a, smp.tau))

    return run


def daqp_direct(rec: Recording):
    """The same QP handed straight to daqp's compiled active-set solver.

    Six simple bounds 0 <= F <= F_max and the two equality rows R^T F = tau
    (daqp's sense 5), the cost of ``QPDistributor``. None if daqp is missing.
    The forces are checked against the QP distributor's (1e-6 N).
    """
    try:
        import ctypes

        import daqp
    except ImportError:
        return None
    d = biarticular.QPDistributor(rec.muscles.f_max, names=rec.muscles.names)
    n = d.n
    H = np.diag(d.weights)
    f = np.zeros(n)
    upper, lower = np.empty(n + 2), np.empty(n + 2)
    upper[:n], lower[:n] = d.f_max, 0.0
    sense = np.zeros(n + 2, dtype=ctypes.c_int)
    sense[n:] = 5  # equality rows
    worst = 0.0
    for R, tau, F in zip(rec.R[::50], rec.tau_cmd[::50], rec.forces[::50], strict=True):
        upper[n:] = lower[n:] = tau
        x, _, flag, _ = daqp.solve(H, f, np.ascontiguousarray(R.T), upper, lower, sense)
        worst = max(worst, float(np.abs(np.asarray(x) - F).max()) if flag > 0 else np.inf)
    if not worst < 1e-6:
        print(f"note: daqp's forces differ from the QP distributor's by {worst:.3g} N; "
              "its row is left out", file=sys.stderr)  # fmt: skip
        return None

    def run():
        for R, tau in zip(rec.R, rec.tau_cmd, strict=True):
            upper[n:] = lower[n:] = tau
            daqp.solve(H, f, np.ascontiguousarray(R.T), upper, lower, sense)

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
        # other processes hits all of them alike.
        fns = [fast] + [fn for fn in (public, base_fn) if fn is not None]
        times = [[] for _ in fns]
        for _ in range(repeats):
            for fn, acc in zip(fns, times, strict=True):
                acc.append(per_call(fn, calls, 1))
        meds = iter(statistics.median(acc) for acc in times)
        f = next(meds)
        p = next(meds) if public is not None else None
        b = next(meds) if base_fn is not None else None
        row = [name, f"{f:.1f}", f"{p:.1f}" if p else "-", f"{p / f:.2f}" if p else "-"]
        if baseline:
            row += [f"{b:.1f}", f"{b / f:.2f}"] if b else ["-", "-"]
        rows.append(row)
        print("  " + " | ".join(row), file=sys.stderr)

    for law in ("base", "paper"):
        add(f"controller + adaptation ({law})", control_fast(now[law]), control_public(now[law]),
            control_public(old[law]) if old else None)  # fmt: skip

    r, o = now["base"], old.get("base")
    add("moment arms R(q)",
        lambda: [r.muscles.moment_arms_unchecked(q) for q in r.q],
        lambda: [r.muscles.moment_arms(q) for q in r.q],
        (lambda: [o.muscles.moment_arms(q) for q in o.q]) if o else None)  # fmt: skip

    def qp_loop(pkg_rec, fast: bool, solver: str = "osqp"):
        def run():
            d = pkg_rec.pkg.QPDistributor(pkg_rec.muscles.f_max, names=pkg_rec.muscles.names,
                                          solver=solver)  # fmt: skip
            solve = d.forces_unchecked if fast else d.solve
            for R, tau in zip(pkg_rec.R, pkg_rec.tau_cmd, strict=True):
                solve(R, tau)

        return run

    def pinv_loop(pkg_rec, fast: bool):
        def run():
            d = pkg_rec.pkg.PseudoInverseDistributor()
            solve = d.forces_unchecked if fast else d.solve
            for R, tau in zip(pkg_rec.R, pkg_rec.tau_cmd, strict=True):
                solve(R, tau)

        return run

    # The loop's solver is the scenario's: the exact dual Newton now, OSQP before.
    add("distribution qp, newton (the loop's default; before: OSQP)", qp_loop(r, True, "newton"),
        qp_loop(r, False, "newton"), qp_loop(o, False) if o else None)  # fmt: skip
    add("distribution qp, OSQP", qp_loop(r, True), qp_loop(r, False), None)

    def osqp_call():
        # The compiled OSQP object alone: data update + solve, what any Python
        # wrapper around this solver must pay at least.
        d = biarticular.QPDistributor(r.muscles.f_max, names=r.muscles.names)
        P, A = osqp_backend.osqp_matrices(d.weights / d.weights.max(), r.R[0])
        n = d.n
        ax, lb, ub = A.data.copy(), np.zeros(n + 2), np.r_[0.0, 0.0, d.f_max]
        handle = osqp_backend.OSQPHandle(P, np.zeros(n), A, lb, ub, d.OSQP_DEFAULTS)
        for R, tau in zip(r.R, r.tau_cmd, strict=True):
            ax.reshape(n, 3)[:, :2] = R
            handle.update(Ax=ax)
            lb[:2] = ub[:2] = tau
            handle.update(l=lb, u=ub)
            handle.solve()

    add("  of which OSQP update + solve", osqp_call, None, None)
    add("distribution qp, daqp via qpsolvers", qp_loop(r, True, "daqp"), None, None)
    daqp_fn = daqp_direct(r)
    if daqp_fn is not None:
        add("  daqp.solve called directly", daqp_fn, None, None)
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
            rk4_step(r.model, r.data, q, v, r.dt, tau)

    add("plant RK4 (1 substep)", rk4_fast, rk4_public(r), rk4_public(o) if o else None)

    def activations(pkg_rec):
        def run():  # the baseline tree's own post-processing (private there)
            pkg_rec.sim._activations(pkg_rec.muscles, pkg_rec.q, pkg_rec.v, pkg_rec.forces)

        return run

    def act_batched():
        L, R = r.muscles.lengths_and_moment_arms(r.q)
        V = -np.einsum("...mj,...j->...m", R, r.v)
        biarticular.hill.activation_or_nan(r.forces, L, V, r.muscles)

    def act_public():
        hill = biarticular.hill
        L, V = r.muscles.lengths(r.q), r.muscles.velocities(r.q, r.v)
        hill.activation_from_force(r.forces, L, V, r.muscles)

    add("activations after the run (per sample)", act_batched, act_public,
        activations(o) if o else None)  # fmt: skip
    return rows


# --------------------------------------------------------------------- goals
def goals(step_us: dict, runs_1k: list[dict], runs_10k: list[dict]) -> list[list[str]]:
    def find(rows, law, dist):
        return next(r for r in rows if r["law"] == law and r["distribution"] == dist)

    def verdict(ok: bool) -> str:
        return "PASS" if ok else "MISS"

    out = []
    for law in LAWS:
        us = step_us[(law, "qp")]
        out.append([f"control step, QP, {LAW_LABEL[law]}", f"{us:.0f} us",
                    f"<= {GOAL_STEP_US:g} us", verdict(us <= GOAL_STEP_US)])  # fmt: skip
    us = step_us[("base", "qp-osqp")]
    out.append([f"(for comparison) control step, QP through OSQP, {LAW_LABEL['base']}",
                f"{us:.0f} us", f"<= {GOAL_STEP_US:g} us",
                verdict(us <= GOAL_STEP_US) + " (not the default)"])  # fmt: skip
    r = find(runs_1k, "base", "qp")
    wall = r["now"] * 10.0 / r["duration"]  # the goal is for 10 s simulated
    scaled = "" if r["duration"] == 10.0 else f", scaled from a {r['duration']:g} s run"
    out.append([f"default scenario (QP, base), 10 s at 1 kHz{scaled}", f"{wall:.2f} s",
                f"< {GOAL_RUN_S:g} s", verdict(wall < GOAL_RUN_S)])  # fmt: skip
    for dist in DISTRIBUTIONS:
        r = find(runs_10k, "base", dist)
        name = f"10 kHz, base law, sat, {dist}: max error after 1 s ({r['duration']:g} s run)"
        ok = verdict(r["error"] <= GOAL_ERROR) if r["duration"] > 1.0 else "n/a (run <= 1 s)"
        out.append([name, f"{r['error']:.2e} rad", f"<= {GOAL_ERROR:g} rad", ok])
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-rev", default=BASELINE_REV,
                    help="git revision of the baseline, or 'none'")  # fmt: skip
    ap.add_argument("--step-baseline-rev", default=STEP_BASELINE_REV,
                    help="git revision the control step is compared with, or 'none'")
    ap.add_argument("--repeats", type=int, default=3, help="whole runs at 1 kHz (median)")
    ap.add_argument("--repeats-10k", type=int, default=1, help="whole runs at 10 kHz (median)")
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s of a whole run")
    ap.add_argument("--duration-10k", type=float, default=None,
                    help="simulated s at 10 kHz (default: --duration)")  # fmt: skip
    ap.add_argument("--quick", action="store_true",
                    help="2 s runs at 1 kHz and 1.3 s at 10 kHz, 2 repeats (not the goals' 10 s)")
    ap.add_argument("--no-stages", action="store_true", help="skip the stage table")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats, args.duration, args.duration_10k = 2, 2.0, 1.3
    d10k = args.duration_10k if args.duration_10k is not None else args.duration
    baseline = None if args.baseline_rev == "none" else load_baseline(args.baseline_rev)
    label = f"baseline {args.baseline_rev}" if baseline else ""
    step_repeats = max(3 * args.repeats, 9)

    print(f"# benchmarks.control_loop, tree {revision()}"
          + (f", {label}" if baseline else ", no baseline") + f"; {load()} at the start")
    print("control steps ...", file=sys.stderr)
    step_base = None
    if args.step_baseline_rev != "none":
        step_base = load_baseline(args.step_baseline_rev, "biarticular_step_baseline")
    step_us, step_before = control_steps(step_repeats, step_base)
    print(f"\n### One control step (us, median of {step_repeats} passes over the 1001 states "
          "of a 1 s, 1 kHz run" + (f"; in brackets the tree {args.step_baseline_rev}, "
          "same process, interleaved" if step_before else "") + ")\n")  # fmt: skip

    def cell(key) -> str:
        before = f" ({step_before[key]:.0f})" if key in step_before else ""
        return f"{step_us[key]:.0f}{before}"

    rows = [[LAW_LABEL[law]] + [cell((law, d)) for d in DISTRIBUTIONS] for law in LAWS]
    print(markdown(["adaptation", *(f"distribution {d}" for d in DISTRIBUTIONS)], rows))
    if step_before:
        ratio = statistics.median(step_before[k] / step_us[k] for k in step_before)
        print(f"\nmedian over the configurations of (before / now): {ratio:.2f} "
              "(>= 1: the step object is no slower)")  # fmt: skip

    print("whole runs at 1 kHz ...", file=sys.stderr)
    runs_1k = whole_runs(baseline, 1000.0, args.duration, args.repeats)
    print("whole runs at 10 kHz ...", file=sys.stderr)
    runs_10k = whole_runs(None, 10000.0, d10k, args.repeats_10k)
    header, rows = whole_run_table(runs_1k, step_us)
    _, rows_10k = whole_run_table(runs_10k, step_us)
    if len(header) > len(rows_10k[0]):  # no baseline at 10 kHz (per-step cost as at 1 kHz)
        rows_10k = [row + ["", ""] for row in rows_10k]
    print(f"\n### Whole runs ({args.duration:g} s at 1 kHz, median of {args.repeats}; "
          f"{d10k:g} s at 10 kHz, median of {args.repeats_10k}; 'before' at 1 kHz only)\n")
    print(markdown(header, rows + rows_10k))

    print("\n### Goals\n")
    print(markdown(["goal", "measured", "target", ""], goals(step_us, runs_1k, runs_10k)))

    print("muscle mode ...", file=sys.stderr)
    rows, v = muscle_mode(args.repeats, args.duration)
    print(f"\n### Muscle mode (the paper's motion, recommended configuration at 1 kHz with "
          f"distribution so, activation2; {args.duration:g} s runs, median of {args.repeats}, "
          "force and muscle mode interleaved)\n")
    print(markdown(["actuation", "control step (us)", "wall s", "max error after 1 s (rad)",
                    "infeasible steps", "peak excitation", "saturated excitations",
                    "max torque gap (N m)"], rows))  # fmt: skip
    print()
    print(markdown(["goal", "measured", "target", ""], [
        ["muscle-mode control step (median)", f"{v['step_us']:.0f} us",
         f"<= {GOAL_MUSCLE_STEP_US:g} us",
         "PASS" if v["step_us"] <= GOAL_MUSCLE_STEP_US else "MISS"],
        ["muscle-mode run / force-mode run (wall)", f"{v['ratio']:.2f}",
         f"<= {GOAL_MUSCLE_RATIO:g}", "PASS" if v["ratio"] <= GOAL_MUSCLE_RATIO else "MISS"],
    ]))  # fmt: skip

    if not args.no_stages:
        print("stages ...", file=sys.stderr)
        rows = stages(baseline, step_repeats)
        header = ["stage (us per control step)", "fast path", "public path", "ratio"]
        if baseline:
            header += [label, "speed-up"]
        print("\n### Stages, timed on the states of a 1 s run at 1 kHz (QP, base law)\n")
        print(markdown(header, rows))
    print(f"\n{load()} at the end (other processes share the {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
