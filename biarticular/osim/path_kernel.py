"""One posture of a wrapped muscle path, compiled: OpenSim 4.6's ``applyWrapObjects`` as a kernel.

``wrapped_path.WrappedPath`` describes one muscle by arrays (below, passed
as one tuple ``muscle``) and calls ``path_rows`` once per posture with the
placements of the frames it needs (through ``path_rows_entry`` /
``path_rows_complex_entry``: ``_jit.EntryPoint``, no per-call typing);
the kernel places the path points in ground, runs the passes over the
PathWraps (each segment wrapped by ``wrap_cylinder.cylinder_segment`` or
``wrap_ellipsoid.ellipsoid_segment`` in its object's frame), keeps OpenSim's
stale wrap-point cache and returns the length. ``wrapped_path``'s module
docstring states the algorithm; this is its only implementation.

A row is one evaluation: float64 placements for the length, or complex128
placements seeded along one coordinate (``seeded_rows``) for the complex
step of the moment arms. Every branch reads the real part, so each row takes
the float row's discrete choices (up to ties decided by round-off).

The muscle's arrays (F frames, P path points, W PathWraps):

* ``point_frame`` (P,) int64: each point's frame slot (0 .. F-1); ``point_loc``
  (P, 3) m: its location in that frame;
* ``wrap_frame`` (W,) int64: the wrap object's frame slot; ``wrap_rot`` (W, 3, 3),
  ``wrap_trans`` (W, 3) m: its pose in that frame (``WrapPose``);
* ``wrap_int`` (W, 7) int64: kind (0 cylinder, 1 ellipsoid), active (0 / 1),
  quadrant axis and sign, method (an index of ``wrap_ellipsoid.METHODS``),
  first and last fixed point of the range (0-based);
* ``wrap_par`` (W, 3) m: (radius, length, 0) of a cylinder, the semi-axes of an
  ellipsoid.
"""

from __future__ import annotations

import math

import numpy as np
from numba import boolean, complex128, float64, int64, types

from .._jit import EntryPoint, kernel
from ..wrap_cylinder import INSIDE_RADIUS, MANDATORY_WRAP, NO_WRAP, WRAPPED, cylinder_segment
from ..wrap_ellipsoid import ellipsoid_segment
from ..wrap_math import COMPLEX_STEP, norm3, sub3

#: GeometryPath::applyWrapObjects' pass limit and convergence threshold (m).
_MAX_PASSES = 8
_CONVERGED = 0.0005
#: ``wrap_int`` columns.
_KIND, _ACTIVE, _AXIS, _SIGN, _METHOD, _FIRST, _LAST = range(7)


@kernel
def _apply(rot, org, pose, trans):
    """R (pose p + t) + o: a wrap-frame point p (3-tuple) to ground."""
    y = (pose[0] + trans[0], pose[1] + trans[1], pose[2] + trans[2])
    return (rot[0, 0] * y[0] + rot[0, 1] * y[1] + rot[0, 2] * y[2] + org[0],
            rot[1, 0] * y[0] + rot[1, 1] * y[1] + rot[1, 2] * y[2] + org[1],
            rot[2, 0] * y[0] + rot[2, 1] * y[1] + rot[2, 2] * y[2] + org[2])


@kernel
def _to_ground(rot, org, pr, pt, x):
    """Wrap frame -> ground: R (Rw x + tw) + o (R, o the body's placement)."""
    y = (pr[0, 0] * x[0] + pr[0, 1] * x[1] + pr[0, 2] * x[2],
         pr[1, 0] * x[0] + pr[1, 1] * x[1] + pr[1, 2] * x[2],
         pr[2, 0] * x[0] + pr[2, 1] * x[1] + pr[2, 2] * x[2])
    return _apply(rot, org, y, pt)


@kernel
def _to_wrap(rot, org, pr, pt, g):
    """Ground -> wrap frame: Rw^T (R^T (g - o) - tw)."""
    d = (g[0] - org[0], g[1] - org[1], g[2] - org[2])
    x = (rot[0, 0] * d[0] + rot[1, 0] * d[1] + rot[2, 0] * d[2] - pt[0],
         rot[0, 1] * d[0] + rot[1, 1] * d[1] + rot[2, 1] * d[2] - pt[1],
         rot[0, 2] * d[0] + rot[1, 2] * d[1] + rot[2, 2] * d[2] - pt[2])
    return (x[0] * pr[0, 0] + x[1] * pr[1, 0] + x[2] * pr[2, 0],
            x[0] * pr[0, 1] + x[1] * pr[1, 1] + x[2] * pr[2, 1],
            x[0] * pr[0, 2] + x[1] * pr[1, 2] + x[2] * pr[2, 2])


@kernel
def _vec(a, i):
    return (a[i, 0], a[i, 1], a[i, 2])


@kernel
def _ground(e_w, e_k, e_pos, c_set, c_pos, i):
    """Entry i's ground position as OpenSim reads it: a wrap point's first one (the cache)."""
    w = e_w[i]
    if w < 0:
        return _vec(e_pos, i)
    k = e_k[i] - 1
    if not c_set[w, k]:
        c_set[w, k] = True
        for j in range(3):
            c_pos[w, k, j] = e_pos[i, j]
    return (c_pos[w, k, 0], c_pos[w, k, 1], c_pos[w, k, 2])


@kernel
def _total(n, e_w, e_k, e_pos, e_surf, c_set, c_pos):
    """The path's length: straight pieces, and a wrap's surface length from its T1 to T2."""
    out = e_surf[0] * 0.0
    for a in range(n - 1):
        b = a + 1
        if e_w[a] >= 0 and e_w[a] == e_w[b]:
            out = out + e_surf[b]
        else:
            gb = _ground(e_w, e_k, e_pos, c_set, c_pos, b)
            ga = _ground(e_w, e_k, e_pos, c_set, c_pos, a)
            out = out + norm3(sub3(gb, ga))
    return out


@kernel
def _remove(n, e_w, e_k, e_pos, e_surf, w):
    """Drop wrap w's two points; returns the new count."""
    m = 0
    for i in range(n):
        if e_w[i] != w:
            e_w[m], e_k[m], e_surf[m] = e_w[i], e_k[i], e_surf[i]
            for j in range(3):
                e_pos[m, j] = e_pos[i, j]
            m += 1
    return m


@kernel
def _insert(n, e_w, e_k, e_pos, e_surf, at, w, g1, g2, surface):
    """Insert wrap w's T1 (at g1) and T2 (at g2, carrying the surface length) at ``at``."""
    for i in range(n - 1, at - 1, -1):
        e_w[i + 2], e_k[i + 2], e_surf[i + 2] = e_w[i], e_k[i], e_surf[i]
        for j in range(3):
            e_pos[i + 2, j] = e_pos[i, j]
    e_w[at], e_k[at], e_surf[at] = w, 1, surface * 0.0
    e_w[at + 1], e_k[at + 1], e_surf[at + 1] = w, 2, surface
    for j in range(3):
        e_pos[at, j], e_pos[at + 1, j] = g1[j], g2[j]
    return n + 2


@kernel
def _fixed_entry(n, e_w, e_k, point):
    for i in range(n):
        if e_w[i] < 0 and e_k[i] == point:
            return i
    return -1


@kernel
def path_length(rot, org, point_frame, point_loc, wrap_frame, wrap_rot, wrap_trans, wrap_int,
                wrap_par, several, segments):
    """One row: (L (m, the row's dtype), passes, whether the final path holds a wrap point).

    ``rot`` (F, 3, 3), ``org`` (F, 3) m: the frames' placements in ground
    (float64 or complex128); the muscle's arrays as the module docstring
    says; ``several``: the path has more than one PathWrap (the passes, the
    cylinders' refinement). ``segments`` (W,) int64 receives, per PathWrap,
    the 0-based index of the last fixed point before its T1 in the final
    path (-1: not in it).
    """
    n_pts, n_wraps = point_loc.shape[0], wrap_int.shape[0]
    size = n_pts + 2 * n_wraps
    e_w = np.full(size, -1, np.int64)  # wrap index, -1 for a fixed point
    e_k = np.zeros(size, np.int64)  # fixed point index, or 1 / 2 for T1 / T2
    e_pos = np.zeros((size, 3), rot.dtype)  # ground position (m)
    e_surf = np.zeros(size, rot.dtype)  # surface length carried by a T2 (m)
    c_set = np.zeros((n_wraps, 2), np.bool_)  # the stale cache of each wrap point
    c_pos = np.zeros((n_wraps, 2, 3), rot.dtype)
    for k in range(n_pts):
        g = _apply(rot[point_frame[k]], org[point_frame[k]], _vec(point_loc, k), (0.0, 0.0, 0.0))
        e_k[k] = k
        for j in range(3):
            e_pos[k, j] = g[j]
    n = n_pts
    order = np.arange(n_wraps)
    result = np.zeros(n_wraps, np.int64)
    last, passes = math.inf, 0
    length = _total(n, e_w, e_k, e_pos, e_surf, c_set, c_pos)
    n_passes = _MAX_PASSES if several else min(1, n_wraps)
    for kk in range(n_passes):
        passes += 1
        result[:] = NO_WRAP
        for i in range(n_wraps):
            w = order[i]
            n = _remove(n, e_w, e_k, e_pos, e_surf, w)
            if wrap_int[w, _ACTIVE] == 0:
                continue  # GeometryPath: result NO_WRAP, no points
            rot_w, org_w = rot[wrap_frame[w]], org[wrap_frame[w]]
            pr, pt = wrap_rot[w], _vec(wrap_trans, w)
            axis, sign = wrap_int[w, _AXIS], wrap_int[w, _SIGN]
            start = _fixed_entry(n, e_w, e_k, wrap_int[w, _FIRST])
            end = _fixed_entry(n, e_w, e_k, wrap_int[w, _LAST])
            best, least = -1, math.inf
            zero = e_surf[0] * 0.0
            b1, b2, b_surf = (zero, zero, zero), (zero, zero, zero), zero
            for j in range(start, end):
                if e_w[j] >= 0 and e_w[j] == e_w[j + 1]:
                    continue  # inside another wrap's surface path
                a = _to_wrap(rot_w, org_w, pr, pt, _vec(e_pos, j))
                b = _to_wrap(rot_w, org_w, pr, pt, _vec(e_pos, j + 1))
                if wrap_int[w, _KIND] == 0:
                    status, t1, t2, surface = cylinder_segment(
                        a, b, wrap_par[w, 0], wrap_par[w, 1], axis, sign, several)
                else:
                    status, t1, t2, surface = ellipsoid_segment(
                        a, b, (wrap_par[w, 0], wrap_par[w, 1], wrap_par[w, 2]), axis, sign,
                        wrap_int[w, _METHOD])
                result[i] = status
                if status == MANDATORY_WRAP:
                    best, b1, b2, b_surf = j + 1, t1, t2, surface
                    break
                if status == WRAPPED:
                    ga = _ground(e_w, e_k, e_pos, c_set, c_pos, j)
                    gb = _ground(e_w, e_k, e_pos, c_set, c_pos, j + 1)
                    change = (norm3(sub3(ga, _to_ground(rot_w, org_w, pr, pt, t1))) + surface
                              + norm3(sub3(gb, _to_ground(rot_w, org_w, pr, pt, t2)))
                              - norm3(sub3(gb, ga)))
                    if change.real < least:
                        best, b1, b2, b_surf, least = j + 1, t1, t2, surface, change.real
            if best >= 0:
                n = _insert(n, e_w, e_k, e_pos, e_surf, best, w,
                            _to_ground(rot_w, org_w, pr, pt, b1),
                            _to_ground(rot_w, org_w, pr, pt, b2), b_surf)
        length = _total(n, e_w, e_k, e_pos, e_surf, c_set, c_pos)
        if abs(length.real - last) < _CONVERGED:
            break
        last = length.real
        if kk == 0 and n_wraps > 1 and result[0] == NO_WRAP and result[1] == INSIDE_RADIUS:
            order[0], order[1] = 1, 0
            n = _remove(n, e_w, e_k, e_pos, e_surf, 0)
    segments[:] = -1
    fixed, wrapped = -1, False
    for i in range(n):
        if e_w[i] < 0:
            fixed = e_k[i]
        else:
            wrapped = True
            if e_k[i] == 1:
                segments[e_w[i]] = fixed
    return length, passes, wrapped


@kernel
def path_rows(rot, org, muscle, segments):
    """``path_length`` on K rows of placements ``rot`` (K, F, 3, 3), ``org`` (K, F, 3):
    (L (K,) of their dtype, passes and wrapped of the last row); ``segments`` (W,)
    receives the last row's. ``muscle``: the tuple (point_frame, point_loc, wrap_frame,
    wrap_rot, wrap_trans, wrap_int, wrap_par, several)."""
    point_frame, point_loc, wrap_frame, wrap_rot, wrap_trans, wrap_int, wrap_par, several = muscle
    n = rot.shape[0]
    lengths = np.empty(n, rot.dtype)
    passes, wrapped = 0, False
    for k in range(n):
        lengths[k], passes, wrapped = path_length(
            rot[k], org[k], point_frame, point_loc, wrap_frame, wrap_rot, wrap_trans, wrap_int,
            wrap_par, several, segments)
    return lengths, passes, wrapped


@kernel
def seeded_rows(rot, org, jac):
    """The complex-step rows of the moment arms: row j seeded along coordinate q_j.

    ``rot`` (F, 3, 3), ``org`` (F, 3) m, ``jac`` (F, 6, nq) each frame's
    Jacobian (LOCAL_WORLD_ALIGNED: linear v_j, angular w_j). Returns
    (R + i h [w_j]x R (nq, F, 3, 3), o + i h v_j (nq, F, 3)), h = COMPLEX_STEP:
    d(R s + o)/dq_j = w_j x (R s) + v_j.
    """
    n_frames, nq = rot.shape[0], jac.shape[2]
    rc = np.empty((nq, n_frames, 3, 3), np.complex128)
    oc = np.empty((nq, n_frames, 3), np.complex128)
    h = 1j * COMPLEX_STEP
    for j in range(nq):
        for f in range(n_frames):
            w = (jac[f, 3, j], jac[f, 4, j], jac[f, 5, j])
            for c in range(3):
                col = (rot[f, 0, c], rot[f, 1, c], rot[f, 2, c])
                wx = (w[1] * col[2] - w[2] * col[1], w[2] * col[0] - w[0] * col[2],
                      w[0] * col[1] - w[1] * col[0])
                for r in range(3):
                    rc[j, f, r, c] = rot[f, r, c] + h * wx[r]
            for r in range(3):
                oc[j, f, r] = org[f, r] + h * jac[f, r, j]
    return rc, oc


# The types ``WrappedPath`` calls the kernels with (``EntryPoint``): its own arrays, made
# by ``WrappedPath._kernel_arrays`` and ``seeded_rows``, all C-contiguous.
_C = "C"
MUSCLE = types.Tuple((
    types.Array(int64, 1, _C), types.Array(float64, 2, _C), types.Array(int64, 1, _C),
    types.Array(float64, 3, _C), types.Array(float64, 2, _C), types.Array(int64, 2, _C),
    types.Array(float64, 2, _C), boolean,
))


def _rows_signature(dtype):
    out = types.Tuple((types.Array(dtype, 1, _C), int64, boolean))
    return out(types.Array(dtype, 4, _C), types.Array(dtype, 3, _C), MUSCLE,
               types.Array(int64, 1, _C))


path_rows_entry = EntryPoint(path_rows, _rows_signature(float64))
path_rows_complex_entry = EntryPoint(path_rows, _rows_signature(complex128))
seeded_rows_entry = EntryPoint(seeded_rows, types.Tuple((
    types.Array(complex128, 4, _C), types.Array(complex128, 3, _C)))(
    types.Array(float64, 3, _C), types.Array(float64, 2, _C), types.Array(float64, 3, _C)))
