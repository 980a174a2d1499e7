"""Replays: a recorded motion sent to meshcat as an animation (play, pause, scrub).

The record is resampled at a frame rate by linear interpolation in time; each
frame keys the transforms of the URDF's visuals (Pinocchio's
``updateGeometryPlacements``) and, per muscle segment, its position,
orientation, scale (length, thickness) and colour (the conventions of
``biarticular.viz.muscles``). Also ``load_result``, the result files a replay
is made from.
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._validation import as_array
from ..errors import ModelError
from ._meshcat import Animation, SetAnimation, mtf
from .legend import show_legend
from .muscles import (
    _draw_muscles,
    _ensure_muscle_objects,
    _levels,
    _muscle_node,
    _muscle_points,
    _render_order,
    _segment_counts,
    _segment_transform,
)
from .scene import REPLAY_NODE, ROOT, ArmViewer, display, hand_path, show_trace
from .server import ViewerError
from .style import _LEVEL_LABEL, muscle_color, muscle_radius


@dataclass
class Replay:
    """A recorded motion turned into a meshcat animation (``animate``).

    Attributes:
        animation: the ``meshcat.animation.Animation`` sent to the viewer.
        t: (n,) frame times in s (0, 1/fps, ...).
        q: (n, 2) postures at the frames (rad), interpolated from the record.
        levels: (n, 6) colour / thickness levels at the frames.
        quantity: "force" or "activation".
        fps: frames per second.
        points: per frame, the muscles' path points (a list of (k, 3) arrays).
    """

    animation: Animation
    t: np.ndarray
    q: np.ndarray
    levels: np.ndarray
    quantity: str
    fps: float
    points: list[list[np.ndarray]]

    def keyed(self, node_path, frame: int) -> dict[str, list[float]]:
        """The property values keyed for a meshcat node path at a frame index."""
        clip = self.animation.clips[node_path]
        out = {}
        for prop, track in clip.tracks.items():
            out[prop] = track.values[track.frames.index(frame)]
        return out

    def endpoint_residual(self, viewer: ArmViewer, muscles) -> float:
        """Largest distance (m) between a keyed segment's ends and its path points.

        Rebuilds each segment's end points from the keyed position, quaternion
        and scale (what the browser applies) and compares them with
        ``muscles.path_points(q)`` at the frame's posture: 0 up to rounding
        when the animation is right.
        """
        worst = 0.0
        for k, qk in enumerate(self.q):
            for name, p in zip(muscles.names, muscles.path_points(qk), strict=True):
                p = np.asarray(p, dtype=float)
                for j in range(p.shape[0] - 1):
                    key = self.keyed(viewer[_muscle_node(name, j)].path, k)
                    x, y, z, w = key["quaternion"]
                    R = mtf.quaternion_matrix([w, x, y, z])[:3, :3]
                    half = 0.5 * key["scale"][1] * R[:, 1]
                    centre = np.asarray(key["position"])
                    worst = max(
                        worst,
                        float(np.linalg.norm(centre - half - p[j])),
                        float(np.linalg.norm(centre + half - p[j + 1])),
                    )
        return worst


class _SetAnimationAfterScene(SetAnimation):
    """meshcat's ``set_animation``, stored by the server after our scene.

    The server keeps an animation at the tree node named by the command's path
    (meshcat-python always sends the root) and replays its tree root first to
    a browser that (re)connects and in ``static_html``. The browser binds each
    track to the object at its path when the animation arrives, so a colour
    track on a mesh created later would stay bound to a placeholder. The
    browser ignores this path, so a node walked after ``ROOT`` fixes the order.
    """

    def lower(self):
        data = super().lower()
        data["path"] = REPLAY_NODE
        return data


def _resample(t: np.ndarray, values: np.ndarray, times: np.ndarray) -> np.ndarray:
    return np.stack([np.interp(times, t, values[:, k]) for k in range(values.shape[1])], axis=-1)


def _checked_record(t, q) -> tuple[np.ndarray, np.ndarray]:
    """t (N,) s strictly increasing, N >= 2, and q (N, 2) rad, as float arrays."""
    t = as_array("t", t)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"t must be a 1-D array of at least 2 times, got shape {t.shape}")
    if np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(
            f"t must be strictly increasing; t[{k + 1}] = {t[k + 1]} <= t[{k}] = {t[k]}"
        )
    n = t.size
    q = as_array("q", q, (2,))
    if q.shape != (n, 2):
        raise ValueError(f"q must have shape ({n}, 2) to match t, got {q.shape}")
    return t, q


def _show_desired_path(viewer: ArmViewer, q_des, n: int) -> None:
    """Draw the hand path of q_des (n, 2) rad, thinned to at most about 2000 points."""
    q_des = as_array("q_des", q_des, (2,))
    if q_des.shape != (n, 2):
        raise ValueError(f"q_des must have shape ({n}, 2) to match t, got {q_des.shape}")
    step = max(1, n // 2000)
    show_trace(viewer, hand_path(viewer.arm, q_des[::step]))


def _key_arm(frame, viewer: ArmViewer, data, gdata, q: np.ndarray) -> None:
    """Key the transforms of the URDF's visuals at posture q (2,) rad in one frame.

    ``data`` and ``gdata`` are Pinocchio data of the arm's model and of its
    visual model, reused across frames.
    """
    pv, model = viewer.pin_viz, viewer.arm.model
    pin.forwardKinematics(model, data, q)
    pin.updateGeometryPlacements(model, data, pv.visual_model, gdata)
    for gid, obj in enumerate(pv.visual_model.geometryObjects):
        frame[ROOT][pv.getViewerNodeName(obj, pin.GeometryType.VISUAL)].set_transform(
            gdata.oMg[gid].homogeneous
        )


def _key_muscles(
    frame,
    viewer: ArmViewer,
    muscles,
    points: list[np.ndarray],
    level: np.ndarray,
    colors: np.ndarray,
    radii: np.ndarray,
) -> None:
    """Key every muscle segment in one frame: visibility, transform, scale, colour.

    Args:
        points: per muscle, its path points (k, 3) m at this frame.
        level: (6,) levels; colors: (6, 3) RGB; radii: (6,) m, at this frame.
    """
    for i, (name, p) in enumerate(zip(muscles.names, points, strict=True)):
        used = p.shape[0] - 1
        for j in range(viewer._muscle_segments[name]):
            node = frame[ROOT][_muscle_node(name, j)]
            node.set_property("visible", "boolean", j < used)
            if j < used:
                T, length = _segment_transform(p[j], p[j + 1])
                r = float(radii[i])
                scale = [r, max(length, 1e-6), r]
            else:
                # Hidden, and collapsed onto the insertion so that the
                # interpolation towards a frame that shows it starts there.
                T, scale = mtf.translation_matrix(p[-1]), [1e-6, 1e-6, 1e-6]
            node.set_transform(T)
            node.set_property("scale", "vector3", scale)
            node["<object>"].set_property("material.color", "color", [float(c) for c in colors[i]])
            node["<object>"].set_property("renderOrder", "number", _render_order(level[i]))


def animate(
    viewer: ArmViewer,
    muscles,
    t,
    q,
    forces=None,
    *,
    activations=None,
    q_des=None,
    fps: float = 30.0,
    play: bool = True,
    repetitions: int = 1,
) -> Replay:
    """Send a recorded motion to meshcat as an animation (play, pause, scrub).

    The record is resampled at ``fps`` by linear interpolation in time; each
    frame keys the transforms of the URDF's visuals (Pinocchio's
    ``updateGeometryPlacements``) and, per muscle segment, its position,
    orientation, scale (length, thickness) and colour.

    Args:
        viewer: from ``show_arm``.
        muscles: a ``MuscleSet``.
        t: (N,) increasing sample times in s.
        q: (N, 2) postures in rad.
        forces: (N, 6) muscle tensions in N (level F / F_max), or
        activations: (N, 6) activations (level a); neither: all at 0.
        q_des: (N, 2) desired postures in rad: draws the hand's desired path.
        fps: frames per second of the animation.
        play: start playing at once (else paused at the first frame).
        repetitions: number of plays.

    Returns:
        the ``Replay`` (frames, postures, levels; ``endpoint_residual``).
    """
    t, q = _checked_record(t, q)
    n = t.size
    level, quantity = _levels(muscles, forces, activations, n)
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")

    n_frames = math.floor((t[-1] - t[0]) * fps + 1e-9) + 1
    times = t[0] + np.arange(n_frames) / fps
    qf = _resample(t, q, times)
    lf = _resample(t, level, times)
    colors = muscle_color(lf)
    radii = muscle_radius(lf)

    if q_des is not None:
        _show_desired_path(viewer, q_des, n)

    all_points = [_muscle_points(muscles, qk) for qk in qf]
    _ensure_muscle_objects(viewer, muscles, _segment_counts(muscles, *all_points))
    # The scene shows frame 0 without the animation too (paused page, or a
    # browser that connects before play).
    _draw_muscles(viewer, muscles, all_points[0], lf[0])
    display(viewer, qf[0])

    data = viewer.arm.model.createData()
    gdata = viewer.pin_viz.visual_model.createData()
    anim = Animation(default_framerate=fps)
    for k in range(n_frames):
        frame = anim.at_frame(viewer.vis, k)
        _key_arm(frame, viewer, data, gdata, qf[k])
        _key_muscles(frame, viewer, muscles, all_points[k], lf[k], colors[k], radii[k])
    viewer.vis.window.send(_SetAnimationAfterScene(anim, play=play, repetitions=repetitions))
    return Replay(
        animation=anim,
        t=times - t[0],
        q=qf,
        levels=lf,
        quantity=quantity,
        fps=float(fps),
        points=all_points,
    )


def show_result(viewer: ArmViewer, result, muscles, *, color_by: str | None = None,
                **kwargs) -> Replay:
    """``animate`` a ``biarticular.Result`` (t, q, q_des, forces, activations).

    Args:
        color_by: "force" (F / F_max), "activation" or, for a muscle-mode run,
            "excitation"; None: "activation" for a muscle-mode run (its
            activation states), "force" otherwise. A muscle-mode run also
            draws the legend of what the colour shows (``show_legend``).
        kwargs: passed to ``animate`` (fps, play, repetitions).
    """
    muscle_mode = getattr(result, "excitations", None) is not None
    if color_by is None:
        color_by = "activation" if muscle_mode else "force"
    if color_by == "excitation":
        if not muscle_mode:
            raise ValueError("color_by='excitation' needs a muscle-mode result "
                             "(Scenario.actuation='muscle'): this one has no excitations")
        replay = animate(viewer, muscles, result.t, result.q, q_des=result.q_des,
                         activations=result.excitations, **kwargs)  # fmt: skip
        replay.quantity = "excitation"
        show_legend(viewer, "excitation")
        return replay
    if color_by not in _LEVEL_LABEL:
        raise ValueError(f"color_by must be one of {sorted(_LEVEL_LABEL)}, got {color_by!r}")
    if color_by == "activation":
        undefined = int(np.isnan(np.asarray(result.activations, dtype=float)).sum())
        if undefined:
            raise ValueError(
                f"the result has {undefined} undefined activations (forces the Hill model "
                "cannot produce); colour by force instead"
            )
        levels = {"activations": result.activations}
    else:
        levels = {"forces": result.forces}
    replay = animate(viewer, muscles, result.t, result.q, q_des=result.q_des, **levels, **kwargs)
    if muscle_mode:
        show_legend(viewer, color_by)
    return replay


def load_result(path: str | Path):
    """``biarticular.Result.load`` with errors that say what is wrong with the file."""
    from ..simulation import Result

    path = Path(path)
    if not path.is_file():
        raise ViewerError(f"{path}: no such result file (write one with `biarticular simulate`)")
    if not zipfile.is_zipfile(path):
        raise ViewerError(
            f"{path}: not a biarticular result (expected an .npz written by `biarticular simulate`)"
        )
    try:
        return Result.load(path)
    except ModelError as exc:  # its messages name the file and the problem
        raise ViewerError(str(exc)) from exc
    except (KeyError, ValueError, OSError, TypeError, zipfile.BadZipFile) as exc:
        raise ViewerError(f"{path}: not a biarticular result ({exc})") from exc
