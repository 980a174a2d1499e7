"""One control period of the closed loop: measure, control, adapt, distribute.

``ControlLoop.step(t, q, v, plant)`` does what a controller does once per
control period dt = 1 / control_rate (docs/control.md, "The loop"):

1. measurement: q, q' plus Gaussian noise (the scenario's ``noise`` and
   ``seed``), and the prediction sample of the previous period: the
   acceleration (exact from the plant's ABA, or the finite difference of the
   measured velocity) and the torque the muscles actually produce, R(q)^T F,
   not the commanded one; with ``prediction="filtered"`` no acceleration: the
   measured q, q' and the torque the plant held over the last period, which
   the law filters (``biarticular.prediction_filter``);
2. the desired sample and eq. (9)-(11) with the current estimates, then the
   adaptation law's update: one compiled call (``AdaptationLaw.control_step``);
3. the moment arms at the measured posture and the distribution of the
   commanded torque (``MuscleDrive``): an infeasible torque is recorded and the
   least-violation forces applied; a failed muscle makes no force. With
   ``distribution="so"`` the static optimization (``StaticOptimization``) at
   the measured state (q, q') gives the forces, the activations and the
   torques of any reserve actuators, which are applied with the muscles'.

It returns the joint torque the muscles apply at the true posture, which the
plant holds over the period.

With ``actuation="muscle"`` (docs/control.md, "Muscle mode") step 3 ends in
excitations instead of forces: the static optimization's activations at the
measured state are the targets, and the inverse of the activation dynamics
over one control period (``activation_dynamics.excitation_kernel``, from the
controller's own model of the activations, which it advances with the
excitations it sends) gives the excitations u in [0, 1] that the plant holds
over the period. The plant's muscles (``muscle_plant.PlantMuscles``, the
plant's own parameters) then make the forces: the torque returned and recorded
is theirs at the true state, R(q)^T F_hill(q, q', a). The torque of the
prediction sample is what the controller believes its muscles make: its own
muscle model at the measured state and its model of the activations (no
force sensors; over the last period the torque varied: the mean of its two
ends), so that the adaptation absorbs a plant whose muscles differ.

``simulate`` owns the rest: events, the plant, the records. Both ``simulate``
and ``benchmarks/control_loop.py`` run this one step, so there is no second
copy of the loop.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from . import dynamics
from .activation_dynamics import SMOOTHING, excitation_entry
from .adaptation import NO_SAMPLE, AdaptationLaw, BaseAdaptation, NoAdaptation, PaperAdaptation
from .control import SlidingModeController, default_phi
from .distribution import PseudoInverseDistributor, QPDistributor, RankDeficient
from .errors import InfeasibleTorque
from .model import Arm
from .muscle_command import bounded_step_entry
from .muscle_plant import PlantMuscles
from .muscles import MuscleSet
from .scenario import Scenario
from .static_optimization import StaticOptimization
from .static_optimization.quadratic import SOLVED

#: Muscle mode: the static optimization's torque for the end of a period is
#: tau_cmd + LEAD (tau_cmd - tau_now). The torque ramps from tau_now to its end
#: value over the period, so its mean is (tau_now + tau_end) / 2: LEAD = 1 would
#: make the mean the command but puts the loop's pole of that ramp at -1
#: (an undamped alternation, measured: the run chatters and diverges in
#: tracking); LEAD = 1/2 puts it at -1/2 and makes the mean 3/4 of the way to
#: the command from tau_now (measured on the paper's motion at 1 kHz: max
#: tracking error 4.9e-4 rad with LEAD = 0, 3.3e-4 rad with 1/2).
LEAD = 0.5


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


def make_adaptation(scenario: Scenario, arm) -> AdaptationLaw:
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
        p, est, gamma=scenario.gamma, xi=scenario.xi, rls=scenario.rls,
        forgetting=scenario.forgetting, lower=lower, upper=upper,
        prediction=scenario.prediction, filter_bandwidth=scenario.filter_bandwidth,
        restart_on_change=scenario.restart_on_change,
    )  # fmt: skip


def make_trajectory(scenario: Scenario, arm):
    """The scenario's desired motion (``Scenario.desired_motion``), checked against
    the joint range of ``arm``: a multi-sine that leaves it is a ``ValueError``
    naming ``Scenario.multisine_amplitudes`` (the bend-stretch is the paper's,
    and starts at the elbow's limit, so it is not checked)."""
    motion = scenario.desired_motion()
    if scenario.trajectory == "multisine":
        motion.check_range(arm.q_min, arm.q_max, "Scenario.multisine_amplitudes")
    return motion


class MuscleDrive:
    """The loop's muscles: moment arms, the distribution of a torque, failures.

    Args:
        scenario: its ``distribution`` ("qp", "pinv" or "so"), ``qp_solver``,
            ``criterion`` and ``reserves``.
        muscles: the ``MuscleSet``.
    """

    def __init__(self, scenario: Scenario, muscles) -> None:
        self.kind = scenario.distribution
        self.muscles = muscles
        self.names = tuple(muscles.names)
        if self.kind == "qp":
            self.distributor = QPDistributor(
                muscles.f_max, solver=scenario.qp_solver, names=self.names
            )
        elif self.kind == "so":
            self.distributor = StaticOptimization(
                muscles, scenario.criterion, reserves=scenario.reserves or None
            )
        else:
            # the paper's null-space preference k_c = [1 ... 1] N, one per muscle
            self.distributor = PseudoInverseDistributor(np.ones(len(self.names)), names=self.names)
        self.alive = np.ones(len(self.names), dtype=bool)
        self.all_alive = True

    def fail(self, name: str) -> None:
        """Muscle ``name`` makes no force from now on, whatever it is asked."""
        if name not in self.names:
            raise ValueError(
                f"muscle_failures names an unknown muscle {name!r}; muscles: {self.names}"
            )
        i = self.names.index(name)
        self.alive[i] = False
        self.all_alive = False
        if self.kind in ("qp", "so"):
            self.distributor.disable(name)

    def forces(self, R: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, bool]:
        """Applied forces (n,) N for R (n, 2) m and tau (2,) N m, and infeasibility.

        The distributor's unchecked path (``Distributor.forces_unchecked``); a
        non-finite torque (a diverging run) goes through the checking ``solve``,
        which reports it.
        """
        d = self.distributor
        solve = d.forces_unchecked if math.isfinite(tau[0] + tau[1]) else self._checked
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
        return np.asarray(self.distributor.solve(R, tau).forces, dtype=float)

    def optimize(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray):
        """The static optimization at the measured state: (forces (n,) N, activations
        (n,), reserve torques (2,) N m, infeasible).

        ``StaticOptimization.solve_unchecked`` (q, v, tau C-contiguous float64
        (2,)); a non-finite torque goes through the checking ``solve``, which
        reports it. An unreachable torque gives the least-violation solution.
        """
        so = self.distributor
        try:
            if math.isfinite(tau[0] + tau[1]):
                F, a, reserve = so.solve_unchecked(q, v, tau)
            else:
                r = so.solve(q, v, tau)
                F, a, reserve = r.forces, r.activations, r.reserve_torques
            infeasible = False
        except InfeasibleTorque as exc:
            F, a, reserve, infeasible = exc.forces, exc.activations, exc.reserve_torques, True
        if not self.all_alive:
            F, a = np.where(self.alive, F, 0.0), np.where(self.alive, a, 0.0)
        return F, a, reserve, infeasible


def _check_parts(scenario, arm, muscles, plant_muscles) -> None:
    """TypeError naming the argument that is not what ``ControlLoop`` takes."""
    for name, value, kind, optional in (
        ("scenario", scenario, Scenario, False), ("arm", arm, Arm, False),
        ("muscles", muscles, MuscleSet, True), ("plant_muscles", plant_muscles, PlantMuscles, True),
    ):  # fmt: skip
        if not (isinstance(value, kind) or (optional and value is None)):
            raise TypeError(f"ControlLoop: {name} must be a biarticular {kind.__name__}"
                            f"{' or None' if optional else ''}, got {value!r}")  # fmt: skip
    if scenario.distribution != "none" and muscles is None:
        raise ValueError(f"ControlLoop: distribution={scenario.distribution!r} needs the muscles "
                         "(a MuscleSet); None is for distribution='none'")  # fmt: skip
    if scenario.actuation == "muscle" and plant_muscles is None:
        raise ValueError("ControlLoop: actuation='muscle' needs plant_muscles (a PlantMuscles)")


class ControlLoop:
    """One control period of the closed loop (module docstring).

    Args:
        scenario: every knob of the run (checked by ``Scenario.validate``).
        arm: the controller's ``Arm`` (its params and joint range).
        muscles: the ``MuscleSet``, or None for ``distribution="none"``
            (ideal joint actuators: the commanded torque is applied).

    Attributes of the last ``step`` (what ``simulate`` records):
        desired: (3, 2) q_d, q_d', q_d'' (rad, rad/s, rad/s^2).
        s: (2,) sliding variable from the measured state (rad/s).
        tau_cmd: (2,) commanded torque, eq. (11) (N m).
        tau: (2,) applied torque R(q)^T F at the true posture (N m).
        forces: (n,) applied muscle forces (N); zeros without muscles.
        activations: (n,) the static optimization's activations
            (``distribution="so"``; zeros otherwise).
        reserve_torque: (2,) the reserve actuators' torque (N m; zeros
            without reserves).
        infeasible: the distributor could not produce ``tau_cmd``.
        estimate_used: the estimates the command used (the law's before its update).

    Muscle mode (``plant_muscles`` given, ``actuation="muscle"``): ``forces``
    are the plant's muscles' Hill forces at t_k, ``activations`` their
    activation states, and also ``excitations`` (n,) (held over the next
    period), ``desired_activations`` (n,) (the static optimization's),
    ``fiber_lengths`` (n,) m, ``fiber_velocities`` (n,) m/s and
    ``saturated`` (n,) bool (an excitation at 0 or 1 whose target activation
    was out of reach in one period).
    """

    def __init__(self, scenario: Scenario, arm, muscles=None, plant_muscles=None) -> None:
        _check_parts(scenario, arm, muscles, plant_muscles)
        self.scenario = scenario
        self.dt = 1.0 / scenario.control_rate
        self.trajectory = make_trajectory(scenario, arm)
        self.controller = make_controller(scenario, arm)
        self.law = make_adaptation(scenario, arm)
        self.drive = MuscleDrive(scenario, muscles) if muscles is not None else None
        self.muscles = muscles
        self.n_muscles = len(muscles.names) if muscles is not None else 0
        self.rng = np.random.default_rng(scenario.seed)
        self.sd_q, self.sd_v = scenario.noise["q"], scenario.noise["v"]
        self.exact_acceleration = scenario.measured_acceleration == "exact"
        self.filtered = scenario.prediction == "filtered" and scenario.adaptation == "base"
        self.forces = np.zeros(self.n_muscles)
        self.activations = np.zeros(self.n_muscles)
        self.reserve_torque = np.zeros(2)
        self.optimizing = self.drive is not None and self.drive.kind == "so"
        self._reserves = self.optimizing and bool(scenario.reserves)
        self.infeasible = False
        # the previous period's measurement and applied torque (None: first step)
        self._q_prev = self._v_prev = self._tau_prev = None
        self.plant_muscles = plant_muscles
        self.muscle_mode = plant_muscles is not None
        if self.muscle_mode:
            n = self.n_muscles
            self._h = self.dt / scenario.substeps
            self._substeps = scenario.substeps
            # the controller's model of its muscles' activation dynamics (its own muscles)
            self._t_act = np.ascontiguousarray(muscles.activation_time_constant, dtype=float)
            self._t_deact = np.ascontiguousarray(muscles.deactivation_time_constant, dtype=float)
            self._a_model = np.zeros(n)
            self.excitations = np.zeros(n)
            self.desired_activations = np.zeros(n)
            self.fiber_lengths = np.zeros(n)
            self.fiber_velocities = np.zeros(n)
            self.saturated = np.zeros(n, dtype=bool)
            # the controller's muscles evaluated as the plant's are (its model of them)
            self._model = type(plant_muscles)(muscles)

    def fail(self, name: str) -> None:
        """Muscle ``name`` fails now (see ``MuscleDrive.fail``; in muscle mode the
        plant's muscle too)."""
        self.drive.fail(name)
        if self.muscle_mode:
            self.plant_muscles.fail(name)
            self._model.fail(name)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, plant) -> np.ndarray:
        """One control period at time t (s) from the true state q, v (2,) (rad, rad/s).

        ``plant`` (a ``biarticular.plant.Plant``) gives the exact acceleration
        when the scenario measures it. q and v must be C-contiguous float64
        (2,) arrays that the caller does not modify in place afterwards (the
        next step's finite difference reads this step's measurement; a noise-free
        measurement is q, v themselves). Returns the applied torque (2,) (N m).
        """
        if self.muscle_mode:
            return self._muscle_step(t, q, v, plant)
        q_m = q + self.rng.normal(0.0, self.sd_q, 2) if self.sd_q > 0 else q
        v_m = v + self.rng.normal(0.0, self.sd_v, 2) if self.sd_v > 0 else v
        muscles = self.muscles
        R_true = muscles.moment_arms_unchecked(q) if muscles is not None else None
        measured = self._tau_prev is not None
        if not measured:
            sample = NO_SAMPLE  # (the filtered law starts its filter at q_m, v_m)
        elif self.filtered:
            # the measurement and the torque the plant held over the last period;
            # the law filters them (no acceleration: biarticular.prediction_filter)
            sample = (q_m, v_m, NO_SAMPLE[2], self._tau_prev)
        elif self.exact_acceleration:
            # np.dot(F, R) is R^T F, bit for bit, at half the cost of R.T @ F
            tau_now = np.dot(self.forces, R_true) if R_true is not None else self._tau_prev
            if self._reserves:
                tau_now = tau_now + self.reserve_torque
            # Plant.acceleration, without its frame (this runs every period)
            sample = (q_m, v_m, pin.aba(plant.model, plant.data, q, v, tau_now), tau_now)
        else:
            sample = self._difference_sample(q_m, v_m, R_true)

        des = self.trajectory.sample_rows(t)
        law = self.law
        self.estimate_used = law.estimate
        tau_cmd, s = law.control_step(self.controller, self.dt, q_m, v_m, des, measured, sample)

        if self.optimizing:
            F, self.activations, reserve, self.infeasible = self.drive.optimize(q_m, v_m, tau_cmd)
            self.forces = F
            tau = np.dot(F, R_true)  # R^T F
            if self._reserves:
                self.reserve_torque = reserve
                tau = tau + reserve
        elif muscles is not None:
            R_meas = R_true if self.sd_q == 0.0 else muscles.moment_arms_unchecked(q_m)
            try:
                F, self.infeasible = self.drive.forces(R_meas, tau_cmd)
            except RankDeficient as exc:
                raise ValueError(self._singular_message(t, q_m, exc)) from exc
            self.forces = F
            tau = np.dot(F, R_true)  # R^T F
        else:
            tau = tau_cmd
        self.desired, self.s, self.tau_cmd, self.tau = des, s, tau_cmd, tau
        self._q_prev, self._v_prev, self._tau_prev = q_m, v_m, tau
        return tau

    def _muscle_step(self, t: float, q: np.ndarray, v: np.ndarray, plant) -> np.ndarray:
        """``step`` in muscle mode (module docstring): the torque returned is the
        plant's muscles' at (q, v) and their activations now; ``excitations`` are
        what the plant holds over the next period."""
        q_m = q + self.rng.normal(0.0, self.sd_q, 2) if self.sd_q > 0 else q
        v_m = v + self.rng.normal(0.0, self.sd_v, 2) if self.sd_v > 0 else v
        pm = self.plant_muscles
        first = self._tau_prev is None
        now = None
        if first:
            sample = NO_SAMPLE
        else:
            now = pm.sample(q, v)
            # the torque the controller believes its muscles make now: its own muscle
            # model at the measured state and its model of the activations (it has no
            # force sensors, and is not told how the plant's muscles differ)
            self._model.activations = self._a_model
            tau_now = self._model.torque(q_m, v_m)
            if self.filtered:
                sample = (q_m, v_m, NO_SAMPLE[2], 0.5 * (tau_now + self._tau_prev))
            elif self.exact_acceleration:  # the arm's true acceleration, the believed torque
                sample = (q_m, v_m, pin.aba(plant.model, plant.data, q, v, now.tau), tau_now)
            else:
                sample = (0.5 * (q_m + self._q_prev), 0.5 * (v_m + self._v_prev),
                          (v_m - self._v_prev) / self.dt,
                          0.5 * (tau_now + self._tau_prev))  # fmt: skip
        des = self.trajectory.sample_rows(t)
        law = self.law
        self.estimate_used = law.estimate
        tau_cmd, s = law.control_step(self.controller, self.dt, q_m, v_m, des, not first, sample)
        a_des = None
        fused = self.drive.distributor.fused_problem if not first else None
        if fused is not None:  # within the activations one period can reach
            geometry, table, flags, state = fused
            out = np.empty(2 * self.n_muscles + 2)
            # the activations ramp over the period, and so does the torque: aim its end
            # beyond the command by LEAD x the gap now (docs/control.md, "Muscle mode")
            (c0, c1), (n0, n1) = tau_cmd.tolist(), tau_now.tolist()
            t0, t1 = c0 + LEAD * (c0 - n0), c1 + LEAD * (c1 - n1)
            code = bounded_step_entry.call(
                q_m[0], q_m[1], v_m[0], v_m[1], t0, t1, *geometry, table, flags, state,
                self._a_model, self._t_act, self._t_deact, SMOOTHING, self._h, self._substeps,
                out)  # fmt: skip
            if code == SOLVED:
                n = self.n_muscles
                a_des, reserve, self.infeasible = out[n:2 * n], out[2 * n:], False
        if a_des is None:  # the plain static optimization in [0, 1]: targets may be out of reach
            _, a_des, reserve, self.infeasible = self.drive.optimize(q_m, v_m, tau_cmd)
        if self._reserves:
            self.reserve_torque = reserve
        if first:  # at rest, the muscles already at the activations that make tau_cmd
            self._a_model = a_des.copy()
            pm.start(a_des)
            pm.reserve = reserve if self._reserves else pm.reserve
            now = pm.sample(q, v)
            self._model.start(a_des)
            self._model.reserve = pm.reserve
            tau_now = self._model.torque(q_m, v_m)
        n = self.n_muscles
        u, a_next, self.saturated = np.empty(n), np.empty(n), np.empty(n, dtype=np.bool_)
        excitation_entry.call(self._a_model, a_des, self._t_act, self._t_deact, SMOOTHING,
                              self._h, self._substeps, self.drive.alive, u, a_next,
                              self.saturated)  # fmt: skip
        if self._reserves:
            pm.reserve = reserve  # held over the next period, like the excitations
            self._model.reserve = reserve
        self._a_model = a_next
        self.excitations, self.desired_activations = u, a_des
        self.activations = pm.activations
        self.forces = now.forces
        self.fiber_lengths, self.fiber_velocities = now.fiber_lengths, now.fiber_velocities
        tau = now.tau
        self.desired, self.s, self.tau_cmd, self.tau = des, s, tau_cmd, tau
        self._q_prev, self._v_prev, self._tau_prev = q_m, v_m, tau_now
        return tau

    def _difference_sample(self, q_m, v_m, R_true) -> tuple:
        """(q, q', q'', tau) of the prediction-error term without a measured
        acceleration: the midpoint of the last period, q'' the difference of the
        measured velocities, tau the mean of the torque the muscles produced at
        its two ends (R(q)^T F of the last period's forces; the commanded torque
        without muscles). With an exact acceleration (``step``) the sample is
        the measured state, the plant's ABA there and R(q)^T F."""
        tau_now = np.dot(self.forces, R_true) if R_true is not None else self._tau_prev
        if self._reserves:
            tau_now = tau_now + self.reserve_torque
        return (0.5 * (q_m + self._q_prev), 0.5 * (v_m + self._v_prev),
                (v_m - self._v_prev) / self.dt, 0.5 * (tau_now + self._tau_prev))  # fmt: skip

    def _singular_message(self, t: float, q_m, exc: Exception) -> str:
        """Why the pseudo-inverse stopped the run, where, and what to do instead."""
        sc = self.scenario
        where = (
            f"simulate: at t = {t:.6g} s the pseudo-inverse distribution (eq. 25-26) is "
            f"undefined at the measured posture q = [{q_m[0]:.6g}, {q_m[1]:.6g}] rad ({exc})"
        )
        if sc.muscle_preset == "paper":
            remedy = (
                "muscle_preset='paper' is singular at q = 0 (docs/equations.md#muscle-geometry); "
                "use the default preset, or distribution='qp' which records infeasible steps"
            )
        else:
            remedy = (
                f"the moment arms of muscle_preset={sc.muscle_preset!r} are rank-deficient "
                "there; use distribution='qp', which records infeasible steps"
            )
        return f"{where}; {remedy}"


__all__ = ["ControlLoop", "MuscleDrive", "make_adaptation", "make_controller", "make_trajectory"]
