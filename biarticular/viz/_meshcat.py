"""meshcat and Pinocchio's meshcat visualizer, imported once with their import warnings silenced.

meshcat 0.3.2 imports zmq.eventloop.ioloop, deprecated since pyzmq 17: the
DeprecationWarning would reach users and fail strict (-W error) test runs.
pinocchio.visualize imports meshcat inside try/except ImportError, so a
warning turned into an error there would even hide meshcat altogether. The
other modules of ``biarticular.viz`` take these names from here, so that the
first import of meshcat always happens inside this block.
"""

from __future__ import annotations

import warnings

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

__all__ = ["Animation", "MeshcatVisualizer", "SetAnimation", "meshcat", "mg", "mtf", "zmq"]
