"""The legend: a textured panel in the scene with the colour bar and the trace's key.

The panel is a PNG drawn with Pillow (which meshcat itself depends on): the
colour bar of the quantity a level encodes, with its ticks, and the colour of
the hand's desired path. Being part of the scene, it appears in the live
viewer and in the offline page alike.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING

import numpy as np

from ._meshcat import mg
from .style import _LEVEL_LABEL, TRACE_COLOR, muscle_color

if TYPE_CHECKING:
    from .scene import ArmViewer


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
