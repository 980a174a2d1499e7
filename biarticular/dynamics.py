"""Closed-form rigid-body dynamics of the planar two-link arm (eq. 1-8 of the paper).

    H(q) q'' + C(q, q') q' + G(q) = tau                                (eq. 1)

All functions are pure functions of ``ArmParams`` and arrays. Joint vectors have
shape ``(..., 2)``: any leading batch dimensions broadcast, so one call can
evaluate a million states. Units: rad, rad/s, rad/s^2, N m, kg m^2.

Two paths, one formula (docs/dynamics.md#speed). One state given as 1-D
float64 ndarrays is tested in Python by type, dtype and number of dimensions
alone (a few tens of ns) and goes straight into the machine code of the
compiled kernel of ``dynamics_kernels`` (its ``EntryPoint``, without numba's
per-call typing), which also refuses a vector that has not two entries and
NaN or infinite entries; anything else (lists, other dtypes, batches, bad
input) is checked by ``_validation.as_array`` (the error names the argument)
and a batch runs in the compiled loop over states of the same kernel, into
preallocated outputs.

Elbow axes antiparallel to the shoulder axis (``p.elbow_sign = -1``) are handled
by evaluating the equations in the canonical coordinates (q1, s q2) and mapping
back with T = diag(1, s): H = T H_c T, C = T C_c T, G = T G_c, Y = T Y_c.

Pinocchio is the ground truth; ``biarticular.verify`` and the tests check every
function here against it.
"""

from __future__ import annotations

import math

import numpy as np

from . import dynamics_kernels as dk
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

# The fast path's test of one state: an ndarray of exactly this type and dtype, 1-D
# (the kernel tests the length); ``is`` on the dtype also refuses non-native byte order.
_ND, _F64, _PAIR = np.ndarray, np.dtype(np.float64), (2,)
_SQUARE, _REGRESSOR, _PAPER_S = (2, 2), (2, dk.N_THETA), (2, 10)
_empty = np.empty
# Kernel constants per ArmParams (frozen, so they never change), keyed by id with the
# object kept alive beside them so that an id cannot be reused while cached; _LAST is
# the last one looked up, (params, constants), read by the single-state path first,
# once into a local (another thread may replace it between two reads).
_CONSTANTS: dict[int, tuple[ArmParams, np.ndarray]] = {}
_CONSTANTS_MAX = 64
_LAST: tuple = (None, None)


def _joint(name: str, x) -> np.ndarray:
    return as_array(name, x, (2,))


def _check_params(p) -> None:
    if not isinstance(p, ArmParams):
        hint = " (use arm.params)" if hasattr(p, "params") else ""
        raise TypeError(f"p must be an ArmParams{hint}, got {type(p).__name__}")


def _constants(p) -> np.ndarray:
    """``dynamics_kernels.constants(p)``, read-only, cached; a TypeError if p is no ArmParams."""
    global _LAST
    entry = _CONSTANTS.get(id(p))
    if entry is None or entry[0] is not p:
        _check_params(p)
        c = dk.constants(p)
        c.flags.writeable = False
        if len(_CONSTANTS) >= _CONSTANTS_MAX:
            _CONSTANTS.clear()
        entry = _CONSTANTS[id(p)] = (p, c)
    _LAST = entry  # one tuple, replaced whole: a reader sees an old pair or a new one
    return entry[1]


def _christoffel(form) -> bool:
    if not (isinstance(form, str) and form in CORIOLIS_FORMS):
        raise ValueError(f"form must be one of {CORIOLIS_FORMS}, got {form!r}")
    return form == "christoffel"


def _rows(x: np.ndarray, shape: tuple) -> np.ndarray:
    """Joint vectors ``x`` (..., 2) broadcast to ``shape + (2,)``, as C-contiguous (N, 2)."""
    if x.shape[:-1] != shape:
        x = np.broadcast_to(x, shape + (2,))
    return np.ascontiguousarray(x).reshape(-1, 2)


def _batched(rows_kernel, lead: tuple, arrays: dict, out_shape: tuple) -> np.ndarray:
    """``rows_kernel(*lead, *rows, out)`` over the common batch of the checked ``arrays``.

    Each output is allocated once, (N, *out_shape), and returned as
    (*batch, *out_shape); the inputs are copied only where they broadcast
    or are not C-contiguous.
    """
    shape = batch_shape(*arrays.values(), trailing=1, names=tuple(arrays))
    rows = [_rows(x, shape) for x in arrays.values()]
    out = np.empty((math.prod(shape), *out_shape))
    rows_kernel(*lead, *rows, out)
    return out.reshape(shape + out_shape)


def mass_matrix(p: ArmParams, q) -> np.ndarray:
    """Joint-space inertia matrix H(q), eq. (2), shape (..., 2, 2), kg m^2.

        H11 = J1 + J2 + m2 d1^2 + 2 m2 d1 c2 cos q2
        H12 = H21 = J2 + m2 d1 c2 cos q2
        H22 = J2

    with J_i = m_i c_i^2 + I_i (the paper prints m_i d_i^2;
    docs/equations.md#inertia-matrix).
    """
    if type(q) is _ND and q.dtype is _F64 and q.ndim == 1:
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_SQUARE)
        if dk.mass_matrix_entry.call(c, q, out):
            return out
    c = _constants(p)
    return _batched(dk.mass_matrix_rows, (c,), {"q": _joint("q", q)}, _SQUARE)


def mass_matrix_derivative(p: ArmParams, q, v) -> np.ndarray:
    """Time derivative H'(q, q') = sum_j dH/dq_j q'_j, shape (..., 2, 2), kg m^2/s."""
    if type(q) is type(v) is _ND and q.dtype is v.dtype is _F64 and q.ndim == v.ndim == 1:
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_SQUARE)
        if dk.mass_matrix_derivative_entry.call(c, q, v, out):
            return out
    c = _constants(p)
    q, v = _joint("q", q), _joint("v", v)
    return _batched(dk.mass_matrix_derivative_rows, (c,), {"q": q, "v": v}, _SQUARE)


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
    if type(q) is type(v) is _ND and q.dtype is v.dtype is _F64 and q.ndim == v.ndim == 1:
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_SQUARE)
        if dk.coriolis_entry.call(c, _christoffel(form), q, v, out):
            return out
    c = _constants(p)
    christoffel = _christoffel(form)
    q, v = _joint("q", q), _joint("v", v)
    return _batched(dk.coriolis_rows, (c, christoffel), {"q": q, "v": v}, _SQUARE)


def gravity_torque(p: ArmParams, q) -> np.ndarray:
    """Gravity torque G(q), eq. (2), shape (..., 2), N m.

        G1 = g (m1 c1 + m2 d1) cos(q1 + phi) + g m2 c2 cos(q1 + q2 + phi)
        G2 = g m2 c2 cos(q1 + q2 + phi)

    phi = ``p.gravity_angle`` (0 for the project's arm: q = 0 horizontal).
    """
    if type(q) is _ND and q.dtype is _F64 and q.ndim == 1:
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_PAIR)
        if dk.gravity_entry.call(c, q, out):
            return out
    c = _constants(p)
    return _batched(dk.gravity_rows, (c,), {"q": _joint("q", q)}, _PAIR)


def inverse_dynamics(p: ArmParams, q, v, a) -> np.ndarray:
    """Joint torque tau = H(q) a + C(q, v) v + G(q), eq. (1), shape (..., 2), N m.

    Evaluated as Y(q, v, a) theta written out (no intermediate matrices), per
    state in ``dynamics_kernels.inverse_dynamics_one`` or, for a batch, in the
    compiled loop ``inverse_dynamics_rows`` of the same formula.
    """
    if (
        type(q) is type(v) is type(a) is _ND and q.dtype is v.dtype is a.dtype is _F64
        and q.ndim == v.ndim == a.ndim == 1
    ):  # fmt: skip
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_PAIR)
        if dk.inverse_dynamics_entry.call(c, q, v, a, out):
            return out
    c = _constants(p)
    q, v, a = _joint("q", q), _joint("v", v), _joint("a", a)
    return _batched(dk.inverse_dynamics_rows, (c,), {"q": q, "v": v, "a": a}, _PAIR)


def matrix_entries(p: ArmParams, q, v, form: str = "paper") -> np.ndarray:
    """The paper's "parameter" vector P, eq. (3)-(4), shape (..., 10).

        P = [H11 H12 H21 H22 | C11 C12 C21 C22 | G1 G2]

    These are matrix *entries*: they change with the posture (q) and, for C,
    with the velocity. ``paper_regressor(v, a) @ P`` is the inverse dynamics.
    """
    if type(q) is type(v) is _ND and q.dtype is v.dtype is _F64 and q.ndim == v.ndim == 1:
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(10)
        if dk.matrix_entries_entry.call(c, _christoffel(form), q, v, out):
            return out
    c = _constants(p)
    christoffel = _christoffel(form)
    q, v = _joint("q", q), _joint("v", v)
    return _batched(dk.matrix_entries_rows, (c, christoffel), {"q": q, "v": v}, (10,))


def paper_regressor(v, a) -> np.ndarray:
    """The paper's regressor S(q', q''), eq. (13), shape (..., 2, 10).

        S = [[a1 a2  0  0  v1 v2  0  0  1 0],
             [ 0  0 a1 a2   0  0 v1 v2  0 1]]

    so that S P = H a + C v + G for P = ``matrix_entries``.
    """
    if type(v) is type(a) is _ND and v.dtype is a.dtype is _F64 and v.ndim == a.ndim == 1:
        out = _empty(_PAPER_S)
        if dk.paper_regressor_entry.call(v, a, out):
            return out
    v, a = _joint("v", v), _joint("a", a)
    return _batched(dk.paper_regressor_rows, (), {"v": v, "a": a}, _PAPER_S)


def base_parameters(p: ArmParams) -> np.ndarray:
    """Constant base parameters theta, shape (5,) (not in the paper;
    docs/equations.md#base-parameters).

        theta = [J1 + J2 + m2 d1^2,  m2 d1 c2,  J2,  g (m1 c1 + m2 d1),  g m2 c2]

    Units: kg m^2, kg m^2, kg m^2, N m, N m.
    """
    return _constants(p)[: dk.N_THETA].copy()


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
    """
    if (
        type(q) is type(v) is type(v_r) is type(a_r) is _ND
        and q.dtype is v.dtype is v_r.dtype is a_r.dtype is _F64
        and q.ndim == v.ndim == v_r.ndim == a_r.ndim == 1
    ):  # fmt: skip
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_REGRESSOR)
        if dk.slotine_li_entry.call(c, q, v, v_r, a_r, out):
            return out
    c = _constants(p)
    q, v = _joint("q", q), _joint("v", v)
    vr, ar = _joint("v_r", v_r), _joint("a_r", a_r)
    arrays = {"q": q, "v": v, "v_r": vr, "a_r": ar}
    return _batched(dk.slotine_li_rows, (c,), arrays, _REGRESSOR)


def base_regressor(p: ArmParams, q, v, a) -> np.ndarray:
    """Base-parameter regressor Y(q, q', q''), shape (..., 2, 5): Y theta = tau.

    Linear-in-parameters form of eq. (1) with the constant ``base_parameters``;
    equal to ``slotine_li_regressor(p, q, v, v, a)``.
    """
    if (
        type(q) is type(v) is type(a) is _ND and q.dtype is v.dtype is a.dtype is _F64
        and q.ndim == v.ndim == a.ndim == 1
    ):  # fmt: skip
        last = _LAST
        c = last[1] if last[0] is p else _constants(p)
        out = _empty(_REGRESSOR)
        if dk.slotine_li_entry.call(c, q, v, v, a, out):
            return out
    c = _constants(p)
    q, v, a = _joint("q", q), _joint("v", v), _joint("a", a)
    shape = batch_shape(q, v, a, trailing=1, names=("q", "v", "a"))
    rows = [_rows(x, shape) for x in (q, v, a)]
    out = np.empty((math.prod(shape), *_REGRESSOR))
    dk.slotine_li_rows(c, rows[0], rows[1], rows[1], rows[2], out)
    return out.reshape(shape + _REGRESSOR)
