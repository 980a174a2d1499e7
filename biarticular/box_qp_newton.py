"""The compiled semismooth Newton kernels of the muscle-force QP on its 2-D dual.

The theory (the dual, why its answer is exact, convergence, the infeasibility
test, lower bounds) is in ``biarticular.box_qp``'s docstring and
docs/distribution.md; this module is the declared fast path:
``dual_newton_kernel`` (bounds 0 <= F <= u) and ``bounded_dual_newton_kernel``
(l <= F <= u, infinite bounds allowed). Both are unchecked: C-contiguous
float64 arrays, finite where the docstrings say so; ``solve_box_qp`` checks
its input and calls them, and the distribution backends and the static
optimization call them directly with arrays they have already checked.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from .zonotope import interval_excess
from .zonotope import zonotope_excess as _zonotope_excess

__all__ = ["DEFAULT_MAX_ITER", "DEFAULT_TOL", "STATUSES", "bounded_dual_newton_kernel",
           "dual_newton_kernel"]  # fmt: skip

#: Statuses of ``BoxQPResult.status``, indexed by the kernel's integer status code.
STATUSES = ("solved", "infeasible", "max_iter")
_SOLVED, _INFEASIBLE, _MAX_ITER = 0, 1, 2

#: Defaults of ``solve_box_qp``: relative stopping tolerance and iteration limit.
DEFAULT_TOL = 1e-10
DEFAULT_MAX_ITER = 50

# Iterations after which a problem that has not converged is tested for feasibility.
_CHECK_AFTER = 8
# Multiple of I in the shift, relative to the trace of the all-free Hessian.
_SHIFT = 1e-9
# H counts as near-singular when det H <= _SINGULAR (tr H)^2 (1/cond ~ _SINGULAR).
_SINGULAR = 1e-10


# --------------------------------------------------------------------------- Newton


@kernel
def _evaluate(R, c, w, lo, u, l0: float, l1: float, t0: float, t1: float, F):
    """F(lambda) into ``F`` (m,), and grad g, H (free set), g and a magnitude scale of g.

    c_i = 1 / (2 w_i); F_i = clip(c_i r_i . lambda, lo_i, u_i). Returns (gr0, gr1,
    h00, h01, h11, n_free, g, g_scale).
    """
    s0 = 0.0
    s1 = 0.0
    h00 = 0.0
    h01 = 0.0
    h11 = 0.0
    g = l0 * t0 + l1 * t1
    g_scale = abs(g)
    n_free = 0
    for i in range(u.shape[0]):
        a = R[i, 0]
        b = R[i, 1]
        z = a * l0 + b * l1
        f = z * c[i]
        li = lo[i]
        if f <= li:
            F[i] = li  # at the lower bound: phi = w l^2 - z l
            if li != 0.0:
                # (skipped for l = 0, where every term is 0: the arithmetic of the
                # box 0 <= F <= u stays exactly what it was before lower bounds)
                phi = (w[i] * li - z) * li
                s0 += a * li
                s1 += b * li
                g += phi
                g_scale += abs(phi)
            continue
        ui = u[i]
        if f >= ui:
            f = ui  # saturated (or disabled, u = l: F is then exactly l)
            phi = (w[i] * ui - z) * ui
        else:
            phi = -0.5 * z * f
            ci = c[i]
            h00 += a * a * ci
            h01 += a * b * ci
            h11 += b * b * ci
            n_free += 1
        F[i] = f
        s0 += a * f
        s1 += b * f
        g += phi
        g_scale += abs(phi)
    return t0 - s0, t1 - s1, h00, h01, h11, n_free, g, g_scale


@kernel
def dual_newton_kernel(R, w, u, t0: float, t1: float, l0: float, l1: float, warm: bool,
                       tol_abs: float, max_iter: int, F):
    """The semismooth Newton iteration (module docstring) for 0 <= F <= u, compiled.

    ``bounded_dual_newton_kernel`` with lower bounds 0: the same arithmetic,
    bit for bit, as before lower bounds existed (the lower-bound terms are
    skipped where l = 0, and reachability is the zonotope test of
    ``biarticular.zonotope``).

    Args:
        R: (m, 2) float64 moment arms (m); w: (m,) float64 weights > 0 (1/N^2);
            u: (m,) float64 upper bounds >= 0 (N); tau = (t0, t1) (N m).
        l0, l1: start multiplier (1/(N m)), used only if ``warm``; otherwise the
            multiplier of the problem without bounds.
        tol_abs: stopping test |tau - R^T F|_inf <= tol_abs (N m).
        max_iter: maximum number of Newton iterations (>= 1).
        F: (m,) float64 output, overwritten with the forces (N).

    Returns:
        (l0, l1, iterations, status code (an index into ``STATUSES``), e0, e1)
        with (e0, e1) = tau - R^T F (N m). The caller allocates F: a numba-made
        array costs more to hand back to Python than the whole warm solve.
    """
    return bounded_dual_newton_kernel(R, w, np.zeros(u.shape[0]), u, t0, t1, l0, l1, warm,
                                      tol_abs, max_iter, F)


@kernel
def bounded_dual_newton_kernel(R, w, lo, u, t0: float, t1: float, l0: float, l1: float,
                               warm: bool, tol_abs: float, max_iter: int, F):
    """The semismooth Newton iteration for lo <= F <= u (module docstring), compiled.

    ``min sum_i w_i F_i^2  s.t.  R^T F = tau,  lo_i <= F_i <= u_i``: the
    Lagrangian's minimiser per coordinate is ``clip((r_i . lambda) / (2 w_i),
    lo_i, u_i)``, everything else is the box 0 <= F <= u's method. Bounds may
    be infinite (lo_i = -inf, u_i = +inf: a free variable, e.g. a reserve
    actuator); a variable with lo_i = u_i is fixed. Reachability, when the
    iteration stalls, is the closed-form test of the interval zonotope
    {R^T F : lo <= F <= u} (``zonotope.interval_excess``); with lo = 0 and a
    finite u the test of ``zonotope.zonotope_excess``, as before.

    Args:
        R: (m, 2) float64 rows r_i (m, or N m per unit of the variable);
            w: (m,) float64 weights > 0; lo, u: (m,) float64 bounds,
            lo_i <= u_i, lo_i < inf, u_i > -inf; tau = (t0, t1) (N m).
        l0, l1, warm, tol_abs, max_iter, F: as ``dual_newton_kernel``.

    Returns:
        as ``dual_newton_kernel``.
    """
    m = u.shape[0]
    c = np.empty(m)
    for i in range(m):
        c[i] = 0.5 / w[i]
    F[:] = 0.0
    trial = np.empty(m)
    # Hessian with every muscle that can pull counted free: the Levenberg model
    # where the free set is rank-deficient, and the default start point.
    a00 = 0.0
    a01 = 0.0
    a11 = 0.0
    # Whether a bound is not 0 or infinite: then reachability is the interval test.
    shifted = False
    for i in range(m):
        if lo[i] != 0.0 or u[i] == math.inf:
            shifted = True
        if u[i] > lo[i]:
            a00 += R[i, 0] * R[i, 0] * c[i]
            a01 += R[i, 0] * R[i, 1] * c[i]
            a11 += R[i, 1] * R[i, 1] * c[i]
    trace = a00 + a11
    if trace == 0.0:
        # No muscle can make torque: F = 0 (or its bound). Any multiplier is then optimal; 0 keeps
        # the warm start of the next solve finite.
        if not warm:
            l0 = 0.0
            l1 = 0.0
        e0 = t0
        e1 = t1
        if shifted:
            # Fixed variables at their bound (lo = u), free ones with a zero row at
            # clip(0, lo, u): the box minimiser of the Lagrangian at lambda = 0.
            e0, e1, _, _, _, _, _, _ = _evaluate(R, c, w, lo, u, 0.0, 0.0, t0, t1, F)
        code = _SOLVED if max(abs(e0), abs(e1)) <= tol_abs else _INFEASIBLE
        return l0, l1, 0, code, e0, e1
    shift = _SHIFT * trace
    if not warm:
        # Cold start: the multiplier of the problem without bounds (weighted least
        # norm, F = C R lam with R^T C R lam = tau); exact if no bound is active.
        det = a00 * a11 - a01 * a01
        if det > _SINGULAR * trace * trace:
            l0, l1 = (a11 * t0 - a01 * t1) / det, (a00 * t1 - a01 * t0) / det
        else:
            l0 = 0.0
            l1 = 0.0
    gr0, gr1, h00, h01, h11, _, g, g_scale = _evaluate(R, c, w, lo, u, l0, l1, t0, t1, F)
    if max(abs(gr0), abs(gr1)) <= tol_abs:
        return l0, l1, 0, _SOLVED, gr0, gr1
    # Whether tau is outside the reachable set does not depend on lambda: the
    # closed-form test runs at most once, from one call site (each call site of a
    # kernel is compiled into this one again, which costs seconds on first use).
    excess = math.nan
    singular_run = 0
    k = 0
    while True:
        stop = k >= max_iter  # out of iterations
        if not stop:
            k += 1
            tr = h00 + h11
            det = h00 * h11 - h01 * h01
            if det <= _SINGULAR * tr * tr or tr <= _SINGULAR * trace:
                # Free set of rank < 2: a tiny Levenberg shift keeps the step defined.
                # The step is then Newton's in the range of H plus a long move along
                # its null space, where g is linear up to the next kink; its length
                # is set by the exact line search below, not by the shift.
                h00 += shift
                h11 += shift
                det = h00 * h11 - h01 * h01
                singular_run += 1
            else:
                singular_run = 0
            d0 = (h11 * gr0 - h01 * gr1) / det
            d1 = (h00 * gr1 - h01 * gr0) / det
            slope = gr0 * d0 + gr1 * d1  # > 0: H + shift is positive definite
            accepted = False
            n0 = l0 + d0
            n1 = l1 + d1
            if singular_run == 0:
                ev = _evaluate(R, c, w, lo, u, n0, n1, t0, t1, trial)
                # Armijo on g for the full Newton step, with a round-off allowance:
                # near the optimum the gain (~ slope / 2) is below the last bits of g.
                accepted = not ev[6] < g + 1e-4 * slope - 1e-13 * (g_scale + ev[7])
            if not accepted:
                # Rank-deficient free set or a rejected full step: maximise g along d
                # exactly (g is piecewise quadratic along a line, so this is a root of
                # a monotone piecewise-affine derivative). Along a direction where H
                # sees nothing, g is linear up to the next kink, which no fixed step
                # length finds quickly.
                t = _exact_step(R, c, lo, u, l0, l1, d0, d1, t0, t1)
                if 0.0 < t < math.inf:
                    n0 = l0 + t * d0
                    n1 = l1 + t * d1
                    ev = _evaluate(R, c, w, lo, u, n0, n1, t0, t1, trial)
                    accepted = True
                else:
                    # Unbounded along d (tau outside the reachable set, or so in
                    # floating point only) or no ascent left: a stall.
                    stop = True
            if accepted:
                l0 = n0
                l1 = n1
                F[:] = trial
                gr0, gr1, h00, h01, h11, _, g, g_scale = ev
                if max(abs(gr0), abs(gr1)) <= tol_abs:
                    return l0, l1, k, _SOLVED, gr0, gr1
        if stop or (math.isnan(excess) and (k >= _CHECK_AFTER or singular_run >= 3)):
            if math.isnan(excess):
                if shifted:
                    excess = interval_excess(R, lo, u, t0, t1)
                else:
                    excess = _zonotope_excess(R, u, t0, t1)
            if excess > tol_abs:
                return l0, l1, k, _INFEASIBLE, gr0, gr1
            if stop:
                # Stalled or out of iterations: never report "solved".
                return l0, l1, k, _MAX_ITER, gr0, gr1


@kernel
def _slope(z, dz, c, lo, u, p: float, t: float):
    """(g'(t), -g''(t) on the piece to the right of t, round-off scale of g') along d.

    z_i = r_i . lambda, dz_i = r_i . d, p = d . tau; see ``_exact_step``.
    """
    s = p
    scale = abs(p)
    curv = 0.0
    for i in range(u.shape[0]):
        dzi = dz[i]
        if dzi == 0.0:
            continue
        f = (z[i] + t * dzi) * c[i]
        # A muscle exactly at a kink counts as free on the right if it moves inwards.
        li = lo[i]
        if f <= li:
            if dzi > 0.0 and f == li and u[i] > li:
                curv += dzi * dzi * c[i]
            if li != 0.0:  # (the force at the bound, 0 before lower bounds existed)
                s -= dzi * li
                scale += abs(dzi * li)
            continue
        if f >= u[i]:
            if dzi < 0.0 and f == u[i]:
                curv += dzi * dzi * c[i]
            f = u[i]
        else:
            curv += dzi * dzi * c[i]
        s -= dzi * f
        scale += abs(dzi * f)
    return s, curv, 1e-13 * scale


@kernel
def _exact_step(R, c, lo, u, l0: float, l1: float, d0: float, d1: float, t0: float,
                t1: float) -> float:
    """argmax_{t >= 0} g(lambda + t d), or inf if g grows without bound along d.

    g'(t) = d . tau - sum_i (r_i . d) F_i(lambda + t d) is nonincreasing and affine
    between the kinks t where a muscle reaches 0 or u_i; walk the kinks in order
    to the first where g' <= 0 and interpolate on that affine piece.
    """
    m = u.shape[0]
    z = np.empty(m)
    dz = np.empty(m)
    for i in range(m):
        z[i] = R[i, 0] * l0 + R[i, 1] * l1
        dz[i] = R[i, 0] * d0 + R[i, 1] * d1
    p = d0 * t0 + d1 * t1
    kinks = np.empty(2 * m)
    n_kinks = 0
    for i in range(m):
        if dz[i] != 0.0:
            # an infinite bound has no kink
            if lo[i] > -math.inf:
                t = (lo[i] / c[i] - z[i]) / dz[i]
                if t > 0.0:
                    kinks[n_kinks] = t
                    n_kinks += 1
            if u[i] < math.inf:
                t = (u[i] / c[i] - z[i]) / dz[i]
                if t > 0.0:
                    kinks[n_kinks] = t
                    n_kinks += 1
    # Insertion sort: at most 2 m kinks (12 for six muscles); numba's np.sort would
    # add seconds to the first compilation for no gain at this size.
    for i in range(1, n_kinks):
        t = kinks[i]
        j = i - 1
        while j >= 0 and kinks[j] > t:
            kinks[j + 1] = kinks[j]
            j -= 1
        kinks[j + 1] = t
    # Walk t = 0, then the kinks (one call site of _slope: see dual_newton_kernel on compile time).
    t_a = 0.0
    s_a = curv = 0.0
    for n in range(-1, n_kinks):
        t_b = 0.0 if n < 0 else kinks[n]
        if n >= 0 and t_b <= t_a:
            continue
        s_b, curv_b, eps = _slope(z, dz, c, lo, u, p, t_b)
        if s_b <= eps:
            if n < 0:
                return 0.0  # no ascent along d at all
            # g' is affine on [t_a, t_b]: its root, exactly (t_b itself when g' stops
            # at 0 there: a face of the reachable set, g flat beyond).
            return t_b if s_b >= -eps else t_a + s_a * (t_b - t_a) / (s_a - s_b)
        t_a, s_a, curv = t_b, s_b, curv_b
    if curv > 0.0:
        return t_a + s_a / curv
    return math.inf
