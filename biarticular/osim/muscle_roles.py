"""Which coordinates each muscle crosses, and as flexor or extensor, from its moment arms.

Sign convention: r = -dL/dq (m), OpenSim's ``computeMomentArm`` sign. r > 0
means the muscle shortens as the coordinate grows, so its pull (F >= 0)
makes a *positive* generalized torque r F on that coordinate. "Flexor"
(role +1) means a positive torque on the coordinate *as the model defines
it* (its axis and sign), "extensor" (role -1) a negative one; whether
positive is anatomical flexion is the model's choice, not ours.

Over a grid of postures of the joint range (``role_grid``), for muscle i
and coordinate j:

* ``crosses[i, j]``: |r_ij| > ``cross_tol`` at some posture of the grid;
* ``roles[i, j]``: +1 where r_ij > ``role_tol`` at every posture, -1 where
  r_ij < -``role_tol`` at every posture, 0 where neither (the sign changes
  over the range, or the muscle does not cross j);
* ``changes``: for each crossed coordinate with role 0, a pair of
  neighbouring grid postures (differing in one coordinate, coordinate j
  first) between which r_ij changes sign.

Roles come from the geometry, never from the muscles' names. A grid can miss
a sign change narrower than its spacing: the roles are those of the sampled
postures (``MuscleRoles.postures``).

Default grid: ``DEFAULT_POSTURES`` (64) postures in all, as a tensor grid of
k = max(3, round(64 ** (1 / nq))) points per coordinate, ``linspace(q_min,
q_max, k)`` (endpoints included): 8 x 8 for nq = 2, 4 x 4 x 4 for nq = 3,
3 per coordinate from nq = 4 (3^nq postures). The cost is one
``lengths_and_moment_arms`` call per posture, so a model with wrapped paths
(tens of ms per posture) stays at a few seconds.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import as_array, as_number

__all__ = ["CROSS_TOL", "DEFAULT_POSTURES", "MuscleRoles", "RoleChange", "muscle_roles",
           "role_grid"]

#: Postures of the default grid over the joint range (``role_grid``).
DEFAULT_POSTURES = 64
#: |r| above which a muscle crosses a coordinate, m (1 micrometre).
CROSS_TOL = 1e-6


def _points_per_coordinate(nq: int, points) -> list[int]:
    if points is None:
        k = max(3, round(DEFAULT_POSTURES ** (1.0 / nq)))
        return [k] * nq
    if isinstance(points, (int, np.integer)) and not isinstance(points, (bool, np.bool_)):
        points = [int(points)] * nq
    points = list(points)
    if len(points) != nq:
        raise ValueError(f"points must be one count per coordinate ({nq}), got {points!r}")
    for j, k in enumerate(points):
        if isinstance(k, (bool, np.bool_)) or not isinstance(k, (int, np.integer)) or k < 2:
            raise ValueError(f"points[{j}] must be a whole number >= 2 of grid points, got {k!r}")
    return [int(k) for k in points]


def role_grid(q_min, q_max, points: int | Sequence[int] | None = None) -> list[np.ndarray]:
    """The grid axes of the role check: ``linspace(q_min[j], q_max[j], k_j)`` per coordinate.

    Args:
        q_min, q_max: (nq,) the coordinate ranges, rad (q_max > q_min).
        points: grid points per coordinate (>= 2): one count for all, one per
            coordinate, or None for the default (module docstring: 64 postures in
            all, at least 3 per coordinate).

    Returns:
        nq axes, axis j of shape (k_j,), rad.

    Raises:
        ValueError: q_min / q_max not finite (nq,) arrays, q_max <= q_min on a
            coordinate (naming it by index), a bad ``points``.
    """
    lo = as_array("q_min", q_min)
    if lo.ndim != 1 or lo.size == 0:
        raise ValueError(f"q_min must be a (nq,) array of rad, got shape {lo.shape}")
    hi = as_array("q_max", q_max, lo.shape)
    for j in range(lo.size):
        if not hi[j] > lo[j]:
            raise ValueError(f"q_max[{j}] = {hi[j]!r} rad must exceed q_min[{j}] = {lo[j]!r} rad")
    ks = _points_per_coordinate(lo.size, points)
    return [np.linspace(lo[j], hi[j], ks[j]) for j in range(lo.size)]


@dataclass(frozen=True)
class RoleChange:
    """Where muscle ``muscle``'s moment arm on ``coordinate`` changes sign: between the
    neighbouring grid postures ``before`` and ``after`` ((nq,) rad, differing in one
    coordinate), with moment arms ``r_before`` and ``r_after`` (m, opposite signs or
    one of them within ``role_tol`` of 0)."""

    muscle: str
    coordinate: str
    before: np.ndarray
    after: np.ndarray
    r_before: float
    r_after: float

    def __str__(self) -> str:
        deg = ", ".join
        b = deg(f"{math.degrees(v):.1f}" for v in self.before)
        a = deg(f"{math.degrees(v):.1f}" for v in self.after)
        return (f"{self.muscle} on {self.coordinate}: r = {self.r_before * 100:+.3f} cm at "
                f"({b}) deg, {self.r_after * 100:+.3f} cm at ({a}) deg")


@dataclass(frozen=True)
class MuscleRoles:
    """The roles of n muscles on nq coordinates over a grid (``muscle_roles``).

    Attributes:
        names: the n muscle names. coordinates: the nq coordinate names.
        axes: the grid axes, axis j (k_j,) rad.
        postures: (k, nq) the grid postures, rad (C order of the axes).
        moment_arms: (k, n, nq) r = -dL/dq there, m.
        crosses: (n, nq) bool. roles: (n, nq) int, +1 / -1 / 0 (module docstring).
        changes: a ``RoleChange`` per crossed coordinate with role 0.
        cross_tol, role_tol: m.
    """

    names: tuple[str, ...]
    coordinates: tuple[str, ...]
    axes: tuple[np.ndarray, ...]
    postures: np.ndarray
    moment_arms: np.ndarray
    crosses: np.ndarray
    roles: np.ndarray
    changes: tuple[RoleChange, ...]
    cross_tol: float
    role_tol: float

    def role(self, muscle: str, coordinate: str) -> int:
        """The role (+1, -1, 0) of ``muscle`` on ``coordinate`` (ValueError naming an
        unknown one)."""
        for label, name, names in (("muscle", muscle, self.names),
                                   ("coordinate", coordinate, self.coordinates)):
            if name not in names:
                raise ValueError(f"no {label} {name!r} (the {label}s are {names})")
        return int(self.roles[self.names.index(muscle), self.coordinates.index(coordinate)])

    def __str__(self) -> str:
        words = {1: "flexor", -1: "extensor", 0: "changes"}
        shape = " x ".join(str(a.size) for a in self.axes)
        width = max(8, *(len(n) for n in self.names)) + 2
        lines = [f"roles from moment arms, {shape} grid of the joint range "
                 f"(+ flexor r > {self.role_tol:g} m, - extensor, 0 sign changes)",
                 f"{'muscle':<{width}}" + "".join(f"{c:>20}" for c in self.coordinates)]
        for i, name in enumerate(self.names):
            cells = []
            for j in range(len(self.coordinates)):
                if not self.crosses[i, j]:
                    cells.append("not crossed")
                else:
                    r = self.moment_arms[:, i, j] * 100
                    cells.append(f"{words[int(self.roles[i, j])]} "
                                 f"{r.min():+.1f}..{r.max():+.1f}")
            lines.append(f"{name:<{width}}" + "".join(f"{c:>20}" for c in cells))
        lines += [f"  {c}" for c in self.changes]
        return "\n".join(lines)


def _frozen(x: np.ndarray) -> np.ndarray:
    x = np.array(x)
    x.setflags(write=False)
    return x


def _first_change(r: np.ndarray, ok: np.ndarray, j: int) -> tuple[tuple, tuple] | None:
    """Grid indices (a, b) of neighbours where r (grid shape) leaves the sign kept by
    ``ok`` (True where r has the majority sign), searched along axis j first."""
    nq = r.ndim
    for axis in (j, *(a for a in range(nq) if a != j)):
        if r.shape[axis] < 2:
            continue
        lo = [slice(None)] * nq
        hi = [slice(None)] * nq
        lo[axis], hi[axis] = slice(0, -1), slice(1, None)
        where = np.argwhere(ok[tuple(lo)] != ok[tuple(hi)])
        if where.size:
            a = tuple(int(v) for v in where[0])
            b = list(a)
            b[axis] += 1
            return a, tuple(b)
    return None


def muscle_roles(muscles, q_min=None, q_max=None, *, points: int | Sequence[int] | None = None,
                 cross_tol: float = CROSS_TOL, role_tol: float = 0.0) -> MuscleRoles:
    """The crossings and roles of every muscle on every coordinate over the joint range.

    Args:
        muscles: a set with ``names`` (n,), ``lengths_and_moment_arms(q)`` for q
            (k, nq) rad returning (L (k, n) m, r (k, n, nq) m, r = -dL/dq) and
            ``arm.joint_names`` (nq,) (``OsimMuscleSet``); ``arm.q_min`` /
            ``arm.q_max`` give the default range.
        q_min, q_max: (nq,) the range, rad; None for the arm's limits.
        points: grid points per coordinate (``role_grid``; None: 64 postures in all).
        cross_tol: |r| (m, >= 0) above which the muscle crosses a coordinate.
        role_tol: r must exceed it (m, >= 0) everywhere for a flexor, stay below
            its negative everywhere for an extensor.

    Returns:
        a ``MuscleRoles``.

    Raises:
        ValueError: a bad range, ``points`` or tolerance (naming it); moment arms
            that are not finite or not (k, n, nq), naming the muscle, coordinate
            and posture.
    """
    cross_tol = as_number("cross_tol", cross_tol, low=0.0, low_inclusive=True, what="a length (m)")
    role_tol = as_number("role_tol", role_tol, low=0.0, low_inclusive=True, what="a length (m)")
    names = tuple(muscles.names)
    coords = tuple(muscles.arm.joint_names)
    n, nq = len(names), len(coords)
    q_min = muscles.arm.q_min if q_min is None else q_min
    q_max = muscles.arm.q_max if q_max is None else q_max
    axes = role_grid(q_min, q_max, points)
    if len(axes) != nq:
        raise ValueError(f"q_min / q_max must have one value per coordinate ({nq}: "
                         f"{', '.join(coords)}), got {len(axes)}")
    shape = tuple(a.size for a in axes)
    postures = np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, nq)
    _, r = muscles.lengths_and_moment_arms(postures)
    r = np.asarray(r, dtype=float)
    if r.shape != (postures.shape[0], n, nq):
        raise ValueError(f"moment arms must have shape {(postures.shape[0], n, nq)}, got "
                         f"{r.shape}")
    bad = np.argwhere(~np.isfinite(r))
    if bad.size:
        k, i, j = bad[0]
        raise ValueError(f"muscle {names[i]!r}: the moment arm on {coords[j]!r} is {r[k, i, j]!r} "
                         f"at q = {postures[k].tolist()} rad")
    crosses = np.abs(r).max(axis=0) > cross_tol
    flexor = np.all(r > role_tol, axis=0)
    extensor = np.all(r < -role_tol, axis=0)
    roles = np.where(crosses & flexor, 1, np.where(crosses & extensor, -1, 0)).astype(int)
    changes = []
    for i, j in zip(*np.nonzero(crosses & (roles == 0)), strict=True):
        grid = r[:, i, j].reshape(shape)
        majority = np.sum(grid > role_tol) >= np.sum(grid < -role_tol)
        ok = grid > role_tol if majority else grid < -role_tol
        pair = _first_change(grid, ok, int(j))
        if pair is None:  # every posture within role_tol of 0: no sign to keep
            continue
        a, b = pair
        qa = np.array([axes[m][a[m]] for m in range(nq)])
        qb = np.array([axes[m][b[m]] for m in range(nq)])
        changes.append(RoleChange(names[i], coords[j], _frozen(qa), _frozen(qb),
                                  float(grid[a]), float(grid[b])))
    return MuscleRoles(
        names=names, coordinates=coords, axes=tuple(_frozen(a) for a in axes),
        postures=_frozen(postures), moment_arms=_frozen(r), crosses=_frozen(crosses),
        roles=_frozen(roles), changes=tuple(changes), cross_tol=cross_tol, role_tol=role_tol)
