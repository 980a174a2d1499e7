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
"""

from __future__ import annotations

import array
import math
import sys

import numpy as np

from .errors import SimulationDiverged
from .loop import ControlLoop, make_adaptation, make_controller
from .plant import Plant, params_with_payload, plant_with_payload, point_mass_inertia, rk4_step
from .result import RESULT_FORMAT_VERSION, Result
from .scenario import Scenario

#: A run is declared diverged when a joint speed exceeds this (rad/s) ...
MAX_SPEED = 100.0
#: ... a joint angle leaves +-this (rad) ...
MAX_ANGLE = 4.0 * math.pi
#: ... or an estimate exceeds this in absolute value.
MAX_ESTIMATE = 1e6

#: The joint-vector records of a sample, in the order ``simulate`` stores them.
JOINT_RECORDS = ("q", "v", "q_des", "v_des", "s", "tau_cmd", "tau")


def simulate(scenario: Scenario, *, progress: bool = True) -> Result:
    """Run ``scenario`` and return its ``Result``.

    Args:
        scenario: every knob of the run (``biarticular.Scenario``).
        progress: show a tqdm progress bar (only when stderr is a terminal).

    Raises:
        SimulationDiverged: the state or the estimates left a sane range
            (|q'| > 100 rad/s, |q| > 4 pi, |estimate| > 1e6, non-finite);
            the message names the time and the quantity, ``.state`` holds
            the last values.
        ValueError / ModelError: an unusable scenario (unknown muscle, a
            field set to a bad value after construction, a pseudo-inverse
            distribution at a posture where R is singular, ...).
    """
    # A Scenario is mutable: fields set after construction were never checked.
    scenario.validate()
    arm = scenario.load_arm()
    muscles = scenario.load_muscles(arm) if scenario.distribution != "none" else None
    loop = ControlLoop(scenario, arm, muscles)
    plant = Plant(arm)
    dt = loop.dt
    h = dt / scenario.substeps
    n = round(scenario.duration * scenario.control_rate) + 1
    law = loop.law
    # forces and activations are (N, 6) zeros without muscles (the result file's layout)
    n_m = loop.n_muscles or 6

    payload_events = list(scenario.payload)
    failure_events = sorted((t, name) for name, t in scenario.muscle_failures.items())
    plant_segments = [(0, plant.params)]  # (first sample, true ArmParams) for the true values

    out = {"forces": np.zeros((n, n_m)), "estimates": np.empty((n, law.estimate.shape[0]))}
    # the static optimization's own activations, recorded per step; the other
    # distributions' are the Hill inverse of their forces, computed after the run
    activations = np.zeros((n, n_m))
    # The joint-vector records, 14 raw doubles per step made arrays after the
    # run: cheaper than seven (2,) row assignments per step, and compact.
    joint_rows = array.array("d")
    infeasible = np.zeros(n, dtype=bool)
    limit_violation = np.zeros(n, dtype=bool)
    (qmin1, qmin2), (qmax1, qmax2) = arm.q_min.tolist(), arm.q_max.tolist()

    q = np.array(scenario.q0, dtype=float) if scenario.q0 is not None else loop.trajectory.offset
    q, v = q.copy(), np.zeros(2)
    bar = _progress_bar(n, progress)
    step_report = max(1, n // 200)
    try:
        for k in range(n):
            t = k * dt
            # events, applied from the first sample at or after their time
            while payload_events and payload_events[0][0] <= t + 1e-12:
                plant.set_payload(payload_events.pop(0)[1])
                plant_segments.append((k, plant.params))
            while failure_events and failure_events[0][0] <= t + 1e-12:
                loop.fail(failure_events.pop(0)[1])

            tau = loop.step(t, q, v, plant)

            des, s, tau_cmd = loop.desired, loop.s, loop.tau_cmd
            q1, q2 = q.tolist()
            joint_rows.extend((
                q1, q2, *v.tolist(), *des[0].tolist(), *des[1].tolist(), *s.tolist(),
                *tau_cmd.tolist(), *tau.tolist(),
            ))  # fmt: skip
            out["estimates"][k] = loop.estimate_used
            if muscles is not None:
                out["forces"][k] = loop.forces
                infeasible[k] = loop.infeasible
                if loop.optimizing:
                    activations[k] = loop.activations
            limit_violation[k] = q1 < qmin1 or q2 < qmin2 or q1 > qmax1 or q2 > qmax2
            check_divergence(t, q, v, law.estimate, tau_cmd, law.labels)
            if k == n - 1:
                break
            q, v = plant.step(q, v, tau, h, scenario.substeps)
            if k % step_report == 0:
                bar.update(step_report)
    finally:
        bar.close()

    rows = np.frombuffer(joint_rows, dtype=float).reshape(n, len(JOINT_RECORDS), 2)
    for i, name in enumerate(JOINT_RECORDS):
        out[name] = rows[:, i].copy()
    out["true_values"] = _true_values(law, plant_segments, out["q"], out["v"])
    if muscles is not None and not loop.optimizing:
        activations = _activations(muscles, out["q"], out["v"], out["forces"])
    phi = loop.controller.phi
    return Result(
        t=np.arange(n) * dt,
        activations=activations,
        infeasible=infeasible,
        limit_violation=limit_violation,
        labels=tuple(law.labels),
        muscle_names=tuple(muscles.names) if muscles is not None else (),
        phi=np.asarray(phi if phi is not None else np.full(2, math.nan), dtype=float),
        scenario=scenario,
        **out,
    )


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


def _activations(muscles, q, v, forces) -> np.ndarray:
    """(N, n) Hill activations of the recorded forces; NaN for each (sample, muscle)
    the Hill model has none for, the other muscles of that sample unaffected."""
    from . import hill

    # One batched evaluation gives both (``lengths`` and ``velocities`` would do two).
    lengths, R = muscles.lengths_and_moment_arms(q)
    velocities = -np.einsum("...mj,...j->...m", R, v)  # L' = -R q' = muscles.velocities(q, v)
    return hill.activation_or_nan(forces, lengths, velocities, muscles)


def _progress_bar(total: int, enabled: bool):
    """A tqdm bar on a terminal, otherwise a silent stand-in."""
    stream = sys.stderr
    on = enabled and hasattr(stream, "isatty") and stream.isatty()
    if not on:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="simulate", file=stream, leave=False)


class _NoBar:
    def update(self, _n: int) -> None:
        pass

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
    "rk4_step",
    "simulate",
]
