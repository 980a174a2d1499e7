"""The arm and its muscles exported to OpenSim, loaded in the real OpenSim, compared with ours.

Independent sources: Pinocchio for the mass matrix and gravity torque, our
``MuscleSet`` (itself checked against Pinocchio and finite differences in
tests/test_muscles.py) for the paths, ``biarticular.hill`` for the curves, and
``biarticular.box_qp`` for static optimization. OpenSim computes its side
with its own code: ``calcM``, ``InverseDynamicsSolver``, ``GeometryPath``
with ``WrapCylinder``, ``MomentArmSolver``, ``StaticOptimization``.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from helpers import EXPORT_GRID, export_grid, wrap_switches

import biarticular
from biarticular import hill
from biarticular.box_qp import solve_box_qp
from biarticular.export import export_osim

osim = pytest.importorskip("opensim")


@pytest.fixture(scope="module")
def muscles(arm):
    return biarticular.load_muscles(arm)


@pytest.fixture(scope="module")
def osim_file(arm, muscles, tmp_path_factory):
    return export_osim(arm, muscles, tmp_path_factory.mktemp("osim") / "arm.osim")


def _load(path, *, forces=True):
    model = osim.Model(str(path))
    if not forces:
        for i in range(model.getForceSet().getSize()):
            model.updForceSet().get(i).set_appliesForce(False)
    return model, model.initSystem()


def _set_posture(model, state, q):
    coords = model.getCoordinateSet()
    for j in range(2):
        coords.get(j).setValue(state, float(q[j]), False)
        coords.get(j).setSpeedValue(state, 0.0)
    model.realizePosition(state)


def _leaves(path) -> dict[str, str]:
    """Leaf elements of an XML file: "Tag[name]/Tag[name]/..." -> text."""
    import xml.etree.ElementTree as ET

    out = {}

    def walk(el, prefix):
        key = f"{prefix}/{el.tag}[{el.get('name', '')}]"
        children = list(el)
        if not children:
            out[key] = (el.text or "").strip()
        for child in children:
            walk(child, key)

    walk(ET.parse(path).getroot(), "")
    return out


def _same_text(a: str, b: str) -> bool:
    try:
        return np.array_equal(np.array(a.split(), dtype=float), np.array(b.split(), dtype=float))
    except ValueError:
        return a.lower() == b.lower()


def _unread_elements(path, tmp_path) -> list[str]:
    """Elements of ``path`` that OpenSim did not read: absent, or with another value,
    when OpenSim writes the loaded model back out (it drops elements it does not know,
    silently, even at log level debug)."""
    model = osim.Model(str(path))
    reprint = tmp_path / f"reprint_{path.name}"
    model.printToXML(str(reprint))
    ours, theirs = _leaves(path), _leaves(reprint)
    return [k for k, v in ours.items() if k not in theirs or not _same_text(v, theirs[k])]


def test_opens_without_warnings_and_every_element_is_read(osim_file, capfd, tmp_path):
    model, _ = _load(osim_file)
    out, err = capfd.readouterr()
    assert model.getNumBodies() == 2 and model.getCoordinateSet().getSize() == 2
    log = (out + err).lower()
    assert "warn" not in log and "error" not in log and "unrecognized" not in log, out + err
    assert _unread_elements(osim_file, tmp_path) == []
    # the check sees an element OpenSim does not know
    bogus = tmp_path / "bogus.osim"
    bogus.write_text(osim_file.read_text().replace(
        "<gravity>", "<no_such_element>1</no_such_element><gravity>"))
    assert [k.rsplit("/", 1)[-1] for k in _unread_elements(bogus, tmp_path)] == [
        "no_such_element[]"]


def test_header_names_version_preset_and_sources(osim_file, arm, muscles):
    head = osim_file.read_text()[:600]
    assert f"biarticular {biarticular.__version__}" in head
    assert "preset 'default'" in head and arm.urdf_path.name in head and muscles.source.name in head


def test_bodies_joints_and_limits(osim_file, arm):
    model, _ = _load(osim_file)
    for j, name in enumerate(arm.joint_names):
        c = model.getCoordinateSet().get(name)
        assert (c.getRangeMin(), c.getRangeMax()) == (arm.q_min[j], arm.q_max[j])
    for jid, link in ((1, arm.link_names[1]), (2, arm.link_names[2])):
        body = model.getBodySet().get(link)
        assert body.getMass() == arm.model.inertias[jid].mass


def test_mass_matrix_and_gravity_equal_pinocchio(osim_file, arm):
    model, state = _load(osim_file, forces=False)
    solver = osim.InverseDynamicsSolver(model)
    data = arm.model.createData()
    M = osim.Matrix()
    worst_m = worst_g = 0.0
    grid = export_grid(arm)
    for q in grid:
        _set_posture(model, state, q)
        model.getMatterSubsystem().calcM(state, M)
        m_osim = np.array([[M.get(i, j) for j in range(2)] for i in range(2)])
        g_osim = solver.solve(state, osim.Vector(2, 0.0))
        g_osim = np.array([g_osim.get(0), g_osim.get(1)])
        m_pin = pin.crba(arm.model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(arm.model, data, q)
        worst_m = max(worst_m, np.max(np.abs(m_osim - m_pin)) / np.max(np.abs(m_pin)))
        worst_g = max(worst_g, np.max(np.abs(g_osim - g_pin)) / np.max(np.abs(g_pin)))
    assert len(grid) == EXPORT_GRID**2
    assert worst_m < 1e-9, worst_m
    assert worst_g < 1e-9, worst_g


def test_lengths_and_moment_arms_equal_ours(osim_file, arm, muscles):
    model, state = _load(osim_file)
    coords = [model.getCoordinateSet().get(j) for j in range(2)]
    osim_muscles = [model.getMuscles().get(name) for name in muscles.names]
    grid = export_grid(arm)
    switches = wrap_switches(arm, muscles, grid)
    lengths, arms = muscles.lengths(grid), muscles.moment_arms(grid)
    worst_l = worst_r = 0.0
    for k, q in enumerate(grid):
        _set_posture(model, state, q)
        for i, m in enumerate(osim_muscles):
            if (k, muscles.names[i]) in switches:
                continue
            worst_l = max(worst_l, abs(m.getLength(state) - lengths[k, i]))
            r = np.array([m.computeMomentArm(state, c) for c in coords])
            worst_r = max(worst_r, np.max(np.abs(r - arms[k, i])))
    assert len(switches) <= 0.01 * grid.size, sorted(switches.values())
    assert worst_l < 1e-9, worst_l
    assert worst_r < 1e-9, worst_r


def test_paper_preset_lengths_and_moment_arms(arm, tmp_path):
    """Straight paths, tendon slack 0: OpenSim accepts both; a zero-length segment
    (the paper's elbow extensor at q2 = 0) has no direction, so those postures are skipped."""
    paper = biarticular.load_muscles(arm, "paper")
    model, state = _load(export_osim(arm, paper, tmp_path / "paper.osim"))
    coords = [model.getCoordinateSet().get(j) for j in range(2)]
    grid = export_grid(arm)
    grid = grid[np.abs(grid[:, 1]) > 1e-9]
    worst_l = worst_r = 0.0
    for q in grid:
        _set_posture(model, state, q)
        for i, name in enumerate(paper.names):
            m = model.getMuscles().get(name)
            worst_l = max(worst_l, abs(m.getLength(state) - paper.lengths(q)[i]))
            r = np.array([m.computeMomentArm(state, c) for c in coords])
            worst_r = max(worst_r, np.max(np.abs(r - paper.moment_arms(q)[i])))
    assert worst_l < 1e-9 and worst_r < 1e-9, (worst_l, worst_r)


def test_hill_parameters_and_curves_carried_over(osim_file, muscles):
    model, _ = _load(osim_file)
    for i, name in enumerate(muscles.names):
        m = osim.DeGrooteFregly2016Muscle.safeDownCast(model.getMuscles().get(name))
        assert m.getMaxIsometricForce() == muscles.f_max[i]
        assert m.getOptimalFiberLength() == muscles.optimal_fiber_length[i]
        assert m.getTendonSlackLength() == muscles.tendon_slack_length[i]
        assert m.getPennationAngleAtOptimalFiberLength() == 0.0
        assert m.getMaxContractionVelocity() * muscles.optimal_fiber_length[i] == pytest.approx(
            muscles.max_contraction_velocity[i], rel=1e-15)
        assert m.get_ignore_tendon_compliance()
    m = osim.DeGrooteFregly2016Muscle.safeDownCast(model.getMuscles().get(0))
    l_norm = np.linspace(0.4, 1.7, 131)
    v_norm = np.linspace(-1.0, 1.0, 101)
    f_l = np.array([m.calcActiveForceLengthMultiplier(x) for x in l_norm])
    f_v = np.array([osim.DeGrooteFregly2016Muscle.calcForceVelocityMultiplier(x) for x in v_norm])
    f_pe = np.array([m.calcPassiveForceMultiplier(x) for x in l_norm])
    assert np.max(np.abs(f_l - hill.active_force_length(l_norm))) < 1e-14
    assert np.max(np.abs(f_v - hill.force_velocity(v_norm))) < 1e-14
    # The passive curve does not carry over: OpenSim shifts it to be 0 at l~ = 0.2
    # (docs/hill.md); it equals ours rescaled, (f_PE + c) / (1 + c), c = -f_PE(0.2).
    c = -float(hill.passive_force_length(0.2))
    assert np.max(np.abs(f_pe - (hill.passive_force_length(l_norm) + c) / (1 + c))) < 1e-14
    assert np.max(np.abs(f_pe - hill.passive_force_length(l_norm))) > 1e-3


def test_reserves_are_coordinate_actuators(arm, muscles, tmp_path):
    model, _ = _load(export_osim(arm, muscles, tmp_path / "r.osim", reserves=2.5))
    for joint in arm.joint_names:
        act = osim.CoordinateActuator.safeDownCast(model.getForceSet().get(f"reserve_{joint}"))
        assert act.getOptimalForce() == 2.5 and act.get_coordinate() == joint


def _our_activations(arm, muscles, motion, times):
    """min sum a^2 s.t. sum_i a_i F_max f_L f_V cos(alpha) R_i = tau, 0 <= a <= 1, per frame:
    OpenSim's formulation without passive force, solved by our exact box QP, tau from
    Pinocchio's inverse dynamics of the exact motion."""
    data = arm.model.createData()
    d = motion(times)
    out = []
    for q, v, a in zip(d.q, d.v, d.a, strict=True):
        tau = pin.rnea(arm.model, data, q, v, a)
        state = hill.fiber_state(muscles.lengths(q), muscles.velocities(q, v), muscles)
        cap = (muscles.f_max * hill.active_force_length(state.l_norm)
               * hill.force_velocity(state.v_norm) * state.cos_pennation)
        n = len(muscles.names)
        result = solve_box_qp(cap[:, None] * muscles.moment_arms(q), tau, np.ones(n), np.ones(n))
        assert result.solved
        out.append(result.forces)
    return np.array(out)


def test_static_optimization_activations_equal_our_qp(arm, muscles, osim_file, tmp_path):
    from biarticular.export.opensim_static_optimization import opensim_static_optimization

    motion = biarticular.BendStretch()
    # three periods of data, the middle one analysed: OpenSim differentiates splines
    # through the coordinates, least accurate at the ends of the data
    times = np.arange(-100, 201) / 100.0
    t_so, names, act = opensim_static_optimization(
        osim_file, times, motion(times).q, t_start=0.0, t_end=1.0, results_dir=tmp_path)
    assert names == list(muscles.names)
    assert len(t_so) == 101 and np.allclose(t_so, times[100:201], atol=1e-12)
    ours = _our_activations(arm, muscles, motion, t_so)
    worst = np.max(np.abs(act - ours), axis=1)
    assert np.all(worst < 1e-4), (float(worst.max()), t_so[int(worst.argmax())])
    # and biarticular's own StaticOptimization, OpenSim's criterion without passive force
    so = biarticular.StaticOptimization(muscles, criterion="activation2", passive=False)
    data, d = arm.model.createData(), motion(t_so)
    for k, (q, v, a) in enumerate(zip(d.q, d.v, d.a, strict=True)):
        tau = pin.rnea(arm.model, data, q, v, a)
        mine = so.solve(q, v, tau).check().activations
        assert np.max(np.abs(mine - act[k])) < 1e-4, (k, float(np.max(np.abs(mine - act[k]))))
