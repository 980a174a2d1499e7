"""Adaptation laws: the estimates behind the controller's feed-forward.

Each law holds an estimate vector, gives the feed-forward
H^ q_r'' + C^ q_r' + G^ of eq. (11) and updates the estimate once per control
period dt (explicit Euler of the continuous-time law, except the RLS step, which
is the exact discrete recursive least squares).

* ``PaperAdaptation`` ("paper"), eq. (12) + (17) = (18) over the ten matrix
  entries P = [H11 H12 H21 H22 C11 C12 C21 C22 G1 G2] (docs/equations.md#paper-law):

      P^' = -Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau),   Y_r = S(q_r', q_r''),
      S = S(q', q'') at the measured acceleration, tau the applied torque.

  Gamma^-1 = 0.0015 I and Xi = 0.001 I in the paper. The entries move with the
  posture, so this law chases time-varying targets.

* ``BaseAdaptation`` ("base"): the classical law over the five constant base
  parameters theta (docs/equations.md#base-parameter-law) with the Slotine-Li regressor and the same
  composite prediction-error term (Slotine & Li 1989, "composite adaptive
  control"):

      theta^' = -Gamma (Y_r^T s + 2 xi Y^T (Y theta^ - tau))            (gradient)

  where Y_r = Y_r(q, q', q_r', q_r'') and Y = Y(q, q', q'') at the measured
  sample. With ``rls=True`` Gamma becomes the least-squares gain P(t),
  P' = -2 xi P Y^T Y P (plus forgetting), implemented as the discrete RLS with
  measurement weight 2 xi dt. A box projection keeps theta^ in [lower, upper]
  (drift protection).

  With ``prediction="filtered"`` the prediction error needs no acceleration:
  Y and tau are replaced by W = F[Y] and tau_f = F[tau], F = lambda / (s +
  lambda) of bandwidth ``filter_bandwidth`` (rad/s), W obtained from q and q'
  alone (``biarticular.prediction_filter``; docs/equations.md#filtered-prediction-error):

      theta^' = -Gamma (Y_r^T s + 2 xi W^T (W theta^ - tau_f))

  With ``restart_on_change`` a change detector on the prediction error
  restarts the gain (P = Gamma) and the filter when the arm's dynamics change
  (a payload), instead of a forgetting factor
  (docs/equations.md#restart-on-a-detected-change).

  Lyapunov function (Christoffel C, ``"linear"`` switching with K_D):
  V = 1/2 s^T H s + 1/2 theta~^T Gamma^-1 theta~, dV/dt = -s^T K_D s
  - 2 xi |Y theta~|^2 for the gradient law (tests/test_control.py checks it).

* ``NoAdaptation`` ("none"): fixed base-parameter estimates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import dynamics
from ._validation import as_array, as_flag, as_number, as_per, as_vector
from .adaptation_kernels import (
    NO_SAMPLE,
    base_control_step,
    base_law_constants,
    base_update,
    fixed_control_step,
    paper_control_step,
    paper_kernel,
    paper_update,
    project,
    slotine_li_kernel,
)
from .model import ArmParams
from .prediction_filter import STATE_SHAPE, TAU_COLUMN, W_COLUMNS

ADAPTATIONS = ("paper", "base", "none")
#: The base law's prediction sample: the measured (or exact) acceleration, or
#: the filtered regressor and torque (``biarticular.prediction_filter``).
PREDICTIONS = ("acceleration", "filtered")

# The base law's fields its kernels read as constants (rebinding one rebuilds them).
_LAW_KNOBS = frozenset(("params", "xi", "rls", "forgetting", "lower", "upper", "prediction",
                        "filter_bandwidth", "restart_on_change"))  # fmt: skip

#: The paper's gains (its §6.2, eq. 28): Gamma^-1 = 0.0015 I_10, Xi = 0.001 I_10.
PAPER_GAMMA = 0.0015
PAPER_XI = 0.001

PAPER_LABELS = ("H11", "H12", "H21", "H22", "C11", "C12", "C21", "C22", "G1", "G2")
BASE_LABELS = (
    "J1 + J2 + m2 d1^2",
    "m2 d1 c2",
    "J2",
    "g (m1 c1 + m2 d1)",
    "g m2 c2",
)


@dataclass(frozen=True)
class PredictionSample:
    """One measured sample for the prediction-error term, all (2,).

    Attributes:
        q, v: measured posture (rad) and velocity (rad/s).
        a: measured acceleration (rad/s^2), exact or a finite difference.
        tau: torque the muscles actually produced there, R(q)^T F (N m).
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray


def slotine_li_row(p: ArmParams, q, v, v_r, a_r) -> np.ndarray:
    """Y_r(q, q', q_r', q_r'') (2, 5) of one state: ``dynamics.slotine_li_regressor``
    for (2,) vectors (rad, rad/s, rad/s, rad/s^2), through the compiled
    ``slotine_li_kernel`` (the batched version's checks cost ~50 us a call).
    The tests compare both to machine precision.

    Raises:
        ValueError: naming the argument: not a (2,) vector, or not finite.
    """
    return slotine_li_kernel(float(p.elbow_sign), float(p.gravity_angle), _vec2("q", q),
                             _vec2("v", v), _vec2("v_r", v_r), _vec2("a_r", a_r))  # fmt: skip


def paper_row(v, a) -> np.ndarray:
    """S(q', q'') (2, 10) of one state: ``dynamics.paper_regressor`` for (2,) vectors.

    Raises:
        ValueError: naming the argument: not a (2,) vector, or not finite.
    """
    return paper_kernel(_vec2("v", v), _vec2("a", a))


def _vec2(name: str, x) -> np.ndarray:
    """x as a finite, contiguous float64 (2,) array, what the kernels take (no copy
    when it already is one), or a ValueError naming ``name``."""
    if (type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (2,)
            and x.flags.c_contiguous and math.isfinite(x[0] + x[1])):  # fmt: skip
        return x
    arr = as_array(name, x, (2,))
    if arr.shape != (2,):
        raise ValueError(f"{name} must have shape (2,) (one state), got shape {arr.shape}")
    return np.ascontiguousarray(arr)


def _positive_finite(name: str, value, units: str) -> float:
    """``value`` as a float, finite and > 0 (one float type keeps one compiled
    kernel); else a ``ValueError`` naming ``name`` and its ``units``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number of {units}, got {value!r}")
    x = float(value)
    if not (x > 0.0 and math.isfinite(x)):
        raise ValueError(f"{name} must be a positive, finite number of {units}, got {x}")
    return x


def _period(dt) -> float:
    """The control period as a float (s), > 0."""
    return _positive_finite("dt", dt, "seconds")


def _bandwidth(value) -> float:
    """The filter bandwidth as a float (rad/s), > 0."""
    return _positive_finite("filter_bandwidth", value, "rad/s")


def _gain(name: str, value, k: int) -> np.ndarray:
    arr = as_per(name, value, k)
    if np.any(arr < 0):
        raise ValueError(f"{name} must be non-negative, got {arr}")
    return arr


class AdaptationLaw:
    """What every adaptation law provides (``PaperAdaptation``, ``BaseAdaptation``,
    ``NoAdaptation``).

    Attributes every law has: ``params`` (``ArmParams``), ``estimate`` (k,),
    ``name`` and ``labels`` (k names of the estimates). Methods:
    ``feedforward(q, v, v_r, a_r)``, ``update(dt, q, v, v_r, a_r, s, sample)``,
    ``true_values(p, q, v)`` and the loop's fast path ``control_step``. A law
    supplies ``_step`` (its update from float64 arrays), which this base turns
    into ``update``, and its own ``control_step`` (one compiled call).
    """

    params: ArmParams
    estimate: np.ndarray

    # What the cached kernel constants were built from (identity, not equality:
    # rebinding a field rebuilds them); class-level defaults until first use.
    _geometry_of = _UNSET = object()
    _bounds_of = (_UNSET, _UNSET)

    def _geometry(self) -> tuple[float, float]:
        """(elbow sign, gravity angle in rad) of ``params``, rebuilt when it is rebound."""
        if self._geometry_of is not self.params:
            p = self.params
            self._geometry_of = p
            self._geometry_cache = (float(p.elbow_sign), float(p.gravity_angle))
        return self._geometry_cache

    def _update(self, dt: float, q, v, Y_r: np.ndarray, s,
                sample: PredictionSample | None) -> None:  # fmt: skip
        """``update`` given the regressor Y_r of the reference signals and a checked s."""
        dt = _period(dt)
        if sample is None:
            self._step(dt, q, v, Y_r, s, False, NO_SAMPLE)
        else:
            self._step(dt, q, v, Y_r, s, True, (_vec2("sample.q", sample.q),
                       _vec2("sample.v", sample.v), _vec2("sample.a", sample.a),
                       _vec2("sample.tau", sample.tau)))  # fmt: skip

    def control_step(self, ctrl, dt: float, q, v, des, measured: bool, sample) -> np.ndarray:
        """One control period in one compiled call: the control loop's fast path.

        eq. (9)-(11) with the current estimates (``ctrl``'s Lambda, K,
        switching), then this law's update on the prediction sample (used only
        if ``measured``): control's ``sliding_rows`` and ``torque_one`` and
        this law's regressor and update kernels, composed, in the order the
        public calls ``ctrl.sliding``, ``feedforward``, ``ctrl.torque`` and
        ``update`` make them (tests compare the two paths).

        Unchecked: every array must be C-contiguous float64 and finite, as the
        public methods would check. q, v (2,) the measured state (rad, rad/s);
        des (3, 2) desired q_d, q_d', q_d''; ``sample`` a tuple of four (2,)
        arrays (q, q', q'', tau) of the prediction sample (``NO_SAMPLE`` when
        there is none); dt (s) a float > 0.

        Returns:
            (2, 2): the commanded torque (N m) and s (rad/s); ``estimate`` is
            replaced by the updated one.

        Each law implements it as one call of its compiled period
        (``adaptation_kernels.*_control_step``), with no frame in between: it
        runs once per control period.
        """
        raise NotImplementedError


@dataclass
class PaperAdaptation(AdaptationLaw):
    """Eq. (18) over the ten matrix entries P (see module docstring).

    Attributes:
        params: used for nothing but the interface (the law is model-free).
        estimate: (10,) current P^ (kg m^2, N m s, N m).
        gamma: (10,) diagonal of Gamma^-1 (the paper: 0.0015).
        xi: (10,) diagonal of Xi (the paper: 0.001).
    """

    params: ArmParams
    estimate: np.ndarray
    gamma: np.ndarray = field(default_factory=lambda: np.full(10, PAPER_GAMMA))
    xi: np.ndarray = field(default_factory=lambda: np.full(10, PAPER_XI))
    name: str = "paper"
    labels: tuple[str, ...] = PAPER_LABELS

    def __post_init__(self) -> None:
        self.estimate = as_array("initial estimate (paper law)", self.estimate, (10,)).copy()
        if self.estimate.shape != (10,):
            raise ValueError(f"the paper law needs 10 initial estimates, got {self.estimate.shape}")
        self.gamma = _gain("gamma", self.gamma, 10)
        self.xi = _gain("xi", self.xi, 10)

    _gains_of = (None, None)

    def _gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The law's kernel constants: (Gamma^-1, Xi) diagonals (10,), rebuilt and
        checked whenever ``gamma`` or ``xi`` was rebound after construction."""
        if self._gains_of[0] is not self.gamma or self._gains_of[1] is not self.xi:
            self._gains_of = (self.gamma, self.xi)
            self._gains_cache = (np.ascontiguousarray(_gain("gamma", self.gamma, 10)),
                                 np.ascontiguousarray(_gain("xi", self.xi, 10)))  # fmt: skip
        return self._gains_cache

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """H^ q_r'' + C^ q_r' + G^ = S(q_r', q_r'') P^ (N m), eq. (11).

        q and q' do not enter the paper's regressor; they are checked all the
        same, as for the other laws (a bad state is an error, not ignored).
        """
        _vec2("q", q), _vec2("v", v)
        return paper_row(v_r, a_r) @ self.estimate

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """P^ += dt (-Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau)), eq. (18)."""
        self._update(dt, _vec2("q", q), _vec2("v", v), paper_row(v_r, a_r), _vec2("s", s), sample)

    def _step(self, dt: float, q, v, Y_r, s, measured: bool, sample) -> None:
        """``_update`` with the sample's (2,) float64 fields (``measured`` False: none)."""
        self.estimate = paper_update(self.estimate, self._gains(), Y_r, s, dt, measured, sample)

    def control_step(self, ctrl, dt: float, q, v, des, measured: bool, sample) -> np.ndarray:
        """``AdaptationLaw.control_step`` for this law: eq. (9)-(11), then eq. (18)."""
        out = np.empty((2, 2))
        self.estimate = paper_control_step(q, v, des, ctrl.kernel_constants, self.estimate,
                                           self._gains(), float(dt), measured, sample, out)
        return out

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The quantity P^ estimates at (q, q'): the paper's P (10,) for the true arm."""
        return dynamics.matrix_entries(p, q, v, form="paper")


@dataclass
class BaseAdaptation(AdaptationLaw):
    """Composite adaptive law over the base parameters theta (module docstring).

    Attributes:
        params: ``ArmParams`` whose geometry (gravity angle, elbow sign) the
            regressors use; its inertial values are never used.
        estimate: (5,) current theta^ (kg m^2 x3, N m x2).
        gamma: (5,) diagonal of the tracking gain Gamma (gradient law, and the
            initial RLS gain P(0) when ``rls``).
        xi: prediction-error weight (1 / (N m)^2 s, scalar); 0 turns the
            composite term off.
        rls: least-squares gain P(t) instead of the constant Gamma.
        forgetting: RLS forgetting factor per control step, in (0, 1]; 1 = none.
            Forgetting is bounded: it stops while trace(P) >= trace(Gamma), since
            plain forgetting winds P up (docs/equations.md#bounded-gain-forgetting).
        lower, upper: (5,) projection box for theta^ (drift protection).
        prediction: ``"acceleration"`` (the sample's Y(q, q', q'') and tau) or
            ``"filtered"`` (W and tau_f from the sample's q, q' and held tau;
            its q'' is ignored).
        filter_bandwidth: lambda of the filtered prediction (rad/s), > 0 and
            below the Nyquist rate pi / dt of the control period.
        restart_on_change: restart the gain (P = Gamma) and the filter when the
            change detector sees the prediction error jump (a new payload).

    State besides ``estimate`` and ``gain``: ``filter_state`` (2, 11), the
    filter's W, tau_f and carry (``filtered_regressor`` W (2, 5) and
    ``filtered_torque`` tau_f (2,) N m, as of the last sample), and
    ``monitor`` (5,), the change detector's (``restarts`` counts them).
    """

    params: ArmParams
    estimate: np.ndarray
    gamma: np.ndarray = field(default_factory=lambda: np.full(5, 1.0))
    xi: float = 1.0
    rls: bool = False
    forgetting: float = 1.0
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    name: str = "base"
    labels: tuple[str, ...] = BASE_LABELS
    prediction: str = "acceleration"
    filter_bandwidth: float = 10.0
    restart_on_change: bool = False
    gain: np.ndarray = field(init=False)
    _constants = None  # not a field: the kernels' constants (``_law_constants``)

    def __post_init__(self) -> None:
        self.estimate = as_array("initial estimate (base law)", self.estimate, (5,)).copy()
        if self.estimate.shape != (5,):
            raise ValueError(f"the base law needs 5 initial estimates, got {self.estimate.shape}")
        self.gamma = _gain("gamma", self.gamma, 5)
        self.xi = as_number("xi", self.xi, low=0.0, low_inclusive=True, what="a weight")
        # a bool, or 0 / 1; not "no" or None, which would silently mean True / False
        if isinstance(self.rls, (int, np.integer)) and not isinstance(self.rls, (bool, np.bool_)):
            self.rls = as_flag("rls", {0: False, 1: True}.get(int(self.rls), self.rls))
        self.rls = as_flag("rls", self.rls)
        forgetting = as_number("forgetting", self.forgetting, what="a factor in (0, 1]")
        if not 0.0 < forgetting <= 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting}")
        self.forgetting = forgetting
        if self.prediction not in PREDICTIONS:
            raise ValueError(f"prediction must be one of {PREDICTIONS}, got {self.prediction!r}")
        self.filter_bandwidth = _bandwidth(self.filter_bandwidth)
        self.lower = None if self.lower is None else as_array("lower", self.lower, (5,)).copy()
        self.upper = None if self.upper is None else as_array("upper", self.upper, (5,)).copy()
        self.gain = np.diag(self.gamma)
        self._gain0 = self.gain.copy()  # the gain a restart returns to
        self._trace0 = float(np.sum(self.gamma))
        self.estimate = project(self.estimate, *self._bounds())
        self.filter_state = np.zeros(STATE_SHAPE)
        self.monitor = np.zeros(5)

    @property
    def filtered_regressor(self) -> np.ndarray:
        """W (2, 5) of the last filtered sample (zeros before one, or unfiltered)."""
        return self.filter_state[:, W_COLUMNS].copy()

    @property
    def filtered_torque(self) -> np.ndarray:
        """tau_f (2,) N m of the last filtered sample (zeros before one, or unfiltered)."""
        return self.filter_state[:, TAU_COLUMN].copy()

    @property
    def restarts(self) -> int:
        """How many times the change detector has restarted the gain so far."""
        return int(self.monitor[4])

    def _bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The projection box as (5,) arrays for the kernels (an open side is +-inf),
        rebuilt and checked whenever ``lower`` or ``upper`` was rebound."""
        if self._bounds_of[0] is not self.lower or self._bounds_of[1] is not self.upper:
            lo, hi = np.full(5, -math.inf), np.full(5, math.inf)  # an open side
            if self.lower is not None:
                lo = np.ascontiguousarray(as_vector("lower", self.lower, 5))
            if self.upper is not None:
                hi = np.ascontiguousarray(as_vector("upper", self.upper, 5))
            if np.any(lo > hi):
                raise ValueError(f"parameter bounds: lower {lo} exceeds upper {hi}")
            self._bounds_of, self._bounds_cache = (self.lower, self.upper), (lo, hi)
        return self._bounds_cache

    def __setattr__(self, name: str, value) -> None:
        # A knob rebound after construction takes effect at the next call: the
        # kernels' constants are rebuilt then (``_law_constants``), not every period.
        object.__setattr__(self, name, value)
        if name in _LAW_KNOBS:
            object.__setattr__(self, "_constants", None)

    def _law_constants(self) -> np.ndarray:
        """The law's kernel constants, the (44,) array of ``base_law_constants``:
        (elbow sign, gravity angle), xi, rls, forgetting, trace0, lo, hi, filtered,
        filter bandwidth, restart, Gamma. Built once and again only after a knob
        (``_LAW_KNOBS``) was rebound. A new gain is one more entry there."""
        if self._constants is None:
            sign, gravity = self._geometry()
            self._constants = base_law_constants(
                sign, gravity, float(self.xi), bool(self.rls), float(self.forgetting),
                self._trace0, *self._bounds(), self.prediction == "filtered",
                float(self.filter_bandwidth), bool(self.restart_on_change), self._gain0,
            )
        return self._constants

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') theta^ (N m)."""
        return slotine_li_row(self.params, q, v, v_r, a_r) @ self.estimate

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """One control period of the composite law (module docstring).

        With ``prediction="filtered"`` the filter takes the sample's q, q' and
        tau (the torque held since the previous sample); without a sample it
        (re)starts at q, v. Raises ``ValueError`` if ``filter_bandwidth`` is not
        below the Nyquist rate pi / dt (rad/s).
        """
        Y_r = slotine_li_row(self.params, q, v, v_r, a_r)
        if self.prediction == "filtered" and not self.filter_bandwidth * _period(dt) < math.pi:
            raise ValueError(
                f"filter_bandwidth = {self.filter_bandwidth:g} rad/s is not below the Nyquist "
                f"rate pi / dt = {math.pi / _period(dt):g} rad/s of the control period dt"
            )
        self._update(dt, _vec2("q", q), _vec2("v", v), Y_r, _vec2("s", s), sample)

    def _step(self, dt: float, q, v, Y_r, s, measured: bool, sample) -> None:
        """``_update`` with the sample's (2,) float64 fields (``measured`` False: none)."""
        self.estimate, self.gain = base_update(
            self.estimate, self.gain, Y_r, s, dt, q, v, measured, sample, self._law_constants(),
            self.filter_state, self.monitor,
        )

    def control_step(self, ctrl, dt: float, q, v, des, measured: bool, sample) -> np.ndarray:
        """``AdaptationLaw.control_step`` for this law: eq. (9)-(11), then its update.

        With ``prediction="filtered"``, ``sample`` is (q, q', unused, tau held
        over the last period) and, when not ``measured``, the filter (re)starts
        at this call's q, v.
        """
        out = np.empty((2, 2))
        self.estimate, self.gain = base_control_step(
            q, v, des, ctrl.kernel_constants, self.estimate, self.gain, float(dt), measured,
            sample, self._law_constants(), self.filter_state, self.monitor, out,
        )
        return out

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The constant base parameters theta (5,) of the true arm ``p``."""
        return dynamics.base_parameters(p)


@dataclass
class NoAdaptation(AdaptationLaw):
    """Fixed base-parameter estimates theta^ (5,): the "none" law."""

    params: ArmParams
    estimate: np.ndarray
    name: str = "none"
    labels: tuple[str, ...] = BASE_LABELS

    def __post_init__(self) -> None:
        self.estimate = as_array("initial estimate (no adaptation)", self.estimate, (5,)).copy()

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') theta^ (N m)."""
        return slotine_li_row(self.params, q, v, v_r, a_r) @ self.estimate

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """Nothing: the estimates stay fixed (the arguments are checked as by the other laws)."""
        _period(dt)
        for name, x in (("q", q), ("v", v), ("v_r", v_r), ("a_r", a_r), ("s", s)):
            _vec2(name, x)

    def _step(self, dt: float, q, v, Y_r, s, measured: bool, sample) -> None:
        """Nothing (see ``update``)."""

    def control_step(self, ctrl, dt: float, q, v, des, measured: bool, sample) -> np.ndarray:
        """``AdaptationLaw.control_step`` for this law: eq. (9)-(11) with fixed estimates."""
        out = np.empty((2, 2))
        fixed_control_step(q, v, des, ctrl.kernel_constants, self.estimate, self._geometry(), out)
        return out

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The constant base parameters theta (5,) of the true arm ``p``."""
        return dynamics.base_parameters(p)


# The compiled kernels of this module are internal: the loop's building blocks.
__all__ = [
    "ADAPTATIONS",
    "BASE_LABELS",
    "NO_SAMPLE",
    "PAPER_GAMMA",
    "PAPER_LABELS",
    "PAPER_XI",
    "PREDICTIONS",
    "AdaptationLaw",
    "BaseAdaptation",
    "NoAdaptation",
    "PaperAdaptation",
    "PredictionSample",
    "paper_row",
    "slotine_li_row",
]
