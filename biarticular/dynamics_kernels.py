"""The closed forms of ``biarticular.dynamics`` as compiled kernels: one state, or a loop of them.

Each quantity is written once, as a function of one state that writes one
output (``_mass``, ``_coriolis``, ...); two kernels call it:

* ``*_one(c, ..., out) -> bool``: one state, joint vectors (2,), the output
  (2, 2) / (2,) / (2, 5) / ... filled in place. Returns False, leaving
  ``out`` unspecified, if a joint vector has not two entries or an entry is
  NaN or infinite: the caller then runs its checked path, which raises the
  error naming the argument. Each has an ``EntryPoint`` (``*_entry``: the
  constants, 1-D float64 vectors of any layout, a C-contiguous output) that
  ``dynamics`` calls without numba's per-call typing, once it has tested
  that every joint vector is a 1-D float64 ndarray.
* ``*_rows(c, ..., out)``: a compiled loop of the same function over N
  states, joint vectors (N, 2) C-contiguous, outputs (N, ...) preallocated by
  the caller: no temporary arrays, one pass over the inputs and one over the
  outputs. Inputs are not checked here (``dynamics`` checks them first).

Why a serial loop and not ``prange``: a 2-DOF closed form is tens of flops per
state, so one core already runs at a few tens of ns a state (far faster than
anything Pinocchio does per call from Python), and a parallel kernel would
spawn numba's threads inside callers that may run threads of their own.

``c`` is the (7,) float64 array of ``constants``: the base parameters theta
(docs/equations.md#base-parameters), the gravity angle phi and the elbow
sign s. With s = -1 the formulas are evaluated in the canonical coordinates
(q1, s q2) and mapped back with T = diag(1, s), as ``dynamics`` documents.
Units: rad, rad/s, rad/s^2, N m, kg m^2 (the shapes of ``dynamics``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, types

from ._jit import EntryPoint, kernel
from .model import ArmParams

#: Columns of ``constants``: theta_1..theta_5, then phi (rad) and s (+-1).
N_THETA = 5
PHI, SIGN = 5, 6


def constants(p: ArmParams) -> np.ndarray:
    """The (7,) kernel constants of ``p``: theta (5,), gravity_angle, elbow_sign.

        theta = [J1 + J2 + m2 d1^2,  m2 d1 c2,  J2,  g (m1 c1 + m2 d1),  g m2 c2]
    """
    return np.array(
        [
            p.J1 + p.J2 + p.m2 * p.d1**2,
            p.m2 * p.d1 * p.c2,
            p.J2,
            p.g * (p.m1 * p.c1 + p.m2 * p.d1),
            p.g * p.m2 * p.c2,
            p.gravity_angle,
            p.elbow_sign,
        ]
    )


# ---------------------------------------------------------------- one state, one formula
@kernel
def _finite2(x) -> bool:
    """x is a joint vector: two entries, both finite."""
    return x.shape[0] == 2 and math.isfinite(x[0]) and math.isfinite(x[1])


@kernel
def _mass(c, q, H) -> None:
    """H(q) (2, 2): H11 = th1 + 2 th2 cos q2, H12 = H21 = s (th3 + th2 cos q2), H22 = th3."""
    k = c[1] * math.cos(q[1])
    H[0, 0] = c[0] + 2.0 * k
    H[0, 1] = H[1, 0] = c[SIGN] * (c[2] + k)
    H[1, 1] = c[2]


@kernel
def _mass_dot(c, q, v, D) -> None:
    """H'(q, q') (2, 2): with h = th2 sin q2, D11 = -2 h q2', D12 = D21 = -s h q2', D22 = 0."""
    h = c[1] * math.sin(q[1]) * v[1]
    D[0, 0] = -2.0 * h
    D[0, 1] = D[1, 0] = -c[SIGN] * h
    D[1, 1] = 0.0


@kernel
def _coriolis(c, christoffel, q, v, C) -> None:
    """C(q, q') (2, 2), the paper's form or Christoffel's (``dynamics.coriolis_matrix``).

    In canonical coordinates, h = th2 sin(s q2), w2 = s q2':
    paper C11 = -2 h w2, C12 = -h w2; Christoffel C11 = -h w2, C12 = -h (q1' + w2);
    both C21 = h q1', C22 = 0; then C12, C21 times s.
    """
    s = c[SIGN]
    h = c[1] * math.sin(s * q[1])
    w2 = s * v[1]
    if christoffel:
        C[0, 0] = -h * w2
        C[0, 1] = -s * h * (v[0] + w2)
    else:
        C[0, 0] = -2.0 * h * w2
        C[0, 1] = -s * h * w2
    C[1, 0] = s * h * v[0]
    C[1, 1] = 0.0


@kernel
def _gravity_cosines(c, q, cw, sw) -> tuple:
    """cos(q1 + phi) and cos(q1 + s q2 + phi), given cw = cos(s q2) and sw = sin(s q2).

    The second by angle addition, cos(a + w) = cos a cw - sin a sw: every caller
    already has cw and sw, and the sine and cosine of one angle cost one call
    (LLVM joins them into ``sincos``), so the two cosines cost one call, not two.
    """
    a1 = q[0] + c[PHI]
    c1, s1 = math.cos(a1), math.sin(a1)
    return c1, c1 * cw - s1 * sw


@kernel
def _gravity(c, q, G) -> None:
    """G(q) (2,): G1 = th4 cos(q1 + phi) + th5 cos(q1 + s q2 + phi), G2 = s th5 cos(...)."""
    w = c[SIGN] * q[1]
    g1, g12 = _gravity_cosines(c, q, math.cos(w), math.sin(w))
    g12 *= c[4]
    G[0] = c[3] * g1 + g12
    G[1] = c[SIGN] * g12


@kernel
def _inverse_dynamics(c, q, v, a, tau) -> None:
    """tau = H a + C v + G (2,), eq. (1), as Y(q, q', q'') theta written out.

    Canonical (w = s q2, w' = s q2', w'' = s q2''), kc = th2 cos w, ks = th2 sin w:
    tau1 = (th1 + 2 kc) q1'' + (th3 + kc) w'' - ks (2 q1' + w') w' + G1,
    tau2 = (th3 + kc) q1'' + th3 w'' + ks q1'^2 + G2 / s; then tau2 times s.
    """
    s = c[SIGN]
    w = s * q[1]
    cw, sw = math.cos(w), math.sin(w)
    kc, ks = c[1] * cw, c[1] * sw
    g1, g12 = _gravity_cosines(c, q, cw, sw)
    g12 *= c[4]
    v1, w2 = v[0], s * v[1]
    a1, b2 = a[0], s * a[1]
    h12 = kc + c[2]
    tau[0] = (c[0] + 2.0 * kc) * a1 + h12 * b2 - ks * (2.0 * v1 + w2) * w2 + c[3] * g1 + g12
    tau[1] = s * (h12 * a1 + c[2] * b2 + ks * v1 * v1 + g12)


@kernel
def _slotine_li(c, q, v, vr, ar, Y) -> None:
    """Y_r (2, 5) with Y_r theta = H(q) a_r + C(q, q') v_r + G(q) (Christoffel C).

    Canonical (w = s q2, the second entry of every joint vector times s),
    c2 = cos w, s2 = sin w:
    row 1 [ar1, c2 (2 ar1 + ar2) - s2 (v2 vr1 + (v1 + v2) vr2), ar2,
    cos(q1 + phi), cos(q1 + w + phi)],
    row 2 [0, c2 ar1 + s2 v1 vr1, ar1 + ar2, 0, cos(q1 + w + phi)]; then row 2 times s.
    """
    s = c[SIGN]
    w = s * q[1]
    c2, s2 = math.cos(w), math.sin(w)
    g1, g12 = _gravity_cosines(c, q, c2, s2)
    v1, v2, vr1, vr2 = v[0], s * v[1], vr[0], s * vr[1]
    ar1, ar2 = ar[0], s * ar[1]
    Y[0, 0] = ar1
    Y[0, 1] = c2 * (2.0 * ar1 + ar2) - s2 * (v2 * vr1 + (v1 + v2) * vr2)
    Y[0, 2] = ar2
    Y[0, 3] = g1
    Y[0, 4] = g12
    Y[1, 0] = 0.0
    Y[1, 1] = s * (c2 * ar1 + s2 * v1 * vr1)
    Y[1, 2] = s * (ar1 + ar2)
    Y[1, 3] = 0.0
    Y[1, 4] = s * g12


@kernel
def _matrix_entries(c, christoffel, q, v, P) -> None:
    """P (10,) = [H11 H12 H21 H22 | C11 C12 C21 C22 | G1 G2], eq. (3)-(4)."""
    s = c[SIGN]
    w = s * q[1]
    cw, sw = math.cos(w), math.sin(w)  # cos is even: cw = cos q2
    k = c[1] * cw
    P[0] = c[0] + 2.0 * k
    P[1] = P[2] = s * (c[2] + k)
    P[3] = c[2]
    h = c[1] * sw
    w2 = s * v[1]
    if christoffel:
        P[4] = -h * w2
        P[5] = -s * h * (v[0] + w2)
    else:
        P[4] = -2.0 * h * w2
        P[5] = -s * h * w2
    P[6] = s * h * v[0]
    P[7] = 0.0
    g1, g12 = _gravity_cosines(c, q, cw, sw)
    g12 *= c[4]
    P[8] = c[3] * g1 + g12
    P[9] = s * g12


@kernel
def _paper_regressor(v, a, S) -> None:
    """S(q', q'') (2, 10), eq. (13): [[a1 a2 0 0 v1 v2 0 0 1 0], [0 0 a1 a2 0 0 v1 v2 0 1]]."""
    for j in range(10):
        S[0, j] = 0.0
        S[1, j] = 0.0
    S[0, 0], S[0, 1], S[1, 2], S[1, 3] = a[0], a[1], a[0], a[1]
    S[0, 4], S[0, 5], S[1, 6], S[1, 7] = v[0], v[1], v[0], v[1]
    S[0, 8] = 1.0
    S[1, 9] = 1.0


# ---------------------------------------------------------------- one state, checked finite
@kernel
def mass_matrix_one(c, q, out) -> bool:
    """H(q) into out (2, 2); False if q is not finite (``dynamics.mass_matrix``)."""
    if not _finite2(q):
        return False
    _mass(c, q, out)
    return True


@kernel
def mass_matrix_derivative_one(c, q, v, out) -> bool:
    """H'(q, q') into out (2, 2); False if an input is not finite."""
    if not (_finite2(q) and _finite2(v)):
        return False
    _mass_dot(c, q, v, out)
    return True


@kernel
def coriolis_one(c, christoffel, q, v, out) -> bool:
    """C(q, q') into out (2, 2); False if an input is not finite."""
    if not (_finite2(q) and _finite2(v)):
        return False
    _coriolis(c, christoffel, q, v, out)
    return True


@kernel
def gravity_one(c, q, out) -> bool:
    """G(q) into out (2,); False if q is not finite."""
    if not _finite2(q):
        return False
    _gravity(c, q, out)
    return True


@kernel
def inverse_dynamics_one(c, q, v, a, out) -> bool:
    """tau(q, q', q'') into out (2,); False if an input is not finite."""
    if not (_finite2(q) and _finite2(v) and _finite2(a)):
        return False
    _inverse_dynamics(c, q, v, a, out)
    return True


@kernel
def slotine_li_one(c, q, v, vr, ar, out) -> bool:
    """Y_r(q, q', q_r', q_r'') into out (2, 5); False if an input is not finite."""
    if not (_finite2(q) and _finite2(v) and _finite2(vr) and _finite2(ar)):
        return False
    _slotine_li(c, q, v, vr, ar, out)
    return True


@kernel
def matrix_entries_one(c, christoffel, q, v, out) -> bool:
    """P(q, q') into out (10,); False if an input is not finite."""
    if not (_finite2(q) and _finite2(v)):
        return False
    _matrix_entries(c, christoffel, q, v, out)
    return True


@kernel
def paper_regressor_one(v, a, out) -> bool:
    """S(q', q'') into out (2, 10); False if an input is not finite."""
    if not (_finite2(v) and _finite2(a)):
        return False
    _paper_regressor(v, a, out)
    return True


# ---------------------------------------------------------------- their entry points
# The types the single-state kernels are called with (``EntryPoint``): the constants,
# joint vectors of any layout (read through their strides), C-contiguous outputs.
_CONST = types.Array(float64, 1, "C", readonly=True)
_VEC, _OUT1, _OUT2 = float64[:], float64[::1], float64[:, ::1]
mass_matrix_entry = EntryPoint(mass_matrix_one, boolean(_CONST, _VEC, _OUT2))
mass_matrix_derivative_entry = EntryPoint(
    mass_matrix_derivative_one, boolean(_CONST, _VEC, _VEC, _OUT2)
)
coriolis_entry = EntryPoint(coriolis_one, boolean(_CONST, boolean, _VEC, _VEC, _OUT2))
gravity_entry = EntryPoint(gravity_one, boolean(_CONST, _VEC, _OUT1))
inverse_dynamics_entry = EntryPoint(
    inverse_dynamics_one, boolean(_CONST, _VEC, _VEC, _VEC, _OUT1)
)
slotine_li_entry = EntryPoint(slotine_li_one, boolean(_CONST, _VEC, _VEC, _VEC, _VEC, _OUT2))
matrix_entries_entry = EntryPoint(
    matrix_entries_one, boolean(_CONST, boolean, _VEC, _VEC, _OUT1)
)
paper_regressor_entry = EntryPoint(paper_regressor_one, boolean(_VEC, _VEC, _OUT2))


# ---------------------------------------------------------------- N states, compiled loops
@kernel
def mass_matrix_rows(c, q, out) -> None:
    """H of N states: q (N, 2), out (N, 2, 2)."""
    for i in range(q.shape[0]):
        _mass(c, q[i], out[i])


@kernel
def mass_matrix_derivative_rows(c, q, v, out) -> None:
    """H' of N states: q, v (N, 2), out (N, 2, 2)."""
    for i in range(q.shape[0]):
        _mass_dot(c, q[i], v[i], out[i])


@kernel
def coriolis_rows(c, christoffel, q, v, out) -> None:
    """C of N states: q, v (N, 2), out (N, 2, 2)."""
    for i in range(q.shape[0]):
        _coriolis(c, christoffel, q[i], v[i], out[i])


@kernel
def gravity_rows(c, q, out) -> None:
    """G of N states: q (N, 2), out (N, 2)."""
    for i in range(q.shape[0]):
        _gravity(c, q[i], out[i])


@kernel
def inverse_dynamics_rows(c, q, v, a, out) -> None:
    """tau of N states: q, v, a (N, 2), out (N, 2)."""
    for i in range(q.shape[0]):
        _inverse_dynamics(c, q[i], v[i], a[i], out[i])


@kernel
def slotine_li_rows(c, q, v, vr, ar, out) -> None:
    """Y_r of N states: q, v, vr, ar (N, 2), out (N, 2, 5)."""
    for i in range(q.shape[0]):
        _slotine_li(c, q[i], v[i], vr[i], ar[i], out[i])


@kernel
def matrix_entries_rows(c, christoffel, q, v, out) -> None:
    """P of N states: q, v (N, 2), out (N, 10)."""
    for i in range(q.shape[0]):
        _matrix_entries(c, christoffel, q[i], v[i], out[i])


@kernel
def paper_regressor_rows(v, a, out) -> None:
    """S of N states: v, a (N, 2), out (N, 2, 10)."""
    for i in range(v.shape[0]):
        _paper_regressor(v[i], a[i], out[i])
