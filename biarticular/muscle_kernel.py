"""The compiled single-posture muscle geometry: L (6,) and dL/dq (6, 2) at one q.

A control loop evaluates the moment arms of one posture every step, where
numpy's per-call overhead would dominate; this module writes that evaluation
once as numba kernels (``biarticular._jit``) of the same formulas as the
batched numpy path of ``MuscleSet`` (the reference the tests compare them
with). ``segment_tables`` lays the flat paths of ``muscle_path`` out as the
two tables the kernels read; ``one_posture_geometry`` fills L and dL/dq;
``one_posture_moment_arms`` returns R = -dL/dq.
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, float64, int64, prange, types

from ._jit import EntryPoint, kernel, parallel_kernel
from .muscle_path import FlatPaths
from .wrapping import DEGENERATE_LENGTH, TWO_PI

# Columns of the segment tables of ``one_posture_geometry`` (built by ``segment_tables``).
_SI_BODY_A, _SI_BODY_B, _SI_JOINT, _SI_OWNER, _SI_FIXED = range(5)
_SR_AX, _SR_AY, _SR_BX, _SR_BY, _SR_RADIUS, _SR_SENSE, _SR_RHO, _SR_GAMMA = range(8)


def segment_tables(flat: FlatPaths, elbow_sign: float, elbow0: np.ndarray) -> tuple:
    """The arguments after (q1, q2) of the kernels: elbow_sign, elbow0_x, elbow0_y, tables.

    Each segment gets its two end points inline (so one row is all the kernel
    reads), and a shoulder wrap whose start point is on the torso gets the
    distance and tangent angle of that point about the (fixed) shoulder,
    constants computed once here with the kernel's operations.

    Args:
        flat: the muscles' points and segments (``muscle_path.flatten_paths``).
        elbow_sign: +1 / -1, the elbow axis relative to the shoulder's.
        elbow0: (2,) in-plane elbow position at q = 0, m.

    Returns:
        (elbow_sign, elbow0_x, elbow0_y, seg_int (S, 5) int64, seg_real (S, 8)),
        columns ``_SI_*`` and ``_SR_*`` as ``one_posture_geometry`` documents.
    """
    bodies, local = flat.point_body, flat.point_local
    n_seg = len(flat.seg_a)
    seg_int = np.zeros((n_seg, 5), dtype=np.int64)
    seg_real = np.zeros((n_seg, 8))
    for k, (a, b, j, r, sn, i) in enumerate(
        zip(flat.seg_a, flat.seg_b, flat.seg_joint, flat.seg_radius, flat.seg_sense,
            flat.seg_owner, strict=True)
    ):
        (ax, ay), (bx, by) = local[a], local[b]
        seg_int[k, [_SI_BODY_A, _SI_BODY_B, _SI_JOINT, _SI_OWNER]] = bodies[a], bodies[b], j, i
        seg_real[k, [_SR_AX, _SR_AY, _SR_BX, _SR_BY]] = ax, ay, bx, by
        seg_real[k, [_SR_RADIUS, _SR_SENSE]] = r, sn
        if j == 0 and bodies[a] == 0:
            px, py = float(ax) - 0.0, float(ay) - 0.0
            rp = math.hypot(px, py)
            seg_int[k, _SI_FIXED] = 1
            seg_real[k, [_SR_RHO, _SR_GAMMA]] = rp, math.acos(min(1.0, float(r) / rp))
    return float(elbow_sign), float(elbow0[0]), float(elbow0[1]), seg_int, seg_real


@kernel
def _point_one(body, x, y, c1, s1, c2, s2, ex, ey, es):
    """Position (x, y) and its derivatives by q1 and q2 of one path point (6 floats)."""
    if body == 0:
        return x, y, 0.0, 0.0, 0.0, 0.0
    if body == 1:
        px, py = c1 * x - s1 * y, s1 * x + c1 * y
        return px, py, -py, px, 0.0, 0.0
    rx, ry = c2 * x - s2 * y, s2 * x + c2 * y
    px, py = ex + rx, ey + ry
    return px, py, -py, px, -es * ry, es * rx


@kernel
def one_posture_geometry(
    q1: float,
    q2: float,
    elbow_sign: float,
    elbow0_x: float,
    elbow0_y: float,
    seg_int: np.ndarray,
    seg_real: np.ndarray,
    lengths: np.ndarray,
    grads: np.ndarray,
) -> None:
    """Lengths L (6,) m and dL/dq (6, 2) m/rad of the six muscles at one posture.

    The single-posture form of ``MuscleSet.lengths_and_moment_arms`` (which
    returns R = -dL/dq): the point kinematics of ``MuscleSet._points``, then
    per segment the wrap of ``wrapping.wrap_geometry`` (L = |Q - P| straight,
    or the two tangents plus r theta wrapped) and the envelope-theorem
    gradient of ``wrapping.segment``, dL = u_Q . dQ - u_P . dP + (u_P - u_Q) . dC,
    summed per muscle in segment order. Work whose result is known is
    skipped: torso points (fixed, zero derivatives), the constants of a torso
    start point about the shoulder, the straight-line direction of a segment
    that wraps.

    Args:
        q1, q2: shoulder and elbow angles, rad (finite; not checked here).
        elbow_sign: +1 / -1, the elbow axis relative to the shoulder's.
        elbow0_x, elbow0_y: in-plane elbow position at q = 0, m.
        seg_int: (S, 5) int64 per segment (columns ``_SI_*``): body of the
            start and end point (0 torso, 1 upper arm, 2 forearm), wrap joint
            (-1 straight, 0 shoulder, 1 elbow), owning muscle 0..5, and 1 when
            the start point's constants about the shoulder are precomputed.
        seg_real: (S, 8) per segment (columns ``_SR_*``): start and end point
            at q = 0 in-plane (forearm points minus the elbow), m; wrap radius,
            m, and sense (+1 / -1); the precomputed distance (m) and tangent
            angle (rad) of the start point about the shoulder.
        lengths: (6,) output, overwritten. grads: (6, 2) output, overwritten.
    """
    _posture_geometry(
        q1, q2, elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real, lengths, grads, True
    )


@kernel
def _posture_geometry(
    q1, q2, elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real, lengths, grads, with_grads,
    with_lengths=True,
) -> None:
    """``one_posture_geometry``; with ``with_grads`` False only the lengths are computed
    (``grads`` is not touched): the wrap's tangent points, the unit vectors and the
    gradient sums are skipped, about a quarter of the work of a posture. With
    ``with_lengths`` False only the gradients are (``lengths`` is not touched: any
    float64 1-D array, e.g. an empty one, so that one posture's moment arms need no
    scratch allocation)."""
    es = elbow_sign
    c1, s1 = math.cos(q1), math.sin(q1)
    th2 = q1 + es * q2
    c2, s2 = math.cos(th2), math.sin(th2)
    ex, ey = c1 * elbow0_x - s1 * elbow0_y, s1 * elbow0_x + c1 * elbow0_y
    if with_lengths:
        lengths[:] = 0.0
    if with_grads:
        grads[:] = 0.0
    for k in range(seg_int.shape[0]):
        joint, owner = seg_int[k, _SI_JOINT], seg_int[k, _SI_OWNER]
        r, sense = seg_real[k, _SR_RADIUS], seg_real[k, _SR_SENSE]
        ax, ay, a1x, a1y, a2x, a2y = _point_one(
            seg_int[k, _SI_BODY_A], seg_real[k, _SR_AX], seg_real[k, _SR_AY],
            c1, s1, c2, s2, ex, ey, es,
        )
        bx, by, b1x, b1y, b2x, b2y = _point_one(
            seg_int[k, _SI_BODY_B], seg_real[k, _SR_BX], seg_real[k, _SR_BY],
            c1, s1, c2, s2, ex, ey, es,
        )
        wrapped = False
        c1x = c1y = 0.0
        L = upx = upy = uqx = uqy = 0.0
        if joint >= 0:
            cx = cy = 0.0
            if joint == 1:
                cx, cy, c1x, c1y = ex, ey, -ey, ex
            px, py = ax - cx, ay - cy
            if seg_int[k, _SI_FIXED]:
                rp, gp = seg_real[k, _SR_RHO], seg_real[k, _SR_GAMMA]
            else:
                rp = math.sqrt(px * px + py * py)
                gp = math.acos(min(1.0, r / rp))
            qx, qy = bx - cx, by - cy
            rq = math.sqrt(qx * qx + qy * qy)
            # the sweep Delta = sense (alpha_q - alpha_p) mod 2 pi from one atan2 of the
            # angle from p to q (cross and dot product) instead of one per point
            sweep = sense * math.atan2(px * qy - py * qx, px * qx + py * qy)
            if sweep < 0.0:
                sweep += TWO_PI
            gq = math.acos(min(1.0, r / rq))
            arc = sweep - gp - gq
            if arc > 0.0:
                wrapped = True
                tp, tq = math.sqrt(rp * rp - r * r), math.sqrt(rq * rq - r * r)
                L = tp + tq + r * arc
                if not with_grads:
                    lengths[owner] += L
                    continue
                # tangent points C + r (cos b, sin b), b_p = alpha_p + sense gamma_p and
                # b_q = alpha_q - sense gamma_q, by angle addition with cos gamma = r / rho,
                # sin gamma = t / rho: no trigonometric call
                ep, eq = r / (rp * rp), r / (rq * rq)
                tpx, tpy = ep * (px * r - sense * py * tp), ep * (py * r + sense * px * tp)
                tqx, tqy = eq * (qx * r + sense * qy * tq), eq * (qy * r - sense * qx * tq)
                upx, upy = (tpx - px) / tp, (tpy - py) / tp
                uqx, uqy = (qx - tqx) / tq, (qy - tqy) / tq
        if not wrapped:
            dx, dy = bx - ax, by - ay
            L = math.sqrt(dx * dx + dy * dy)
            if not with_grads:
                lengths[owner] += L
                continue
            if L > DEGENERATE_LENGTH:
                upx, upy = uqx, uqy = dx / L, dy / L
            else:
                upx = upy = uqx = uqy = 0.0
        if with_lengths:
            lengths[owner] += L
        grads[owner, 0] += (
            uqx * b1x + uqy * b1y - upx * a1x - upy * a1y
            + (upx - uqx) * c1x + (upy - uqy) * c1y
        )
        grads[owner, 1] += uqx * b2x + uqy * b2y - upx * a2x - upy * a2y


@kernel
def one_posture_moment_arms(
    q1: float,
    q2: float,
    elbow_sign: float,
    elbow0_x: float,
    elbow0_y: float,
    seg_int: np.ndarray,
    seg_real: np.ndarray,
) -> np.ndarray:
    """Moment arms R = -dL/dq (M, 2), m, at one posture: ``one_posture_geometry`` negated.

    A kernel of its own so that the negation and the allocations happen in
    compiled code (from Python each costs about as much as the geometry).
    Arguments as ``one_posture_geometry``; returns a fresh array.
    """
    m = seg_int[seg_int.shape[0] - 1, _SI_OWNER] + 1  # owners are non-decreasing
    lengths, R = np.empty(m), np.empty((m, 2))
    one_posture_geometry(q1, q2, elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real, lengths, R)
    for i in range(m):
        R[i, 0], R[i, 1] = -R[i, 0], -R[i, 1]
    return R


# ---------------------------------------------------------------- the public geometry's kernels
# ``tables`` below is ``MuscleSet.kernel_tables`` passed as one tuple, (elbow_sign,
# elbow0_x, elbow0_y, seg_int, seg_real); the number of muscles M is read from the
# outputs. The ``*_one`` kernels take one posture q (2,) and return False, leaving the
# output unspecified, when q (or v) has not two entries or an input entry is NaN or
# infinite (the caller's checked path then names it); ``MuscleSet`` calls them through
# their ``*_entry`` (``_jit.EntryPoint``: no per-call typing) once it has tested that
# each vector is a 1-D float64 ndarray (and F of length M). The ``*_rows`` kernels loop
# over N postures (N, 2), C-contiguous and checked, writing into the caller's (N, ...)
# outputs through one (M,) + (M, 2) scratch per block of postures (below).


@kernel
def _all_finite(x) -> bool:
    for k in range(x.shape[0]):
        if not math.isfinite(x[k]):
            return False
    return True


@kernel
def _pair(x) -> bool:
    """x is a joint vector: two entries, both finite."""
    return x.shape[0] == 2 and math.isfinite(x[0]) and math.isfinite(x[1])


@kernel
def _geometry(q1, q2, tables, lengths, grads) -> None:
    """``one_posture_geometry`` with its tables as one tuple."""
    es, ex, ey, seg_int, seg_real = tables
    one_posture_geometry(q1, q2, es, ex, ey, seg_int, seg_real, lengths, grads)


@kernel
def _lengths(q1, q2, tables, lengths, unused) -> None:
    """The lengths of ``one_posture_geometry`` alone, tables as one tuple; ``unused`` is
    any float64 (k, 2) array (typed like the gradients, never touched)."""
    es, ex, ey, seg_int, seg_real = tables
    _posture_geometry(q1, q2, es, ex, ey, seg_int, seg_real, lengths, unused, False)


@kernel
def lengths_one(q, tables, out) -> bool:
    """Path lengths L (M,) m at one posture q (2,) rad, into ``out``."""
    if not _pair(q):
        return False
    _lengths(q[0], q[1], tables, out, np.empty((0, 2)))
    return True


@kernel
def moment_arms_one(q, tables, out) -> bool:
    """Moment arms R = -dL/dq (M, 2) m at one posture q (2,) rad, into ``out``."""
    if not _pair(q):
        return False
    es, ex, ey, seg_int, seg_real = tables
    # the lengths are not wanted: out[:, 0] stands in for them, never written
    _posture_geometry(q[0], q[1], es, ex, ey, seg_int, seg_real, out[:, 0], out, True, False)
    for i in range(out.shape[0]):
        out[i, 0], out[i, 1] = -out[i, 0], -out[i, 1]
    return True


@kernel
def lengths_and_moment_arms_one(q, tables, lengths, R) -> bool:
    """L (M,) m and R = -dL/dq (M, 2) m at one posture q (2,) rad, into the outputs."""
    if not _pair(q):
        return False
    _geometry(q[0], q[1], tables, lengths, R)
    for i in range(R.shape[0]):
        R[i, 0], R[i, 1] = -R[i, 0], -R[i, 1]
    return True


@kernel
def velocities_one(q, v, tables, out) -> bool:
    """Lengthening speeds dL/dt = dL/dq q' (M,) m/s at one posture, into ``out``."""
    if not (_pair(q) and _pair(v)):
        return False
    grads = np.empty((out.shape[0], 2))
    _geometry(q[0], q[1], tables, out, grads)
    for i in range(out.shape[0]):
        out[i] = grads[i, 0] * v[0] + grads[i, 1] * v[1]
    return True


@kernel
def torque_one(q, F, tables, out) -> bool:
    """Joint torque tau = R^T F = -(dL/dq)^T F (2,) N m at one posture, into ``out``."""
    if not (_pair(q) and _all_finite(F)):
        return False
    m = F.shape[0]
    grads = np.empty((m, 2))
    _geometry(q[0], q[1], tables, np.empty(m), grads)
    out[0] = out[1] = 0.0
    for i in range(m):
        out[0] -= grads[i, 0] * F[i]
        out[1] -= grads[i, 1] * F[i]
    return True


# The types the single-posture kernels are called with (``EntryPoint``): postures and
# tensions 1-D of any layout, the tables as ``segment_tables`` makes them, C outputs.
_VEC, _OUT1, _OUT2 = float64[:], float64[::1], float64[:, ::1]
_TABLES = types.Tuple(
    (float64, float64, float64, types.Array(int64, 2, "C"), types.Array(float64, 2, "C"))
)
lengths_entry = EntryPoint(lengths_one, boolean(_VEC, _TABLES, _OUT1))
moment_arms_entry = EntryPoint(moment_arms_one, boolean(_VEC, _TABLES, _OUT2))
lengths_and_moment_arms_entry = EntryPoint(
    lengths_and_moment_arms_one, boolean(_VEC, _TABLES, _OUT1, _OUT2)
)
velocities_entry = EntryPoint(velocities_one, boolean(_VEC, _VEC, _TABLES, _OUT1))
torque_entry = EntryPoint(torque_one, boolean(_VEC, _VEC, _TABLES, _OUT1))


# A batch runs in blocks of postures: ``_*_block`` is the loop over postures
# [start, stop) through one (M,) + (M, 2) scratch; ``*_rows`` runs one block (all N
# postures) on the calling thread and ``*_rows_parallel`` splits N into blocks on
# numba's threads (``prange``; each posture is independent, about a microsecond of
# work). The caller picks (``ROWS_PARALLEL_MIN``): a parallel region costs a few
# microseconds to start, the whole of a small batch. Both hold the GIL (no
# ``nogil``), so two Python threads never run them at once: numba's workqueue
# threading layer, which is not thread safe, is safe here.

#: Smallest batch that ``MuscleSet`` hands to the ``*_rows_parallel`` kernels.
ROWS_PARALLEL_MIN = 2048


@kernel
def _block_bounds(n, blocks, b):
    """[start, stop) of block b of ``blocks`` near-equal blocks of n postures."""
    return (n * b) // blocks, (n * (b + 1)) // blocks


@kernel
def _geometry_block(q, tables, lengths, R, start, stop) -> None:
    m = max(lengths.shape[1], R.shape[1])
    L, G = np.empty(m), np.empty((m, 2))
    if not R.shape[0]:
        for n in range(start, stop):
            _lengths(q[n, 0], q[n, 1], tables, lengths[n], G)
        return
    for n in range(start, stop):
        _geometry(q[n, 0], q[n, 1], tables, L, G)
        if lengths.shape[0]:
            for i in range(m):
                lengths[n, i] = L[i]
        for i in range(m):
            R[n, i, 0], R[n, i, 1] = -G[i, 0], -G[i, 1]


@kernel
def geometry_rows(q, tables, lengths, R) -> None:
    """L (N, M) and R = -dL/dq (N, M, 2) of N postures q (N, 2).

    Either output may have 0 rows: then it is not written (a caller that
    needs only one of them passes an empty array for the other).
    """
    _geometry_block(q, tables, lengths, R, 0, q.shape[0])


@parallel_kernel
def geometry_rows_parallel(q, tables, lengths, R, blocks) -> None:
    """``geometry_rows`` in ``blocks`` blocks on numba's threads (the same values, bit
    for bit). ``blocks`` is an argument, not ``numba.get_num_threads()`` read here,
    because a kernel that reads it cannot be cached."""
    for b in prange(blocks):
        start, stop = _block_bounds(q.shape[0], blocks, b)
        _geometry_block(q, tables, lengths, R, start, stop)


@kernel
def _velocities_block(q, v, tables, out, start, stop) -> None:
    m = out.shape[1]
    L, G = np.empty(m), np.empty((m, 2))
    for n in range(start, stop):
        _geometry(q[n, 0], q[n, 1], tables, L, G)
        for i in range(m):
            out[n, i] = G[i, 0] * v[n, 0] + G[i, 1] * v[n, 1]


@kernel
def velocities_rows(q, v, tables, out) -> None:
    """dL/dt (N, M) m/s of N postures q (N, 2) and joint velocities v (N, 2)."""
    _velocities_block(q, v, tables, out, 0, q.shape[0])


@parallel_kernel
def velocities_rows_parallel(q, v, tables, out, blocks) -> None:
    """``velocities_rows`` in ``blocks`` blocks on numba's threads (the same values)."""
    for b in prange(blocks):
        start, stop = _block_bounds(q.shape[0], blocks, b)
        _velocities_block(q, v, tables, out, start, stop)


@kernel
def _torque_block(q, F, tables, out, start, stop) -> None:
    m = F.shape[1]
    L, G = np.empty(m), np.empty((m, 2))
    for n in range(start, stop):
        _geometry(q[n, 0], q[n, 1], tables, L, G)
        t0 = t1 = 0.0
        for i in range(m):
            t0 -= G[i, 0] * F[n, i]
            t1 -= G[i, 1] * F[n, i]
        out[n, 0], out[n, 1] = t0, t1


@kernel
def torque_rows(q, F, tables, out) -> None:
    """tau = R^T F (N, 2) N m of N postures q (N, 2) and tensions F (N, M)."""
    _torque_block(q, F, tables, out, 0, q.shape[0])


@parallel_kernel
def torque_rows_parallel(q, F, tables, out, blocks) -> None:
    """``torque_rows`` in ``blocks`` blocks on numba's threads (the same values)."""
    for b in prange(blocks):
        start, stop = _block_bounds(q.shape[0], blocks, b)
        _torque_block(q, F, tables, out, start, stop)
