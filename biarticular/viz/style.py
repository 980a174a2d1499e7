"""The drawing's style: the colour and radius a muscle level in [0, 1] is drawn
with, the names of the quantities a level encodes, and the trace's colour.

A level x in [0, 1] is the muscle force over its maximum, ``F / F_max``
(default), or the activation. The colour is the "plasma" colour map (dark
blue at 0, magenta at 0.5, yellow at 1), the radius grows linearly from
``MUSCLE_RADIUS[0]`` to ``MUSCLE_RADIUS[1]``.
"""

from __future__ import annotations

import numpy as np

from .._validation import as_array

#: Muscle radius (m) at level 0 and at level 1 (force = F_max or activation = 1).
MUSCLE_RADIUS = (0.004, 0.012)
#: Colour of the hand's desired path (RGB in [0, 1]).
TRACE_COLOR = (0.0, 0.62, 0.25)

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

#: The quantity a level encodes -> its label in the legend.
_LEVEL_LABEL = {"force": "muscle force F / F_max", "activation": "muscle activation a",
                "excitation": "muscle excitation u"}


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


def _color_int(rgb: np.ndarray) -> int:
    """meshcat's integer colour 0xRRGGBB of an RGB (3,) in [0, 1]."""
    r, g, b = (round(255 * float(c)) for c in rgb)
    return (r << 16) | (g << 8) | b
