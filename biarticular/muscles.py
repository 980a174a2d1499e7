"""The six muscles of the paper on an arm: lengths, moment arms, velocities, torque.

A muscle is a path from an origin through optional via points to an insertion,
each point fixed in a body frame of the URDF arm (``arm.link_names``: torso,
upper arm, forearm), straight between points except where a segment wraps
around a cylinder at a joint (axis = joint axis; ``biarticular.wrapping``).
Points lie in the plane of motion, so all geometry is planar and exact.

Conventions (docs/muscles.md, "Sign convention"; docs/architecture.md): muscles
pull, tension F >= 0; moment arms R(q) = -dL/dq, shape (..., 6, 2); joint
torque tau = R^T F; muscle velocity dL/dt = -R q'. A flexor has R > 0 on every
joint it crosses, an extensor R < 0.

Muscle files are TOML (``urdf/muscles_default.toml``, ``urdf/muscles_paper.toml``;
format in docs/muscles.md). ``load_muscles(arm, "default" | "paper" | path)``.

The concepts behind ``MuscleSet`` live in their own modules, their public
names re-exported here: the file format (``muscle_file``: ``MuscleSpec``,
``read_muscle_file``, ``MUSCLE_NAMES``, ...), the compiled paths
(``muscle_path``), the compiled single-posture kernel (``muscle_kernel``) and
the range check (``muscle_check``: ``MuscleCheck``).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numba
import numpy as np

from . import muscle_kernel as mk
from ._validation import as_array, batch_shape
from .hill import PASSIVE_FORMS
from .model import Arm
from .muscle_check import (
    FiberCheck,
    MuscleCheck,
    assess_fibers,
    assess_postures,
    posture_grid,
    refuse_degenerate_paths,
)
from .muscle_file import (
    MUSCLE_NAMES,
    PRESETS,
    MuscleSpec,
    PathPoint,
    Wrap,
    muscle_file_path,
    read_muscle_file,
)
from .muscle_kernel import one_posture_geometry, one_posture_moment_arms, segment_tables
from .muscle_path import PLANE_TOL, MusclePath, compile_path, flatten_paths, plane_position
from .trajectory import BendStretch
from .wrapping import perp, sample_wrap, segment
from .zonotope import weakest_torque

# The fast path's test of one posture: an ndarray of exactly this type and dtype, 1-D
# (the kernel tests the length); ``is`` on the dtype also refuses non-native byte order.
_ND, _F64 = np.ndarray, np.dtype(np.float64)
_empty = np.empty


def _rows(x: np.ndarray, shape: tuple) -> np.ndarray:
    """Checked vectors ``x`` (..., k) broadcast to ``shape + (k,)``, as C-contiguous (N, k)."""
    k = x.shape[-1]
    if x.shape[:-1] != shape:
        x = np.broadcast_to(x, shape + (k,))
    return np.ascontiguousarray(x).reshape(-1, k)


def _run_rows(serial, parallel, q: np.ndarray, *args) -> None:
    """A batch kernel on postures q (N, 2) and ``args``: ``parallel`` (on numba's
    threads, four blocks a thread) from ``muscle_kernel.ROWS_PARALLEL_MIN`` postures
    on, where it pays for starting; ``serial`` below."""
    if q.shape[0] < mk.ROWS_PARALLEL_MIN:
        serial(q, *args)
    else:
        parallel(q, *args, 4 * numba.get_num_threads())


def _geometry_rows(tables: tuple, m: int, q: np.ndarray, lengths: bool, moment_arms: bool):
    """L (..., m) and R (..., m, 2) of checked postures q (..., 2) of m muscles, in one
    compiled loop (``muscle_kernel.geometry_rows`` on ``MuscleSet.kernel_tables``);
    an output not asked for is None."""
    shape = q.shape[:-1]
    n = int(np.prod(shape)) if shape else 1
    L = np.empty((n if lengths else 0, m))
    R = np.empty((n if moment_arms else 0, m, 2))
    _run_rows(mk.geometry_rows, mk.geometry_rows_parallel, _rows(q, shape), tables, L, R)
    return (L.reshape(shape + (m,)) if lengths else None,
            R.reshape(shape + (m, 2)) if moment_arms else None)

__all__ = [
    "MUSCLE_NAMES",
    "PLANE_TOL",
    "PRESETS",
    "FiberCheck",
    "MuscleCheck",
    "MuscleSet",
    "MuscleSpec",
    "PathPoint",
    "Wrap",
    "load_muscles",
    "read_muscle_file",
    "weakest_torque",
]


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
        pennation_angle: (6,) rad, at the optimal fibre length (the file's
            optional ``pennation``, 0 by default); read by ``biarticular.hill``.
        passive_form: the Hill passive curve, "degroote2016" (published) or
            "opensim" (``hill.passive_force_length``).
        activation_time_constant, deactivation_time_constant: (6,) s, the
            activation dynamics' tau_act and tau_deact (the file's optional
            fields; 15 ms and 60 ms by default).
        crosses: (6, 2) bool: does muscle i cross joint j.
        roles: (6,) +1 flexor, -1 extensor (from the name).
        source: the muscle file.
    """

    def __init__(
        self,
        arm: Arm,
        specs: tuple[MuscleSpec, ...],
        source: Path | str,
        *,
        passive_form: str = "degroote2016",
    ) -> None:
        if passive_form not in PASSIVE_FORMS:
            raise ValueError(f"passive_form must be one of {', '.join(map(repr, PASSIVE_FORMS))}"
                             f", got {passive_form!r}")
        self.passive_form = passive_form
        self.arm = arm
        self.specs = specs
        self.source = Path(source)
        self.names = tuple(s.name for s in specs)
        self.f_max = np.array([s.f_max for s in specs], dtype=float)
        self.optimal_fiber_length = np.array([s.optimal_fiber_length for s in specs])
        self.tendon_slack_length = np.array([s.tendon_slack_length for s in specs])
        self.max_contraction_velocity = np.array([s.max_contraction_velocity for s in specs])
        self.pennation_angle = np.array([s.pennation for s in specs], dtype=float)
        self.activation_time_constant = np.array(
            [s.activation_time_constant for s in specs], dtype=float)
        self.deactivation_time_constant = np.array(
            [s.deactivation_time_constant for s in specs], dtype=float)
        self.roles = np.array([1.0 if n.endswith("_flexor") else -1.0 for n in self.names])
        self._elbow_sign = float(arm.params.elbow_sign)
        self._elbow0 = plane_position(arm, arm.model.getJointId(arm.joint_names[1]))
        self._muscles = [compile_path(arm, spec, self.source, self._elbow0) for spec in specs]
        self.crosses = np.array([m.crosses for m in self._muscles])
        self._flatten()
        refuse_degenerate_paths(
            lambda q: self._lengths_and_gradients(q), self._muscles, names=self.names,
            link_names=arm.link_names, tendon_slack_length=self.tendon_slack_length,
            q_min=arm.q_min, q_max=arm.q_max, source=str(self.source),
        )  # fmt: skip

    def __repr__(self) -> str:
        return f"MuscleSet({self.source.name}, f_max={np.round(self.f_max, 1).tolist()})"

    @property
    def kernel_tables(self) -> tuple:
        """The compiled single-posture geometry's tables, for kernels that evaluate it.

        ``(elbow_sign, elbow0_x, elbow0_y, seg_int, seg_real)``: the arguments
        of ``muscle_kernel.one_posture_geometry`` after (q1, q2), as
        ``moment_arms_unchecked`` passes them (read-only: floats and two
        arrays the kernels do not modify). The static optimization's fused
        kernel evaluates lengths and moment arms with them inside its own
        compiled call (docs/architecture.md, "Fast paths").
        """
        return self._kernel_tables

    # ------------------------------------------------------------------ kinematics
    def _body_frames(self, q: np.ndarray):
        """Rotation (cos, sin) of each body and the elbow position, batched."""
        q1, q2 = q[..., 0], q[..., 1]
        th2 = q1 + self._elbow_sign * q2
        c1, s1 = np.cos(q1), np.sin(q1)
        elbow = np.stack([c1 * self._elbow0[0] - s1 * self._elbow0[1],
                          s1 * self._elbow0[0] + c1 * self._elbow0[1]], axis=-1)
        return (c1, s1), (np.cos(th2), np.sin(th2)), elbow

    def _points(self, m: MusclePath, frames) -> tuple[list[np.ndarray], list[np.ndarray]]:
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
        """The flat point and segment arrays of the batched path and the kernel's tables."""
        flat = flatten_paths(self._muscles)
        self._k_body, self._k_local = flat.point_body, flat.point_local
        self._s_a, self._s_b = flat.seg_a, flat.seg_b
        self._s_joint = flat.seg_joint
        self._s_active = self._s_joint >= 0
        self._s_radius, self._s_sense = flat.seg_radius, flat.seg_sense
        owner = flat.seg_owner
        self._incidence = (owner[None, :] == np.arange(6)[:, None]).astype(float)
        # Segments are stored muscle by muscle: the first segment of each muscle,
        # for summing a muscle's segments with np.add.reduceat.
        self._s_first = np.searchsorted(owner, np.arange(len(self._muscles)))
        self._kernel_tables = segment_tables(flat, self._elbow_sign, self._elbow0)
        # the single-posture outputs' shapes, (M,) and (M, 2)
        self._m, self._m2 = len(self._muscles), (len(self._muscles), 2)

    # ------------------------------------------------------------------ geometry
    def _evaluate_one(self, q1: float, q2: float) -> tuple[np.ndarray, np.ndarray]:
        """``_lengths_and_gradients`` for one posture: L (6,) m and dL/dq (6, 2) m/rad.

        The compiled kernel ``muscle_kernel.one_posture_geometry`` (same
        formulas as the batched path, the reference the tests compare it
        with), into fresh arrays.
        """
        m = len(self._muscles)
        lengths, grads = np.empty(m), np.empty((m, 2))
        one_posture_geometry(q1, q2, *self._kernel_tables, lengths, grads)
        return lengths, grads

    def _lengths_and_gradients(self, q: np.ndarray, *, sweeps: bool = False):
        """Lengths L (..., 6) m, dL/dq (..., 6, 2) m/rad and, optionally, wrap sweeps (..., W).

        ``q`` (..., 2) rad, already checked. Without sweeps, the compiled loop
        over postures ``muscle_kernel.geometry_rows``; with them, one numpy pass
        over all segments (``wrapping.segment``), which also gives the sweeps
        (rad, one per wrap) that ``check`` reports.
        """
        if not sweeps:
            lengths, R = _geometry_rows(self._kernel_tables, len(self._muscles), q, True, True)
            return lengths, np.negative(R, out=R)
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
        if type(q) is _ND and q.dtype is _F64 and q.ndim == 1:
            out = _empty(self._m)
            if mk.lengths_entry.call(q, self._kernel_tables, out):
                return out
        q = as_array("q", q, (2,))
        return _geometry_rows(self._kernel_tables, len(self._muscles), q, True, False)[0]

    def moment_arms(self, q) -> np.ndarray:
        """Moment arms R(q) = -dL/dq, (..., 6, 2) in m, computed analytically.

        Row i is muscle i, column j joint j; wrapping included (see
        ``biarticular.wrapping`` for the derivative of a wrapped segment).
        One posture (a float64 array of shape (2,)) goes straight into the
        compiled kernel; a batch into its compiled loop over postures
        (docs/muscles.md, "Speed").
        """
        if type(q) is _ND and q.dtype is _F64 and q.ndim == 1:
            out = _empty(self._m2)
            if mk.moment_arms_entry.call(q, self._kernel_tables, out):
                return out
        q = as_array("q", q, (2,))
        return _geometry_rows(self._kernel_tables, len(self._muscles), q, False, True)[1]

    def lengths_and_moment_arms(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Lengths L(q) (..., 6) in m and moment arms R(q) = -dL/dq (..., 6, 2) in m.

        One evaluation for both: the same values as ``lengths(q)`` and
        ``moment_arms(q)``, for a caller that needs the two (e.g. muscle
        velocities dL/dt = -R q' next to the lengths, for the Hill model).

        Args:
            q: (..., 2) joint angles, rad.
        """
        if type(q) is _ND and q.dtype is _F64 and q.ndim == 1:
            L, R = _empty(self._m), _empty(self._m2)
            if mk.lengths_and_moment_arms_entry.call(q, self._kernel_tables, L, R):
                return L, R
        q = as_array("q", q, (2,))
        return _geometry_rows(self._kernel_tables, len(self._muscles), q, True, True)

    def moment_arms_unchecked(self, q: np.ndarray) -> np.ndarray:
        """Moment arms R(q) = -dL/dq (6, 2) in m at one posture, without input checks.

        The control loop's path (one call per control step on a state it
        already holds): straight into the compiled kernel
        ``muscle_kernel.one_posture_moment_arms``, the same values as
        ``moment_arms(q)``, in a fresh array.

        Args:
            q: (2,) shoulder and elbow angle, rad: a C-contiguous float64
                array with finite entries, which is not checked. Nothing
                else is caught: entries after the second are ignored, a NaN
                gives NaN moment arms, a (2, 2) array a numba typing error,
                integers a fresh compilation. Use ``moment_arms`` for input
                not already checked.
        """
        return one_posture_moment_arms(q[0], q[1], *self._kernel_tables)

    def velocities(self, q, v) -> np.ndarray:
        """Lengthening speeds dL/dt = -R(q) v, (..., 6) in m/s (eq. 23 with R = -J_m).

        Args:
            q: (..., 2) joint angles, rad. v: (..., 2) joint velocities, rad/s.
        """
        if type(q) is type(v) is _ND and q.dtype is v.dtype is _F64 and q.ndim == v.ndim == 1:
            out = _empty(self._m)
            if mk.velocities_entry.call(q, v, self._kernel_tables, out):
                return out
        q = as_array("q", q, (2,))
        v = as_array("v", v, (2,))
        shape = batch_shape(q, v, names=("q", "v"))
        out = np.empty((int(np.prod(shape)) if shape else 1, len(self._muscles)))
        _run_rows(mk.velocities_rows, mk.velocities_rows_parallel, _rows(q, shape),
                  _rows(v, shape), self._kernel_tables, out)
        return out.reshape(shape + out.shape[1:])

    def torque(self, q, F) -> np.ndarray:
        """Joint torque tau = R(q)^T F, (..., 2) in N m, of tensions F (..., 6) in N."""
        m = len(self._muscles)
        # F's length is tested here: the kernel sizes its scratch by it
        if (type(q) is type(F) is _ND and q.dtype is F.dtype is _F64 and q.ndim == 1
                and F.shape == (m,)):
            out = _empty(2)
            if mk.torque_entry.call(q, F, self._kernel_tables, out):
                return out
        q = as_array("q", q, (2,))
        F = as_array("F", F, (m,))
        shape = batch_shape(q, F, names=("q", "F"))
        out = np.empty((int(np.prod(shape)) if shape else 1, 2))
        _run_rows(mk.torque_rows, mk.torque_rows_parallel, _rows(q, shape), _rows(F, shape),
                  self._kernel_tables, out)
        return out.reshape(shape + (2,))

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
        unknown = [n for n in names if not isinstance(n, str) or n not in self.names]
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
        motion=None,
        motion_samples: int = 1001,
        fiber_window: tuple[float, float] = (0.5, 1.5),
        range_fiber_window: tuple[float, float] = (0.2, 1.8),
        max_passive: float = 0.1,
        min_isometric_torque: float = 20.0,
    ) -> MuscleCheck:
        """Check the set over an n x n grid of the joint range and along a motion.

        The grid is ``linspace(q_min, q_max, n)`` per joint, plus 0 when 0 lies
        in the range (the paper's start posture). Defaults: the arm's limits
        (shoulder -20..100 deg, elbow 0..170 deg). The geometry (rank, span,
        roles, weakest torque with 0 <= F <= F_max) is checked on the grid; the
        fibre targets (``MuscleCheck.fibers``, a ``FiberCheck``; rigid tendon,
        fibre l~ = l_M / l_opt with the pennation of ``hill.fiber_state``) are
        the fibre's range along the motion and over the grid, the peak passive
        force along the motion and the isometric weakest torque along it, of
        {R^T F : 0 <= F <= F_max f_L(l~) cos(alpha)}.

        Args:
            n: grid points per joint (>= 2).
            min_torque: the weakest torque the set must produce in every
                direction of the torque plane, N m.
            rank_tol: smallest singular value of R (m) counted as full rank.
            role_tol: a flexor needs R > role_tol (m) on each joint it crosses,
                an extensor R < -role_tol.
            q_min, q_max: (2,) the grid's range, rad (None: the arm's limits).
            motion: the motion of the fibre targets: a trajectory with
                ``position(t)`` (rad) and ``period`` (s), sampled at
                ``motion_samples`` times over one period, or an array (k, 2) of
                postures, rad. None: the paper's bend-stretch motion
                ``BendStretch()`` (both joints 0 -> 90 deg -> 0).
            motion_samples: samples of one period of a trajectory (>= 2).
            fiber_window: (lo, hi) allowed l~ along the motion.
            range_fiber_window: (lo, hi) allowed l~ over the grid.
            max_passive: the largest passive force along the motion, F_max.
            min_isometric_torque: the required isometric weakest torque along
                the motion, N m.

        Returns:
            the ``MuscleCheck`` of ``muscle_check.assess_postures``, its
            ``fibers`` from ``muscle_check.assess_fibers``.

        Raises:
            ValueError: n < 2, a bad q_min / q_max, or q_max <= q_min; a motion
                that is neither a trajectory nor a finite (k, 2) array; a bad
                window, max_passive or min_isometric_torque.
        """
        q1, q2 = posture_grid(
            n,
            self.arm.q_min if q_min is None else q_min,
            self.arm.q_max if q_max is None else q_max,
        )
        Q = np.stack(np.meshgrid(q1, q2, indexing="ij"), axis=-1)
        grid_lengths, grads, sweeps = self._lengths_and_gradients(Q, sweeps=True)
        postures = self._motion_postures(motion, motion_samples)
        motion_lengths, motion_grads = self._lengths_and_gradients(postures)
        fibers = assess_fibers(
            postures, motion_lengths, -motion_grads, grid_lengths, self,
            motion_window=fiber_window, range_window=range_fiber_window,
            max_passive=max_passive, min_torque=min_isometric_torque,
        )
        return assess_postures(
            q1, q2, -grads, sweeps,
            names=self.names, f_max=self.f_max, roles=self.roles, crosses=self.crosses,
            min_torque=min_torque, rank_tol=rank_tol, role_tol=role_tol, source=str(self.source),
            fibers=fibers,
        )

    @staticmethod
    def _motion_postures(motion, samples: int) -> np.ndarray:
        """(k, 2) postures, rad, of ``check``'s motion (a trajectory or an array)."""
        if motion is None:
            motion = BendStretch()
        if hasattr(motion, "position") and hasattr(motion, "period"):
            if int(samples) < 2:
                raise ValueError(f"motion_samples must be at least 2, got {samples}")
            t = np.linspace(0.0, float(motion.period), int(samples))
            postures = np.asarray(motion.position(t), dtype=float)
        else:
            postures = as_array("motion", motion, (2,))
        if postures.ndim != 2 or postures.shape[0] < 1:
            raise ValueError(
                "motion must be a trajectory (position(t), period) or postures of shape "
                f"(k, 2), got shape {postures.shape}"
            )
        return postures


def load_muscles(
    arm: Arm, preset: str | Path = "default", *, passive_form: str = "degroote2016"
) -> MuscleSet:
    """Load the six muscles onto ``arm``.

    Args:
        arm: from ``biarticular.load_arm``.
        preset: "default" (off-bone points with wrapping; docs/muscles.md),
            "paper" (the paper's eq. 19 geometry, a_ij = 0.1 m) or the path of
            a muscle TOML file.
        passive_form: the Hill passive curve of the set, "degroote2016" (the
            published eq. S3) or "opensim" (OpenSim's DeGrooteFregly2016Muscle,
            for a model that must agree with an exported one; docs/hill.md).

    Raises:
        ModelError: naming the file, the muscle and the field at fault.
        ValueError: an unknown preset name or passive form.
        TypeError: ``arm`` is not an ``Arm``.
    """
    if not isinstance(arm, Arm):
        raise TypeError(f"arm must be an Arm (biarticular.load_arm()), got {arm!r}")
    path = muscle_file_path(preset)
    specs = read_muscle_file(path, arm)
    return MuscleSet(arm, specs, path, passive_form=passive_form)
