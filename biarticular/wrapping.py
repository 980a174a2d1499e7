"""Planar path segments: straight lines and single-cylinder wraps.

Geometry of one segment of a muscle path in the plane of motion, between a
start point P and an end point Q (in-plane coordinates, m). A segment may wrap
around a circle of radius r centred at C (the section of a cylinder whose axis
is a joint axis). The wrap is one-sided, the obstacle-set idea of Garner &
Pandy (2000), the paper's ref. [7]: ``sense`` (+1 counter-clockwise, -1
clockwise, in the (e1, e2) plane) says which way the path goes around C from
P to Q, and the path is the shortest one from P to Q that goes round that way
without entering the disc.

With p = P - C, q = Q - C, rho = |p|, |q| (both > r):

* sweep  Delta = sense (angle(q) - angle(p)) mod 2 pi, in [0, 2 pi);
* gamma_p = arccos(r / |p|), gamma_q = arccos(r / |q|);
* arc angle  theta = Delta - gamma_p - gamma_q.

If theta > 0 the path wraps: tangent P -> T_P, arc of theta on the circle,
tangent T_Q -> Q, so L = sqrt(|p|^2 - r^2) + sqrt(|q|^2 - r^2) + r theta. Else
the straight line already clears the disc on the right side and L = |Q - P|.
At theta = 0 the two formulas meet with equal first derivatives (the tangent
points merge on the straight line), so L is C^1 across the transition.

Derivatives (the envelope theorem: the wrapped path is a shortest path):
with u_P the unit vector from P along the first straight piece and u_Q the
unit vector along the last one into Q (both equal to (Q - P)/|Q - P| when
straight),

    dL = u_Q . dQ - u_P . dP + (u_P - u_Q) . dC,

the last term because translating P, Q and C together leaves L unchanged.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi

#: Below this length (m) a straight segment has no direction; its gradient is 0.
DEGENERATE_LENGTH = 1e-12


def perp(v: np.ndarray) -> np.ndarray:
    """Rotate in-plane vectors (..., 2) by +90 deg: (x, y) -> (-y, x)."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _unit(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(d, axis=-1)
    safe = np.where(n > DEGENERATE_LENGTH, n, 1.0)
    u = np.where((n > DEGENERATE_LENGTH)[..., None], d / safe[..., None], 0.0)
    return n, u


def wrap_geometry(P, Q, C, radius, sense, active=True) -> dict[str, np.ndarray]:
    """Everything about a one-sided wrap of the segment P -> Q around (C, radius).

    Args:
        P, Q, C: (..., 2) in-plane points (m); |P - C| and |Q - C| must exceed
            ``radius`` (checked by the caller when the model is loaded).
        radius: r > 0 (m), a float or an array broadcasting with (...,).
        sense: +1 counter-clockwise, -1 clockwise around C from P to Q (same).
        active: False (or a boolean array) for segments that never wrap:
            they are treated as straight whatever the sweep.

    Returns:
        dict with ``wrapped`` (..., bool), ``length`` (...,), ``sweep`` Delta,
        ``arc`` theta (rad, negative when straight), tangent points ``TP``,
        ``TQ`` (..., 2), start angle ``beta_p`` (rad), and unit directions
        ``u_p``, ``u_q`` (..., 2) of the first and last straight pieces.
    """
    p = P - C
    q = Q - C
    rho_p = np.linalg.norm(p, axis=-1)
    rho_q = np.linalg.norm(q, axis=-1)
    alpha_p = np.arctan2(p[..., 1], p[..., 0])
    alpha_q = np.arctan2(q[..., 1], q[..., 0])
    sweep = np.mod(sense * (alpha_q - alpha_p), TWO_PI)
    gamma_p = np.arccos(np.clip(radius / rho_p, -1.0, 1.0))
    gamma_q = np.arccos(np.clip(radius / rho_q, -1.0, 1.0))
    arc = sweep - gamma_p - gamma_q
    wrapped = (arc > 0.0) & np.asarray(active, dtype=bool)

    beta_p = alpha_p + sense * gamma_p
    beta_q = alpha_q - sense * gamma_q
    r = np.asarray(radius, dtype=float)[..., None]
    TP = C + r * np.stack([np.cos(beta_p), np.sin(beta_p)], axis=-1)
    TQ = C + r * np.stack([np.cos(beta_q), np.sin(beta_q)], axis=-1)
    tan_p = np.sqrt(np.maximum(rho_p**2 - radius**2, 0.0))
    tan_q = np.sqrt(np.maximum(rho_q**2 - radius**2, 0.0))

    L_straight, u = _unit(Q - P)
    L_wrap = tan_p + tan_q + radius * arc
    safe_p = np.where(tan_p > 0, tan_p, 1.0)[..., None]
    safe_q = np.where(tan_q > 0, tan_q, 1.0)[..., None]
    w = wrapped[..., None]
    u_p = np.where(w, (TP - P) / safe_p, u)
    u_q = np.where(w, (Q - TQ) / safe_q, u)
    return {
        "wrapped": wrapped,
        "length": np.where(wrapped, L_wrap, L_straight),
        "sweep": sweep,
        "arc": arc,
        "TP": TP,
        "TQ": TQ,
        "beta_p": beta_p,
        "u_p": u_p,
        "u_q": u_q,
    }


def segment(P, Q, C, dP, dQ, dC, radius, sense, active=True):
    """Length (...,), gradient dL/dq (..., nq) and sweep (...,) of path segments.

    Straight segments are the ``active=False`` case (C, radius, sense unused).
    At a straight segment of zero length the gradient returned is 0 (the mean
    of the one-sided derivatives of a distance).

    Args:
        P, Q, C: (..., 2) start, end and circle centre (m).
        dP, dQ, dC: (..., 2, nq) their derivatives with respect to q.
        radius, sense, active: see ``wrap_geometry`` (arrays broadcast with
            the segments' leading dimensions).
    """
    g = wrap_geometry(P, Q, C, radius, sense, active)
    grad = (
        np.einsum("...i,...ij->...j", g["u_q"], dQ)
        - np.einsum("...i,...ij->...j", g["u_p"], dP)
        + np.einsum("...i,...ij->...j", g["u_p"] - g["u_q"], dC)
    )
    return g["length"], grad, g["sweep"]


def sample_wrap(
    P, Q, C, radius: float, sense: float, step: float = math.radians(3.0)
) -> np.ndarray:
    """Points (k, 2) along one segment for drawing: P, [arc samples], Q.

    The arc (when the segment wraps) is sampled at least every ``step`` rad,
    tangent points included. Single posture: P, Q, C are (2,).
    """
    g = wrap_geometry(np.asarray(P), np.asarray(Q), np.asarray(C), radius, sense)
    if not bool(g["wrapped"]):
        return np.stack([P, Q])
    arc = float(g["arc"])
    n = max(2, math.ceil(arc / step) + 1)
    angles = float(g["beta_p"]) + sense * np.linspace(0.0, arc, n)
    ring = np.asarray(C) + radius * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    return np.vstack([P, ring, Q])
