"""How OpenSim and MuJoCo wrap a planar segment over a cylinder, as numpy.

Our wrap is one-sided by a sweep sense (``biarticular.wrapping``): the path
goes round the chosen side whenever the straight line does not clear the disc
on that side. Neither engine has that rule. OpenSim's ``WrapCylinder`` has a
*quadrant* ("+x": the half-plane x >= 0 of the cylinder frame is active) and
MuJoCo's cylinder a *side site* (a direction in the cylinder's plane); each
decides from it whether to wrap and which way round. The functions here
restate the two decisions for points in the cylinder's plane (z = 0), line by
line from the engines' sources (OpenSim 4.6 ``WrapCylinder::wrapLine``;
MuJoCo ``wrap_circle`` in ``engine_util_misc.c``), so that the exporter can
choose, for each wrap, a quadrant axis / side direction under which the
engine's path is ours over the whole joint range, and refuse a wrap for which
none exists. They are a search aid: the tests compare the exported files with
ours in the real engines, not with these functions.

All take ``p``, ``q`` (n, 2): the segment's start and end in the cylinder's
frame, relative to its axis (m), the active direction along +x, and the
radius r (m), and return the path length (n,) of that segment (m).
"""

from __future__ import annotations

import numpy as np

#: MuJoCo's mjMINVAL.
_MJ_MINVAL = 1e-15


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _norm(a: np.ndarray) -> np.ndarray:
    return np.sqrt(_dot(a, a))


def _perp(a: np.ndarray) -> np.ndarray:
    return np.stack([-a[..., 1], a[..., 0]], axis=-1)


def _pick(mask: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.where(mask[..., None], a, b)


def opensim_quadrant_length(p: np.ndarray, q: np.ndarray, r: float) -> np.ndarray:
    """Length of OpenSim's path P -> Q over a ``WrapCylinder`` with quadrant "+x" (m).

    The decision: with s(X) = [X_x >= 0] (OpenSim's DSIGN), N the foot of the
    perpendicular from the axis on the line PQ at fraction t, and "hits" the
    segment crossing the disc (|N| < r, 0 < t < 1): if s(P) or s(Q), wrap iff
    it hits, or s(P) != s(Q) and not s(N); if neither point is active, wrap.
    Then the tangent pair (counter-clockwise r1a -> r2b or clockwise r1b ->
    r2a) is chosen by which candidate tangent points are active, a "long
    wrap" flag by the sign of (r1 + r2) . ((r1 - P) + (r2 - Q)), and the arc is
    r |theta| with theta the signed angle from r1 to r2 (2 pi - theta for a
    long wrap).
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    d = q - p
    t = -_dot(p, d) / _dot(d, d)
    near = p + t[..., None] * d
    hits = (_dot(near, near) < r * r) & (t > 0.0) & (t < 1.0)
    sp, sq, sn = p[..., 0] >= 0.0, q[..., 0] >= 0.0, near[..., 0] >= 0.0
    wraps = np.where(sp | sq, hits | ((sp != sq) & ~sn), True)
    inside = (_dot(p, p) < r * r) | (_dot(q, q) < r * r)

    def tangents(x):
        rho = _norm(x)
        v = x / rho[..., None]
        dist = r * r / rho
        h = np.sqrt(np.maximum(r * r - dist**2, 0.0))
        base = dist[..., None] * v
        return base + h[..., None] * _perp(v), base - h[..., None] * _perp(v)

    r1a, r1b = tangents(p)
    r2a, r2b = tangents(q)
    on = {k: v[..., 0] >= 0.0 for k, v in (("1a", r1a), ("1b", r1b), ("2a", r2a), ("2b", r2b))}
    cos_alpha = _dot(r1a, r2b) / (_norm(r1a) * _norm(r2b))
    cos_beta = _dot(r1b, r2a) / (_norm(r1b) * _norm(r2a))
    alpha_gt_beta = np.arccos(np.clip(cos_alpha, -1, 1)) > np.arccos(np.clip(cos_beta, -1, 1))
    # ccw: the pair (r1a, r2b); else (r1b, r2a); case by case as in wrapLine
    both = on["1a"] & on["1b"]
    only_a = on["1a"] & ~on["1b"]
    only_b = ~on["1a"] & on["1b"]
    ccw = np.where(
        both,
        ~on["2a"],
        np.where(
            only_a,
            True,
            np.where(
                only_b, False, np.where(on["2a"], False, np.where(on["2b"], True, alpha_gt_beta))
            ),
        ),
    )
    r1 = _pick(ccw, r1a, r1b)
    r2 = _pick(ccw, r2b, r2a)
    long_wrap = _dot(r1 + r2, (r1 - p) + (r2 - q)) < 0.0
    theta = np.arctan2(r1[..., 0] * r2[..., 1] - r1[..., 1] * r2[..., 0], _dot(r1, r2))
    theta = np.where(long_wrap, 2.0 * np.pi - theta, theta)
    wrapped = _norm(r1 - p) + r * np.abs(theta) + _norm(q - r2)
    return np.where(wraps & ~inside, wrapped, _norm(d))


def _segments_cross(p1, p2, p3, p4) -> np.ndarray:
    """MuJoCo's ``is_intersect``: do the 2-D segments p1-p2 and p3-p4 cross? (n,) bool."""
    det = (p4[..., 1] - p3[..., 1]) * (p2[..., 0] - p1[..., 0]) - (p4[..., 0] - p3[..., 0]) * (
        p2[..., 1] - p1[..., 1]
    )
    ok = np.abs(det) >= _MJ_MINVAL
    safe = np.where(ok, det, 1.0)
    a = (
        (p4[..., 0] - p3[..., 0]) * (p1[..., 1] - p3[..., 1])
        - (p4[..., 1] - p3[..., 1]) * (p1[..., 0] - p3[..., 0])
    ) / safe
    b = (
        (p2[..., 0] - p1[..., 0]) * (p1[..., 1] - p3[..., 1])
        - (p2[..., 1] - p1[..., 1]) * (p1[..., 0] - p3[..., 0])
    ) / safe
    return ok & (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)


def mujoco_side_length(p: np.ndarray, q: np.ndarray, r: float) -> np.ndarray:
    """Length of MuJoCo's path P -> Q over a cylinder whose side site lies along +x (m).

    The decision: no wrap when the point of the segment nearest the axis is
    outside the disc and on the side site's side (x >= 0); else of the two
    tangent pairs the one whose normalised tangent-point sum points most
    along the side (a pair whose tangent lines cross is penalised), no wrap if
    even that pair's tangent lines cross, and the arc from the first tangent
    point to the second the way that pair goes (clockwise for MuJoCo's
    solution 0, counter-clockwise for solution 1).
    """
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    sq0, sq1, sqrad = _dot(p, p), _dot(q, q), r * r
    dif = q - p
    dd = _dot(dif, dif)
    a = np.clip(-_dot(dif, p) / np.where(dd > 0, dd, 1.0), 0.0, 1.0)
    near = p + a[..., None] * dif
    no_wrap = (sq0 < sqrad) | (sq1 < sqrad) | (dd < _MJ_MINVAL)
    no_wrap |= (_dot(near, near) > sqrad) & (r * near[..., 0] >= 0.0)
    s0r = np.sqrt(np.maximum(sq0 - sqrad, 0.0))
    s1r = np.sqrt(np.maximum(sq1 - sqrad, 0.0))
    sols, good = [], []
    for sgn in (1.0, -1.0):
        t0 = np.stack(
            [(p[..., 0] * sqrad + sgn * r * p[..., 1] * s0r) / sq0,
             (p[..., 1] * sqrad - sgn * r * p[..., 0] * s0r) / sq0], axis=-1)
        t1 = np.stack(
            [(q[..., 0] * sqrad - sgn * r * q[..., 1] * s1r) / sq1,
             (q[..., 1] * sqrad + sgn * r * q[..., 0] * s1r) / sq1], axis=-1)
        mid = t0 + t1
        n = _norm(mid)
        g = r * np.where(n > 0, mid[..., 0] / np.where(n > 0, n, 1.0), 1.0)
        g = np.where(_segments_cross(p, t0, q, t1), -10000.0, g)
        sols.append((t0, t1))
        good.append(g)
    second = ~(good[0] > good[1])
    t0 = _pick(second, sols[1][0], sols[0][0])
    t1 = _pick(second, sols[1][1], sols[0][1])
    no_wrap |= _segments_cross(p, t0, q, t1)
    cos_angle = _dot(t0, t1) / (_norm(t0) * _norm(t1))
    angle = np.arccos(np.clip(cos_angle, -1.0, 1.0))
    cross = t0[..., 1] * t1[..., 0] - t0[..., 0] * t1[..., 1]
    flip = ((cross > 0) & second) | ((cross < 0) & ~second)
    angle = np.where(flip, 2.0 * np.pi - angle, angle)
    wrapped = _norm(t0 - p) + r * angle + _norm(q - t1)
    return np.where(no_wrap, np.sqrt(dd), wrapped)
