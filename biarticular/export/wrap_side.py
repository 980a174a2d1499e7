"""Choosing the direction that makes an engine's one-sided wrap ours.

A wrapped segment joins the two bodies of its joint, so its geometry depends
on that joint's angle alone: the start point is fixed in one body, the end in
the other, both at fixed distances from the axis. ``joint_sweep`` samples the
segment over the joint's range (the other joint at 0, which changes nothing
relative to the cylinder) in the (e1, e2) plane of the arm.

``choose_direction`` tries every in-plane direction w (fixed in the
proximal body, steps of ``STEP_DEG``) as the engine's active direction
(OpenSim's quadrant axis, MuJoCo's side site), computes the engine's segment
length with ``engine_wraps`` and keeps the directions whose length equals ours
(``biarticular.wrapping.wrap_geometry``) to ``LENGTH_TOL`` at every sample. It
returns the centre of the widest arc of such directions, the one farthest from
a direction where the engine's rule starts to differ; none means the engine
cannot express that wrap, a ``ModelError`` naming the muscle and the joint.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..errors import ModelError
from ..muscle_path import compile_path, plane_position
from ..wrapping import wrap_geometry
from .geometry import Cylinder, ExportModel

#: Samples of the joint range per wrap.
N_SAMPLES = 721
#: Candidate directions every STEP_DEG degrees.
STEP_DEG = 2.0
#: A candidate reproduces our path when its length is within this of ours (m).
LENGTH_TOL = 1e-10


def joint_sweep(model: ExportModel, muscle: int, cyl: Cylinder, n: int = N_SAMPLES):
    """The wrapped segment over its joint's range, in the (e1, e2) plane.

    Returns:
        (theta, p, q): joint angles (n,) rad from q_min to q_max of joint
        ``cyl.joint``, and the segment's start and end (n, 2) in m relative to
        the cylinder's centre, in the axes of the proximal body at q = 0
        (which at these postures stay where they are at q = 0).
    """
    arm, ms = model.arm, model.muscle_set
    elbow0 = plane_position(arm, 2)
    path = compile_path(arm, ms.specs[muscle], ms.source, elbow0)
    j = cyl.joint
    theta = np.linspace(arm.q_min[j], arm.q_max[j], n)
    q = np.zeros((n, 2))
    q[:, j] = theta
    c1, s1 = np.cos(q[:, 0]), np.sin(q[:, 0])
    th2 = q[:, 0] + arm.params.elbow_sign * q[:, 1]
    c2, s2 = np.cos(th2), np.sin(th2)
    elbow = np.stack([c1 * elbow0[0] - s1 * elbow0[1], s1 * elbow0[0] + c1 * elbow0[1]], axis=-1)

    def position(k):
        x, y = path.local[k]
        body = path.bodies[k]
        if body == 0:
            return np.broadcast_to(np.array([x, y]), (n, 2))
        if body == 1:
            return np.stack([c1 * x - s1 * y, s1 * x + c1 * y], axis=-1)
        return elbow + np.stack([c2 * x - s2 * y, s2 * x + c2 * y], axis=-1)

    centre = np.zeros((n, 2)) if j == 0 else elbow
    p = position(cyl.segment) - centre
    qq = position(cyl.segment + 1) - centre
    return theta, p, qq


def our_length(p: np.ndarray, q: np.ndarray, cyl: Cylinder) -> np.ndarray:
    """Our length (n,) of the segment p -> q about the cylinder (centre at the origin), m."""
    return wrap_geometry(p, q, np.zeros_like(p), cyl.radius, cyl.sense)["length"]


def choose_direction(
    model: ExportModel,
    muscle: int,
    cyl: Cylinder,
    engine_length: Callable[[np.ndarray, np.ndarray, float], np.ndarray],
    what: str,
    *,
    max_arc: float | None = None,
) -> np.ndarray:
    """The in-plane unit direction (2,) along (e1, e2) at q = 0 to give the engine.

    Args:
        model: the arm and muscles being exported.
        muscle: index of the muscle in ``model.muscles``.
        cyl: one of its cylinders.
        engine_length: ``engine_wraps.opensim_quadrant_length`` or
            ``engine_wraps.mujoco_side_length``.
        what: the engine's name for the direction, for the error message
            (e.g. "OpenSim WrapCylinder quadrant").
        max_arc: refuse a wrap whose arc (rad) exceeds this anywhere in the
            range (None: no limit).

    Raises:
        ModelError: no direction reproduces our path over the joint range, or
            the arc exceeds ``max_arc``.
    """
    theta, p, q = joint_sweep(model, muscle, cyl)
    ours = our_length(p, q, cyl)
    if max_arc is not None:
        arc = wrap_geometry(p, q, np.zeros_like(p), cyl.radius, cyl.sense)["arc"]
        if arc.max() > max_arc:
            k = int(np.argmax(arc))
            joint = model.bodies[cyl.joint].joint
            raise ModelError(
                f"muscle {model.muscles[muscle].name!r}: its wrap about the {joint} (segment "
                f"{cyl.segment}) cannot be exported to {what.split()[0]}: it wraps "
                f"{math.degrees(arc[k]):.4g} deg round the cylinder at {joint} "
                f"{math.degrees(theta[k]):.4g} deg, more than {math.degrees(max_arc):.4g} deg, "
                "where the engine takes the short way round"
            )
    angles = np.radians(np.arange(0.0, 360.0, STEP_DEG))
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]

    def rotated(x):  # (n, 2) -> (directions, n, 2): coordinates along w and n x w
        return np.stack([c * x[:, 0] + s * x[:, 1], -s * x[:, 0] + c * x[:, 1]], axis=-1)

    error = np.abs(engine_length(rotated(p), rotated(q), cyl.radius) - ours)
    valid = np.max(error, axis=1) <= LENGTH_TOL
    if not valid.any():
        m = model.muscles[muscle]
        joint = model.bodies[cyl.joint].joint
        lo, hi = np.degrees(model.arm.q_min[cyl.joint]), np.degrees(model.arm.q_max[cyl.joint])
        body = model.base if cyl.joint == 0 else model.bodies[cyl.joint - 1].name
        raise ModelError(
            f"muscle {m.name!r}: its wrap about the {joint} (segment {cyl.segment}, radius "
            f"{cyl.radius:g} m) cannot be exported: with the {what} on {body!r}, no direction "
            f"keeps the engine's path on our side of the cylinder over the {joint}'s range "
            f"{lo:.4g}..{hi:.4g} deg"
        )
    start, width = _widest_run(valid)
    centre = angles[start] + math.radians(STEP_DEG) * (width - 1) / 2.0
    return np.array([math.cos(centre), math.sin(centre)])


def _widest_run(valid: np.ndarray) -> tuple[int, int]:
    """(start index, length) of the longest circular run of True in ``valid``."""
    n = valid.size
    if valid.all():
        return 0, n
    first_false = int(np.argmin(valid))
    rolled = np.roll(valid, -first_false)
    best_start, best_len, k = 0, 0, 0
    while k < n:
        if rolled[k]:
            j = k
            while j < n and rolled[j]:
                j += 1
            if j - k > best_len:
                best_start, best_len = k, j - k
            k = j
        else:
            k += 1
    return (best_start + first_false) % n, best_len
