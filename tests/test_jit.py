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
    for kernel in (base_update, dual_newton_kernel, one_posture_geometry):
        # numba's FunctionCache keeps the locator's path (private, but the point here)
        assert Path(kernel._cache._cache_path).resolve().is_relative_to(directory.resolve())
