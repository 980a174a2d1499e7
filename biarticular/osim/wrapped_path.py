"""A muscle's whole 3-D path with its PathWraps applied as OpenSim 4.6 applies them,
its length and exact moment arms, on the Pinocchio model of ``osim_pinocchio_model``.

The path starts as the muscle's fixed points p_k(q) in ground (``path3d``).
OpenSim's ``GeometryPath::applyWrapObjects`` then runs passes over the
PathWraps in file order (one pass for a path with one PathWrap, up to 8 with
several). Each PathWrap in a pass removes its two wrap points, tries every
segment in its ``range`` (1-based point indices; -1 -1 is the whole path)
with the wrap object's own algorithm (``wrap_cylinder``, ``wrap_ellipsoid``,
in the wrap frame of its body), takes the first segment whose status is
``MANDATORY_WRAP``, else the ``WRAPPED`` one that lengthens least, and
inserts its tangent points T1, T2 there. The passes stop when the length
changes by less than 0.5 mm; after the first pass the first two PathWraps
swap when the first did not wrap and the second found a point inside it. The
cylinders of a path with several PathWraps refine their tangent points
(``adjust_tangents``). The length is

    L(q) = sum of |x_{m+1} - x_m| over consecutive points of the final path,
           except that from a wrap's T1 to its T2 it adds its surface length   (m),

with one OpenSim detail kept: a wrap point's ground position is cached the
first time it is read in a state (``Point::getLocationInGround``) and not
refreshed when a later pass moves it, so the straight pieces (and the length
changes compared within a pass) use each wrap point's *first* position while
the wrapping itself uses the current one. With several PathWraps OpenSim's L
is therefore not the length of its final path (arm26's TRIlong: up to
4.6e-3 m, docs/wrapping3d.md); ``WrappedPath`` reproduces that L.

Moment arms r = -dL/dq (m, per coordinate) are exact derivatives of that L,
by forward-mode chain rule carried as a complex step: each body frame's
placement (R, o) is seeded with R + i h [w_j]x R, o + i h v_j (h = 1e-100,
(v_j, w_j) column j of the frame's Pinocchio Jacobian, LOCAL_WORLD_ALIGNED),
one row per coordinate, and the whole path (every pass, the stale cache, the
segment wraps, which are complex-step safe) is run on those rows; every
branch follows the real part, so Im L / h is dL/dq_j to round-off (the h^2
term is below double precision). It is the derivative of OpenSim's L on the
piece of q where the discrete choices (segment chosen per pass, pass count,
the cylinder's refinement rounds, the ellipsoid's piece count and Newton
iteration counts) stay fixed; at a switch between pieces L steps or kinks
and r is that of the piece taken. A posture whose final path holds no wrap
point is computed by ``StraightPath`` itself (the same numbers).

``WrappedPath(model, osim, muscle)``: ``lengths(q)`` (..., nq) -> (...,) m,
``moment_arms(q)`` -> (..., nq) m, ``lengths_and_moment_arms(q)`` both,
``evaluate(q)`` both with the discrete choices (``WrappedPathResult``),
``wrap_state(q)`` the choices alone. ``muscle_path`` returns a
``StraightPath`` for a muscle without active PathWraps, else a ``WrappedPath``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._validation import as_array
from ..errors import ModelError
from ..wrap_cylinder import INSIDE_RADIUS, MANDATORY_WRAP, NO_WRAP, WRAPPED, cylinder_wrap_cs
from ..wrap_ellipsoid import ellipsoid_wrap_cs
from ..wrap_math import COMPLEX_STEP
from ..wrap_pose import WrapPose
from .path3d import StraightPath
from .records import OsimModel, OsimMuscle

#: GeometryPath::applyWrapObjects' pass limit and convergence threshold (m).
_MAX_PASSES = 8
_CONVERGED = 0.0005


@dataclass(frozen=True)
class _Wrap:
    """One PathWrap: its object's frame, pose and segment function, and its 0-based range."""

    name: str
    active: bool
    frame: int
    pose: WrapPose
    first: int
    last: int
    wrap: Callable  # (a (K, 3), b (K, 3)) in the wrap frame -> (status, t1, t2, surface)


class WrappedPathResult(NamedTuple):
    """``WrappedPath.evaluate``'s result; shapes as its docstring says."""

    length: np.ndarray
    moment_arms: np.ndarray | None
    segments: np.ndarray
    passes: np.ndarray


def _norm(v):
    # sqrt(v . v), analytic under the complex step (np.linalg.norm takes abs()).
    return np.sqrt(np.sum(v * v, axis=-1))


class WrappedPath:
    """One muscle's path between fixed points with its PathWraps, as OpenSim computes it.

    Args:
        model: the ``pinocchio.Model`` of ``osim_pinocchio_model(osim)``.
        osim: the ``OsimModel`` the muscle is read from.
        muscle: the muscle's name, or an ``OsimMuscle`` of ``osim``.

    Raises ``ModelError`` naming the file, muscle and element when a point's
    or a wrap object's body has no frame in ``model``, a PathWrap names no
    wrap object of ``osim`` or its range is outside the muscle's points;
    ``ValueError`` for an unknown muscle name, ``TypeError`` for arguments of
    the wrong type (as ``StraightPath``).
    """

    def __init__(self, model: pin.Model, osim: OsimModel, muscle: str | OsimMuscle):
        self._straight = StraightPath(model, osim, muscle)
        self.muscle = self._straight.muscle
        self.model, self.data, self.path = model, model.createData(), osim.path
        where = f"{osim.path}: muscle {self.muscle.name!r}"
        n_points = len(self.muscle.path_points)
        objects = {w.name: w for w in osim.wrap_objects}
        several = len(self.muscle.path_wraps) > 1
        self._wraps = []
        for pw in self.muscle.path_wraps:
            obj = objects.get(pw.wrap_object)
            if obj is None:
                raise ModelError(f"{where}, PathWrap {pw.name!r}: wrap_object "
                                 f"{pw.wrap_object!r} is no wrap object of the model "
                                 f"(wrap objects: {sorted(objects)})")
            if not model.existFrame(obj.body):
                raise ModelError(f"{where}, PathWrap {pw.name!r}: wrap object {obj.name!r} is on "
                                 f"body {obj.body!r}, which has no frame in the Pinocchio model")
            first, last = pw.range
            if first > n_points or last > n_points or (0 < last < first):
                raise ModelError(f"{where}, PathWrap {pw.name!r}: range {list(pw.range)} is "
                                 f"outside the muscle's {n_points} path points")
            # An inactive wrap object keeps its place (the pass count, the order swap and
            # the cylinders' refinement count every PathWrap) but never wraps.
            self._wraps.append(_Wrap(
                name=obj.name, active=obj.active, frame=model.getFrameId(obj.body),
                pose=WrapPose.from_opensim(obj.translation, obj.xyz_body_rotation),
                first=0 if first < 1 else first - 1,
                last=n_points - 1 if last < 1 else last - 1,
                wrap=_segment_function(obj, pw.method, several),
            ))
        self._several = several
        self._frames = sorted({*self._straight._frames, *(w.frame for w in self._wraps)})

    # ------------------------------------------------------------ public
    def lengths(self, q) -> np.ndarray:
        """L(q) (...,) m of q (..., nq) rad."""
        return self.lengths_and_moment_arms(q, moment_arms=False)[0]

    def moment_arms(self, q) -> np.ndarray:
        """r(q) = -dL/dq (..., nq) m of q (..., nq) rad."""
        return self.lengths_and_moment_arms(q)[1]

    def lengths_and_moment_arms(self, q, moment_arms: bool = True):
        """(L (...,) m, r (..., nq) m or None) of q (..., nq) rad, one evaluation."""
        res = self.evaluate(q, moment_arms)
        return res.length, res.moment_arms

    def wrap_state(self, q):
        """(segments (..., n_wraps) int, passes (...,) int) at q (..., nq) rad (``evaluate``)."""
        res = self.evaluate(q, moment_arms=False)
        return res.segments, res.passes

    def evaluate(self, q, moment_arms: bool = True) -> WrappedPathResult:
        """L, r and the discrete choices at q (..., nq) rad, one evaluation.

        Returns ``WrappedPathResult``: ``length`` (...,) m, ``moment_arms``
        (..., nq) m (None unless asked), ``segments`` (..., n_wraps) int: for
        each PathWrap the 0-based index of the last fixed path point
        before its tangent points in the final path (-1: not in it), and
        ``passes`` (...,) int, the passes run. Where these change between
        neighbouring postures, L may step and r jumps (a wrap switch).
        """
        nq = self.model.nq
        q = as_array("q", q, (nq,))
        rows = q.reshape(-1, nq)
        n_wraps = len(self._wraps)
        length = np.empty(len(rows))
        arms = np.empty((len(rows), nq)) if moment_arms else None
        segs = np.empty((len(rows), n_wraps), dtype=int)
        passes = np.empty(len(rows), dtype=int)
        for n, row in enumerate(rows):
            length[n], r, segs[n], passes[n] = self._one(row, moment_arms)
            if moment_arms:
                arms[n] = r
        shape = q.shape[:-1]
        return WrappedPathResult(
            length.reshape(shape), arms.reshape(*shape, nq) if moment_arms else None,
            segs.reshape(*shape, n_wraps), passes.reshape(shape),
        )

    # ------------------------------------------------------------ one posture
    def _placements(self, q, moment_arms):
        """frame id -> (R (K, 3, 3), o (K, 3)): row 0 real, row 1 + j seeded along q_j."""
        model, data = self.model, self.data
        if moment_arms:
            pin.computeJointJacobians(model, data, q)
        else:
            pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        out = {}
        for f in self._frames:
            rot, org = data.oMf[f].rotation, data.oMf[f].translation
            if not moment_arms:
                out[f] = (rot[None], org[None])
                continue
            jac = pin.getFrameJacobian(model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            v, w = jac[:3].T, jac[3:].T  # (nq, 3)
            # d(R s)/dq_j = w_j x (R s): R seeded with i h [w_j]x R.
            skew = np.zeros((len(w), 3, 3))
            skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -w[:, 2], w[:, 1], -w[:, 0]
            skew -= skew.transpose(0, 2, 1)
            h = 1j * COMPLEX_STEP
            out[f] = (np.concatenate([rot[None], rot + h * skew @ rot]).astype(complex),
                      np.concatenate([org[None], org + h * v]).astype(complex))
        return out

    def _one(self, q: np.ndarray, moment_arms: bool):
        place = self._placements(q, moment_arms)
        st = self._straight
        points = [np.einsum("kij,j->ki", place[f][0], s) + place[f][1]
                  for f, s in zip(st._frames, st._locations, strict=True)]
        length, current, segments, passes = self._apply_wraps(place, points)
        if all(e[0] is None for e in current):
            total, r = st._one(q, moment_arms)
            return total, r, segments, passes
        if not np.isfinite(length.real[0]):
            raise ModelError(f"{self.path}: muscle {self.muscle.name!r}: OpenSim's wrap "
                             f"algorithm gives no finite length at q = {q.tolist()}")
        r = -np.imag(length[1:]) / COMPLEX_STEP if moment_arms else None
        if moment_arms and not np.all(np.isfinite(r)):
            # a zero-length straight piece (a point on a tangent point): no derivative
            raise ModelError(f"{self.path}: muscle {self.muscle.name!r}: the wrapped path has "
                             f"no finite moment arm at q = {q.tolist()}")
        return float(length.real[0]), r, segments, passes

    def _apply_wraps(self, place, points):
        """GeometryPath::applyWrapObjects on rows of (seeded) points: (L (K,), final path,
        segments (n_wraps,), passes)."""
        wraps, n_wraps = self._wraps, len(self._wraps)
        # entries: (wrap index or None, point index or 1 / 2 for T1 / T2, ground (K, 3),
        # surface length (K,) carried by T2)
        current = [(None, k, p, 0.0) for k, p in enumerate(points)]
        cached = {}

        def ground(e):  # the stale cache: a wrap point's first ground position in this state
            return e[2] if e[0] is None else cached.setdefault(e[:2], e[2])

        def total(path):
            out = 0.0
            for a, b in itertools.pairwise(path):
                same = a[0] is not None and a[0] == b[0]
                out = out + (b[3] if same else _norm(ground(b) - ground(a)))
            return out

        order, last, passes = list(range(n_wraps)), np.inf, 0
        length = total(current)
        for kk in range(_MAX_PASSES if self._several else min(1, n_wraps)):
            passes += 1
            result = [NO_WRAP] * n_wraps
            for i, w in enumerate(order):
                spec = wraps[w]
                rot, org = place[spec.frame]
                pr, pt = spec.pose.rotation, spec.pose.translation

                def to_wrap(g, rot=rot, org=org, pr=pr, pt=pt):
                    return (np.einsum("kji,kj->ki", rot, g - org) - pt) @ pr

                def to_ground(x, rot=rot, org=org, pr=pr, pt=pt):
                    return np.einsum("kij,kj->ki", rot, x @ pr.T + pt) + org

                current = [e for e in current if e[0] != w]
                if not spec.active:
                    continue  # GeometryPath: result NO_WRAP, no points
                fixed = [(j, e[1]) for j, e in enumerate(current) if e[0] is None]
                start = next(j for j, k in fixed if k == spec.first)
                end = next(j for j, k in fixed if k == spec.last)
                best, least = None, np.inf
                for j in range(start, end):
                    a, b = current[j], current[j + 1]
                    if a[0] is not None and a[0] == b[0]:
                        continue  # inside another wrap's surface path
                    status, t1, t2, surface = spec.wrap(to_wrap(a[2]), to_wrap(b[2]))
                    result[i] = int(status[0])
                    if result[i] == MANDATORY_WRAP:
                        best = (j + 1, t1, t2, surface)
                        break
                    if result[i] == WRAPPED:
                        ga, gb = ground(a), ground(b)
                        change = (_norm(ga - to_ground(t1)) + surface
                                  + _norm(gb - to_ground(t2)) - _norm(gb - ga))
                        if change.real[0] < least:
                            best, least = (j + 1, t1, t2, surface), change.real[0]
                if best is not None:
                    j, t1, t2, surface = best
                    current[j:j] = [(w, 1, to_ground(t1), 0.0), (w, 2, to_ground(t2), surface)]
            length = total(current)
            if abs(length.real[0] - last) < _CONVERGED:
                break
            last = length.real[0]
            if kk == 0 and n_wraps > 1 and result[0] == NO_WRAP and result[1] == INSIDE_RADIUS:
                order[:2] = [1, 0]
                current = [e for e in current if e[0] != 0]
        segments = np.full(n_wraps, -1, dtype=int)
        fixed = -1
        for e in current:
            if e[0] is None:
                fixed = e[1]
            elif e[1] == 1:
                segments[e[0]] = fixed
        return np.broadcast_to(length, (len(points[0]),)), current, segments, passes


def _segment_function(obj, method: str, several: bool):
    """(a, b) (K, 3) in the wrap frame -> (status (K,), t1, t2 (K, 3), surface (K,))."""
    if obj.type == "WrapCylinder":
        def wrap(a, b):
            return cylinder_wrap_cs(a, b, obj.radius, obj.length, obj.quadrant,
                                    adjust_tangents=several)
    else:
        def wrap(a, b):
            return ellipsoid_wrap_cs(a, b, obj.dimensions, obj.quadrant, method)
    return wrap


def muscle_path(model: pin.Model, osim: OsimModel, muscle: str | OsimMuscle):
    """``StraightPath`` for a muscle without active PathWraps, else ``WrappedPath``.

    Both have ``lengths(q)``, ``moment_arms(q)`` and ``lengths_and_moment_arms(q)``
    on q (..., nq) rad, giving (...,) and (..., nq) m.
    """
    straight = StraightPath(model, osim, muscle)
    active = {w.name for w in osim.wrap_objects if w.active}
    if any(pw.wrap_object in active or pw.wrap_object not in {w.name for w in osim.wrap_objects}
           for pw in straight.muscle.path_wraps):
        return WrappedPath(model, osim, straight.muscle)
    return straight
