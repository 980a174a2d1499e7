"""meshcat visual inspection: the arm, its muscles and replays of simulations.

Everything goes through two real components: ``pinocchio.visualize.MeshcatVisualizer``
places the URDF's visuals (cylinders, box, sphere) from Pinocchio's forward
kinematics, and a meshcat server (started here, or an existing one) serves the
scene to a browser.

Drawing conventions:

* Each muscle is a chain of straight segments between its path points
  (``MuscleSet.path_points(q)``, origin first). A segment is a unit cylinder
  (meshcat's ``Cylinder(1, 1)``, along its local y) placed at the segment's
  middle, turned so that local y runs from point a to point b and scaled by
  (r, |b - a|, r). meshcat animations key transforms and a few properties, not
  line vertices, so this is what lets muscles move, stretch and change colour
  during a replay.
* Colour and thickness encode a level x in [0, 1]: the muscle force over its
  maximum, ``F / F_max`` (default), or the activation. The colour is the
  "plasma" colour map (dark blue at 0, magenta at 0.5, yellow at 1), the radius
  grows linearly from ``MUSCLE_RADIUS[0]`` to ``MUSCLE_RADIUS[1]``. Muscles use
  an unlit material so that a pixel shows the mapped colour exactly.
* The legend is a textured panel in the scene (a PNG drawn with Pillow, which
  meshcat itself depends on): the colour bar with its ticks and quantity, and
  the trace's colour. Being part of the scene, it appears in the live viewer
  and in the offline page alike.
* The hand's desired path is a line through the hand positions of ``q_des``
  (Pinocchio's forward kinematics of the hand frame).
* The camera looks at the arm's workspace from the side the joint axes point
  to (from -y for our URDF), so that positive angles turn counter-clockwise.

``import biarticular`` does not import this module (nor meshcat): use
``import biarticular.viz``.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import math
import queue
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ._validation import as_array, as_vector
from .errors import ModelError

# meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated since pyzmq 17: the
# DeprecationWarning would reach users and fail strict (-W error) test runs.
# pinocchio.visualize imports meshcat inside try/except ImportError, so a
# warning turned into an error there would even hide meshcat altogether.
with warnings.catch_warnings():
    warnings.simplefilter("ignore", DeprecationWarning)
    warnings.simplefilter("ignore", PendingDeprecationWarning)
    import meshcat
    import meshcat.geometry as mg
    import meshcat.transformations as mtf
    import zmq
    from meshcat.animation import Animation
    from meshcat.commands import SetAnimation
    from pinocchio.visualize import MeshcatVisualizer

if TYPE_CHECKING:
    from .model import Arm

__all__ = [
    "MUSCLE_RADIUS",
    "ArmViewer",
    "MeshcatServer",
    "Replay",
    "ViewerError",
    "animate",
    "cli_view",
    "frame_camera",
    "hand_path",
    "muscle_color",
    "show_arm",
    "show_muscles",
    "show_result",
    "show_trace",
]

#: Muscle radius (m) at level 0 and at level 1 (force = F_max or activation = 1).
MUSCLE_RADIUS = (0.004, 0.012)
#: Colour of the hand's desired path (RGB in [0, 1]).
TRACE_COLOR = (0.0, 0.62, 0.25)
#: Root of everything biarticular draws in the meshcat tree.
ROOT = "biarticular"
#: Server-side node that stores the animation (see ``_SetAnimationAfterScene``).
REPLAY_NODE = "/meshcat/biarticular_replay"

# Samples of matplotlib's "plasma" colour map (Smith & van der Walt, CC0) at
# x = 0, 1/16, ..., 1; linear interpolation between them stays within 0.018
# of the full map, which tests/test_viz.py checks against matplotlib.
_PLASMA = np.array(
    [
        [0.050383, 0.029803, 0.527975],
        [0.193374, 0.018354, 0.590330],
        [0.299855, 0.009561, 0.631624],
        [0.399411, 0.000859, 0.656133],
        [0.494877, 0.011990, 0.657865],
        [0.584391, 0.068579, 0.632812],
        [0.665129, 0.138566, 0.585582],
        [0.736019, 0.209439, 0.527908],
        [0.798216, 0.280197, 0.469538],
        [0.853319, 0.351553, 0.413734],
        [0.901807, 0.425087, 0.359688],
        [0.942598, 0.502639, 0.305816],
        [0.973416, 0.585761, 0.251540],
        [0.991365, 0.675355, 0.198453],
        [0.993033, 0.771720, 0.154808],
        [0.974443, 0.874622, 0.144061],
        [0.940015, 0.975158, 0.131326],
    ]
)

_LEVEL_LABEL = {"force": "muscle force F / F_max", "activation": "muscle activation a"}


class ViewerError(RuntimeError):
    """The meshcat server or the data to show cannot be used.

    The message names the problem (port in use, server not answering, a file
    that is missing or not a biarticular result) and what to do about it.
    """


# --------------------------------------------------------------------------
# The meshcat server


_SERVER_CODE = """
import sys, warnings
warnings.simplefilter("ignore", DeprecationWarning)
from meshcat.servers.zmqserver import ZMQWebSocketBridge
zmq_url = sys.argv[1] or None
port = int(sys.argv[2]) if sys.argv[2] else None
bridge = ZMQWebSocketBridge(zmq_url=zmq_url, port=port)
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
try:
    bridge.run()
except KeyboardInterrupt:
    pass
"""


class MeshcatServer:
    """A meshcat server subprocess owned by this process.

    meshcat's own ``Visualizer()`` starts a server too, but cannot choose the
    web port, prints to stdout, blocks forever on a server that does not
    answer and leaves the process to an ``atexit`` hook. This class starts the
    same server (``meshcat.servers.zmqserver.ZMQWebSocketBridge``) with a
    timeout, a clear error when the port is taken, and ``close()`` (also on
    exit and as a context manager) that terminates it.

    Args:
        port: TCP port of the web page (http://127.0.0.1:port/static/); None
            for meshcat's default search from 7000.
        zmq_port: TCP port of the zmq socket that clients send commands to;
            None for meshcat's default search from 6000.
        timeout: seconds to wait for the server to report its URLs.

    Attributes:
        zmq_url: e.g. ``"tcp://127.0.0.1:6000"``.
        web_url: e.g. ``"http://127.0.0.1:7000/static/"``.
        proc: the ``subprocess.Popen`` of the server.

    Raises:
        ViewerError: the port is in use, or the server did not start.
    """

    def __init__(
        self, port: int | None = None, *, zmq_port: int | None = None, timeout: float = 30.0
    ):
        for name, value in (("port", port), ("zmq_port", zmq_port)):
            if value is not None and not (isinstance(value, int) and 0 < value < 65536):
                raise ValueError(f"{name} must be a TCP port number in 1..65535, got {value!r}")
        zmq_url = f"tcp://127.0.0.1:{zmq_port}" if zmq_port is not None else ""
        self._log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, "-u", "-c", _SERVER_CODE, zmq_url, "" if port is None else str(port)],
            stdout=subprocess.PIPE,
            stderr=self._log,
            stdin=subprocess.DEVNULL,
            # Its own session: a Ctrl-C in the terminal reaches us, and we stop it.
            start_new_session=True,
        )
        atexit.register(self.close)
        lines: queue.Queue[str | None] = queue.Queue()

        def read() -> None:
            assert self.proc.stdout is not None
            for raw in self.proc.stdout:
                lines.put(raw.decode("utf-8", "replace").strip())
            lines.put(None)

        threading.Thread(target=read, daemon=True).start()
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout
        while len(urls) < 2:
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                self.close()
                raise ViewerError(
                    f"the meshcat server did not start within {timeout:g} s"
                ) from None
            if line is None:
                self.proc.wait()
                message = self._failure(port, zmq_port)
                self.close()
                raise ViewerError(message)
            key, _, value = line.partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    def _failure(self, port: int | None, zmq_port: int | None) -> str:
        self._log.seek(0)
        log = self._log.read().decode("utf-8", "replace")
        if "Address already in use" in log or "Errno 98" in log or "EADDRINUSE" in log:
            which = []
            if port is not None:
                which.append(f"web port {port}")
            if zmq_port is not None:
                which.append(f"zmq port {zmq_port}")
            what = " or ".join(which) or "a port"
            return (
                f"cannot start a meshcat server: {what} is already in use; choose another "
                "with --port, or connect to the running server with --url tcp://127.0.0.1:PORT"
            )
        last = log.strip().splitlines()[-1] if log.strip() else "no output"
        return f"the meshcat server exited with status {self.proc.returncode}: {last}"

    @property
    def running(self) -> bool:
        """True while the server process is alive."""
        return self.proc.poll() is None

    def close(self) -> None:
        """Terminate the server (SIGTERM, then SIGKILL after 5 s) and reap it."""
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        self._log.close()
        atexit.unregister(self.close)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class _Window(meshcat.visualizer.ViewerWindow):
    """meshcat's client window on a server that ``_connect`` checked.

    meshcat's own ``ViewerWindow`` prints the URL, opens a second socket and
    leaves the first unclosed, and waits forever for replies; this one keeps
    one socket with send/receive timeouts and can be closed.
    """

    def __init__(self, zmq_url: str, web_url: str, timeout_ms: int) -> None:
        self.server_proc = None
        self.zmq_url = zmq_url
        self.web_url = web_url
        self.zmq_socket = self.context.socket(zmq.REQ)
        for option, value in (
            (zmq.RCVTIMEO, timeout_ms),
            (zmq.SNDTIMEO, timeout_ms),
            (zmq.LINGER, 0),
        ):
            self.zmq_socket.setsockopt(option, value)
        self.zmq_socket.connect(zmq_url)

    def close(self) -> None:
        self.zmq_socket.close(linger=0)


def _connect(zmq_url: str, timeout: float) -> meshcat.Visualizer:
    """A ``meshcat.Visualizer`` on an existing server, after checking it answers.

    meshcat's client would block forever in ``recv`` on a silent URL; a probe
    socket with a receive timeout turns that into a clear error, and the
    client's own socket gets the same timeout for every later command.
    """
    if not isinstance(zmq_url, str) or not zmq_url.startswith(("tcp://", "ipc://")):
        raise ValueError(
            "url must be the zmq URL of a meshcat server, e.g. tcp://127.0.0.1:6000, "
            f"got {zmq_url!r}"
        )
    ms = int(timeout * 1000)
    context = zmq.Context.instance()
    probe = context.socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, ms)
    probe.setsockopt(zmq.SNDTIMEO, ms)
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        reply = probe.recv().decode("utf-8", "replace")
    except zmq.ZMQError as exc:
        raise ViewerError(
            f"no meshcat server answers at {zmq_url} (waited {timeout:g} s); start one with "
            "`meshcat-server`, or leave out --url to let biarticular start its own"
        ) from exc
    finally:
        probe.close()
    if not reply.startswith("http"):
        raise ViewerError(f"{zmq_url} answered {reply[:60]!r}, which is not a meshcat server")
    return meshcat.Visualizer(window=_Window(zmq_url, reply, ms))


# --------------------------------------------------------------------------
# The arm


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
        """Write ``static_html(time)`` to ``path`` (creating its directory); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(self.static_html(time), encoding="utf-8")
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


# --------------------------------------------------------------------------
# Muscles


def muscle_color(level) -> np.ndarray:
    """RGB (..., 3) in [0, 1] of a level (...,) in [0, 1]: the "plasma" colour map.

    Levels outside [0, 1] are clipped (a pushing force of the pseudo-inverse
    distribution shows as 0, a force above F_max as 1).
    """
    x = np.clip(as_array("level", level), 0.0, 1.0)
    grid = np.linspace(0.0, 1.0, len(_PLASMA))
    return np.stack([np.interp(x, grid, _PLASMA[:, k]) for k in range(3)], axis=-1)


def muscle_radius(level) -> np.ndarray:
    """Radius (...,) in m of a muscle drawn at level (...,) (clipped to [0, 1])."""
    x = np.clip(as_array("level", level), 0.0, 1.0)
    return MUSCLE_RADIUS[0] + (MUSCLE_RADIUS[1] - MUSCLE_RADIUS[0]) * x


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


def _color_int(rgb: np.ndarray) -> int:
    r, g, b = (round(255 * float(c)) for c in rgb)
    return (r << 16) | (g << 8) | b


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


# --------------------------------------------------------------------------
# Legend


def legend_png(quantity: str = "force", *, width: int = 480, height: int = 200) -> bytes:
    """PNG bytes of the legend: the colour bar of ``quantity`` and the trace's key."""
    if quantity not in _LEVEL_LABEL:
        raise ValueError(f"legend must be one of {sorted(_LEVEL_LABEL)} or None, got {quantity!r}")
    from PIL import Image, ImageDraw, ImageFont

    img = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=24)
    except TypeError:  # Pillow < 10.1: a fixed bitmap font
        font = ImageFont.load_default()
    pad = 16
    draw.text((pad, 8), _LEVEL_LABEL[quantity] + " (colour, thickness)", fill=(0, 0, 0), font=font)
    x0, x1, y0, y1 = pad, width - pad, 44, 92
    colors = (255 * muscle_color(np.linspace(0.0, 1.0, x1 - x0))).round().astype(np.uint8)
    bar = np.repeat(colors[None, :, :], y1 - y0, axis=0)
    img.paste(Image.fromarray(bar, "RGB"), (x0, y0))
    draw.rectangle((x0, y0, x1 - 1, y1 - 1), outline=(0, 0, 0))
    for frac in (0.0, 0.5, 1.0):
        x = x0 + frac * (x1 - x0 - 1)
        draw.line((x, y1, x, y1 + 6), fill=(0, 0, 0), width=2)
        label = f"{frac:g}"
        w = draw.textlength(label, font=font)
        draw.text((min(max(x - w / 2, 0), width - w), y1 + 8), label, fill=(0, 0, 0), font=font)
    tr = tuple(round(255 * c) for c in TRACE_COLOR)
    draw.line((pad, 168, pad + 60, 168), fill=tr, width=5)
    draw.text((pad + 76, 156), "desired hand path", fill=(0, 0, 0), font=font)
    buf = io.BytesIO()
    img.save(buf, format="PNG")
    return buf.getvalue()


def show_legend(viewer: ArmViewer, quantity: str = "force") -> None:
    """Draw the legend panel beside the arm, facing the camera (``legend_png``)."""
    png = legend_png(quantity)
    arm = viewer.arm
    reach = arm.params.d1 + arm.params.d2
    w = 0.9 * reach
    h = w * 200 / 480
    # A thin box in the arm's plane, set back behind it (along -normal), in the
    # top-left corner of the default view, the corner the hand reaches least;
    # the texture on the face towards the camera reads left to right along e1.
    panel = mg.Box([w, h, 0.002])
    material = mg.MeshBasicMaterial(map=mg.ImageTexture(image=mg.PngImage(png)))
    viewer["legend"].set_object(panel, material)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = arm.e1, arm.e2, arm.normal
    corner = np.array([-1.5 * reach + w / 2, 1.12 * reach - h / 2])
    T[:3, 3] = arm.from_plane(corner) - 0.05 * arm.normal
    viewer["legend"].set_transform(T)


# --------------------------------------------------------------------------
# Replays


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
        q_des = as_array("q_des", q_des, (2,))
        if q_des.shape != (n, 2):
            raise ValueError(f"q_des must have shape ({n}, 2) to match t, got {q_des.shape}")
        step = max(1, n // 2000)
        show_trace(viewer, hand_path(viewer.arm, q_des[::step]))

    all_points = [_muscle_points(muscles, qk) for qk in qf]
    _ensure_muscle_objects(viewer, muscles, _segment_counts(muscles, *all_points))
    # The scene shows frame 0 without the animation too (paused page, or a
    # browser that connects before play).
    _draw_muscles(viewer, muscles, all_points[0], lf[0])
    display(viewer, qf[0])

    pv = viewer.pin_viz
    model, data = viewer.arm.model, viewer.arm.model.createData()
    gdata = pv.visual_model.createData()
    anim = Animation(default_framerate=fps)
    for k in range(n_frames):
        frame = anim.at_frame(viewer.vis, k)
        pin.forwardKinematics(model, data, qf[k])
        pin.updateGeometryPlacements(model, data, pv.visual_model, gdata)
        for gid, obj in enumerate(pv.visual_model.geometryObjects):
            frame[ROOT][pv.getViewerNodeName(obj, pin.GeometryType.VISUAL)].set_transform(
                gdata.oMg[gid].homogeneous
            )
        for i, (name, p) in enumerate(zip(muscles.names, all_points[k], strict=True)):
            used = p.shape[0] - 1
            for j in range(viewer._muscle_segments[name]):
                node = frame[ROOT][_muscle_node(name, j)]
                node.set_property("visible", "boolean", j < used)
                if j < used:
                    T, length = _segment_transform(p[j], p[j + 1])
                    r = float(radii[k, i])
                    scale = [r, max(length, 1e-6), r]
                else:
                    # Hidden, and collapsed onto the insertion so that the
                    # interpolation towards a frame that shows it starts there.
                    T, scale = mtf.translation_matrix(p[-1]), [1e-6, 1e-6, 1e-6]
                node.set_transform(T)
                node.set_property("scale", "vector3", scale)
                node["<object>"].set_property(
                    "material.color", "color", [float(c) for c in colors[k, i]]
                )
                node["<object>"].set_property("renderOrder", "number", _render_order(lf[k, i]))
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


def show_result(viewer: ArmViewer, result, muscles, *, color_by: str = "force", **kwargs) -> Replay:
    """``animate`` a ``biarticular.Result`` (t, q, q_des, forces, activations).

    Args:
        color_by: "force" (F / F_max) or "activation".
        kwargs: passed to ``animate`` (fps, play, repetitions).
    """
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
    return animate(viewer, muscles, result.t, result.q, q_des=result.q_des, **levels, **kwargs)


# --------------------------------------------------------------------------
# CLI


def load_result(path: str | Path):
    """``biarticular.Result.load`` with errors that say what is wrong with the file."""
    from .simulation import Result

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


def _scenario(spec: str):
    """``"paper"``: the paper's experiment with the controller that works in a
    sampled loop (``reproduce.paper_experiment``; the law as printed diverges
    within milliseconds), QP distribution, at 1 kHz, which is plenty for a
    30 frame/s replay; otherwise a scenario TOML file."""
    from .reproduce import paper_experiment
    from .scenario import Scenario

    if spec == "paper":
        return paper_experiment("qp", control_rate=1000.0)
    path = Path(spec)
    if not path.is_file():
        raise ViewerError(
            f"--scenario {spec!r}: neither 'paper' nor an existing scenario TOML file"
        )
    return Scenario.load(path)


def cli_view(args) -> int:
    """``biarticular view [RESULT.npz] [--scenario S] [--html FILE] [--port P] [--url U]``.

    Shows the arm and its muscles (no result), a saved result, or a scenario
    simulated first; prints the URL to open. With ``--html`` writes the
    offline page and exits; otherwise keeps its own server running until
    Ctrl-C (with ``--url`` the existing server keeps the scene and the command
    returns at once). Returns the exit status (1 with a message on stderr).
    """
    prog = "biarticular view"
    server: MeshcatServer | None = None
    viewer: ArmViewer | None = None
    try:
        result = None
        if args.result is not None and args.scenario is not None:
            raise ViewerError("give a result file or --scenario, not both")
        if args.result is not None:
            result = load_result(args.result)
        elif args.scenario is not None:
            from .simulation import simulate

            scenario = _scenario(args.scenario)
            print(f"{prog}: simulating scenario {args.scenario} ...", file=sys.stderr)
            result = simulate(scenario)
        if args.url is not None and args.port is not None:
            raise ViewerError(
                "--port starts a new server; --url connects to an existing one: give one"
            )

        if result is not None:
            arm = result.scenario.load_arm()
            muscles = result.scenario.load_muscles(arm)
        else:
            from .model import load_arm
            from .muscles import load_muscles

            arm = load_arm()
            muscles = load_muscles(arm)
        if args.url is None:
            server = MeshcatServer(args.port)
        viewer = show_arm(arm, url=args.url or server.zmq_url, legend="force")
        if result is not None:
            show_result(viewer, result, muscles, play=args.html is None)
        else:
            show_muscles(viewer, muscles, _rest_posture(arm))

        if args.html is not None:
            out = viewer.write_html(args.html)
            print(f"wrote {out}")
            return 0
        print(viewer.web_url)
        if server is None:
            print(f"{prog}: the scene is on the meshcat server at {args.url}", file=sys.stderr)
            return 0
        print(
            f"{prog}: serving at {viewer.web_url} (zmq {viewer.zmq_url}); Ctrl-C to stop",
            file=sys.stderr,
        )
        try:
            while server.running:
                time.sleep(0.5)
        except KeyboardInterrupt:
            return 0
        raise ViewerError(f"the meshcat server stopped (exit status {server.proc.returncode})")
    except (ViewerError, zmq.ZMQError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 1
    finally:
        if viewer is not None:
            viewer.close()
        if server is not None:
            server.close()


def _rest_posture(arm: Arm) -> np.ndarray:
    """A posture that shows every muscle: 30 deg shoulder, 60 deg elbow, within limits."""
    return np.clip(np.radians([30.0, 60.0]), arm.q_min, arm.q_max)
