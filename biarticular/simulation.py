"""The closed loop: trajectory -> controller -> muscles -> Pinocchio plant.

Plant (``biarticular.plant``): Pinocchio's forward dynamics (ABA) of the URDF
arm, integrated with a fixed-step RK4 (``substeps`` steps per control period).
The muscle forces F are held constant over a control period (zero-order hold)
and the moment arms are sampled at the control instant, so the joint torque
tau = R(q_k)^T F_k is held too. (Re-evaluating R at each RK4 stage would change
tau by O(dt |q'| |dR/dq|); holding it keeps the plant's input piecewise
constant, the assumption of the discrete-stability bound on phi, and costs one
moment-arm evaluation a period.) With ``distribution="none"`` the commanded
torque is applied directly (ideal joint actuators).

Per control period k at t_k = k dt (dt = 1 / control_rate), ``simulate``:

1. applies the events due: a payload change (a point mass at the hand, added
   to the forearm's Pinocchio inertia of the *plant* only) and muscle failures;
2. runs one ``ControlLoop.step`` (``biarticular.loop``): measurement, the
   prediction sample, eq. (9)-(11), the adaptation step, the distribution;
3. records the sample and checks for divergence (a state that leaves a sane
   range raises ``SimulationDiverged``; joint-limit violations are recorded,
   the plant has no joint stops);
4. integrates the plant over dt.

Nothing computed is lost: a divergence or a Ctrl-C ends the run with a
``Result`` of the samples recorded so far (``status`` "diverged" or
"interrupted"), carried by the exception (``SimulationDiverged.result``,
``SimulationInterrupted.result``). The record's size is checked before the
run starts, and a long run logs its progress when stderr is not a terminal.
"""

from __future__ import annotations

import array
import contextlib
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

from ._files import file_sha256
from ._validation import format_bytes
from ._validation import memory_limit as memory_limit_of
from .errors import SimulationDiverged, SimulationInterrupted
from .loop import ControlLoop, make_adaptation, make_controller
from .muscle_plant import PlantMuscles
from .plant import Plant, params_with_payload, plant_with_payload, point_mass_inertia, rk4_step
from .result import RESULT_FORMAT_VERSION, Result
from .scenario import Scenario
from .scenario_fields import at_least_one_period

#: A run is declared diverged when a joint speed exceeds this (rad/s) ...
MAX_SPEED = 100.0
#: ... a joint angle leaves +-this (rad) ...
MAX_ANGLE = 4.0 * math.pi
#: ... or an estimate exceeds this in absolute value.
MAX_ESTIMATE = 1e6

#: The joint-vector records of a sample, in the order ``simulate`` stores them.
JOINT_RECORDS = ("q", "v", "q_des", "v_des", "s", "tau_cmd", "tau")
#: The per-muscle records of muscle mode (``ControlLoop`` attributes, ``Result`` fields).
MUSCLE_RECORDS = ("excitations", "desired_activations", "fiber_lengths", "fiber_velocities",
                  "saturated")


def simulate(
    scenario: Scenario, *, progress: bool = True, memory_limit: float | None = None
) -> Result:
    """Run ``scenario`` and return its ``Result``.

    Args:
        scenario: every knob of the run (``biarticular.Scenario``).
        progress: show a tqdm progress bar when stderr is a terminal, and
            otherwise log a line to stderr at most once a second (from the
            first second on: a short run prints nothing).
        memory_limit: the most the record may take, bytes; None for
            ``_validation.MEMORY_LIMIT`` (4 GiB). The record's size
            (``record_bytes``: about 0.5 kB a sample) is checked before
            anything runs.

    Returns:
        the ``Result``, ``status == "ok"``.

    Raises:
        SimulationDiverged: the state or the estimates left a sane range
            (|q'| > 100 rad/s, |q| > 4 pi, |estimate| > 1e6, non-finite);
            the message names the time and the quantity, ``.state`` holds
            the last values and ``.result`` the samples up to and including
            that one (``status == "diverged"``).
        SimulationInterrupted: Ctrl-C (a ``KeyboardInterrupt``); ``.result``
            holds the samples completed before it (``status ==
            "interrupted"``), None if it came before the first one.
        ValueError / ModelError: an unusable scenario (unknown muscle, a
            field set to a bad value after construction, a pseudo-inverse
            distribution at a posture where R is singular, a run shorter
            than one control period, a record over ``memory_limit``, ...).
        TypeError: ``scenario`` is not a ``Scenario`` (None, a path, a dict),
            ``progress`` not a bool.
    """
    if not isinstance(scenario, Scenario):
        hint = ""
        if isinstance(scenario, (str, os.PathLike)):
            hint = " (read a file with Scenario.load(path))"
        raise TypeError(f"scenario must be a biarticular.Scenario, got {scenario!r}{hint}")
    if not isinstance(progress, (bool, np.bool_)):
        raise TypeError(f"progress must be True or False (a bool), got {progress!r}")
    limit = memory_limit_of(memory_limit)
    # A Scenario is mutable: fields set after construction were never checked.
    scenario.validate()
    at_least_one_period(scenario.duration, scenario.control_rate)
    n = round(scenario.duration * scenario.control_rate) + 1
    n_est = 10 if scenario.adaptation == "paper" else 5
    size = record_bytes(n, n_est)
    if size > limit:
        raise ValueError(
            f"Scenario.duration x control_rate = {scenario.duration:g} s x "
            f"{scenario.control_rate:g} Hz is {n} samples, a record of about "
            f"{format_bytes(size)}, over the memory limit of {format_bytes(limit)}: shorten "
            "the run, lower the control rate, or raise simulate(..., memory_limit=...)"
        )
    with _ctrl_c_kept() as ctrl_c:
        return _run(scenario, n, size, progress, ctrl_c)


def _run(scenario: Scenario, n: int, size: float, progress: bool, ctrl_c: _CtrlC) -> Result:
    """``simulate`` once the scenario and its size are checked; ``ctrl_c`` is
    true once Ctrl-C was pressed (``_ctrl_c_kept``)."""
    arm, muscles, plant_muscles, loop = _build(scenario, ctrl_c)
    sources = {"arm": _source(arm.urdf_path)}
    if muscles is not None:
        sources["muscles"] = _source(muscles.source)
    if isinstance(scenario.plant_muscles, str):
        sources["plant_muscles"] = _source(scenario.plant_muscles)
    plant = Plant(arm)
    dt = loop.dt
    h = dt / scenario.substeps
    law = loop.law
    payload_events = list(scenario.payload)
    failure_events = sorted((t, name) for name, t in scenario.muscle_failures.items())
    rec = _Recorder(n, loop, arm, plant.params)

    q = np.array(scenario.q0, dtype=float) if scenario.q0 is not None else loop.trajectory.offset
    q, v = q.copy(), np.zeros(2)
    bar = _progress_bar(n, progress, scenario, size)
    # bar updates: often enough for a once-a-second log line, rarely enough to cost nothing
    step_report = max(1, min(n // 200, 1000))
    done = 0  # samples recorded completely: what an interrupt keeps
    stop = None  # (status, message, exception) of a run that ended early
    t = 0.0
    try:
        for k in range(n):
            if ctrl_c:  # pressed: stop between two steps (see _ctrl_c_kept)
                raise KeyboardInterrupt
            t = k * dt
            # events, applied from the first sample at or after their time
            while payload_events and payload_events[0][0] <= t + 1e-12:
                plant.set_payload(payload_events.pop(0)[1])
                rec.plant_segments.append((k, plant.params))
            while failure_events and failure_events[0][0] <= t + 1e-12:
                loop.fail(failure_events.pop(0)[1])

            tau = loop.step(t, q, v, plant)
            rec.record(k, q, v, tau, loop)
            done = k + 1
            check_divergence(t, q, v, law.estimate, loop.tau_cmd, law.labels)
            if k == n - 1:
                break
            if plant_muscles is None:
                q, v = plant.step(q, v, tau, h, scenario.substeps)
            else:  # (q, q', a) in the same RK4 steps, the excitations held
                q, v = plant_muscles.advance(plant, q, v, loop.excitations, h, scenario.substeps)
            if k % step_report == 0:
                bar.update(step_report)
    except KeyboardInterrupt as exc:
        stop = (
            "interrupted",
            f"interrupted (Ctrl-C) at t = {t:.6g} s: {done} of {n} samples kept",
            exc,
        )
    except SimulationDiverged as exc:
        stop = ("diverged", str(exc), exc)
    finally:
        bar.close()
    return _finish(scenario, loop, muscles, rec, done, dt, stop, ctrl_c, t, sources)


def _build(scenario: Scenario, ctrl_c: _CtrlC):
    """(arm, muscles or None, plant muscles or None, ``ControlLoop``) of ``scenario``;
    a Ctrl-C while loading (and compiling) them is ``SimulationInterrupted`` with no result."""
    try:
        arm = scenario.load_arm()
        muscles = scenario.load_muscles(arm) if scenario.distribution != "none" else None
        plant_muscles = None
        if scenario.actuation == "muscle":  # the plant's own muscles (docs/control.md)
            plant_muscles = PlantMuscles(scenario.load_plant_muscles(arm, muscles))
        loop = ControlLoop(scenario, arm, muscles, plant_muscles)
        if ctrl_c:
            raise KeyboardInterrupt
    except KeyboardInterrupt as exc:
        raise SimulationInterrupted(
            "simulate: interrupted (Ctrl-C) before the first sample", result=None
        ) from exc
    return arm, muscles, plant_muscles, loop


def _finish(scenario, loop, muscles, rec, done: int, dt: float, stop, ctrl_c, t: float,
            sources) -> Result:  # fmt: skip
    """The run's ``Result`` from its record, or the exception that ended it, raised
    with the result of the samples kept (``SimulationDiverged``, ``SimulationInterrupted``)."""
    status = "ok" if stop is None else stop[0]
    message = "" if stop is None else stop[1]
    if stop is None and ctrl_c:  # pressed during the last step: the record is whole
        status, message = "interrupted", f"interrupted (Ctrl-C) at the end, t = {t:.6g} s"
        stop = (status, message, KeyboardInterrupt())
    result = _result(scenario, loop, muscles, rec, done, dt, status, message, sources)
    if stop is None and ctrl_c:  # pressed while the record was finished
        result.status, result.message = "interrupted", "interrupted (Ctrl-C) at the end"
        stop = (result.status, result.message, KeyboardInterrupt())
    if stop is None:
        return result
    if stop[0] == "diverged":
        error = stop[2]
        error.result = result
        raise error
    raise SimulationInterrupted(f"simulate: {stop[1]}", result=result) from stop[2]


class _CtrlC:
    """Ctrl-C during a run: true once pressed (``pressed`` lists the presses)."""

    def __init__(self) -> None:
        self.pressed: list[int] = []

    def __bool__(self) -> bool:
        return bool(self.pressed)


@contextlib.contextmanager
def _ctrl_c_kept():
    """Take Ctrl-C at safe points only; yields a ``_CtrlC``, true once pressed.

    A ``KeyboardInterrupt`` raised at an arbitrary moment goes wrong inside
    numba and Pinocchio: in a C callback (numba loading its compiled kernels
    calls back into Python through ctypes) it is printed as "Exception
    ignored" and dropped, and the run goes on; while a compiled kernel
    returns it becomes a ``SystemError``; in the middle of loading a kernel
    it can leave LLVM's state broken, and the process crashes at exit. So
    SIGINT only records itself, and ``simulate`` raises ``KeyboardInterrupt``
    itself at the safe points: after loading the model, between two steps of
    the loop, after finishing the record. A second Ctrl-C raises at once (for
    a user who will not wait for a first compilation). Only in the main
    thread with Python's own SIGINT handler in place; otherwise nothing
    changes.
    """
    state = _CtrlC()
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        yield state
        return

    def on_sigint(signum, frame):
        state.pressed.append(signum)
        if len(state.pressed) > 1:
            raise KeyboardInterrupt

    signal.signal(signal.SIGINT, on_sigint)
    try:
        yield state
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)


class _Recorder:
    """What the loop records, sample by sample, for ``_result``.

    The joint-vector records are 14 raw doubles a sample in ``joint_rows``
    (made arrays after the run: cheaper than seven (2,) row assignments per
    step, and compact); the muscle records are preallocated (N, n) arrays in
    ``out`` (zeros without muscles: the result file's layout);
    ``plant_segments`` lists (first sample, true ``ArmParams``) per payload.
    """

    def __init__(self, n: int, loop, arm, params) -> None:
        # forces and activations are (N, 6) zeros without muscles (the result file's layout)
        n_m = loop.n_muscles or 6
        self.out = {"forces": np.zeros((n, n_m)),
                    "estimates": np.empty((n, loop.law.estimate.shape[0]))}  # fmt: skip
        # the static optimization's own activations, recorded per step; the other
        # distributions' are the Hill inverse of their forces, computed after the run
        if loop.optimizing:
            self.out["activations"] = np.zeros((n, n_m))
        self.muscle_mode = loop.plant_muscles is not None
        if self.muscle_mode:
            for name in MUSCLE_RECORDS:
                self.out[name] = np.zeros((n, n_m), dtype=bool if name == "saturated" else float)
        self.joint_rows = array.array("d")
        self.infeasible = np.zeros(n, dtype=bool)
        self.limit_violation = np.zeros(n, dtype=bool)
        self.plant_segments = [(0, params)]
        self._limits = (*arm.q_min.tolist(), *arm.q_max.tolist())

    def record(self, k: int, q, v, tau, loop) -> None:
        """Sample k: the state q, v (2,), the applied torque tau (2,) and what
        ``loop``'s last step left in its attributes."""
        des, s, tau_cmd = loop.desired, loop.s, loop.tau_cmd
        q1, q2 = q.tolist()
        self.joint_rows.extend((
            q1, q2, *v.tolist(), *des[0].tolist(), *des[1].tolist(), *s.tolist(),
            *tau_cmd.tolist(), *tau.tolist(),
        ))  # fmt: skip
        out = self.out
        out["estimates"][k] = loop.estimate_used
        if loop.muscles is not None:
            out["forces"][k] = loop.forces
            self.infeasible[k] = loop.infeasible
            if loop.optimizing:
                out["activations"][k] = loop.activations
            if self.muscle_mode:
                for name in MUSCLE_RECORDS:
                    out[name][k] = getattr(loop, name)
        qmin1, qmin2, qmax1, qmax2 = self._limits
        self.limit_violation[k] = q1 < qmin1 or q2 < qmin2 or q1 > qmax1 or q2 > qmax2


def _result(scenario, loop, muscles, rec: _Recorder, m: int, dt, status, message, sources):
    """The ``Result`` of the first ``m`` recorded samples (None if m == 0).

    The true values and the activations are computed after the run, on the
    finite rows only (a diverged run's last row may be NaN), NaN elsewhere.
    """
    if m == 0:
        return None
    law = loop.law
    n_m = rec.out["forces"].shape[1]
    rows = np.frombuffer(rec.joint_rows, dtype=float)[: m * 2 * len(JOINT_RECORDS)]
    rows = rows.reshape(m, len(JOINT_RECORDS), 2)
    out = {"forces": rec.out["forces"][:m], "estimates": rec.out["estimates"][:m]}
    for name in MUSCLE_RECORDS:
        if name in rec.out:
            out[name] = rec.out[name][:m]
    if m < rec.out["forces"].shape[0]:  # a partial record: compact copies
        out = {k: v.copy() for k, v in out.items()}
    for i, name in enumerate(JOINT_RECORDS):
        out[name] = rows[:, i].copy()
    finite = np.all(np.isfinite(out["q"]), axis=1) & np.all(np.isfinite(out["v"]), axis=1)
    everywhere = bool(finite.all())
    segments = [(k0, p) for k0, p in rec.plant_segments if k0 < m]
    if everywhere:
        out["true_values"] = _true_values(law, segments, out["q"], out["v"])
    else:
        out["true_values"] = np.full((m, law.estimate.shape[0]), math.nan)
        good = np.flatnonzero(finite)
        if good.size:  # the rows before the divergence, in payload segments of their own
            first = int(good[-1]) + 1
            out["true_values"][:first] = _true_values(
                law, segments, out["q"][:first], out["v"][:first]
            )
    activations = np.zeros((m, n_m))
    if loop.optimizing:  # the optimizer's own, recorded per step
        activations = rec.out["activations"][:m].copy()
    elif muscles is not None:
        activations = np.full((m, n_m), math.nan)
        ok = slice(None) if everywhere else finite
        activations[ok] = _activations(muscles, out["q"][ok], out["v"][ok], out["forces"][ok])
    phi = loop.controller.phi
    return Result(
        t=np.arange(m) * dt,
        activations=activations,
        infeasible=rec.infeasible[:m].copy(),
        limit_violation=rec.limit_violation[:m].copy(),
        labels=tuple(law.labels),
        muscle_names=tuple(muscles.names) if muscles is not None else (),
        phi=np.asarray(phi if phi is not None else np.full(2, math.nan), dtype=float),
        scenario=scenario,
        status=status,
        message=message,
        sources=sources,
        **out,
    )


def record_bytes(n: int, n_estimates: int) -> float:
    """Bytes a run of ``n`` samples holds at its peak, about (n_estimates = 5 or 10).

    Per sample: t (8), the joint rows as recorded and as arrays (2 x 112),
    forces and activations (2 x 48), estimates and true values
    (2 x 8 n_estimates), two flags (2), and about 112 for the temporaries of
    ``summary`` and ``save``; the activations are computed in blocks, so
    their work arrays do not grow with n.
    """
    return float(n) * (8 + 2 * 112 + 2 * 48 + 16 * n_estimates + 2 + 112)


def _source(path) -> dict:
    """{"path": absolute path, "sha256": hex digest} of a file a run used."""
    path = os.path.abspath(path)
    return {"path": path, "sha256": file_sha256(Path(path))}


def _true_values(law, plant_segments, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(N, k) what the estimates estimate, for the true (loaded) arm: one batched
    call per payload segment instead of one per step (the paper's P depends on q, q')."""
    n = q.shape[0]
    values = np.empty((n, law.estimate.shape[0]))
    bounds = [k0 for k0, _ in plant_segments[1:]] + [n]
    for (k0, p_seg), k1 in zip(plant_segments, bounds, strict=True):
        if k1 > k0:
            values[k0:k1] = law.true_values(p_seg, q[k0:k1], v[k0:k1])
    return values


def check_divergence(t: float, q, v, estimate, tau, labels) -> None:
    """Raise ``SimulationDiverged`` if the state (2,), the estimates or the torque
    (2,) left a sane range (the module's MAX_* constants), naming what and when."""
    worst = max(
        abs(v[0]), abs(v[1]), abs(q[0]) / MAX_ANGLE * MAX_SPEED, abs(q[1]) / MAX_ANGLE * MAX_SPEED
    )
    est = estimate.tolist()
    if (
        worst < MAX_SPEED
        and max(map(abs, est)) < MAX_ESTIMATE
        and math.isfinite(sum(est))  # a NaN anywhere (max may skip it)
        and math.isfinite(tau[0] + tau[1])
    ):
        return  # the common case, cheaply (NaN fails every comparison above)
    problem = _divergence(q, v, estimate, tau, labels)
    if problem is not None:
        raise SimulationDiverged(
            f"simulation diverged at t = {t:.6g} s: {problem}",
            time=t,
            state={
                "q": q.copy(),
                "v": v.copy(),
                "estimate": np.array(estimate),
                "tau_cmd": np.array(tau),
            },
        )


def _divergence(q, v, estimate, tau, labels) -> str | None:
    """What left its range, in words (None: nothing)."""
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        return "the joint state is not finite"
    if np.any(np.abs(v) > MAX_SPEED):
        j = int(np.argmax(np.abs(v)))
        return f"joint {j + 1} speed {v[j]:.4g} rad/s exceeds {MAX_SPEED:g} rad/s"
    if np.any(np.abs(q) > MAX_ANGLE):
        j = int(np.argmax(np.abs(q)))
        return f"joint {j + 1} angle {q[j]:.4g} rad exceeds {MAX_ANGLE:.4g} rad"
    if not np.all(np.isfinite(estimate)) or np.any(np.abs(estimate) > MAX_ESTIMATE):
        i = int(np.argmax(np.where(np.isfinite(estimate), np.abs(estimate), np.inf)))
        return f"estimate {labels[i]} = {estimate[i]:.4g} left +-{MAX_ESTIMATE:g}"
    if not np.all(np.isfinite(tau)):
        return "the commanded torque is not finite"
    return None


def _activations(muscles, q, v, forces, block: int = 4096) -> np.ndarray:
    """(N, n) Hill activations of the recorded forces; NaN for each (sample, muscle)
    the Hill model has none for, the other muscles of that sample unaffected.

    Computed ``block`` samples at a time: the batched muscle geometry needs
    about 6 kB of work arrays a sample, which would dwarf the record itself
    for a long run (the values are elementwise, the same as in one call).
    """
    from . import hill

    n = q.shape[0]
    out = np.empty(forces.shape)
    for k0 in range(0, n, block):
        k1 = min(n, k0 + block)
        # One batched evaluation gives both (``lengths`` and ``velocities`` would do two).
        lengths, R = muscles.lengths_and_moment_arms(q[k0:k1])
        velocities = -np.einsum("...mj,...j->...m", R, v[k0:k1])  # L' = -R q'
        out[k0:k1] = hill.activation_or_nan(forces[k0:k1], lengths, velocities, muscles)
    return out


def _progress_bar(total: int, enabled: bool, scenario: Scenario, size: float):
    """A tqdm bar on a terminal, a once-a-second log on another stderr, or nothing.

    A run whose record exceeds ``BIG_RECORD`` bytes says its size first.
    """
    if not enabled:
        return _NoBar()
    stream = sys.stderr
    what = (
        f"{total} samples ({scenario.duration:g} s at {scenario.control_rate:g} Hz, "
        f"a record of about {format_bytes(size)})"
    )
    if size > BIG_RECORD:
        print(f"simulate: {what}", file=stream, flush=True)
    if hasattr(stream, "isatty") and stream.isatty():
        from tqdm import tqdm

        return tqdm(total=total, unit="step", desc="simulate", file=stream, leave=False)
    return _LogProgress(total, scenario.duration, what, stream)


#: Record size (bytes) from which ``simulate`` says the size of a run before it starts.
BIG_RECORD = 100e6


class _NoBar:
    def update(self, _n: int) -> None:
        pass

    def close(self) -> None:
        pass


class _LogProgress:
    """Progress as log lines (stderr not a terminal: a log file, a pipe, CI):
    one line at most every ``interval`` s, the first after ``interval`` s."""

    def __init__(self, total: int, duration: float, what: str, stream, interval: float = 1.0):
        self.total, self.duration, self.what, self.stream = total, duration, what, stream
        self.interval = interval
        self.start = self.last = time.monotonic()
        self.count = self.last_count = 0
        self.said_what = False

    def update(self, n: int) -> None:
        self.count += n
        now = time.monotonic()
        if now - self.last < self.interval:
            return
        # time left at the pace since the last line (the first steps include compiling)
        pace = (self.count - self.last_count) / (now - self.last)
        self.last, self.last_count = now, self.count
        frac = min(1.0, self.count / max(1, self.total))
        elapsed = now - self.start
        left = (self.total - self.count) / pace if pace > 0 else math.inf
        # the first line says what runs; its pace includes compiling, so no time left yet
        first = not self.said_what
        self.said_what = True
        head = f"{self.what}: " if first else ""
        tail = "" if first else f", about {left:.0f} s left"
        print(
            f"simulate: {head}{100 * frac:.1f} % (t = {frac * self.duration:.4g} of "
            f"{self.duration:g} s), {elapsed:.0f} s elapsed{tail}",
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        pass


__all__ = [
    "RESULT_FORMAT_VERSION",
    "ControlLoop",
    "Result",
    "check_divergence",
    "make_adaptation",
    "make_controller",
    "params_with_payload",
    "plant_with_payload",
    "point_mass_inertia",
    "record_bytes",
    "rk4_step",
    "simulate",
]
