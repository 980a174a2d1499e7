"""The sliding-mode tracking law, eq. (9)-(11) of the paper.

With q~ = q - q_d (docs/equations.md#sliding-mode-control):

    s     = q~' + Lambda q~                        sliding variable (rad/s)
    q_r'  = q_d' - Lambda q~                       reference velocity
    q_r'' = q_d'' - Lambda q~'                     reference acceleration
    tau   = H^ q_r'' + C^ q_r' + G^ - K w(s)       (eq. 11)

so that s = q' - q_r'. The feed-forward H^ q_r'' + C^ q_r' + G^ comes from an
adaptation law (``biarticular.adaptation``); this module owns s, the reference
signals and the switching term w(s):

* ``"sgn"``: w = sgn(s), the paper's law;
* ``"sat"``: w = sat(s / phi), a boundary layer of width phi (rad/s);
* ``"linear"``: w = s / phi, i.e. the Slotine-Li term -K_D s with
  K_D = K / phi (identical to ``"sat"`` inside the layer).

Discrete-time limit (docs/equations.md#discrete-time-boundary-layer). Inside the
linear zone, with an exact model, H s' + C s = -(K / phi) s. Sampled with a
zero-order hold of period dt, s_{k+1} ~ (I - dt H^-1 K / phi) s_k, which is
stable only when

    phi > K lambda_max(H^-1) dt / 2.                                 (*)

A thinner layer (or sgn, phi -> 0) chatters at about K lambda_max(H^-1) rad/s^2.
``default_phi`` returns (*) times a margin, with lambda_max(H^-1) taken over the
arm's joint range, so a scenario that only changes the control rate stays smooth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import dynamics
from ._jit import kernel
from ._validation import as_array, as_per, batch_shape
from .model import ArmParams

SWITCHING = ("sgn", "sat", "linear")

#: Default sliding-surface bandwidth Lambda (1/s), both joints. See docs/control.md.
DEFAULT_LAMBDA = 20.0
#: The paper's switching gain K = diag(20, 20) (N m).
DEFAULT_K = 20.0
#: Default margin over the discrete-stability bound (*) for phi.
DEFAULT_PHI_MARGIN = 1.5


def max_inverse_inertia(p: ArmParams, q_min, q_max, n: int = 721) -> float:
    """lambda_max(H(q)^-1) over the joint range (1 / (kg m^2)).

    H depends on the elbow angle only, so a grid of ``n`` elbow angles between
    the limits (plus the straight arm when it lies inside) is exact to the grid.
    """
    q_min = as_array("q_min", q_min, (2,))
    q_max = as_array("q_max", q_max, (2,))
    q2 = np.linspace(q_min[1], q_max[1], n)
    q = np.stack([np.zeros_like(q2), q2], axis=-1)
    eig_min = np.linalg.eigvalsh(dynamics.mass_matrix(p, q))[:, 0]
    if np.any(eig_min <= 0.0):
        raise ValueError("the mass matrix is not positive definite over the joint range")
    return float(1.0 / eig_min.min())


def default_phi(
    p: ArmParams,
    K,
    control_rate: float,
    q_min,
    q_max,
    margin: float = DEFAULT_PHI_MARGIN,
) -> np.ndarray:
    """Boundary-layer width phi = margin K lambda_max(H^-1) dt / 2 (rad/s), shape (2,).

    The discrete-stability bound (*) of the module docstring
    (docs/equations.md#discrete-time-boundary-layer)
    with dt = 1 / control_rate. Per joint K_i / phi_i is then the same, so the
    bound holds for the coupled 2 x 2 loop, not only joint by joint. A joint
    with K_i = 0 has no switching term and no bound: its phi_i is 1 rad/s, a
    width that only keeps w(s) = sat(s / phi) defined (K_i w = 0 whatever it is).
    """
    K = np.broadcast_to(as_array("K", K), (2,)).astype(float)
    if not control_rate > 0:
        raise ValueError(f"control_rate must be positive (Hz), got {control_rate}")
    if not margin > 1.0:
        raise ValueError(f"phi margin must be > 1 (it multiplies a stability bound), got {margin}")
    lam = max_inverse_inertia(p, q_min, q_max)
    return np.where(K > 0.0, margin * K * lam / (2.0 * control_rate), 1.0)


@dataclass(frozen=True)
class SlidingVariables:
    """Tracking errors and reference signals at one instant, all (2,).

    Attributes:
        q_err: q~ = q - q_d (rad).
        v_err: q~' (rad/s).
        s: sliding variable q~' + Lambda q~ (rad/s), eq. (9).
        v_r: reference velocity q_r' = q_d' - Lambda q~ (rad/s).
        a_r: reference acceleration q_r'' = q_d'' - Lambda q~' (rad/s^2).
    """

    q_err: np.ndarray
    v_err: np.ndarray
    s: np.ndarray
    v_r: np.ndarray
    a_r: np.ndarray


@dataclass(frozen=True)
class SlidingModeController:
    """Sliding-mode law tau = feed-forward - K w(s), eq. (9)-(11).

    Attributes:
        Lambda: (2,) sliding-surface bandwidth (1/s), diagonal of Lambda.
        K: (2,) switching gain (N m), diagonal of K; the paper: 20.
        switching: ``"sgn"`` | ``"sat"`` | ``"linear"`` (module docstring).
        phi: (2,) boundary-layer width (rad/s) for ``"sat"`` and ``"linear"``;
            ignored by ``"sgn"``. Use ``default_phi`` for the stable default.
        kernel_constants: what the compiled kernels take, one read-only
            (4, 2) float64 array read once per control step: rows Lambda
            (1/s), K (N m), phi (rad/s; NaN for sgn without one) and the index
            of ``switching`` in ``SWITCHING`` (twice, as a float). Set at
            construction (the controller is frozen).
    """

    Lambda: np.ndarray
    K: np.ndarray
    switching: str = "sat"
    phi: np.ndarray | None = None

    def __post_init__(self) -> None:
        lam = as_per("Lambda", self.Lambda, 2)
        K = as_per("K", self.K, 2)
        if np.any(lam <= 0):
            raise ValueError(f"Lambda must be positive (1/s), got {lam}")
        if np.any(K < 0):
            raise ValueError(f"K must be non-negative (N m), got {K}")
        if not (isinstance(self.switching, str) and self.switching in SWITCHING):
            raise ValueError(f"switching must be one of {SWITCHING}, got {self.switching!r}")
        phi = None
        if self.switching != "sgn":
            if self.phi is None:
                raise ValueError(f"switching={self.switching!r} needs phi (rad/s); see default_phi")
            phi = as_per("phi", self.phi, 2)
            if np.any(phi <= 0):
                raise ValueError(f"phi must be positive (rad/s), got {phi}")
        elif self.phi is not None:
            phi = as_per("phi", self.phi, 2)
        object.__setattr__(self, "Lambda", lam)
        object.__setattr__(self, "K", K)
        object.__setattr__(self, "phi", phi)
        # one float64 array, not a tuple: one argument for numba's dispatcher to
        # type at every control period (a tuple of arrays and an int costs 0.3 us more)
        constants = np.empty((4, 2))
        constants[0], constants[1] = lam, K
        constants[2] = phi if phi is not None else math.nan
        constants[3] = SWITCHING.index(self.switching)
        constants.setflags(write=False)
        object.__setattr__(self, "kernel_constants", constants)

    @property
    def K_D(self) -> np.ndarray:
        """(2,) equivalent linear gain K / phi (N m s) of ``"linear"`` / inside the layer."""
        if self.phi is None:
            return np.full(2, math.inf)
        return self.K / self.phi

    def sliding(self, q, v, q_d, v_d, a_d) -> SlidingVariables:
        """s, q_r', q_r'' of eq. (9)-(10) from the measured and desired states (2,).

        numpy, broadcasting over leading dimensions; ``sliding_rows`` is the same
        formula for one state, compiled, for the loop (numpy's per-call cost).

        Raises:
            ValueError: naming the argument: not numeric, not finite, not
                (..., 2), or batch shapes that do not broadcast.
        """
        q, v, q_d, v_d, a_d = (
            as_array(name, x, (2,))
            for name, x in (("q", q), ("v", v), ("q_d", q_d), ("v_d", v_d), ("a_d", a_d))
        )
        batch_shape(q, v, q_d, v_d, a_d, names=("q", "v", "q_d", "v_d", "a_d"))
        q_err = q - q_d
        v_err = v - v_d
        return SlidingVariables(
            q_err=q_err,
            v_err=v_err,
            s=v_err + self.Lambda * q_err,
            v_r=v_d - self.Lambda * q_err,
            a_r=a_d - self.Lambda * v_err,
        )

    def switching_term(self, s) -> np.ndarray:
        """K w(s) (N m), shape of s; the torque is feed-forward minus this."""
        if self.switching == "sgn":
            return self.K * np.sign(s)
        if self.switching == "sat":
            return self.K * np.clip(s / self.phi, -1.0, 1.0)
        return self.K * (s / self.phi)

    def torque(self, feedforward, s) -> np.ndarray:
        """tau = feed-forward - K w(s), eq. (11) (N m).

        numpy, any shape of s; ``torque_one`` is the same formula for one state,
        compiled, for the loop (numpy's per-call cost).

        Raises:
            ValueError: naming the argument: not numeric, not finite, not
                (..., 2), or batch shapes that do not broadcast.
        """
        feedforward, s = as_array("feedforward", feedforward, (2,)), as_array("s", s, (2,))
        batch_shape(feedforward, s, names=("feedforward", "s"))
        return feedforward - self.switching_term(s)


@kernel
def _sign(x: float) -> float:
    """``np.sign`` of one float: -1, 0 or 1, NaN for NaN."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0 if x == 0.0 else x  # NaN stays NaN


@kernel
def sliding_rows(q, v, q_d, v_d, a_d, lam) -> np.ndarray:
    """(5, 2) rows q~, q~', s, q_r', q_r'' of eq. (9)-(10) for one state (compiled).

    All arguments are (2,) float64 arrays (rad, rad/s, rad/s^2; lam in 1/s).
    Element by element, in the order of ``SlidingModeController.sliding``, the
    batched numpy form (two implementations: this one state at a time for the
    loop, where numpy's per-call cost would dominate).
    """
    out = np.empty((5, 2))
    for j in range(2):
        e = q[j] - q_d[j]
        de = v[j] - v_d[j]
        out[0, j] = e
        out[1, j] = de
        out[2, j] = de + lam[j] * e
        out[3, j] = v_d[j] - lam[j] * e
        out[4, j] = a_d[j] - lam[j] * de
    return out


@kernel
def torque_one(feedforward, s, K, phi, mode: int) -> np.ndarray:
    """tau = feed-forward - K w(s), eq. (11), for one state (compiled), (2,) N m.

    ``mode`` indexes ``SWITCHING`` (0 sgn, 1 sat, 2 linear); ``phi`` (2,) rad/s
    is unused by sgn. Same values as ``SlidingModeController.torque``, the numpy
    form for any shape (this one state at a time for the loop).
    """
    out = np.empty(2)
    for j in range(2):
        sj = s[j]
        if mode == 0:
            w = _sign(sj)
        else:
            w = sj / phi[j]
            if mode == 1:  # comparisons, not min/max: a NaN must stay NaN
                if w < -1.0:
                    w = -1.0
                elif w > 1.0:
                    w = 1.0
        out[j] = feedforward[j] - K[j] * w
    return out

# The compiled kernels of this module are internal: the loop's building blocks.
__all__ = [
    "DEFAULT_K",
    "DEFAULT_LAMBDA",
    "DEFAULT_PHI_MARGIN",
    "SWITCHING",
    "SlidingModeController",
    "SlidingVariables",
    "default_phi",
    "max_inverse_inertia",
]
