"""The muscles in the scene: one chain of cylinders per muscle, coloured and
thickened by its level (force over maximum, or activation).

Each muscle is a chain of straight segments between its path points
(``MuscleSet.path_points(q)``, origin first). A segment is a unit cylinder
(meshcat's ``Cylinder(1, 1)``, along its local y) placed at the segment's
middle, turned so that local y runs from point a to point b and scaled by
(r, |b - a|, r). meshcat animations key transforms and a few properties, not
line vertices, so this is what lets muscles move, stretch and change colour
during a replay (``biarticular.viz.replay``). Muscles use an unlit material
drawn over the bones, so that a pixel shows the mapped colour exactly
(``biarticular.viz.style``).
"""

from __future__ import annotations

import numpy as np

from .._validation import as_array, as_vector
from ._meshcat import mg
from .scene import ArmViewer, display
from .style import muscle_color, muscle_radius


def _levels(muscles, forces, activations, n: int | None) -> tuple[np.ndarray, str]:
    """(..., 6) levels in [0, 1] and the quantity they encode ("force"/"activation")."""
    if forces is not None and activations is not None:
        raise ValueError("give forces or activations, not both (they would both set the colour)")
    if activations is not None:
        a = as_array("activations", activations, (6,))
        quantity, level = "activation", a
    elif forces is not None:
        f = as_array("forces", forces, (6,))
        f_max = as_array("muscles.f_max", muscles.f_max, (6,))
        if np.any(f_max < 0):
            bad = int(np.argmin(f_max))
            raise ValueError(f"muscle {muscles.names[bad]!r} has f_max {f_max[bad]} N < 0")
        # A disabled muscle (f_max = 0, e.g. after a failure) is drawn at level 0.
        quantity = "force"
        level = np.divide(f, f_max, out=np.zeros(f.shape), where=f_max > 0)
    else:
        quantity, level = "force", np.zeros(6 if n is None else (n, 6))
    if n is not None and level.shape != (n, 6):
        raise ValueError(
            f"{'activations' if activations is not None else 'forces'} must have shape "
            f"({n}, 6), got {level.shape}"
        )
    return level, quantity


def _segment_transform(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """Rigid transform (4, 4) turning local y onto b - a, centred at the middle; and |b - a|."""
    d = b - a
    length = float(np.linalg.norm(d))
    y = d / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    helper = np.eye(3)[int(np.argmin(np.abs(y)))]
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y, z
    T[:3, 3] = 0.5 * (a + b)
    return T, length


def _muscle_points(muscles, q: np.ndarray) -> list[np.ndarray]:
    points = muscles.path_points(q)
    if len(points) != len(muscles.names):
        raise ValueError(
            f"path_points returned {len(points)} paths for {len(muscles.names)} muscles"
        )
    out = []
    for name, p in zip(muscles.names, points, strict=True):
        p = np.asarray(p, dtype=float)
        if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 2 or not np.all(np.isfinite(p)):
            raise ValueError(
                f"muscle {name!r}: path points must be a finite (k >= 2, 3) array, "
                f"got shape {p.shape}"
            )
        out.append(p)
    return out


def _muscle_node(name: str, j: int) -> str:
    return f"muscles/{name}/{j}"


class _OnTopMesh(mg.Mesh):
    """A mesh drawn after the opaque scene (``renderOrder`` >= 10), over the bones.

    Muscles run in the plane of motion, inside the bone cylinders' depth; with
    ``depthTest=False`` on their material and a later render order they stay
    visible, like an X-ray diagram, and every pixel shows the mapped colour.
    """

    def lower(self):
        data = super().lower()
        data["object"]["renderOrder"] = 10
        return data


def _ensure_muscle_objects(viewer: ArmViewer, muscles, n_segments: dict[str, int]) -> None:
    """Make sure each muscle has at least ``n_segments[name]`` cylinders.

    A path that wraps around a joint has a number of points that changes with
    the posture; a muscle keeps the most segments it ever needed and hides
    the ones a posture does not use.
    """
    for name in muscles.names:
        have = viewer._muscle_segments.get(name, 0)
        need = n_segments[name]
        for j in range(have, need):
            viewer[_muscle_node(name, j)].set_object(
                _OnTopMesh(
                    mg.Cylinder(1.0, 1.0), mg.MeshBasicMaterial(color=0xFFFFFF, depthTest=False)
                )
            )
        viewer._muscle_segments[name] = max(have, need)


def _render_order(level: float) -> int:
    """Later for thinner muscles: where paths overlap, a thin muscle is drawn
    over a thick one, which still shows around it."""
    return 10 + round(100 * (1.0 - float(np.clip(level, 0.0, 1.0))))


def _segment_counts(muscles, *frames: list[np.ndarray]) -> dict[str, int]:
    return {
        name: max(frame[i].shape[0] - 1 for frame in frames) for i, name in enumerate(muscles.names)
    }


def show_muscles(viewer: ArmViewer, muscles, q, forces=None, *, activations=None) -> np.ndarray:
    """Draw the muscles at posture q, coloured and thickened by force or activation.

    Also places the arm at q, so that bones and muscles agree.

    Args:
        viewer: from ``show_arm``.
        muscles: a ``MuscleSet`` (``names``, ``f_max`` (6,) N, ``path_points(q)``).
        q: (2,) posture in rad.
        forces: (6,) muscle tensions in N; the level is F / F_max.
        activations: (6,) activations in [0, 1], instead of forces.

    Returns:
        (6,) the levels in [0, 1] drawn (before clipping).
    """
    q = as_vector("q", q, 2)
    level, _ = _levels(muscles, forces, activations, None)
    if level.shape != (6,):
        raise ValueError(f"forces/activations must have shape (6,), got {level.shape}")
    points = _muscle_points(muscles, q)
    _ensure_muscle_objects(viewer, muscles, _segment_counts(muscles, points))
    _draw_muscles(viewer, muscles, points, level)
    display(viewer, q)
    return level


def _draw_muscles(viewer: ArmViewer, muscles, points: list[np.ndarray], level: np.ndarray) -> None:
    colors = muscle_color(level)
    radii = muscle_radius(level)
    for i, (name, p) in enumerate(zip(muscles.names, points, strict=True)):
        used = p.shape[0] - 1
        for j in range(viewer._muscle_segments[name]):
            node = viewer[_muscle_node(name, j)]
            node.set_property("visible", j < used)
            if j >= used:
                continue
            T, length = _segment_transform(p[j], p[j + 1])
            T[:3, :3] = T[:3, :3] @ np.diag([radii[i], max(length, 1e-6), radii[i]])
            node.set_transform(T)
            node["<object>"].set_property("color", [*map(float, colors[i]), 1.0])
            node["<object>"].set_property("renderOrder", _render_order(level[i]))
