"""One path segment over a cylinder in 3-D, as OpenSim 4.6's ``WrapCylinder`` computes it.

Points are in the cylinder's frame (axis z through the origin, the frame of
``wrap_pose.WrapPose``), in m. The segment P1 -> P2 either stays straight,
L = |P2 - P1|, or wraps: straight to tangent point T1, a helix on the
cylinder from T1 to T2, straight to P2,

    L = |T1 - P1| + sqrt((r theta)^2 + (z_T2 - z_T1)^2) + |P2 - T2|,

theta the angle from T1 to T2 about the axis (``2 pi - theta`` for OpenSim's
"long" wrap). This module reproduces ``WrapCylinder::wrapLine`` step by step
(not the geodesic: OpenSim's tangent points are its own construction):

1. refuse (``INSIDE_RADIUS``) if P1 or P2 is within r of the axis;
2. unconstrained (quadrant "all"): wrap only if the segment passes within r
   of the axis at a parameter strictly inside (0, 1) (``MANDATORY_WRAP``);
   constrained (axis k, sign s): OpenSim's active-side rules (a wrap when
   either point is on the side s and the segment crosses the cylinder, or the
   points straddle the plane x_k = 0 with the segment's closest point to the
   axis off the side s; a wrap too when neither point is on the side s);
3. preliminary tangent points in each point's plane z = z_P (the 2-D tangents
   from P to the circle), two candidates each, chosen by the active side
   (constrained) or by the most parallel radii (unconstrained);
4. slide each along the cylinder's generator through it to the plane through
   P1, P2 and an "apex" point on the cylinder (kept only when the slid point
   projects between the two points' axial feet);
5. no wrap if both tangent points lie beyond the cylinder's ends |z| > l / 2;
6. the helix length above. With ``adjust_tangents`` (what OpenSim does when
   the path has more than one ``PathWrap``: ``GeometryPath::applyWrapObjects``
   sets ``singleWrap`` for a path with one, and ``_make_spiral_path`` then
   skips the refinement, visualizer on or off), the tangent points are moved
   along the generator until the straight pieces meet the helix within
   0.1 degree (at most 100 rounds, OpenSim's ``_adjust_tangent_point``; the
   helix is sampled at 2 mm).

Derivatives: ``cylinder_wrap_gradient`` differentiates this same algorithm
by the complex step, f'(x) = Im f(x + i h) / h with h = 1e-100: every
operation is analytic and branches follow the real part, so the result is
the exact derivative of the function computed (no truncation error: the
h^2 term is below double precision) wherever the branches are constant.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ._jit import kernel
from ._validation import as_array
from .wrap_math import (
    COMPLEX_STEP,
    add3,
    atan2_cs,
    axpy3,
    closest_point_on_line,
    cos_cs,
    cross3,
    dot3,
    dsign,
    intersect_lines,
    intersect_segment_plane,
    norm3,
    normalize_or_zero,
    scale3,
    sin_cs,
    sqrt_cs,
    sub3,
)
from .wrap_pose import parse_quadrant

#: OpenSim's ``WrapObject::WrapAction`` codes.
NO_WRAP, INSIDE_RADIUS, WRAPPED, MANDATORY_WRAP = 0, 1, 2, 3

#: _make_spiral_path's constants.
_MAX_ITERATIONS = 100
_TANGENCY_THRESHOLD = math.radians(0.1)
_SEGMENT = 0.002

_Z = (0.0, 0.0, 1.0)
_P0 = (0.0, 0.0, -1.0)
_DOWN10 = (0.0, 0.0, 10.0)


@kernel
def _dist2_to_axis(point):
    """WrapMath::CalcDistanceSquaredPointToLine to the z axis."""
    d = sub3(_P0, point)
    e = sub3(d, scale3(dot3(d, _Z), _Z))
    return dot3(e, e)


@kernel
def _rot_z(angle, v):
    """SimTK::Rotation(angle, z) * v."""
    c, s = cos_cs(angle), sin_cs(angle)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1], v[2] + 0.0 * c)


@kernel
def _unit_ieee(c):
    """c / |c| (SimTK's UnitVec3) with C's NaN for c = 0, where numba would raise."""
    mag = norm3(c)
    if mag.real == 0.0 and mag.imag == 0.0:
        nan = c[0] * 0.0 + math.nan
        return (nan, nan, nan)
    return (c[0] / mag, c[1] / mag, c[2] / mag)


@kernel
def _tangent_candidates(p, radius):
    """(foot of p on the axis, its distance, the two 2-D tangent points from p to the
    circle in p's plane z = z_p)."""
    foot = closest_point_on_line(p, _P0, _Z)
    vv, dist_axis = normalize_or_zero(sub3(p, foot))
    h = radius * (radius / dist_axis)
    pp = axpy3(foot, h, vv)
    w = sqrt_cs(radius * radius - h * h)
    uu = cross3(_Z, vv)
    return foot, dist_axis, add3(pp, scale3(w, uu)), sub3(pp, scale3(w, uu))


@kernel
def _angle(u, v):
    return np.arccos(dot3(u, v).real / (norm3(u).real * norm3(v).real))


@kernel
def _choose_tangents(p1, p2, f1, f2, r1a, r1b, r2a, r2b, axis, sign):
    """OpenSim's choice of (r1, r2) among the candidates, and the far-side / long flags."""
    if sign == 0:
        a1, _ = normalize_or_zero(sub3(r1a, f1))
        b1, _ = normalize_or_zero(sub3(r1b, f1))
        a2, _ = normalize_or_zero(sub3(r2a, f2))
        b2, _ = normalize_or_zero(sub3(r2b, f2))
        d1, d2 = dot3(a1, a2).real, dot3(a1, b2).real
        d3, d4 = dot3(b1, a2).real, dot3(b1, b2).real
        case1 = d1 > d2 and d1 > d3 and d1 > d4
        case2 = not case1 and d2 > d3 and d2 > d4
        case3 = not case1 and not case2 and d3 > d4
        r1 = r1a if case1 or case2 else r1b
        r2 = r2a if case1 or case3 else r2b
        return r1, r2, False, False
    ab = _angle(sub3(r1a, f1), sub3(r2b, f2)) > _angle(sub3(r1b, f1), sub3(r2a, f2))
    s1a, s1b = dsign(r1a[axis]) == sign, dsign(r1b[axis]) == sign
    s2a, s2b = dsign(r2a[axis]) == sign, dsign(r2b[axis]) == sign
    # (r1a, r2b) or (r1b, r2a), in the order of WrapCylinder::wrapLine's cases.
    if s1a and s1b:
        choose_a = not s2a
    elif s1a:
        choose_a = True
    elif s1b or s2a:
        choose_a = False
    elif s2b:
        choose_a = True
    else:
        choose_a = ab
    none_active = not (s1a or s1b or s2a or s2b)
    far = True if none_active else (ab if choose_a else not ab)
    r1 = r1a if choose_a else r1b
    r2 = r2b if choose_a else r2a
    sum_musc = add3(sub3(r1, p1), sub3(r2, p2))
    sum_r = add3(sub3(r1, f1), sub3(r2, f2))
    return r1, r2, far, dot3(sum_r, sum_musc).real < 0.0


@kernel
def _status(p1, p2, radius, length, axis, sign):
    """WrapCylinder::wrapLine's early exits: the WrapAction code before tangency."""
    r2 = radius * radius
    if _dist2_to_axis(p1).real < r2 or _dist2_to_axis(p2).real < r2:
        return INSIDE_RADIUS
    near12, t12, near00, _ = intersect_lines(p1, p2, (0.0, 0.0, -0.5 * length),
                                             (0.0, 0.0, 0.5 * length))
    gap = sub3(near12, near00)
    crosses = dot3(gap, gap).real < r2 and t12.real > 0.0 and t12.real < 1.0
    if sign == 0:
        return MANDATORY_WRAP if crosses else NO_WRAP
    s1, s2 = dsign(p1[axis]), dsign(p2[axis])
    if s1 != sign and s2 != sign:
        return WRAPPED  # neither point on the active side: OpenSim skips its checks and wraps
    if crosses:
        return MANDATORY_WRAP
    straddle = s1 != s2 and dsign(near12[axis]) != sign
    return WRAPPED if straddle else NO_WRAP


@kernel
def _slide_one(r, fa, fb, normal, d):
    hit, rp = intersect_segment_plane(sub3(r, _DOWN10), add3(r, _DOWN10), normal, d)
    # OpenSim passes the other foot point as the line's direction (both lie on the axis).
    foot = closest_point_on_line(rp, fa, fb)
    between = dot3(sub3(foot, fb), sub3(foot, fb)).real < dot3(sub3(fa, fb), sub3(fa, fb)).real
    return rp if hit and between else r


@kernel
def _slide_to_plane(p1, p2, f1, f2, d1, d2, r1, r2, radius, far):
    """Step 4: slide r1, r2 along their generators to the plane (P1, P2, apex)."""
    mpt = axpy3(p1, d1 / (d1 + d2), sub3(p2, p1))
    axispt = closest_point_on_line(mpt, _P0, _Z)
    l1, _ = normalize_or_zero(sub3(p1, axispt))
    l2, _ = normalize_or_zero(sub3(p2, axispt))
    normal, _ = normalize_or_zero(_unit_ieee(cross3(l1, l2)))  # UnitVec3, then NormalizeOrZero
    vert1, _ = normalize_or_zero(cross3(_Z, normal))
    vert2, _ = normalize_or_zero(cross3(normal, _Z))
    apex1 = axpy3(axispt, radius, vert1)
    apex2 = axpy3(axispt, radius, vert2)
    e1, e2 = sub3(mpt, apex1), sub3(mpt, apex2)
    nearer1 = dot3(e1, e1).real < dot3(e2, e2).real
    # The apex nearer the segment's point mpt, or the farther one for a far-side wrap.
    apex = apex1 if nearer1 != far else apex2
    uu, _ = normalize_or_zero(sub3(p1, apex))
    vv, _ = normalize_or_zero(sub3(p2, apex))
    normal = _unit_ieee(cross3(uu, vv))
    d = -p1[0] * normal[0] - p1[1] * normal[1] - p1[2] * normal[2]
    return _slide_one(r1, f1, f2, normal, d), _slide_one(r2, f2, f1, normal, d)


@kernel
def _spiral(r1, r2, radius, long_wrap):
    """The helix from r1 to r2: (theta, axial distance, length)."""
    a1 = closest_point_on_line(r1, _P0, _Z)
    a2 = closest_point_on_line(r2, _P0, _Z)
    axial = dot3(sub3(a2, a1), _Z)
    uu, vv = sub3(r1, a1), sub3(r2, a2)
    theta = atan2_cs(dot3(cross3(uu, vv), _Z), dot3(uu, vv))
    if long_wrap:
        theta = 2.0 * np.pi - theta
    x = radius * theta
    return theta, axial, sqrt_cs(x * x + axial * axial)


@kernel
def _spiral_point(r1, theta, axial, sense, t):
    return add3(_rot_z(sense * t * theta, r1), scale3(t * axial, _Z))


@kernel
def _adjust(pt, r, w):
    """WrapCylinder::_adjust_tangent_point: (adjusted, new r)."""
    pr, _ = normalize_or_zero(sub3(r, pt))
    rw, _ = normalize_or_zero(sub3(w, r))
    # acos of a rounded dot above 1 is NaN in C too, and NaN > x is false.
    gap = abs(np.arccos(pr[2].real) - np.arccos(rw[2].real))
    if not gap > _TANGENCY_THRESHOLD:
        return False, r
    p1a = closest_point_on_line(pt, r, _Z)
    w1a = closest_point_on_line(w, r, _Z)
    _, _, inter, _ = intersect_lines(pt, w, p1a, w1a)
    return True, axpy3(r, 1.5, sub3(inter, r))


@kernel
def cylinder_segment(p1, p2, radius, length, axis, sign, adjust):
    """WrapCylinder::wrapLine for one segment p1 -> p2 (3-tuples, m, float or complex step).

    ``radius`` > 0, ``length`` >= 0 (m); ``axis`` 0-2 and ``sign`` -1 / 0 / +1
    the quadrant (``wrap_pose.parse_quadrant``); ``adjust`` the tangency
    refinement. Returns (status, tangent1, tangent2, surface length (m)),
    the tangent points p1, p2 and the surface length 0 where the segment
    stays straight.
    """
    zero = p1[0] * 0.0 + p2[0] * 0.0
    code = _status(p1, p2, radius, length, axis, sign)
    if code < WRAPPED:
        return code, p1, p2, zero
    f1, d1, r1a, r1b = _tangent_candidates(p1, radius)
    f2, d2, r2a, r2b = _tangent_candidates(p2, radius)
    r1, r2, far, long_wrap = _choose_tangents(p1, p2, f1, f2, r1a, r1b, r2a, r2b, axis, sign)
    r1, r2 = _slide_to_plane(p1, p2, f1, f2, d1, d2, r1, r2, radius, far)
    half = 0.5 * length
    if abs(r1[2].real) > half and abs(r2[2].real) > half:
        return NO_WRAP, p1, p2, zero
    sense = -1.0 if long_wrap else 1.0
    rounds = 0
    going = adjust
    while True:
        theta, axial, surface = _spiral(r1, r2, radius, long_wrap)
        n_seg = max(1.0, np.floor(surface.real / _SEGMENT))
        if not (going and n_seg >= 2.0 and rounds < _MAX_ITERATIONS):
            break
        t = 1.0 / n_seg
        did1, r1_new = _adjust(p1, r1, _spiral_point(r1, theta, axial, sense, t))
        # OpenSim samples the second point after r1 moved, with the old theta.
        did2, r2_new = _adjust(p2, r2, _spiral_point(r1_new, theta, axial, sense, 1.0 - t))
        r1 = r1_new
        if did2:
            r2 = r2_new
        going = did1 or did2
        if going:
            rounds += 1
    return code, r1, r2, surface


@kernel
def cylinder_rows(p1, p2, radius, length, axis, sign, adjust):
    """``cylinder_segment`` on rows of points p1, p2 (N, 3) (float64 or complex128):
    (status (N,) int64, tangent1 (N, 3), tangent2 (N, 3), surface (N,), length (N,))."""
    n = p1.shape[0]
    status = np.empty(n, np.int64)
    t1, t2 = np.empty_like(p1), np.empty_like(p1)
    surface, total = np.empty(n, p1.dtype), np.empty(n, p1.dtype)
    for k in range(n):
        a = (p1[k, 0], p1[k, 1], p1[k, 2])
        b = (p2[k, 0], p2[k, 1], p2[k, 2])
        code, r1, r2, s = cylinder_segment(a, b, radius, length, axis, sign, adjust)
        status[k], surface[k] = code, s
        for i in range(3):
            t1[k, i], t2[k, i] = r1[i], r2[i]
        total[k] = segment_length(code >= WRAPPED, a, b, r1, r2, s)
    return status, t1, t2, surface, total


# ------------------------------------------------ shared by the segment wraps (and wrap_ellipsoid)
@kernel
def segment_length(wrapped, a, b, t1, t2, surface):
    """The path length of a segment a -> b (3-tuples, m): |t1 - a| + surface + |b - t2|
    when it wraps (tangent points t1, t2, surface length m), else |b - a|."""
    if wrapped:
        return norm3(sub3(t1, a)) + surface + norm3(sub3(b, t2))
    return norm3(sub3(b, a))


class SegmentWrap(NamedTuple):
    """A segment wrap's result (``cylinder_wrap``, ``ellipsoid_wrap``): ``wrapped`` (...,)
    bool, ``length`` (...,) m, ``tangent1``, ``tangent2`` (..., 3) m,
    ``surface_length`` (...,) m, ``status`` (...,) OpenSim's code."""

    wrapped: np.ndarray
    length: np.ndarray
    tangent1: np.ndarray
    tangent2: np.ndarray
    surface_length: np.ndarray
    status: np.ndarray


def segment_points(p1, p2) -> tuple[np.ndarray, np.ndarray, tuple]:
    """A segment wrap's checked end points: (p1 (N, 3), p2 (N, 3)) C-contiguous, of
    p1, p2 (..., 3) m broadcast together, and their batch shape (...).

    Raises ValueError naming p1 or p2: not finite or not (..., 3), or not broadcasting.
    """
    a = as_array("p1", p1, (3,))
    b = as_array("p2", p2, (3,))
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError as exc:
        raise ValueError(f"p1 {a.shape} and p2 {b.shape} do not broadcast") from exc
    return (np.ascontiguousarray(np.broadcast_to(a, shape).reshape(-1, 3)),
            np.ascontiguousarray(np.broadcast_to(b, shape).reshape(-1, 3)), shape[:-1])


class CylinderWrap(SegmentWrap):
    """``cylinder_wrap``'s result (a ``SegmentWrap``); shapes as its docstring says."""

    __slots__ = ()


def _checked(p1, p2, radius, length, quadrant):
    a, b, lead = segment_points(p1, p2)
    for name, value, low in (("radius", radius, "> 0"), ("length", length, ">= 0")):
        v = as_array(name, value)
        if v.shape != () or (v <= 0 if low == "> 0" else v < 0):
            raise ValueError(f"{name} must be a number {low} (m), got {value!r}")
    axis, sign = parse_quadrant(quadrant)
    return (a, b), lead, float(radius), float(length), axis, sign


def cylinder_wrap(p1, p2, radius, length, quadrant="all", adjust_tangents=False) -> CylinderWrap:
    """OpenSim's wrap of the segment p1 -> p2 over a cylinder (axis z, centred at 0).

    Args:
        p1, p2: (..., 3) the segment's ends in the cylinder's frame (m), in
            path order (OpenSim's result depends on it); broadcast together.
        radius: r > 0 (m); length: l >= 0 (m), the cylinder spans |z| <= l / 2.
        quadrant: OpenSim's active side ("all", "+x", "-y", ...).
        adjust_tangents: OpenSim's tangency refinement, on when the path has
            more than one ``PathWrap`` (module docstring, step 6).

    Returns:
        ``CylinderWrap``: ``wrapped`` (...,) bool, ``length`` (...,) m
        (|T1 - P1| + helix + |P2 - T2|, or |P2 - P1|), tangent points
        ``tangent1``, ``tangent2`` (..., 3) (P1, P2 where straight),
        ``surface_length`` (...,) m, ``status`` (...,) OpenSim's code.

    Raises:
        ValueError: naming a bad point array, radius, length or quadrant.
    """
    (a, b), lead, r, ln, axis, sign = _checked(p1, p2, radius, length, quadrant)
    code, t1, t2, surface, total = cylinder_rows(a, b, r, ln, axis, sign, bool(adjust_tangents))
    return CylinderWrap(
        wrapped=(code >= WRAPPED).reshape(lead), length=total.reshape(lead),
        tangent1=t1.reshape(lead + (3,)), tangent2=t2.reshape(lead + (3,)),
        surface_length=surface.reshape(lead), status=code.reshape(lead),
    )


def cylinder_wrap_gradient(p1, p2, radius, length, quadrant="all", adjust_tangents=False):
    """The length (...,) m of ``cylinder_wrap`` and its exact gradients dL/dp1, dL/dp2 (..., 3).

    Complex step (module docstring): one evaluation of the same algorithm
    per coordinate of p1 and p2 (3 + 3), that coordinate perturbed by i h;
    the length is ``cylinder_wrap``'s. Gradients are in the cylinder's
    frame; ``WrapPose.gradient_to_body`` maps them to the body frame. At a
    wrap / no-wrap switch, or where ``adjust_tangents`` changes its number of
    rounds, L is not differentiable and the gradient is that of
    the branch taken.
    """
    (a, b), lead, r, ln, axis, sign = _checked(p1, p2, radius, length, quadrant)
    n = a.shape[0]
    step = np.zeros((6, n, 6), dtype=complex)
    step[np.arange(6), :, np.arange(6)] = 1j * COMPLEX_STEP
    ac = (a[None] + step[..., :3]).reshape(-1, 3)
    bc = (b[None] + step[..., 3:]).reshape(-1, 3)
    total = cylinder_rows(ac, bc, r, ln, axis, sign, bool(adjust_tangents))[4]
    grad = (np.imag(total).reshape(6, n) / COMPLEX_STEP).T  # (n, 6)
    value = cylinder_rows(a, b, r, ln, axis, sign, bool(adjust_tangents))[4]
    return value.reshape(lead), grad[:, :3].reshape(lead + (3,)), grad[:, 3:].reshape(lead + (3,))


def cylinder_wrap_cs(p1, p2, radius, length, quadrant="all", adjust_tangents=False):
    """``cylinder_wrap`` on float or complex-step points (N, 3), without the float checks.

    For a caller that carries its own complex step (the compiled whole paths
    of ``osim.wrapped_path`` call ``cylinder_segment`` itself): the same
    kernel, branches on the real part. ``radius`` > 0 and ``length`` >= 0
    (m) are taken as given.

    Returns:
        (status (N,) int, tangent1 (N, 3), tangent2 (N, 3), surface_length (N,)),
        the tangent points equal to p1, p2 and the surface length 0 where
        the segment stays straight.
    """
    axis, sign = parse_quadrant(quadrant)
    dtype = complex if np.iscomplexobj(p1) or np.iscomplexobj(p2) else float
    a = np.ascontiguousarray(p1, dtype=dtype)
    b = np.ascontiguousarray(p2, dtype=dtype)
    code, t1, t2, surface, _ = cylinder_rows(a, b, float(radius), float(length), axis, sign,
                                             bool(adjust_tangents))
    return code, t1, t2, surface
