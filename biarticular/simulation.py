"""The closed loop: trajectory -> controller -> muscles -> Pinocchio plant.

Plant: Pinocchio's forward dynamics (ABA) of the URDF arm, integrated with a
fixed-step RK4 (``substeps`` steps per control period). The muscle forces F are
held constant over a control period (zero-order hold) and the moment arms are
sampled at the control instant, so the joint torque tau = R(q_k)^T F_k is held
too. (Re-evaluating R at each RK4 stage would change tau by O(dt |q'| |dR/dq|);
holding it keeps the plant's input piecewise constant, the assumption of the
discrete-stability bound on phi, and costs one moment-arm evaluation a period.)
With ``distribution="none"`` the commanded torque is applied directly (ideal
joint actuators).

Per control period k at t_k = k dt (dt = 1 / control_rate):

1. events: a payload change (a point mass at the hand, added to the forearm's
   Pinocchio inertia of the *plant* only) and muscle failures;
2. measurement: q, q' plus Gaussian noise; the prediction sample of the
   previous period: the acceleration (exact from ABA, or the finite difference
   of the measured velocity) and the torque the muscles actually produced,
   R(q)^T F, not the commanded one;
3. control: s, q_r', q_r'' (eq. 9-10), tau_cmd = feed-forward - K w(s) (eq. 11)
   with the current estimates, then the adaptation step;
4. distribution: F from R(q_measured) and tau_cmd (pinv eq. 25-26 or QP);
   an infeasible torque is recorded and the least-violation forces applied;
   a failed muscle makes no force whatever it is asked;
5. plant: RK4 over dt. Joint-limit violations are recorded (the plant has no
   joint stops); a state that leaves a sane range raises ``SimulationDiverged``.
"""

from __future__ import annotations

import array
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import dynamics
from .adaptation import (
    _NO_SAMPLE,
    BaseAdaptation,
    NoAdaptation,
    PaperAdaptation,
)
from .control import SlidingModeController, default_phi
from .distribution import RankDeficient
from .errors import InfeasibleTorque, ModelError, SimulationDiverged
from .plant import params_with_payload, plant_with_payload, point_mass_inertia, rk4_step
from .scenario import Scenario
from .trajectory import BendStretch

#: A run is declared diverged when a joint speed exceeds this (rad/s) ...
MAX_SPEED = 100.0
#: ... a joint angle leaves +-this (rad) ...
MAX_ANGLE = 4.0 * math.pi
#: ... or an estimate exceeds this in absolute value.
MAX_ESTIMATE = 1e6


# -------------------------------------------------------------------- result
@dataclass
class Result:
    """A simulated run, sampled at the control rate (N samples).

    Sample k is the state at t_k and what the controller did there.

    Attributes:
        t: (N,) time (s).
        q, v: (N, 2) true joint angles (rad) and velocities (rad/s).
        q_des, v_des: (N, 2) desired angles and velocities.
        s: (N, 2) sliding variable from the measured state (rad/s).
        tau_cmd: (N, 2) commanded torque, eq. (11) (N m).
        tau: (N, 2) applied torque R(q)^T F at t_k (N m); equal to tau_cmd
            with ``distribution="none"``.
        forces: (N, 6) applied muscle forces (N, tension > 0); zeros without muscles.
        activations: (N, 6) Hill activations of those forces (NaN where the
            Hill model has none, counted in ``summary()["undefined_activations"]``).
        estimates: (N, k) estimates used at t_k (k = 10 paper, 5 base/none).
        true_values: (N, k) what they estimate, for the true (loaded) arm.
        infeasible: (N,) the distributor could not produce tau_cmd.
        limit_violation: (N,) q outside the joint limits.
        labels: names of the k estimates.
        muscle_names: the six muscle names (empty without muscles).
        phi: (2,) boundary layer used (rad/s), NaN for sgn.
        scenario: the ``Scenario`` that produced this.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    s: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    forces: np.ndarray
    activations: np.ndarray
    estimates: np.ndarray
    true_values: np.ndarray
    infeasible: np.ndarray
    limit_violation: np.ndarray
    labels: tuple[str, ...]
    muscle_names: tuple[str, ...]
    phi: np.ndarray
    scenario: Scenario = field(repr=False)

    _ARRAYS = (
        "t", "q", "v", "q_des", "v_des", "s", "tau_cmd", "tau", "forces", "activations",
        "estimates", "true_values", "infeasible", "limit_violation", "phi",
    )  # fmt: skip

    @property
    def tracking_error(self) -> np.ndarray:
        """(N, 2) q - q_des (rad)."""
        return self.q - self.q_des

    def summary(self, settle: float | None = None) -> dict:
        """Headline numbers (SI units); no NaN for a valid run.

        Keys: ``settle`` (s, the start of the tracking-error window),
        ``max_tracking_error`` and ``rms_tracking_error`` (rad, both joints,
        t >= ``settle``), ``max_tracking_error_per_joint`` (2,),
        ``peak_torque`` (2,) max |tau| (N m), ``torque_range`` ((min, max) per
        joint), ``min_force`` (N; None without muscles),
        ``negative_force_share`` (fraction of (sample, muscle) forces below
        -1e-9 N), ``infeasible_steps``, ``limit_violation_steps``,
        ``undefined_activations``, ``parameter_error`` (|est - true| / |true|
        at the end, 2-norm) and ``parameter_error_per_estimate`` (k,).

        Args:
            settle: start of the tracking-error window (s). None: after the
                first second, ``min(1.0, T / 2)`` for a run of T s, so that
                a run of 2 s or less still has half its samples in it.

        Raises:
            ValueError: ``settle`` leaves no sample (after the end of the run,
                or not a finite number).
        """
        end = float(self.t[-1])
        if settle is None:
            settle = min(1.0, 0.5 * end)
        elif isinstance(settle, bool) or not (
            isinstance(settle, (int, float, np.integer, np.floating)) and math.isfinite(settle)
        ):
            raise ValueError(f"settle must be a finite number of seconds, got {settle!r}")
        settle = float(settle)
        after = self.t >= settle - 1e-12
        if not np.any(after):
            raise ValueError(
                f"settle = {settle:g} s leaves no sample: the run ends at t = {end:g} s"
            )
        err = np.abs(self.tracking_error[after])
        end_est, end_true = self.estimates[-1], self.true_values[-1]
        scale = np.where(np.abs(end_true) > 1e-12, np.abs(end_true), 1.0)
        has_muscles = len(self.muscle_names) > 0
        return {
            "settle": settle,
            "max_tracking_error": float(err.max()),
            "max_tracking_error_per_joint": err.max(axis=0).tolist(),
            "rms_tracking_error": float(np.sqrt(np.mean(err**2))),
            "peak_torque": np.abs(self.tau).max(axis=0).tolist(),
            "torque_range": [
                [float(self.tau[:, j].min()), float(self.tau[:, j].max())] for j in (0, 1)
            ],
            "min_force": float(self.forces.min()) if has_muscles else None,
            "negative_force_share": float(np.mean(self.forces < -1e-9)) if has_muscles else 0.0,
            "infeasible_steps": int(self.infeasible.sum()),
            "limit_violation_steps": int(self.limit_violation.sum()),
            "undefined_activations": int(np.isnan(self.activations).sum()) if has_muscles else 0,
            "parameter_error": float(
                np.linalg.norm(end_est - end_true) / max(np.linalg.norm(end_true), 1e-12)
            ),
            "parameter_error_per_estimate": (np.abs(end_est - end_true) / scale).tolist(),
        }

    def check(self) -> dict:
        """Self-consistency of the record: returns the worst deviations.

        ``"desired"``: max |q_des - BendStretch(t)| (rad), the trajectory
        re-evaluated independently; ``"sliding"``: max |s - (q~' + Lambda q~)|
        without noise (rad/s; meaningless with noise); ``"finite"``: all
        state arrays finite.
        """
        sc = self.scenario
        traj = BendStretch(amplitude=sc.amplitude, w=sc.w)
        des = traj(self.t)
        lam = np.asarray(sc.Lambda)
        e = self.tracking_error
        s = (self.v - self.v_des) + lam * e
        return {
            "desired": float(np.abs(des.q - self.q_des).max()),
            "sliding": float(np.abs(s - self.s).max()),
            "finite": bool(
                all(np.all(np.isfinite(getattr(self, n))) for n in ("q", "v", "tau", "estimates"))
            ),
        }

    def save(self, path) -> Path:
        """Write an .npz with every array, the scenario as TOML text and
        ``format_version`` (``RESULT_FORMAT_VERSION``)."""
        path = Path(path)
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        np.savez_compressed(
            path,
            format_version=np.array(RESULT_FORMAT_VERSION),
            scenario_toml=np.array(self.scenario.to_toml()),
            labels=np.array(self.labels, dtype=str),
            muscle_names=np.array(self.muscle_names, dtype=str),
            **arrays,
        )
        return path

    @classmethod
    def load(cls, path) -> Result:
        """Read an .npz written by ``save``.

        Raises:
            ModelError: naming the file: missing, not an .npz, no or a newer
                ``format_version``, a missing array, or an array whose shape
                does not fit the record (leading length N = len(t), trailing
                2 for joint arrays, the muscles for forces / activations, the
                labels for estimates / true values).
        """
        path = Path(path)
        if not path.is_file():
            raise ModelError(f"{path}: no such result file")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, ValueError) as exc:
            raise ModelError(f"{path}: not a biarticular result (.npz): {exc}") from exc
        missing = [
            n for n in (*cls._ARRAYS, "scenario_toml", "labels", "muscle_names") if n not in data
        ]
        if missing:
            raise ModelError(f"{path}: not a biarticular result, missing {missing}")
        _check_format_version(path, data)
        _check_shapes(path, data)
        scenario = Scenario.from_toml(
            str(data["scenario_toml"]), source=f"{path} (embedded scenario)"
        )
        kwargs = {n: data[n] for n in cls._ARRAYS}
        return cls(
            **kwargs,
            labels=tuple(str(x) for x in data["labels"]),
            muscle_names=tuple(str(x) for x in data["muscle_names"]),
            scenario=scenario,
        )


#: Version of the .npz layout written by ``Result.save``; ``Result.load`` reads
#: this version and refuses files without one or with a newer one.
RESULT_FORMAT_VERSION = 1


def _check_format_version(path: Path, data: dict) -> None:
    if "format_version" not in data:
        raise ModelError(
            f"{path}: a result without format_version (written before results were "
            f"versioned, or not by Result.save); this biarticular reads format_version "
            f"{RESULT_FORMAT_VERSION}: run the simulation again and save it"
        )
    raw = data["format_version"]
    if raw.shape != () or raw.dtype.kind not in "iu":
        raise ModelError(
            f"{path}: format_version must be an integer, got {raw!r} (dtype {raw.dtype})"
        )
    version = int(raw)
    if version > RESULT_FORMAT_VERSION:
        raise ModelError(
            f"{path}: format_version {version} is newer than this biarticular reads "
            f"({RESULT_FORMAT_VERSION}); update biarticular"
        )
    if version < 1:
        raise ModelError(f"{path}: format_version {version} is not a valid version (>= 1)")


def _check_shapes(path: Path, data: dict) -> None:
    """Every array's shape against the record's: N = len(t), 2 joints, m muscles, k labels."""
    for name in ("scenario_toml", "labels", "muscle_names"):
        want_ndim = 0 if name == "scenario_toml" else 1
        if data[name].ndim != want_ndim or data[name].dtype.kind != "U":
            shape = "()" if want_ndim == 0 else "(count,)"
            raise ModelError(
                f"{path}: array {name!r} must be text of shape {shape}, got shape "
                f"{data[name].shape} and dtype {data[name].dtype}"
            )
    t = data["t"]
    if t.ndim != 1 or t.shape[0] < 1:
        raise ModelError(f"{path}: array 't' has shape {t.shape}, expected (N,) with N >= 1")
    n = t.shape[0]
    m = len(data["muscle_names"]) or 6  # forces and activations are zeros (N, 6) without muscles
    k = len(data["labels"])
    expected = {
        "t": ((n,), "N = len(t)"),
        **{j: ((n, 2), "(N, 2): one column per joint")
           for j in ("q", "v", "q_des", "v_des", "s", "tau_cmd", "tau")},
        **{f: ((n, m), f"(N, {m}): one column per muscle")
           for f in ("forces", "activations")},
        **{e: ((n, k), f"(N, {k}): one column per label")
           for e in ("estimates", "true_values")},
        "infeasible": ((n,), "(N,)"),
        "limit_violation": ((n,), "(N,)"),
        "phi": ((2,), "(2,): one per joint"),
    }
    for name, (shape, why) in expected.items():
        got = data[name]
        if got.shape != shape:
            raise ModelError(
                f"{path}: array {name!r} has shape {got.shape}, expected {shape} "
                f"({why}, N = {n} samples of 't')"
            )
        kind = "b" if name in ("infeasible", "limit_violation") else "f"
        if got.dtype.kind != kind:
            what = "bool" if kind == "b" else "float"
            raise ModelError(
                f"{path}: array {name!r} has dtype {got.dtype}, expected {what}"
            )


# ---------------------------------------------------------------- simulation
def make_controller(scenario: Scenario, arm) -> SlidingModeController:
    """The scenario's sliding-mode controller (phi from the discrete bound if unset)."""
    phi = scenario.phi
    if phi is None and scenario.switching != "sgn":
        phi = default_phi(
            arm.params, scenario.K, scenario.control_rate, arm.q_min, arm.q_max, scenario.phi_margin
        )
    return SlidingModeController(
        Lambda=scenario.Lambda, K=scenario.K, switching=scenario.switching, phi=phi
    )


def make_adaptation(scenario: Scenario, arm):
    """The scenario's adaptation law with its initial estimates.

    A scalar ``initial_estimates`` scales the true values at q = q' = 0 (the
    paper's P, or theta for the base law); a vector is used as is.
    """
    p = arm.params
    init = np.asarray(scenario.initial_estimates, dtype=float)
    if scenario.adaptation == "paper":
        truth = dynamics.matrix_entries(p, np.zeros(2), np.zeros(2), form="paper")
        est = init * truth if init.ndim == 0 else init
        return PaperAdaptation(p, est, gamma=scenario.gamma, xi=scenario.xi)
    theta = dynamics.base_parameters(p)
    est = init * theta if init.ndim == 0 else init
    if scenario.adaptation == "none":
        return NoAdaptation(p, est)
    lower = upper = None
    if scenario.theta_bounds is not None:
        lower = scenario.theta_bounds[0] * theta
        upper = scenario.theta_bounds[1] * theta
    return BaseAdaptation(
        p,
        est,
        gamma=scenario.gamma,
        xi=scenario.xi,
        rls=scenario.rls,
        forgetting=scenario.forgetting,
        lower=lower,
        upper=upper,
    )


class _Distributor:
    """Joint torque -> applied muscle forces, with failures and infeasibility."""

    def __init__(self, scenario: Scenario, muscles) -> None:
        from . import distribution

        self.kind = scenario.distribution
        self.muscles = muscles
        self.names = tuple(muscles.names)
        if self.kind == "qp":
            self.solver = distribution.QPDistributor(
                muscles.f_max, solver=scenario.qp_solver, names=self.names
            )
        else:
            self.solver = distribution.PseudoInverseDistributor()
        self.alive = np.ones(len(self.names), dtype=bool)
        self.all_alive = True

    def fail(self, name: str) -> None:
        if name not in self.names:
            raise ValueError(
                f"muscle_failures names an unknown muscle {name!r}; muscles: {self.names}"
            )
        i = self.names.index(name)
        self.alive[i] = False
        self.all_alive = False
        if self.kind == "qp":
            self.solver.disable(name)

    def forces(self, R: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Applied forces (n,) for R (n, 2) and tau (2,) from the loop, and infeasibility."""
        # The distributors' unchecked path; a non-finite torque (a diverging run)
        # goes through the public, checking one, which reports it.
        solve = self.solver.forces_unchecked if math.isfinite(tau[0] + tau[1]) else self._checked
        try:
            F = solve(R, tau)
            infeasible = False
        except InfeasibleTorque as exc:
            F = np.asarray(exc.forces, dtype=float)
            infeasible = True
        if self.all_alive:
            return F, infeasible
        return np.where(self.alive, F, 0.0), infeasible

    def _checked(self, R: np.ndarray, tau: np.ndarray) -> np.ndarray:
        return np.asarray(self.solver.solve(R, tau).forces, dtype=float)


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
    p = arm.params
    dt = 1.0 / scenario.control_rate
    h = dt / scenario.substeps
    n = round(scenario.duration * scenario.control_rate) + 1

    traj = BendStretch(amplitude=scenario.amplitude, w=scenario.w)
    ctrl = make_controller(scenario, arm)
    law = make_adaptation(scenario, arm)

    use_muscles = scenario.distribution != "none"
    muscles = scenario.load_muscles(arm) if use_muscles else None
    dist = _Distributor(scenario, muscles) if use_muscles else None
    # muscle_failures names were checked by scenario.validate(): every muscle
    # set has the six MUSCLE_NAMES (load_muscles enforces it)
    n_m = len(dist.names) if dist else 6

    payload_events = list(scenario.payload)
    failure_events = sorted((t, name) for name, t in scenario.muscle_failures.items())
    mass = 0.0
    model = plant_with_payload(arm, 0.0)
    data = model.createData()
    p_true = p
    d2 = p.d2
    plant_segments = [(0, p_true)]  # (first sample, true ArmParams) for the true values

    rng = np.random.default_rng(scenario.seed)
    sd_q, sd_v = scenario.noise["q"], scenario.noise["v"]

    k_est = law.estimate.shape[0]
    out = {"forces": np.zeros((n, n_m)), "estimates": np.empty((n, k_est))}
    # The joint-vector records, 14 raw doubles per step made arrays after the
    # run: cheaper than seven (2,) row assignments per step, and compact.
    joint_rows = array.array("d")
    infeasible = np.zeros(n, dtype=bool)
    limit_violation = np.zeros(n, dtype=bool)
    (qmin1, qmin2), (qmax1, qmax2) = arm.q_min.tolist(), arm.q_max.tolist()

    q = np.array(scenario.q0, dtype=float) if scenario.q0 is not None else traj.offset.copy()
    v = np.zeros(2)
    F = np.zeros(n_m)
    tau_prev: np.ndarray | None = None
    q_meas_prev = v_meas_prev = None
    tau_prev_start = None
    exact_acceleration = scenario.measured_acceleration == "exact"

    bar = _progress_bar(n, progress)
    step_report = max(1, n // 200)
    try:
        for k in range(n):
            t = k * dt
            # 1. events (applied from the first sample at or after their time)
            while payload_events and payload_events[0][0] <= t + 1e-12:
                mass = payload_events.pop(0)[1]
                model = plant_with_payload(arm, mass)
                data = model.createData()
                p_true = params_with_payload(p, mass, d2)
                plant_segments.append((k, p_true))
            while failure_events and failure_events[0][0] <= t + 1e-12:
                dist.fail(failure_events.pop(0)[1])

            # 2. measurement and the prediction sample of the last period
            q_m = q + rng.normal(0.0, sd_q, 2) if sd_q > 0 else q.copy()
            v_m = v + rng.normal(0.0, sd_v, 2) if sd_v > 0 else v.copy()
            R_true = muscles._moment_arms_one(q) if use_muscles else None
            measured = tau_prev is not None
            if measured:
                tau_now = R_true.T @ F if use_muscles else tau_prev
                if exact_acceleration:
                    s_q, s_v, s_tau = q_m, v_m, tau_now
                    s_a = pin.aba(model, data, q, v, tau_now)
                else:
                    s_q, s_v = 0.5 * (q_m + q_meas_prev), 0.5 * (v_m + v_meas_prev)
                    s_a, s_tau = (v_m - v_meas_prev) / dt, 0.5 * (tau_now + tau_prev_start)
            else:
                s_q = s_v = s_a = s_tau = _NO_SAMPLE

            # 3. control law with the current estimates, then adaptation
            des = traj._rows(t)
            out["estimates"][k] = law.estimate
            tau_cmd, s = law._control_step(ctrl, dt, q_m, v_m, des, measured, s_q, s_v, s_a, s_tau)

            # 4. distribution
            if use_muscles:
                R_meas = R_true if sd_q == 0.0 else muscles._moment_arms_one(q_m)
                try:
                    F, infeasible[k] = dist.forces(R_meas, tau_cmd)
                except RankDeficient as exc:
                    raise ValueError(_singular_message(scenario, t, q_m, exc)) from exc
                tau_applied = R_true.T @ F
            else:
                tau_applied = tau_cmd

            q1, q2 = q.tolist()
            joint_rows.extend((
                q1, q2, *v.tolist(), *des[0].tolist(), *des[1].tolist(), *s.tolist(),
                *tau_cmd.tolist(), *tau_applied.tolist(),
            ))  # fmt: skip
            if use_muscles:
                out["forces"][k] = F
            limit_violation[k] = q1 < qmin1 or q2 < qmin2 or q1 > qmax1 or q2 > qmax2
            _check_divergence(t, q, v, law.estimate, tau_cmd, law.labels)

            if k == n - 1:
                break
            # 5. plant
            tau_prev, tau_prev_start = tau_applied, tau_applied
            q_meas_prev, v_meas_prev = q_m, v_m
            q, v = rk4_step(model, data, q, v, h, tau_applied, scenario.substeps)
            if k % step_report == 0:
                bar.update(step_report)
    finally:
        bar.close()

    rows = np.frombuffer(joint_rows, dtype=float).reshape(n, 7, 2)
    for i, name in enumerate(("q", "v", "q_des", "v_des", "s", "tau_cmd", "tau")):
        out[name] = rows[:, i].copy()

    # What the estimates estimate, for the true (loaded) arm: one batched call
    # per payload segment instead of one per step (the paper's P depends on q, q').
    out["true_values"] = np.empty((n, k_est))
    bounds = [k0 for k0, _ in plant_segments[1:]] + [n]
    for (k0, p_seg), k1 in zip(plant_segments, bounds, strict=True):
        if k1 > k0:
            out["true_values"][k0:k1] = law.true_values(p_seg, out["q"][k0:k1], out["v"][k0:k1])

    activations = np.zeros((n, n_m))
    if use_muscles:
        activations = _activations(muscles, out["q"], out["v"], out["forces"])
    phi = ctrl.phi if ctrl.phi is not None else np.full(2, math.nan)
    return Result(
        t=np.arange(n) * dt,
        activations=activations,
        infeasible=infeasible,
        limit_violation=limit_violation,
        labels=tuple(law.labels),
        muscle_names=tuple(dist.names) if dist else (),
        phi=np.asarray(phi, dtype=float),
        scenario=scenario,
        **out,
    )


def _singular_message(scenario: Scenario, t: float, q_m, exc: Exception) -> str:
    """Why the pseudo-inverse stopped the run, where, and what to do instead."""
    where = (
        f"simulate: at t = {t:.6g} s the pseudo-inverse distribution (eq. 25-26) is undefined "
        f"at the measured posture q = [{q_m[0]:.6g}, {q_m[1]:.6g}] rad ({exc})"
    )
    if scenario.muscle_preset == "paper":
        remedy = (
            "muscle_preset='paper' is singular at q = 0 (EQUATIONS.md §6); use the default "
            "preset, or distribution='qp' which records infeasible steps"
        )
    else:
        remedy = (
            f"the moment arms of muscle_preset={scenario.muscle_preset!r} are rank-deficient "
            "there; use distribution='qp', which records infeasible steps"
        )
    return f"{where}; {remedy}"


def _check_divergence(t, q, v, estimate, tau, labels) -> None:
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
    problem = None
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
        problem = "the joint state is not finite"
    elif np.any(np.abs(v) > MAX_SPEED):
        j = int(np.argmax(np.abs(v)))
        problem = f"joint {j + 1} speed {v[j]:.4g} rad/s exceeds {MAX_SPEED:g} rad/s"
    elif np.any(np.abs(q) > MAX_ANGLE):
        j = int(np.argmax(np.abs(q)))
        problem = f"joint {j + 1} angle {q[j]:.4g} rad exceeds {MAX_ANGLE:.4g} rad"
    elif not np.all(np.isfinite(estimate)) or np.any(np.abs(estimate) > MAX_ESTIMATE):
        i = int(np.argmax(np.where(np.isfinite(estimate), np.abs(estimate), np.inf)))
        problem = f"estimate {labels[i]} = {estimate[i]:.4g} left +-{MAX_ESTIMATE:g}"
    elif not np.all(np.isfinite(tau)):
        problem = "the commanded torque is not finite"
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


def _activations(muscles, q, v, forces) -> np.ndarray:
    """(N, n) Hill activations of the recorded forces; NaN for each (sample, muscle)
    the Hill model has none for, the other muscles of that sample unaffected."""
    from . import hill

    # One batched evaluation gives both (``lengths`` and ``velocities`` would do two).
    lengths, grads = muscles._evaluate(q)
    velocities = -np.einsum("...mj,...j->...m", -grads, v)  # = muscles.velocities(q, v)
    try:
        return np.asarray(
            hill.activation_from_force(forces, lengths, velocities, muscles), dtype=float
        )
    except ValueError:
        pass
    # Some (sample, muscle) entries have no activation: only those become NaN. The
    # Hill inverse is elementwise, so the undefined entries are given a state that
    # has one (zero force, fibres at their optimal length l_M = l_opt, at rest) for
    # the batched call and blanked afterwards; every defined entry is computed as before.
    undefined = hill._undefined_activation(forces, lengths, velocities, muscles)
    params = hill._Params.of(muscles)
    optimal = params.l_slack + params.l_opt * np.cos(params.alpha0)  # l_M cos(alpha) = l_MT - l_s
    rest_length = np.broadcast_to(optimal, lengths.shape)
    out = hill.activation_from_force(
        np.where(undefined, 0.0, forces),
        np.where(undefined, rest_length, lengths),
        np.where(undefined, 0.0, velocities),
        muscles,
    )
    return np.where(undefined, np.nan, np.asarray(out, dtype=float))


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


__all__ = ["Result", "plant_with_payload", "point_mass_inertia", "rk4_step", "simulate"]
