"""``read_osim`` on OpenSim's arm26, checked against OpenSim 4.6 loading the same
file (its own parser and getters), and each refusal on an edited copy of its XML.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from biarticular.errors import ModelError
from biarticular.osim import OsimModel, read_osim

ARM26 = Path(__file__).parent / "data" / "arm26.osim"
TEXT = ARM26.read_text()


@pytest.fixture(scope="module")
def arm26() -> OsimModel:
    return read_osim(ARM26)


@pytest.fixture(scope="module")
def reference():
    osim = pytest.importorskip("opensim")
    model = osim.Model(str(ARM26))
    model.initSystem()
    return osim, model


def vec(v, n=3):
    return np.array([v.get(i) for i in range(n)])


# ---------------------------------------------------------------- what is read
def test_model_header(arm26):
    assert arm26.name == "arm26"
    assert "Holzbaur" in arm26.credits and "CCBY 3.0" in arm26.credits
    np.testing.assert_array_equal(arm26.gravity, [0.0, -9.8066, 0.0])
    assert [b.name for b in arm26.bodies] == ["base", "r_humerus", "r_ulna_radius_hand"]
    assert [j.name for j in arm26.joints] == ["offset", "r_shoulder", "r_elbow"]
    assert [c.name for c in arm26.coordinates] == ["r_shoulder_elev", "r_elbow_flex"]
    assert arm26.other_forces == ()
    assert not arm26.gravity.flags.writeable  # records are read-only


def test_bodies_match_opensim(arm26, reference):
    _, model = reference
    for body in arm26.bodies:
        ref = model.getBodySet().get(body.name)
        assert body.mass == ref.getMass()
        np.testing.assert_array_equal(body.mass_center, vec(ref.getMassCenter()))
        inertia = ref.getInertia()
        moments, products = vec(inertia.getMoments()), vec(inertia.getProducts())
        np.testing.assert_array_equal(body.inertia, np.concatenate([moments, products]))


def test_coordinates_match_opensim(arm26, reference):
    _, model = reference
    names = [model.getCoordinateSet().get(i).getName()
             for i in range(model.getCoordinateSet().getSize())]
    assert [c.name for c in arm26.coordinates] == names
    for c in arm26.coordinates:
        ref = model.getCoordinateSet().get(c.name)
        assert (c.range[0], c.range[1]) == (ref.getRangeMin(), ref.getRangeMax())
        assert c.default_value == ref.getDefaultValue()
        assert c.clamped == ref.getDefaultClamped() and c.locked == ref.getDefaultLocked()
        assert c.joint == ref.getJoint().getName()


def test_joints_and_spatial_transform(arm26, reference):
    osim, model = reference
    weld, shoulder, elbow = arm26.joints
    assert weld.type == "WeldJoint" and weld.coordinates == ()
    assert weld.parent.body == "ground" and weld.child.body == "base"
    np.testing.assert_array_equal(weld.parent.translation, [0.0, 0.8, 0.0])
    assert shoulder.parent.body == "base" and shoulder.child.body == "r_humerus"
    assert elbow.parent.body == "r_humerus" and elbow.child.body == "r_ulna_radius_hand"
    for joint in (shoulder, elbow):
        ref = osim.CustomJoint.safeDownCast(model.getJointSet().get(joint.name))
        np.testing.assert_array_equal(joint.parent.translation,
                                      vec(ref.get_frames(0).get_translation()))
        np.testing.assert_array_equal(joint.parent.orientation,
                                      vec(ref.get_frames(0).get_orientation()))
        st = ref.getSpatialTransform()
        for i, axis in enumerate(joint.spatial_transform):
            ref_axis = vec(st.getTransformAxis(i).getAxis())
            np.testing.assert_allclose(axis.axis, ref_axis / np.linalg.norm(ref_axis),
                                       rtol=0, atol=1e-15)
        rot1 = joint.spatial_transform[0]
        assert rot1.kind == "rotation" and rot1.coordinate == joint.coordinates[0]
        assert all(a.coordinate is None and a.value == 0.0 for a in joint.spatial_transform[1:])
    # the axes are 6.5 degrees apart (arm26 is not planar)
    a1, a2 = shoulder.spatial_transform[0].axis, elbow.spatial_transform[0].axis
    assert np.degrees(np.arccos(a1 @ a2)) == pytest.approx(6.5, abs=0.1)


def test_muscles_match_opensim(arm26, reference):
    osim, model = reference
    assert len(arm26.muscles) == model.getMuscles().getSize()
    for m in arm26.muscles:
        ref = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get(m.name))
        assert m.type == "Thelen2003Muscle"
        assert m.max_isometric_force == ref.getMaxIsometricForce()
        assert m.optimal_fiber_length == ref.getOptimalFiberLength()
        assert m.tendon_slack_length == ref.getTendonSlackLength()
        assert m.pennation_angle_at_optimal == ref.getPennationAngleAtOptimalFiberLength()
        assert m.max_contraction_velocity == ref.getMaxContractionVelocity()
        assert m.properties["FmaxTendonStrain"] == ref.get_FmaxTendonStrain()
        assert m.properties["activation_time_constant"] == ref.get_activation_time_constant()
        assert m.flags["appliesForce"] is True
        with pytest.raises(TypeError):
            m.properties["Af"] = 0.0  # read-only
        path = osim.GeometryPath.safeDownCast(ref.getPath())
        points = path.getPathPointSet()
        assert [p.name for p in m.path_points] == [points.get(i).getName()
                                                   for i in range(points.getSize())]
        for i, p in enumerate(m.path_points):
            ref_point = osim.PathPoint.safeDownCast(points.get(i))
            np.testing.assert_array_equal(p.location, vec(ref_point.get_location()))
            assert p.body == ref_point.getParentFrame().getName()
        wraps = path.getWrapSet()
        assert [w.wrap_object for w in m.path_wraps] == [
            wraps.get(i).getWrapObject().getName() for i in range(wraps.getSize())]
    assert arm26.muscle("BICshort").path_wraps == ()
    assert [w.name for w in arm26.muscle("TRIlong").path_wraps] == [
        "TRIlong-wrap-cylinder1", "TRIlong-wrap-ellipsoid", "TRIlong-wrap-cylinder2"]
    assert arm26.muscle("TRIlong").path_wraps[0].range == (-1, -1)
    assert arm26.muscle("TRIlong").path_wraps[0].method == "hybrid"


def test_wrap_objects_match_opensim(arm26, reference):
    osim, model = reference
    assert [(w.name, w.type, w.body) for w in arm26.wrap_objects] == [
        ("TRIlongglen", "WrapCylinder", "base"), ("TRIlonghh", "WrapEllipsoid", "r_humerus"),
        ("BIClonghh", "WrapEllipsoid", "r_humerus"), ("TRI", "WrapCylinder", "r_humerus")]
    for w in arm26.wrap_objects:
        ref = model.getBodySet().get(w.body).getWrapObject(w.name)
        np.testing.assert_array_equal(w.translation, vec(ref.get_translation()))
        np.testing.assert_array_equal(w.xyz_body_rotation, vec(ref.get_xyz_body_rotation()))
        assert w.quadrant == ref.get_quadrant() and w.active == ref.get_active()
        if w.type == "WrapCylinder":
            cyl = osim.WrapCylinder.safeDownCast(ref)
            assert (w.radius, w.length) == (cyl.get_radius(), cyl.get_length())
        else:
            ell = osim.WrapEllipsoid.safeDownCast(ref)
            np.testing.assert_array_equal(w.dimensions, vec(ell.get_dimensions()))


def test_ground_wrap_objects_are_read(tmp_path):
    ground_wrap = """<Ground name="ground"><WrapObjectSet name="wrapobjectset"><objects>
<WrapCylinder name="floor_roll"><translation>0.1 0 0</translation><radius>0.02</radius>
<length>0.1</length></WrapCylinder></objects></WrapObjectSet>"""
    path = _write(tmp_path, TEXT.replace('<Ground name="ground">', ground_wrap))
    wrap = read_osim(path).wrap_objects[0]
    assert (wrap.name, wrap.body, wrap.radius, wrap.quadrant, wrap.active) == (
        "floor_roll", "ground", 0.02, "all", True)


def test_degroote_muscle_is_read(tmp_path):
    text = _muscle_type(TEXT, "BICshort", "DeGrooteFregly2016Muscle")
    model = read_osim(_write(tmp_path, text))
    assert model.muscle("BICshort").type == "DeGrooteFregly2016Muscle"


# ---------------------------------------------------------------- refusals
def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "edited.osim"
    path.write_text(text)
    return path


def _edit(text: str, anchor: str, old: str, new: str) -> str:
    """``text`` with the first ``old`` after ``anchor`` replaced by ``new``."""
    start = text.index(anchor)
    at = text.index(old, start)
    return text[:at] + new + text[at + len(old):]


def _joint_type(text: str, name: str, new_type: str) -> str:
    opening = f'<CustomJoint name="{name}">'
    text = text.replace(opening, f'<{new_type} name="{name}">')
    return _edit(text, f'<{new_type} name="{name}">', "</CustomJoint>", f"</{new_type}>")


def _muscle_type(text: str, name: str, new_type: str) -> str:
    text = text.replace(f'<Thelen2003Muscle name="{name}">', f'<{new_type} name="{name}">')
    return _edit(text, f'<{new_type} name="{name}">', "</Thelen2003Muscle>", f"</{new_type}>")


def _point_type(text: str, name: str, new_type: str) -> str:
    text = text.replace(f'<PathPoint name="{name}">', f'<{new_type} name="{name}">')
    return _edit(text, f'<{new_type} name="{name}">', "</PathPoint>", f"</{new_type}>")


ELBOW = '<CustomJoint name="r_elbow">'
TRANSLATING = """<TransformAxis name="translation2">
<coordinates>r_elbow_flex</coordinates><axis>0 1 0</axis>
<LinearFunction name="function"><coefficients> 1 0</coefficients></LinearFunction>
</TransformAxis>"""

CONSTANT_FIRST = """<TransformAxis name="rotation1">
<coordinates></coordinates><axis>0 0 1</axis>
<Constant name="function"><value>0.2</value></Constant>
</TransformAxis>"""
COORDINATE_SECOND = """<TransformAxis name="rotation2">
<coordinates>r_elbow_flex</coordinates><axis>0.0494 0.0366 0.9981</axis>
<LinearFunction name="function"><coefficients> 1 0</coefficients></LinearFunction>
</TransformAxis>"""


def _replace_axis(text: str, joint: str, axis: str, new: str) -> str:
    """``text`` with ``joint``'s <TransformAxis name=axis> element replaced by ``new``."""
    joint_at = text.index(f'<CustomJoint name="{joint}">')
    start = text.index(f'<TransformAxis name="{axis}">', joint_at)
    end = text.index("</TransformAxis>", start) + len("</TransformAxis>")
    return text[:start] + new + text[end:]

COUPLER = """<objects>
<CoordinateCouplerConstraint name="elbow_follows_shoulder">
<independent_coordinate_names>r_shoulder_elev</independent_coordinate_names>
<dependent_coordinate_name>r_elbow_flex</dependent_coordinate_name>
<coupled_coordinates_function><LinearFunction><coefficients>0.5 0</coefficients>
</LinearFunction></coupled_coordinates_function>
</CoordinateCouplerConstraint>
</objects>"""

REFUSALS = {
    "BallJoint": (lambda t: _joint_type(t, "r_elbow", "BallJoint"),
                  r"<BallJoint name='r_elbow'>.*BallJoint cannot be represented"),
    "FreeJoint": (lambda t: _joint_type(t, "r_shoulder", "FreeJoint"),
                  r"<FreeJoint name='r_shoulder'>.*FreeJoint cannot be represented"),
    "translational coordinate": (
        lambda t: _edit(t, '<Coordinate name="r_elbow_flex">', "<default_value>",
                        "<motion_type>translational</motion_type><default_value>"),
        r"<Coordinate name='r_elbow_flex'>.*translational.*only rotational"),
    "coordinate driving a translation": (
        lambda t: _replace_axis(t, "r_elbow", "translation2", TRANSLATING),
        r"<TransformAxis name='translation2'>.*'r_elbow_flex' translates"),
    "constant rotation before a coordinate": (
        lambda t: _replace_axis(_replace_axis(t, "r_elbow", "rotation1", CONSTANT_FIRST),
                                "r_elbow", "rotation2", COORDINATE_SECOND),
        r"<SpatialTransform> in <CustomJoint name='r_elbow'>.*constant rotation rotation1 = "
        r"0.2 rad before coordinate 'r_elbow_flex' on rotation2.*ignore"),
    "two bodies of one name": (
        lambda t: t.replace('<Body name="r_ulna_radius_hand">', '<Body name="r_humerus">'),
        r"<Model name='arm26'>: two Body elements are named 'r_humerus'"),
    "prescribed coordinate": (
        lambda t: _edit(t, '<Coordinate name="r_shoulder_elev">', "<locked>false</locked>",
                        "<locked>false</locked><prescribed>true</prescribed>"),
        r"<Coordinate name='r_shoulder_elev'> in <CustomJoint name='r_shoulder'>.*prescribed"),
    "slope 2": (lambda t: _edit(t, ELBOW, "<coefficients> 1 0</coefficients>",
                                "<coefficients> 2 0</coefficients>"),
                r"<TransformAxis name='rotation1'> in <SpatialTransform> in "
                r"<CustomJoint name='r_elbow'>.*LinearFunction> 2 0.*identity"),
    "intercept": (lambda t: _edit(t, ELBOW, "<coefficients> 1 0</coefficients>",
                                  "<coefficients> 1 0.1</coefficients>"),
                  r"<CustomJoint name='r_elbow'>.*LinearFunction> 1 0.1"),
    "spline": (lambda t: _edit(_edit(t, ELBOW, '<LinearFunction name="function">',
                                     '<SimmSpline name="function"><x>0 1</x><y>0 1</y>'),
                               ELBOW, "</LinearFunction>", "</SimmSpline>"),
               r"<CustomJoint name='r_elbow'>.*<SimmSpline>.*identity"),
    "coupled coordinate": (lambda t: _edit(t, "<ConstraintSet", "<objects />", COUPLER),
                           r"<CoordinateCouplerConstraint name='elbow_follows_shoulder'>"
                           r".*cannot be represented"),
    "MovingPathPoint": (lambda t: _point_type(t, "BICshort-P3", "MovingPathPoint"),
                        r"<MovingPathPoint name='BICshort-P3'>.*<Thelen2003Muscle "
                        r"name='BICshort'>.*MovingPathPoint cannot be represented"),
    "ConditionalPathPoint": (lambda t: _point_type(t, "TRIlat-P2", "ConditionalPathPoint"),
                             r"<ConditionalPathPoint name='TRIlat-P2'>.*<Thelen2003Muscle "
                             r"name='TRIlat'>.*ConditionalPathPoint cannot be represented"),
    "muscle type": (lambda t: _muscle_type(t, "BRA", "Millard2012EquilibriumMuscle"),
                    r"<Millard2012EquilibriumMuscle name='BRA'>.*cannot be represented"),
    "wrap type": (lambda t: t.replace('<WrapCylinder name="TRI">', '<WrapTorus name="TRI">')
                  .replace("</WrapCylinder>\n\t\t\t\t\t\t</objects>\n\t\t\t\t\t\t<groups />"
                           "\n\t\t\t\t\t</WrapObjectSet>\n\t\t\t\t\t<!--The mass of the body "
                           "(kg)-->\n\t\t\t\t\t<mass>1.8",
                           "</WrapTorus>\n\t\t\t\t\t\t</objects>\n\t\t\t\t\t\t<groups />"
                           "\n\t\t\t\t\t</WrapObjectSet>\n\t\t\t\t\t<!--The mass of the body "
                           "(kg)-->\n\t\t\t\t\t<mass>1.8"),
                  r"<WrapTorus name='TRI'> in <Body name='r_humerus'>.*cannot be represented"),
    "non-numeric mass": (lambda t: t.replace("<mass>1.8645719999999999</mass>",
                                             "<mass>heavy</mass>"),
                         r"<Body name='r_humerus'>.*<mass>heavy</mass> is not numeric"),
    "non-numeric location": (
        lambda t: _edit(t, '<PathPoint name="BICshort-P6">', "0.02179", "0.02179x"),
        r"<PathPoint name='BICshort-P6'>.*<location>.*0.02179x</location> is not numeric"),
    "infinite force": (lambda t: _edit(t, '<Thelen2003Muscle name="BRA">',
                                       "<max_isometric_force>987.25999999999999",
                                       "<max_isometric_force>inf"),
                       r"<Thelen2003Muscle name='BRA'>.*max_isometric_force.*not finite"),
    "short gravity": (lambda t: t.replace("<gravity>0 -9.8065999999999995 0</gravity>",
                                          "<gravity>0 -9.81</gravity>"),
                      r"<Model name='arm26'>.*<gravity>0 -9.81</gravity> must be 3 numbers"),
    "XML error": (lambda t: t[: len(t) // 2], r"edited.osim: not valid XML"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refusals_name_the_file_and_element(case, tmp_path):
    edit, message = REFUSALS[case]
    edited = edit(TEXT)
    assert edited != TEXT, "the edit did not change the file"
    path = _write(tmp_path, edited)
    with pytest.raises(ModelError) as caught:
        read_osim(path)
    text = str(caught.value)
    assert text.startswith(str(path)), text
    assert re.search(message, text, flags=re.S), text


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(ModelError, match=r"nothere.osim: no such OpenSim model file"):
        read_osim(tmp_path / "nothere.osim")
    with pytest.raises(ModelError, match="is a directory"):
        read_osim(tmp_path)
    with pytest.raises(TypeError, match="path must be"):
        read_osim(None)


def test_not_an_opensim_file(tmp_path):
    path = _write(tmp_path, "<robot name='r'/>")
    with pytest.raises(ModelError, match=r"edited.osim: not an OpenSim model"):
        read_osim(path)
    path = _write(tmp_path, TEXT.replace('Version="40000"', 'Version="30000"'))
    with pytest.raises(ModelError, match=r"Version='30000'.*OpenSim 4"):
        read_osim(path)
