"""arm26 read by ``read_osim`` and built by ``osim_pinocchio_model``, against
OpenSim 4.6 loading the same file, over a 30 x 30 grid of the two coordinate
ranges: the mass matrix (Simbody's ``calcM``) and gravity torque (OpenSim's
``InverseDynamicsSolver`` at zero speeds and accelerations, muscles not
applying force) vs Pinocchio's ``crba`` / ``computeGeneralizedGravity``; the
body origins in ground; the straight-segment muscle lengths and moment arms
(``StraightPath``) vs OpenSim's ``getLength`` / ``computeMomentArm``: BICshort
(no wrap) on the file as it is, every muscle on a copy with its PathWrap
elements deleted (OpenSim's paths are then straight too); the moment arms vs
central finite differences of our own lengths.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import arm26_with_constants, without_wraps

from biarticular.errors import ModelError
from biarticular.osim import (
    StraightPath,
    osim_pinocchio_model,
    path_lengths,
    path_moment_arms,
    read_osim,
)

osim = pytest.importorskip("opensim")
from opensim_reference import OpenSimArm  # noqa: E402 (needs opensim)

ARM26 = Path(__file__).parent / "data" / "arm26.osim"
GRID = 30
#: mass matrix and gravity torque, relative to their largest entry
DYNAMICS_RTOL = 1e-9
#: body origins in ground, m
POSITION_TOL = 1e-12
#: muscle lengths and moment arms vs OpenSim, m
PATH_TOL = 1e-6


@pytest.fixture(scope="module")
def straight_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("osim") / "arm26_straight.osim"
    path.write_text(without_wraps(ARM26.read_text()))
    return path


@pytest.fixture(scope="module")
def ours():
    model = read_osim(ARM26)
    return model, osim_pinocchio_model(model)


@pytest.fixture(scope="module")
def grid(ours) -> np.ndarray:
    """(GRID**2, 2) postures over the coordinate ranges, rad."""
    axes = [np.linspace(*c.range, GRID) for c in ours[0].coordinates]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)


def _compare_dynamics(model, data, ref: OpenSimArm, postures, bodies) -> dict:
    """Worst errors of M, g (relative) and body poses (m, -) over ``postures``."""
    worst = dict(M=0.0, g=0.0, p=0.0, R=0.0)
    for q in postures:
        ref.set(q)
        m_ref, g_ref = ref.mass_matrix(), ref.gravity_torque()
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        g = pin.computeGeneralizedGravity(model, data, q)
        worst["M"] = max(worst["M"], np.abs(m - m_ref).max() / np.abs(m_ref).max())
        worst["g"] = max(worst["g"], np.abs(g - g_ref).max() / max(np.abs(g_ref).max(), 1e-300))
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        for b in bodies:
            p_ref, r_ref = ref.body_pose(b)
            pose = data.oMf[model.getFrameId(b)]
            worst["p"] = max(worst["p"], np.abs(pose.translation - p_ref).max())
            worst["R"] = max(worst["R"], np.abs(pose.rotation - r_ref).max())
    return worst


def test_pinocchio_model_structure(ours):
    osim_model, model = ours
    assert list(model.names)[1:] == ["r_shoulder_elev", "r_elbow_flex"]
    assert (model.nq, model.nv) == (2, 2)
    np.testing.assert_array_equal(model.gravity.linear, [0.0, -9.8066, 0.0])
    for c, lo, hi in zip(osim_model.coordinates, model.lowerPositionLimit,
                         model.upperPositionLimit, strict=True):
        assert (lo, hi) == (c.range[0], c.range[1])
    for b in ["ground", "base", "r_humerus", "r_ulna_radius_hand"]:
        assert model.existFrame(b)
    weld = model.frames[model.getFrameId("offset")]
    assert weld.type == pin.FrameType.FIXED_JOINT and weld.parentJoint == 0
    total = sum(model.inertias[i].mass for i in range(model.njoints))
    assert total == pytest.approx(sum(b.mass for b in osim_model.bodies), rel=1e-15)


def test_dynamics_and_kinematics_match_opensim(ours, grid):
    osim_model, model = ours
    ref = OpenSimArm(ARM26)
    worst = _compare_dynamics(model, model.createData(), ref, grid,
                              [b.name for b in osim_model.bodies])
    print(f"arm26 over {len(grid)} postures: {worst}")
    assert worst["M"] < DYNAMICS_RTOL and worst["g"] < DYNAMICS_RTOL, worst
    assert worst["p"] < POSITION_TOL and worst["R"] < POSITION_TOL, worst


def test_constant_axes_compose_as_opensim(tmp_path):
    """Constant rotations and translations on the unused axes of both CustomJoints,
    a rotated, displaced offset frame, products of inertia: OpenSim's
    SpatialTransform order and inertia convention."""
    text = arm26_with_constants(ARM26.read_text(), off_axis_mass_centre=True)
    path = tmp_path / "arm26_constants.osim"
    path.write_text(text)
    osim_model = read_osim(path)
    model = osim_pinocchio_model(osim_model)
    axes = [np.linspace(*c.range, 6) for c in osim_model.coordinates]
    postures = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    worst = _compare_dynamics(model, model.createData(), OpenSimArm(path), postures,
                              [b.name for b in osim_model.bodies])
    print(f"constant axes over {len(postures)} postures: {worst}")
    assert worst["M"] < DYNAMICS_RTOL and worst["g"] < DYNAMICS_RTOL, worst
    assert worst["p"] < POSITION_TOL and worst["R"] < POSITION_TOL, worst


def _grid_of(osim_model, n: int) -> np.ndarray:
    axes = [np.linspace(*c.range, n) for c in osim_model.coordinates]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def _check_against_opensim(path: Path, n: int, label: str) -> None:
    osim_model = read_osim(path)
    model = osim_pinocchio_model(osim_model)
    postures = _grid_of(osim_model, n)
    ref = OpenSimArm(path)
    assert [c.getName() for c in ref.coords] == list(model.names)[1:]
    worst = _compare_dynamics(model, model.createData(), ref, postures,
                              [b.name for b in osim_model.bodies])
    print(f"{label} over {len(postures)} postures: {worst}")
    assert worst["M"] < DYNAMICS_RTOL and worst["g"] < DYNAMICS_RTOL, worst
    assert worst["p"] < POSITION_TOL and worst["R"] < POSITION_TOL, worst
    names = [m.name for m in osim_model.muscles if not m.path_wraps]
    paths = _compare_paths(model, osim_model, ref, names, postures)
    print(f"{label}, muscle paths (m): {max(paths.values()):.2g}")
    assert max(paths.values()) < PATH_TOL, paths


SECOND_COORDINATE = """<Coordinate name="r_shoulder_rot">
<default_value>0</default_value><range>-0.8 0.6</range>
<clamped>false</clamped><locked>false</locked></Coordinate>
"""


def test_a_joint_with_two_coordinates_matches_opensim(tmp_path):
    """The shoulder's rotation3 carries a second coordinate: two revolute joints,
    body-fixed, in OpenSim's order. (A non-zero constant on rotation2, between
    them, is refused by ``read_osim``: tests/test_osim_reader.py.)"""
    text = ARM26.read_text()
    start = text.index('<CustomJoint name="r_shoulder">')
    end = text.index("</CustomJoint>", start)
    block = text[start:end]
    block = block.replace("</Coordinate>\n", "</Coordinate>\n" + SECOND_COORDINATE, 1)
    at = block.index('<TransformAxis name="rotation3">')
    tail = block[at:]
    tail = tail.replace("<coordinates></coordinates>",
                        "<coordinates>r_shoulder_rot</coordinates>", 1)
    tail = re.sub(r'<Constant name="function">\s*<value>0</value>\s*</Constant>',
                  '<LinearFunction name="function"><coefficients> 1 0</coefficients>'
                  "</LinearFunction>", tail, count=1)
    block = block[:at] + tail
    path = tmp_path / "arm26_two.osim"
    path.write_text(text[:start] + block + text[end:])
    assert [c.name for c in read_osim(path).coordinates] == [
        "r_shoulder_elev", "r_shoulder_rot", "r_elbow_flex"]
    _check_against_opensim(path, 5, "two shoulder coordinates")


def test_a_pin_joint_matches_opensim(tmp_path):
    """The elbow as a PinJoint (a rotation about z of its frames), frames rotated."""
    text = ARM26.read_text()
    start = text.index('<CustomJoint name="r_elbow">')
    end = text.index("</CustomJoint>", start) + len("</CustomJoint>")
    block = text[start:end]
    block = re.sub(r"<SpatialTransform>.*</SpatialTransform>", "", block, flags=re.S)
    block = block.replace('<CustomJoint name="r_elbow">', '<PinJoint name="r_elbow">')
    block = block.replace("</CustomJoint>", "</PinJoint>")
    block = block.replace("<orientation>0 0 0</orientation>",
                          "<orientation>0.1 -0.2 0.3</orientation>", 1)
    path = tmp_path / "arm26_pin.osim"
    path.write_text(text[:start] + block + text[end:])
    assert read_osim(path).joints[2].type == "PinJoint"
    _check_against_opensim(path, 8, "elbow PinJoint")


def _compare_paths(model, osim_model, ref: OpenSimArm, names, postures) -> dict:
    worst = {}
    paths = {n: StraightPath(model, osim_model, n) for n in names}
    ours = {n: paths[n].lengths_and_moment_arms(postures) for n in names}
    for k, q in enumerate(postures):
        ref.set(q)
        for n in names:
            length, arms = ref.muscle(n)
            err = max(abs(ours[n][0][k] - length), np.abs(ours[n][1][k] - arms).max())
            worst[n] = max(worst.get(n, 0.0), err)
    return worst


def test_bicshort_matches_opensim_with_its_wraps_in_place(ours, grid):
    osim_model, model = ours
    assert osim_model.muscle("BICshort").path_wraps == ()
    worst = _compare_paths(model, osim_model, OpenSimArm(ARM26), ["BICshort"], grid)
    print(f"BICshort over {len(grid)} postures: {worst}")
    assert worst["BICshort"] < PATH_TOL, worst


def test_straight_paths_match_opensim_without_wraps(straight_file, grid):
    osim_model = read_osim(straight_file)
    model = osim_pinocchio_model(osim_model)
    names = [m.name for m in osim_model.muscles]
    worst = _compare_paths(model, osim_model, OpenSimArm(straight_file), names, grid)
    print(f"straight paths over {len(grid)} postures (m): {worst}")
    assert max(worst.values()) < PATH_TOL, worst


def test_moment_arms_are_minus_dl_dq(ours, grid):
    osim_model, model = ours
    h = 1e-6
    for muscle in osim_model.muscles:
        path = StraightPath(model, osim_model, muscle)
        arms = path.moment_arms(grid)
        for j in range(model.nq):
            step = np.zeros(model.nq)
            step[j] = h
            fd = -(path.lengths(grid + step) - path.lengths(grid - step)) / (2 * h)
            np.testing.assert_allclose(arms[:, j], fd, rtol=0, atol=1e-9,
                                       err_msg=f"{muscle.name}, coordinate {j}")


def test_batches_and_one_call_forms(ours, grid):
    osim_model, model = ours
    q = grid[:12].reshape(3, 4, 2)
    path = StraightPath(model, osim_model, "BRA")
    length, arms = path.lengths_and_moment_arms(q)
    assert length.shape == (3, 4) and arms.shape == (3, 4, 2)
    np.testing.assert_array_equal(path_lengths(model, osim_model, "BRA", q), length)
    np.testing.assert_array_equal(path_moment_arms(model, osim_model, "BRA", q), arms)
    np.testing.assert_array_equal(path.lengths(q[1, 2]), length[1, 2])
    with pytest.raises(ValueError, match="q"):
        path.lengths(np.zeros(3))
    with pytest.raises(ValueError, match="q"):
        path.lengths([np.nan, 0.0])
    with pytest.raises(ValueError, match="no muscle 'deltoid'"):
        StraightPath(model, osim_model, "deltoid")
    with pytest.raises(TypeError, match="muscle must be"):
        StraightPath(model, osim_model, None)
    with pytest.raises(TypeError, match="model must be"):
        StraightPath(osim_model, osim_model, "BRA")


def test_points_on_one_body_add_a_constant(ours, grid):
    """BICshort's first two points are on base: their segment adds a constant length."""
    osim_model, model = ours
    bic = osim_model.muscle("BICshort")
    p = bic.path_points
    assert p[0].body == p[1].body == "base"
    data = model.createData()
    d01 = np.linalg.norm(p[1].location - p[0].location)
    for q in grid[::97]:
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        a, b = (data.oMf[model.getFrameId(x.body)].act(x.location) for x in p[:2])
        assert np.linalg.norm(b - a) == pytest.approx(d01, abs=1e-15)


def test_trees_pinocchio_cannot_number_are_refused(tmp_path):
    text = ARM26.read_text()
    # the shoulder hung from the forearm: humerus -> forearm -> humerus, off ground
    start = text.index('<CustomJoint name="r_shoulder">')
    at = text.index("<socket_parent>/bodyset/base</socket_parent>", start)
    loop = (text[:at] + "<socket_parent>/bodyset/r_ulna_radius_hand</socket_parent>"
            + text[at + len("<socket_parent>/bodyset/base</socket_parent>"):])
    path = tmp_path / "loop.osim"
    path.write_text(loop)
    with pytest.raises(ModelError, match=r"loop.osim: <CustomJoint name='r_shoulder'>: "
                                         r"its parent body 'r_ulna_radius_hand' is not connected"):
        osim_pinocchio_model(read_osim(path))
    # the elbow listed before the shoulder: coordinates not parents first
    start = text.index('<CustomJoint name="r_shoulder">')
    mid = text.index('<CustomJoint name="r_elbow">')
    end = text.index("</CustomJoint>", mid) + len("</CustomJoint>")
    swapped = text[:start] + text[mid:end] + "\n" + text[start:mid] + text[end:]
    path = tmp_path / "swapped.osim"
    path.write_text(swapped)
    with pytest.raises(ModelError, match=r"swapped.osim: the coordinates \['r_elbow_flex', "
                                         r"'r_shoulder_elev'\] are not in tree order"):
        osim_pinocchio_model(read_osim(path))


def test_points_on_offset_frames_match_opensim(tmp_path):
    """BICshort's elbow-side points placed on the elbow's rotated, displaced
    offset frames (socket /jointset/r_elbow/...): locations taken into the
    bodies' frames as OpenSim does."""
    text = without_wraps(ARM26.read_text())
    start = text.index('<CustomJoint name="r_elbow">')
    at = text.index("<orientation>0 0 0</orientation>", start)  # r_humerus_offset
    text = text[:at] + "<orientation>0.3 -0.5 0.7</orientation>" + text[at + 32:]
    for point, frame in (("BICshort-P5", "/jointset/r_elbow/r_humerus_offset"),
                         ("BICshort-P6", "/jointset/r_elbow/r_ulna_radius_hand_offset")):
        at = text.index("<socket_parent_frame>", text.index(f'<PathPoint name="{point}">'))
        end = text.index("</socket_parent_frame>", at)
        text = text[:at] + f"<socket_parent_frame>{frame}" + text[end:]
    path = tmp_path / "arm26_frames.osim"
    path.write_text(text)
    osim_model = read_osim(path)
    p5 = osim_model.muscle("BICshort").path_points[4]
    assert p5.frame == "/jointset/r_elbow/r_humerus_offset" and p5.body == "r_humerus"
    _check_against_opensim(path, 8, "points on offset frames")
