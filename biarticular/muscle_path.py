"""A muscle's path in the plane of motion: points and segments ready to evaluate.

``compile_path`` turns a ``MuscleSpec`` (points in body frames, wraps named by
joint and side) into a ``MusclePath``: each point's body (0 torso, 1 upper
arm, 2 forearm) and its in-plane coordinates at q = 0 relative to the joint
that moves it (forearm points minus the elbow position), and each segment's
wrap joint, radius and sweep sense (docs/muscles.md, "Paths and wrapping").
It checks what needs the arm's kinematics: points in the plane of motion,
wrapped segments joining the two bodies of their joint, wrap points outside
their cylinder. ``flatten_paths`` lays the six paths out as flat arrays, one
entry per point and per segment, for the batched and the compiled evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ModelError
from .model import Arm
from .muscle_file import MuscleSpec

#: Distance (m) a point may sit off the plane of motion.
PLANE_TOL = 1e-9


@dataclass
class PathSegment:
    """The segment from point ``a`` to point ``b`` of a muscle (indices into its points).

    Attributes:
        wrap_joint: None for a straight segment, else the joint (0 shoulder,
            1 elbow) whose cylinder it wraps.
        radius: the cylinder radius, m (0 when straight).
        sense: +1 / -1, the direction of the sweep about the joint (0 when
            straight; docs/muscles.md, "Paths and wrapping").
    """

    a: int
    b: int
    wrap_joint: int | None = None
    radius: float = 0.0
    sense: float = 0.0


@dataclass
class MusclePath:
    """One muscle's path in the plane of motion.

    Attributes:
        bodies: (k,) body index of each point, 0 torso, 1 upper arm, 2 forearm.
        local: (k, 2) in-plane coordinates at q = 0, m, minus the elbow
            position for forearm points.
        segs: the k - 1 segments, point i to point i + 1.
        crosses: (2,) bool, does the muscle cross the shoulder, the elbow.
    """

    bodies: np.ndarray
    local: np.ndarray
    segs: list[PathSegment]
    crosses: np.ndarray


@dataclass
class FlatPaths:
    """The points and segments of all muscles, muscle by muscle in flat arrays.

    Attributes:
        point_body: (K,) body index of each point. point_local: (K, 2) m.
        seg_a, seg_b: (S,) index into the K points of each segment's ends.
        seg_joint: (S,) wrap joint, -1 straight, 0 shoulder, 1 elbow.
        seg_radius: (S,) m. seg_sense: (S,) +1 / -1 (0 straight).
        seg_owner: (S,) the muscle each segment belongs to, non-decreasing.
    """

    point_body: np.ndarray
    point_local: np.ndarray
    seg_a: np.ndarray
    seg_b: np.ndarray
    seg_joint: np.ndarray
    seg_radius: np.ndarray
    seg_sense: np.ndarray
    seg_owner: np.ndarray


def plane_position(arm: Arm, joint_id: int) -> np.ndarray:
    """In-plane position (2,) of a joint at q = 0, m."""
    import pinocchio as pin

    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    return arm.to_plane(np.asarray(data.oMi[joint_id].translation))


def compile_path(arm: Arm, spec: MuscleSpec, path: Path, elbow0: np.ndarray) -> MusclePath:
    """Body-frame points -> in-plane coordinates at q = 0 relative to the moving joint.

    Args:
        arm: the arm the points are attached to.
        spec: the muscle as read from its file.
        path: the muscle file, for error messages.
        elbow0: (2,) in-plane elbow position at q = 0, m (``plane_position``).

    Raises:
        ModelError: a point off the plane of motion, a wrapped segment not
            joining the two bodies of its joint, or a wrap point inside its
            cylinder, naming the file, the muscle and the field.
    """
    bodies, local = _plane_points(arm, spec, path, elbow0)
    segs = [PathSegment(k, k + 1) for k in range(len(bodies) - 1)]
    for w in spec.wraps:
        j = arm.joint_names.index(w.joint)
        a, b = bodies[w.segment], bodies[w.segment + 1]
        where = (
            f"{path}: muscle {spec.name!r}: field 'wraps' (segment {w.segment}, joint {w.joint!r})"
        )
        if {a, b} != {j, j + 1}:
            raise ModelError(
                f"{where}: a wrapped segment must join the two bodies of its joint "
                f"({arm.link_names[j]!r} and {arm.link_names[j + 1]!r}); it joins "
                f"{arm.link_names[a]!r} and {arm.link_names[b]!r}"
            )
        centre = np.zeros(2) if j == 0 else elbow0
        for idx in (w.segment, w.segment + 1):
            xy = local[idx] + (elbow0 if bodies[idx] == 2 else 0.0)
            dist = float(np.linalg.norm(xy - centre))
            if dist <= w.radius:
                raise ModelError(
                    f"{where}: point {idx} is {dist:.4g} m from the joint, inside the cylinder "
                    f"of radius {w.radius:.4g} m"
                )
        # The sweep sense of the flexion side: clockwise (-1) about the joint
        # axis when the segment starts on the proximal body, flipped for an
        # elbow axis antiparallel to the shoulder's.
        axis_sign = 1.0 if j == 0 else float(arm.params.elbow_sign)
        proximal_first = 1.0 if a == j else -1.0
        flex_sense = -axis_sign * proximal_first
        seg = segs[w.segment]
        seg.wrap_joint, seg.radius = j, w.radius
        seg.sense = flex_sense if w.side == "flexion" else -flex_sense
    bodies_arr = np.array(bodies)
    crosses = np.array(
        [
            bodies_arr.min() == 0 and bodies_arr.max() >= 1,
            bodies_arr.min() <= 1 and bodies_arr.max() == 2,
        ]
    )
    return MusclePath(bodies_arr, np.array(local), segs, crosses)


def _plane_points(
    arm: Arm, spec: MuscleSpec, path: Path, elbow0: np.ndarray
) -> tuple[list[int], list[np.ndarray]]:
    """Body index and in-plane position (2,) at q = 0 of each point (forearm: minus elbow0)."""
    import pinocchio as pin

    model = arm.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.zeros(model.nq))
    bodies, local = [], []
    for k, p in enumerate(spec.points):
        b = arm.link_names.index(p.body)
        fid = model.getFrameId(p.body)
        world = data.oMf[fid].act(np.asarray(p.position, dtype=float))
        off = float((world - arm.origin) @ arm.normal)
        if abs(off) > PLANE_TOL:
            raise ModelError(
                f"{path}: muscle {spec.name!r}: field 'points' [{k}]: point {list(p.position)} on "
                f"{p.body!r} is {off:.3g} m off the plane of motion; muscle points must lie in it"
            )
        xy = arm.to_plane(world)
        bodies.append(b)
        local.append(xy - elbow0 if b == 2 else xy)
    return bodies, local


def flatten_paths(paths: list[MusclePath]) -> FlatPaths:
    """All points and segments of ``paths`` in flat arrays, muscle by muscle.

    One pass of array operations then evaluates every segment at once (about
    40 numpy calls per evaluation instead of 40 per segment).
    """
    bodies, local, ia, ib, joint, radius, sense, owner = [], [], [], [], [], [], [], []
    for i, m in enumerate(paths):
        base = len(bodies)
        bodies.extend(m.bodies.tolist())
        local.extend(m.local.tolist())
        for s in m.segs:
            ia.append(base + s.a)
            ib.append(base + s.b)
            joint.append(-1 if s.wrap_joint is None else s.wrap_joint)
            radius.append(s.radius)
            sense.append(s.sense)
            owner.append(i)
    return FlatPaths(
        point_body=np.array(bodies),
        point_local=np.array(local, dtype=float),
        seg_a=np.array(ia),
        seg_b=np.array(ib),
        seg_joint=np.array(joint),
        seg_radius=np.array(radius, dtype=float),
        seg_sense=np.array(sense, dtype=float),
        seg_owner=np.array(owner),
    )
