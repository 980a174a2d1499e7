"""``write_osim`` against OpenSim 4.6 as the independent engine.

For arm26 (tests/data/arm26.osim: a WeldJoint, two CustomJoints, wrap
cylinders and ellipsoids) and the two models built with OpenSim's API in
``osim_builders`` (PinJoints, a tilted axis, both muscle types, a wrap
cylinder), each written two ways:

* ``direct``: ``read_osim`` -> ``write_osim``;
* ``imported``: ``read_osim`` -> ``write_imported`` (URDF + muscle TOML) ->
  ``import_osim(toml)`` -> ``write_osim`` with the URDF's Pinocchio model;

OpenSim loads the written file, and on a 7^nq grid of the coordinate ranges
its mass matrix (``calcM``), gravity torque (``InverseDynamicsSolver`` at zero
speeds and accelerations, muscles not applying force) and every muscle's
``getLength`` (wraps included) equal those of OpenSim loading the ORIGINAL
file, both models walked through the same posture sequence (OpenSim caches
wrap points between postures). Then ``read_osim`` of the written file gives
the records ``read_osim`` gave of the original (every muscle property, the
wrap objects, bodies, joints, coordinates). Bad input leaves no file behind;
the CLI (``biarticular export OUT.osim --from MODEL``) runs in a subprocess.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from osim_builders import nine_muscle_arm, three_muscle_arm

from biarticular.errors import ModelError
from biarticular.osim import import_osim, read_imported, read_osim, write_imported
from biarticular.osim.osim_writer import osim_model_text, write_osim

osim = pytest.importorskip("opensim")
from opensim_reference import OpenSimArm  # noqa: E402 (needs opensim)

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT / "tests" / "data" / "arm26.osim"
GRID = 7
#: mass matrix and gravity torque, relative to their largest entry
DYNAMICS_RTOL = 1e-12
#: muscle lengths, m
LENGTH_TOL = 1e-9
#: unit axes re-normalized by read_osim (a unit vector divided by its norm)
AXIS_TOL = 1e-15


@pytest.fixture(scope="module")
def sources(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("sources")
    return {"arm26": ARM26, "three_muscle_arm": three_muscle_arm(d / "three_muscle_arm.osim"),
            "nine_muscle_arm": nine_muscle_arm(d / "nine_muscle_arm.osim")}


def _written(source: Path, route: str, directory: Path) -> Path:
    out = directory / f"{source.stem}_{route}.osim"
    original = read_osim(source)
    if route == "direct":
        return write_osim(original, out)
    _, toml = write_imported(original, directory / "imported")
    arm, _ = import_osim(toml)
    return write_osim(arm.osim, out, model=arm.model)


def _evaluate(arm: OpenSimArm, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M (n, n) kg m^2, g (n,) N m, lengths (muscles,) m) of OpenSim at ``q`` (n,) rad."""
    arm.set(q)
    return arm.mass_matrix(), arm.gravity_torque(), arm.lengths()


def _grid(path: Path) -> list[tuple[float, ...]]:
    model = read_osim(path)
    return list(itertools.product(*[np.linspace(*c.range, GRID) for c in model.coordinates]))


def _worst(original: Path, written: Path) -> dict[str, float]:
    ref, new = OpenSimArm(original), OpenSimArm(written)
    assert [c.getName() for c in new.coords] == [c.getName() for c in ref.coords]
    assert [m.getName() for m in new.muscles] == [m.getName() for m in ref.muscles]
    worst = dict(M=0.0, g=0.0, L=0.0)
    for q in _grid(original):  # the same posture sequence for both models
        m_ref, g_ref, l_ref = _evaluate(ref, q)
        m, g, lengths = _evaluate(new, q)
        worst["M"] = max(worst["M"], np.abs(m - m_ref).max() / np.abs(m_ref).max())
        worst["g"] = max(worst["g"], np.abs(g - g_ref).max() / max(np.abs(g_ref).max(), 1e-300))
        worst["L"] = max(worst["L"], np.abs(lengths - l_ref).max())
    return worst


MODELS = ["arm26", "three_muscle_arm", "nine_muscle_arm"]


@pytest.mark.parametrize("route", ["direct", "imported"])
@pytest.mark.parametrize("name", MODELS)
def test_opensim_agrees_with_the_original(sources, tmp_path, name, route):
    written = _written(sources[name], route, tmp_path)
    worst = _worst(sources[name], written)
    print(f"{name} {route}: {GRID}^nq grid, M {worst['M']:.2g} rel, g {worst['g']:.2g} rel, "
          f"L {worst['L']:.2g} m")
    assert worst["M"] <= DYNAMICS_RTOL
    assert worst["g"] <= DYNAMICS_RTOL
    assert worst["L"] <= LENGTH_TOL


def test_wrapped_lengths_do_not_depend_on_the_posture_order():
    """What OpenSim's wrap-point cache does on arm26's grid: the same lengths walked
    forwards and backwards (so comparing along one sequence hides nothing here)."""
    grid = _grid(ARM26)
    forwards, backwards = OpenSimArm(ARM26), OpenSimArm(ARM26)
    ahead = {q: _evaluate(forwards, q)[2] for q in grid}
    behind = {q: _evaluate(backwards, q)[2] for q in grid[::-1]}
    assert max(np.abs(ahead[q] - behind[q]).max() for q in grid) <= LENGTH_TOL


# ------------------------------------------------------------------ the records
def _assert_same(a, b, where: str, skip=(), axis_tol: float = 0.0) -> None:
    """Records equal field by field (arrays exactly, or within ``axis_tol`` for
    fields named ``axis``), naming the first difference."""
    if dataclasses.is_dataclass(a):
        assert type(a) is type(b), where
        for f in dataclasses.fields(a):
            if f.name not in skip:
                _assert_same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}",
                             skip, axis_tol)
    elif isinstance(a, tuple):
        assert len(a) == len(b), f"{where}: {len(a)} != {len(b)}"
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            _assert_same(x, y, f"{where}[{k}]", skip, axis_tol)
    elif isinstance(a, np.ndarray):
        tol = axis_tol if where.endswith(".axis") else 0.0
        np.testing.assert_allclose(b, a, rtol=0, atol=tol, err_msg=where)
    elif hasattr(a, "items"):
        assert dict(a) == dict(b), where
    else:
        assert a == b, f"{where}: {a!r} != {b!r}"


@pytest.mark.parametrize("name", MODELS)
def test_records_survive_the_round_trip(sources, tmp_path, name):
    original = read_osim(sources[name])
    again = read_osim(write_osim(original, tmp_path / "w.osim"))
    for field in ("name", "credits", "bodies", "coordinates", "muscles", "wrap_objects"):
        _assert_same(getattr(original, field), getattr(again, field), field,
                     skip=("frame",))  # path points are written on their bodies
    np.testing.assert_array_equal(again.gravity, original.gravity)
    for j, k in zip(original.joints, again.joints, strict=True):
        assert (j.name, j.type, j.coordinates) == (k.name, k.type, k.coordinates)
        for f, g in ((j.parent, k.parent), (j.child, k.child)):
            assert f.body == g.body
            np.testing.assert_array_equal(g.translation, f.translation)
            np.testing.assert_array_equal(g.orientation, f.orientation)
        _assert_same(j.spatial_transform, k.spatial_transform, f"joint {j.name}",
                     axis_tol=AXIS_TOL)
    # every muscle property read, one by one
    for m, n in zip(original.muscles, again.muscles, strict=True):
        assert dict(n.properties) == dict(m.properties) and m.properties, m.name
        assert dict(n.flags) == dict(m.flags) and dict(n.options) == dict(m.options), m.name


@pytest.mark.parametrize("name", MODELS)
def test_records_survive_the_imported_files(sources, tmp_path, name):
    original = read_osim(sources[name])
    _, toml = write_imported(original, tmp_path / "imported")
    model, imported = read_imported(toml)
    again = read_osim(write_osim(imported, tmp_path / "w.osim", model=model))
    for field in ("name", "credits", "muscles", "wrap_objects"):
        _assert_same(getattr(original, field), getattr(again, field), field, skip=("frame",))
    _assert_same(original.coordinates, again.coordinates, "coordinates", skip=("joint",))
    # the bodies, then the massless links between a rotation and a child offset frame
    _assert_same(original.bodies, again.bodies[:len(original.bodies)], "bodies")
    assert all(b.mass == 0.0 and not b.inertia.any() for b in again.bodies[len(original.bodies):])
    np.testing.assert_array_equal(again.gravity, original.gravity)


def test_the_document_names_its_source():
    text = osim_model_text(read_osim(ARM26))
    assert text.startswith('<?xml version="1.0" encoding="UTF-8" ?>\n<!-- Written by biarticular')
    assert str(ARM26) in text.splitlines()[1]
    assert '<OpenSimDocument Version="40600">' in text


# ------------------------------------------------------------------ bad input
def _left(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_not_a_model(tmp_path):
    target = tmp_path / "out.osim"
    with pytest.raises(TypeError, match=r"OsimModel.*got str"):
        write_osim("tests/data/arm26.osim", target)
    with pytest.raises(TypeError, match="path must be a str or a Path, got int"):
        write_osim(read_osim(ARM26), 3)
    assert _left(tmp_path) == []


def test_an_existing_file_is_kept(tmp_path):
    target = tmp_path / "out.osim"
    target.write_text("keep me")
    expected = re.escape(str(target)) + r".*already exists.*overwrite=True"
    with pytest.raises(FileExistsError, match=expected):
        write_osim(read_osim(ARM26), target)
    assert target.read_text() == "keep me" and _left(tmp_path) == ["out.osim"]
    write_osim(read_osim(ARM26), target, overwrite=True)
    assert read_osim(target).name == "arm26" and _left(tmp_path) == ["out.osim"]


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="needs POSIX permissions that bind (not root)")
def test_an_unwritable_directory(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    target = locked / "out.osim"
    try:
        expected = re.escape(f"{target}: cannot write the OpenSim model")
        with pytest.raises(PermissionError, match=expected):
            write_osim(read_osim(ARM26), target)
        assert not target.exists() and _left(locked) == []
    finally:
        locked.chmod(0o700)


def test_a_directory_that_refuses_files(tmp_path, monkeypatch):
    """What the system says of a read-only directory (even to root): mkstemp refused."""
    import biarticular._files as files

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(files.tempfile, "mkstemp", refuse)
    target = tmp_path / "out.osim"
    expected = re.escape(f"{target}: cannot write the OpenSim model: {tmp_path}: cannot write")
    with pytest.raises(PermissionError, match=expected):
        write_osim(read_osim(ARM26), target)
    monkeypatch.undo()
    assert _left(tmp_path) == []


def test_a_file_as_directory(tmp_path):
    (tmp_path / "file").write_text("")
    target = tmp_path / "file" / "out.osim"
    with pytest.raises(NotADirectoryError, match=re.escape(f"{target}: cannot write")):
        write_osim(read_osim(ARM26), target)
    assert _left(tmp_path) == ["file"]


def test_a_missing_directory(tmp_path):
    target = tmp_path / "nowhere" / "out.osim"
    with pytest.raises(FileNotFoundError, match=re.escape(str(target)) + ".*does not exist"):
        write_osim(read_osim(ARM26), target)
    assert _left(tmp_path) == []


def test_an_imported_model_needs_its_pinocchio_model(tmp_path):
    _, toml = write_imported(read_osim(ARM26), tmp_path / "imported")
    _, imported = read_imported(toml)
    target = tmp_path / "out.osim"
    with pytest.raises(ModelError, match=r"no joints.*read_imported"):
        write_osim(imported, target)
    with pytest.raises(TypeError, match=r"pinocchio\.Model, got dict"):
        write_osim(imported, target, model={})
    assert not target.exists()


def test_a_wrap_object_on_no_body_is_refused(tmp_path):
    original = read_osim(ARM26)
    wrap = dataclasses.replace(original.wrap_objects[0], body="nobody")
    bad = dataclasses.replace(original, wrap_objects=(wrap,) + original.wrap_objects[1:])
    target = tmp_path / "out.osim"
    with pytest.raises(ModelError, match="wrap object 'TRIlongglen': body 'nobody'"):
        write_osim(bad, target)
    assert not target.exists()


# ------------------------------------------------------------------ the command line
def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "biarticular", "export", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=300)


def test_cli_exports_an_osim_and_an_imported_toml(tmp_path):
    _, toml = write_imported(read_osim(ARM26), tmp_path / "imported")
    for source, out in ((ARM26, tmp_path / "a.osim"), (toml, tmp_path / "b.osim")):
        run = _cli(str(out), "--from", str(source), cwd=tmp_path)
        assert run.returncode == 0, run.stderr
        assert f"wrote {out}" in run.stdout and "6 muscles" in run.stdout
        worst = _worst(ARM26, out)
        assert max(worst["M"], worst["g"]) <= DYNAMICS_RTOL and worst["L"] <= LENGTH_TOL
    # an existing OUT: refused without --force, replaced with it
    run = _cli(str(tmp_path / "a.osim"), "--from", str(ARM26), cwd=tmp_path)
    assert run.returncode == 1 and "a.osim: already exists" in run.stderr
    run = _cli(str(tmp_path / "a.osim"), "--from", str(ARM26), "--force", cwd=tmp_path)
    assert run.returncode == 0, run.stderr


@pytest.mark.parametrize("extra, message", [
    (["--preset", "paper"], "--preset describe the planar arm"),
    (["--muscles", "m.toml"], "--muscles describe the planar arm"),
    (["--urdf", "a.urdf"], "--urdf describe the planar arm"),
])
def test_cli_refuses_arm_options_with_from(tmp_path, extra, message):
    out = tmp_path / "a.osim"
    run = _cli(str(out), "--from", str(ARM26), *extra, cwd=tmp_path)
    assert run.returncode == 1 and message in run.stderr, run.stderr
    assert not out.exists()


def test_cli_refuses_wraps_for_an_osim_output(tmp_path):
    """--wraps chooses an MJCF file's wraps (tests/test_export_mjcf_imported.py); OpenSim
    keeps every wrap, so with an .osim OUT it is refused and nothing is written."""
    out = tmp_path / "a.osim"
    run = _cli(str(out), "--from", str(ARM26), "--wraps", "none", cwd=tmp_path)
    assert run.returncode == 1
    assert "--wraps is for an MJCF (.xml) OUT" in run.stderr
    assert not out.exists()
