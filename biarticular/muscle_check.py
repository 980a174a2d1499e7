"""The range check of a muscle set: rank, positive span, roles and weakest torque.

Over a grid of postures of the joint range, from the moment arms R (6, 2) and
the wrap sweeps there (docs/muscles.md, "The check: rank, positive span,
roles, weakest torque"):

* rank: the smallest singular value sigma_min of R, singular where
  sigma_min <= rank_tol;
* positive span and strength: the weakest torque, the distance from 0 to the
  boundary of the zonotope {R^T F : 0 <= F <= F_max} (``zonotope.weakest_torque``),
  0 where some torque direction would need a pushing muscle;
* roles: a flexor needs R > role_tol, an extensor R < -role_tol, on each
  joint it crosses;
* wrap clearance: the smallest distance of any wrap sweep from 0 / 2 pi,
  where a wrapped path would jump round the joint.

and, from the Hill model's rigid-tendon fibre (``hill.fiber_state``:
l_M cos(alpha) = L - l_s, l_M sin(alpha) = l_opt sin(alpha0)), the fibre
targets (docs/muscles.md, "Fibre targets"; ``assess_fibers``, a
``FiberCheck``):

* the normalised fibre length l~ = l_M / l_opt along a motion and over the
  grid, each within its window;
* the passive force along the tendon, f_PE(l~) cos(alpha) in units of F_max,
  along the motion;
* the isometric weakest torque along the motion: the weakest torque of the
  zonotope {R^T F : 0 <= F <= F_max f_L(l~) cos(alpha)}
  (``hill.isometric_capacity``).

``MuscleSet.check`` evaluates the geometry on ``posture_grid`` and along the
motion and hands it to ``assess_postures`` and ``assess_fibers``, which
return a ``MuscleCheck`` holding a ``FiberCheck``.

``refuse_degenerate_paths`` is the check every ``MuscleSet`` passes when it is
built: no zero-length segment, a path that crosses a joint and has a length,
and a tendon never longer than the path anywhere in the joint range (where
it would be, the muscle cannot pull and its activation is undefined).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import hill
from ._validation import as_array, as_number
from .errors import ModelError
from .zonotope import weakest_torque

#: Distance (m) under which two points of a path coincide.
COINCIDENT_TOL = 1e-12


def posture_grid(n: int, q_min, q_max) -> tuple[np.ndarray, np.ndarray]:
    """Grid axes (n1,), (n2,), rad: ``linspace(q_min, q_max, n)`` per joint, plus 0 if inside.

    Args:
        n: grid points per joint (>= 2).
        q_min, q_max: (2,) the range of each joint, rad.

    Raises:
        TypeError: n is not a whole number.
        ValueError: n < 2, q_min or q_max not a finite (2,) array, or
            q_max <= q_min on a joint.
    """
    if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be a whole number of grid points (>= 2), got {n!r}")
    if n < 2:
        raise ValueError(f"n must be at least 2, got {n}")
    lo = as_array("q_min", q_min, (2,))
    hi = as_array("q_max", q_max, (2,))
    if np.any(hi <= lo):
        raise ValueError(f"q_max {hi} must exceed q_min {lo} on both joints")
    axes = []
    for j in range(2):
        g = np.linspace(lo[j], hi[j], int(n))
        if lo[j] <= 0.0 <= hi[j]:
            g = np.unique(np.append(g, 0.0))
        axes.append(g)
    return axes[0], axes[1]


def assess_postures(
    q1: np.ndarray,
    q2: np.ndarray,
    moment_arms: np.ndarray,
    wrap_sweeps: np.ndarray,
    *,
    names: tuple[str, ...],
    f_max: np.ndarray,
    roles: np.ndarray,
    crosses: np.ndarray,
    min_torque: float,
    rank_tol: float,
    role_tol: float,
    source: str,
    fibers: FiberCheck | None = None,
) -> MuscleCheck:
    """The check of moment arms on the grid ``q1 x q2``.

    Args:
        q1, q2: (n1,), (n2,) grid axes, rad.
        moment_arms: (n1, n2, 6, 2) R on the grid, m.
        wrap_sweeps: (n1, n2, W) sweep angle of each of the W wraps, rad in [0, 2 pi).
        names: the six muscle names. f_max: (6,) N. roles: (6,) +1 flexor,
            -1 extensor. crosses: (6, 2) bool.
        min_torque: the required weakest torque, N m. rank_tol, role_tol: m.
        source: the muscle file, for the report.
        fibers: the fibre targets (``assess_fibers``), if evaluated.

    Raises:
        TypeError / ValueError: ``min_torque`` or ``rank_tol`` not a finite
            number >= 0, ``role_tol`` not a finite number (naming it).
    """
    min_torque = as_number("min_torque", min_torque, low=0.0, low_inclusive=True, what="N m")
    rank_tol = as_number("rank_tol", rank_tol, low=0.0, low_inclusive=True, what="m")
    role_tol = as_number("role_tol", role_tol, what="m")
    R = moment_arms
    sigma_min = np.linalg.svd(R, compute_uv=False)[..., -1]
    weakest = weakest_torque(R, f_max)
    sign = roles[:, None] * R
    role_bad = crosses & (sign <= role_tol)
    clearance = np.full(R.shape[:-2], np.inf)
    if wrap_sweeps.shape[-1]:
        clearance = np.minimum(wrap_sweeps, 2 * math.pi - wrap_sweeps).min(axis=-1)
    return MuscleCheck(
        names=names,
        q1=q1,
        q2=q2,
        moment_arms=R,
        sigma_min=sigma_min,
        weakest=weakest,
        role_violation=role_bad,
        crosses=crosses.copy(),
        wrap_clearance=clearance,
        min_torque=float(min_torque),
        rank_tol=float(rank_tol),
        source=source,
        fibers=fibers,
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
        fibers: the fibre targets along a motion and over the grid
            (``FiberCheck``), or None if not evaluated. ``ok`` is the
            geometry's verdict; ``fibers.ok`` that of the fibre targets.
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
    fibers: FiberCheck | None = None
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
        lines = [*self._requirement_lines(), "", *self._muscle_lines(),
                 f"verdict: {'OK' if self.ok else 'FAILS'}"]
        if self.fibers is not None:
            lines += ["", *self.fibers.lines()]
        return "\n".join(lines)

    def _where(self, mask) -> str:
        """The first four postures (deg) of ``mask``, and how many there are."""
        deg = math.degrees
        pts = self.postures(mask)
        if len(pts) == 0:
            return "-"
        head = ", ".join(f"({deg(a):.0f}, {deg(b):.0f})" for a, b in pts[:4])
        return head + (f", ... ({len(pts)} postures)" if len(pts) > 4 else "")

    def _requirement_lines(self) -> list[str]:
        """The header, one line per requirement (failing count, where) and the extremes."""
        n = self.sigma_min.size
        deg = math.degrees
        where = self._where
        k = np.unravel_index(np.argmin(self.weakest), self.weakest.shape)
        w_at = f"({deg(self.q1[k[0]]):.1f}, {deg(self.q2[k[1]]):.1f}) deg"
        elbow_range = f"{deg(self.q2[0]):.0f}..{deg(self.q2[-1]):.0f}"
        roles_bad = self.role_violation.any(axis=(-1, -2))
        return [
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
            f"{int(roles_bad.sum()):>5}/{n:<4} {where(roles_bad)}",
            f"weakest torque: min {self.weakest.min():.2f} N m at {w_at}, "
            f"max {self.weakest.max():.2f} N m; sigma_min min {self.sigma_min.min():.3g} m; "
            f"wrap clearance min {deg(float(self.wrap_clearance.min())):.1f} deg",
        ]

    def _muscle_lines(self) -> list[str]:
        """The per-muscle table: moment-arm ranges (cm) per joint and role changes."""
        lines = [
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
        return lines


def _fiber_lengths(lengths: np.ndarray, muscles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """l~ (..., n), passive force / F_max along the tendon (..., n), capacity (..., n) N.

    ``hill.fiber_state``'s fibre (rigid tendon, constant-thickness pennation),
    the passive curve of the muscles' ``passive_form`` and
    ``hill.isometric_capacity``. Where the path is not longer than the tendon
    (L <= l_s, no fibre) l~ and the passive force are NaN and the capacity 0.
    """
    slack = lengths - np.asarray(muscles.tendon_slack_length) <= 0.0
    # A length with a fibre (L = l_s + l_opt) where there is none, blanked after.
    usable = np.where(slack, muscles.tendon_slack_length + muscles.optimal_fiber_length, lengths)
    state = hill.fiber_state(usable, np.zeros_like(usable), muscles)
    form = getattr(muscles, "passive_form", None) or "degroote2016"
    passive = hill.passive_force_length(state.l_norm, form) * state.cos_pennation
    capacity = hill.isometric_capacity(usable, muscles)
    return (np.where(slack, np.nan, state.l_norm), np.where(slack, np.nan, passive),
            np.where(slack, 0.0, capacity))


def assess_fibers(
    motion: np.ndarray,
    motion_lengths: np.ndarray,
    motion_moment_arms: np.ndarray,
    grid_lengths: np.ndarray,
    muscles,
    *,
    motion_window: tuple[float, float],
    range_window: tuple[float, float],
    max_passive: float,
    min_torque: float,
) -> FiberCheck:
    """The fibre targets along a motion and over a grid of postures.

    Args:
        motion: (k, 2) postures along the motion, rad.
        motion_lengths: (k, n) path lengths there, m. motion_moment_arms:
            (k, n, 2) R there, m.
        grid_lengths: (n1, n2, n) path lengths on the grid, m.
        muscles: a muscle-like object of ``hill`` (f_max, optimal_fiber_length,
            tendon_slack_length, optionally pennation_angle, passive_form, names).
        motion_window, range_window: (lo, hi) allowed l~ along the motion and
            over the grid. max_passive: the largest passive force along the
            motion, in units of F_max. min_torque: the required isometric
            weakest torque along the motion, N m.

    Raises:
        ValueError: a window with lo >= hi, a negative max_passive or min_torque.
    """
    for label, (lo, hi) in (("motion_window", motion_window), ("range_window", range_window)):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
            raise ValueError(f"{label} must be (lo, hi) with 0 <= lo < hi, got {(lo, hi)}")
    if not max_passive >= 0.0:
        raise ValueError(f"max_passive must be >= 0 (units of F_max), got {max_passive}")
    if not min_torque >= 0.0:
        raise ValueError(f"min_isometric_torque must be >= 0 N m, got {min_torque}")
    l_motion, passive, capacity = _fiber_lengths(motion_lengths, muscles)
    l_grid, _, _ = _fiber_lengths(grid_lengths, muscles)
    names = getattr(muscles, "names", None)
    n = l_motion.shape[-1]
    # the rigid tendon's neglected stretch at F_max, from the DeGroote tendon curve
    at_one = np.broadcast_to(getattr(muscles, "tendon_strain_at_one_norm_force",
                                     hill.DEGROOTE_TENDON_STRAIN), (n,))
    strain = np.array([float(hill.degroote_tendon_strain_at(1.0, e0)) for e0 in at_one])
    stretch = strain * np.asarray(muscles.tendon_slack_length, dtype=float)
    return FiberCheck(
        names=tuple(names) if names is not None else tuple(f"muscle {i}" for i in range(n)),
        motion=np.asarray(motion, dtype=float),
        motion_fiber_length=l_motion,
        motion_passive=passive,
        motion_weakest=weakest_torque(motion_moment_arms, capacity),
        range_fiber_length=l_grid,
        motion_window=(float(motion_window[0]), float(motion_window[1])),
        range_window=(float(range_window[0]), float(range_window[1])),
        max_passive=float(max_passive),
        min_torque=float(min_torque),
        passive_form=getattr(muscles, "passive_form", None) or "degroote2016",
        tendon_strain=strain,
        tendon_stretch=stretch,
        tendon_stretch_norm=stretch / np.asarray(muscles.optimal_fiber_length, dtype=float),
    )


def _nan_range(x: np.ndarray) -> np.ndarray:
    """(n, 2) min and max of x (..., n) over the leading axes; a NaN entry (no fibre
    somewhere) makes both NaN, as numpy's min and max do."""
    flat = x.reshape(-1, x.shape[-1])
    return np.stack([flat.min(axis=0), flat.max(axis=0)], axis=-1)


@dataclass
class FiberCheck:
    """The fibre targets of a muscle set (``assess_fibers``), n muscles.

    Attributes:
        names: muscle names.
        motion: (k, 2) postures along the motion, rad.
        motion_fiber_length: (k, n) normalised fibre length l~ = l_M / l_opt
            there (NaN where the path is not longer than the tendon).
        motion_passive: (k, n) passive force along the tendon, units of F_max
            (f_PE(l~) cos(alpha); NaN where there is no fibre).
        motion_weakest: (k,) isometric weakest torque, N m: of the zonotope
            {R^T F : 0 <= F <= F_max f_L(l~) cos(alpha)}.
        range_fiber_length: (n1, n2, n) l~ on the grid of the joint range.
        motion_window, range_window: the allowed (lo, hi) of l~.
        max_passive: the largest allowed passive force along the motion, F_max.
        min_torque: the required isometric weakest torque, N m.
        passive_form: the passive curve used (``hill.PASSIVE_FORMS``).
        tendon_strain: (n,) the tendon strain at F_max that the rigid tendon
            neglects (``hill.degroote_tendon_strain_at(1)`` of each muscle's
            ``tendon_strain_at_one_norm_force``, OpenSim's default 0.049 when
            the set has none), or None.
        tendon_stretch: (n,) l_s times that strain, m: how much shorter the
            fibre of a real tendon would be at F_max; None with ``tendon_strain``.
        tendon_stretch_norm: (n,) the same in optimal fibre lengths (the error
            of l~ at F_max); None with ``tendon_strain``.
    """

    names: tuple[str, ...]
    motion: np.ndarray
    motion_fiber_length: np.ndarray
    motion_passive: np.ndarray
    motion_weakest: np.ndarray
    range_fiber_length: np.ndarray
    motion_window: tuple[float, float]
    range_window: tuple[float, float]
    max_passive: float
    min_torque: float
    passive_form: str = "degroote2016"
    tendon_strain: np.ndarray | None = None
    tendon_stretch: np.ndarray | None = None
    tendon_stretch_norm: np.ndarray | None = None

    @property
    def motion_fiber_range(self) -> np.ndarray:
        """(n, 2) smallest and largest l~ along the motion (NaN: no fibre somewhere)."""
        return _nan_range(self.motion_fiber_length)

    @property
    def range_fiber_range(self) -> np.ndarray:
        """(n, 2) smallest and largest l~ over the grid (NaN: no fibre somewhere)."""
        return _nan_range(self.range_fiber_length)

    @property
    def peak_passive(self) -> np.ndarray:
        """(n,) largest passive force along the motion, units of F_max (NaN: no fibre)."""
        return self.motion_passive.max(axis=0)

    @property
    def weakest_isometric(self) -> float:
        """The smallest isometric weakest torque along the motion, N m."""
        return float(self.motion_weakest.min())

    @staticmethod
    def _outside(ranges: np.ndarray, window: tuple[float, float]) -> np.ndarray:
        lo, hi = window
        with np.errstate(invalid="ignore"):
            return ~((ranges[:, 0] >= lo) & (ranges[:, 1] <= hi))  # NaN: outside

    @property
    def outside_motion_window(self) -> np.ndarray:
        """(n,) bool: the fibre leaves ``motion_window`` somewhere along the motion."""
        return self._outside(self.motion_fiber_range, self.motion_window)

    @property
    def outside_range_window(self) -> np.ndarray:
        """(n,) bool: the fibre leaves ``range_window`` somewhere on the grid."""
        return self._outside(self.range_fiber_range, self.range_window)

    @property
    def too_passive(self) -> np.ndarray:
        """(n,) bool: the passive force exceeds ``max_passive`` F_max along the motion."""
        with np.errstate(invalid="ignore"):
            return ~(self.peak_passive <= self.max_passive)

    @property
    def too_weak(self) -> np.ndarray:
        """(k,) bool: postures of the motion below ``min_torque`` isometric weakest torque."""
        return self.motion_weakest < self.min_torque

    @property
    def ok(self) -> bool:
        """Every fibre in its windows, passive force and isometric strength within target."""
        return not (self.outside_motion_window.any() or self.outside_range_window.any()
                    or self.too_passive.any() or self.too_weak.any())

    def lines(self) -> list[str]:
        """The fibre part of ``MuscleCheck.table``: one line per target, then per muscle."""
        deg = math.degrees
        n, k = len(self.names), len(self.motion)

        def failing(mask: np.ndarray) -> str:
            bad = [self.names[i] for i in np.flatnonzero(mask)]
            return f"{len(bad):>5}/{n:<4} {', '.join(bad) or '-'}"

        (m_lo, m_hi), (r_lo, r_hi) = self.motion_window, self.range_window
        j = int(np.argmin(self.motion_weakest))
        weak = self.too_weak
        shown: list[str] = []  # the first distinct failing postures, in degrees
        for a, b in self.motion[weak]:
            label = f"({deg(a):.0f}, {deg(b):.0f})"
            if label not in shown and len(shown) < 4:
                shown.append(label)
        where = ", ".join(shown)
        lo, hi = np.degrees(self.motion.min(axis=0)), np.degrees(self.motion.max(axis=0))
        lines = [
            f"fibre targets: rigid tendon, passive curve {self.passive_form!r}, {k} postures "
            f"along the motion (shoulder {lo[0]:.0f}..{hi[0]:.0f} deg, elbow {lo[1]:.0f}.."
            f"{hi[1]:.0f} deg) and the grid",
            f"{'target':<50}{'failing':>9}  which",
            f"{f'fibre within {m_lo:g}..{m_hi:g} l_opt along the motion':<50}"
            f"{failing(self.outside_motion_window)}",
            f"{f'passive force <= {self.max_passive:g} F_max along the motion':<50}"
            f"{failing(self.too_passive)}",
            f"{f'fibre within {r_lo:g}..{r_hi:g} l_opt over the joint range':<50}"
            f"{failing(self.outside_range_window)}",
            f"{f'isometric weakest torque >= {self.min_torque:.1f} N m along the motion':<50}"
            f"{int(weak.sum()):>5}/{k:<4} {where or '-'}"
            + (f", ... ({int(weak.sum())} postures)" if weak.sum() > 4 else ""),
            f"isometric weakest torque along the motion: min {self.weakest_isometric:.2f} N m at "
            f"({deg(self.motion[j, 0]):.1f}, {deg(self.motion[j, 1]):.1f}) deg, "
            f"max {float(self.motion_weakest.max()):.2f} N m",
            "",
            f"{'muscle':<22}{'l~ along motion':>17}{'l~ over range':>17}"
            f"{'peak passive (F_max)':>22}{'tendon at F_max (mm, l_opt)':>30}",
        ]

        def defined(x: np.ndarray, i: int) -> tuple[np.ndarray, str]:
            """The finite entries of muscle i in x (..., n), and '*' if some are NaN."""
            flat = x.reshape(-1, x.shape[-1])[:, i]
            finite = flat[np.isfinite(flat)]
            return finite, ("*" if finite.size < flat.size else " ")

        slack = False
        for i, name in enumerate(self.names):
            row = f"{name:<22}"
            for x in (self.motion_fiber_length, self.range_fiber_length):
                values, mark = defined(x, i)
                row += (f"{values.min():>8.3f} ..{values.max():>6.3f}{mark}" if values.size
                        else f"{'no fibre':>16}*")
                slack |= mark == "*"
            values, mark = defined(self.motion_passive, i)
            row += f"{values.max():>21.4g}{mark}" if values.size else f"{'no fibre':>21}*"
            if self.tendon_stretch is not None:
                row += (f"{1e3 * float(self.tendon_stretch[i]):>19.2f} mm "
                        f"{float(self.tendon_stretch_norm[i]):>6.3f}")
            lines.append(row.rstrip())
        if slack:
            lines.append("* or no fibre: at some postures the path is not longer than the tendon "
                         "(no fibre with a rigid tendon)")
        if self.tendon_strain is not None:
            lines.append("tendon at F_max: how much a tendon with the strain "
                         f"{', '.join(sorted({f'{e:g}' for e in self.tendon_strain}))} at F_max "
                         "would shorten the fibre, which the rigid tendon neglects")
        lines.append(f"fibre targets: {'met' if self.ok else 'NOT met'}")
        return lines
def refuse_degenerate_paths(
    evaluate,
    paths,
    *,
    names: tuple[str, ...],
    link_names: tuple[str, ...],
    tendon_slack_length: np.ndarray,
    q_min,
    q_max,
    source: str,
    n: int = 31,
) -> None:
    """Refuse muscle paths that cannot pull over the joint range, naming the muscle.

    Checked for each muscle i, on the ``posture_grid(n, q_min, q_max)`` grid:

    * no two consecutive points on one body coincide (a zero-length segment,
      within ``COINCIDENT_TOL`` m);
    * the path crosses a joint (its points are not all on one body, whose
      length would never change);
    * the path has a length: L_i(q) > ``COINCIDENT_TOL`` at some posture;
    * the tendon is never longer than the path: L_i(q) >= l_slack_i at every
      posture (else the fibre length L - l_slack is negative there, the
      muscle slack, and every activation NaN).

    Args:
        evaluate: q (..., 2) rad -> (L (..., 6) m, dL/dq (..., 6, 2) m/rad),
            the set's geometry.
        paths: the six compiled paths (``muscle_path.MusclePath``).
        names: the muscle names. link_names: the arm's (base, link 1, link 2).
        tendon_slack_length: (6,) m.
        q_min, q_max: (2,) the joint range, rad.
        source: the muscle file, for the messages.
        n: grid points per joint.

    Raises:
        ModelError: naming the file, the muscle, the posture and the lengths.
    """
    for name, path in zip(names, paths, strict=True):
        where = f"{source}: muscle {name!r}"
        for k in range(len(path.bodies) - 1):
            same_body = path.bodies[k] == path.bodies[k + 1]
            gap = float(np.linalg.norm(path.local[k + 1] - path.local[k]))
            if same_body and gap <= COINCIDENT_TOL:
                raise ModelError(
                    f"{where}: field 'points' [{k}] and [{k + 1}] coincide on "
                    f"{link_names[path.bodies[k]]!r}: a zero-length segment"
                )
        if len(set(path.bodies.tolist())) == 1:
            raise ModelError(
                f"{where}: every point is on {link_names[path.bodies[0]]!r}: the path crosses "
                "no joint, its length never changes and the muscle moves nothing"
            )
    q1, q2 = posture_grid(n, q_min, q_max)
    grid = np.stack(np.meshgrid(q1, q2, indexing="ij"), axis=-1)
    with np.errstate(all="ignore"):  # absurd coordinates: non-finite lengths, refused below
        lengths, grads = evaluate(grid)
    slack = np.asarray(tendon_slack_length, dtype=float)
    for i, name in enumerate(names):
        where = f"{source}: muscle {name!r}"
        L = lengths[..., i]
        at = np.degrees(grid[np.unravel_index(int(np.argmin(L)), L.shape)])
        posture = f"q = ({at[0]:.1f}, {at[1]:.1f}) deg"
        if not (np.all(np.isfinite(L)) and np.all(np.isfinite(grads[..., i, :]))):
            raise ModelError(f"{where}: the path length or its derivative is not finite")
        if float(L.max()) <= COINCIDENT_TOL:
            raise ModelError(
                f"{where}: the path has zero length over the whole joint range: "
                "origin and insertion coincide"
            )
        if float(L.min()) < slack[i]:
            raise ModelError(
                f"{where}: field 'tendon_slack_length' = {slack[i]:.6g} m is longer than the "
                f"path at {posture} (L = {float(L.min()):.6g} m): the tendon is slack there, "
                "the muscle cannot pull and its activation is undefined"
            )
