"""Closed-form rigid-body dynamics of the planar two-link arm (eq. 1-8 of the paper).

    H(q) q'' + C(q, q') q' + G(q) = tau                                (eq. 1)

All functions are pure functions of ``ArmParams`` and arrays. Joint vectors have
shape ``(..., 2)``: any leading batch dimensions broadcast, so one call can
evaluate a million states. Units: rad, rad/s, rad/s^2, N m, kg m^2.

Elbow axes antiparallel to the shoulder axis (``p.elbow_sign = -1``) are handled
by evaluating the equations in the canonical coordinates (q1, s q2) and mapping
back with T = diag(1, s): H = T H_c T, C = T C_c T, G = T G_c, Y = T Y_c.

Pinocchio is the ground truth; ``biarticular.verify`` and the tests check every
function here against it.
"""

from __future__ import annotations

import numpy as np

from ._validation import as_array, batch_shape
from .model import ArmParams

__all__ = [
    "base_parameters",
    "base_regressor",
    "coriolis_matrix",
    "gravity_torque",
    "inverse_dynamics",
    "mass_matrix",
    "mass_matrix_derivative",
    "matrix_entries",
    "paper_regressor",
    "slotine_li_regressor",
]

CORIOLIS_FORMS = ("paper", "christoffel")


def _joint(name: str, x) -> np.ndarray:
    return as_array(name, x, (2,))


def _cos_sin(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cos x, sin x) from t = tan(x / 2): cos = (1 - t^2) / (1 + t^2), sin = 2t / (1 + t^2).

    Why: numpy's float64 cos and sin call libm element by element on common
    builds while tan is vectorised, so one tan and a few multiplications are
    about 6 times faster than cos and sin over a batch. The absolute error is
    within 2.3e-16 (tested against np.cos/np.sin, including x = +-pi, where
    tan(x / 2) is about 1.6e16 and nothing overflows).
    """
    t = np.tan(0.5 * x)
    t2 = t * t
    d = 1.0 / (1.0 + t2)
    return (1.0 - t2) * d, 2.0 * t * d


def _gravity_cosines(p: ArmParams, q1, c2, s2) -> tuple[np.ndarray, np.ndarray]:
    """cos(q1 + phi) and cos(q1 + q2 + phi), the second by angle addition."""
    c1, s1 = _cos_sin(q1 + p.gravity_angle)
    return c1, c1 * c2 - s1 * s2


def _check_params(p) -> None:
    if not isinstance(p, ArmParams):
        hint = " (use arm.params)" if hasattr(p, "params") else ""
        raise TypeError(f"p must be an ArmParams{hint}, got {type(p).__name__}")


def _batch(**arrays: np.ndarray) -> tuple:
    """Common batch shape of joint vectors, with a ValueError naming them if none."""
    return batch_shape(*arrays.values(), trailing=1, names=tuple(arrays))


def _elbow_transform(p: ArmParams, x: np.ndarray) -> np.ndarray:
    """T x with T = diag(1, elbow_sign), for (..., 2) joint vectors.

    T is its own inverse: it maps q, v, a to the canonical coordinates
    (x1, s x2) and canonical torques back to the arm's.
    """
    if p.elbow_sign == 1.0:
        return x
    return x * np.array([1.0, p.elbow_sign])


def _apply_sign_matrix(p: ArmParams, M: np.ndarray) -> np.ndarray:
    """T M T for (..., 2, 2) matrices."""
    if p.elbow_sign == 1.0:
        return M
    t = np.array([1.0, p.elbow_sign])
    return M * t[:, None] * t[None, :]


def mass_matrix(p: ArmParams, q) -> np.ndarray:
    """Joint-space inertia matrix H(q), eq. (2), shape (..., 2, 2), kg m^2.

        H11 = J1 + J2 + m2 d1^2 + 2 m2 d1 c2 cos q2
        H12 = H21 = J2 + m2 d1 c2 cos q2
        H22 = J2

    with J_i = m_i c_i^2 + I_i (the paper prints m_i d_i^2;
    docs/equations.md#inertia-matrix).
    """
    _check_params(p)
    q = _elbow_transform(p, _joint("q", q))
    k = p.m2 * p.d1 * p.c2 * np.cos(q[..., 1])
    H = np.empty(q.shape[:-1] + (2, 2))
    H[..., 0, 0] = p.J1 + p.J2 + p.m2 * p.d1**2 + 2.0 * k
    H[..., 0, 1] = H[..., 1, 0] = p.J2 + k
    H[..., 1, 1] = p.J2
    return _apply_sign_matrix(p, H)


def mass_matrix_derivative(p: ArmParams, q, v) -> np.ndarray:
    """Time derivative H'(q, q') = sum_j dH/dq_j q'_j, shape (..., 2, 2), kg m^2/s."""
    _check_params(p)
    q = _elbow_transform(p, _joint("q", q))
    v = _elbow_transform(p, _joint("v", v))
    h = p.m2 * p.d1 * p.c2 * np.sin(q[..., 1])
    shape = _batch(q=q, v=v)
    dH = np.zeros(shape + (2, 2))
    dH[..., 0, 0] = -2.0 * h * v[..., 1]
    dH[..., 0, 1] = dH[..., 1, 0] = -h * v[..., 1]
    return _apply_sign_matrix(p, dH)


def coriolis_matrix(p: ArmParams, q, v, form: str = "paper") -> np.ndarray:
    """Coriolis/centrifugal matrix C(q, q'), shape (..., 2, 2), N m s.

    With h = m2 d1 c2 sin q2:

    * ``form="paper"`` (eq. 2 as printed): C11 = -2 h q2', C12 = -h q2',
      C21 = h q1', C22 = 0. Its product C q' is the true Coriolis/centrifugal
      torque, but H' - 2C is *not* skew-symmetric.
    * ``form="christoffel"`` (Christoffel symbols of the first kind, what
      Pinocchio's computeCoriolisMatrix returns): C11 = -h q2',
      C12 = -h (q1' + q2'), C21 = h q1', C22 = 0; H' - 2C is skew-symmetric,
      the property the adaptive law's Lyapunov proof uses.
    """
    _check_params(p)
    if not (isinstance(form, str) and form in CORIOLIS_FORMS):
        raise ValueError(f"form must be one of {CORIOLIS_FORMS}, got {form!r}")
    q = _elbow_transform(p, _joint("q", q))
    v = _elbow_transform(p, _joint("v", v))
    h = p.m2 * p.d1 * p.c2 * np.sin(q[..., 1])
    shape = _batch(q=q, v=v)
    C = np.zeros(shape + (2, 2))
    v1, v2 = v[..., 0], v[..., 1]
    if form == "paper":
        C[..., 0, 0] = -2.0 * h * v2
        C[..., 0, 1] = -h * v2
    else:
        C[..., 0, 0] = -h * v2
        C[..., 0, 1] = -h * (v1 + v2)
    C[..., 1, 0] = h * v1
    return _apply_sign_matrix(p, C)


def gravity_torque(p: ArmParams, q) -> np.ndarray:
    """Gravity torque G(q), eq. (2), shape (..., 2), N m.

        G1 = g (m1 c1 + m2 d1) cos(q1 + phi) + g m2 c2 cos(q1 + q2 + phi)
        G2 = g m2 c2 cos(q1 + q2 + phi)

    phi = ``p.gravity_angle`` (0 for the project's arm: q = 0 horizontal).
    """
    _check_params(p)
    q = _elbow_transform(p, _joint("q", q))
    a1 = q[..., 0] + p.gravity_angle
    a12 = a1 + q[..., 1]
    G = np.empty(q.shape)
    g2 = p.g * p.m2 * p.c2 * np.cos(a12)
    G[..., 0] = p.g * (p.m1 * p.c1 + p.m2 * p.d1) * np.cos(a1) + g2
    G[..., 1] = g2
    return _elbow_transform(p, G)


def inverse_dynamics(p: ArmParams, q, v, a) -> np.ndarray:
    """Joint torque tau = H(q) a + C(q, v) v + G(q), eq. (1), shape (..., 2), N m.

    Evaluated as Y(q, v, a) theta written out (one pass over the batch, no
    intermediate matrices), which is what makes the batched call fast.
    """
    _check_params(p)
    q, v, a = _joint("q", q), _joint("v", v), _joint("a", a)
    shape = _batch(q=q, v=v, a=a)
    # at least 2-d, so that the in-place ufuncs below always get arrays
    q, v, a = (np.atleast_2d(_elbow_transform(p, x)) for x in (q, v, a))
    th = base_parameters(p)
    q1, q2, v1, v2, a1, a2 = q[..., 0], q[..., 1], v[..., 0], v[..., 1], a[..., 0], a[..., 1]
    # in-place arithmetic: a batch of 1e5 states is memory-bound, and every
    # temporary array costs as much as a multiplication. The accumulators
    # tau1, tau2 and the centrifugal terms get the full broadcast shape first
    # (np.multiply(..., out=)), so that any of q, v, a may have the smaller
    # batch; the operations and their order are those of the formula.
    full = np.broadcast_shapes(q1.shape, v1.shape, a1.shape)
    c2, s2 = _cos_sin(q2)
    g1, g12 = _gravity_cosines(p, q1, c2, s2)
    kc = c2
    kc *= th[1]
    ks = s2
    ks *= th[1]
    g12 *= th[4]
    g1 *= th[3]
    h12 = kc + th[2]
    tau1 = np.multiply(2.0, kc, out=np.empty(full))
    tau1 += th[0]
    tau1 *= a1
    tau1 += h12 * a2
    centrifugal = 2.0 * v1
    centrifugal += v2
    centrifugal *= v2
    centrifugal = np.multiply(centrifugal, ks, out=np.empty(np.broadcast_shapes(v1.shape, full)))
    tau1 -= centrifugal
    tau1 += g1
    tau1 += g12
    tau2 = np.multiply(h12, a1, out=np.empty(full))
    tau2 += th[2] * a2
    centrifugal = np.multiply(v1, v1, out=np.empty(full))
    centrifugal *= ks
    tau2 += centrifugal
    tau2 += g12
    tau = np.stack(np.broadcast_arrays(tau1, tau2), axis=-1).reshape(shape + (2,))
    return _elbow_transform(p, tau)


def matrix_entries(p: ArmParams, q, v, form: str = "paper") -> np.ndarray:
    """The paper's "parameter" vector P, eq. (3)-(4), shape (..., 10).

        P = [H11 H12 H21 H22 | C11 C12 C21 C22 | G1 G2]

    These are matrix *entries*: they change with the posture (q) and, for C,
    with the velocity. ``paper_regressor(v, a) @ P`` is the inverse dynamics.
    """
    _check_params(p)
    if not (isinstance(form, str) and form in CORIOLIS_FORMS):
        raise ValueError(f"form must be one of {CORIOLIS_FORMS}, got {form!r}")
    q, v = _joint("q", q), _joint("v", v)
    shape = _batch(q=q, v=v)
    q, v = _elbow_transform(p, q), _elbow_transform(p, v)
    th = base_parameters(p)
    q1, q2, v1, v2 = q[..., 0], q[..., 1], v[..., 0], v[..., 1]
    c2, s2 = _cos_sin(q2)
    g1, g12 = _gravity_cosines(p, q1, c2, s2)
    kc, h = th[1] * c2, th[1] * s2
    g12 = th[4] * g12
    # entry-major (10, ...) for contiguous writes, returned as a (..., 10) view
    P = np.empty((10, *shape))
    P[0] = th[0] + 2.0 * kc
    P[1] = P[2] = th[2] + kc
    P[3] = th[2]
    P[4] = (-2.0 if form == "paper" else -1.0) * h * v2
    P[5] = -h * v2 if form == "paper" else -h * (v1 + v2)
    P[6] = h * v1
    P[7] = 0.0
    P[8] = th[3] * g1 + g12
    P[9] = g12
    if p.elbow_sign != 1.0:
        # T M T for H and C (entries 12, 21 change sign), T G for G
        P[[1, 2, 5, 6, 9]] *= p.elbow_sign
    return np.moveaxis(P, 0, -1)


def paper_regressor(v, a) -> np.ndarray:
    """The paper's regressor S(q', q''), eq. (13), shape (..., 2, 10).

        S = [[a1 a2  0  0  v1 v2  0  0  1 0],
             [ 0  0 a1 a2   0  0 v1 v2  0 1]]

    so that S P = H a + C v + G for P = ``matrix_entries``.

    Batched numpy over leading dimensions; ``adaptation_kernels.paper_kernel`` is the same
    formula for one state, compiled, since numpy's per-call cost dominates there.
    """
    v, a = _joint("v", v), _joint("a", a)
    shape = _batch(v=v, a=a)
    # entry-major (2, 10, ...) for contiguous writes, returned as a view
    S = np.zeros((2, 10, *shape))
    S[0, 0], S[0, 1] = a[..., 0], a[..., 1]
    S[1, 2], S[1, 3] = a[..., 0], a[..., 1]
    S[0, 4], S[0, 5] = v[..., 0], v[..., 1]
    S[1, 6], S[1, 7] = v[..., 0], v[..., 1]
    S[0, 8] = 1.0
    S[1, 9] = 1.0
    return np.moveaxis(S, (0, 1), (-2, -1))


def base_parameters(p: ArmParams) -> np.ndarray:
    """Constant base parameters theta, shape (5,) (not in the paper;
    docs/equations.md#base-parameters).

        theta = [J1 + J2 + m2 d1^2,  m2 d1 c2,  J2,  g (m1 c1 + m2 d1),  g m2 c2]

    Units: kg m^2, kg m^2, kg m^2, N m, N m.
    """
    _check_params(p)
    return np.array(
        [
            p.J1 + p.J2 + p.m2 * p.d1**2,
            p.m2 * p.d1 * p.c2,
            p.J2,
            p.g * (p.m1 * p.c1 + p.m2 * p.d1),
            p.g * p.m2 * p.c2,
        ]
    )


def slotine_li_regressor(p: ArmParams, q, v, v_r, a_r) -> np.ndarray:
    """Slotine-Li regressor Y_r, shape (..., 2, 5), linear in theta:

        Y_r(q, q', q_r', q_r'') theta = H(q) q_r'' + C(q, q') q_r' + G(q)

    with the Christoffel C (so that H' - 2C is skew-symmetric). With
    c = cos q2, s = sin q2:

        row 1: [ar1, c (2 ar1 + ar2) - s (v2 vr1 + (v1 + v2) vr2), ar2,
                cos(q1 + phi), cos(q1 + q2 + phi)]
        row 2: [0, c ar1 + s v1 vr1, ar1 + ar2, 0, cos(q1 + q2 + phi)]

    ``p`` is used only for the geometry (gravity_angle, elbow_sign), never for
    inertial values. With v_r = v and a_r = a this is ``base_regressor``.

    Batched numpy over leading dimensions; ``adaptation_kernels.slotine_li_kernel`` is the same
    formula for one state, compiled, since numpy's per-call cost dominates there.
    """
    _check_params(p)
    q, v = _joint("q", q), _joint("v", v)
    vr, ar = _joint("v_r", v_r), _joint("a_r", a_r)
    return _slotine_li(p, q, v, vr, ar, _batch(q=q, v=v, v_r=vr, a_r=ar))


def _slotine_li(p: ArmParams, q, v, vr, ar, shape: tuple) -> np.ndarray:
    """``slotine_li_regressor`` for checked arrays of common batch ``shape``."""
    q, v, vr, ar = (_elbow_transform(p, x) for x in (q, v, vr, ar))
    q1, q2, v1, v2 = q[..., 0], q[..., 1], v[..., 0], v[..., 1]
    vr1, vr2, ar1, ar2 = vr[..., 0], vr[..., 1], ar[..., 0], ar[..., 1]
    c, s = _cos_sin(q2)
    g1, g12 = _gravity_cosines(p, q1, c, s)
    # entry-major storage (10, ...): each entry is written contiguously, which
    # is what makes a batch fast; the result is a (..., 2, 5) view of it
    Y = np.zeros((10, *shape))
    Y[0] = ar1
    Y[1] = c * (2.0 * ar1 + ar2) - s * (v2 * vr1 + (v1 + v2) * vr2)
    Y[2] = ar2
    Y[3] = g1
    Y[4] = g12
    Y[6] = c * ar1 + s * v1 * vr1
    Y[7] = ar1 + ar2
    Y[9] = g12
    Y = np.moveaxis(Y.reshape((2, 5, *shape)), (0, 1), (-2, -1))
    if p.elbow_sign != 1.0:
        Y = Y * np.array([1.0, p.elbow_sign])[:, None]
    return Y


def base_regressor(p: ArmParams, q, v, a) -> np.ndarray:
    """Base-parameter regressor Y(q, q', q''), shape (..., 2, 5): Y theta = tau.

    Linear-in-parameters form of eq. (1) with the constant ``base_parameters``;
    equal to ``slotine_li_regressor(p, q, v, v, a)``.
    """
    _check_params(p)
    q, v, a = _joint("q", q), _joint("v", v), _joint("a", a)
    return _slotine_li(p, q, v, v, a, _batch(q=q, v=v, a=a))
