"""OpenSim's WrapMath, vectorised over leading dimensions and safe for a complex step.

The line and plane helpers of ``OpenSim/Simulation/Wrap/WrapMath.cpp`` as
``WrapCylinder`` uses them, on arrays of 3-vectors (..., 3) in m, with the
same constants and degenerate cases. Each works on float arrays or on
complex arrays that carry a complex step (f'(x) = Im f(x + i h) / h,
h = ``COMPLEX_STEP``): norms are sqrt(v . v) (analytic, unlike abs()),
comparisons read the real part, and ``atan2_cs`` carries its derivative
d atan2(y, x) = (x dy - y dx) / (x^2 + y^2) in the imaginary part.
"""

from __future__ import annotations

import numpy as np

#: SimTK::Eps (NormalizeOrZero), SimmMacros' ROUNDOFF_ERROR (EQUAL_WITHIN_ERROR),
#: WrapMath's LINE_EPSILON.
_EPS = np.finfo(float).eps
_ROUNDOFF = 2e-13
_LINE_EPS = 1e-5
#: The complex step h: h^2 is far below double precision next to O(1) values.
COMPLEX_STEP = 1e-100


def dot(a, b):
    """a . b over the last axis, (...,)."""
    return np.sum(a * b, axis=-1)


def norm(a):
    """|a| over the last axis, (...,)."""
    # sqrt(a . a), not abs(): analytic in a complex step.
    return np.sqrt(dot(a, a))


def normalize_or_zero(v):
    """WrapMath::NormalizeOrZero: (v / |v| or 0 when |v| < eps, |v|)."""
    mag = norm(v)
    ok = np.real(mag) >= _EPS
    safe = np.where(ok, mag, 1.0)
    return np.where(ok[..., None], v / safe[..., None], 0.0), mag


def closest_point_on_line(pt, line_pt, line):
    """WrapMath::GetClosestPointOnLineToPoint: closest point on (line_pt, line), (..., 3)."""
    v1, mag = normalize_or_zero(pt - line_pt)
    v2, _ = normalize_or_zero(np.broadcast_to(line, np.shape(pt)))
    t = dot(v1, v2) * mag
    return line_pt + t[..., None] * v2


def _det_rows(r0, r1, r2):
    return dot(r0, np.cross(r1, r2))


def intersect_lines(p1, p2, p3, p4):
    """WrapMath::IntersectLines: closest points (..., 3) and parameters (...,) of two lines.

    Parallel lines give NaN parameters and points (OpenSim leaves them unset).
    """
    vec1, mag1 = normalize_or_zero(p2 - p1)
    vec2, mag2 = normalize_or_zero(np.broadcast_to(p4 - p3, np.shape(p1)))
    cross = np.cross(vec1, vec2)
    denom = dot(cross, cross)
    ok = np.abs(np.real(denom)) > _ROUNDOFF
    denom = np.where(ok, denom, 1.0)
    d13 = p3 - p1
    t = _det_rows(d13, vec1, cross) / denom
    s = _det_rows(d13, vec2, cross) / denom
    int2 = p3 + t[..., None] * vec2
    int1 = p1 + s[..., None] * vec1
    nan = np.nan
    s = np.where(ok, s / np.where(np.real(mag1) > 0, mag1, 1.0), nan)
    t = np.where(ok, t / np.where(np.real(mag2) > 0, mag2, 1.0), nan)
    return np.where(ok[..., None], int1, nan), s, np.where(ok[..., None], int2, nan), t


def intersect_segment_plane(pt1, pt2, normal, d):
    """WrapMath::IntersectLineSegPlane: (hit (...,) bool, point (..., 3))."""
    vec = pt2 - pt1
    dp = dot(vec, normal)
    ok = np.abs(np.real(dp)) >= _LINE_EPS
    dp = np.where(ok, dp, 1.0)
    t = (-d - normal[..., 0] * pt1[..., 0] - normal[..., 1] * pt1[..., 1]
         - normal[..., 2] * pt1[..., 2]) / dp
    tr = np.real(t)
    ok &= (tr >= -_LINE_EPS) & (tr <= 1.0 + _LINE_EPS)
    return ok, pt1 + t[..., None] * vec


def atan2_cs(y, x):
    """atan2 that carries a complex step: atan2 of the real parts, derivative in Im."""
    if not np.iscomplexobj(y) and not np.iscomplexobj(x):
        return np.arctan2(y, x)
    yr, xr = np.real(y), np.real(x)
    return np.arctan2(yr, xr) + 1j * (xr * np.imag(y) - yr * np.imag(x)) / (xr * xr + yr * yr)


def dsign(x):
    """SimmMacros' DSIGN: +1 where x >= 0 (the real part), else -1, (...,) int."""
    return np.where(np.real(x) >= 0.0, 1, -1)
