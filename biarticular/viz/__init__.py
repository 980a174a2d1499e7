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

Layout: ``server`` (the meshcat server process and the client that times
out), ``scene`` (``ArmViewer``, ``show_arm``, posture, camera, hand path and
traces), ``style`` (colour map, muscle radius, trace colour), ``muscles``
(drawing the muscles), ``legend`` (the legend panel), ``replay``
(animations of records and results). The package re-exports their public
names; the ``biarticular view`` command lives in ``biarticular.cli.view``.

``import biarticular`` does not import this package (nor meshcat): use
``import biarticular.viz``.
"""

from __future__ import annotations

# ``name as name``: public names that are not in ``__all__`` (the documented
# API), re-exported so that ``biarticular.viz.name`` keeps working.
from .legend import legend_png as legend_png
from .legend import show_legend as show_legend
from .muscles import show_muscles
from .replay import Replay, animate, show_result
from .replay import load_result as load_result
from .scene import REPLAY_NODE as REPLAY_NODE
from .scene import ROOT as ROOT
from .scene import ArmViewer, frame_camera, hand_path, show_arm, show_trace
from .scene import display as display
from .server import MeshcatServer, ViewerError
from .style import MUSCLE_RADIUS, muscle_color
from .style import TRACE_COLOR as TRACE_COLOR
from .style import muscle_radius as muscle_radius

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


def __getattr__(name: str):
    # Compatibility alias: the handler of `biarticular view` moved to the CLI
    # package, which sits above viz in the layering, so it is imported on
    # first access instead of at module level.
    if name == "cli_view":
        from ..cli.view import cli_view

        return cli_view
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
