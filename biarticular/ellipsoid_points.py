"""Points on an ellipsoid, as OpenSim 4.6's ``WrapEllipsoid`` finds them (compiled kernels).

The ellipsoid is (x / a_x)^2 + (y / a_y)^2 + (z / a_z)^2 = 1, centred at the
origin; points are 3-tuples of float64, or of complex128 carrying a complex
step (numba compiles a version per type; every comparison reads the real
part, every function used is analytic, so ``wrap_ellipsoid`` differentiates
through them). The kernels (``_jit.kernel``) are called from other kernels.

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
  the tangent plane at r passing through p. Its 4 x 4 normal equations are
  solved by Gaussian elimination with partial pivoting on the real part
  (the port formed numpy's inverse: the same solution to round-off).

``closest_point`` returns (found, point): OpenSim returns no point (leaves
its output unchanged) when Newton's 64 steps fail in the general case, and
the caller then keeps its previous value.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .wrap_math import dot3, fabs_cs, normalize_or_zero, sqrt_cs, sub3

#: WrapEllipsoid.cpp's ELLIPSOID_TINY, SimmMacros' ROUNDOFF_ERROR.
_TINY = 1e-8
_ROUNDOFF = 2e-13


@kernel
def _ellipse_closest(a, b, u, v):
    """closestPointToEllipse: the point (x, y) of (x/a)^2 + (y/b)^2 = 1 nearest (u, v)."""
    zero = u * 0.0 + v * 0.0  # a or b as a number of u's and v's type
    a2, b2 = a * a, b * b
    a2u2, b2v2 = a2 * u * u, b2 * v * v
    near_x, near_y = abs(u.real) <= _ROUNDOFF, abs(v.real) <= _ROUNDOFF
    if near_x and near_y:
        if a < b:
            return zero + (-a if u.real < 0.0 else a), zero + v
        return zero + u, zero + (-b if v.real < 0.0 else b)
    if near_x:
        if a >= b or abs(v.real) >= b - a2 / b:
            return zero + u, zero + (b if v.real >= 0 else -b)
        y = b2 * v / (b2 - a2)
        return zero + a * sqrt_cs(fabs_cs(1 - (y / b) * (y / b))), zero + y
    if near_y:
        if b >= a or abs(u.real) >= a - b2 / a:
            return zero + (a if u.real >= 0 else -a), zero + v
        x = a2 * u / (a2 - b2)
        return zero + x, zero + b * sqrt_cs(fabs_cs(1 - (x / a) * (x / a)))
    inside = ((u / a) * (u / a) + (v / b) * (v / b)).real < 1.0
    t = zero if inside else zero + max(a, b) * sqrt_cs(u * u + v * v)
    p, q = t + a2, t + b2
    for _ in range(64):
        p, q = t + a2, t + b2
        p2, q2 = p * p, q * q
        f = p2 * q2 - a2u2 * q2 - b2v2 * p2
        if abs(f.real) < 1e-9:
            break
        t = t - f / (2.0 * (p * q * (p + q) - a2u2 * q - b2v2 * p))
    return a2 * u / p, b2 * v / q


@kernel
def closest_point(a, point, dims, special):
    """findClosestPoint: (found, the point of the ellipsoid a nearest ``point``), 3-tuples.

    ``dims`` the unscaled semi-axes (OpenSim picks the special plane by them),
    ``special`` a coordinate plane 0-2 to reduce to, or -1 to pick one.
    """
    u, v, w = point
    if special < 0:
        best = math.inf
        for i in range(3):
            if abs(point[i].real) <= _ROUNDOFF:
                radii = 0.0
                for j in range(3):
                    if j != i:
                        radii += dims[j]
                if best > radii:
                    special, best = i, radii
    if special == 0:
        y, z = _ellipse_closest(a[1], a[2], v, w)
        return True, (u + 0.0 * y, y, z)
    if special == 1:
        z, x = _ellipse_closest(a[2], a[0], w, u)
        return True, (x, v + 0.0 * x, z)
    if special == 2:
        x, y = _ellipse_closest(a[0], a[1], u, v)
        return True, (x, y, w + 0.0 * x)
    a2, b2, c2 = a[0] * a[0], a[1] * a[1], a[2] * a[2]
    a2u2, b2v2, c2w2 = a2 * u * u, b2 * v * v, c2 * w * w
    zero = u * 0.0 + v * 0.0 + w * 0.0
    if ((u / a[0]) * (u / a[0]) + (v / a[1]) * (v / a[1]) + (w / a[2]) * (w / a[2])).real < 1.0:
        t = zero
    else:
        t = zero + max(a[0], max(a[1], a[2])) * sqrt_cs(u * u + v * v + w * w)
    for _ in range(64):
        p, q, r = t + a2, t + b2, t + c2
        p2, q2, r2 = p * p, q * q, r * r
        f = p2 * q2 * r2 - a2u2 * q2 * r2 - b2v2 * p2 * r2 - c2w2 * p2 * q2
        if abs(f.real) < 1e-9:
            return True, (a2 * u / p, b2 * v / q, c2 * w / r)
        pq, pr, qr = p * q, p * r, q * r
        fp = 2.0 * (pq * r * (qr + pr + pq) - a2u2 * qr * (q + r) - b2v2 * pr * (p + r)
                    - c2w2 * pq * (p + q))
        t = t - f / fp
    return False, (u + zero, v + zero, w + zero)


@kernel
def _residuals(r1, d1, p1, a, vs, vs4, ee):
    """calcTangentPoint's residuals into ``ee`` (4,); returns their sum of squares."""
    nr1 = (2.0 * r1[0] / (a[0] * a[0]), 2.0 * r1[1] / (a[1] * a[1]), 2.0 * r1[2] / (a[2] * a[2]))
    ee[0] = dot3(vs, r1) + vs4
    ee[1] = -1.0 + ((r1[0] / a[0]) * (r1[0] / a[0]) + (r1[1] / a[1]) * (r1[1] / a[1])
                    + (r1[2] / a[2]) * (r1[2] / a[2]))
    ee[2] = dot3(nr1, r1) + d1
    ee[3] = dot3(nr1, p1) + d1
    return ee[0] * ee[0] + ee[1] * ee[1] + ee[2] * ee[2] + ee[3] * ee[3]


@kernel
def _power(x, n):
    """x ** n for an integer n >= 1 by binary powering (CPython's for a complex x)."""
    result = x * 0.0 + 1.0
    p = x
    mask = 1
    while mask <= n:
        if n & mask:
            result = result * p
        mask <<= 1
        p = p * p
    return result


@kernel
def _solve4(m, v, out):
    """out = m^-1 v for a 4 x 4 m (overwritten), Gaussian elimination, partial pivoting
    on the real part (a complex step must not choose the pivot)."""
    b = v.copy()
    for k in range(4):
        piv = k
        for i in range(k + 1, 4):
            if abs(m[i, k].real) > abs(m[piv, k].real):
                piv = i
        if piv != k:
            for j in range(4):
                m[k, j], m[piv, j] = m[piv, j], m[k, j]
            b[k], b[piv] = b[piv], b[k]
        for i in range(k + 1, 4):
            f = m[i, k] / m[k, k]
            for j in range(k, 4):
                m[i, j] = m[i, j] - f * m[k, j]
            b[i] = b[i] - f * b[k]
    for i in range(3, -1, -1):
        s = b[i]
        for j in range(i + 1, 4):
            s = s - m[i, j] * out[j]
        out[i] = s / m[i, i]


@kernel
def tangent_point(p1e, r1, p1, a, vs, vs4):
    """calcTangentPoint: r1 moved to the plane (vs, vs4), on the surface, tangent from p1.

    ``p1e`` = sum (p1 / a)^2 - 1 (p1 on the surface: p1 is returned); 3-tuples r1,
    p1, a, vs, a scalar vs4, all in OpenSim's scaled coordinates.
    """
    if abs(p1e.real) < 1e-4:
        return p1
    zero = r1[0] * 0.0 + p1[0] * 0.0 + vs4 * 0.0
    r1 = (r1[0] + zero, r1[1] + zero, r1[2] + zero)
    d1 = -dot3((2.0 * r1[0] / (a[0] * a[0]), 2.0 * r1[1] / (a[1] * a[1]),
                2.0 * r1[2] / (a[2] * a[2])), r1)
    ee = np.zeros(4) + zero
    dedth = np.zeros((4, 4)) + zero
    dedth2 = np.zeros((4, 4)) + zero
    work = np.zeros((4, 4)) + zero
    diag = np.zeros(4) + zero
    vv = np.zeros(4) + zero
    vt = np.zeros(4) + zero
    ssq = _residuals(r1, d1, p1, a, vs, vs4, ee)
    ssqo = ssq
    alpha = 0.01
    nit = 0
    unit_p1, _ = normalize_or_zero(p1)
    while ssq.real > _TINY and nit < 50:
        nit += 1
        for i in range(3):
            a2 = a[i] * a[i]
            dedth[i, 0] = vs[i]
            dedth[i, 1] = 2.0 * r1[i] / a2
            dedth[i, 2] = 2.0 * (2.0 * r1[i]) / a2
            dedth[i, 3] = 2.0 * p1[i] / a2
        dedth[3, 0], dedth[3, 1], dedth[3, 2], dedth[3, 3] = 0.0, 0.0, 1.0, 1.0
        u, _ = normalize_or_zero(sub3(p1, r1))
        pcos = dot3(u, unit_p1)
        dd = 1.0 - _power(pcos, 100) if pcos.real > 0.1 else zero + 1.0
        for i in range(4):
            s = zero
            for j in range(4):
                s = s + dedth[i, j] * ee[j]
            vv[i] = -s
            for j in range(4):
                s = zero
                for k in range(4):
                    s = s + dedth[i, k] * dedth[j, k]
                dedth2[i, j] = s
            diag[i] = dedth2[i, i]
        nit2 = 0
        while ssq.real >= ssqo.real and nit2 < 1000:
            for i in range(4):
                dedth2[i, i] = diag[i] * (1.0 + alpha)
            work[:, :] = dedth2
            _solve4(work, vv, vt)
            for i in range(4):
                vt[i] = dd * vt[i] / 16.0
            r1 = (r1[0] + vt[0], r1[1] + vt[1], r1[2] + vt[2])
            d1 = d1 + vt[3]
            new = _residuals(r1, d1, p1, a, vs, vs4, ee)
            ssqo, ssq = ssq, new
            alpha *= 4.0
            nit2 += 1
        alpha /= 8.0
        fakt = 0.5
        nit2 = 0
        while ssq.real <= ssqo.real and nit2 < 1000:
            fakt *= 2.0
            r1 = (r1[0] + vt[0] * fakt, r1[1] + vt[1] * fakt, r1[2] + vt[2] * fakt)
            d1 = d1 + vt[3] * fakt
            new = _residuals(r1, d1, p1, a, vs, vs4, ee)
            ssqo, ssq = ssq, new
            nit2 += 1
        r1 = (r1[0] - vt[0] * fakt, r1[1] - vt[1] * fakt, r1[2] - vt[2] * fakt)
        d1 = d1 - vt[3] * fakt
        ssq = _residuals(r1, d1, p1, a, vs, vs4, ee)
        ssqo = ssq
    return r1
