"""Compiled kernels: numba's ``njit`` with the project's settings (private).

Why numba (a runtime dependency since issue 4's speed goal): once per control
period the loop evaluates small float computations (six wrapped muscle paths,
the 2-D dual Newton solve of the force QP, a five-parameter least-squares
update) whose numpy or plain-Python cost is almost all interpreter overhead,
about 100 us a step, while compiled they take about a microsecond each. numba
ships binary wheels (no compiler at install time), compiles a kernel on its
first call and caches the machine code beside the source (``cache=True``), so
only the first run on a machine pays for the compilation (a few seconds).

Settings, and why:

* no ``fastmath``: IEEE arithmetic, so a kernel gives the numbers of the numpy
  reference it mirrors to round-off, and NaN / inf are never assumed away (a
  diverging run must still be detected);
* numba's default ``error_model="python"``: a division by zero raises
  ``ZeroDivisionError`` as the plain-Python code did, instead of returning inf.

Each kernel lives in the module of its concept (muscle paths in ``muscles``,
the QP in ``box_qp``, ...); this module only fixes how they are compiled. Set
the environment variable ``NUMBA_DISABLE_JIT=1`` to run every kernel as plain
Python (for a debugger or coverage).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

import numba

F = TypeVar("F", bound=Callable)


def kernel(fn: F) -> F:
    """``numba.njit(cache=True)``: compile ``fn`` in nopython mode on first call."""
    return numba.njit(cache=True)(fn)
