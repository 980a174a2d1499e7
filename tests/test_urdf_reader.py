"""The URDF reader's checks on moving links without mass (Pinocchio builds the models)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from biarticular.errors import ModelError
from biarticular.urdf_reader import read_urdf_model

INERTIAL = ('<inertial><origin xyz="0.1 0 0"/><mass value="{m}"/>'
            '<inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def _urdf(middle_mass: float, end: bool) -> str:
    """base -> (revolute z) middle -> (revolute x) end: middle massless when 0;
    without ``end`` the middle link is the last one."""
    def link(name, m):
        return f'<link name="{name}">' + (INERTIAL.format(m=m, i=0.01 * m) if m else "") + "</link>"

    joints = ('<joint name="j1" type="revolute"><parent link="base"/><child link="middle"/>'
              '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="0" velocity="0"/></joint>')
    text = '<robot name="r">' + link("base", 0) + link("middle", middle_mass)
    if end:
        text += link("end", 1.5) + (
            '<joint name="j2" type="revolute"><parent link="middle"/><child link="end"/>'
            '<origin xyz="0 0 0"/><axis xyz="1 0 0"/>'
            '<limit lower="-1" upper="1" effort="0" velocity="0"/></joint>')
    return text + joints + "</robot>"


def test_a_massless_moving_link_is_refused_by_default(tmp_path):
    path = tmp_path / "r.urdf"
    path.write_text(_urdf(0.0, end=True))
    with pytest.raises(ModelError, match="joint 'j1' has no mass"):
        read_urdf_model(path, gravity=True)


def test_massless_links_admits_a_link_whose_successor_carries_the_mass(tmp_path):
    """Two rotations through a massless link (an OpenSim joint with two coordinates):
    the mass matrix is positive definite, and the model is Pinocchio's own."""
    path = tmp_path / "r.urdf"
    path.write_text(_urdf(0.0, end=True))
    model = read_urdf_model(path, gravity=True, massless_links=True)
    reference = pin.buildModelFromUrdf(str(path))
    q = np.array([0.3, -0.4])
    np.testing.assert_array_equal(pin.crba(model, model.createData(), q),
                                  pin.crba(reference, reference.createData(), q))
    assert np.linalg.eigvalsh(pin.crba(model, model.createData(), q))[0] > 0


def test_massless_links_still_refuses_a_singular_mass_matrix(tmp_path):
    """A last moving link without mass: nothing carries the joint's inertia."""
    path = tmp_path / "r.urdf"
    path.write_text(_urdf(0.0, end=False))
    with pytest.raises(ModelError, match="not positive definite"):
        read_urdf_model(path, gravity=True, massless_links=True)
