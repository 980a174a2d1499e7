"""Compiled kernels: numba's ``njit`` with the project's settings (private).

Why numba (a runtime dependency since the control loop's speed targets,
docs/control.md#speed): once per control period the loop evaluates small float
computations (six wrapped muscle paths, the 2-D dual Newton solve of the force
QP, a five-parameter least-squares update) whose numpy or plain-Python cost is
almost all interpreter overhead, about 100 us a step, while compiled they take
about a microsecond each. numba ships binary wheels (no compiler at install
time) and compiles a kernel on its first call; the machine code is cached on
disk, so only the first run on a machine pays for the compilation (about 15 s
for every kernel a simulation uses, on a 2-core machine; loading them from the
cache takes about 0.6 s).

Settings, and why:

* no ``fastmath``: IEEE arithmetic, so a kernel gives the numbers of the numpy
  reference it mirrors to round-off, and NaN / inf are never assumed away (a
  diverging run must still be detected);
* numba's default ``error_model="python"``: a division by zero raises
  ``ZeroDivisionError`` as the plain-Python code did, instead of returning inf;
* ``cache=True`` in a directory named by a hash of *all* of the package's
  sources (``cache_dir()``). numba alone checks only the file of the kernel
  it loads, but a kernel inlines the kernels it calls from other modules
  (``adaptation``'s control step calls ``control``'s, ``box_qp``'s solver
  calls ``zonotope``'s) and freezes module constants: editing any module must
  invalidate every cached kernel, and a new directory does.

Calling a kernel from Python goes through numba's dispatcher, which types every
argument (about 60-100 ns an array) to pick the compiled version. The
single-state fast paths, whose whole budget is a few hundred ns, call
``EntryPoint``: the machine code of one declared signature, compiled (or
loaded from the cache) on its first call, then called with no typing at all.
The caller must pass exactly the declared types (it tests them first: an
ndarray of the dtype and number of dimensions declared), because nothing
after that checks them.

Each kernel lives in the module of its concept (muscle paths in ``muscles``,
the QP in ``box_qp``, ...); this module only fixes how they are compiled. Set
the environment variable ``NUMBA_DISABLE_JIT=1`` to run every kernel as plain
Python (for a debugger or coverage).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path
from typing import TypeVar

import numba

F = TypeVar("F", bound=Callable)

# ``parallel_kernel``'s threading layer, unless the user chose one (its docstring says why).
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER = "forksafe"

_PACKAGE = Path(__file__).resolve().parent
_PREFIX = "numba-"


def _source_tag(package: Path = _PACKAGE) -> str:
    """numba's version and a hash of every module of ``package`` and its subpackages
    (their paths and bytes; ``__pycache__`` holds no sources)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(path.relative_to(package).as_posix().encode())
        digest.update(path.read_bytes())
    return f"{_PREFIX}{numba.__version__}-{digest.hexdigest()[:16]}"


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


@lru_cache(maxsize=1)
def cache_dir() -> Path | None:
    """The kernel cache of this source tree, or None (no writable place: no cache).

    ``<base>/numba-<numba version>-<source hash>``, where base is
    ``$NUMBA_CACHE_DIR`` if set, else the package's ``__pycache__``, else
    ``$XDG_CACHE_HOME/biarticular`` (``~/.cache/biarticular``). Directories of
    other source trees under the same base are removed when a new one is made
    (they can never be loaded again).
    """
    user = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    bases = [Path(p) for p in (os.environ.get("NUMBA_CACHE_DIR"),) if p]
    bases += [_PACKAGE / "__pycache__", Path(user) / "biarticular"]
    tag = _source_tag()
    for base in bases:
        target = base / tag
        fresh = not target.exists()
        if _writable(target):
            if fresh:
                for old in base.glob(_PREFIX + "*"):
                    if old != target and old.is_dir():
                        shutil.rmtree(old, ignore_errors=True)
            return target
    return None


class EntryPoint:
    """One signature of a kernel, called without numba's per-call typing.

    ``EntryPoint(kernel, signature).call(*args)`` runs ``kernel``'s machine
    code for ``signature`` (a ``numba`` signature, e.g.
    ``boolean(float64[:], float64[:, ::1])``): the first call compiles it (or
    loads it from the cache) through ``kernel.compile`` and keeps the
    compiled function as ``call``. The arguments are converted as that
    signature says and never checked: an ndarray of another dtype or number of
    dimensions is read as if it had the declared ones. Declare 1-D inputs
    ``float64[:]`` (any layout: a strided view is read through its strides) and
    test ``type(x) is np.ndarray``, ``x.dtype`` and ``x.ndim`` before the call.
    """

    __slots__ = ("_kernel", "_signature", "call")

    def __init__(self, kernel, signature) -> None:
        self._kernel, self._signature = kernel, signature
        self.call = self._compile_and_call

    def _compile_and_call(self, *args):
        # NUMBA_DISABLE_JIT=1 leaves the kernel a plain function, without ``compile``
        compile_ = getattr(self._kernel, "compile", None)
        compiled = compile_(self._signature) if compile_ is not None else None
        # numba returns the compiled function; if a version does not, the kernel itself
        # (the dispatcher: same values, with its typing cost) is the fallback
        self.call = compiled if callable(compiled) else self._kernel
        return self.call(*args)


def kernel(fn: F) -> F:
    """``numba.njit``: compile ``fn`` in nopython mode on its first call, cached in
    ``cache_dir()`` (module docstring)."""
    return _njit(fn)


def parallel_kernel(fn: F) -> F:
    """``kernel`` with ``parallel=True``: its ``numba.prange`` loops run on numba's
    threads (``numba.set_num_threads`` limits them, ``NUMBA_NUM_THREADS`` caps them).

    The threading layer is chosen at the first parallel call, for the whole
    process. Unless the user chose one (``NUMBA_THREADING_LAYER``), this module
    asks numba for a fork-safe one: numba otherwise takes GNU OpenMP when
    libgomp is present, and a child forked after an OpenMP region (the process
    pool of a sweep, any ``multiprocessing`` "fork") is killed at its first
    parallel call ("fork() called from a process already using GNU OpenMP").
    """
    return _njit(fn, parallel=True)


def _njit(fn, **options):
    directory = cache_dir()
    if directory is None:
        return numba.njit(**options)(fn)
    # numba's locator reads the cache directory when the kernel is declared.
    previous = numba.config.CACHE_DIR
    numba.config.CACHE_DIR = str(directory)
    try:
        return numba.njit(cache=True, **options)(fn)
    finally:
        numba.config.CACHE_DIR = previous
