"""An imported model written as MJCF (``export.mjcf_imported``) and opened in MuJoCo itself:
mass matrix (``mj_fullM``) and gravity (``qfrc_bias`` at rest) against Pinocchio's crba and
generalized gravity, tendon lengths and moment arms (``ten_length``, ``ten_J``) against our
paths, on arm26 with straight paths and on the 3-coordinate arm built in the tests (a tilted
axis, a wrap cylinder); what MuJoCo cannot hold refused, naming it, with nothing written.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import without_wraps

from biarticular import import_osim
from biarticular.errors import ModelError
from biarticular.export.mjcf_imported import imported_mjcf_text, write_imported_mjcf

mujoco = pytest.importorskip("mujoco")

ARM26 = Path(__file__).parent / "data" / "arm26.osim"
#: mass matrix relative to its largest entry, gravity N m, lengths and moment arms m
MASS_RTOL, GRAVITY_TOL, PATH_TOL = 1e-12, 1e-12, 1e-12


def _mujoco_at(model, data, q):
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    J = np.zeros((model.ntendon, model.nv))
    mujoco.mju_sparse2dense(J, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr,
                            model.ten_J_colind)
    return M, data.qfrc_bias.copy(), data.ten_length.copy(), -J


def _compare(path: Path, wraps: str, n: int = 25, seed: int = 0):
    """Worst (mass matrix, gravity, lengths, moment arms) differences per muscle, and the
    MuJoCo model, over n random postures within the ranges."""
    arm, muscles = import_osim(path)
    m = mujoco.MjModel.from_xml_string(imported_mjcf_text(arm.model, arm.osim, muscles, wraps))
    d = mujoco.MjData(m)
    model = arm.model
    data = model.createData()
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    n_m = len(muscles.names)
    worst = {"M": 0.0, "G": 0.0, "L": np.zeros(n_m), "R": np.zeros(n_m)}
    for _ in range(n):
        q = lo + (hi - lo) * rng.random(model.nq)
        M, G, L, R = _mujoco_at(m, d, q)
        H = pin.crba(model, data, q)
        H = np.triu(H) + np.triu(H, 1).T
        worst["M"] = max(worst["M"], np.abs(M - H).max() / np.abs(H).max())
        G_pin = pin.computeGeneralizedGravity(model, data, q)
        worst["G"] = max(worst["G"], np.abs(G - G_pin).max())
        L_ours, R_ours = muscles.lengths_and_moment_arms(q)
        worst["L"] = np.maximum(worst["L"], np.abs(L - L_ours))
        worst["R"] = np.maximum(worst["R"], np.abs(R - R_ours).max(axis=-1))
    return worst, m, muscles


def test_arm26_with_straight_paths_is_the_same_model_in_mujoco(tmp_path):
    straight = tmp_path / "arm26_straight.osim"
    straight.write_text(without_wraps(ARM26.read_text()))
    worst, m, _ = _compare(straight, "all")
    assert worst["M"] < MASS_RTOL and worst["G"] < GRAVITY_TOL, worst
    assert worst["L"].max() < PATH_TOL and worst["R"].max() < PATH_TOL, worst
    assert m.nq == 2 and m.ntendon == m.nu == 6
    # the muscle actuators: F_max cos(alpha0) along the tendon (MuJoCo has no pennation)
    arm, _ = import_osim(straight)
    for k, om in enumerate(arm.osim.muscles):
        expected = om.max_isometric_force * np.cos(om.pennation_angle_at_optimal)
        assert abs(m.actuator_gainprm[k, 2] - expected) < 1e-9 * expected  # MuJoCo's force


def test_a_tilted_three_coordinate_arm_with_a_wrap_cylinder(tmp_path):
    pytest.importorskip("opensim")
    sys.path.insert(0, str(Path(__file__).parent))
    from osim_builders import nine_muscle_arm

    path = nine_muscle_arm(tmp_path / "nine.osim")
    worst, m, muscles = _compare(path, "all")
    assert m.nq == 3 and worst["M"] < MASS_RTOL and worst["G"] < GRAVITY_TOL, worst
    arm, _ = import_osim(path)
    wrapped = [i for i, om in enumerate(arm.osim.muscles) if om.path_wraps]
    straight = [i for i in range(len(muscles.names)) if i not in wrapped]
    assert wrapped and straight
    assert worst["L"][straight].max() < PATH_TOL and worst["R"][straight].max() < PATH_TOL
    # the elbow cylinder's muscle runs perpendicular to its axis: MuJoCo's wrap (a geodesic
    # on the cylinder, side from the side site) and OpenSim's WrapCylinder::wrapLine are
    # then the same tangent-arc-tangent path, so its lengths agree too ...
    assert worst["L"][wrapped].max() < PATH_TOL and worst["R"][wrapped].max() < 1e-10
    # ... and it does wrap: against the straight export, its MuJoCo length changes
    straight_only, _, _ = _compare(path, "none")
    assert straight_only["L"][straight].max() < PATH_TOL
    assert straight_only["L"][wrapped].max() > 1e-3, straight_only["L"][wrapped]


def test_what_mujoco_cannot_hold_is_refused_and_nothing_is_written(tmp_path):
    arm, muscles = import_osim(ARM26)
    target = tmp_path / "arm26.xml"
    with pytest.raises(ModelError, match=r"TRIlong.*WrapEllipsoid 'TRIlonghh'.*spheres and "
                                         r"cylinders"):
        write_imported_mjcf(arm.model, arm.osim, muscles, target, "all")
    with pytest.raises(ModelError, match=r"TRIlong.*already wraps 'TRI'"):
        write_imported_mjcf(arm.model, arm.osim, muscles, target, "cylinders")
    with pytest.raises(ValueError, match="wraps must be one of"):
        write_imported_mjcf(arm.model, arm.osim, muscles, target, "some")
    assert not target.exists() and not list(tmp_path.iterdir())


def test_cli_writes_the_mjcf_of_an_import(tmp_path):
    out = tmp_path / "arm26.xml"
    run = [sys.executable, "-m", "biarticular", "export", str(out), "--from", str(ARM26)]
    done = subprocess.run(run, capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "WrapEllipsoid" in done.stderr and not out.exists()
    done = subprocess.run(run + ["--wraps", "none"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nq == 2 and m.ntendon == 6
    done = subprocess.run(run + ["--wraps", "none"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "exists" in done.stderr
    done = subprocess.run([sys.executable, "-m", "biarticular", "export", str(tmp_path / "a.xml"),
                           "--wraps", "none"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 1 and "--wraps is for --from" in done.stderr
