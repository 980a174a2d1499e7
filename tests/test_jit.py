"""How kernels are compiled and cached (biarticular._jit).

numba re-checks only the source file of the kernel it loads from its cache,
but our kernels inline kernels of other modules; the cache directory is
therefore named by a hash of every module of the package. These tests check
that an edit of any one module gives another directory, and that the kernels
are cached there.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import biarticular
from biarticular import _jit
from biarticular.adaptation import base_update
from biarticular.box_qp import dual_newton_kernel
from biarticular.muscle_kernel import one_posture_geometry
from biarticular.osim.path_kernel import path_rows
from biarticular.wrap_ellipsoid import ellipsoid_segment

PACKAGE = Path(biarticular.__file__).resolve().parent


def test_editing_any_module_changes_the_cache_directory(tmp_path):
    copy = tmp_path / "biarticular"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    tag = _jit._source_tag(copy)
    assert tag == _jit._source_tag(PACKAGE)
    assert tag.startswith(f"numba-{_jit.numba.__version__}-")
    # called / read by other files; a subpackage's module too
    for module in ("control.py", "zonotope.py", "wrapping.py", "distribution/pinv.py"):
        path = copy / module
        original = path.read_bytes()
        path.write_bytes(original + b"\n# an edit\n")
        assert _jit._source_tag(copy) != tag, module
        path.write_bytes(original)
        assert _jit._source_tag(copy) == tag


@pytest.mark.skipif(not hasattr(base_update, "py_func"), reason="NUMBA_DISABLE_JIT=1: no kernels")
def test_kernels_are_cached_in_the_hashed_directory():
    directory = _jit.cache_dir()
    assert directory is not None and directory.name == _jit._source_tag()
    for kernel in (base_update, dual_newton_kernel, one_posture_geometry, path_rows,
                   ellipsoid_segment):
        # numba's FunctionCache keeps the locator's path (private, but the point here)
        assert Path(kernel._cache._cache_path).resolve().is_relative_to(directory.resolve())


def test_entry_point_runs_the_declared_signature_and_falls_back_without_jit():
    """EntryPoint: the first call compiles the declared signature (not the argument's
    own types: a strided view runs the any-layout code), later calls reuse it; a kernel
    that is a plain function (NUMBA_DISABLE_JIT) is called as it is."""
    import numba
    import numpy as np

    def total(x) -> float:
        s = 0.0
        for k in range(x.shape[0]):
            s += x[k]
        return s

    kernel = numba.njit(total)
    entry = _jit.EntryPoint(kernel, numba.float64(numba.float64[:]))
    x = np.arange(6.0)[::2]  # a strided view: 0 + 2 + 4
    assert entry.call(x) == 6.0
    assert [str(s) for s in kernel.signatures] == ["(Array(float64, 1, 'A', False, aligned=True),)"]
    assert entry.call(np.ones(3)) == 3.0 and len(kernel.signatures) == 1
    plain = _jit.EntryPoint(total, numba.float64(numba.float64[:]))
    assert plain.call(x) == 6.0 and plain.call is total
