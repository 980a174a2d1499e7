"""OpenSim's WrapMath and the 3-vector helpers of the wrap kernels, compiled, complex-step safe.

The line and plane helpers of ``OpenSim/Simulation/Wrap/WrapMath.cpp`` as
``WrapCylinder`` and ``WrapEllipsoid`` use them, with the same constants and
degenerate cases, as numba kernels (``_jit.kernel``) on 3-vectors given as
tuples of 3 scalars (m): scalar arithmetic on the components, because a
small numpy array costs far more to create than its arithmetic.

Every kernel works on float64 components or on complex128 ones that carry a
complex step (f'(x) = Im f(x + i h) / h, h = ``COMPLEX_STEP``); numba
compiles one version per type. Hence: norms are sqrt(v . v) (analytic,
unlike abs()); every comparison reads the real part explicitly
(``x.real < 0``: complex numbers cannot be compared, and the branch taken
must be the real computation's); ``atan2_cs`` carries its derivative
d atan2(y, x) = (x dy - y dx) / (x^2 + y^2) in the imaginary part. The
functions with C's semantics where numba (``error_model="python"``) would
raise or differ (``sqrt_cs``, ``acos_cs``, ``div_ieee``) say so.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel

#: SimTK::Eps (NormalizeOrZero), SimmMacros' ROUNDOFF_ERROR (EQUAL_WITHIN_ERROR),
#: WrapMath's LINE_EPSILON.
_EPS = float(np.finfo(float).eps)
_ROUNDOFF = 2e-13
_LINE_EPS = 1e-5
#: The complex step h: h^2 is far below double precision next to O(1) values.
COMPLEX_STEP = 1e-100
#: |Im z| below which cosh(Im z) rounds to 1 and sinh(Im z) to Im z (both within
#: 1.5e-8): there the complex sqrt, cos and sin reduce to their first-order forms,
#: bit for bit, and skip the general algorithm's hypot, cosh and sinh.
_SMALL_IMAG = 1e-8


@kernel
def add3(a, b):
    """a + b of two 3-tuples."""
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


@kernel
def sub3(a, b):
    """a - b of two 3-tuples."""
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@kernel
def scale3(s, a):
    """s a of a scalar and a 3-tuple."""
    return (s * a[0], s * a[1], s * a[2])


@kernel
def axpy3(a, s, b):
    """a + s b: a point a, a scalar s and a direction b (3-tuples)."""
    return (a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2])


@kernel
def dot3(a, b):
    """a . b of two 3-tuples."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel
def cross3(a, b):
    """a x b of two 3-tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel
def sqrt_cs(x):
    """sqrt: NaN for a negative float as in C, the principal root of a complex number.

    For a complex step (Re z > 0, |Im z| tiny next to it) the root is
    sqrt(Re z) + i Im z / (2 sqrt(Re z)), which is what the general algorithm
    returns there (its hypot(Re z, Im z) rounds to Re z), computed directly.
    """
    if isinstance(x, complex):
        re = x.real
        if re > 0.0 and abs(x.imag) < _SMALL_IMAG * re:
            s = np.sqrt(re)
            return s + 1j * (x.imag / (2.0 * s))
    return np.sqrt(x)


@kernel
def cos_cs(x):
    """cos; for a complex step (|Im z| < 1e-8) cos(Re z) - i sin(Re z) Im z, which is the
    general formula's value there (cosh(Im z) = 1, sinh(Im z) = Im z in doubles)."""
    if isinstance(x, complex):
        if abs(x.imag) < _SMALL_IMAG:
            return np.cos(x.real) - 1j * (np.sin(x.real) * x.imag)
    return np.cos(x)


@kernel
def sin_cs(x):
    """sin; for a complex step (|Im z| < 1e-8) sin(Re z) + i cos(Re z) Im z (``cos_cs``)."""
    if isinstance(x, complex):
        if abs(x.imag) < _SMALL_IMAG:
            return np.sin(x.real) + 1j * (np.cos(x.real) * x.imag)
    return np.sin(x)


@kernel
def norm3(a):
    """|a| = sqrt(a . a) (analytic in a complex step, unlike abs())."""
    return sqrt_cs(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@kernel
def fabs_cs(x):
    """|x| that carries a complex step: x with the sign of its real part made positive."""
    return -x if x.real < 0.0 else x


@kernel
def acos_cs(x):
    """acos, NaN outside [-1, 1] (of the real part) as in C; analytic for a complex step."""
    if x.real < -1.0 or x.real > 1.0:
        return x * math.nan
    return np.arccos(x)


@kernel
def div_ieee(x, y):
    """x / y with IEEE semantics (C's): inf or NaN for y == 0, where numba would raise."""
    if y.real != 0.0 or y.imag != 0.0:
        return x / y
    if (x.real == 0.0 and x.imag == 0.0) or x.real != x.real:
        return x * 0.0 + math.nan
    return x * 0.0 + math.copysign(math.inf, x.real) * math.copysign(1.0, y.real)


@kernel
def normalize_or_zero(v):
    """WrapMath::NormalizeOrZero: (v / |v| or (0, 0, 0) when |v| < eps, |v|)."""
    mag = norm3(v)
    if mag.real >= _EPS:
        return (v[0] / mag, v[1] / mag, v[2] / mag), mag
    zero = v[0] * 0.0
    return (zero, zero, zero), mag


@kernel
def closest_point_on_line(pt, line_pt, line):
    """WrapMath::GetClosestPointOnLineToPoint: the closest point to pt on (line_pt, line)."""
    v1, mag = normalize_or_zero(sub3(pt, line_pt))
    v2, _ = normalize_or_zero(line)
    return axpy3(line_pt, dot3(v1, v2) * mag, v2)


@kernel
def _det_rows(r0, r1, r2):
    return dot3(r0, cross3(r1, r2))


@kernel
def intersect_lines(p1, p2, p3, p4):
    """WrapMath::IntersectLines: (closest point on line 1, its parameter s, closest point
    on line 2, its parameter t) of the lines p1 -> p2 and p3 -> p4.

    Parallel lines give NaN parameters and points (OpenSim leaves them unset).
    """
    vec1, mag1 = normalize_or_zero(sub3(p2, p1))
    vec2, mag2 = normalize_or_zero(sub3(p4, p3))
    cross = cross3(vec1, vec2)
    denom = dot3(cross, cross)
    nan = vec1[0] * 0.0 + vec2[0] * 0.0 + math.nan
    if not abs(denom.real) > _ROUNDOFF:
        return (nan, nan, nan), nan, (nan, nan, nan), nan
    d13 = sub3(p3, p1)
    t = _det_rows(d13, vec1, cross) / denom
    s = _det_rows(d13, vec2, cross) / denom
    int2 = axpy3(p3, t, vec2)
    int1 = axpy3(p1, s, vec1)
    if mag1.real > 0.0:
        s = s / mag1
    if mag2.real > 0.0:
        t = t / mag2
    return int1, s, int2, t


@kernel
def intersect_segment_plane(pt1, pt2, normal, d):
    """WrapMath::IntersectLineSegPlane: (hit, point) of the segment pt1 -> pt2 and the
    plane normal . x + d = 0 (the point is computed even when it misses)."""
    vec = sub3(pt2, pt1)
    dp = dot3(vec, normal)
    ok = abs(dp.real) >= _LINE_EPS
    if not ok:
        dp = dp * 0.0 + 1.0
    t = (-d - normal[0] * pt1[0] - normal[1] * pt1[1] - normal[2] * pt1[2]) / dp
    ok = ok and t.real >= -_LINE_EPS and t.real <= 1.0 + _LINE_EPS
    return ok, axpy3(pt1, t, vec)


@kernel
def atan2_cs(y, x):
    """atan2 that carries a complex step: atan2 of the real parts, derivative in Im."""
    yr, xr = y.real, x.real
    angle = np.arctan2(yr, xr)
    if isinstance(y, complex) or isinstance(x, complex):
        return angle + 1j * ((xr * y.imag - yr * x.imag) / (xr * xr + yr * yr))
    return angle


@kernel
def dsign(x):
    """SimmMacros' DSIGN: +1 when x >= 0 (the real part), else -1."""
    return 1 if x.real >= 0.0 else -1
