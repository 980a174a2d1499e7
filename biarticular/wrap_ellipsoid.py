"""One path segment over an ellipsoid in 3-D, as OpenSim 4.6's ``WrapEllipsoid`` computes it.

Points are in the ellipsoid's frame (centre at the origin, semi-axes
a = (a_x, a_y, a_z) along x, y, z: the frame of ``wrap_pose.WrapPose``), in
m. OpenSim's path over an ellipsoid is itself an approximation of the
geodesic: a curve in one plane, sampled as a polyline. This module ports
``WrapEllipsoid::wrapLine`` statement by statement (a numba kernel,
``ellipsoid_segment``, on 3-tuples: scalar arithmetic, one segment at a
time), in OpenSim's scaled coordinates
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

import numpy as np

from ._jit import kernel
from ._validation import as_array
from .ellipsoid_points import closest_point, tangent_point
from .wrap_cylinder import (
    INSIDE_RADIUS,
    MANDATORY_WRAP,
    NO_WRAP,
    SegmentWrap,
    segment_length,
    segment_points,
)
from .wrap_math import (
    COMPLEX_STEP,
    acos_cs,
    cos_cs,
    cross3,
    div_ieee,
    dot3,
    fabs_cs,
    norm3,
    normalize_or_zero,
    sin_cs,
    sqrt_cs,
    sub3,
)
from .wrap_pose import parse_quadrant

#: WrapEllipsoid.cpp's constants, and SimmMacros' ROUNDOFF_ERROR.
_MU_BLEND_MIN = 0.7073
_MU_BLEND_MAX = 0.9
_FAN_SAMPLES = 300
_SV_BOUNDARY_BLEND = 0.3
_ROUNDOFF = 2e-13
#: ``PathWrap.method`` values; the kernels take the index.
METHODS = ("hybrid", "midpoint", "axial")
_HYBRID, _MIDPOINT, _AXIAL = 0, 1, 2


@kernel
def _unit(v):
    return normalize_or_zero(v)[0]


@kernel
def _along(p, t, d):
    """p + t d, 3-tuples and a scalar (OpenSim's ``r1 + t * r1r2``)."""
    return (p[0] + t * d[0], p[1] + t * d[1], p[2] + t * d[2])


@kernel
def _with(v, i, x):
    """The 3-tuple v with entry i replaced by x."""
    return (x if i == 0 else v[0], x if i == 1 else v[1], x if i == 2 else v[2])


@kernel
def _surface_path(r1, r2, a, vs, vs4, far, factor):
    """CalcDistanceOnEllipsoid, in scaled coordinates: (polyline length, more than two
    points, its second point, its second-to-last point)."""
    d = sub3(r1, r2)
    chord = sqrt_cs(dot3(d, d))
    if chord.real / factor < 0.001:
        return chord, False, r2, r1
    n = min(int(chord.real / factor / 0.001), 499)
    imax = 0
    for i in (1, 2):
        if abs(vs[i].real) > abs(vs[imax].real):
            imax = i
    zero = vs4 * 0.0
    a0 = _with((zero, zero, zero), imax, div_ieee(-vs4, vs[imax]))
    ar1 = _unit(sub3(r1, a0))
    ar2 = _unit(sub3(r2, a0))
    phi0 = acos_cs(dot3(ar1, ar2))
    dphi = -(2 * math.pi - phi0) / n if far else phi0 / n
    vsz = _unit(cross3(ar1, ar2))
    vsy = cross3(vsz, ar1)
    f2 = (a0[0] / a[0], a0[1] / a[1], a0[2] / a[2])
    cc = dot3(f2, f2) - 1.0
    length = chord * 0.0
    prev, second = r1, r2
    for i in range(n - 1):
        c, s = cos_cs((i + 1) * dphi), sin_cs((i + 1) * dphi)
        r = (ar1[0] * c + vsy[0] * s, ar1[1] * c + vsy[1] * s, ar1[2] * c + vsy[2] * s)
        f1 = (r[0] / a[0], r[1] / a[1], r[2] / a[2])
        aa, bb = dot3(f1, f1), 2.0 * dot3(f1, f2)
        disc = bb * bb - 4.0 * aa * cc
        mu3 = (-bb + sqrt_cs(disc)) / (2.0 * aa)
        point = _along(a0, mu3, r)
        length = length + norm3(sub3(point, prev))
        if i == 0:
            second = point
        prev = point
    length = length + norm3(sub3(r2, prev))
    return length, n > 1, second, prev


@kernel
def _closest_or(a, point, dims, special, fallback):
    """closest_point, or ``fallback`` where OpenSim's Newton fails (it keeps its value)."""
    found, c = closest_point(a, point, dims, special)
    return c if found else fallback


@kernel
def _wrap_plane_point(r1, r1r2, p1p2, a, dims, method):
    """COMPUTE WRAPPING PLANE of wrapLine: (c1, t of the chosen axis, fan weight, that
    axis, mu)."""
    zero = r1[0] * 0.0 + r1r2[0] * 0.0
    nan3 = (zero + math.nan, zero + math.nan, zero + math.nan)
    u = _unit(p1p2)
    mu = (fabs_cs(u[0]), fabs_cs(u[1]), fabs_cs(u[2]))
    t = (div_ieee(-r1[0], r1r2[0]), div_ieee(-r1[1], r1r2[1]), div_ieee(-r1[2], r1r2[2]))
    t_c1 = (_closest_or(a, _along(r1, t[0], r1r2), dims, 0, nan3),
            _closest_or(a, _along(r1, t[1], r1r2), dims, 1, nan3),
            _closest_or(a, _along(r1, t[2], r1r2), dims, 2, nan3))
    best = 0
    for i in (1, 2):
        if mu[i].real > mu[best].real:
            best = i
    fan_weight = zero - math.inf
    c1 = (zero, zero, zero)
    if method == _MIDPOINT:
        c1 = _closest_or(a, _along(r1, 0.5, r1r2), dims, -1, c1)
        return c1, t[best], fan_weight, best, mu
    m_best = mu[best]
    if method == _HYBRID and m_best.real > _MU_BLEND_MIN:
        tb, s = t[best].real, zero + 1.0
        if tb < 0.0 or tb > 1.0:
            s = zero
        elif tb < _SV_BOUNDARY_BLEND:
            s = t[best] / _SV_BOUNDARY_BLEND
        elif tb > 1.0 - _SV_BOUNDARY_BLEND:
            s = (1.0 - t[best]) / _SV_BOUNDARY_BLEND
        if s.real < 1.0:
            m_best = _MU_BLEND_MIN + s * (m_best - _MU_BLEND_MIN)
    if method == _AXIAL or m_best.real > _MU_BLEND_MIN:
        c1 = t_c1[best]
    if method == _HYBRID and m_best.real < _MU_BLEND_MAX:
        mid = _along(r1, 0.5, r1r2)
        v_sum = (zero, zero, zero)
        fan_c1 = t_c1[0]
        for i in range(1, _FAN_SAMPLES - 1):
            sv = _along(r1, i / _FAN_SAMPLES, r1r2)
            fan_c1 = _closest_or(a, sv, dims, -1, fan_c1)  # OpenSim keeps the last on failure
            v = _unit(sub3(fan_c1, sv))
            v_sum = (v_sum[0] + v[0], v_sum[1] + v[1], v_sum[2] + v[2])
        v_sum = _unit(v_sum)
        target = (mid[0] + v_sum[0], mid[1] + v_sum[1], mid[2] + v_sum[2])
        if m_best.real <= _MU_BLEND_MIN:
            c1 = _closest_or(a, target, dims, -1, c1)
            fan_weight = zero + 1.0
        else:
            tt = (m_best - _MU_BLEND_MIN) / (_MU_BLEND_MAX - _MU_BLEND_MIN)
            fan = _closest_or(a, target, dims, -1, t_c1[1])
            blend = (tt * c1[0] + (1.0 - tt) * fan[0], tt * c1[1] + (1.0 - tt) * fan[1],
                     tt * c1[2] + (1.0 - tt) * fan[2])
            c1 = _closest_or(a, blend, dims, -1, c1)
            fan_weight = 1.0 - tt
    return c1, t[best], fan_weight, best, _with(mu, best, m_best)


@kernel
def ellipsoid_segment(P1, P2, dims, axis, sign, method):
    """WrapEllipsoid::wrapLine for one segment P1 -> P2 (3-tuples, m, float or complex step).

    ``dims`` the semi-axes (3-tuple, m, > 0); ``axis`` 0-2 and ``sign``
    -1 / 0 / +1 the quadrant; ``method`` an index of ``METHODS``. Returns
    (status, tangent1, tangent2, surface length (m)), the tangent points P1,
    P2 and the surface length 0 where the segment stays straight.
    """
    zero = P1[0] * 0.0 + P2[0] * 0.0
    factor = 3.0 / (dims[0] + dims[1] + dims[2])
    p1 = (P1[0] * factor + zero, P1[1] * factor + zero, P1[2] * factor + zero)
    p2 = (P2[0] * factor + zero, P2[1] * factor + zero, P2[2] * factor + zero)
    a = (dims[0] * factor, dims[1] * factor, dims[2] * factor)
    p1e = -1.0 + ((p1[0] / a[0]) * (p1[0] / a[0]) + (p1[1] / a[1]) * (p1[1] / a[1])
                  + (p1[2] / a[2]) * (p1[2] / a[2]))
    p2e = -1.0 + ((p2[0] / a[0]) * (p2[0] / a[0]) + (p2[1] / a[1]) * (p2[1] / a[1])
                  + (p2[2] / a[2]) * (p2[2] / a[2]))
    if p1e.real < -0.0001 or p2e.real < -0.0001:
        return INSIDE_RADIUS, P1, P2, zero
    p1p2 = sub3(p1, p2)
    if abs((dot3(_unit(p1), _unit(p2)) - 1.0).real) < 0.0001:
        return NO_WRAP, P1, P2, zero
    f1 = (p1p2[0] / a[0], p1p2[1] / a[1], p1p2[2] / a[2])
    f2 = (p2[0] / a[0], p2[1] / a[1], p2[2] / a[2])
    aa, bb, cc = dot3(f1, f1), 2.0 * dot3(f1, f2), dot3(f2, f2) - 1.0
    disc = bb * bb - 4.0 * aa * cc
    if disc.real < 0.0:
        return NO_WRAP, P1, P2, zero
    l1 = (-bb + sqrt_cs(disc)) / (2.0 * aa)
    l2 = (-bb - sqrt_cs(disc)) / (2.0 * aa)
    if not (0.0 < l1.real < 1.0) or not (0.0 < l2.real < 1.0):
        return NO_WRAP, P1, P2, zero
    r1 = _along(p2, l1, p1p2)
    r2 = _along(p2, l2, p1p2)
    r1r2 = sub3(r2, r1)
    c1, t_best, fan_weight, best, mu = _wrap_plane_point(r1, r1r2, p1p2, a, dims, method)
    if method != _AXIAL or 0.0 < t_best.real < 1.0:
        r1, r2 = c1, c1
    if sign != 0 and (1 if c1[axis].real >= 0.0 else -1) != sign:
        orig = c1
        c1 = _with(c1, axis, -c1[axis])
        r1, r2 = c1, c1
        # OpenSim's EQUAL_WITHIN_ERROR(fanWeight, -Infinity) is never true (-inf + inf is NaN).
        if abs(fan_weight.real + math.inf) <= _ROUNDOFF:
            fan_weight = 1.0 - (mu[best] - _MU_BLEND_MIN) / (_MU_BLEND_MAX - _MU_BLEND_MIN)
        if fan_weight.real > 1.0:
            fan_weight = zero + 1.0
        if fan_weight.real > 0.0:
            bisection = (orig[axis] + c1[axis]) / 2.0
            c1 = _with(c1, axis, c1[axis] + fan_weight * (bisection - c1[axis]))
            c1 = _closest_or(a, c1, dims, -1, c1)
    vs = _unit(cross3(p1p2, sub3(p1, c1)))
    vs4 = -dot3(vs, c1)
    r1 = tangent_point(p1e, r1, p1, a, vs, vs4)
    r2 = tangent_point(p2e, r2, p2, a, vs, vs4)
    far = False
    while True:
        surface, more, second, last = _surface_path(r1, r2, a, vs, vs4, far, factor)
        if sign == 0 or not more or far:
            break
        r1p1, r1w1 = _unit(sub3(p1, r1)), _unit(sub3(second, r1))
        r2p2, r2w2 = _unit(sub3(p2, r2)), _unit(sub3(last, r2))
        if dot3(r1p1, r1w1).real > 0.0 or dot3(r2p2, r2w2).real > 0.0:
            far = True  # a wrong-way wrap: OpenSim goes round the far side instead
        else:
            break
    t1 = (r1[0] / factor, r1[1] / factor, r1[2] / factor)
    t2 = (r2[0] / factor, r2[1] / factor, r2[2] / factor)
    return MANDATORY_WRAP, t1, t2, surface / factor


@kernel
def ellipsoid_rows(p1, p2, dims, axis, sign, method):
    """``ellipsoid_segment`` on rows of points p1, p2 (N, 3) (float64 or complex128), dims
    (3,): (status (N,) int64, tangent1 (N, 3), tangent2 (N, 3), surface (N,), length (N,))."""
    n = p1.shape[0]
    d = (dims[0], dims[1], dims[2])
    status = np.empty(n, np.int64)
    t1, t2 = np.empty_like(p1), np.empty_like(p1)
    surface, total = np.empty(n, p1.dtype), np.empty(n, p1.dtype)
    for k in range(n):
        a = (p1[k, 0], p1[k, 1], p1[k, 2])
        b = (p2[k, 0], p2[k, 1], p2[k, 2])
        code, r1, r2, s = ellipsoid_segment(a, b, d, axis, sign, method)
        status[k], surface[k] = code, s
        for i in range(3):
            t1[k, i], t2[k, i] = r1[i], r2[i]
        total[k] = segment_length(code == MANDATORY_WRAP, a, b, r1, r2, s)
    return status, t1, t2, surface, total


class EllipsoidWrap(SegmentWrap):
    """``ellipsoid_wrap``'s result (a ``SegmentWrap``); shapes as its docstring says."""

    __slots__ = ()


def _checked(p1, p2, dimensions, quadrant, method):
    fa, fb, lead = segment_points(p1, p2)
    dims = as_array("dimensions", dimensions, (3,))
    if dims.shape != (3,) or np.any(dims <= 0.0):
        raise ValueError(f"dimensions must be 3 semi-axes > 0 (m), got {dimensions!r}")
    axis, sign = parse_quadrant(quadrant)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    return fa, fb, lead, np.array(dims, dtype=float), axis, sign, METHODS.index(method)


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
    fa, fb, lead, d, axis, sign, code = _checked(p1, p2, dimensions, quadrant, method)
    try:
        status, t1, t2, surface, total = ellipsoid_rows(fa, fb, d, axis, sign, code)
    except ZeroDivisionError as exc:
        # the kernel raises where the C++ divides by zero (numba's Python error model)
        raise ValueError(f"OpenSim's ellipsoid algorithm gives no finite path for one of "
                         f"these segments (a division by zero), dimensions {d.tolist()}") from exc
    if not np.all(np.isfinite(total)):
        k = int(np.flatnonzero(~np.isfinite(total))[0])
        raise ValueError(
            f"OpenSim's ellipsoid algorithm gives no finite path for segment {k}: "
            f"p1 {fa[k].tolist()}, p2 {fb[k].tolist()}, dimensions {d.tolist()}"
        )
    wraps = status == MANDATORY_WRAP
    return EllipsoidWrap(
        wraps.reshape(lead), total.reshape(lead), t1.reshape(lead + (3,)),
        t2.reshape(lead + (3,)), surface.reshape(lead), status.reshape(lead),
    )


def ellipsoid_wrap_gradient(p1, p2, dimensions, quadrant="all", method="hybrid"):
    """The length (...,) m of ``ellipsoid_wrap`` and its gradients dL/dp1, dL/dp2 (..., 3).

    Complex step through the same kernel (each coordinate of p1 and p2 in
    turn perturbed by i h, h = 1e-100; branches, iteration counts and the
    polyline's piece count follow the real part): the exact derivative of
    OpenSim's length on the piece where those discrete choices are fixed.
    The steps of L between pieces (the piece count N changing with the
    chord, a few 1e-8 m) are not in it. Gradients are in the ellipsoid's
    frame (``WrapPose.gradient_to_body`` maps them to the body frame).
    """
    base = ellipsoid_wrap(p1, p2, dimensions, quadrant, method)
    fa, fb, lead, d, axis, sign, code = _checked(p1, p2, dimensions, quadrant, method)
    n = fa.shape[0]
    step = np.zeros((6, n, 6), dtype=complex)
    step[np.arange(6), :, np.arange(6)] = 1j * COMPLEX_STEP
    ac = (fa[None] + step[..., :3]).reshape(-1, 3)
    bc = (fb[None] + step[..., 3:]).reshape(-1, 3)
    total = ellipsoid_rows(ac, bc, d, axis, sign, code)[4]
    grad = (np.imag(total).reshape(6, n) / COMPLEX_STEP).T  # (n, 6)
    return base.length, grad[:, :3].reshape(lead + (3,)), grad[:, 3:].reshape(lead + (3,))


def ellipsoid_wrap_cs(p1, p2, dimensions, quadrant="all", method="hybrid"):
    """``ellipsoid_wrap`` on float or complex-step points (N, 3), without the float checks.

    For a caller that carries its own complex step (the compiled whole paths
    of ``osim.wrapped_path`` call ``ellipsoid_segment`` itself): the same
    kernel, branches on the real part. ``dimensions`` (3,) m > 0 and
    ``method`` are taken as given.

    Returns:
        (status (N,) int, tangent1 (N, 3), tangent2 (N, 3), surface_length (N,)),
        the tangent points equal to p1, p2 and the surface length 0 where
        the segment stays straight.
    """
    axis, sign = parse_quadrant(quadrant)
    dtype = complex if np.iscomplexobj(p1) or np.iscomplexobj(p2) else float
    a = np.ascontiguousarray(p1, dtype=dtype)
    b = np.ascontiguousarray(p2, dtype=dtype)
    status, t1, t2, surface, _ = ellipsoid_rows(a, b, np.asarray(dimensions, dtype=float),
                                                axis, sign, METHODS.index(method))
    return status, t1, t2, surface
