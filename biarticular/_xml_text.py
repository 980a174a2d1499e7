"""Numbers and elements of the XML model files biarticular writes (OpenSim .osim, MJCF).

Both engines read numbers from text: each float is written with ``repr`` (the
shortest text that reads back to the same double), so a file loses nothing
of the model it holds.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np


def num(x: float) -> str:
    """A float with round-trip precision (repr), "0" for zero."""
    x = float(x)
    return "0" if x == 0.0 else repr(x)


def vec(v) -> str:
    """An array (any shape) as space-separated ``num`` s, in C order."""
    return " ".join(num(x) for x in np.asarray(v, dtype=float).ravel())


def sub(parent: ET.Element, tag: str, text: str | None = None, **attrs: str) -> ET.Element:
    """A child element of ``parent`` with the attributes and, if given, the text."""
    el = ET.SubElement(parent, tag, attrs)
    if text is not None:
        el.text = text
    return el


def object_set(parent: ET.Element, tag: str, name: str) -> ET.Element:
    """An OpenSim set (``<tag name=...><objects/><groups/></tag>``); returns its objects."""
    s = sub(parent, tag, name=name)
    objs = sub(s, "objects")
    sub(s, "groups")
    return objs
