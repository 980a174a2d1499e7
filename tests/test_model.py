"""load_arm: the project's URDF, example-robot-data's pendulums, broken URDFs."""

from __future__ import annotations

import math
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import biarticular
from biarticular import ModelError, dynamics, load_arm

PENDULUM_SIMPLE = "double_pendulum_description/urdf/double_pendulum_simple.urdf"
PENDULUM = "double_pendulum_description/urdf/double_pendulum.urdf"


def test_default_arm_matches_table_1(arm):
    # Table 1 of the paper, typed here independently of the URDF.
    p = arm.params
    assert (p.m1, p.m2) == (1.98, 1.18)
    assert (p.d1, p.d2) == pytest.approx((0.2817, 0.2689), abs=1e-15)
    assert (p.c1, p.c2) == pytest.approx((0.1626, 0.1230), abs=1e-15)
    # the flexion axis carries I33 (docs/dynamics.md, "The I33 choice")
    assert (p.I1, p.I2) == pytest.approx((0.011, 0.006), abs=1e-15)
    assert p.g == pytest.approx(9.81)
    assert p.gravity_angle == pytest.approx(0.0, abs=1e-15)
    assert p.elbow_sign == 1.0
    assert arm.joint_names == ("shoulder", "elbow")
    assert arm.link_names == ("torso", "upper_arm", "forearm")
    assert arm.hand_frame == "hand"
    np.testing.assert_allclose(np.degrees(arm.q_min), [-20, 0], atol=1e-12)
    np.testing.assert_allclose(np.degrees(arm.q_max), [100, 170], atol=1e-12)


def test_zero_posture_is_horizontal_and_flexion_is_upward(arm):
    data = arm.model.createData()
    hand = arm.model.getFrameId("hand")
    pin.framesForwardKinematics(arm.model, data, np.zeros(2))
    np.testing.assert_allclose(data.oMf[hand].translation, [0.2817 + 0.2689, 0, 0], atol=1e-15)
    pin.framesForwardKinematics(arm.model, data, np.array([0.3, 0.0]))
    assert data.oMf[hand].translation[2] > 0.1  # flexing raises the hand
    # gravity pulls the flexed-up arm down: G1 largest at q1 = 0
    G = dynamics.gravity_torque(arm.params, np.array([[0.0, 0.0], [0.5, 0.0], [-0.3, 0.0]]))
    assert G[0, 0] > G[1, 0] and G[0, 0] > G[2, 0] > 0


def test_horizontal_mode_has_no_gravity_anywhere(arm_horizontal):
    assert arm_horizontal.params.g == 0.0
    np.testing.assert_array_equal(arm_horizontal.model.gravity.linear, np.zeros(3))
    q = np.array([0.4, 1.1])
    np.testing.assert_array_equal(
        pin.computeGeneralizedGravity(arm_horizontal.model, arm_horizontal.data, q), 0.0
    )
    np.testing.assert_array_equal(dynamics.gravity_torque(arm_horizontal.params, q), 0.0)


def test_pendulum_simple_loads_from_installed_package():
    path = biarticular.example_robot_urdf(PENDULUM_SIMPLE)
    arm = load_arm(path)
    p = arm.params
    # values typed from the URDF file; its links point up (+z) at q = 0 and it
    # swings in the y-z plane about +x
    assert (p.m1, p.m2) == (0.2, 0.3)
    assert (p.c1, p.c2, p.d1) == pytest.approx((0.05, 0.1, 0.1), abs=1e-15)
    assert p.d2 == pytest.approx(0.2, abs=1e-15)
    assert (p.I1, p.I2) == pytest.approx((0.000177083, 0.001015625), abs=1e-15)
    assert abs(p.gravity_angle) == pytest.approx(math.pi / 2, abs=1e-12)
    np.testing.assert_allclose(arm.normal, [1, 0, 0], atol=1e-15)
    np.testing.assert_allclose(arm.e1, [0, 0, 1], atol=1e-15)
    assert not arm.has_limits  # its limits are 0..0; sampling falls back to -pi..pi
    # standing straight up is an equilibrium; a small tilt makes gravity push it further
    assert np.abs(dynamics.gravity_torque(p, np.zeros(2))).max() < 1e-15
    tilt = np.array([0.1, 0.0])
    G_pin = pin.computeGeneralizedGravity(arm.model, arm.data, tilt)
    np.testing.assert_allclose(dynamics.gravity_torque(p, tilt), G_pin, atol=1e-12)


def test_pendulum_with_offset_com_is_rejected_with_the_offset():
    path = biarticular.example_robot_urdf(PENDULUM)
    with pytest.raises(ModelError) as err:
        load_arm(path)
    msg = str(err.value)
    assert "double_pendulum.urdf" in msg and "off the link line" in msg
    assert "2.17e-06 m" in msg  # the measured offset is in the message


def test_example_robot_urdf_missing_file():
    with pytest.raises(ModelError, match="no_such_robot"):
        biarticular.example_robot_urdf("no_such_robot/urdf/x.urdf")


LINK = """
  <link name="{name}">
    <inertial><origin xyz="{com}"/><mass value="{mass}"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>"""
JOINT = """
  <joint name="{name}" type="{type}">
    <parent link="{parent}"/><child link="{child}"/>
    <origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>
    <limit lower="-1" upper="1" effort="10" velocity="10"/>
  </joint>"""


def planar_urdf(
    *,
    types=("revolute", "revolute"),
    axes=("0 0 1", "0 0 1"),
    com2="0.2 0 0",
    elbow_rpy="0 0 0",
    shoulder_rpy="0 0 0",
    extra="",
    parents=("base", "l1"),
) -> str:
    body = LINK.format(name="base", com="0 0 0", mass=1.0)
    body += LINK.format(name="l1", com="0.15 0 0", mass=2.0)
    body += LINK.format(name="l2", com=com2, mass=1.5)
    body += JOINT.format(
        name="j1",
        type=types[0],
        parent=parents[0],
        child="l1",
        xyz="0 0 0",
        rpy=shoulder_rpy,
        axis=axes[0],
    )
    body += JOINT.format(
        name="j2",
        type=types[1],
        parent=parents[1],
        child="l2",
        xyz="0.3 0 0",
        rpy=elbow_rpy,
        axis=axes[1],
    )
    return f'<?xml version="1.0"?>\n<robot name="t">{body}{extra}\n</robot>\n'


def write(tmp_path, text: str, name: str = "arm.urdf"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_valid_test_urdf_loads_and_verifies(tmp_path):
    arm = load_arm(write(tmp_path, planar_urdf()))
    assert arm.params.d1 == pytest.approx(0.3)
    assert biarticular.verify(arm, n=200).ok


def test_antiparallel_elbow_axis_and_tilted_plane_verify(tmp_path):
    # elbow axis flipped (-z) and the whole arm in a plane whose gravity makes
    # a generic angle phi with the zero posture: the sign/angle mapping must
    # still reproduce Pinocchio.
    text = planar_urdf(axes=("0 0 1", "0 0 -1"), shoulder_rpy="0.7 -0.4 0.3")
    arm = load_arm(write(tmp_path, text))
    assert arm.params.elbow_sign == -1.0
    assert 0 < abs(arm.params.gravity_angle) < math.pi
    report = biarticular.verify(arm, n=300)
    assert report.ok, report.table()


def test_urdf_argument_of_the_wrong_type():
    with pytest.raises(TypeError, match="urdf must be a path"):
        load_arm(3)


def test_missing_file(tmp_path):
    with pytest.raises(ModelError, match=r"nope\.urdf: no such URDF file"):
        load_arm(tmp_path / "nope.urdf")


def test_xml_error_names_file_and_line(tmp_path):
    path = write(tmp_path, "<robot name='x'><link name='a'></robot>", "bad.urdf")
    with pytest.raises(ModelError, match=r"bad\.urdf: not valid XML: .*line 1"):
        load_arm(path)


def test_wrong_joint_count(tmp_path):
    one = LINK.format(name="base", com="0 0 0", mass=1) + LINK.format(
        name="l1", com="0.1 0 0", mass=1
    )
    one += JOINT.format(
        name="j1",
        type="revolute",
        parent="base",
        child="l1",
        xyz="0 0 0",
        rpy="0 0 0",
        axis="0 0 1",
    )
    path = write(tmp_path, f"<robot name='t'>{one}</robot>", "one.urdf")
    with pytest.raises(
        ModelError, match=r"one\.urdf: needs exactly 2 actuated joints, found 1 \(j1\)"
    ):
        load_arm(path)
    three = planar_urdf(
        extra=LINK.format(name="l3", com="0.1 0 0", mass=1)
        + JOINT.format(
            name="j3",
            type="revolute",
            parent="l2",
            child="l3",
            xyz="0.3 0 0",
            rpy="0 0 0",
            axis="0 0 1",
        )
    )
    with pytest.raises(ModelError, match=r"found 3 .*j3"):
        load_arm(write(tmp_path, three, "three.urdf"))


def test_prismatic_joint_is_named(tmp_path):
    path = write(tmp_path, planar_urdf(types=("revolute", "prismatic")), "slide.urdf")
    with pytest.raises(ModelError, match=r"slide\.urdf: joint 'j2' is not revolute"):
        load_arm(path)


def test_continuous_joint_is_named(tmp_path):
    path = write(tmp_path, planar_urdf(types=("continuous", "revolute")), "cont.urdf")
    with pytest.raises(ModelError, match=r"joint 'j1' is continuous"):
        load_arm(path)


def test_non_parallel_axes(tmp_path):
    path = write(tmp_path, planar_urdf(axes=("0 0 1", "0 1 1")), "skew.urdf")
    with pytest.raises(
        ModelError,
        match=r"skew\.urdf: the axes of joints 'j1' and 'j2' are not parallel \(angle 45 deg\)",
    ):
        load_arm(path)


def test_com_off_the_link_line(tmp_path):
    path = write(tmp_path, planar_urdf(com2="0.2 0.01 0"), "off.urdf")
    with pytest.raises(ModelError, match=r"off\.urdf: .*'j2' is 0\.01 m off the link line"):
        load_arm(path)


def test_com_offset_along_the_axis_is_fine(tmp_path):
    # an offset along the joint axis (out of the plane) does not change planar dynamics
    arm = load_arm(write(tmp_path, planar_urdf(com2="0.2 0 0.05")))
    assert arm.params.c2 == pytest.approx(0.2)
    assert biarticular.verify(arm, n=100).ok


def test_branching_tree_is_not_a_serial_chain(tmp_path):
    path = write(tmp_path, planar_urdf(parents=("base", "base")), "tree.urdf")
    with pytest.raises(ModelError, match=r"tree\.urdf: joint 'j2' is not a child of joint 'j1'"):
        load_arm(path)


def test_installed_package_finds_its_urdf_from_another_directory(tmp_path):
    try:
        metadata.distribution("biarticular")
    except metadata.PackageNotFoundError:
        pytest.skip("biarticular is not installed (run `pip install .`)")
    code = (
        "import biarticular; a = biarticular.load_arm(); print(a.urdf_path); "
        "print(biarticular.__file__); "
        "print(len(biarticular.load_muscles(a, 'paper').names), "
        "len(biarticular.load_muscles(a).names))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out[0].endswith("arm.urdf")
    checkout = Path(__file__).resolve().parent.parent
    imported = Path(out[1]).resolve()
    # the installed copy (site-packages, maybe in a venv inside the checkout), not the source
    assert imported != (checkout / "biarticular" / "__init__.py").resolve()
    assert "site-packages" in imported.parts
    assert out[2:] == ["6", "6"]  # both muscle data files are shipped too
