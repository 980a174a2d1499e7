"""A muscle's length and moment arms along straight segments between its 3-D
path points (no wrapping), on the Pinocchio model of ``osim_pinocchio_model``.

Path point k is fixed on body b_k at ``location`` s_k (body frame); in ground

    p_k(q) = R_k(q) s_k + o_k(q),         (R_k, o_k) the placement of b_k's frame,
    L(q)   = sum_k |p_{k+1}(q) - p_k(q)|                      (m),
    dL/dq  = sum_k u_k^T (J_{k+1}(q) - J_k(q)),  u_k = (p_{k+1} - p_k) / |p_{k+1} - p_k|,
    r(q)   = -dL/dq                                            (m, per coordinate),

J_k (3, nq) the translation Jacobian of the point p_k in ground,
J_k = v_k + w_k x (R_k s_k), from Pinocchio's Jacobian of b_k's frame
(``LOCAL_WORLD_ALIGNED``: the frame origin's velocity v_k and the angular
velocity w_k, per coordinate). The sums run in a compiled kernel
(``straight_path``) on the frames' placements and Jacobians, the Python layer
only asks Pinocchio for them. r is OpenSim's moment arm (``computeMomentArm``):
a muscle shortening as q_i grows has r_i > 0, and its tension F gives the
joint torque r F. Two consecutive points on the same body make a segment of
constant length: it adds |s_{k+1} - s_k| to L and nothing to dL/dq.

``StraightPath(model, osim, muscle)`` holds one muscle's points (``muscle`` a
name or an ``OsimMuscle``); ``lengths(q)`` (..., nq) -> (...,) m,
``moment_arms(q)`` -> (..., nq) m, ``lengths_and_moment_arms(q)`` both.
``path_lengths`` and ``path_moment_arms`` are the one-call forms.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pinocchio as pin
from numba import boolean, float64, int64, types

from .._jit import EntryPoint, kernel
from .._validation import as_array
from ..errors import ModelError
from .records import OsimModel, OsimMuscle


class StraightPath:
    """One muscle's path of straight segments between fixed points.

    Args:
        model: the ``pinocchio.Model`` of ``osim_pinocchio_model(osim)`` (its
            frames named after the OpenSim bodies).
        osim: the ``OsimModel`` the muscle is read from.
        muscle: the muscle's name, or an ``OsimMuscle`` of ``osim``.

    Raises ``ModelError`` naming the file, muscle and point when a point's
    body has no frame in ``model``; ``ValueError`` for an unknown muscle name,
    ``TypeError`` for arguments of the wrong type.
    """

    def __init__(self, model: pin.Model, osim: OsimModel, muscle: str | OsimMuscle):
        if not isinstance(model, pin.Model):
            raise TypeError(f"model must be a pinocchio.Model, got {type(model).__name__}")
        if not isinstance(osim, OsimModel):
            raise TypeError(f"osim must be an OsimModel, got {type(osim).__name__}")
        if isinstance(muscle, str):
            muscle = osim.muscle(muscle)
        elif not isinstance(muscle, OsimMuscle):
            raise TypeError(f"muscle must be a name or an OsimMuscle, got {type(muscle).__name__}")
        self.muscle = muscle
        self.model = model
        self.data = model.createData()
        self.path = osim.path
        frames, joints = [], []
        for p in self.muscle.path_points:
            if not model.existFrame(p.body):
                raise ModelError(f"{osim.path}: muscle {self.muscle.name!r}, point {p.name!r}: "
                                 f"body {p.body!r} has no frame in the Pinocchio model")
            fid = model.getFrameId(p.body)
            frames.append(fid)
            joints.append(model.frames[fid].parentJoint)
        self._frames = frames
        self._joints = joints
        self._locations = np.array([p.location for p in self.muscle.path_points], dtype=float)
        # a segment between two points on one body has a constant length
        self._moving = [a != b for a, b in itertools.pairwise(frames)]
        # the kernel's inputs: each point's frame slot, placements and Jacobians per slot
        self._slot_frames = sorted(set(frames))
        slot = {f: k for k, f in enumerate(self._slot_frames)}
        self._point_slot = np.array([slot[f] for f in frames], dtype=np.int64)
        self._moving_array = np.array(self._moving, dtype=np.bool_)
        n = len(self._slot_frames)
        self._rot, self._org = np.zeros((n, 3, 3)), np.zeros((n, 3))
        self._jac = np.zeros((n, 6, model.nv))

    # ------------------------------------------------------------ public
    def lengths(self, q) -> np.ndarray:
        """L(q) (...,) m of q (..., nq) rad."""
        return self.lengths_and_moment_arms(q, moment_arms=False)[0]

    def moment_arms(self, q) -> np.ndarray:
        """r(q) = -dL/dq (..., nq) m of q (..., nq) rad."""
        return self.lengths_and_moment_arms(q)[1]

    def lengths_and_moment_arms(self, q, moment_arms: bool = True):
        """(L (...,) m, r (..., nq) m or None) of q (..., nq) rad, one evaluation."""
        nq = self.model.nq
        if is_one_posture(q, nq):
            # a control loop's call: no batch bookkeeping (the same values)
            length, r = self._one(q, moment_arms)
            return np.array(length), r
        q = as_array("q", q, (nq,))
        rows = q.reshape(-1, nq)
        length = np.empty(len(rows))
        arms = np.empty((len(rows), nq)) if moment_arms else None
        for n, row in enumerate(rows):
            length[n], r = self._one(row, moment_arms)
            if moment_arms:
                arms[n] = r
        shape = q.shape[:-1]
        return length.reshape(shape), (arms.reshape(*shape, nq) if moment_arms else None)

    # ------------------------------------------------------------ one posture
    def _one(self, q: np.ndarray, moment_arms: bool):
        rot, org, jac = self._rot, self._org, self._jac
        place_frames(self.model, self.data, q, self._slot_frames, rot, org, jac, moment_arms)
        return self.length_from_frames(q, rot, org, jac, self._point_slot, moment_arms)

    @property
    def point_frames(self) -> list[int]:
        """The Pinocchio frame id of each path point, in path order."""
        return list(self._frames)

    @property
    def point_locations(self) -> np.ndarray:
        """(P, 3) m: each path point in its body's frame (read-only)."""
        view = self._locations.view()
        view.flags.writeable = False
        return view

    def length_from_frames(self, q, rot, org, jac, point_slot, moment_arms: bool):
        """(L m, r (nq,) m or None) of the frame placements ``rot`` (F, 3, 3), ``org``
        (F, 3) m and Jacobians ``jac`` (F, 6, nv) of F frames (``place_frames``),
        ``point_slot`` (P,) int64 the frame of each point among them: the path's own
        frames, or those of a ``WrappedPath`` at a posture where nothing wraps (the
        declared entry it shares this path's kernel through). q (nq,) rad names the
        posture in the error of a zero-length segment."""
        arms = np.zeros(self.model.nq)
        total, zero = straight_entry.call(rot, org, jac, point_slot, self._locations,
                                          self._moving_array, moment_arms, arms)
        if zero >= 0:
            pts = self.muscle.path_points
            raise ModelError(
                f"{self.path}: muscle {self.muscle.name!r}: points {pts[zero].name!r} and "
                f"{pts[zero + 1].name!r} coincide at q = {q.tolist()}: zero-length segment"
            )
        return total, (arms if moment_arms else None)


def place_frames(model: pin.Model, data: pin.Data, q: np.ndarray, frames, rot: np.ndarray,
                 org: np.ndarray, jac: np.ndarray, moment_arms: bool) -> None:
    """Pinocchio's placements of ``frames`` (F frame ids) at q (nq,) rad into ``rot``
    (F, 3, 3) and ``org`` (F, 3) m, and with ``moment_arms`` their Jacobians
    (LOCAL_WORLD_ALIGNED) into ``jac`` (F, 6, nv): what a path's kernels read."""
    if moment_arms:
        pin.computeJointJacobians(model, data, q)  # also the forward kinematics
    else:
        pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k, f in enumerate(frames):
        placement = data.oMf[f]
        rot[k], org[k] = placement.rotation, placement.translation
        if moment_arms:
            jac[k] = pin.getFrameJacobian(model, data, f, world)


def is_one_posture(q, nq: int) -> bool:
    """Whether q is one finite posture, a float64 ndarray (nq,): ``as_array`` would
    return it unchanged, so the batch bookkeeping can be skipped."""
    # q . q is finite only if every entry is (a huge q overflows: the batch path then)
    return (type(q) is np.ndarray and q.dtype == np.float64 and q.shape == (nq,)
            and math.isfinite(q @ q))


@kernel
def straight_path(rot, org, jac, point_slot, locations, moving, moment_arms, arms):
    """(L m, index of a zero-length segment or -1) of a path of straight segments.

    ``rot`` (F, 3, 3), ``org`` (F, 3) m, ``jac`` (F, 6, nv) the placements and
    Jacobians (LOCAL_WORLD_ALIGNED) of the F frames; ``point_slot`` (P,) each
    point's frame, ``locations`` (P, 3) m in it; ``moving`` (P - 1,) whether a
    segment joins two frames. With ``moment_arms``, ``arms`` (nq,) receives
    r = -dL/dq (m). Stops at the first zero-length segment.
    """
    n_pts, nv = locations.shape[0], jac.shape[2]
    pts = np.empty((n_pts, 3))
    jp = np.zeros((n_pts, 3, nv))
    for k in range(n_pts):
        f = point_slot[k]
        rs = np.empty(3)
        for i in range(3):
            rs[i] = rot[f, i, 0] * locations[k, 0] + rot[f, i, 1] * locations[k, 1] \
                + rot[f, i, 2] * locations[k, 2]
            pts[k, i] = rs[i] + org[f, i]
        if moment_arms:
            for j in range(nv):  # v_j + w_j x (R s)
                w0, w1, w2 = jac[f, 3, j], jac[f, 4, j], jac[f, 5, j]
                jp[k, 0, j] = jac[f, 0, j] + (w1 * rs[2] - w2 * rs[1])
                jp[k, 1, j] = jac[f, 1, j] + (w2 * rs[0] - w0 * rs[2])
                jp[k, 2, j] = jac[f, 2, j] + (w0 * rs[1] - w1 * rs[0])
    total = 0.0
    for j in range(arms.shape[0]):
        arms[j] = 0.0
    for k in range(n_pts - 1):
        d0, d1, d2 = pts[k + 1, 0] - pts[k, 0], pts[k + 1, 1] - pts[k, 1], pts[k + 1, 2] - pts[k, 2]
        seg = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if seg == 0.0:
            return total, k
        total += seg
        if moving[k] and moment_arms:
            u0, u1, u2 = d0 / seg, d1 / seg, d2 / seg
            for j in range(arms.shape[0]):
                arms[j] -= (u0 * (jp[k + 1, 0, j] - jp[k, 0, j])
                        + u1 * (jp[k + 1, 1, j] - jp[k, 1, j])
                        + u2 * (jp[k + 1, 2, j] - jp[k, 2, j]))
    return total, -1


# The types ``length_from_frames`` calls the kernel with (``EntryPoint``: no per-call typing): the
# placements and Jacobians any layout (WrappedPath passes views), its own arrays C.
straight_entry = EntryPoint(straight_path, types.Tuple((float64, int64))(
    types.Array(float64, 3, "A"), types.Array(float64, 2, "A"), types.Array(float64, 3, "A"),
    types.Array(int64, 1, "C"), types.Array(float64, 2, "C"), types.Array(boolean, 1, "C"),
    boolean, types.Array(float64, 1, "C")))


def path_lengths(model: pin.Model, osim: OsimModel, muscle, q) -> np.ndarray:
    """L(q) (...,) m of ``muscle`` (name or ``OsimMuscle``) at q (..., nq) rad."""
    return StraightPath(model, osim, muscle).lengths(q)


def path_moment_arms(model: pin.Model, osim: OsimModel, muscle, q) -> np.ndarray:
    """r(q) = -dL/dq (..., nq) m of ``muscle`` (name or ``OsimMuscle``) at q (..., nq) rad."""
    return StraightPath(model, osim, muscle).moment_arms(q)
