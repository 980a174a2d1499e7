"""An OpenSim model imported into our formats (URDF + muscle TOML) and loaded back.

References: the Pinocchio model ``osim_pinocchio_model`` builds from the
.osim itself (crba, rnea, generalized gravity, frame placements), the records
``read_osim`` reads from the .osim (muscles, wrap objects, coordinates,
bodies), and OpenSim 4.6's own mass matrix (``calcM``) of the .osim for the
written URDF.
"""

from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
from pathlib import Path
from types import MappingProxyType

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm26_with_constants

import biarticular
from biarticular.errors import ModelError
from biarticular.osim import (
    StraightPath,
    import_osim,
    osim_pinocchio_model,
    osim_urdf_text,
    read_imported,
    read_muscles_toml,
    read_osim,
    write_imported,
    write_muscles_toml,
)
from biarticular.urdf_reader import read_urdf_model

ROOT = Path(__file__).resolve().parents[1]
ARM26 = ROOT / "tests" / "data" / "arm26.osim"
#: crba, rnea, gravity (N m, kg m^2) and placements (m, rotation entries)
DYNAMICS_TOL = 1e-12


def straight(model, osim, muscle):
    return StraightPath(model, osim, muscle)


@pytest.fixture(scope="module")
def imported(tmp_path_factory):
    """(osim read from the .osim, its Pinocchio model, model and osim read back)."""
    osim = read_osim(ARM26)
    directory = tmp_path_factory.mktemp("imported")
    urdf, toml = write_imported(osim, directory)
    assert (urdf.name, toml.name) == ("arm26.urdf", "arm26_muscles.toml")
    model, back = read_imported(toml)
    return osim, osim_pinocchio_model(osim), model, back, toml


def _grid(osim, n: int) -> np.ndarray:
    axes = [np.linspace(*c.range, n) for c in osim.coordinates]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def compare_models(ref: pin.Model, got: pin.Model, bodies, postures, seed=0) -> dict:
    """Worst |difference| of crba, rnea (random v, a), gravity and body placements."""
    rng = np.random.default_rng(seed)
    dr, dg = ref.createData(), got.createData()
    worst = dict.fromkeys(("M", "rnea", "g", "p", "R"), 0.0)
    for q in postures:
        v, a = rng.normal(size=(2, ref.nv)) * 2.0
        worst["M"] = max(worst["M"], np.abs(pin.crba(ref, dr, q) - pin.crba(got, dg, q)).max())
        worst["rnea"] = max(worst["rnea"], np.abs(
            pin.rnea(ref, dr, q, v, a) - pin.rnea(got, dg, q, v, a)).max())
        worst["g"] = max(worst["g"], np.abs(pin.computeGeneralizedGravity(ref, dr, q)
                                            - pin.computeGeneralizedGravity(got, dg, q)).max())
        pin.framesForwardKinematics(ref, dr, q)
        pin.framesForwardKinematics(got, dg, q)
        for b in bodies:
            xr, xg = dr.oMf[ref.getFrameId(b)], dg.oMf[got.getFrameId(b)]
            worst["p"] = max(worst["p"], np.abs(xr.translation - xg.translation).max())
            worst["R"] = max(worst["R"], np.abs(xr.rotation - xg.rotation).max())
    return worst


def same_record(a, b, where="") -> None:
    """Field by field equality of frozen records (arrays exactly, mappings as dicts)."""
    assert type(a) is type(b), where
    if dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            same_record(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    elif isinstance(a, np.ndarray):
        assert a.shape == b.shape and np.array_equal(a, b), (where, a, b)
    elif isinstance(a, tuple):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            same_record(x, y, f"{where}[{k}]")
    elif isinstance(a, MappingProxyType):
        assert dict(a) == dict(b), where
    else:
        assert a == b, (where, a, b)


# --------------------------------------------------------------------------- round trip


def test_the_loaded_model_is_the_osim_model(imported):
    osim, ref, model, _, _ = imported
    assert list(model.names) == list(ref.names)
    assert model.nq == ref.nq == 2
    np.testing.assert_array_equal(model.gravity.linear, osim.gravity)
    worst = compare_models(ref, model, [b.name for b in osim.bodies], _grid(osim, 10))
    print(f"arm26 URDF vs osim_pinocchio_model, 10 x 10 grid: {worst}")
    assert max(worst.values()) < DYNAMICS_TOL, worst
    np.testing.assert_array_equal(model.lowerPositionLimit, ref.lowerPositionLimit)
    np.testing.assert_array_equal(model.upperPositionLimit, ref.upperPositionLimit)


def test_the_records_read_back_equal_the_osims(imported):
    osim, _, _, back, toml = imported
    for name in ("name", "credits", "gravity", "bodies", "coordinates", "muscles",
                 "wrap_objects", "other_forces"):
        same_record(getattr(osim, name), getattr(back, name), name)
    assert back.path == str(toml)
    assert back.joints == ()  # the kinematic tree is the URDF's


def test_the_muscle_set_from_the_files_is_the_osims(imported):
    osim, _, _, _, toml = imported
    arm_a, a = import_osim(ARM26, paths=straight)
    arm_b, b = import_osim(toml, paths=straight)
    assert arm_a.joint_names == arm_b.joint_names == ("r_shoulder_elev", "r_elbow_flex")
    np.testing.assert_array_equal(arm_b.q_min, [c.range[0] for c in osim.coordinates])
    np.testing.assert_array_equal(arm_b.q_max, [c.range[1] for c in osim.coordinates])
    assert arm_b.osim is b.osim
    for name in ("names", "types", "curves", "thelen_parameters", "passive_form"):
        assert getattr(a, name) == getattr(b, name), name
    for name in ("f_max", "optimal_fiber_length", "tendon_slack_length", "pennation_angle",
                 "max_contraction_velocity", "max_contraction_velocity_norm", "min_control",
                 "max_control"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    q = _grid(osim, 10)
    la, ra = a.lengths_and_moment_arms(q)
    lb, rb = b.lengths_and_moment_arms(q)
    k = a.names.index("BICshort")
    print(f"BICshort over 10 x 10: |dL| {np.abs(la[:, k] - lb[:, k]).max():.2g} m, "
          f"|dr| {np.abs(ra[:, k] - rb[:, k]).max():.2g} m; all straight paths: "
          f"{np.abs(la - lb).max():.2g}, {np.abs(ra - rb).max():.2g} m")
    assert np.abs(la[:, k] - lb[:, k]).max() <= 1e-15
    assert np.abs(ra[:, k] - rb[:, k]).max() <= 1e-15
    assert np.abs(la - lb).max() <= 1e-15 and np.abs(ra - rb).max() <= 1e-15
    assert np.abs(ra[:, k]).max() > 1e-3  # BICshort does act on the joints


def test_import_osim_is_exported_and_wraps_each_muscle_as_its_file_says(tmp_path):
    """By default every muscle gets its own path (``muscle_path``): wrapped where the
    file wraps it, straight otherwise; the same from the .osim and from the files."""
    from biarticular.osim import StraightPath, WrappedPath

    assert biarticular.import_osim is import_osim
    _, muscles = import_osim(ARM26)
    kinds = dict(zip(muscles.names, (type(p) for p in muscles.paths), strict=True))
    assert kinds["BICshort"] is StraightPath
    assert {k for n, k in kinds.items() if n != "BICshort"} == {WrappedPath}
    write_imported(read_osim(ARM26), tmp_path)
    _, again = import_osim(tmp_path / "arm26_muscles.toml")
    q = np.array([[0.3, 0.9], [1.2, 0.2], [-0.4, 1.9]])
    la, ra = muscles.lengths_and_moment_arms(q)
    lb, rb = again.lengths_and_moment_arms(q)
    np.testing.assert_array_equal(la, lb)
    np.testing.assert_array_equal(ra, rb)
    for i, p in enumerate(muscles.paths):
        # the length alone, without the complex-step rows of the moment arms
        np.testing.assert_allclose(la[:, i], p.lengths(q), rtol=0, atol=1e-15)


def test_the_written_urdf_mass_matrix_is_opensims(imported, tmp_path):
    """Independent reference: OpenSim 4.6's calcM of arm26 vs the URDF's crba."""
    opensim = pytest.importorskip("opensim")
    osim, _, _, _, toml = imported
    model = read_urdf_model(toml.with_name("arm26.urdf"), gravity=True)
    data = model.createData()
    om = opensim.Model(str(ARM26))
    state = om.initSystem()
    coords = [om.getCoordinateSet().get(i) for i in range(om.getCoordinateSet().getSize())]
    worst = 0.0
    for q in _grid(osim, 4):
        for c, v in zip(coords, q, strict=True):
            c.setValue(state, float(v), False)
        om.realizePosition(state)
        m = opensim.Matrix()
        om.getMatterSubsystem().calcM(state, m)
        ref = np.array([[m.get(i, j) for j in range(2)] for i in range(2)])
        got = pin.crba(model, data, q)
        got = np.triu(got) + np.triu(got, 1).T
        worst = max(worst, np.abs(got - ref).max() / np.abs(ref).max())
    print(f"URDF crba vs OpenSim calcM, 4 x 4 grid: {worst:.2g} relative")
    assert worst < 1e-9


# ----------------------------------------------------------------- other joint layouts


def _edit_two_coordinates(text: str) -> str:
    """arm26 whose shoulder's rotation3 carries a second coordinate."""
    start = text.index('<CustomJoint name="r_shoulder">')
    end = text.index("</CustomJoint>", start)
    block = text[start:end].replace("</Coordinate>\n", "</Coordinate>\n" + (
        '<Coordinate name="r_shoulder_rot"><default_value>0</default_value>'
        "<range>-0.8 0.6</range><clamped>false</clamped><locked>false</locked>"
        "</Coordinate>\n"), 1)
    at = block.index('<TransformAxis name="rotation3">')
    tail = block[at:].replace("<coordinates></coordinates>",
                              "<coordinates>r_shoulder_rot</coordinates>", 1)
    tail = re.sub(r'<Constant name="function">\s*<value>0</value>\s*</Constant>',
                  '<LinearFunction name="function"><coefficients> 1 0</coefficients>'
                  "</LinearFunction>", tail, count=1)
    return text[:start] + block[:at] + tail + text[end:]


def _edit_pin_joint(text: str) -> str:
    """arm26 whose elbow is a PinJoint with a rotated parent frame."""
    start = text.index('<CustomJoint name="r_elbow">')
    end = text.index("</CustomJoint>", start) + len("</CustomJoint>")
    block = re.sub(r"<SpatialTransform>.*</SpatialTransform>", "", text[start:end], flags=re.S)
    block = block.replace('<CustomJoint name="r_elbow">', '<PinJoint name="r_elbow">')
    block = block.replace("</CustomJoint>", "</PinJoint>")
    block = block.replace("<orientation>0 0 0</orientation>",
                          "<orientation>0.1 -0.2 0.3</orientation>", 1)
    return text[:start] + block + text[end:]


@pytest.mark.parametrize("edit", [arm26_with_constants, _edit_two_coordinates, _edit_pin_joint])
def test_other_joint_layouts_give_the_same_model(edit, tmp_path):
    path = tmp_path / f"arm26{edit.__name__}.osim"
    path.write_text(edit(ARM26.read_text()))
    osim = read_osim(path)
    ref = osim_pinocchio_model(osim)
    from_xml = pin.buildModelFromXML(osim_urdf_text(osim))
    from_xml.gravity = ref.gravity
    got, back = read_imported(write_imported(osim, tmp_path / "out")[1])
    for model in (from_xml, got):
        assert list(model.names) == list(ref.names)
        worst = compare_models(ref, model, [b.name for b in osim.bodies], _grid(osim, 5))
        print(f"{edit.__name__}: {worst}")
        assert max(worst.values()) < DYNAMICS_TOL, worst
    same_record(osim.bodies, back.bodies, "bodies")
    same_record(osim.coordinates, back.coordinates, "coordinates")


# --------------------------------------------------------------------------- the CLI


def run_cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), CI="true")
    return subprocess.run([sys.executable, "-m", "biarticular", "import", *args],
                          capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)


def _contents(directory: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_the_command_writes_refuses_and_forces(tmp_path):
    out = tmp_path / "out"
    r = run_cli(str(ARM26), "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["arm26.urdf", "arm26_muscles.toml"]
    assert str(out / "arm26.urdf") in r.stdout and str(out / "arm26_muscles.toml") in r.stdout
    before = _contents(out)
    r = run_cli(str(ARM26), "--out", str(out))
    assert r.returncode == 1
    assert r.stderr.count("\n") == 1 and "already exists" in r.stderr and "--force" in r.stderr
    assert _contents(out) == before
    (out / "arm26.urdf").write_text("damaged")
    r = run_cli(str(ARM26), "--out", str(out), "--force")
    assert r.returncode == 0, r.stderr
    assert _contents(out) == before
    _, muscles = import_osim(out / "arm26_muscles.toml", paths=straight)
    assert muscles.names == tuple(m.name for m in read_osim(ARM26).muscles)


def test_the_command_refuses_a_ball_joint_and_leaves_dir_alone(tmp_path):
    text = ARM26.read_text()
    start = text.index('<CustomJoint name="r_elbow">')
    end = text.index("</CustomJoint>", start)
    text = (text[:start] + text[start:end].replace("<CustomJoint", "<BallJoint", 1)
            + "</BallJoint>" + text[end + len("</CustomJoint>"):])
    model = tmp_path / "ball.osim"
    model.write_text(text)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    (out / "ball.urdf").write_text("old urdf")
    before = _contents(out)
    r = run_cli(str(model), "--out", str(out), "--force")
    assert r.returncode == 1
    assert r.stderr.count("\n") == 1 and "BallJoint" in r.stderr and "ball.osim" in r.stderr
    assert _contents(out) == before
    missing = tmp_path / "never"
    r = run_cli(str(model), "--out", str(missing))
    assert r.returncode == 1 and not missing.exists()


# ------------------------------------------------------------------- damaged files


@pytest.fixture()
def toml_copy(imported, tmp_path):
    toml = imported[4]
    for name in ("arm26.urdf", "arm26_muscles.toml"):
        (tmp_path / name).write_bytes((toml.parent / name).read_bytes())
    return tmp_path / "arm26_muscles.toml"


def _replace_in(path: Path, old: str, new: str, after: str = "") -> None:
    text = path.read_text()
    at = text.index(after) if after else 0
    k = text.index(old, at)
    path.write_text(text[:k] + new + text[k + len(old):])


DAMAGE = [
    # (old text, new text, text before it, words the message must hold)
    ('format = "biarticular-osim-muscles"', 'format = "other"', "", ["'format'", "'other'"]),
    ("version = 1", "version = 2", "", ["'version'", "2"]),
    ("gravity = [0.0, -9.8066, 0.0]", 'gravity = [0.0, "down", 0.0]', "", ["'gravity'", "down"]),
    ("max_isometric_force = 798.52", 'max_isometric_force = "strong"', "", ["'TRIlong'",
     "'max_isometric_force'", "strong"]),
    ("optimal_fiber_length = 0.134", "optimal_fiber_length = nan", "", ["'TRIlong'",
     "'optimal_fiber_length'", "nan"]),
    ('body = "r_humerus"', 'body = "nowhere"', 'name = "TRIlong-P2"', ["'TRIlong'",
     "'TRIlong-P2'", "'body'", "nowhere"]),
    ("position = [", "position = [1.0, ", 'name = "TRIlong-P1"', ["'TRIlong-P1'",
     "'position'"]),
    ('wrap_object = "TRI"', 'wrap_object = "TRX"', "", ["'wrap_object'", "TRX"]),
    ("range = [-1, -1]", "range = [-1.5, -1]", "", ["'range'", "-1.5"]),
    ("radius = 0.003", "radius = -0.003", "", ["'TRIlongglen'", "'radius'", "-0.003"]),
    ('type = "WrapEllipsoid"', 'type = "WrapTorus"', "", ["'TRIlonghh'", "'type'", "WrapTorus"]),
    ("range = [0.0, 2.26892803]", "range = [2.26892803, 0.0]", "", ["'r_elbow_flex'",
     "'range'"]),
    ("clamped = false", 'clamped = "no"', "", ["'r_shoulder_elev'", "'clamped'", "no"]),
    ("appliesForce = true", "appliesForce = 1", "", ["'TRIlong'", "'flags'", "'appliesForce'"]),
    ("Flen = 1.8", 'Flen = "1.8"', "", ["'TRIlong'", "'properties'", "'Flen'"]),
    ("locked = false", "locked = false\nlocker = true", "", ["'r_shoulder_elev'", "locker"]),
    ('type = "Thelen2003Muscle"', 'type = "Millard"', "", ["'TRIlong'", "'type'", "Millard"]),
]


@pytest.mark.parametrize(("old", "new", "after", "words"), DAMAGE, ids=[d[1] for d in DAMAGE])
def test_a_damaged_toml_field_is_named(toml_copy, old, new, after, words):
    _replace_in(toml_copy, old, new, after)
    with pytest.raises(ModelError) as err:
        read_imported(toml_copy)
    message = str(err.value)
    assert message.startswith(str(toml_copy)), message
    for w in words:
        assert w in message, (w, message)


def test_a_urdf_that_is_not_the_tomls_is_refused(toml_copy):
    urdf = toml_copy.with_name("arm26.urdf")
    _replace_in(urdf, 'upper="2.26892803"', 'upper="2.0"')
    with pytest.raises(ModelError, match=r"r_elbow_flex.*limits"):
        read_imported(toml_copy)
    urdf.unlink()
    with pytest.raises(ModelError, match=r"arm26\.urdf: no such URDF"):
        read_imported(toml_copy)
    with pytest.raises(ModelError, match="no such muscle TOML"):
        read_imported(toml_copy.with_name("missing.toml"))
    toml_copy.write_text("format = [")
    with pytest.raises(ModelError, match="not valid TOML"):
        read_imported(toml_copy)


def test_the_toml_alone_checks_path_point_bodies(toml_copy):
    _replace_in(toml_copy, 'body = "r_humerus"', 'body = "nowhere"', 'name = "TRIlong-P2"')
    with pytest.raises(ModelError, match=r"'TRIlong-P2'.*'body'.*nowhere"):
        read_muscles_toml(toml_copy)


def test_any_text_and_property_name_round_trips(tmp_path):
    """Quotes, backslashes, newlines, DEL, non-ASCII and keys that are not bare."""
    osim = read_osim(ARM26)
    odd = 'a "quoted" \\ back\nslash \x7f é 𝛼'
    m = dataclasses.replace(
        osim.muscles[0], options={"odd key.with dot": odd, "plain": "x"},
        properties={**osim.muscles[0].properties, "key with space": 1e-300, "big": 1.5e300},
        flags={"appliesForce": False})
    osim = dataclasses.replace(osim, credits=odd, muscles=(m, *osim.muscles[1:]))
    path = tmp_path / "odd_muscles.toml"
    path.write_text(write_muscles_toml(osim, urdf="odd.urdf"), encoding="utf-8")
    back = read_muscles_toml(path)
    assert back.credits == odd and back.urdf == tmp_path / "odd.urdf"
    same_record(osim.muscles, back.muscles, "muscles")


def test_a_body_or_joint_the_urdf_lacks_is_refused(toml_copy):
    text = toml_copy.read_text()
    _replace_in(toml_copy, '"r_humerus", ', '"r_humerus", "extra", ')
    with pytest.raises(ModelError, match=r"link 'extra': missing"):
        read_imported(toml_copy)
    toml_copy.write_text(text)
    _replace_in(toml_copy.with_name("arm26.urdf"), 'joint name="r_elbow_flex"',
                'joint name="elbow"')
    with pytest.raises(ModelError, match=r"revolute joints .*'elbow'.* are not the coordinates"):
        read_imported(toml_copy)
