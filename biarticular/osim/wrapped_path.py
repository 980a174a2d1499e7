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
point is computed by ``StraightPath``'s kernel (the same numbers).

This module is the Python layer: it checks the input, asks Pinocchio for the
placements (and, for the moment arms, the Jacobians) of the frames the path
uses, and calls the compiled loop ``path_kernel.path_rows`` once for the
float row, which gives L and the discrete choices, and once for the nq
seeded complex rows (``path_kernel.seeded_rows``), which give r. A single
float64 posture of shape (nq,) skips the batch bookkeeping
(docs/wrapping3d.md, "Speed").

``WrappedPath(model, osim, muscle)``: ``lengths(q)`` (..., nq) -> (...,) m,
``moment_arms(q)`` -> (..., nq) m, ``lengths_and_moment_arms(q)`` both,
``evaluate(q)`` both with the discrete choices (``WrappedPathResult``),
``wrap_state(q)`` the choices alone. ``muscle_path`` returns a
``StraightPath`` for a muscle without active PathWraps, else a ``WrappedPath``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .._validation import as_array
from ..errors import ModelError
from ..wrap_ellipsoid import METHODS
from ..wrap_math import COMPLEX_STEP
from ..wrap_pose import WrapPose, parse_quadrant
from .path3d import StraightPath, is_one_posture, place_frames
from .path_kernel import path_rows_complex_entry, path_rows_entry, seeded_rows_entry
from .records import OsimModel, OsimMuscle


@dataclass(frozen=True)
class _Wrap:
    """One PathWrap: its object's frame, pose and parameters, and its 0-based range."""

    name: str
    active: bool
    frame: int
    pose: WrapPose
    first: int
    last: int
    kind: int  # 0 WrapCylinder, 1 WrapEllipsoid
    quadrant: tuple[int, int]  # (axis, sign), parse_quadrant's
    method: int  # an index of wrap_ellipsoid.METHODS
    parameters: tuple[float, float, float]  # (radius, length, 0) m, or the semi-axes m


class WrappedPathResult(NamedTuple):
    """``WrappedPath.evaluate``'s result; shapes as its docstring says."""

    length: np.ndarray
    moment_arms: np.ndarray | None
    segments: np.ndarray
    passes: np.ndarray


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
                **_wrap_parameters(obj, pw.method),
            ))
        self._frames = sorted({*self._straight.point_frames, *(w.frame for w in self._wraps)})
        self._arrays = self._kernel_arrays(several)
        # the placements and Jacobians of one posture, filled in place (frame slots)
        self._rot = np.zeros((1, len(self._frames), 3, 3))
        self._org = np.zeros((1, len(self._frames), 3))
        self._jac = np.zeros((len(self._frames), 6, model.nv))

    def _kernel_arrays(self, several: bool) -> tuple:
        """The muscle as ``path_kernel`` reads it (its module docstring), before ``segments``."""
        slot = {f: k for k, f in enumerate(self._frames)}
        w = self._wraps
        return (
            np.array([slot[f] for f in self._straight.point_frames], dtype=np.int64),
            np.ascontiguousarray(self._straight.point_locations, dtype=float),
            np.array([slot[x.frame] for x in w], dtype=np.int64),
            np.array([x.pose.rotation for x in w], dtype=float).reshape(len(w), 3, 3),
            np.array([x.pose.translation for x in w], dtype=float).reshape(len(w), 3),
            np.array([(x.kind, x.active, *x.quadrant, x.method, x.first, x.last) for x in w],
                     dtype=np.int64).reshape(len(w), 7),
            np.array([x.parameters for x in w], dtype=float).reshape(len(w), 3),
            bool(several),
        )

    # ------------------------------------------------------------ public
    def lengths(self, q) -> np.ndarray:
        """L(q) (...,) m of q (..., nq) rad."""
        return self.lengths_and_moment_arms(q, moment_arms=False)[0]

    def moment_arms(self, q) -> np.ndarray:
        """r(q) = -dL/dq (..., nq) m of q (..., nq) rad."""
        return self.lengths_and_moment_arms(q)[1]

    def lengths_and_moment_arms(self, q, moment_arms: bool = True):
        """(L (...,) m, r (..., nq) m or None) of q (..., nq) rad, one evaluation."""
        if is_one_posture(q, self.model.nq):
            # a control loop's call: no batch bookkeeping (same values as ``evaluate``)
            length, r, _, _ = self._one(q, moment_arms)
            return np.array(length), r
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
    def _one(self, q: np.ndarray, moment_arms: bool):
        """(L m, r (nq,) m or None, segments (n_wraps,), passes) at one posture q (nq,)."""
        model = self.model
        rot, org, jac = self._rot, self._org, self._jac
        place_frames(model, self.data, q, self._frames, rot[0], org[0], jac, moment_arms)
        segments = np.empty(len(self._wraps), dtype=np.int64)
        try:
            lengths, passes, wrapped = path_rows_entry.call(rot, org, self._arrays, segments)
        except ZeroDivisionError:
            # the kernels raise where the C++ divides by zero (numba's Python error model)
            lengths, passes, wrapped = np.array([np.nan]), 0, True
        if not wrapped:
            # no wrap point in the final path: StraightPath's kernel on the same numbers
            total, r = self._straight.length_from_frames(q, rot[0], org[0], jac, self._arrays[0],
                                            moment_arms)
            return total, r, segments, passes
        length = float(lengths[0])
        if not np.isfinite(length):
            raise ModelError(f"{self.path}: muscle {self.muscle.name!r}: OpenSim's wrap "
                             f"algorithm gives no finite length at q = {q.tolist()}")
        if not moment_arms:
            return length, None, segments, passes
        rc, oc = seeded_rows_entry.call(rot[0], org[0], jac)
        try:
            seeded = path_rows_complex_entry.call(rc, oc, self._arrays,
                                                  np.empty_like(segments))[0]
        except ZeroDivisionError:
            seeded = np.full(model.nq, np.nan + 1j * np.nan)
        r = -seeded.imag / COMPLEX_STEP
        if not np.all(np.isfinite(r)):
            # a zero-length straight piece (a point on a tangent point): no derivative
            raise ModelError(f"{self.path}: muscle {self.muscle.name!r}: the wrapped path has "
                             f"no finite moment arm at q = {q.tolist()}")
        return length, r, segments, passes


def _wrap_parameters(obj, method: str) -> dict:
    """A wrap object's kernel fields of ``_Wrap`` (kind, quadrant, method, parameters)."""
    quadrant = parse_quadrant(obj.quadrant)
    index = METHODS.index(method) if method in METHODS else 0
    if obj.type == "WrapCylinder":
        return dict(kind=0, quadrant=quadrant, method=index,
                    parameters=(float(obj.radius), float(obj.length), 0.0))
    return dict(kind=1, quadrant=quadrant, method=index,
                parameters=tuple(float(x) for x in obj.dimensions))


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
