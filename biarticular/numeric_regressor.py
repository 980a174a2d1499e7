"""Base parameters and the Slotine-Li regressor of any Pinocchio arm, computed numerically.

The closed forms of ``dynamics`` hold for the planar two-link arm only. For a
general ``pinocchio.Model`` (any number of joints, axes in any direction, e.g.
an OpenSim model read by ``biarticular.osim``) the same objects come from
Pinocchio's joint-torque regressor

    tau = rnea(q, v, a) = Y(q, v, a) pi,      Y: (nv, 10 n_b),  pi: (10 n_b,)

with pi the standard inertial parameters of the n_b bodies (joints 1..njoints-1
of the model), each ``Inertia.toDynamicParameters()``:
[m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz] in the joint's
frame (kg, kg m, kg m^2; I about the frame's origin).

Base parameters (Gautier 1990, numerical reduction). Stack Y at random states
into W (N nv, 10 n_b) and run a QR decomposition with column pivoting on it
(Householder, Businger-Golub, written here with numpy: numpy has no pivoted
QR). Its first b pivots, b the number of |R_kk| > tol |R_00|, are independent
columns Y_1; the others are combinations Y_2 = Y_1 K_d of them for every state
(K_d by least squares on W), so

    Y pi = Y_1 (pi_1 + K_d pi_2) = Y_b theta_b,     theta_b = P pi,  P: (b, 10 n_b).

The reference (Slotine-Li) regressor uses the Christoffel C by polarization:
C(q, v) w is a symmetric bilinear form B(v, w) of the velocities, and
h(u) = C(q, u) u + G(q) = rnea(q, u, 0), so

    Y_r = Y(q, 0, a_r) + (Y(q, v + v_r, 0) - Y(q, v - v_r, 0)) / 4

satisfies Y_r theta_b = H(q) a_r + C(q, v) v_r + G(q) exactly (Y is quadratic
in v, no finite-difference error). docs/dynamics.md, "Any Pinocchio arm",
gives the equations and the measured numbers.

One state per call; inputs checked (a ValueError naming the argument).
Units: rad, rad/s, rad/s^2, N m. Joint vectors q (nq,), v, a (nv,).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ._validation import as_vector

__all__ = [
    "BaseParameters",
    "base_parameters_of",
    "base_regressor_numeric",
    "numeric_base_parameters",
    "pivoted_qr_diagonal",
    "reference_regressor",
    "standard_parameter_names",
    "standard_parameters",
]

#: The order of ``Inertia.toDynamicParameters()``, as names with {j} the joint index.
_PARAMETER_NAMES = (
    "m{j}",
    "m{j} c{j}x",
    "m{j} c{j}y",
    "m{j} c{j}z",
    "I{j}xx",
    "I{j}xy",
    "I{j}yy",
    "I{j}xz",
    "I{j}yz",
    "I{j}zz",
)
#: Entries of K_d below this (absolute) are rounding noise of the least squares: set to 0
#: so that P and the names show only the true regroupings.
_KD_ZERO = 1e-10
#: Velocity and acceleration ranges of the random states (rad/s, rad/s^2): of the order of
#: an arm's motion, so that the velocity, acceleration and gravity columns weigh alike.
_V_RANGE, _A_RANGE = 2.0, 10.0
# One pin.Data per model (creating one costs more than a regressor), keyed by id with the
# model kept alive beside it so that the id cannot be reused while cached. Not thread-safe
# (a Data is scratch memory); biarticular runs in processes, never threads, over a model.
_DATA: dict[int, tuple[pin.Model, pin.Data]] = {}
_DATA_MAX = 16
# (id(model), id(base)) -> (model, base) pairs whose probe matched, kept alive like _DATA
# (a model edited in place after its first match is not probed again).
_MATCHED: dict[tuple[int, int], tuple[pin.Model, BaseParameters]] = {}
#: Relative tolerance of the probe: a regressor entry that differs by more is another model.
_PROBE_TOL = 1e-9
# The fast path's test of a state vector: an ndarray of exactly this dtype.
_ND, _F64 = np.ndarray, np.dtype(np.float64)


@dataclass(frozen=True, eq=False)
class BaseParameters:
    """The base parameters of a model's kinematic structure: theta_b = P pi.

    Attributes:
        P: (b, 10 n_b) read-only: theta_b = P pi for the standard parameters pi
            (``standard_parameters``); identity on the independent columns, K_d
            on the others.
        columns: (b,) int, read-only: the independent columns of Pinocchio's
            regressor, ascending; Y_b = Y[:, columns].
        names: b readable combinations of ``standard_parameter_names``, e.g.
            "I1yy + 0.0793549 m2" (our arm: m2 d1^2 regrouped into I1yy).
        rank: b, the number of base parameters.
        nv: the model's velocity dimension.
        n_standard: 10 n_b, the number of standard parameters.
        probe: (q, v, a, Y) read-only: Pinocchio's full regressor Y (nv, 10 n_b)
            at one fixed state of the model the reduction ran on. Y depends on
            the kinematics and gravity alone, so a model whose Y differs there
            is another structure and is refused.

    P depends on the joints' kinematics and gravity only, never on the inertias:
    a model with other masses (a payload) keeps the same ``BaseParameters``.
    """

    P: np.ndarray
    columns: np.ndarray
    names: tuple[str, ...]
    rank: int
    nv: int
    n_standard: int
    probe: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _check_model(model) -> None:
    if not isinstance(model, pin.Model):
        raise TypeError(f"model must be a pinocchio.Model, got {type(model).__name__}")


def _data(model: pin.Model) -> pin.Data:
    entry = _DATA.get(id(model))
    if entry is not None and entry[0] is model:
        return entry[1]
    if len(_DATA) >= _DATA_MAX:
        _DATA.clear()
    data = model.createData()
    _DATA[id(model)] = (model, data)
    return data


def standard_parameter_names(model) -> tuple[str, ...]:
    """Names of the standard parameters pi, (10 n_b,): "m1", "m1 c1x", ..., "I1zz", "m2", ...

    j is the index of the joint carrying the body in ``model.names`` (1-based;
    0 is the universe).
    """
    _check_model(model)
    return tuple(n.format(j=j) for j in range(1, model.njoints) for n in _PARAMETER_NAMES)


def standard_parameters(model) -> np.ndarray:
    """The model's standard parameters pi, shape (10 n_b,), kg, kg m, kg m^2.

    pi = [inertias[1].toDynamicParameters(), ..., inertias[njoints-1]...], the
    inertia of each joint's body (welded bodies included) in the joint's frame.
    """
    _check_model(model)
    parts = [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]
    return np.concatenate(parts) if parts else np.zeros(0)


def _sampling_box(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """Bounds to draw q from, (nq,) each: the joint limits; -pi..pi where a limit is
    missing (infinite, huge, or lower == upper as in limitless URDFs)."""
    lo = np.array(model.lowerPositionLimit, dtype=float)
    hi = np.array(model.upperPositionLimit, dtype=float)
    open_ = (
        ~(np.isfinite(lo) & np.isfinite(hi)) | (hi <= lo) | (np.abs(lo) > 1e6) | (np.abs(hi) > 1e6)
    )
    lo[open_], hi[open_] = -np.pi, np.pi
    return lo, hi


def _random_regressors(model: pin.Model, samples: int, seed: int) -> np.ndarray:
    """W: Pinocchio's regressor at ``samples`` random states, stacked, (samples nv, 10 n_b)."""
    rng = np.random.default_rng(seed)
    data = _data(model)
    lo, hi = _sampling_box(model)
    rows = []
    for _ in range(samples):
        # normalize: unit quaternions / (cos, sin) pairs of joints whose nq > nv.
        q = pin.normalize(model, rng.uniform(lo, hi))
        v = rng.uniform(-_V_RANGE, _V_RANGE, model.nv)
        a = rng.uniform(-_A_RANGE, _A_RANGE, model.nv)
        rows.append(np.array(pin.computeJointTorqueRegressor(model, data, q, v, a)))
    return np.vstack(rows)


def pivoted_qr_diagonal(W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Householder QR with column pivoting of W (m, n): W[:, perm] = Q R.

    At step k the remaining column of largest norm (below row k) is swapped in
    (Businger-Golub); the norms are recomputed each step, not downdated, which
    is exact and cheap at these sizes. Returns (perm (n,) int, |R_kk|
    (min(m, n),)), |R_kk| non-increasing.
    """
    A = np.array(W, dtype=float)
    m, n = A.shape
    perm = np.arange(n)
    diag = np.zeros(min(m, n))
    for k in range(min(m, n)):
        j = k + int(np.argmax(np.einsum("ij,ij->j", A[k:, k:], A[k:, k:])))
        if j != k:
            A[:, [k, j]] = A[:, [j, k]]
            perm[[k, j]] = perm[[j, k]]
        x = A[k:, k]
        norm = float(np.linalg.norm(x))
        diag[k] = norm
        if norm == 0.0:
            break  # every remaining column is zero
        u = x.copy()
        u[0] += np.copysign(norm, x[0])
        u /= np.linalg.norm(u)
        A[k:, k:] -= 2.0 * np.outer(u, u @ A[k:, k:])
    return perm, diag


def _combination(name: str, coefs: np.ndarray, names: tuple[str, ...]) -> str:
    """ "name + c n + ..." for the nonzero coefficients (6 significant digits)."""
    out = name
    for c, n in zip(coefs, names, strict=True):
        if c == 0.0:
            continue
        mag = abs(c)
        term = n if abs(mag - 1.0) < 1e-12 else f"{mag:.6g} {n}"
        out += f" {'-' if c < 0 else '+'} {term}"
    return out


def numeric_base_parameters(
    model, *, samples: int = 200, seed: int = 0, tol: float = 1e-8
) -> BaseParameters:
    """Base parameters of ``model`` by Gautier's numerical reduction (module docstring).

    Args:
        model: a ``pinocchio.Model`` (any joints; gravity ``model.gravity``).
        samples: number of random states (q uniform within the joint limits,
            -pi..pi without limits; |v| <= 2 rad/s, |a| <= 10 rad/s^2); at least
            n_standard / nv, so that W has as many rows as columns.
        seed: seed of numpy's generator for the states.
        tol: relative rank threshold: column k of the pivoted QR is independent
            if |R_kk| > tol |R_00| (structurally dependent columns give ~1e-17).

    Returns:
        ``BaseParameters`` with P (b, 10 n_b), Y pi = Y_b P pi at every state.

    Raises:
        TypeError: model is not a pinocchio.Model; samples or seed not an int.
        ValueError: samples too small, seed < 0, tol not in (0, 1), a model
            with no body, a regressor that is not finite, or one whose
            dependent columns are not combinations of the independent ones
            (the sample is degenerate: raise samples).
    """
    _check_model(model)
    for name, value in (("samples", samples), ("seed", seed)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
            raise TypeError(f"{name} must be an int, got {value!r}")
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    n_std = 10 * (model.njoints - 1)
    if n_std == 0 or model.nv == 0:
        raise ValueError("model has no joint with a body: no parameters to reduce")
    need = -(-n_std // model.nv)
    if samples < need:
        raise ValueError(f"samples must be >= {need} (10 parameters per body / nv), got {samples}")
    if isinstance(tol, (bool, np.bool_)) or not isinstance(tol, (int, float, np.floating)):
        raise TypeError(f"tol must be a number, got {tol!r}")
    if not (0.0 < tol < 1.0):
        raise ValueError(f"tol must be in (0, 1), got {tol!r}")

    W = _random_regressors(model, int(samples), int(seed))
    if not np.all(np.isfinite(W)):
        raise ValueError(
            "model's regressor is not finite at a random state: check its joint placements, "
            "axes and gravity"
        )
    perm, diag = pivoted_qr_diagonal(W)
    if diag[0] == 0.0:
        raise ValueError("model's regressor is zero at every state: no identifiable parameter")
    rank = int(np.count_nonzero(diag > tol * diag[0]))
    # The pivots (sorted) are the base: the best-conditioned choice, the strong columns
    # first. Where two columns' norms nearly tie, which one is kept can change with the
    # sample (seed, samples); the rank, span(Y_b) and Y_b theta_b do not.
    independent = np.sort(perm[:rank])
    dependent = np.setdiff1d(np.arange(n_std), independent)
    W1, W2 = W[:, independent], W[:, dependent]
    # K_d from the sorted independent columns by least squares: W2 = W1 K_d.
    K = np.linalg.lstsq(W1, W2, rcond=None)[0] if dependent.size else np.zeros((rank, 0))
    residual = float(np.max(np.abs(W1 @ K - W2), initial=0.0))
    scale = float(np.max(np.abs(W)))
    if residual > 1e3 * tol * scale:
        raise ValueError(
            f"the dependent columns are not combinations of the {rank} independent ones "
            f"(residual {residual:.3g} of {scale:.3g}): raise samples or tol"
        )
    K[np.abs(K) < _KD_ZERO] = 0.0
    P = np.zeros((rank, n_std))
    P[np.arange(rank), independent] = 1.0
    P[:, dependent] = K
    names_std = standard_parameter_names(model)
    dep_names = tuple(names_std[i] for i in dependent)
    names = tuple(_combination(names_std[c], K[k], dep_names) for k, c in enumerate(independent))
    P.flags.writeable = False
    independent.flags.writeable = False
    return BaseParameters(P, independent, names, rank, model.nv, n_std, _probe(model))


def _probe(model: pin.Model) -> tuple[np.ndarray, ...]:
    """(q, v, a, Y(q, v, a)) at a fixed state inside the sampling box (read-only)."""
    lo, hi = _sampling_box(model)
    q = pin.normalize(model, lo + (hi - lo) * np.linspace(0.31, 0.73, model.nq))
    v = np.linspace(0.7, -1.1, model.nv)
    a = np.linspace(-2.3, 1.9, model.nv)
    Y = np.array(pin.computeJointTorqueRegressor(model, _data(model), q, v, a))
    out = (q, v, a, Y)
    for x in out:
        x.flags.writeable = False
    return out


def base_parameters_of(model, base: BaseParameters) -> np.ndarray:
    """The model's own base parameters theta_b = P pi, shape (b,) (units of each pi)."""
    _check_base(model, base)
    return base.P @ standard_parameters(model)


def _check_base(model, base) -> None:
    _check_model(model)
    if not isinstance(base, BaseParameters):
        raise TypeError(f"base must be a BaseParameters, got {type(base).__name__}")
    n_std = 10 * (model.njoints - 1)
    if base.nv != model.nv or base.n_standard != n_std or base.probe[0].shape != (model.nq,):
        raise ValueError(
            f"base was computed for a model with nv = {base.nv} and {base.n_standard} "
            f"parameters, not this one (nv = {model.nv}, {n_std} parameters)"
        )
    key = (id(model), id(base))
    entry = _MATCHED.get(key)
    if entry is not None and entry[0] is model and entry[1] is base:
        return
    q, v, a, Y = base.probe
    here = pin.computeJointTorqueRegressor(model, _data(model), q, v, a)
    gap = float(np.max(np.abs(here - Y), initial=0.0))
    if not gap <= _PROBE_TOL * max(1.0, float(np.max(np.abs(Y), initial=0.0))):
        raise ValueError(
            "base was computed for a model of other kinematics or gravity: Pinocchio's "
            f"regressor differs by {gap:.3g} at the base's probe state"
        )
    if len(_MATCHED) >= _DATA_MAX:
        _MATCHED.clear()
    _MATCHED[key] = (model, base)


def _state(model, **arrays) -> list[np.ndarray]:
    """The state vectors, checked: q (nq,), the others (nv,), finite (ValueError naming one).

    Fast path (the per-step call of a controller): float64 C-contiguous ndarrays
    of the right lengths whose entries sum to a finite number (a NaN or an
    infinity makes the sum non-finite) are returned as they are; anything else,
    an overflowing sum included, goes through ``as_vector``, which names the
    argument. The shape test and the sum cost about 1 us, ``as_vector`` about
    5 us an array.
    """
    nq, nv = model.nq, model.nv
    total = 0.0
    for name, x in arrays.items():
        n = nq if name == "q" else nv
        if not (type(x) is _ND and x.dtype is _F64 and x.shape == (n,) and x.flags.c_contiguous):
            break
        total += sum(x.tolist())
    else:
        if math.isfinite(total):
            return list(arrays.values())
    out = []
    for name, value in arrays.items():
        n = nq if name == "q" else nv
        out.append(np.ascontiguousarray(as_vector(name, value, n)))
    return out


def base_regressor_numeric(model, base: BaseParameters, q, v, a) -> np.ndarray:
    """Base regressor Y_b(q, v, a), shape (nv, b): Y_b theta_b = rnea(q, v, a) (N m).

    The independent columns of ``pinocchio.computeJointTorqueRegressor``.
    q (nq,) rad, v (nv,) rad/s, a (nv,) rad/s^2.

    Raises:
        TypeError: model or base of the wrong type.
        ValueError: base of another model's structure; q, v or a not finite or
            of the wrong shape (naming it).
    """
    _check_base(model, base)
    q, v, a = _state(model, q=q, v=v, a=a)
    data = _data(model)
    return pin.computeJointTorqueRegressor(model, data, q, v, a).take(base.columns, axis=1)


def reference_regressor(model, base: BaseParameters, q, v, v_r, a_r) -> np.ndarray:
    """Slotine-Li regressor Y_r(q, v, v_r, a_r), shape (nv, b):

        Y_r theta_b = H(q) a_r + C(q, v) v_r + G(q)                     (N m)

    with C the Christoffel matrix, C_ij = sum_k Gamma_ijk v_k,
    Gamma_ijk = (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) / 2, for which
    H' - 2C is skew-symmetric. Computed by polarization of Pinocchio's regressor
    (module docstring): three ``computeJointTorqueRegressor`` calls. With
    v_r = v and a_r = a it is ``base_regressor_numeric``.
    q (nq,) rad, v, v_r (nv,) rad/s, a_r (nv,) rad/s^2.

    Raises:
        TypeError: model or base of the wrong type.
        ValueError: base of another model's structure; q, v, v_r or a_r not
            finite or of the wrong shape (naming it).
    """
    _check_base(model, base)
    q, v, v_r, a_r = _state(model, q=q, v=v, v_r=v_r, a_r=a_r)
    data, cols = _data(model), base.columns
    zero = np.zeros(model.nv)
    # take copies the base columns out of whatever array Pinocchio returns (a view of its
    # Data would be overwritten by the next call); in place from then on.
    out = pin.computeJointTorqueRegressor(model, data, q, v + v_r, zero).take(cols, axis=1)
    out -= pin.computeJointTorqueRegressor(model, data, q, v - v_r, zero).take(cols, axis=1)
    out *= 0.25
    out += pin.computeJointTorqueRegressor(model, data, q, zero, a_r).take(cols, axis=1)
    return out
