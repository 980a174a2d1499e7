"""The arm and its muscles exported to MJCF, loaded in the real MuJoCo, compared with ours.

Independent sources: Pinocchio for the mass matrix and gravity torque, our
``MuscleSet`` (itself checked against Pinocchio and finite differences in
tests/test_muscles.py) for the tendon lengths and moment arms. MuJoCo computes
its side with its own code: ``mj_fullM``, ``qfrc_bias`` at zero velocity, the
spatial tendon with cylinder wrapping and side sites, ``ten_J``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import EXPORT_GRID, export_grid, wrap_switches

import biarticular
from biarticular.export import export_mjcf

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def muscles(arm):
    return biarticular.load_muscles(arm)


@pytest.fixture(scope="module")
def mjcf_file(arm, muscles, tmp_path_factory):
    return export_mjcf(arm, muscles, tmp_path_factory.mktemp("mjcf") / "arm.xml")


def _tendons(model, data, q):
    """Tendon lengths (ntendon,) m and moment arms R = -dL/dq (ntendon, nv) m at posture q."""
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    jac = np.zeros((model.ntendon, model.nv))
    mujoco.mju_sparse2dense(jac, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr,
                            model.ten_J_colind)
    return data.ten_length.copy(), -jac


def test_opens_without_warnings(mjcf_file, capfd):
    model = mujoco.MjModel.from_xml_path(str(mjcf_file))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    out, err = capfd.readouterr()
    assert "warning" not in (out + err).lower(), out + err
    assert np.all(data.warning.number == 0)
    assert (model.nq, model.ntendon, model.nu) == (2, 6, 6)
    # MuJoCo's parser refuses an element it does not know
    bogus = mjcf_file.with_name("bogus.xml")
    bogus.write_text(mjcf_file.read_text().replace("<worldbody>", "<worldbody><no_such_element/>"))
    with pytest.raises(ValueError, match="no_such_element"):
        mujoco.MjModel.from_xml_path(str(bogus))


def test_header_names_version_preset_and_sources(mjcf_file, arm, muscles):
    head = mjcf_file.read_text()[:600]
    assert f"biarticular {biarticular.__version__}" in head
    assert "preset 'default'" in head and arm.urdf_path.name in head and muscles.source.name in head


def test_joints_and_limits(mjcf_file, arm):
    model = mujoco.MjModel.from_xml_path(str(mjcf_file))
    for j, name in enumerate(arm.joint_names):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert model.jnt_limited[jid]
        assert tuple(model.jnt_range[jid]) == (arm.q_min[j], arm.q_max[j])


def test_mass_matrix_and_gravity_equal_pinocchio(mjcf_file, arm):
    model = mujoco.MjModel.from_xml_path(str(mjcf_file))
    data = mujoco.MjData(model)
    pdata = arm.model.createData()
    worst_m = worst_g = 0.0
    grid = export_grid(arm)
    for q in grid:
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        m_mj = np.zeros((2, 2))
        mujoco.mj_fullM(model, data, m_mj)
        m_pin = pin.crba(arm.model, pdata, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(arm.model, pdata, q)
        worst_m = max(worst_m, np.max(np.abs(m_mj - m_pin)) / np.max(np.abs(m_pin)))
        worst_g = max(worst_g, np.max(np.abs(data.qfrc_bias - g_pin)) / np.max(np.abs(g_pin)))
    assert len(grid) == EXPORT_GRID**2
    assert worst_m < 1e-9, worst_m
    assert worst_g < 1e-9, worst_g


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_tendon_lengths_and_moment_arms_equal_ours(arm, preset, tmp_path):
    muscles = biarticular.load_muscles(arm, preset)
    model = mujoco.MjModel.from_xml_path(str(export_mjcf(arm, muscles, tmp_path / "m.xml")))
    data = mujoco.MjData(model)
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TENDON, i) for i in range(model.ntendon)]
    assert names == list(muscles.names)
    grid = export_grid(arm)
    switches = wrap_switches(arm, muscles, grid)
    keep = np.ones((len(grid), len(names)), dtype=bool)
    for k, name in switches:
        keep[k, names.index(name)] = False
    # a path of zero length has no direction (the paper's elbow extensor at q2 = 0:
    # its two points coincide); MuJoCo takes a one-sided derivative there, we take 0
    keep &= muscles.lengths(grid) > 1e-12
    got = [_tendons(model, data, q) for q in grid]
    lengths = np.array([g[0] for g in got])
    arms = np.array([g[1] for g in got])
    assert keep.mean() > 0.98, sorted(switches.values())
    # MuJoCo's arc length is r acos(cos angle): about 1e-8 rad of round-off at small arcs
    assert np.max(np.abs(lengths - muscles.lengths(grid))[keep]) < 1e-9
    assert np.max(np.abs(arms - muscles.moment_arms(grid))[keep]) < 1e-9


def test_a_wrap_of_more_than_half_a_turn_is_refused_and_why(arm, tmp_path, monkeypatch):
    """The elbow flexor wrapped on its extension side goes round the back of the elbow,
    up to 222 deg at full flexion. MuJoCo takes the short way round there: written anyway
    (the refusal switched off), the file's tendon is not our path; so the exporter refuses."""
    from biarticular.export import mjcf

    text = biarticular.model.data_file("muscles_default.toml").read_text()
    flexion = '{ segment = 1, joint = "elbow", radius = 0.02, side = "flexion" }'
    assert flexion in text
    path = tmp_path / "long_way.toml"
    path.write_text(text.replace(flexion, flexion.replace("flexion", "extension")))
    muscles = biarticular.load_muscles(arm, path)
    with pytest.raises(biarticular.ModelError, match=r"elbow_flexor.*MuJoCo.*more than 180"):
        export_mjcf(arm, muscles, tmp_path / "long.xml")
    assert not (tmp_path / "long.xml").exists()
    monkeypatch.setattr(mjcf, "MAX_ARC", None)
    model = mujoco.MjModel.from_xml_path(str(export_mjcf(arm, muscles, tmp_path / "long.xml")))
    data = mujoco.MjData(model)
    grid = export_grid(arm)
    i = muscles.names.index("elbow_flexor")
    got = np.array([_tendons(model, data, q)[0][i] for q in grid])
    assert np.max(np.abs(got - muscles.lengths(grid)[:, i])) > 0.05


def test_muscle_actuators_carry_f_max_l_opt_l_slack(mjcf_file, muscles):
    model = mujoco.MjModel.from_xml_path(str(mjcf_file))
    for i in range(model.nu):
        gain = model.actuator_gainprm[i]
        lo, hi = model.actuator_lengthrange[i]
        l0 = (hi - lo) / (gain[1] - gain[0])  # MuJoCo's optimal length L0
        lt = lo - gain[0] * l0  # its tendon length LT
        assert gain[2] == muscles.f_max[i]
        assert l0 == pytest.approx(muscles.optimal_fiber_length[i], rel=1e-12)
        assert lt == pytest.approx(muscles.tendon_slack_length[i], abs=1e-12)
        assert gain[6] * l0 == pytest.approx(muscles.max_contraction_velocity[i], rel=1e-12)
        assert tuple(model.actuator_dynprm[i][:2]) == (0.015, 0.06)
