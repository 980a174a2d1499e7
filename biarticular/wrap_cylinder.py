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

from typing import NamedTuple

import numpy as np

from ._validation import as_array
from .wrap_math import (
    COMPLEX_STEP,
    atan2_cs,
    closest_point_on_line,
    dot,
    dsign,
    intersect_lines,
    intersect_segment_plane,
    norm,
    normalize_or_zero,
)
from .wrap_pose import parse_quadrant

#: OpenSim's ``WrapObject::WrapAction`` codes.
NO_WRAP, INSIDE_RADIUS, WRAPPED, MANDATORY_WRAP = 0, 1, 2, 3

#: _make_spiral_path's constants.
_MAX_ITERATIONS = 100
_TANGENCY_THRESHOLD = np.radians(0.1)
_SEGMENT = 0.002

_Z = np.array([0.0, 0.0, 1.0])
_P0 = np.array([0.0, 0.0, -1.0])


def _dist2_to_axis(point):
    """WrapMath::CalcDistanceSquaredPointToLine to the z axis, (...,)."""
    d = _P0 - point
    return dot(d - dot(d, _Z)[..., None] * _Z, d - dot(d, _Z)[..., None] * _Z)


def _rot_z(angle, v):
    """SimTK::Rotation(angle, z) * v for (...,) angles and (..., 3) vectors."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1], v[..., 2]], -1)


def _tangent_candidates(p, radius):
    """The two 2-D tangent points (..., 3) from p to the circle in p's plane z = z_p."""
    foot = closest_point_on_line(p, _P0, _Z)
    vv, dist_axis = normalize_or_zero(p - foot)
    h = radius * (radius / dist_axis)
    pp = foot + h[..., None] * vv
    w = np.sqrt(radius * radius - h * h)
    uu = np.cross(_Z, vv)
    return foot, dist_axis, pp + w[..., None] * uu, pp - w[..., None] * uu


def _choose_tangents(p1, p2, f1, f2, r1a, r1b, r2a, r2b, axis, sign):
    """OpenSim's choice of (r1, r2) among the candidates, and far_side / long flags."""
    if sign == 0:
        a1, _ = normalize_or_zero(r1a - f1)
        b1, _ = normalize_or_zero(r1b - f1)
        a2, _ = normalize_or_zero(r2a - f2)
        b2, _ = normalize_or_zero(r2b - f2)
        d1, d2, d3, d4 = (np.real(dot(x, y)) for x, y in ((a1, a2), (a1, b2), (b1, a2), (b1, b2)))
        case1 = (d1 > d2) & (d1 > d3) & (d1 > d4)
        case2 = ~case1 & (d2 > d3) & (d2 > d4)
        case3 = ~case1 & ~case2 & (d3 > d4)
        use_2a = case1 | case3
        use_1a = case1 | case2
        r1 = np.where(use_1a[..., None], r1a, r1b)
        r2 = np.where(use_2a[..., None], r2a, r2b)
        false = np.zeros(np.shape(r1)[:-1], dtype=bool)
        return r1, r2, false, false

    def ang(u, v):
        with np.errstate(invalid="ignore"):
            return np.arccos(np.real(dot(u, v)) / (np.real(norm(u)) * np.real(norm(v))))

    ab = ang(r1a - f1, r2b - f2) > ang(r1b - f1, r2a - f2)
    s1a = dsign(r1a[..., axis]) == sign
    s1b = dsign(r1b[..., axis]) == sign
    s2a = dsign(r2a[..., axis]) == sign
    s2b = dsign(r2b[..., axis]) == sign
    # (r1a, r2b) or (r1b, r2a), in the order of WrapCylinder::wrapLine's cases.
    none_active = ~s1a & ~s1b & ~s2a & ~s2b
    rest = np.where(s1b, False, np.where(s2a, False, np.where(s2b, True, ab)))
    choose_a = np.where(s1a & s1b, ~s2a, np.where(s1a, True, rest))
    far = np.where(none_active, True, np.where(choose_a, ab, ~ab))
    r1 = np.where(choose_a[..., None], r1a, r1b)
    r2 = np.where(choose_a[..., None], r2b, r2a)
    sum_musc = (r1 - p1) + (r2 - p2)
    sum_r = (r1 - f1) + (r2 - f2)
    long_wrap = np.real(dot(sum_r, sum_musc)) < 0.0
    return r1, r2, far, long_wrap


def _status(p1, p2, radius, length, axis, sign):
    """WrapCylinder::wrapLine's early exits: the WrapAction code (...,) before tangency."""
    r2 = radius * radius
    inside = (np.real(_dist2_to_axis(p1)) < r2) | (np.real(_dist2_to_axis(p2)) < r2)
    start = np.array([0.0, 0.0, -0.5 * length])
    end = np.array([0.0, 0.0, 0.5 * length])
    near12, t12, near00, _ = intersect_lines(p1, p2, start, end)
    gap = near12 - near00
    t12 = np.real(t12)
    crosses = (np.real(dot(gap, gap)) < r2) & (t12 > 0.0) & (t12 < 1.0)
    if sign == 0:
        code = np.where(crosses, MANDATORY_WRAP, NO_WRAP)
    else:
        s1, s2 = dsign(p1[..., axis]), dsign(p2[..., axis])
        straddle = (s1 != s2) & (dsign(near12[..., axis]) != sign)
        # Neither point on the active side: OpenSim skips its checks and wraps.
        code = np.where(
            (s1 == sign) | (s2 == sign),
            np.where(crosses, MANDATORY_WRAP, np.where(straddle, WRAPPED, NO_WRAP)),
            WRAPPED,
        )
    return np.where(inside, INSIDE_RADIUS, code)


def _slide_to_plane(p1, p2, f1, f2, d1, d2, r1, r2, radius, far):
    """Step 4: slide r1, r2 along their generators to the plane (P1, P2, apex)."""
    t = d1 / (d1 + d2)
    mpt = p1 + t[..., None] * (p2 - p1)
    axispt = closest_point_on_line(mpt, _P0, _Z)
    l1, _ = normalize_or_zero(p1 - axispt)
    l2, _ = normalize_or_zero(p2 - axispt)
    c = np.cross(l1, l2)
    normal, _ = normalize_or_zero(c / norm(c)[..., None])  # UnitVec3, then NormalizeOrZero
    vert1, _ = normalize_or_zero(np.cross(_Z, normal))
    vert2, _ = normalize_or_zero(np.cross(normal, _Z))
    apex1 = axispt + radius * vert1
    apex2 = axispt + radius * vert2
    nearer1 = np.real(dot(mpt - apex1, mpt - apex1)) < np.real(dot(mpt - apex2, mpt - apex2))
    # The apex nearer the segment's point mpt, or the farther one for a far-side wrap.
    apex = np.where((nearer1 != far)[..., None], apex1, apex2)
    uu, _ = normalize_or_zero(p1 - apex)
    vv, _ = normalize_or_zero(p2 - apex)
    c = np.cross(uu, vv)
    normal = c / norm(c)[..., None]
    d = -p1[..., 0] * normal[..., 0] - p1[..., 1] * normal[..., 1] - p1[..., 2] * normal[..., 2]
    out = []
    for r, fa, fb in ((r1, f1, f2), (r2, f2, f1)):
        hit, rp = intersect_segment_plane(r - 10.0 * _Z, r + 10.0 * _Z, normal, d)
        # OpenSim passes the other foot point as the line's direction (both lie on the axis).
        foot = closest_point_on_line(rp, fa, fb)
        between = np.real(dot(foot - fb, foot - fb)) < np.real(dot(fa - fb, fa - fb))
        out.append(np.where((hit & between)[..., None], rp, r))
    return out


def _spiral(r1, r2, radius, long_wrap):
    """The helix from r1 to r2: (theta (...,), axial distance (...,), length (...,))."""
    a1 = closest_point_on_line(r1, _P0, _Z)
    a2 = closest_point_on_line(r2, _P0, _Z)
    axial = dot(a2 - a1, _Z)
    uu, vv = r1 - a1, r2 - a2
    theta = atan2_cs(dot(np.cross(uu, vv), _Z), dot(uu, vv))
    theta = np.where(long_wrap, 2.0 * np.pi - theta, theta)
    x = radius * theta
    return theta, axial, np.sqrt(x * x + axial * axial)


def _spiral_point(r1, theta, axial, sense, t):
    return _rot_z(sense * t * theta, r1) + (t * axial)[..., None] * _Z


def _adjust(pt, r, w):
    """WrapCylinder::_adjust_tangent_point: (adjusted (...,), new r (..., 3))."""
    pr, _ = normalize_or_zero(r - pt)
    rw, _ = normalize_or_zero(w - r)
    with np.errstate(invalid="ignore"):
        # acos of a rounded dot above 1 is NaN in C too, and NaN > x is false.
        gap = np.abs(np.arccos(np.real(pr[..., 2])) - np.arccos(np.real(rw[..., 2])))
    did = gap > _TANGENCY_THRESHOLD
    p1a = closest_point_on_line(pt, r, _Z)
    w1a = closest_point_on_line(w, r, _Z)
    _, _, inter, _ = intersect_lines(pt, w, p1a, w1a)
    return did, np.where(did[..., None], r + 1.5 * (inter - r), r)


def _wrap_line(p1, p2, radius, length, axis, sign, adjust):
    """The whole of wrapLine on (N, 3) points: (code, r1, r2, surface length), each (N, ...)."""
    code = _status(p1, p2, radius, length, axis, sign)
    with np.errstate(invalid="ignore", divide="ignore"):
        f1, d1, r1a, r1b = _tangent_candidates(p1, radius)
        f2, d2, r2a, r2b = _tangent_candidates(p2, radius)
        r1, r2, far, long_wrap = _choose_tangents(p1, p2, f1, f2, r1a, r1b, r2a, r2b, axis, sign)
        r1, r2 = _slide_to_plane(p1, p2, f1, f2, d1, d2, r1, r2, radius, far)
        half = 0.5 * length
        beyond = ((np.abs(np.real(r1[..., 2])) > half) & (np.abs(np.real(r2[..., 2])) > half))
        code = np.where((code >= WRAPPED) & beyond, NO_WRAP, code)
        wraps = code >= WRAPPED
        sense = np.where(long_wrap, -1.0, 1.0)
        rounds = np.zeros(code.shape, dtype=int)
        going = wraps & adjust
        while True:
            theta, axial, surface = _spiral(r1, r2, radius, long_wrap)
            n_seg = np.maximum(1, np.floor(np.real(surface) / _SEGMENT))
            can = going & (n_seg >= 2) & (rounds < _MAX_ITERATIONS)
            if not can.any():
                break
            t = 1.0 / n_seg
            did1, r1_new = _adjust(p1, r1, _spiral_point(r1, theta, axial, sense, t))
            did1 &= can
            r1_new = np.where(did1[..., None], r1_new, r1)
            # OpenSim samples the second point after r1 moved, with the old theta.
            did2, r2_new = _adjust(p2, r2, _spiral_point(r1_new, theta, axial, sense, 1.0 - t))
            did2 &= can
            r1, r2 = r1_new, np.where(did2[..., None], r2_new, r2)
            going = can & (did1 | did2)
            rounds += going
    return code, r1, r2, np.where(wraps, surface, 0.0)


class CylinderWrap(NamedTuple):
    """``cylinder_wrap``'s result; shapes as its docstring says."""

    wrapped: np.ndarray
    length: np.ndarray
    tangent1: np.ndarray
    tangent2: np.ndarray
    surface_length: np.ndarray
    status: np.ndarray


def _checked(p1, p2, radius, length, quadrant):
    a = as_array("p1", p1, (3,))
    b = as_array("p2", p2, (3,))
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError as exc:
        raise ValueError(f"p1 {a.shape} and p2 {b.shape} do not broadcast") from exc
    for name, value, low in (("radius", radius, "> 0"), ("length", length, ">= 0")):
        v = as_array(name, value)
        if v.shape != () or (v <= 0 if low == "> 0" else v < 0):
            raise ValueError(f"{name} must be a number {low} (m), got {value!r}")
    axis, sign = parse_quadrant(quadrant)
    flat = (np.broadcast_to(a, shape).reshape(-1, 3), np.broadcast_to(b, shape).reshape(-1, 3))
    return flat, shape[:-1], float(radius), float(length), axis, sign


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
    code, t1, t2, surface = _wrap_line(a, b, r, ln, axis, sign, bool(adjust_tangents))
    return _result(a, b, code, t1, t2, surface, lead)


def _result(a, b, code, t1, t2, surface, lead):
    wraps = code >= WRAPPED
    t1 = np.where(wraps[..., None], t1, a)
    t2 = np.where(wraps[..., None], t2, b)
    total = np.where(wraps, norm(t1 - a) + surface + norm(b - t2), norm(b - a))
    return CylinderWrap(
        wrapped=wraps.reshape(lead), length=total.reshape(lead), tangent1=t1.reshape(lead + (3,)),
        tangent2=t2.reshape(lead + (3,)), surface_length=surface.reshape(lead),
        status=code.reshape(lead),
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
    code, t1, t2, surface = _wrap_line(ac, bc, r, ln, axis, sign, bool(adjust_tangents))
    res = _result(ac, bc, code, t1, t2, surface, (6, n))
    grad = (np.imag(res.length) / COMPLEX_STEP).T  # (n, 6)
    code, t1, t2, surface = _wrap_line(a, b, r, ln, axis, sign, bool(adjust_tangents))
    value = _result(a, b, code, t1, t2, surface, lead).length
    return value, grad[:, :3].reshape(lead + (3,)), grad[:, 3:].reshape(lead + (3,))


def cylinder_wrap_cs(p1, p2, radius, length, quadrant="all", adjust_tangents=False):
    """``cylinder_wrap`` on float or complex-step points (N, 3), without the float checks.

    For a caller that carries its own complex step through a whole path
    (``osim.wrapped_path``): the same algorithm, branches on the real part.
    ``radius`` > 0 and ``length`` >= 0 (m) are taken as given.

    Returns:
        (status (N,) int, tangent1 (N, 3), tangent2 (N, 3), surface_length (N,)),
        the tangent points equal to p1, p2 and the surface length 0 where
        the segment stays straight.
    """
    axis, sign = parse_quadrant(quadrant)
    code, t1, t2, surface = _wrap_line(p1, p2, float(radius), float(length), axis, sign,
                                       bool(adjust_tangents))
    res = _result(p1, p2, code, t1, t2, surface, (len(p1),))
    return res.status, res.tangent1, res.tangent2, res.surface_length
