"""One path segment over an ellipsoid in 3-D, as OpenSim 4.6's ``WrapEllipsoid`` computes it.

Points are in the ellipsoid's frame (centre at the origin, semi-axes
a = (a_x, a_y, a_z) along x, y, z: the frame of ``wrap_pose.WrapPose``), in
m. OpenSim's path over an ellipsoid is itself an approximation of the
geodesic: a curve in one plane, sampled as a polyline. This module ports
``WrapEllipsoid::wrapLine`` statement by statement (a plain-Python port of
the C++, one segment at a time), in OpenSim's scaled coordinates
(every length times f = 3 / (a_x + a_y + a_z)):

1. no wrap unless the straight line P1 -> P2 enters the ellipsoid with both
   crossings strictly between P1 and P2 (``INSIDE_RADIUS`` if P1 or P2 is
   inside: sum((p / a)^2) < 1 - 1e-4);
2. the wrapping plane through P1, P2 and a surface point c1: the "hybrid"
   method (OpenSim's default) blends Frans' closest point from where the
   line crosses the coordinate plane most perpendicular to it with the mean
   of the 300-sample "fan" of closest points from the chord; "midpoint" uses
   the closest point from the chord's midpoint; "axial" Frans' alone; a
   constrained quadrant mirrors c1 onto the active side;
3. tangent points r1, r2 in that plane: OpenSim's damped Gauss-Newton
   (``calcTangentPoint``) on the four conditions "on the plane, on the
   surface, tangent-plane through P";
4. the surface path: the plane's section, sampled at equal angles about an
   axis point a0 into N = min(499, floor(|r1 - r2| / 1 mm)) pieces (one
   chord below 1 mm), and its polyline length; taken the far way round when
   the near way leaves towards P1 or P2 (constrained quadrants only).

The segment's length is L = |r1 - P1| + (polyline length) + |P2 - r2|.

Derivatives: ``ellipsoid_wrap_gradient`` runs the same port on complex
numbers (the complex step of ``wrap_cylinder``; comparisons, iteration
counts and the piece count N follow the real part), giving the exact
derivative of OpenSim's L where those discrete choices stay fixed. L itself
steps by ~1e-8 m where N changes (every millimetre of chord), which the
gradient does not see. (The geodesic's envelope gradient, the unit vectors
(P - r) / |P - r| at each end, is off OpenSim's by 0.7 % in the median, 4 %
at the 90th percentile: OpenSim's planar path is not a shortest path.)
"""

from __future__ import annotations

import cmath
import math
from typing import NamedTuple

import numpy as np

from ._validation import as_array
from .wrap_cylinder import INSIDE_RADIUS, MANDATORY_WRAP, NO_WRAP
from .wrap_pose import parse_quadrant

#: WrapEllipsoid.cpp's constants.
_TINY = 1e-8
_MU_BLEND_MIN = 0.7073
_MU_BLEND_MAX = 0.9
_FAN_SAMPLES = 300
_SV_BOUNDARY_BLEND = 0.3
_ROUNDOFF = 2e-13
_EPS = np.finfo(float).eps
METHODS = ("hybrid", "midpoint", "axial")


def _is_complex(*vectors):
    return any(isinstance(x, complex) for v in vectors for x in v)


def _sqrt(x):
    """sqrt, NaN for a negative real as in C, analytic for a complex step."""
    if isinstance(x, complex):
        return cmath.sqrt(x)
    return math.sqrt(x) if x >= 0.0 else math.nan


def _fabs(x):
    """|x| that carries a complex step: the sign of the real part."""
    return -x if x.real < 0.0 else x


def _cos(x):
    return cmath.cos(x) if isinstance(x, complex) else math.cos(x)


def _sin(x):
    return cmath.sin(x) if isinstance(x, complex) else math.sin(x)


def _unit(v):
    """WrapMath::NormalizeOrZero on a list of 3 floats."""
    mag = _sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if mag.real >= _EPS:
        return [x / mag for x in v]
    return [0.0, 0.0, 0.0]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def _ellipse_closest(a, b, u, v):
    """closestPointToEllipse: the point (x, y) of (x/a)^2 + (y/b)^2 = 1 nearest (u, v)."""
    a2, b2 = a * a, b * b
    a2u2, b2v2 = a2 * u * u, b2 * v * v
    near_x, near_y = abs(u.real) <= _ROUNDOFF, abs(v.real) <= _ROUNDOFF
    if near_x and near_y:
        return ((-a if u.real < 0.0 else a), v) if a < b else (u, (-b if v.real < 0.0 else b))
    if near_x:
        if a >= b or abs(v.real) >= b - a2 / b:
            return u, (b if v.real >= 0 else -b)
        y = b2 * v / (b2 - a2)
        return a * _sqrt(_fabs(1 - (y / b) ** 2)), y
    if near_y:
        if b >= a or abs(u.real) >= a - b2 / a:
            return (a if u.real >= 0 else -a), v
        x = a2 * u / (a2 - b2)
        return x, b * _sqrt(_fabs(1 - (x / a) ** 2))
    inside = ((u / a) ** 2 + (v / b) ** 2).real < 1.0
    t = 0.0 if inside else max(a, b) * _sqrt(u * u + v * v)
    for _ in range(64):
        p, q = t + a2, t + b2
        p2, q2 = p * p, q * q
        f = p2 * q2 - a2u2 * q2 - b2v2 * p2
        if abs(f.real) < 1e-9:
            break
        t -= f / (2.0 * (p * q * (p + q) - a2u2 * q - b2v2 * p))
    return a2 * u / p, b2 * v / q


def _closest(a, point, dims, special=-1):
    """findClosestPoint: the point (3,) of the ellipsoid a (3,) nearest ``point`` (3,).

    OpenSim returns no point (leaves its output unchanged) when Newton's 64
    steps fail in the general case; None here.
    """
    u, v, w = point
    if special < 0:
        best = math.inf
        for i in range(3):
            if abs(point[i].real) <= _ROUNDOFF:
                radii = sum(dims[j] for j in range(3) if j != i)
                if best > radii:
                    special, best = i, radii
    if special == 0:
        y, z = _ellipse_closest(a[1], a[2], v, w)
        return [u, y, z]
    if special == 1:
        z, x = _ellipse_closest(a[2], a[0], w, u)
        return [x, v, z]
    if special == 2:
        x, y = _ellipse_closest(a[0], a[1], u, v)
        return [x, y, w]
    a2, b2, c2 = a[0] ** 2, a[1] ** 2, a[2] ** 2
    a2u2, b2v2, c2w2 = a2 * u * u, b2 * v * v, c2 * w * w
    if ((u / a[0]) ** 2 + (v / a[1]) ** 2 + (w / a[2]) ** 2).real < 1.0:
        t = 0.0
    else:
        t = max(a) * _sqrt(u * u + v * v + w * w)
    for _ in range(64):
        p, q, r = t + a2, t + b2, t + c2
        p2, q2, r2 = p * p, q * q, r * r
        f = p2 * q2 * r2 - a2u2 * q2 * r2 - b2v2 * p2 * r2 - c2w2 * p2 * q2
        if abs(f.real) < 1e-9:
            return [a2 * u / p, b2 * v / q, c2 * w / r]
        pq, pr, qr = p * q, p * r, q * r
        fp = 2.0 * (pq * r * (qr + pr + pq) - a2u2 * qr * (q + r) - b2v2 * pr * (p + r)
                    - c2w2 * pq * (p + q))
        t -= f / fp
    return None


def _residuals(r1, d1, p1, a, vs, vs4):
    nr1 = [2.0 * r1[i] / (a[i] * a[i]) for i in range(3)]
    ee = [
        _dot(vs, r1) + vs4,
        -1.0 + sum((r1[i] / a[i]) ** 2 for i in range(3)),
        _dot(nr1, r1) + d1,
        _dot(nr1, p1) + d1,
    ]
    return ee, sum(e * e for e in ee)


def _div(x, y):
    """x / y with IEEE semantics (C's), where Python would raise on y == 0."""
    if y != 0.0:
        return x / y
    if x == 0.0 or x != x:
        return math.nan
    return math.copysign(math.inf, x.real) * math.copysign(1.0, y.real)


def _tangent_point(p1e, r1, p1, a, vs, vs4):
    """calcTangentPoint: r1 moved to the plane (vs, vs4), on the surface, tangent from p1."""
    if abs(p1e.real) < 1e-4:
        return list(p1)
    r1 = list(r1)
    d1 = -_dot([2.0 * r1[i] / (a[i] * a[i]) for i in range(3)], r1)
    ee, ssq = _residuals(r1, d1, p1, a, vs, vs4)
    ssqo = ssq
    alpha = 0.01
    nit = 0
    while ssq.real > _TINY and nit < 50:
        nit += 1
        dedth = np.zeros((4, 4), dtype=complex if _is_complex(r1, p1) else float)
        for i in range(3):
            dedth[i] = (vs[i], 2.0 * r1[i] / a[i] ** 2, 2.0 * (2.0 * r1[i]) / a[i] ** 2,
                        2.0 * p1[i] / a[i] ** 2)
        dedth[3] = (0.0, 0.0, 1.0, 1.0)
        pcos = _dot(_unit(_sub(p1, r1)), _unit(p1))
        dd = 1.0 - pcos**100 if pcos.real > 0.1 else 1.0
        v = -(dedth @ np.asarray(ee))
        dedth2 = dedth @ dedth.T
        diag = np.diag(dedth2).copy()
        nit2 = 0
        vt = np.zeros(4)
        while ssq.real >= ssqo.real and nit2 < 1000:
            dedth2[np.arange(4), np.arange(4)] = diag * (1.0 + alpha)
            vt = dd * (np.linalg.inv(dedth2) @ v) / 16.0
            r1 = [r1[i] + vt[i] for i in range(3)]
            d1 += vt[3]
            ee, new = _residuals(r1, d1, p1, a, vs, vs4)
            ssqo, ssq = ssq, new
            alpha *= 4.0
            nit2 += 1
        alpha /= 8.0
        fakt = 0.5
        nit2 = 0
        while ssq.real <= ssqo.real and nit2 < 1000:
            fakt *= 2.0
            r1 = [r1[i] + vt[i] * fakt for i in range(3)]
            d1 += vt[3] * fakt
            ee, new = _residuals(r1, d1, p1, a, vs, vs4)
            ssqo, ssq = ssq, new
            nit2 += 1
        r1 = [r1[i] - vt[i] * fakt for i in range(3)]
        d1 -= vt[3] * fakt
        ee, ssq = _residuals(r1, d1, p1, a, vs, vs4)
        ssqo = ssq
    return [x.item() if isinstance(x, np.generic) else x for x in r1]


def _acos(x):
    if isinstance(x, complex):
        return cmath.acos(x) if -1.0 <= x.real <= 1.0 else math.nan
    return math.acos(x) if -1.0 <= x <= 1.0 else math.nan


def _surface_path(r1, r2, a, vs, vs4, far, factor):
    """CalcDistanceOnEllipsoid: (polyline points, its length), in scaled coordinates."""
    chord = _sqrt(_dot(_sub(r1, r2), _sub(r1, r2)))
    if chord.real / factor < 0.001:
        return [r1, r2], chord
    n = min(int(chord.real / factor / 0.001), 499)
    imax = 0
    for i in (1, 2):
        if abs(vs[i].real) > abs(vs[imax].real):
            imax = i
    a0 = [0.0, 0.0, 0.0]
    a0[imax] = _div(-vs4, vs[imax])
    ar1 = _unit(_sub(r1, a0))
    ar2 = _unit(_sub(r2, a0))
    phi0 = _acos(_dot(ar1, ar2))
    dphi = -(2 * math.pi - phi0) / n if far else phi0 / n
    vsz = _unit(_cross(ar1, ar2))
    vsy = _cross(vsz, ar1)
    f2 = [a0[j] / a[j] for j in range(3)]
    cc = _dot(f2, f2) - 1.0
    points = [r1]
    for i in range(n - 1):
        c, s = _cos((i + 1) * dphi), _sin((i + 1) * dphi)
        r = [ar1[j] * c + vsy[j] * s for j in range(3)]
        f1 = [r[j] / a[j] for j in range(3)]
        aa, bb = _dot(f1, f1), 2.0 * _dot(f1, f2)
        disc = bb * bb - 4.0 * aa * cc
        mu3 = (-bb + _sqrt(disc)) / (2.0 * aa)
        points.append([a0[j] + mu3 * r[j] for j in range(3)])
    points.append(r2)
    length = sum(
        _sqrt(_dot(_sub(points[i + 1], points[i]), _sub(points[i + 1], points[i])))
        for i in range(len(points) - 1)
    )
    return points, length


def _wrap_plane_point(r1, r1r2, p1p2, a, dims, method):
    """COMPUTE WRAPPING PLANE of wrapLine: (c1 (3,), t of the chosen axis, fan weight)."""
    mu = [_fabs(x) for x in _unit(p1p2)]
    t = [_div(-r1[i], r1r2[i]) for i in range(3)]
    t_sv = [[r1[j] + t[i] * r1r2[j] for j in range(3)] for i in range(3)]
    t_c1 = [_closest(a, t_sv[i], dims, i) or [math.nan] * 3 for i in range(3)]
    best = 0
    for i in (1, 2):
        if mu[i].real > mu[best].real:
            best = i
    fan_weight = -math.inf
    c1 = [0.0, 0.0, 0.0]
    if method == "midpoint":
        sv = [r1[i] + 0.5 * r1r2[i] for i in range(3)]
        return _closest(a, sv, dims) or c1, t[best], fan_weight, best, mu
    m_best = mu[best]
    if method == "hybrid" and m_best.real > _MU_BLEND_MIN:
        tb, s = t[best].real, 1.0
        if tb < 0.0 or tb > 1.0:
            s = 0.0
        elif tb < _SV_BOUNDARY_BLEND:
            s = t[best] / _SV_BOUNDARY_BLEND
        elif tb > 1.0 - _SV_BOUNDARY_BLEND:
            s = (1.0 - t[best]) / _SV_BOUNDARY_BLEND
        if s.real < 1.0:
            m_best = _MU_BLEND_MIN + s * (m_best - _MU_BLEND_MIN)
    if method == "axial" or m_best.real > _MU_BLEND_MIN:
        c1 = list(t_c1[best])
    if method == "hybrid" and m_best.real < _MU_BLEND_MAX:
        mid = [r1[i] + 0.5 * r1r2[i] for i in range(3)]
        v_sum = [0.0, 0.0, 0.0]
        fan_c1 = t_c1[0]
        for i in range(1, _FAN_SAMPLES - 1):
            tt = i / _FAN_SAMPLES
            sv = [r1[j] + tt * r1r2[j] for j in range(3)]
            fan_c1 = _closest(a, sv, dims) or fan_c1  # OpenSim keeps the last on failure
            v = _unit(_sub(fan_c1, sv))
            v_sum = [v_sum[j] + v[j] for j in range(3)]
        v_sum = _unit(v_sum)
        target = [mid[i] + v_sum[i] for i in range(3)]
        if m_best.real <= _MU_BLEND_MIN:
            c1 = _closest(a, target, dims) or c1
            fan_weight = 1.0
        else:
            tt = (m_best - _MU_BLEND_MIN) / (_MU_BLEND_MAX - _MU_BLEND_MIN)
            fan = _closest(a, target, dims) or t_c1[1]
            blend = [tt * c1[i] + (1.0 - tt) * fan[i] for i in range(3)]
            c1 = _closest(a, blend, dims) or c1
            fan_weight = 1.0 - tt
    mu[best] = m_best
    return c1, t[best], fan_weight, best, mu


def _wrap_line(P1, P2, dims, axis, sign, method):
    """WrapEllipsoid::wrapLine for one segment: (code, r1, r2, surface length), in m."""
    factor = 3.0 / sum(dims)
    p1 = [x * factor for x in P1]
    p2 = [x * factor for x in P2]
    a = [x * factor for x in dims]
    p1e = -1.0 + sum((p1[i] / a[i]) ** 2 for i in range(3))
    p2e = -1.0 + sum((p2[i] / a[i]) ** 2 for i in range(3))
    if p1e.real < -0.0001 or p2e.real < -0.0001:
        return INSIDE_RADIUS, None, None, 0.0
    p1p2 = _sub(p1, p2)
    if abs((_dot(_unit(p1), _unit(p2)) - 1.0).real) < 0.0001:
        return NO_WRAP, None, None, 0.0
    f1 = [p1p2[i] / a[i] for i in range(3)]
    f2 = [p2[i] / a[i] for i in range(3)]
    aa, bb, cc = _dot(f1, f1), 2.0 * _dot(f1, f2), _dot(f2, f2) - 1.0
    disc = bb * bb - 4.0 * aa * cc
    if disc.real < 0.0:
        return NO_WRAP, None, None, 0.0
    l1 = (-bb + _sqrt(disc)) / (2.0 * aa)
    l2 = (-bb - _sqrt(disc)) / (2.0 * aa)
    if not (0.0 < l1.real < 1.0) or not (0.0 < l2.real < 1.0):
        return NO_WRAP, None, None, 0.0
    r1 = [p2[i] + l1 * p1p2[i] for i in range(3)]
    r2 = [p2[i] + l2 * p1p2[i] for i in range(3)]
    r1r2 = _sub(r2, r1)
    c1, t_best, fan_weight, best, mu = _wrap_plane_point(r1, r1r2, p1p2, a, dims, method)
    if method != "axial" or 0.0 < t_best.real < 1.0:
        r1, r2 = list(c1), list(c1)
    if sign != 0 and (1 if c1[axis].real >= 0.0 else -1) != sign:
        orig = list(c1)
        c1[axis] = -c1[axis]
        r1, r2 = list(c1), list(c1)
        # OpenSim's EQUAL_WITHIN_ERROR(fanWeight, -Infinity) is never true (-inf + inf is NaN).
        if abs(fan_weight.real + math.inf) <= _ROUNDOFF:
            fan_weight = 1.0 - (mu[best] - _MU_BLEND_MIN) / (_MU_BLEND_MAX - _MU_BLEND_MIN)
        if fan_weight.real > 1.0:
            fan_weight = 1.0
        if fan_weight.real > 0.0:
            bisection = (orig[axis] + c1[axis]) / 2.0
            c1[axis] = c1[axis] + fan_weight * (bisection - c1[axis])
            c1 = _closest(a, c1, dims) or c1
    vs = _unit(_cross(p1p2, _sub(p1, c1)))
    vs4 = -_dot(vs, c1)
    r1 = _tangent_point(p1e, r1, p1, a, vs, vs4)
    r2 = _tangent_point(p2e, r2, p2, a, vs, vs4)
    far = False
    while True:
        points, surface = _surface_path(r1, r2, a, vs, vs4, far, factor)
        if sign == 0 or len(points) <= 2 or far:
            break
        r1p1, r1w1 = _unit(_sub(p1, r1)), _unit(_sub(points[1], r1))
        r2p2, r2w2 = _unit(_sub(p2, r2)), _unit(_sub(points[-2], r2))
        if _dot(r1p1, r1w1).real > 0.0 or _dot(r2p2, r2w2).real > 0.0:
            far = True  # a wrong-way wrap: OpenSim goes round the far side instead
        else:
            break
    return MANDATORY_WRAP, [x / factor for x in r1], [x / factor for x in r2], surface / factor


class EllipsoidWrap(NamedTuple):
    """``ellipsoid_wrap``'s result; shapes as its docstring says."""

    wrapped: np.ndarray
    length: np.ndarray
    tangent1: np.ndarray
    tangent2: np.ndarray
    surface_length: np.ndarray
    status: np.ndarray


def ellipsoid_wrap(p1, p2, dimensions, quadrant="all", method="hybrid") -> EllipsoidWrap:
    """OpenSim's wrap of the segment p1 -> p2 over an ellipsoid (centre 0, axes x, y, z).

    Args:
        p1, p2: (..., 3) the segment's ends in the ellipsoid's frame (m), in
            path order; broadcast together.
        dimensions: (3,) semi-axes (m), each > 0 (OpenSim's ``dimensions``).
        quadrant: OpenSim's active side ("all", "+x", "-y", ...).
        method: the ``PathWrap``'s ``method``: "hybrid" (OpenSim's default),
            "midpoint" or "axial".

    Returns:
        ``EllipsoidWrap``: ``wrapped`` (...,) bool, ``length`` (...,) m
        (|T1 - P1| + surface polyline + |P2 - T2|, or |P2 - P1|), tangent
        points ``tangent1``, ``tangent2`` (..., 3) (P1, P2 where straight),
        ``surface_length`` (...,) m and ``status`` (...,), OpenSim's code.

    Raises:
        ValueError: naming a bad point array, dimension, quadrant or method,
            or a segment where OpenSim's algorithm itself gives no finite path.
    """
    a = as_array("p1", p1, (3,))
    b = as_array("p2", p2, (3,))
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError as exc:
        raise ValueError(f"p1 {a.shape} and p2 {b.shape} do not broadcast") from exc
    dims = as_array("dimensions", dimensions, (3,))
    if dims.shape != (3,) or np.any(dims <= 0.0):
        raise ValueError(f"dimensions must be 3 semi-axes > 0 (m), got {dimensions!r}")
    axis, sign = parse_quadrant(quadrant)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    lead = shape[:-1]
    fa = np.broadcast_to(a, shape).reshape(-1, 3)
    fb = np.broadcast_to(b, shape).reshape(-1, 3)
    n = fa.shape[0]
    status = np.zeros(n, dtype=int)
    t1, t2, surface = fa.copy(), fb.copy(), np.zeros(n)
    d = [float(x) for x in dims]
    for k in range(n):
        code, r1, r2, s = _wrap_line([float(x) for x in fa[k]], [float(x) for x in fb[k]], d,
                                     axis, sign, method)
        status[k] = code
        if code == MANDATORY_WRAP:
            t1[k], t2[k], surface[k] = r1, r2, s
    wraps = status == MANDATORY_WRAP
    total = np.where(
        wraps,
        np.linalg.norm(t1 - fa, axis=-1) + surface + np.linalg.norm(fb - t2, axis=-1),
        np.linalg.norm(fb - fa, axis=-1),
    )
    if not np.all(np.isfinite(total)):
        k = int(np.flatnonzero(~np.isfinite(total))[0])
        raise ValueError(
            f"OpenSim's ellipsoid algorithm gives no finite path for segment {k}: "
            f"p1 {fa[k].tolist()}, p2 {fb[k].tolist()}, dimensions {d}"
        )
    return EllipsoidWrap(
        wraps.reshape(lead), total.reshape(lead), t1.reshape(lead + (3,)),
        t2.reshape(lead + (3,)), surface.reshape(lead), status.reshape(lead),
    )


#: The complex step (as ``wrap_cylinder``'s).
_H = 1e-100


def ellipsoid_wrap_gradient(p1, p2, dimensions, quadrant="all", method="hybrid"):
    """The length (...,) m of ``ellipsoid_wrap`` and its gradients dL/dp1, dL/dp2 (..., 3).

    Complex step through the same port (each of the six coordinates of p1,
    p2 perturbed by i h, h = 1e-100; branches, iteration counts and the
    polyline's piece count follow the real part): the exact derivative of
    OpenSim's length on the piece where those discrete choices are fixed.
    The steps of L between pieces (the piece count N changing with the
    chord, a few 1e-8 m) are not in it. Gradients are in the ellipsoid's
    frame (``WrapPose.gradient_to_body`` maps them to the body frame).
    """
    base = ellipsoid_wrap(p1, p2, dimensions, quadrant, method)
    a = np.broadcast_to(as_array("p1", p1, (3,)), base.tangent1.shape).reshape(-1, 3)
    b = np.broadcast_to(as_array("p2", p2, (3,)), base.tangent1.shape).reshape(-1, 3)
    axis, sign = parse_quadrant(quadrant)
    d = [float(x) for x in as_array("dimensions", dimensions, (3,))]
    grad = np.zeros((a.shape[0], 6))
    for k in range(a.shape[0]):
        for j in range(6):
            pa = [complex(x) for x in a[k]]
            pb = [complex(x) for x in b[k]]
            (pa if j < 3 else pb)[j % 3] += 1j * _H
            code, r1, r2, s = _wrap_line(pa, pb, d, axis, sign, method)
            if code == MANDATORY_WRAP:
                length = _sqrt(_dot(_sub(r1, pa), _sub(r1, pa))) + s + _sqrt(
                    _dot(_sub(pb, r2), _sub(pb, r2)))
            else:
                length = _sqrt(_dot(_sub(pb, pa), _sub(pb, pa)))
            grad[k, j] = length.imag / _H
    lead = base.length.shape
    return base.length, grad[:, :3].reshape(lead + (3,)), grad[:, 3:].reshape(lead + (3,))
