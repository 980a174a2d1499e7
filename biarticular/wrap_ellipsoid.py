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

The closest-point and tangent-point solvers are in ``ellipsoid_points``.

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

import math
from typing import NamedTuple

import numpy as np

from ._validation import as_array
from .ellipsoid_points import (
    acos_cs,
    closest_point,
    cos_cs,
    cross3,
    div_ieee,
    dot3,
    fabs_cs,
    sin_cs,
    sqrt_cs,
    sub3,
    tangent_point,
    unit3,
)
from .wrap_cylinder import INSIDE_RADIUS, MANDATORY_WRAP, NO_WRAP
from .wrap_math import COMPLEX_STEP
from .wrap_pose import parse_quadrant

#: WrapEllipsoid.cpp's constants, and SimmMacros' ROUNDOFF_ERROR.
_MU_BLEND_MIN = 0.7073
_MU_BLEND_MAX = 0.9
_FAN_SAMPLES = 300
_SV_BOUNDARY_BLEND = 0.3
_ROUNDOFF = 2e-13
METHODS = ("hybrid", "midpoint", "axial")


def _surface_path(r1, r2, a, vs, vs4, far, factor):
    """CalcDistanceOnEllipsoid: (polyline points, its length), in scaled coordinates."""
    chord = sqrt_cs(dot3(sub3(r1, r2), sub3(r1, r2)))
    if chord.real / factor < 0.001:
        return [r1, r2], chord
    n = min(int(chord.real / factor / 0.001), 499)
    imax = 0
    for i in (1, 2):
        if abs(vs[i].real) > abs(vs[imax].real):
            imax = i
    a0 = [0.0, 0.0, 0.0]
    a0[imax] = div_ieee(-vs4, vs[imax])
    ar1 = unit3(sub3(r1, a0))
    ar2 = unit3(sub3(r2, a0))
    phi0 = acos_cs(dot3(ar1, ar2))
    dphi = -(2 * math.pi - phi0) / n if far else phi0 / n
    vsz = unit3(cross3(ar1, ar2))
    vsy = cross3(vsz, ar1)
    f2 = [a0[j] / a[j] for j in range(3)]
    cc = dot3(f2, f2) - 1.0
    points = [r1]
    for i in range(n - 1):
        c, s = cos_cs((i + 1) * dphi), sin_cs((i + 1) * dphi)
        r = [ar1[j] * c + vsy[j] * s for j in range(3)]
        f1 = [r[j] / a[j] for j in range(3)]
        aa, bb = dot3(f1, f1), 2.0 * dot3(f1, f2)
        disc = bb * bb - 4.0 * aa * cc
        mu3 = (-bb + sqrt_cs(disc)) / (2.0 * aa)
        points.append([a0[j] + mu3 * r[j] for j in range(3)])
    points.append(r2)
    length = sum(
        sqrt_cs(dot3(sub3(points[i + 1], points[i]), sub3(points[i + 1], points[i])))
        for i in range(len(points) - 1)
    )
    return points, length


def _wrap_plane_point(r1, r1r2, p1p2, a, dims, method):
    """COMPUTE WRAPPING PLANE of wrapLine: (c1 (3,), t of the chosen axis, fan weight)."""
    mu = [fabs_cs(x) for x in unit3(p1p2)]
    t = [div_ieee(-r1[i], r1r2[i]) for i in range(3)]
    t_sv = [[r1[j] + t[i] * r1r2[j] for j in range(3)] for i in range(3)]
    t_c1 = [closest_point(a, t_sv[i], dims, i) or [math.nan] * 3 for i in range(3)]
    best = 0
    for i in (1, 2):
        if mu[i].real > mu[best].real:
            best = i
    fan_weight = -math.inf
    c1 = [0.0, 0.0, 0.0]
    if method == "midpoint":
        sv = [r1[i] + 0.5 * r1r2[i] for i in range(3)]
        return closest_point(a, sv, dims) or c1, t[best], fan_weight, best, mu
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
            fan_c1 = closest_point(a, sv, dims) or fan_c1  # OpenSim keeps the last on failure
            v = unit3(sub3(fan_c1, sv))
            v_sum = [v_sum[j] + v[j] for j in range(3)]
        v_sum = unit3(v_sum)
        target = [mid[i] + v_sum[i] for i in range(3)]
        if m_best.real <= _MU_BLEND_MIN:
            c1 = closest_point(a, target, dims) or c1
            fan_weight = 1.0
        else:
            tt = (m_best - _MU_BLEND_MIN) / (_MU_BLEND_MAX - _MU_BLEND_MIN)
            fan = closest_point(a, target, dims) or t_c1[1]
            blend = [tt * c1[i] + (1.0 - tt) * fan[i] for i in range(3)]
            c1 = closest_point(a, blend, dims) or c1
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
    p1p2 = sub3(p1, p2)
    if abs((dot3(unit3(p1), unit3(p2)) - 1.0).real) < 0.0001:
        return NO_WRAP, None, None, 0.0
    f1 = [p1p2[i] / a[i] for i in range(3)]
    f2 = [p2[i] / a[i] for i in range(3)]
    aa, bb, cc = dot3(f1, f1), 2.0 * dot3(f1, f2), dot3(f2, f2) - 1.0
    disc = bb * bb - 4.0 * aa * cc
    if disc.real < 0.0:
        return NO_WRAP, None, None, 0.0
    l1 = (-bb + sqrt_cs(disc)) / (2.0 * aa)
    l2 = (-bb - sqrt_cs(disc)) / (2.0 * aa)
    if not (0.0 < l1.real < 1.0) or not (0.0 < l2.real < 1.0):
        return NO_WRAP, None, None, 0.0
    r1 = [p2[i] + l1 * p1p2[i] for i in range(3)]
    r2 = [p2[i] + l2 * p1p2[i] for i in range(3)]
    r1r2 = sub3(r2, r1)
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
            c1 = closest_point(a, c1, dims) or c1
    vs = unit3(cross3(p1p2, sub3(p1, c1)))
    vs4 = -dot3(vs, c1)
    r1 = tangent_point(p1e, r1, p1, a, vs, vs4)
    r2 = tangent_point(p2e, r2, p2, a, vs, vs4)
    far = False
    while True:
        points, surface = _surface_path(r1, r2, a, vs, vs4, far, factor)
        if sign == 0 or len(points) <= 2 or far:
            break
        r1p1, r1w1 = unit3(sub3(p1, r1)), unit3(sub3(points[1], r1))
        r2p2, r2w2 = unit3(sub3(p2, r2)), unit3(sub3(points[-2], r2))
        if dot3(r1p1, r1w1).real > 0.0 or dot3(r2p2, r2w2).real > 0.0:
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




def ellipsoid_wrap_gradient(p1, p2, dimensions, quadrant="all", method="hybrid"):
    """The length (...,) m of ``ellipsoid_wrap`` and its gradients dL/dp1, dL/dp2 (..., 3).

    Complex step through the same port (each coordinate of p1 and p2 in turn
    perturbed by i h, h = 1e-100; branches, iteration counts and the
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
            (pa if j < 3 else pb)[j % 3] += 1j * COMPLEX_STEP
            code, r1, r2, s = _wrap_line(pa, pb, d, axis, sign, method)
            if code == MANDATORY_WRAP:
                length = sqrt_cs(dot3(sub3(r1, pa), sub3(r1, pa))) + s + sqrt_cs(
                    dot3(sub3(pb, r2), sub3(pb, r2)))
            else:
                length = sqrt_cs(dot3(sub3(pb, pa), sub3(pb, pa)))
            grad[k, j] = length.imag / COMPLEX_STEP
    lead = base.length.shape
    return base.length, grad[:, :3].reshape(lead + (3,)), grad[:, 3:].reshape(lead + (3,))


def ellipsoid_wrap_cs(p1, p2, dimensions, quadrant="all", method="hybrid"):
    """``ellipsoid_wrap`` on float or complex-step points (N, 3), without the float checks.

    For a caller that carries its own complex step through a whole path
    (``osim.wrapped_path``): the port runs row by row, branches on the real
    part. ``dimensions`` (3,) m > 0 and ``method`` are taken as given.

    Returns:
        (status (N,) int, tangent1 (N, 3), tangent2 (N, 3), surface_length (N,)),
        the tangent points equal to p1, p2 and the surface length 0 where
        the segment stays straight.
    """
    axis, sign = parse_quadrant(quadrant)
    d = [float(x) for x in dimensions]
    status = np.zeros(len(p1), dtype=int)
    t1, t2 = np.array(p1, copy=True), np.array(p2, copy=True)
    surface = np.zeros(len(p1), dtype=t1.dtype)
    for k in range(len(p1)):
        code, r1, r2, s = _wrap_line(p1[k].tolist(), p2[k].tolist(), d, axis, sign, method)
        status[k] = code
        if code == MANDATORY_WRAP:
            t1[k], t2[k], surface[k] = r1, r2, s
    return status, t1, t2, surface
