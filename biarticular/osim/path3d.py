"""A muscle's length and moment arms along straight segments between its 3-D
path points (no wrapping), on the Pinocchio model of ``osim_pinocchio_model``.

Path point k is fixed on body b_k at ``location`` s_k (body frame); in ground

    p_k(q) = R_k(q) s_k + o_k(q),         (R_k, o_k) the placement of b_k's frame,
    L(q)   = sum_k |p_{k+1}(q) - p_k(q)|                      (m),
    dL/dq  = sum_k u_k^T (J_{k+1}(q) - J_k(q)),  u_k = (p_{k+1} - p_k) / |p_{k+1} - p_k|,
    r(q)   = -dL/dq                                            (m, per coordinate),

J_k (3, nq) the translation Jacobian of the point p_k in ground: for each
revolute joint i that moves b_k, column i is w_i x (p_k - c_i) (w_i the
joint's axis, c_i its origin, both in ground), taken from Pinocchio's joint
Jacobians (``LOCAL_WORLD_ALIGNED``: the joint origin's velocity v_i and w_i,
so J_k = v + w x (p_k - c)). r is OpenSim's moment arm (``computeMomentArm``):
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

import numpy as np
import pinocchio as pin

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
        model, data = self.model, self.data
        if moment_arms:
            pin.computeJointJacobians(model, data, q)  # also the forward kinematics
        else:
            pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        points = np.array([data.oMf[f].act(s)
                           for f, s in zip(self._frames, self._locations, strict=True)])
        jacobians = None
        if moment_arms:
            jacobians = []
            for j, p in zip(self._joints, points, strict=True):
                jac = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
                c = data.oMi[j].translation
                jacobians.append(jac[:3] + np.cross(jac[3:].T, p - c).T)
        total, dldq = 0.0, np.zeros(model.nq)
        for k, moving in enumerate(self._moving):
            d = points[k + 1] - points[k]
            seg = float(np.linalg.norm(d))
            if seg == 0.0:
                pts = self.muscle.path_points
                raise ModelError(
                    f"{self.path}: muscle {self.muscle.name!r}: points {pts[k].name!r} and "
                    f"{pts[k + 1].name!r} coincide at q = {q.tolist()}: zero-length segment"
                )
            total += seg
            if moving and moment_arms:
                dldq += (d / seg) @ (jacobians[k + 1] - jacobians[k])
        return total, -dldq


def path_lengths(model: pin.Model, osim: OsimModel, muscle, q) -> np.ndarray:
    """L(q) (...,) m of ``muscle`` (name or ``OsimMuscle``) at q (..., nq) rad."""
    return StraightPath(model, osim, muscle).lengths(q)


def path_moment_arms(model: pin.Model, osim: OsimModel, muscle, q) -> np.ndarray:
    """r(q) = -dL/dq (..., nq) m of ``muscle`` (name or ``OsimMuscle``) at q (..., nq) rad."""
    return StraightPath(model, osim, muscle).moment_arms(q)
