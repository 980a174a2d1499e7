"""The six muscles of the paper: paths, lengths, moment arms, torque capacity.

A muscle is a path from an origin through optional via points to an insertion,
each point fixed in a body frame of the URDF arm (``arm.link_names``: torso,
upper arm, forearm), straight between points except where a segment wraps
around a cylinder at a joint (axis = joint axis; ``biarticular.wrapping``).
Points lie in the plane of motion, so all geometry is planar and exact.

Conventions (EQUATIONS.md §6, docs/architecture.md): muscles pull, tension
F >= 0; moment arms R(q) = -dL/dq, shape (..., 6, 2); joint torque
tau = R^T F; muscle velocity dL/dt = -R q'. A flexor has R > 0 on every joint
it crosses, an extensor R < 0.

Muscle files are TOML (``urdf/muscles_default.toml``, ``urdf/muscles_paper.toml``;
format in docs/muscles.md). ``load_muscles(arm, "default" | "paper" | path)``.
"""

from __future__ import annotations

import copy
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._jit import kernel
from ._validation import as_array, batch_shape
from .errors import ModelError
from .model import Arm, data_file
from .wrapping import DEGENERATE_LENGTH, TWO_PI, perp, sample_wrap, segment
from .zonotope import weakest_torque  # re-exported: part of this module's API

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on Python 3.10 only
    import tomli as tomllib

#: The paper's muscles 1..6, in order.
MUSCLE_NAMES: tuple[str, ...] = (
    "shoulder_flexor",
    "shoulder_extensor",
    "elbow_flexor",
    "elbow_extensor",
    "biarticular_flexor",
    "biarticular_extensor",
)

PRESETS: dict[str, str] = {"default": "muscles_default.toml", "paper": "muscles_paper.toml"}

#: Distance (m) a point may sit off the plane of motion.
PLANE_TOL = 1e-9

_SIDES = ("flexion", "extension")


@dataclass(frozen=True)
class PathPoint:
    """A path point fixed in a body: ``position`` (3,) in the body frame, m."""

    body: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class Wrap:
    """A cylinder at ``joint`` (axis = joint axis, centre on it) wrapping one segment.

    Attributes:
        segment: index of the segment (point ``segment`` -> ``segment + 1``).
        joint: joint name, e.g. "elbow".
        radius: cylinder radius (m).
        side: "flexion" keeps the path on the flexion side of the joint (the side
            the distal bone turns towards when the joint flexes): a moment arm
            of at least ``radius`` in flexion while wrapped; "extension" the
            other side.
    """

    segment: int
    joint: str
    radius: float
    side: str


@dataclass(frozen=True)
class MuscleSpec:
    """One muscle as read from a muscle file (SI units)."""

    name: str
    points: tuple[PathPoint, ...]
    wraps: tuple[Wrap, ...]
    f_max: float
    optimal_fiber_length: float
    tendon_slack_length: float
    max_contraction_velocity: float
    note: str = ""


@dataclass
class _Seg:
    a: int  # index into the muscle's points
    b: int
    wrap_joint: int | None = None  # 0 shoulder, 1 elbow
    radius: float = 0.0
    sense: float = 0.0


@dataclass
class _Muscle:
    bodies: np.ndarray  # (k,) body index 0, 1, 2
    local: np.ndarray  # (k, 2) in-plane coordinates at q = 0, minus the parent joint
    segs: list[_Seg]
    crosses: np.ndarray  # (2,) bool


# Columns of the segment tables of ``_one_posture`` (built in ``MuscleSet._flatten``).
_SI_BODY_A, _SI_BODY_B, _SI_JOINT, _SI_OWNER, _SI_FIXED = range(5)
_SR_AX, _SR_AY, _SR_BX, _SR_BY, _SR_RADIUS, _SR_SENSE, _SR_RHO, _SR_ALPHA, _SR_GAMMA = range(9)


@kernel
def _point_one(body, x, y, c1, s1, c2, s2, ex, ey, es):
    """Position (x, y) and its derivatives by q1 and q2 of one path point (6 floats)."""
    if body == 0:
        return x, y, 0.0, 0.0, 0.0, 0.0
    if body == 1:
        px, py = c1 * x - s1 * y, s1 * x + c1 * y
        return px, py, -py, px, 0.0, 0.0
    rx, ry = c2 * x - s2 * y, s2 * x + c2 * y
    px, py = ex + rx, ey + ry
    return px, py, -py, px, -es * ry, es * rx


@kernel
def _one_posture(
    q1: float,
    q2: float,
    elbow_sign: float,
    elbow0_x: float,
    elbow0_y: float,
    seg_int: np.ndarray,
    seg_real: np.ndarray,
    lengths: np.ndarray,
    grads: np.ndarray,
) -> None:
    """Lengths L (6,) m and dL/dq (6, 2) m/rad of the six muscles at one posture.

    The single-posture form of ``MuscleSet._evaluate`` (compiled; a control
    loop calls it every step, where numpy's per-call overhead would dominate):
    the point kinematics of ``MuscleSet._points``, then per segment the wrap
    of ``wrapping.wrap_geometry`` (L = |Q - P| straight, or the two tangents
    plus r theta wrapped) and the envelope-theorem gradient of
    ``wrapping.segment``, dL = u_Q . dQ - u_P . dP + (u_P - u_Q) . dC, summed
    per muscle in segment order. Work whose result is known is skipped: torso
    points (fixed, zero derivatives), the constants of a torso start point
    about the shoulder, the straight-line direction of a segment that wraps.

    Args:
        q1, q2: shoulder and elbow angles, rad (finite; not checked here).
        elbow_sign: +1 / -1, the elbow axis relative to the shoulder's.
        elbow0_x, elbow0_y: in-plane elbow position at q = 0, m.
        seg_int: (S, 5) int64 per segment (columns ``_SI_*``): body of the
            start and end point (0 torso, 1 upper arm, 2 forearm), wrap joint
            (-1 straight, 0 shoulder, 1 elbow), owning muscle 0..5, and 1 when
            the start point's constants about the shoulder are precomputed.
        seg_real: (S, 9) per segment (columns ``_SR_*``): start and end point
            at q = 0 in-plane (forearm points minus the elbow), m; wrap radius,
            m, and sense (+1 / -1); the precomputed distance (m), angle and
            tangent angle (rad) of the start point about the shoulder.
        lengths: (6,) output, overwritten. grads: (6, 2) output, overwritten.
    """
    es = elbow_sign
    c1, s1 = math.cos(q1), math.sin(q1)
    th2 = q1 + es * q2
    c2, s2 = math.cos(th2), math.sin(th2)
    ex, ey = c1 * elbow0_x - s1 * elbow0_y, s1 * elbow0_x + c1 * elbow0_y
    lengths[:] = 0.0
    grads[:] = 0.0
    for k in range(seg_int.shape[0]):
        joint, owner = seg_int[k, _SI_JOINT], seg_int[k, _SI_OWNER]
        r, sense = seg_real[k, _SR_RADIUS], seg_real[k, _SR_SENSE]
        ax, ay, a1x, a1y, a2x, a2y = _point_one(
            seg_int[k, _SI_BODY_A], seg_real[k, _SR_AX], seg_real[k, _SR_AY],
            c1, s1, c2, s2, ex, ey, es,
        )
        bx, by, b1x, b1y, b2x, b2y = _point_one(
            seg_int[k, _SI_BODY_B], seg_real[k, _SR_BX], seg_real[k, _SR_BY],
            c1, s1, c2, s2, ex, ey, es,
        )
        wrapped = False
        c1x = c1y = 0.0
        L = upx = upy = uqx = uqy = 0.0
        if joint >= 0:
            cx = cy = 0.0
            if joint == 1:
                cx, cy, c1x, c1y = ex, ey, -ey, ex
            if seg_int[k, _SI_FIXED]:
                rp, al_p = seg_real[k, _SR_RHO], seg_real[k, _SR_ALPHA]
                gp = seg_real[k, _SR_GAMMA]
            else:
                px, py = ax - cx, ay - cy
                rp = math.hypot(px, py)
                al_p, gp = math.atan2(py, px), math.acos(min(1.0, r / rp))
            qx, qy = bx - cx, by - cy
            rq = math.hypot(qx, qy)
            al_q = math.atan2(qy, qx)
            sweep = (sense * (al_q - al_p)) % TWO_PI
            gq = math.acos(min(1.0, r / rq))
            arc = sweep - gp - gq
            if arc > 0.0:
                wrapped = True
                bp, bq = al_p + sense * gp, al_q - sense * gq
                tp, tq = math.sqrt(rp * rp - r * r), math.sqrt(rq * rq - r * r)
                L = tp + tq + r * arc
                upx, upy = (cx + r * math.cos(bp) - ax) / tp, (cy + r * math.sin(bp) - ay) / tp
                uqx, uqy = (bx - cx - r * math.cos(bq)) / tq, (by - cy - r * math.sin(bq)) / tq
        if not wrapped:
            dx, dy = bx - ax, by - ay
            L = math.hypot(dx, dy)
            if L > DEGENERATE_LENGTH:
                upx, upy = uqx, uqy = dx / L, dy / L
            else:
                upx = upy = uqx = uqy = 0.0
        lengths[owner] += L
        grads[owner, 0] += (
            uqx * b1x + uqy * b1y - upx * a1x - upy * a1y
            + (upx - uqx) * c1x + (upy - uqy) * c1y
        )
        grads[owner, 1] += uqx * b2x + uqy * b2y - upx * a2x - upy * a2y


@kernel
def _moment_arms_posture(
    q1: float,
    q2: float,
    elbow_sign: float,
    elbow0_x: float,
    elbow0_y: float,
    seg_int: np.ndarray,
    seg_real: np.ndarray,
) -> np.ndarray:
    """Moment arms R = -dL/dq (6, 2), m, at one posture: ``_one_posture`` negated.

    A kernel of its own so that the negation and the allocations happen in
    compiled code (from Python each costs about as much as the geometry).
    """
    lengths, R = np.empty(6), np.empty((6, 2))
    _one_posture(q1, q2, elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real, lengths, R)
    for i in range(6):
        R[i, 0], R[i, 1] = -R[i, 0], -R[i, 1]
    return R


class MuscleSet:
    """Six muscles on an arm: lengths, velocities, moment arms, torque.

    Attributes:
        arm: the ``Arm`` the points are attached to.
        names: the six muscle names, the paper's order 1..6.
        specs: the ``MuscleSpec`` of each muscle, as read.
        f_max: (6,) maximum isometric force, N (0 for a disabled muscle).
        optimal_fiber_length: (6,) m.
        tendon_slack_length: (6,) m.
        max_contraction_velocity: (6,) m/s (shortening speed at zero force).
        crosses: (6, 2) bool: does muscle i cross joint j.
        roles: (6,) +1 flexor, -1 extensor (from the name).
        source: the muscle file.
    """

    def __init__(self, arm: Arm, specs: tuple[MuscleSpec, ...], source: Path | str) -> None:
        self.arm = arm
        self.specs = specs
        self.source = Path(source)
        self.names = tuple(s.name for s in specs)
        self.f_max = np.array([s.f_max for s in specs], dtype=float)
        self.optimal_fiber_length = np.array([s.optimal_fiber_length for s in specs])
        self.tendon_slack_length = np.array([s.tendon_slack_length for s in specs])
        self.max_contraction_velocity = np.array([s.max_contraction_velocity for s in specs])
        self.roles = np.array([1.0 if n.endswith("_flexor") else -1.0 for n in self.names])
        self._elbow_sign = float(arm.params.elbow_sign)
        self._elbow0 = _plane_position(arm, arm.model.getJointId(arm.joint_names[1]))
        self._muscles = [_compile(arm, spec, self.source, self._elbow0) for spec in specs]
        self.crosses = np.array([m.crosses for m in self._muscles])
        self._flatten()

    def __repr__(self) -> str:
        return f"MuscleSet({self.source.name}, f_max={np.round(self.f_max, 1).tolist()})"

    # ------------------------------------------------------------------ kinematics
    def _body_frames(self, q: np.ndarray):
        """Rotation (cos, sin) of each body and the elbow position, batched."""
        q1, q2 = q[..., 0], q[..., 1]
        th2 = q1 + self._elbow_sign * q2
        c1, s1 = np.cos(q1), np.sin(q1)
        elbow = np.stack([c1 * self._elbow0[0] - s1 * self._elbow0[1],
                          s1 * self._elbow0[0] + c1 * self._elbow0[1]], axis=-1)
        return (c1, s1), (np.cos(th2), np.sin(th2)), elbow

    def _points(self, m: _Muscle, frames) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """In-plane positions (..., 2) and derivatives (..., 2, 2) of a muscle's points."""
        (c1, s1), (c2, s2), elbow = frames
        shape = c1.shape
        pts, ders = [], []
        for body, (x, y) in zip(m.bodies, m.local, strict=True):
            d = np.zeros((*shape, 2, 2))
            if body == 0:
                P = np.broadcast_to(np.array([x, y]), (*shape, 2)).copy()
            elif body == 1:
                P = np.stack([c1 * x - s1 * y, s1 * x + c1 * y], axis=-1)
                d[..., :, 0] = perp(P)
            else:
                P = elbow + np.stack([c2 * x - s2 * y, s2 * x + c2 * y], axis=-1)
                d[..., :, 0] = perp(P)
                d[..., :, 1] = self._elbow_sign * perp(P - elbow)
            pts.append(P)
            ders.append(d)
        return pts, ders

    def _centre(self, joint: int, frames):
        (c1, _), _, elbow = frames
        dC = np.zeros((*c1.shape, 2, 2))
        if joint == 0:
            return np.zeros((*c1.shape, 2)), dC
        dC[..., :, 0] = perp(elbow)
        return elbow, dC

    def _flatten(self) -> None:
        """All points and segments of the six muscles in flat arrays.

        One pass of array operations then evaluates every segment at once
        (about 40 numpy calls per evaluation instead of 40 per segment).
        """
        bodies, local, ia, ib, joint, radius, sense, owner = [], [], [], [], [], [], [], []
        for i, m in enumerate(self._muscles):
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
        self._k_body = np.array(bodies)
        self._k_local = np.array(local, dtype=float)
        self._s_a, self._s_b = np.array(ia), np.array(ib)
        self._s_joint = np.array(joint)
        self._s_active = self._s_joint >= 0
        self._s_radius = np.array(radius, dtype=float)
        self._s_sense = np.array(sense, dtype=float)
        self._incidence = (np.array(owner)[None, :] == np.arange(6)[:, None]).astype(float)
        # Segments are stored muscle by muscle: the first segment of each muscle,
        # for summing a muscle's segments with np.add.reduceat.
        self._s_first = np.searchsorted(np.array(owner), np.arange(len(self._muscles)))
        # The compiled single-posture kernel's tables (``_one_posture``): each
        # segment with its two end points inline (so one row is all it reads),
        # and for a shoulder wrap whose start point is on the torso the
        # distance, angle and tangent angle of that point about the (fixed)
        # shoulder, constants computed once here with the kernel's operations.
        seg_int = np.zeros((len(ia), 5), dtype=np.int64)
        seg_real = np.zeros((len(ia), 9))
        for k, (a, b, j, r, sn, i) in enumerate(
            zip(ia, ib, joint, radius, sense, owner, strict=True)
        ):
            (ax, ay), (bx, by) = local[a], local[b]
            seg_int[k, [_SI_BODY_A, _SI_BODY_B, _SI_JOINT, _SI_OWNER]] = bodies[a], bodies[b], j, i
            seg_real[k, [_SR_AX, _SR_AY, _SR_BX, _SR_BY]] = ax, ay, bx, by
            seg_real[k, [_SR_RADIUS, _SR_SENSE]] = r, sn
            if j == 0 and bodies[a] == 0:
                px, py = float(ax) - 0.0, float(ay) - 0.0
                rp = math.hypot(px, py)
                seg_int[k, _SI_FIXED] = 1
                seg_real[k, [_SR_RHO, _SR_ALPHA, _SR_GAMMA]] = (
                    rp, math.atan2(py, px), math.acos(min(1.0, float(r) / rp))
                )
        self._kernel_tables = (
            float(self._elbow_sign), float(self._elbow0[0]), float(self._elbow0[1]),
            seg_int, seg_real,
        )

    def _evaluate_one(self, q1: float, q2: float) -> tuple[np.ndarray, np.ndarray]:
        """``_evaluate`` for one posture: lengths (6,) m and dL/dq (6, 2) m/rad.

        The compiled kernel ``_one_posture`` (same formulas as the batched
        path, the reference the tests compare it with), into fresh arrays.
        """
        lengths, grads = np.empty(6), np.empty((6, 2))
        _one_posture(q1, q2, *self._kernel_tables, lengths, grads)
        return lengths, grads

    def _evaluate(self, q: np.ndarray, *, sweeps: bool = False):
        """Lengths (..., 6), dL/dq (..., 6, 2) and, optionally, wrap sweeps (..., S)."""
        if q.shape == (2,) and not sweeps:
            return self._evaluate_one(float(q[0]), float(q[1]))
        (c1, s1), (c2, s2), elbow = self._body_frames(q)
        one, zero = np.ones_like(c1), np.zeros_like(c1)
        cos_b = np.stack([one, c1, c2], axis=-1)[..., self._k_body]  # (..., K)
        sin_b = np.stack([zero, s1, s2], axis=-1)[..., self._k_body]
        x, y = self._k_local[:, 0], self._k_local[:, 1]
        on_forearm = (self._k_body == 2)[:, None]
        moving = (self._k_body >= 1)[:, None]
        base = np.where(on_forearm, elbow[..., None, :], 0.0)  # (..., K, 2)
        P = base + np.stack([cos_b * x - sin_b * y, sin_b * x + cos_b * y], axis=-1)
        dP = np.zeros((*P.shape, 2))
        dP[..., 0] = np.where(moving, perp(P), 0.0)
        dP[..., 1] = np.where(on_forearm, self._elbow_sign * perp(P - base), 0.0)
        at_elbow = (self._s_joint == 1)[:, None]
        C = np.where(at_elbow, elbow[..., None, :], 0.0)  # (..., S, 2)
        dC = np.zeros((*C.shape, 2))
        dC[..., 0] = np.where(at_elbow, perp(elbow)[..., None, :], 0.0)
        L, g, sw = segment(
            P[..., self._s_a, :], P[..., self._s_b, :], C,
            dP[..., self._s_a, :, :], dP[..., self._s_b, :, :], dC,
            self._s_radius, self._s_sense, self._s_active,
        )
        lengths = L @ self._incidence.T
        # Each muscle's segments summed in order (as _evaluate_one does): the
        # incidence-matrix einsum does the same sums ~7x slower.
        grads = np.add.reduceat(g, self._s_first, axis=-2)
        if sweeps:
            return lengths, grads, sw[..., self._s_active]
        return lengths, grads

    def lengths(self, q) -> np.ndarray:
        """Muscle-tendon path lengths L(q), (..., 6) in m, for postures q (..., 2) rad."""
        q = as_array("q", q, (2,))
        return self._evaluate(q)[0]

    def moment_arms(self, q) -> np.ndarray:
        """Moment arms R(q) = -dL/dq, (..., 6, 2) in m, computed analytically.

        Row i is muscle i, column j joint j; wrapping included (see
        ``biarticular.wrapping`` for the derivative of a wrapped segment).
        """
        q = as_array("q", q, (2,))
        return -self._evaluate(q)[1]

    def _moment_arms_one(self, q: np.ndarray) -> np.ndarray:
        """``moment_arms`` of one finite (2,) float posture without the input checks.

        For a loop that already holds a valid state (the simulation calls this
        once or twice per control step); the public method validates.
        """
        return _moment_arms_posture(q[0], q[1], *self._kernel_tables)

    def velocities(self, q, v) -> np.ndarray:
        """Lengthening speeds dL/dt = -R(q) v, (..., 6) in m/s (eq. 22 with R = -J_m).

        Args:
            q: (..., 2) joint angles, rad. v: (..., 2) joint velocities, rad/s.
        """
        q = as_array("q", q, (2,))
        v = as_array("v", v, (2,))
        batch_shape(q, v, names=("q", "v"))
        return -np.einsum("...mj,...j->...m", self.moment_arms(q), v)

    def torque(self, q, F) -> np.ndarray:
        """Joint torque tau = R(q)^T F, (..., 2) in N m, of tensions F (..., 6) in N."""
        q = as_array("q", q, (2,))
        F = as_array("F", F, (6,))
        batch_shape(q, F, names=("q", "F"))
        return np.einsum("...mj,...m->...j", self.moment_arms(q), F)

    def path_points(self, q) -> list[np.ndarray]:
        """World points of each muscle's path at one posture q (2,), for drawing.

        Returns:
            a list of six (k, 3) arrays (m, world frame): origin first,
            insertion last, via points in between and each wrapped arc sampled
            every 3 deg (tangent points included).
        """
        q = as_array("q", q, (2,))
        if q.shape != (2,):
            raise ValueError(f"q must be a single posture of shape (2,), got shape {q.shape}")
        frames = self._body_frames(q)
        out = []
        for m in self._muscles:
            pts, _ = self._points(m, frames)
            chain = [pts[0][None, :]]
            for s in m.segs:
                if s.wrap_joint is None:
                    chain.append(pts[s.b][None, :])
                else:
                    C, _ = self._centre(s.wrap_joint, frames)
                    chain.append(sample_wrap(pts[s.a], pts[s.b], C, s.radius, s.sense)[1:])
            out.append(self.arm.from_plane(np.vstack(chain)))
        return out

    # ------------------------------------------------------------------ variants
    def with_disabled(self, *names: str) -> MuscleSet:
        """A copy in which the named muscles have F_max = 0 (a muscle failure).

        Raises:
            ValueError: an unknown name (the message lists the valid ones).
        """
        unknown = [n for n in names if n not in self.names]
        if unknown:
            raise ValueError(
                f"unknown muscle name(s) {unknown}; valid names: {', '.join(self.names)}"
            )
        new = copy.copy(self)
        new.f_max = self.f_max.copy()
        for n in names:
            new.f_max[self.names.index(n)] = 0.0
        return new

    # ------------------------------------------------------------------ checks
    def check(
        self,
        n: int = 61,
        *,
        min_torque: float = 20.0,
        q_min=None,
        q_max=None,
        rank_tol: float = 1e-6,
        role_tol: float = 0.0,
    ) -> MuscleCheck:
        """Check the set over an n x n grid of the joint range.

        The grid is ``linspace(q_min, q_max, n)`` per joint, plus 0 when 0 lies
        in the range (the paper's start posture). Defaults: the arm's limits
        (shoulder -20..100 deg, elbow 0..170 deg).

        Args:
            n: grid points per joint (>= 2).
            min_torque: the weakest torque the set must produce in every
                direction of the torque plane, N m (issue 3: 20).
            rank_tol: smallest singular value of R (m) counted as full rank.
            role_tol: a flexor needs R > role_tol (m) on each joint it crosses,
                an extensor R < -role_tol.
        """
        if int(n) < 2:
            raise ValueError(f"n must be at least 2, got {n}")
        lo = self.arm.q_min if q_min is None else as_array("q_min", q_min, (2,))
        hi = self.arm.q_max if q_max is None else as_array("q_max", q_max, (2,))
        if np.any(hi <= lo):
            raise ValueError(f"q_max {hi} must exceed q_min {lo} on both joints")
        axes = []
        for j in range(2):
            g = np.linspace(lo[j], hi[j], int(n))
            if lo[j] <= 0.0 <= hi[j]:
                g = np.unique(np.append(g, 0.0))
            axes.append(g)
        Q = np.stack(np.meshgrid(axes[0], axes[1], indexing="ij"), axis=-1)
        _, grads, sweeps = self._evaluate(Q, sweeps=True)
        R = -grads
        sigma_min = np.linalg.svd(R, compute_uv=False)[..., -1]
        weakest = weakest_torque(R, self.f_max)
        sign = self.roles[:, None] * R
        role_bad = self.crosses & (sign <= role_tol)
        clearance = np.full(Q.shape[:-1], np.inf)
        if sweeps.shape[-1]:
            clearance = np.minimum(sweeps, 2 * math.pi - sweeps).min(axis=-1)
        return MuscleCheck(
            names=self.names,
            q1=axes[0],
            q2=axes[1],
            moment_arms=R,
            sigma_min=sigma_min,
            weakest=weakest,
            role_violation=role_bad,
            crosses=self.crosses.copy(),
            wrap_clearance=clearance,
            min_torque=float(min_torque),
            rank_tol=float(rank_tol),
            source=str(self.source),
        )


@dataclass
class MuscleCheck:
    """Result of ``MuscleSet.check`` over a grid of postures.

    Attributes:
        names: muscle names. q1, q2: (n1,), (n2,) grid axes, rad.
        moment_arms: (n1, n2, 6, 2) R on the grid, m.
        sigma_min: (n1, n2) smallest singular value of R, m (0: rank lost).
        weakest: (n1, n2) weakest producible torque over all directions, N m.
        role_violation: (n1, n2, 6, 2) a flexor with R <= 0 (extensor R >= 0)
            on a joint it crosses.
        crosses: (6, 2) which joints each muscle crosses.
        wrap_clearance: (n1, n2) smallest angular distance (rad) of any wrap
            sweep from 0 / 2 pi, where a wrapped path would jump round the
            joint; inf when the set has no wraps.
        min_torque: the required weakest torque, N m. rank_tol: m.
    """

    names: tuple[str, ...]
    q1: np.ndarray
    q2: np.ndarray
    moment_arms: np.ndarray
    sigma_min: np.ndarray
    weakest: np.ndarray
    role_violation: np.ndarray
    crosses: np.ndarray
    wrap_clearance: np.ndarray
    min_torque: float
    rank_tol: float
    source: str = ""
    _postures: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._postures = np.stack(np.meshgrid(self.q1, self.q2, indexing="ij"), axis=-1)

    @property
    def singular(self) -> np.ndarray:
        """(n1, n2) bool: R has rank < 2."""
        return self.sigma_min <= self.rank_tol

    @property
    def not_spanning(self) -> np.ndarray:
        """(n1, n2) bool: some torque direction needs a pushing muscle."""
        return self.weakest <= 0.0

    @property
    def too_weak(self) -> np.ndarray:
        """(n1, n2) bool: the weakest torque is below ``min_torque``."""
        return self.weakest < self.min_torque

    def postures(self, mask: np.ndarray) -> np.ndarray:
        """The grid postures (k, 2), rad, where ``mask`` (n1, n2) is True."""
        return self._postures[np.asarray(mask, dtype=bool)]

    def role_changes(self) -> list[tuple[str, int, int]]:
        """(muscle, joint index, number of grid postures) for each role violation."""
        counts = self.role_violation.sum(axis=(0, 1))
        return [
            (self.names[i], j, int(counts[i, j]))
            for i in range(len(self.names))
            for j in range(2)
            if counts[i, j] > 0
        ]

    @property
    def ok(self) -> bool:
        """Full rank, positive span, fixed roles and min_torque everywhere."""
        return not (
            self.singular.any()
            or self.not_spanning.any()
            or self.role_violation.any()
            or self.too_weak.any()
        )

    def table(self) -> str:
        """A plain-text summary: one line per requirement, then per-muscle moment arms."""
        n = self.sigma_min.size
        deg = math.degrees

        def where(mask) -> str:
            pts = self.postures(mask)
            if len(pts) == 0:
                return "-"
            head = ", ".join(f"({deg(a):.0f}, {deg(b):.0f})" for a, b in pts[:4])
            return head + (f", ... ({len(pts)} postures)" if len(pts) > 4 else "")

        k = np.unravel_index(np.argmin(self.weakest), self.weakest.shape)
        w_at = f"({deg(self.q1[k[0]]):.1f}, {deg(self.q2[k[1]]):.1f}) deg"
        elbow_range = f"{deg(self.q2[0]):.0f}..{deg(self.q2[-1]):.0f}"
        lines = [
            f"muscle check of {Path(self.source).name or 'muscle set'}: "
            f"{len(self.q1)} x {len(self.q2)} grid, shoulder "
            f"{deg(self.q1[0]):.0f}..{deg(self.q1[-1]):.0f} deg, elbow {elbow_range} deg",
            f"{'requirement':<44}{'failing':>9}  where (shoulder, elbow) deg",
            f"{f'full column rank (sigma_min > {self.rank_tol:.0e} m)':<44}"
            f"{int(self.singular.sum()):>5}/{n:<4} {where(self.singular)}",
            f"{'positive span of the torque plane':<44}"
            f"{int(self.not_spanning.sum()):>5}/{n:<4} {where(self.not_spanning)}",
            f"{f'weakest torque >= {self.min_torque:.1f} N m':<44}"
            f"{int(self.too_weak.sum()):>5}/{n:<4} {where(self.too_weak)}",
            f"{'roles kept (flexor R > 0, extensor R < 0)':<44}"
            f"{int(self.role_violation.any(axis=(-1, -2)).sum()):>5}/{n:<4} "
            f"{where(self.role_violation.any(axis=(-1, -2)))}",
            f"weakest torque: min {self.weakest.min():.2f} N m at {w_at}, "
            f"max {self.weakest.max():.2f} N m; sigma_min min {self.sigma_min.min():.3g} m; "
            f"wrap clearance min {deg(float(self.wrap_clearance.min())):.1f} deg",
            "",
            f"{'muscle':<22}{'R shoulder (cm) min..max':>26}{'R elbow (cm) min..max':>24}"
            "  role changes",
        ]
        for i, name in enumerate(self.names):
            cells = []
            for j in range(2):
                if self.crosses[i, j]:
                    r = self.moment_arms[..., i, j] * 100
                    cells.append(f"{r.min():+7.2f} .. {r.max():+6.2f}")
                else:
                    cells.append("not crossed")
            bad = [
                f"{('shoulder', 'elbow')[j]} at {int(self.role_violation[..., i, j].sum())}"
                for j in range(2)
                if self.role_violation[..., i, j].any()
            ]
            lines.append(f"{name:<22}{cells[0]:>26}{cells[1]:>24}  {', '.join(bad) or '-'}")
        lines.append(f"verdict: {'OK' if self.ok else 'FAILS'}")
        return "\n".join(lines)


# ---------------------------------------------------------------------- loading
def load_muscles(arm: Arm, preset: str | Path = "default") -> MuscleSet:
    """Load the six muscles onto ``arm``.

    Args:
        arm: from ``biarticular.load_arm``.
        preset: "default" (off-bone points with wrapping; docs/muscles.md),
            "paper" (the paper's eq. 19 geometry, a_ij = 0.1 m) or the path of
            a muscle TOML file.

    Raises:
        ModelError: naming the file, the muscle and the field at fault.
        ValueError: an unknown preset name.
    """
    if isinstance(preset, str) and preset in PRESETS:
        path = data_file(PRESETS[preset])
    elif isinstance(preset, Path) or (isinstance(preset, str) and preset.endswith(".toml")):
        path = Path(preset)
    else:
        raise ValueError(
            f"preset must be one of {', '.join(map(repr, PRESETS))} or a path to a .toml "
            f"muscle file, got {preset!r}"
        )
    specs = read_muscle_file(path, arm)
    return MuscleSet(arm, specs, path)


def read_muscle_file(path: Path, arm: Arm) -> tuple[MuscleSpec, ...]:
    """Parse and validate a muscle TOML file; specs in the paper's order."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such muscle file")
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ModelError(f"{path}: not valid TOML: {exc}") from exc
    table = doc.get("muscle")
    if not isinstance(table, list) or not all(isinstance(t, dict) for t in table):
        raise ModelError(f"{path}: needs a list of [[muscle]] tables")
    found: dict[str, MuscleSpec] = {}
    for k, entry in enumerate(table):
        name = entry.get("name")
        if not isinstance(name, str):
            raise ModelError(
                f"{path}: [[muscle]] number {k + 1}: field 'name' missing or not a string"
            )
        if name not in MUSCLE_NAMES:
            raise ModelError(
                f"{path}: muscle {name!r}: field 'name' is not one of {', '.join(MUSCLE_NAMES)}"
            )
        if name in found:
            raise ModelError(f"{path}: muscle {name!r}: defined twice")
        found[name] = _parse_muscle(path, name, entry, arm)
    missing = [n for n in MUSCLE_NAMES if n not in found]
    if missing:
        raise ModelError(f"{path}: missing muscle(s) {', '.join(missing)}")
    return tuple(found[n] for n in MUSCLE_NAMES)


def _number(path, name, entry, key, *, positive=False, nonneg=False) -> float:
    where = f"{path}: muscle {name!r}: field {key!r}"
    if key not in entry:
        raise ModelError(f"{where} missing")
    v = entry[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ModelError(f"{where} must be a finite number, got {v!r}")
    if positive and v <= 0:
        raise ModelError(f"{where} must be > 0, got {v!r}")
    if nonneg and v < 0:
        raise ModelError(f"{where} must be >= 0, got {v!r}")
    return float(v)


def _parse_muscle(path: Path, name: str, entry: dict, arm: Arm) -> MuscleSpec:
    known = {
        "name", "f_max", "optimal_fiber_length", "tendon_slack_length",
        "max_contraction_velocity", "points", "wraps", "note",
    }
    extra = sorted(set(entry) - known)
    if extra:
        raise ModelError(f"{path}: muscle {name!r}: unknown field(s) {', '.join(extra)}")
    f_max = _number(path, name, entry, "f_max", nonneg=True)
    l_opt = _number(path, name, entry, "optimal_fiber_length", positive=True)
    l_slack = _number(path, name, entry, "tendon_slack_length", nonneg=True)
    v_max = _number(path, name, entry, "max_contraction_velocity", positive=True)
    raw_points = entry.get("points")
    if not isinstance(raw_points, list) or len(raw_points) < 2:
        raise ModelError(
            f"{path}: muscle {name!r}: field 'points' needs a list of at least 2 points"
        )
    points = []
    for k, p in enumerate(raw_points):
        where = f"{path}: muscle {name!r}: field 'points' [{k}]"
        if not isinstance(p, dict) or "body" not in p or "position" not in p:
            raise ModelError(f"{where} must be a table {{ body = ..., position = [x, y, z] }}")
        if p["body"] not in arm.link_names:
            raise ModelError(
                f"{where}: body {p['body']!r} is not a link of the arm "
                f"({', '.join(arm.link_names)})"
            )
        pos = p["position"]
        if (
            not isinstance(pos, list)
            or len(pos) != 3
            or not all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in pos)
            or not all(math.isfinite(c) for c in pos)
        ):
            raise ModelError(f"{where}: position must be 3 finite numbers (m), got {pos!r}")
        points.append(PathPoint(p["body"], (float(pos[0]), float(pos[1]), float(pos[2]))))
    wraps = []
    raw_wraps = entry.get("wraps", [])
    if not isinstance(raw_wraps, list):
        raise ModelError(f"{path}: muscle {name!r}: field 'wraps' must be a list of tables")
    for k, w in enumerate(raw_wraps):
        where = f"{path}: muscle {name!r}: field 'wraps' [{k}]"
        if not isinstance(w, dict) or set(w) != {"segment", "joint", "radius", "side"}:
            raise ModelError(f"{where} must be a table with exactly segment, joint, radius, side")
        seg = w["segment"]
        if isinstance(seg, bool) or not isinstance(seg, int) or not 0 <= seg < len(points) - 1:
            raise ModelError(
                f"{where}: segment must be an integer in 0..{len(points) - 2}, got {seg!r}"
            )
        if w["joint"] not in arm.joint_names:
            raise ModelError(
                f"{where}: joint {w['joint']!r} is not one of {', '.join(arm.joint_names)}"
            )
        r = w["radius"]
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r) or r <= 0:
            raise ModelError(f"{where}: radius must be a number > 0 (m), got {r!r}")
        if w["side"] not in _SIDES:
            raise ModelError(f"{where}: side must be 'flexion' or 'extension', got {w['side']!r}")
        if any(o.segment == seg for o in wraps):
            raise ModelError(f"{where}: segment {seg} already has a wrap")
        wraps.append(Wrap(seg, w["joint"], float(r), w["side"]))
    note = entry.get("note", "")
    return MuscleSpec(name, tuple(points), tuple(wraps), f_max, l_opt, l_slack, v_max, str(note))


def _plane_position(arm: Arm, joint_id: int) -> np.ndarray:
    """In-plane position (2,) of a joint at q = 0, m."""
    import pinocchio as pin

    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, np.zeros(arm.model.nq))
    return arm.to_plane(np.asarray(data.oMi[joint_id].translation))


def _compile(arm: Arm, spec: MuscleSpec, path: Path, elbow0: np.ndarray) -> _Muscle:
    """Body-frame points -> in-plane coordinates at q = 0 relative to the moving joint."""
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
    bodies_arr = np.array(bodies)
    segs = [_Seg(k, k + 1) for k in range(len(bodies) - 1)]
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
        axis_sign = 1.0 if j == 0 else float(arm.params.elbow_sign)
        proximal_first = 1.0 if a == j else -1.0
        flex_sense = -axis_sign * proximal_first
        seg = segs[w.segment]
        seg.wrap_joint, seg.radius = j, w.radius
        seg.sense = flex_sense if w.side == "flexion" else -flex_sense
    crosses = np.array(
        [
            bodies_arr.min() == 0 and bodies_arr.max() >= 1,
            bodies_arr.min() <= 1 and bodies_arr.max() == 2,
        ]
    )
    return _Muscle(bodies_arr, np.array(local), segs, crosses)
