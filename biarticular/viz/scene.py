"""The arm in the meshcat scene: the viewer, posture, camera, hand path and traces.

``show_arm`` loads the URDF's visuals (cylinders, box, sphere) with Pinocchio
and places them through ``pinocchio.visualize.MeshcatVisualizer`` from
Pinocchio's forward kinematics, on a meshcat server started here or an
existing one. Everything biarticular draws lives under the tree node ``ROOT``.

* The hand's desired path is a line through the hand positions of ``q_des``
  (Pinocchio's forward kinematics of the hand frame).
* The camera looks at the arm's workspace from the side the joint axes point
  to (from -y for our URDF), so that positive angles turn counter-clockwise.
"""

from __future__ import annotations

import contextlib
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .._files import write_text
from .._validation import as_array, as_vector
from ..errors import ModelError
from ._meshcat import MeshcatVisualizer, meshcat, mg, zmq
from .legend import show_legend
from .server import MeshcatServer, ViewerError, _connect
from .style import TRACE_COLOR, _color_int

if TYPE_CHECKING:
    from ..model import Arm

#: Root of everything biarticular draws in the meshcat tree.
ROOT = "biarticular"
#: Server-side node that stores the animation (see ``_SetAnimationAfterScene``).
REPLAY_NODE = "/meshcat/biarticular_replay"


@dataclass
class ArmViewer:
    """An arm shown in meshcat: the client, Pinocchio's visualizer, the server.

    Attributes:
        arm: the ``Arm`` shown.
        vis: the ``meshcat.Visualizer`` client.
        pin_viz: the ``pinocchio.visualize.MeshcatVisualizer`` holding the
            URDF's visual model.
        server: the ``MeshcatServer`` started for this viewer, or None when
            connected to an existing server (which then outlives the viewer).
        q: (2,) the posture last displayed (rad).
    """

    arm: Arm
    vis: meshcat.Visualizer
    pin_viz: MeshcatVisualizer
    server: MeshcatServer | None = None
    q: np.ndarray = field(default_factory=lambda: np.zeros(2))
    _muscle_segments: dict[str, int] = field(default_factory=dict)

    @property
    def web_url(self) -> str:
        """URL of the page to open in a browser."""
        return self.vis.url()

    @property
    def zmq_url(self) -> str:
        """zmq URL of the server (pass it as ``--url`` to draw into this viewer)."""
        return self.vis.window.zmq_url

    def __getitem__(self, path: str) -> meshcat.Visualizer:
        """The meshcat node ``biarticular/<path>``."""
        return self.vis[ROOT][path]

    def static_html(self, time: float | None = None) -> str:
        """A self-contained HTML page of the current scene (meshcat's ``static_html``).

        Args:
            time: if given, the page opens with the animation paused at this
                time (s) instead of playing it from the start; needs an
                animation from ``animate``.
        """
        html = self.vis.static_html()
        if time is not None:
            t = float(as_array("time", time))
            if t < 0:
                raise ValueError(f"time must be >= 0 s, got {t}")
            html = html.replace("</body>", _SEEK_SCRIPT.format(time=t) + "\n</body>", 1)
        return html

    def write_html(self, path: str | Path, time: float | None = None) -> Path:
        """Write ``static_html(time)`` to ``path`` (creating its directory); returns the path.

        Atomic: a temporary file beside ``path``, renamed over it when complete.

        Raises:
            ViewerError: ``path`` cannot be written (naming it and why).
        """
        path = Path(path)
        html = self.static_html(time)
        try:
            write_text(path, html)
        except OSError as exc:
            raise ViewerError(f"{path}: cannot write the HTML page: {exc}") from exc
        return path

    def close(self) -> None:
        """Close the client and terminate the server if this viewer started it."""
        with contextlib.suppress(zmq.ZMQError, AttributeError):
            self.vis.window.close()
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> ArmViewer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# In the offline page the scene's commands run asynchronously (fetch of data
# URLs), so the animation is seeked once the animator has its actions. play()
# activates the actions (a mixer ignores inactive ones), pause() stops the clock.
_SEEK_SCRIPT = """<script>
(function seek() {{
  if (typeof viewer === "undefined" || viewer.animator.actions.length === 0) {{
    setTimeout(seek, 50);
    return;
  }}
  viewer.animator.play();
  viewer.animator.pause();
  viewer.animator.seek({time});
  viewer.animator.display_progress({time});
}})();
</script>"""


def _visual_model(arm: Arm) -> pin.GeometryModel:
    """The URDF's visual geometry (Pinocchio), or a ``ModelError`` naming the file."""
    try:
        return pin.buildGeomFromUrdf(arm.model, str(arm.urdf_path), pin.GeometryType.VISUAL)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(
            f"{arm.urdf_path}: Pinocchio cannot read its visual geometry: {exc}"
        ) from exc


def show_arm(
    arm: Arm,
    q=None,
    *,
    url: str | None = None,
    port: int | None = None,
    timeout: float = 10.0,
    legend: str | None = "force",
    camera: bool = True,
) -> ArmViewer:
    """Show an arm in meshcat through ``pinocchio.visualize.MeshcatVisualizer``.

    Args:
        arm: the arm (its URDF's visuals are loaded with Pinocchio).
        q: (2,) posture in rad; default (0, 0).
        url: zmq URL of a running meshcat server; None to start a server
            owned by the returned viewer.
        port: web port of the started server (ignored with ``url``).
        timeout: seconds to wait for the server.
        legend: "force", "activation" or None: the legend panel to draw.
        camera: frame the camera on the arm (``frame_camera``).

    Returns:
        an ``ArmViewer``; close it (or use it as a context manager) to stop
        the server it started.

    Raises:
        ViewerError: the server cannot be started or does not answer.
    """
    q = np.zeros(2) if q is None else as_vector("q", q, 2)
    server = None
    if url is None:
        server = MeshcatServer(port, timeout=max(timeout, 30.0))
        url = server.zmq_url
    try:
        vis = _connect(url, timeout)
        visual_model = _visual_model(arm)
        pin_viz = MeshcatVisualizer(arm.model, None, visual_model)
        with warnings.catch_warnings():
            # pinocchio warns that meshcat 0.3.2 has no get_image; we never use it.
            warnings.simplefilter("ignore", UserWarning)
            pin_viz.initViewer(viewer=vis[ROOT])
            vis[ROOT].delete()
            vis[REPLAY_NODE].delete()
            pin_viz.loadViewerModel(rootNodeName="arm")
        viewer = ArmViewer(arm=arm, vis=vis, pin_viz=pin_viz, server=server)
        # A light background: the dark end of the colour map stays visible.
        vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        vis["/Background"].set_property("bottom_color", [0.80, 0.83, 0.88])
        display(viewer, q)
        if camera:
            frame_camera(viewer)
        if legend is not None:
            show_legend(viewer, legend)
    except BaseException:
        if server is not None:
            server.close()
        raise
    return viewer


def display(viewer: ArmViewer, q) -> None:
    """Place the arm's visuals at posture q (2,) rad (Pinocchio forward kinematics)."""
    q = as_vector("q", q, 2)
    viewer.pin_viz.display(q)
    viewer.q = q.copy()


def frame_camera(viewer: ArmViewer, *, distance: float | None = None) -> None:
    """Point the default camera at the world origin from the joint-axis side.

    meshcat's orbit controls always look at the world origin, which is the
    shoulder for our URDF; the camera sits ``distance`` (default 1.7 x the
    reach d1 + d2, so that the whole reach circle fits the 75 deg field of
    view) from it along the plane's normal, slightly raised. Also hides
    meshcat's grid and axes, which would cut through the plane of motion.
    """
    arm = viewer.arm
    reach = arm.params.d1 + arm.params.d2
    distance = 1.7 * reach if distance is None else float(distance)
    if not (math.isfinite(distance) and distance > 0):
        raise ValueError(f"distance must be a positive length in m, got {distance}")
    offset = distance * arm.normal + 0.05 * distance * np.array([0.0, 0.0, 1.0])
    if abs(arm.normal[2]) > 0.99:
        # A horizontal arm seen from above: meshcat's orbit controls keep z up
        # and need the view tilted away from it.
        offset = offset + 0.2 * distance * arm.e2
    # The camera node is in meshcat's "rotated" frame (three.js y up): world
    # (x, y, z) is (x, z, -y) there.
    viewer.vis["/Cameras/default"].set_transform(np.eye(4))
    viewer.vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
    )
    viewer.vis["/Grid"].set_property("visible", False)
    viewer.vis["/Axes"].set_property("visible", False)


def hand_path(arm: Arm, q) -> np.ndarray:
    """World positions (N, 3) in m of the hand for postures q (N, 2) rad.

    Uses Pinocchio's forward kinematics of ``arm.hand_frame``; for an arm
    without a hand frame, the point d2 along link 2 (``Arm.from_plane``).
    """
    q = as_array("q", q, (2,)).reshape(-1, 2)
    if arm.hand_frame is None:
        p = arm.params
        a1, a12 = q[:, 0], q[:, 0] + p.elbow_sign * q[:, 1]
        xy = np.stack(
            [p.d1 * np.cos(a1) + p.d2 * np.cos(a12), p.d1 * np.sin(a1) + p.d2 * np.sin(a12)],
            axis=-1,
        )
        return arm.from_plane(xy)
    data = arm.model.createData()
    fid = arm.model.getFrameId(arm.hand_frame)
    out = np.empty((q.shape[0], 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(arm.model, data, qk)
        out[k] = data.oMf[fid].translation
    return out


def show_trace(
    viewer: ArmViewer, points, *, name: str = "desired_hand_path", color=TRACE_COLOR
) -> None:
    """Draw a polyline through world points (N, 3) in m (e.g. ``hand_path``)."""
    points = as_array("points", points, (3,)).reshape(-1, 3)
    if points.shape[0] < 2:
        raise ValueError(f"points must hold at least 2 points, got {points.shape[0]}")
    rgb = as_array("color", color, (3,))
    viewer[f"traces/{name}"].set_object(
        mg.Line(
            mg.PointsGeometry(points.T.astype(np.float32)),
            mg.LineBasicMaterial(color=_color_int(rgb), linewidth=2.0),
        )
    )
