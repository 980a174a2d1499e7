"""The torque zonotope: which joint torques a set of pulling muscles can make.

With moment arms R (m, 2) (m) and force bounds 0 <= F <= u (N), the producible
joint torques form the zonotope

    Z = {R^T F : 0 <= F <= u} = sum_i [0, g_i],     g_i = u_i r_i  (N m),

with support function h(n) = sum_i max(0, n . g_i). In 2-D the edges of Z are
parallel to the generators, so its edge (facet) normals are +-perp(g_i), and
+-g_i / |g_i| close the list when every g_i is parallel (Z is a segment). Z
always contains 0 (F = 0). Two questions, one support function:

* is tau in Z? ``zonotope_excess(R, u, tau) = max_n (n . tau - h(n))`` over
  those normals is <= 0 exactly when it is (``box_qp``'s reachability test);
* how strong is the set at a posture? The distance from 0 to the boundary of
  Z, ``weakest_torque = max(0, -zonotope_excess(R, u, 0))`` = min_n h(n), the
  largest torque producible in every direction (``MuscleSet.check``); 0 when
  the g_i do not positively span the plane (some direction needs a push).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import kernel
from ._validation import as_array, first_index

# zonotope_excess and interval_excess are unchecked kernels; box_qp.in_zonotope is
# the validated form of the first.
__all__ = ["weakest_torque"]


@kernel
def _edge_excess(R, u, n0: float, n1: float, t0: float, t1: float) -> float:
    """max(n . tau - h(n), -n . tau - h(-n)) for one unit normal n (N m)."""
    hp = 0.0  # h(n)
    hm = 0.0  # h(-n)
    for j in range(u.shape[0]):
        d = n0 * (R[j, 0] * u[j]) + n1 * (R[j, 1] * u[j])
        if d > 0.0:
            hp += d
        else:
            hm -= d
    nt = n0 * t0 + n1 * t1
    return max(nt - hp, -nt - hm)


@kernel
def zonotope_excess(R, u, t0: float, t1: float) -> float:
    """max over edge normals n of n . tau - h(n) (N m; <= 0 iff tau in Z), compiled.

    An empty list of normals (every g_i = 0, Z = {0}) leaves |tau|.

    Args: R (m, 2) float64 m, u (m,) float64 N, tau = (t0, t1) N m.
    """
    excess = -math.inf
    any_gen = False
    for i in range(u.shape[0]):
        g0 = R[i, 0] * u[i]
        g1 = R[i, 1] * u[i]
        norm = math.hypot(g0, g1)
        if norm == 0.0:
            continue
        any_gen = True
        excess = max(excess, _edge_excess(R, u, -g1 / norm, g0 / norm, t0, t1))
        excess = max(excess, _edge_excess(R, u, g0 / norm, g1 / norm, t0, t1))
    return excess if any_gen else math.hypot(t0, t1)


@kernel
def _interval_edge_excess(R, lo, u, n0: float, n1: float, t0: float, t1: float) -> float:
    """max(n . tau - h(n), -n . tau - h(-n)) for the interval zonotope, one unit normal n.

    h(n) = sum_j max(lo_j d_j, u_j d_j) with d_j = n . r_j; a term with d_j = 0
    is 0 (also for an infinite bound, where |d_j| <= 1e-12 |r_j|_1 counts as 0),
    one with an infinite bound makes h infinite.
    """
    hp = 0.0  # h(n)
    hm = 0.0  # h(-n)
    for j in range(u.shape[0]):
        d = n0 * R[j, 0] + n1 * R[j, 1]
        if d == 0.0:
            continue
        if (lo[j] == -math.inf or u[j] == math.inf) and \
                abs(d) <= 1e-12 * (abs(R[j, 0]) + abs(R[j, 1])):
            # n is perpendicular to an unbounded variable's row up to the rounding
            # of the unit normal (its own perp(r_j) / |r_j|): no term, not inf * 1e-17.
            continue
        a = lo[j] * d
        b = u[j] * d
        hp += max(a, b)
        hm -= min(a, b)
    nt = n0 * t0 + n1 * t1
    return max(nt - hp, -nt - hm)


@kernel
def interval_excess(R, lo, u, t0: float, t1: float) -> float:
    """max over edge normals n of n . tau - h(n) for Z = {R^T x : lo <= x <= u}, compiled.

    The interval zonotope Z = sum_i [lo_i r_i, u_i r_i] (N m): <= 0 iff tau is
    in Z. Its edges are parallel to the rows r_i of the variables that are not
    fixed (lo_i < u_i), so the normals are +-perp(r_i) / |r_i| (and
    +-r_i / |r_i|, which close the list when those rows are parallel). Bounds
    may be infinite (lo_i = -inf or u_i = inf: Z is then unbounded along r_i,
    and every normal with n . r_i != 0 gives h(n) = inf, no constraint); -inf
    when no normal constrains tau (Z is the plane). With no free variable Z
    is the point R^T lo and the excess is |tau - R^T lo|.

    Args: R (m, 2) float64, lo, u (m,) float64 with lo <= u, lo < inf, u > -inf;
    tau = (t0, t1) N m.
    """
    excess = -math.inf
    any_gen = False
    for i in range(u.shape[0]):
        if not lo[i] < u[i]:
            continue
        g0 = R[i, 0]
        g1 = R[i, 1]
        norm = math.hypot(g0, g1)
        if norm == 0.0:
            continue
        any_gen = True
        excess = max(excess, _interval_edge_excess(R, lo, u, -g1 / norm, g0 / norm, t0, t1))
        excess = max(excess, _interval_edge_excess(R, lo, u, g0 / norm, g1 / norm, t0, t1))
    if any_gen:
        return excess
    e0 = t0
    e1 = t1
    for i in range(u.shape[0]):
        if R[i, 0] != 0.0 or R[i, 1] != 0.0:
            e0 -= R[i, 0] * lo[i]
            e1 -= R[i, 1] * lo[i]
    return math.hypot(e0, e1)


@kernel
def _weakest_many(R, u, out) -> None:
    """out[k] = max(0, -zonotope_excess(R[k], u[k], 0)) for R (M, m, 2), u (M, m)."""
    for k in range(R.shape[0]):
        out[k] = max(0.0, -zonotope_excess(R[k], u[k], 0.0, 0.0))


def weakest_torque(R, f_max) -> np.ndarray:
    """Distance from 0 to the boundary of the torque zonotope, (...,) in N m.

    The largest torque the muscles can produce in every direction at the
    posture (module docstring): min over the edge normals n of h(n).

    Args:
        R: (..., m, 2) moment arms, m. f_max: (m,) or (..., m) N (>= 0).

    Raises:
        ValueError: naming the argument: wrong shape, non-finite entries, a
            negative f_max, shapes that do not broadcast.
    """
    R = as_array("R", R, (2,))
    if R.ndim < 2:
        raise ValueError(f"R must have shape (..., m, 2), got shape {R.shape}")
    f_max = as_array("f_max", f_max)
    if np.any(f_max < 0.0):
        idx = first_index(f_max < 0.0)
        raise ValueError(f"f_max has a negative entry {f_max[idx]} N at index {idx}")
    try:
        u = np.broadcast_to(f_max, R.shape[:-1])
    except ValueError as exc:
        raise ValueError(
            f"f_max of shape {f_max.shape} does not fit R of shape {R.shape} "
            f"(want (m,) or (..., m) with m = {R.shape[-2]})"
        ) from exc
    batch = R.shape[:-2]
    flat_R = np.ascontiguousarray(R.reshape(-1, *R.shape[-2:]))
    flat_u = np.ascontiguousarray(u.reshape(-1, R.shape[-2]))
    out = np.empty(flat_R.shape[0])
    _weakest_many(flat_R, flat_u, out)
    return out.reshape(batch)
