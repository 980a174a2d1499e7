"""The OpenSim import on models of any size, against OpenSim 4.6 itself.

Two models built here with OpenSim's own API (``osim_builders``): a 3-muscle arm
with 2 coordinates and a 9-muscle arm with 3 (one coordinate about a tilted axis,
one muscle over a WrapCylinder), plus arm26 (tests/data, credits in
arm26.CREDITS.md) for the roles. Nothing here assumes six muscles or two
coordinates. Each quantity is checked against OpenSim loading the same file:

* the records: muscle and coordinate names and order, ranges (``getMuscles``,
  ``getCoordinateSet``);
* ``OsimMuscleSet`` lengths vs ``getLength`` on a grid (1e-9 m), moment arms vs
  central differences of ``getLength`` (h = 1e-6 rad; 1e-7 m);
* the Pinocchio mass matrix vs ``calcM`` (relative 1e-9), from the .osim and from
  the URDF + TOML round trip (``write_imported`` / ``import_osim``), whose lengths
  and moment arms equal the .osim set's;
* the roles and crossings (``muscle_roles``) vs the same rule applied to
  OpenSim's differenced moment arms on the same grid; arm26's against anatomy;
* ``check()``: the tendon strain at F_max vs each muscle's property read by
  OpenSim's API and vs OpenSim's own tendon curves (De Groote:
  ``calcTendonForceMultiplier`` / ``calcTendonForceLengthInverseCurve``; Thelen:
  ``getTendonForce`` with the fibre set so the tendon is l_s (1 + e_max) long);
* static optimization on the 3-muscle arm: R^T F = tau to 1e-8 N m (the
  2-coordinate solver refuses the 3-coordinate arm by name).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from biarticular import StaticOptimization, import_osim
from biarticular.errors import ModelError
from biarticular.osim import OsimMuscleSet, read_osim, write_imported
from biarticular.osim.muscle_roles import muscle_roles
from biarticular.osim.tendon_strain import degroote_tendon_force_length
from biarticular.static_optimization.hill_terms import hill_terms

osim = pytest.importorskip("opensim")
from osim_builders import nine_muscle_arm, three_muscle_arm  # noqa: E402 (needs opensim)

ARM26 = Path(__file__).parent / "data" / "arm26.osim"
#: lengths vs getLength, m
LENGTH_TOL = 1e-9
#: moment arms vs central differences of getLength (h = 1e-6 rad), m
MOMENT_ARM_TOL = 1e-7
FD_STEP = 1e-6
#: mass matrix vs calcM, relative to its largest entry
MASS_RTOL = 1e-9
#: R^T F vs tau, N m
TORQUE_TOL = 1e-8


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("anyn")
    return {"three": three_muscle_arm(d / "three_muscle_arm.osim"),
            "nine": nine_muscle_arm(d / "nine_muscle_arm.osim")}


@pytest.fixture(scope="module")
def sets(files) -> dict[str, OsimMuscleSet]:
    return {k: OsimMuscleSet(read_osim(p)) for k, p in files.items()}


class Reference:
    """OpenSim loading a file: lengths, differenced moment arms, mass matrix at q."""

    def __init__(self, path: Path):
        self.model = osim.Model(str(path))
        self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        self.coords = [cs.get(i) for i in range(cs.getSize())]
        ms = self.model.getMuscles()
        self.muscles = [ms.get(i) for i in range(ms.getSize())]

    def set(self, q) -> None:
        for c, v in zip(self.coords, q, strict=True):
            c.setValue(self.state, float(v), False)
        self.model.realizePosition(self.state)

    def lengths(self, q) -> np.ndarray:
        self.set(q)
        return np.array([m.getLength(self.state) for m in self.muscles])

    def moment_arms(self, q) -> np.ndarray:
        """(n, nq) -dL/dq by central differences of getLength, m."""
        q = np.asarray(q, dtype=float)
        out = np.empty((len(self.muscles), q.size))
        for j in range(q.size):
            dq = np.zeros(q.size)
            dq[j] = FD_STEP
            out[:, j] = -(self.lengths(q + dq) - self.lengths(q - dq)) / (2 * FD_STEP)
        return out

    def mass_matrix(self, q) -> np.ndarray:
        self.set(q)
        m = osim.Matrix()
        self.model.getMatterSubsystem().calcM(self.state, m)
        n = len(self.coords)
        return np.array([[m.get(i, j) for j in range(n)] for i in range(n)])


def _grid(muscles, k: int) -> np.ndarray:
    axes = [np.linspace(lo, hi, k) for lo, hi in zip(muscles.arm.q_min, muscles.arm.q_max,
                                                        strict=True)]
    return np.array(list(itertools.product(*axes)))


MODELS = ["three", "nine"]
SIZES = {"three": (3, 2), "nine": (9, 3)}


# --------------------------------------------------------------------------- records


@pytest.mark.parametrize("which", MODELS)
def test_names_coordinates_and_ranges_are_the_files(files, sets, which):
    ref, ours = Reference(files[which]), sets[which]
    assert (ours.n, ours.model.nq) == SIZES[which]
    assert ours.names == tuple(m.getName() for m in ref.muscles)
    assert ours.arm.joint_names == tuple(c.getName() for c in ref.coords)
    assert np.array_equal(ours.arm.q_min, [c.getRangeMin() for c in ref.coords])
    assert np.array_equal(ours.arm.q_max, [c.getRangeMax() for c in ref.coords])
    assert set(ours.curves) == {"thelen2003", "degroote2016"}


# --------------------------------------------------------------------------- geometry


@pytest.mark.parametrize("which", MODELS)
def test_lengths_and_moment_arms_match_opensim(files, sets, which):
    ref, ours = Reference(files[which]), sets[which]
    grid = _grid(ours, 5 if ours.model.nq == 2 else 4)
    worst_l = worst_r = 0.0
    for q in grid:
        L, R = ours.lengths_and_moment_arms(q)
        worst_l = max(worst_l, float(np.max(np.abs(L - ref.lengths(q)))))
        worst_r = max(worst_r, float(np.max(np.abs(R - ref.moment_arms(q)))))
    assert worst_l < LENGTH_TOL, worst_l
    assert worst_r < MOMENT_ARM_TOL, worst_r


def test_the_wrap_engages_somewhere(sets):
    """tri_lat's WrapCylinder is on the path over part of the elbow range, off elsewhere."""
    ours = sets["nine"]
    path = ours.paths[ours.names.index("tri_lat")]
    states = path.wrap_state(_grid(ours, 4))[0][:, 0].tolist()
    assert min(states) == -1 and max(states) >= 0, states


@pytest.mark.parametrize("which", MODELS)
def test_mass_matrix_matches_opensim_through_the_round_trip(files, sets, which, tmp_path):
    ref, ours = Reference(files[which]), sets[which]
    _, toml = write_imported(ours.osim, tmp_path)
    arm, back = import_osim(toml)
    assert back.names == ours.names and arm.joint_names == ours.arm.joint_names
    worst = 0.0
    for model in (ours.model, arm.model):
        data = model.createData()
        for q in _grid(ours, 4):
            m = pin.crba(model, data, q)
            m = np.triu(m) + np.triu(m, 1).T
            m_ref = ref.mass_matrix(q)
            worst = max(worst, float(np.abs(m - m_ref).max() / np.abs(m_ref).max()))
    assert worst < MASS_RTOL, worst
    for q in _grid(ours, 3):
        L, R = ours.lengths_and_moment_arms(q)
        L2, R2 = back.lengths_and_moment_arms(q)
        assert np.max(np.abs(L2 - L)) < 1e-12 and np.max(np.abs(R2 - R)) < 1e-12


# --------------------------------------------------------------------------- roles


def _reference_roles(ref: Reference, roles) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(crosses, roles, r) by the rule of ``muscle_roles`` on OpenSim's differenced r
    at the same postures."""
    r = np.array([ref.moment_arms(q) for q in roles.postures])
    crosses = np.abs(r).max(axis=0) > roles.cross_tol
    sign = np.where(np.all(r > roles.role_tol, axis=0), 1,
                    np.where(np.all(r < -roles.role_tol, axis=0), -1, 0))
    return crosses, np.where(crosses, sign, 0), r


@pytest.mark.parametrize("which", MODELS)
def test_roles_match_opensims_moment_arms(files, sets, which):
    ref, ours = Reference(files[which]), sets[which]
    roles = ours.range_roles
    crosses, expected, r = _reference_roles(ref, roles)
    assert np.max(np.abs(roles.moment_arms - r)) < MOMENT_ARM_TOL
    assert np.array_equal(ours.crosses, crosses)
    assert np.array_equal(ours.roles, expected)
    if which == "nine":  # all three roles occur
        assert set(expected[crosses].tolist()) == {0, 1, -1}
    for c in roles.changes:  # OpenSim's r changes sign between the two postures named
        i, j = ours.names.index(c.muscle), ours.arm.joint_names.index(c.coordinate)
        assert ref.moment_arms(c.before)[i, j] * ref.moment_arms(c.after)[i, j] < 0


def test_roles_of_the_built_arms(sets):
    three, nine = sets["three"], sets["nine"]
    assert three.range_roles.role("delt_ant", "shoulder_elev") == 1
    assert not three.crosses[three.names.index("delt_ant"), 1]
    assert three.range_roles.role("tri_short", "elbow_flex") == -1
    assert three.roles[three.names.index("biceps")].tolist() == [1, 1]
    for name in ("brachialis", "tri_lat", "brachiorad"):  # elbow only: forearm-humerus
        assert nine.crosses[nine.names.index(name)].tolist() == [False, False, True]
    assert nine.range_roles.role("tri_lat", "elbow_flex") == -1


def test_arm26_roles_match_anatomy_and_opensim():
    """arm26 with its wraps: BICshort flexes the shoulder only below ~7 deg (role 0
    over the full range), TRIlong extends the elbow, BRA flexes it without crossing
    the shoulder; and every role and crossing as OpenSim's differenced moment arms say."""
    ours = OsimMuscleSet(read_osim(ARM26))
    roles = ours.range_roles
    crosses, expected, _ = _reference_roles(Reference(ARM26), roles)
    assert np.array_equal(ours.crosses, crosses)
    assert np.array_equal(ours.roles, expected)
    shoulder, elbow = ours.arm.joint_names
    assert roles.role("BICshort", shoulder) == 0 and roles.role("BICshort", elbow) == 1
    change = next(c for c in roles.changes if (c.muscle, c.coordinate) == ("BICshort", shoulder))
    assert change.before[0] < math.radians(7.0) < change.after[0]
    assert roles.role("TRIlong", elbow) == -1 and roles.role("BRA", elbow) == 1
    assert roles.role("BIClong", elbow) == 1
    for name in ("BRA", "TRIlat", "TRImed"):
        assert not ours.crosses[ours.names.index(name), 0], name
    assert "BICshort" in str(roles)


def test_roles_refuse_bad_arguments(sets):
    ours = sets["nine"]
    with pytest.raises(ValueError, match="one count per coordinate"):
        muscle_roles(ours, points=[3, 3])
    with pytest.raises(ValueError, match=r"points\[1\]"):
        muscle_roles(ours, points=[3, 1, 3])
    with pytest.raises(ValueError, match=r"q_max\[2\]"):
        muscle_roles(ours, q_min=[0, 0, 1.0], q_max=[1, 1, 1.0])
    with pytest.raises(ValueError, match="one value per coordinate"):
        muscle_roles(ours, q_min=[0, 0], q_max=[1, 1])
    with pytest.raises(ValueError, match="no coordinate 'wrist'"):
        ours.range_roles.role("tri_lat", "wrist")


# --------------------------------------------------------------------------- check()


@pytest.mark.parametrize("which", [*MODELS, "arm26"])
def test_tendon_strain_at_f_max_is_opensims(files, which):
    path = ARM26 if which == "arm26" else files[which]
    ours = OsimMuscleSet(read_osim(path))
    ref = Reference(path)
    strain = ours.tendon_strain_at_f_max
    for i, m in enumerate(ref.muscles):
        d = osim.DeGrooteFregly2016Muscle.safeDownCast(m)
        if d is not None:
            assert ours.curves[i] == "degroote2016"
            assert strain[i] == pytest.approx(d.get_tendon_strain_at_one_norm_force(), abs=1e-15)
            # OpenSim's own tendon curve reaches F_max there
            assert abs(d.calcTendonForceMultiplier(1.0 + strain[i]) - 1.0) < 1e-12
            assert abs(d.calcTendonForceLengthInverseCurve(1.0) - (1.0 + strain[i])) < 1e-12
            for e in (0.0, 0.3 * strain[i], 1.7 * strain[i]):
                assert degroote_tendon_force_length(e, strain[i]) == pytest.approx(
                    d.calcTendonForceMultiplier(1.0 + e), abs=1e-12)
            continue
        t = osim.Thelen2003Muscle.safeDownCast(m)
        assert ours.curves[i] == "thelen2003"
        assert strain[i] == pytest.approx(t.get_FmaxTendonStrain(), abs=1e-15)
    # Thelen: the tendon force at l_T = l_s (1 + e_max), fibre set to the rest of the path
    q = (ours.arm.q_min + ours.arm.q_max) / 2
    ref.set(q)
    L = ours.lengths(q)
    checked = 0
    for i, m in enumerate(ref.muscles):
        t = osim.Thelen2003Muscle.safeDownCast(m)
        if t is None:
            continue
        along = L[i] - ours.tendon_slack_length[i] * (1.0 + strain[i])
        if along <= 0:
            continue
        h = ours.optimal_fiber_length[i] * math.sin(ours.pennation_angle[i])
        t.setFiberLength(ref.state, math.hypot(along, h))
        ref.model.realizeDynamics(ref.state)
        assert t.getTendonStrain(ref.state) == pytest.approx(strain[i], rel=1e-9)
        assert t.getTendonForce(ref.state) == pytest.approx(ours.f_max[i], rel=1e-9)
        checked += 1
    assert checked > 0


def test_check_reports_the_length_error_and_flags(sets):
    nine = sets["nine"]
    report = nine.check()
    ls, lopt = nine.tendon_slack_length, nine.optimal_fiber_length
    e = nine.tendon_strain_at_f_max
    assert np.allclose(report.length_error, ls * e, rtol=1e-15, atol=0)
    assert np.allclose(report.relative_error, ls * e / lopt, rtol=1e-15, atol=0)
    assert [nine.names[i] for i in np.flatnonzero(report.flagged)] == ["brachiorad"]
    assert not report.ok
    assert report.roles is nine.range_roles  # the default grid: the cached roles
    text = str(report)
    for name in nine.names:
        assert name in text
    assert "1 of 9 muscles" in text
    assert nine.check(threshold=0.2).ok
    with pytest.raises(ValueError, match="threshold"):
        nine.check(threshold=-1.0)
    coarse = nine.check(points=3)
    assert coarse.roles.postures.shape == (27, 3)


# --------------------------------------------------------------------------- static optimization


def test_static_optimization_makes_the_torque(sets):
    ours = sets["three"]
    so = StaticOptimization(ours, "activation2", passive=False)
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(5):
        q = rng.uniform(ours.arm.q_min, ours.arm.q_max)
        v = rng.uniform(-1.0, 1.0, 2)
        L, R = ours.lengths_and_moment_arms(q)
        g = hill_terms(ours, L, -(R @ v), passive=False).gains
        tau = R.T @ (rng.uniform(0.05, 0.6, ours.n) * g)  # a torque the muscles can make
        r = so.solve(q, v, tau).check()
        worst = max(worst, float(np.max(np.abs(R.T @ r.forces - tau))))
        assert np.all(r.activations >= ours.min_control - 1e-12)
    assert worst < TORQUE_TOL, worst


def test_static_optimization_names_the_coordinates_it_cannot_solve(sets):
    with pytest.raises(ValueError, match=r"two joints.*shoulder_rot"):
        StaticOptimization(sets["nine"], "activation2")


def test_a_bad_tendon_strain_is_refused_by_name(files, tmp_path):
    text = files["nine"].read_text()
    head, tail = text.split('<DeGrooteFregly2016Muscle name="tri_lat">', 1)
    tail = tail.replace("<tendon_strain_at_one_norm_force>0.040000000000000001"
                        "</tendon_strain_at_one_norm_force>",
                        "<tendon_strain_at_one_norm_force>-0.01</tendon_strain_at_one_norm_force>",
                        1)
    bad = tmp_path / "bad.osim"
    bad.write_text(head + '<DeGrooteFregly2016Muscle name="tri_lat">' + tail)
    with pytest.raises(ModelError, match=r"tri_lat.*tendon_strain_at_one_norm_force.*-0\.01"):
        OsimMuscleSet(read_osim(bad))
