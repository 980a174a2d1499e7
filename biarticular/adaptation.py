"""Adaptation laws: the estimates behind the controller's feed-forward.

Each law holds an estimate vector, gives the feed-forward
H^ q_r'' + C^ q_r' + G^ of eq. (11) and updates the estimate once per control
period dt (explicit Euler of the continuous-time law, except the RLS step, which
is the exact discrete recursive least squares).

* ``PaperAdaptation`` ("paper"), eq. (12) + (17) = (18) over the ten matrix
  entries P = [H11 H12 H21 H22 C11 C12 C21 C22 G1 G2] (EQUATIONS.md §5):

      P^' = -Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau),   Y_r = S(q_r', q_r''),
      S = S(q', q'') at the measured acceleration, tau the applied torque.

  Gamma^-1 = 0.0015 I and Xi = 0.001 I in the paper. The entries move with the
  posture, so this law chases time-varying targets.

* ``BaseAdaptation`` ("base"): the classical law over the five constant base
  parameters theta (EQUATIONS.md §3) with the Slotine-Li regressor and the same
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
from ._validation import as_array
from .model import ArmParams

ADAPTATIONS = ("paper", "base", "none")

#: The paper's gains (§6.3): Gamma^-1 = 0.0015 I_10, Xi = 0.001 I_10.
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
    """Single-state fast path of ``dynamics.slotine_li_regressor`` (2, 5).

    Plain ``math`` on one (2,) state: the control loop evaluates this twice per
    period, and the batched version's checks cost ~50 us a call. The tests
    compare both to machine precision.
    """
    sign = p.elbow_sign
    q1, q2 = float(q[0]), sign * float(q[1])
    v1, v2 = float(v[0]), sign * float(v[1])
    r1, r2 = float(v_r[0]), sign * float(v_r[1])
    b1, b2 = float(a_r[0]), sign * float(a_r[1])
    c, s = math.cos(q2), math.sin(q2)
    g1 = math.cos(q1 + p.gravity_angle)
    g12 = math.cos(q1 + q2 + p.gravity_angle)
    return np.array(
        [
            [b1, c * (2.0 * b1 + b2) - s * (v2 * r1 + (v1 + v2) * r2), b2, g1, g12],
            [0.0, sign * (c * b1 + s * v1 * r1), sign * (b1 + b2), 0.0, sign * g12],
        ]
    )


def paper_row(v, a) -> np.ndarray:
    """Single-state fast path of ``dynamics.paper_regressor`` (2, 10)."""
    a1, a2, v1, v2 = float(a[0]), float(a[1]), float(v[0]), float(v[1])
    return np.array(
        [
            [a1, a2, 0.0, 0.0, v1, v2, 0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, a1, a2, 0.0, 0.0, v1, v2, 0.0, 1.0],
        ]
    )


def _gain(name: str, value, k: int) -> np.ndarray:
    arr = np.broadcast_to(as_array(name, value), (k,)).astype(float)
    if np.any(arr < 0):
        raise ValueError(f"{name} must be non-negative, got {arr}")
    return arr


@dataclass
class PaperAdaptation:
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

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """H^ q_r'' + C^ q_r' + G^ = S(q_r', q_r'') P^ (N m), eq. (11)."""
        return self._regressor(q, v, v_r, a_r) @ self.estimate

    def _regressor(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r = S(q_r', q_r'') (2, 10): shared by ``feedforward`` and ``update``."""
        return paper_row(v_r, a_r)

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """P^ += dt (-Gamma^-1 Y_r^T s - 2 Xi S^T (S P^ - tau)), eq. (18)."""
        self._update(dt, self._regressor(q, v, v_r, a_r), s, sample)

    def _update(self, dt: float, Y_r: np.ndarray, s, sample: PredictionSample | None) -> None:
        """``update`` given Y_r = ``_regressor(q, v, v_r, a_r)`` (a loop computes it once)."""
        rate = -self.gamma * (Y_r.T @ s)
        if sample is not None:
            S = paper_row(sample.v, sample.a)
            rate -= 2.0 * self.xi * (S.T @ (S @ self.estimate - sample.tau))
        self.estimate = self.estimate + dt * rate

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The quantity P^ estimates at (q, q'): the paper's P (10,) for the true arm."""
        return dynamics.matrix_entries(p, q, v, form="paper")


@dataclass
class BaseAdaptation:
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
            plain forgetting winds up and diverges (EQUATIONS.md §8).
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
        if self.lower is not None and self.upper is not None and np.any(self.lower > self.upper):
            raise ValueError(f"parameter bounds: lower {self.lower} exceeds upper {self.upper}")
        self.gain = np.diag(self.gamma)
        self._trace0 = float(np.sum(self.gamma))
        self._project()

    def _project(self) -> None:
        # np.minimum / np.maximum: the values of np.clip without its Python-level overhead.
        if self.lower is not None:
            self.estimate = np.maximum(self.estimate, self.lower)
        if self.upper is not None:
            self.estimate = np.minimum(self.estimate, self.upper)

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') theta^ (N m)."""
        return self._regressor(q, v, v_r, a_r) @ self.estimate

    def _regressor(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') (2, 5): shared by ``feedforward`` and ``update``."""
        return slotine_li_row(self.params, q, v, v_r, a_r)

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """One control period of the composite law (module docstring)."""
        self._update(dt, self._regressor(q, v, v_r, a_r), s, sample)

    def _update(self, dt: float, Y_r: np.ndarray, s, sample: PredictionSample | None) -> None:
        """``update`` given Y_r = ``_regressor(q, v, v_r, a_r)`` (a loop computes it once)."""
        theta = self.estimate - dt * (self.gain @ (Y_r.T @ s))
        if sample is not None and self.xi > 0.0:
            Y = slotine_li_row(self.params, sample.q, sample.v, sample.v, sample.a)
            err = sample.tau - Y @ self.estimate  # a priori error: explicit Euler
            if self.rls:
                # Discrete RLS with measurement weight w = 2 xi dt: the exact
                # discretisation of P' = -2 xi P Y^T Y P, unconditionally stable
                # whatever |Y|^2 dt (unlike the explicit gradient step).
                w = 2.0 * self.xi * dt
                PYt = self.gain @ Y.T
                k_gain = PYt @ _inv2(Y @ PYt, 1.0 / w)
                theta = theta + k_gain @ err
                P = self.gain - k_gain @ PYt.T
                P = 0.5 * (P + P.T)
                # Bounded-gain forgetting (Slotine & Li 1991, §8.7): forget only
                # while the gain is below its initial size, so that directions the
                # trajectory does not excite cannot wind P up (EQUATIONS.md §8).
                if self.forgetting < 1.0 and np.trace(P) < self._trace0:
                    P = P / self.forgetting
                self.gain = P
            else:
                theta = theta + dt * 2.0 * self.xi * (self.gain @ (Y.T @ err))
        self.estimate = theta
        self._project()

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The constant base parameters theta (5,) of the true arm ``p``."""
        return dynamics.base_parameters(p)


@dataclass
class NoAdaptation:
    """Fixed base-parameter estimates theta^ (5,): the "none" law."""

    params: ArmParams
    estimate: np.ndarray
    name: str = "none"
    labels: tuple[str, ...] = BASE_LABELS

    def __post_init__(self) -> None:
        self.estimate = as_array("initial estimate (no adaptation)", self.estimate, (5,)).copy()

    def feedforward(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') theta^ (N m)."""
        return self._regressor(q, v, v_r, a_r) @ self.estimate

    def _regressor(self, q, v, v_r, a_r) -> np.ndarray:
        """Y_r(q, q', q_r', q_r'') (2, 5)."""
        return slotine_li_row(self.params, q, v, v_r, a_r)

    def update(self, dt: float, q, v, v_r, a_r, s, sample: PredictionSample | None) -> None:
        """Nothing: the estimates stay fixed."""

    def _update(self, dt: float, Y_r: np.ndarray, s, sample: PredictionSample | None) -> None:
        """Nothing (see ``update``)."""

    def true_values(self, p: ArmParams, q, v) -> np.ndarray:
        """The constant base parameters theta (5,) of the true arm ``p``."""
        return dynamics.base_parameters(p)


def _inv2(M: np.ndarray, shift: float = 0.0) -> np.ndarray:
    """Inverse of the 2 x 2 matrix M + shift I (symmetric positive definite here).

    The shift is added to the diagonal in floats: the values of
    ``M + shift * np.eye(2)`` without building the identity.
    """
    (a, b), (c, d) = M.tolist()
    a, d = shift + a, shift + d
    return np.array([[d, -b], [-c, a]]) / (a * d - b * c)


AdaptationLaw = PaperAdaptation | BaseAdaptation | NoAdaptation
