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
from ._jit import kernel
from ._validation import as_array, as_vector
from .control import sliding_rows, torque_one
from .model import ArmParams

ADAPTATIONS = ("paper", "base", "none")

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


def _period(dt) -> float:
    """The control period as a float (s), > 0; one float type keeps one compiled kernel."""
    if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
        raise ValueError(f"dt must be a number of seconds, got {dt!r}")
    dt = float(dt)
    if not (dt > 0.0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive, finite number of seconds, got {dt}")
    return dt


def _gain(name: str, value, k: int) -> np.ndarray:
    arr = np.broadcast_to(as_array(name, value), (k,)).astype(float)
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
    supplies ``_step`` (its update from float64 arrays) and ``_period`` (its
    compiled control period); this base turns them into the public calls.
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

    def _update(self, dt: float, Y_r: np.ndarray, s, sample: PredictionSample | None) -> None:
        """``update`` given the regressor Y_r of the reference signals and a checked s."""
        dt = _period(dt)
        if sample is None:
            self._step(dt, Y_r, s, False, NO_SAMPLE)
        else:
            self._step(dt, Y_r, s, True, (_vec2("sample.q", sample.q), _vec2("sample.v", sample.v),
                       _vec2("sample.a", sample.a), _vec2("sample.tau", sample.tau)))  # fmt: skip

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
        """
        out = np.empty((2, 2))
        self._period(out, q, v, des, ctrl.kernel_constants, float(dt), measured, sample)
        return out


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
        """H^ q_r'' + C^ q_r' + G^ = S(q_r', q_r'') P^ (N m), eq. (11)."""
        return paper_row(v_r, a_r) @ self.estimate

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """P^ += dt (-Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau)), eq. (18)."""
        self._update(dt, paper_row(v_r, a_r), _vec2("s", s), sample)

    def _step(self, dt: float, Y_r, s, measured: bool, sample) -> None:
        """``_update`` with the sample's (2,) float64 fields (``measured`` False: none)."""
        self.estimate = paper_update(self.estimate, self._gains(), Y_r, s, dt, measured, sample)

    def _period(self, out, q, v, des, ctrl, dt: float, measured: bool, sample) -> None:
        """The compiled period of ``AdaptationLaw.control_step`` for this law."""
        self.estimate = paper_control_step(q, v, des, ctrl, self.estimate, self._gains(), dt,
                                           measured, sample, out)  # fmt: skip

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
    gain: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.estimate = as_array("initial estimate (base law)", self.estimate, (5,)).copy()
        if self.estimate.shape != (5,):
            raise ValueError(f"the base law needs 5 initial estimates, got {self.estimate.shape}")
        self.gamma = _gain("gamma", self.gamma, 5)
        self.xi = float(as_array("xi", self.xi))
        if self.xi < 0:
            raise ValueError(f"xi must be non-negative, got {self.xi}")
        if not 0.0 < self.forgetting <= 1.0:
            raise ValueError(f"forgetting must be in (0, 1], got {self.forgetting}")
        self.lower = None if self.lower is None else as_array("lower", self.lower, (5,)).copy()
        self.upper = None if self.upper is None else as_array("upper", self.upper, (5,)).copy()
        self.gain = np.diag(self.gamma)
        self._trace0 = float(np.sum(self.gamma))
        self.estimate = _project(self.estimate, *self._bounds())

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

    def _law_constants(self) -> tuple:
        """The law's kernel constants, one tuple: ((elbow sign, gravity angle), xi, rls,
        forgetting, trace0, lo, hi), unpacked in one line by ``base_update``. Read at
        each call, so that a knob set after construction takes effect (and one
        float / bool type keeps one compiled kernel). A new gain is one more entry
        here and in that line."""
        return (self._geometry(), float(self.xi), bool(self.rls), float(self.forgetting),
                self._trace0, *self._bounds())  # fmt: skip

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') theta^ (N m)."""
        return slotine_li_row(self.params, q, v, v_r, a_r) @ self.estimate

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """One control period of the composite law (module docstring)."""
        self._update(dt, slotine_li_row(self.params, q, v, v_r, a_r), _vec2("s", s), sample)

    def _step(self, dt: float, Y_r, s, measured: bool, sample) -> None:
        """``_update`` with the sample's (2,) float64 fields (``measured`` False: none)."""
        self.estimate, self.gain = base_update(
            self.estimate, self.gain, Y_r, s, dt, measured, sample, self._law_constants()
        )

    def _period(self, out, q, v, des, ctrl, dt: float, measured: bool, sample) -> None:
        """The compiled period of ``AdaptationLaw.control_step`` for this law."""
        self.estimate, self.gain = base_control_step(
            q, v, des, ctrl, self.estimate, self.gain, dt, measured, sample,
            self._law_constants(), out,
        )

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
        """Nothing: the estimates stay fixed."""

    def _step(self, dt: float, Y_r, s, measured: bool, sample) -> None:
        """Nothing (see ``update``)."""

    def _period(self, out, q, v, des, ctrl, dt: float, measured: bool, sample) -> None:
        """The compiled period of ``AdaptationLaw.control_step`` for this law."""
        fixed_control_step(q, v, des, ctrl, self.estimate, self._geometry(), out)

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The constant base parameters theta (5,) of the true arm ``p``."""
        return dynamics.base_parameters(p)


# ------------------------------------------------------------------ kernels
# The single-state arithmetic of the laws, compiled (biarticular._jit): one
# implementation, used by the public methods and by the control loop alike.

#: The prediction sample (q, q', q'', tau) of ``control_step`` when there is none.
NO_SAMPLE = (np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))


@kernel
def slotine_li_kernel(sign: float, gravity_angle: float, q, v, v_r, a_r) -> np.ndarray:
    """Y_r(q, q', q_r', q_r'') (2, 5) of one state, (2,) float64 inputs (compiled).

    ``dynamics.slotine_li_regressor`` for one state, in the arm's own joint
    convention (``sign`` = elbow sign; gravity angle in rad).
    """
    q1, q2 = q[0], sign * q[1]
    v1, v2 = v[0], sign * v[1]
    r1, r2 = v_r[0], sign * v_r[1]
    b1, b2 = a_r[0], sign * a_r[1]
    c, s = math.cos(q2), math.sin(q2)
    g1 = math.cos(q1 + gravity_angle)
    g12 = math.cos(q1 + q2 + gravity_angle)
    Y = np.zeros((2, 5))
    Y[0, 0] = b1
    Y[0, 1] = c * (2.0 * b1 + b2) - s * (v2 * r1 + (v1 + v2) * r2)
    Y[0, 2] = b2
    Y[0, 3] = g1
    Y[0, 4] = g12
    Y[1, 1] = sign * (c * b1 + s * v1 * r1)
    Y[1, 2] = sign * (b1 + b2)
    Y[1, 4] = sign * g12
    return Y


@kernel
def paper_kernel(v, a) -> np.ndarray:
    """S(q', q'') (2, 10) of eq. (13) for one state, (2,) float64 inputs (compiled)."""
    S = np.zeros((2, 10))
    S[0, 0], S[0, 1], S[0, 4], S[0, 5], S[0, 8] = a[0], a[1], v[0], v[1], 1.0
    S[1, 2], S[1, 3], S[1, 6], S[1, 7], S[1, 9] = a[0], a[1], v[0], v[1], 1.0
    return S


@kernel
def _row_dot(M, i: int, x) -> float:
    """M[i] . x for a row of a small matrix."""
    acc = 0.0
    for j in range(x.shape[0]):
        acc += M[i, j] * x[j]
    return acc


@kernel
def paper_update(est, gains, Y_r, s, dt: float, measured: bool, sample) -> np.ndarray:
    """P^ + dt (-Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau)), eq. (18) (compiled), (10,).

    ``gains`` = (Gamma^-1, Xi) diagonals (10,); ``sample`` = (q, q', q'', tau)
    of the prediction sample, used if ``measured``.
    """
    gamma, xi = gains
    _, v, a, tau = sample
    n = est.shape[0]
    rate = np.empty(n)
    for i in range(n):
        rate[i] = -gamma[i] * (Y_r[0, i] * s[0] + Y_r[1, i] * s[1])
    if measured:
        S = paper_kernel(v, a)
        e0 = _row_dot(S, 0, est) - tau[0]
        e1 = _row_dot(S, 1, est) - tau[1]
        for i in range(n):
            rate[i] -= 2.0 * xi[i] * (S[0, i] * e0 + S[1, i] * e1)
    out = np.empty(n)
    for i in range(n):
        out[i] = est[i] + dt * rate[i]
    return out


@kernel
def _project(theta, lo, hi) -> np.ndarray:
    """theta clipped to [lo, hi] elementwise (a NaN stays NaN: comparisons only)."""
    out = theta.copy()
    for i in range(out.shape[0]):
        if out[i] < lo[i]:
            out[i] = lo[i]
        if out[i] > hi[i]:
            out[i] = hi[i]
    return out


@kernel
def base_update(est, gain, Y_r, s, dt: float, measured: bool, sample, law):
    """One period of the composite base-parameter law (module docstring), compiled.

    ``sample`` = (q, q', q'', tau) of the prediction sample, used if
    ``measured``; ``law`` = ``BaseAdaptation._law_constants()``.

    Returns (theta^ (5,), gain (5, 5)): the tracking step -dt Gamma Y_r^T s, the
    prediction-error step on the sample when ``measured`` (gradient, or the
    discrete RLS with weight 2 xi dt and bounded forgetting), then the
    projection onto [lo, hi].
    """
    geometry, xi, rls, forgetting, trace0, lo, hi = law
    sign, gravity_angle = geometry
    q, v, a, tau = sample
    n = est.shape[0]
    ys = np.empty(n)
    for j in range(n):
        ys[j] = Y_r[0, j] * s[0] + Y_r[1, j] * s[1]
    theta = np.empty(n)
    for i in range(n):
        theta[i] = est[i] - dt * _row_dot(gain, i, ys)
    P = gain
    if measured and xi > 0.0:
        Y = slotine_li_kernel(sign, gravity_angle, q, v, v, a)
        e0 = tau[0] - _row_dot(Y, 0, est)  # a priori error: explicit Euler
        e1 = tau[1] - _row_dot(Y, 1, est)
        if rls:
            # Discrete RLS with measurement weight w = 2 xi dt: the exact
            # discretisation of P' = -2 xi P Y^T Y P, unconditionally stable
            # whatever |Y|^2 dt (unlike the explicit gradient step).
            shift = 1.0 / (2.0 * xi * dt)
            PYt = np.empty((n, 2))
            for i in range(n):
                PYt[i, 0] = _row_dot(gain, i, Y[0])
                PYt[i, 1] = _row_dot(gain, i, Y[1])
            m00 = m01 = m10 = m11 = 0.0
            for j in range(n):
                m00 += Y[0, j] * PYt[j, 0]
                m01 += Y[0, j] * PYt[j, 1]
                m10 += Y[1, j] * PYt[j, 0]
                m11 += Y[1, j] * PYt[j, 1]
            m00 += shift
            m11 += shift
            det = m00 * m11 - m01 * m10
            i00, i01, i10, i11 = m11 / det, -m01 / det, -m10 / det, m00 / det
            K = np.empty((n, 2))
            for i in range(n):
                K[i, 0] = PYt[i, 0] * i00 + PYt[i, 1] * i10
                K[i, 1] = PYt[i, 0] * i01 + PYt[i, 1] * i11
                theta[i] += K[i, 0] * e0 + K[i, 1] * e1
            P = np.empty((n, n))
            for i in range(n):
                for j in range(n):
                    P[i, j] = gain[i, j] - (K[i, 0] * PYt[j, 0] + K[i, 1] * PYt[j, 1])
            trace = 0.0
            for i in range(n):
                trace += P[i, i]
                for j in range(i):
                    sym = 0.5 * (P[i, j] + P[j, i])
                    P[i, j] = sym
                    P[j, i] = sym
            # Bounded-gain forgetting (Slotine & Li 1991, §8.7): forget only
            # while the gain is below its initial size, so that directions the
            # trajectory does not excite cannot wind P up
            # (docs/equations.md#bounded-gain-forgetting).
            if forgetting < 1.0 and trace < trace0:
                for i in range(n):
                    for j in range(n):
                        P[i, j] /= forgetting
        else:
            ye = np.empty(n)
            for j in range(n):
                ye[j] = Y[0, j] * e0 + Y[1, j] * e1
            for i in range(n):
                theta[i] += dt * 2.0 * xi * _row_dot(gain, i, ye)
    return _project(theta, lo, hi), P


# One control period in one compiled call: eq. (9)-(11), then the update. Each
# composes the kernels above and control's, in the order a loop calling them one
# by one would use (tests/test_simulation_speedups.py compares the two paths).


@kernel
def _command(Y_r, est, rows, ctrl, out) -> None:
    """out[0] = Y_r est - K w(s) (eq. 11, N m), out[1] = s (rad/s) from ``rows``."""
    ff = np.empty(2)
    ff[0] = _row_dot(Y_r, 0, est)
    ff[1] = _row_dot(Y_r, 1, est)
    tau = torque_one(ff, rows[2], ctrl[1], ctrl[2], ctrl[3])
    out[0, 0], out[0, 1] = tau[0], tau[1]
    out[1, 0], out[1, 1] = rows[2, 0], rows[2, 1]


@kernel
def base_control_step(q, v, des, ctrl, est, gain, dt: float, measured: bool, sample, law, out):
    """Base law: command into ``out`` (2, 2), returns the updated (theta^, gain).

    ``ctrl`` = ``SlidingModeController.kernel_constants``, ``law`` =
    ``BaseAdaptation._law_constants()``.
    """
    rows = sliding_rows(q, v, des[0], des[1], des[2], ctrl[0])
    geometry = law[0]  # (elbow sign, gravity angle)
    Y_r = slotine_li_kernel(geometry[0], geometry[1], q, v, rows[3], rows[4])
    _command(Y_r, est, rows, ctrl, out)
    return base_update(est, gain, Y_r, rows[2], dt, measured, sample, law)


@kernel
def paper_control_step(q, v, des, ctrl, est, gains, dt: float, measured: bool, sample, out):
    """Paper law, eq. (18): command into ``out`` (2, 2), returns the updated P^."""
    rows = sliding_rows(q, v, des[0], des[1], des[2], ctrl[0])
    Y_r = paper_kernel(rows[3], rows[4])
    _command(Y_r, est, rows, ctrl, out)
    return paper_update(est, gains, Y_r, rows[2], dt, measured, sample)


@kernel
def fixed_control_step(q, v, des, ctrl, est, geometry, out) -> None:
    """Fixed estimates: the command into ``out`` (2, 2); geometry = (elbow sign,
    gravity angle)."""
    rows = sliding_rows(q, v, des[0], des[1], des[2], ctrl[0])
    Y_r = slotine_li_kernel(geometry[0], geometry[1], q, v, rows[3], rows[4])
    _command(Y_r, est, rows, ctrl, out)


# The compiled kernels of this module are internal: the loop's building blocks.
__all__ = [
    "ADAPTATIONS",
    "BASE_LABELS",
    "NO_SAMPLE",
    "PAPER_GAMMA",
    "PAPER_LABELS",
    "PAPER_XI",
    "AdaptationLaw",
    "BaseAdaptation",
    "NoAdaptation",
    "PaperAdaptation",
    "PredictionSample",
    "paper_row",
    "slotine_li_row",
]
