"""Points on an ellipsoid, as OpenSim 4.6's ``WrapEllipsoid`` finds them (scalar port).

The ellipsoid is (x / a_x)^2 + (y / a_y)^2 + (z / a_z)^2 = 1, centred at the
origin; points are lists of 3 numbers (floats, or complex numbers carrying a
complex step: every comparison reads the real part, every function used is
analytic, so ``wrap_ellipsoid`` differentiates through them).

* ``closest_point``: the surface point nearest a point (u, v, w), Eberly's
  Newton iteration (Graphics Gems IV) on
  f(t) = (t + a^2)^2 (t + b^2)^2 (t + c^2)^2 - a^2 u^2 (t + b^2)^2 (t + c^2)^2 - ...,
  the point being (a^2 u / (t + a^2), b^2 v / (t + b^2), c^2 w / (t + c^2));
  a point within 2e-13 of a coordinate plane (or a given ``special`` axis)
  reduces to the ellipse in that plane (``findClosestPoint``,
  ``closestPointToEllipse``).
* ``tangent_point``: OpenSim's damped Gauss-Newton (``calcTangentPoint``) on
  the four residuals e = (n_s . r + d_s, sum (r / a)^2 - 1, n . r + d,
  n . p + d), n = 2 r / a^2: r on the plane (n_s, d_s), on the surface, and
  the tangent plane at r passing through p.
* small scalar vector helpers (``dot3``, ``unit3``, ...) with C's semantics
  (NaN for sqrt of a negative, IEEE division) where Python would raise.
"""

from __future__ import annotations

import cmath
import math

import numpy as np

#: WrapEllipsoid.cpp's ELLIPSOID_TINY, SimmMacros' ROUNDOFF_ERROR, SimTK::Eps.
_TINY = 1e-8
_ROUNDOFF = 2e-13
_EPS = np.finfo(float).eps


def is_complex(*vectors):
    """Whether any entry of these 3-lists carries a complex step."""
    return any(isinstance(x, complex) for v in vectors for x in v)


def sqrt_cs(x):
    """sqrt, NaN for a negative real as in C, analytic for a complex step."""
    if isinstance(x, complex):
        return cmath.sqrt(x)
    return math.sqrt(x) if x >= 0.0 else math.nan


def fabs_cs(x):
    """|x| that carries a complex step: the sign of the real part."""
    return -x if x.real < 0.0 else x


def cos_cs(x):
    """cos of a float or a complex number."""
    return cmath.cos(x) if isinstance(x, complex) else math.cos(x)


def sin_cs(x):
    """sin of a float or a complex number."""
    return cmath.sin(x) if isinstance(x, complex) else math.sin(x)


def acos_cs(x):
    """acos, NaN outside [-1, 1] (of the real part) as in C."""
    if isinstance(x, complex):
        return cmath.acos(x) if -1.0 <= x.real <= 1.0 else math.nan
    return math.acos(x) if -1.0 <= x <= 1.0 else math.nan


def div_ieee(x, y):
    """x / y with IEEE semantics (C's), where Python would raise on y == 0."""
    if y != 0.0:
        return x / y
    if x == 0.0 or x != x:
        return math.nan
    return math.copysign(math.inf, x.real) * math.copysign(1.0, y.real)


def unit3(v):
    """WrapMath::NormalizeOrZero: v / |v| (a 3-list), or zeros when |v| < eps."""
    mag = sqrt_cs(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if mag.real >= _EPS:
        return [x / mag for x in v]
    return [0.0, 0.0, 0.0]


def dot3(a, b):
    """a . b of two 3-lists."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross3(a, b):
    """a x b of two 3-lists, a 3-list."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def sub3(a, b):
    """a - b of two 3-lists, a 3-list."""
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
        return a * sqrt_cs(fabs_cs(1 - (y / b) ** 2)), y
    if near_y:
        if b >= a or abs(u.real) >= a - b2 / a:
            return (a if u.real >= 0 else -a), v
        x = a2 * u / (a2 - b2)
        return x, b * sqrt_cs(fabs_cs(1 - (x / a) ** 2))
    inside = ((u / a) ** 2 + (v / b) ** 2).real < 1.0
    t = 0.0 if inside else max(a, b) * sqrt_cs(u * u + v * v)
    for _ in range(64):
        p, q = t + a2, t + b2
        p2, q2 = p * p, q * q
        f = p2 * q2 - a2u2 * q2 - b2v2 * p2
        if abs(f.real) < 1e-9:
            break
        t -= f / (2.0 * (p * q * (p + q) - a2u2 * q - b2v2 * p))
    return a2 * u / p, b2 * v / q


def closest_point(a, point, dims, special=-1):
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
        t = max(a) * sqrt_cs(u * u + v * v + w * w)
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
        dot3(vs, r1) + vs4,
        -1.0 + sum((r1[i] / a[i]) ** 2 for i in range(3)),
        dot3(nr1, r1) + d1,
        dot3(nr1, p1) + d1,
    ]
    return ee, sum(e * e for e in ee)


def tangent_point(p1e, r1, p1, a, vs, vs4):
    """calcTangentPoint: r1 moved to the plane (vs, vs4), on the surface, tangent from p1."""
    if abs(p1e.real) < 1e-4:
        return list(p1)
    r1 = list(r1)
    d1 = -dot3([2.0 * r1[i] / (a[i] * a[i]) for i in range(3)], r1)
    ee, ssq = _residuals(r1, d1, p1, a, vs, vs4)
    ssqo = ssq
    alpha = 0.01
    nit = 0
    while ssq.real > _TINY and nit < 50:
        nit += 1
        dedth = np.zeros((4, 4), dtype=complex if is_complex(r1, p1) else float)
        for i in range(3):
            dedth[i] = (vs[i], 2.0 * r1[i] / a[i] ** 2, 2.0 * (2.0 * r1[i]) / a[i] ** 2,
                        2.0 * p1[i] / a[i] ** 2)
        dedth[3] = (0.0, 0.0, 1.0, 1.0)
        pcos = dot3(unit3(sub3(p1, r1)), unit3(p1))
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
