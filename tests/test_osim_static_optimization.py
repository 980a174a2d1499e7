"""Static optimization on an imported OpenSim model (arm26, its PathWraps deleted:
straight paths in both engines) against OpenSim 4.6 itself.

* ``OsimMuscleSet`` lengths and moment arms vs OpenSim's ``getLength`` /
  ``computeMomentArm`` over a grid of postures;
* the Thelen active gains of ``hill_terms`` (f_V at activation 1) vs OpenSim's
  ``Thelen2003Muscle::calcInextensibleTendonActiveFiberForce(s, 1.0)``, the
  force OpenSim's StaticOptimization scales by each activation, at random
  states; the passive term vs the muscle's passive fibre force along the
  tendon with its fibre at the rigid-tendon length;
* the activations of ``StaticOptimization(OsimMuscleSet, "activation2",
  passive=False)`` vs OpenSim's StaticOptimization (``AnalyzeTool``, activation
  exponent 2, the model's own six muscles, no reserves) along a smooth motion of
  both coordinates, at the same states: q from the coordinates file, q' and q''
  from OpenSim's own splines (``GCVSplineSet`` of degree 5 through q, then
  through q', as ``formCompleteStorages`` and ``StaticOptimization::begin`` build
  them), tau = Pinocchio's rnea on them;
* the same with every second muscle turned into a DeGrooteFregly2016Muscle
  (each muscle takes its own curve family);
* arm26 with its wraps: within the moment-arm difference of the two engines,
  and to OpenSim's activations when given OpenSim's own paths.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import without_wraps

from biarticular import StaticOptimization, thelen
from biarticular.errors import ModelError
from biarticular.osim import OsimMuscleSet, StraightPath, read_osim
from biarticular.static_optimization.hill_terms import hill_terms

osim = pytest.importorskip("opensim")

ARM26 = Path(__file__).parent / "data" / "arm26.osim"
#: lengths and moment arms vs OpenSim, m (measured 1.9e-16)
PATH_TOL = 1e-9
#: active gains vs calcInextensibleTendonActiveFiberForce, relative: at rest f_V = 1
#: (measured 1.8e-15); moving, OpenSim's calcfvInv stops its Newton iteration once the
#: velocity residual is below 1e-6 (then takes one more step; measured 5.6e-11)
GAIN_RTOL_REST = 1e-12
GAIN_RTOL_MOVING = 2e-10
#: activations vs OpenSim's StaticOptimization (measured 6.8e-8; IPOPT stops at its
#: convergence tolerance, and its constraint violation is about 5e-6 rad/s^2)
ACTIVATION_TOL = 1e-6
#: with its PathWraps, arm26's activations vs OpenSim's StaticOptimization (measured
#: 0.0117): the lengths agree to 2e-16 m along the motion but OpenSim's moment arms
#: (computeMomentArm, the generalized force of a unit tension, which its
#: StaticOptimization uses) are not -dL/dq where a path wraps (up to 4.1e-4 m here)
WRAPPED_ACTIVATION_TOL = 0.015


@pytest.fixture(scope="module")
def straight_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("osimso") / "arm26_straight.osim"
    path.write_text(without_wraps(ARM26.read_text()))
    return path


@pytest.fixture(scope="module")
def muscles(straight_file) -> OsimMuscleSet:
    return OsimMuscleSet(read_osim(straight_file))


@pytest.fixture(scope="module")
def reference(straight_file):
    """(OpenSim model, its state, coordinates, muscles) of the wrap-free file."""
    model = osim.Model(str(straight_file))
    state = model.initSystem()
    return model, state, model.getCoordinateSet(), model.getMuscles()


def _set_state(reference, q, v) -> None:
    model, state, coords, _ = reference
    for j in range(len(q)):
        coords.get(j).setValue(state, float(q[j]), False)
        coords.get(j).setSpeedValue(state, float(v[j]))
    model.realizeVelocity(state)


def _random_states(muscles, n: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    lo = np.array([c.range[0] for c in muscles.osim.coordinates])
    hi = np.array([c.range[1] for c in muscles.osim.coordinates])
    # the shoulder in its lower half, where no fibre goes slack (L > l_s)
    hi = np.minimum(hi, [1.5, hi[1]])
    lo = np.maximum(lo, [-1.0, lo[1]])
    return [(rng.uniform(lo, hi), rng.uniform(-3.0, 3.0, lo.shape)) for _ in range(n)]


# --------------------------------------------------------------------------- the set


def test_set_reads_the_file(muscles):
    m0 = muscles.osim.muscles[0]
    assert muscles.names == tuple(m.name for m in muscles.osim.muscles)
    assert muscles.arm.joint_names == ("r_shoulder_elev", "r_elbow_flex")
    assert muscles.curves == ("thelen2003",) * muscles.n
    assert muscles.f_max[0] == m0.max_isometric_force
    # OpenSim's max_contraction_velocity is in optimal lengths per second
    assert muscles.max_contraction_velocity[0] == m0.optimal_fiber_length * 10.0
    p = muscles.thelen_parameters[0]
    assert (p.kshape_active, p.kshape_passive, p.af, p.flen, p.fmax_tendon_strain) == (
        m0.properties["KshapeActive"], m0.properties["KshapePassive"], m0.properties["Af"],
        m0.properties["Flen"], m0.properties["FmaxTendonStrain"])
    # a property the file omits takes OpenSim 4.6's default
    assert p.fv_linear_extrap_threshold == thelen.ThelenCurveParameters().fv_linear_extrap_threshold
    # no compiled geometry: the checked path
    assert not hasattr(muscles, "kernel_tables")


def test_bounds_are_opensims(muscles, reference):
    _, _, _, ref = reference
    for i in range(muscles.n):
        assert muscles.min_control[i] == ref.get(i).getMinControl()
        assert muscles.max_control[i] == ref.get(i).getMaxControl()


def test_lengths_and_moment_arms_match_opensim(muscles, reference):
    _, state, coords, ref = reference
    shoulder = np.linspace(-1.0, 1.5, 7)
    elbow = np.linspace(0.0, 2.2, 7)
    worst = 0.0
    for a in shoulder:
        for b in elbow:
            q = np.array([a, b])
            _set_state(reference, q, np.zeros(2))
            L, R = muscles.lengths_and_moment_arms(q)
            for i in range(muscles.n):
                mu = ref.get(i)
                worst = max(worst, abs(L[i] - mu.getLength(state)))
                for j in range(2):
                    worst = max(worst, abs(R[i, j] - mu.computeMomentArm(state, coords.get(j))))
    assert worst < PATH_TOL, worst


def test_batches_and_one_call_forms(muscles):
    q = np.array([[0.1, 0.5], [0.4, 1.2], [-0.3, 2.0]])
    L, R = muscles.lengths_and_moment_arms(q)
    assert L.shape == (3, muscles.n) and R.shape == (3, muscles.n, 2)
    for k in range(3):
        Lk, Rk = muscles.lengths_and_moment_arms(q[k])
        assert np.array_equal(L[k], Lk) and np.array_equal(R[k], Rk)
    assert np.array_equal(muscles.lengths(q), L)
    assert np.array_equal(muscles.moment_arms(q), R)


# --------------------------------------------------------------------------- Hill terms


def test_thelen_gains_match_opensim_at_activation_one(muscles, reference):
    _, state, _, ref = reference
    rest, moving = 0.0, 0.0
    for k, (q, v) in enumerate(_random_states(muscles, 60, seed=1)):
        if k % 2 == 0:
            v = np.zeros(2)
        _set_state(reference, q, v)
        L, R = muscles.lengths_and_moment_arms(q)
        terms = hill_terms(muscles, L, -(R @ v), passive=False)
        theirs = np.array([ref.get(i).calcInextensibleTendonActiveFiberForce(state, 1.0)
                           for i in range(muscles.n)])
        err = float(np.max(np.abs(terms.gains / theirs - 1.0)))
        if k % 2 == 0:
            rest = max(rest, err)
        else:
            moving = max(moving, err)
            assert np.any(np.abs(terms.f_v - 1.0) > 0.05)  # a state where f_V matters
    assert rest < GAIN_RTOL_REST, rest
    assert moving < GAIN_RTOL_MOVING, moving


def test_thelen_passive_matches_opensim_at_the_rigid_fibre_length(muscles, reference):
    model, state, _, ref = reference
    worst, stretched = 0.0, 0
    for q, _v in _random_states(muscles, 20, seed=2):
        _set_state(reference, q, np.zeros(2))
        L = muscles.lengths(q)
        terms = hill_terms(muscles, L, np.zeros(muscles.n), passive=True)
        l_m = terms.l_norm * muscles.optimal_fiber_length
        for i in range(muscles.n):
            osim.ActivationFiberLengthMuscle.safeDownCast(ref.get(i)).setFiberLength(state, l_m[i])
        model.realizeDynamics(state)
        theirs = np.array([ref.get(i).getPassiveFiberForceAlongTendon(state)
                           for i in range(muscles.n)])
        stretched += int(np.sum(theirs > 1.0))
        worst = max(worst, float(np.max(np.abs(terms.passive - theirs))))
    assert stretched > 0  # some fibres beyond l_opt, where f_PE > 0
    assert worst < 1e-9, worst  # N, of forces up to 800 N (measured 1.4e-14)


# --------------------------------------------------------------------------- static optimization


def _columns(storage) -> tuple[np.ndarray, np.ndarray]:
    n = storage.getSize()
    k = storage.getColumnLabels().getSize() - 1
    t, out = np.empty(n), np.empty((n, k))
    for i in range(n):
        row = storage.getStateVector(i)
        t[i] = row.getTime()
        data = row.getData()
        out[i] = [data.get(j) for j in range(k)]
    return t, out


def _opensim_derivatives(coordinates: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times, q', q'') at the samples of a coordinates file, by OpenSim's splines:
    q' from the degree-5 GCV spline through q (``formCompleteStorages``), q'' from the
    one through those q' (``StaticOptimization::begin``'s ``GCVSplineSet(5, states)``)."""
    store = osim.Storage(str(coordinates))
    speeds = osim.GCVSplineSet(5, store).constructStorage(1)
    accelerations = osim.GCVSplineSet(5, speeds).constructStorage(1)
    t, v = _columns(speeds)
    t2, a = _columns(accelerations)
    assert np.array_equal(t, t2)
    return t, v, a


#: the motion: both coordinates, smooth sines inside their ranges, over 2 s of data;
#: the middle second analysed (the splines are least accurate at the data's ends)
TIMES = np.arange(-50, 151) / 100.0
_W = 2.0 * np.pi
MOTION = np.stack([0.25 + 0.2 * np.sin(_W * TIMES), 1.1 - 0.7 * np.cos(_W * TIMES)], axis=1)


def _against_opensim(path: Path, muscles, out: Path) -> tuple[float, int]:
    """(worst activation difference, count of activations at their lower bound) of
    ``StaticOptimization(muscles, "activation2", passive=False)`` vs OpenSim's
    StaticOptimization on ``path`` along ``MOTION``, at OpenSim's states."""
    from biarticular.export.opensim_static_optimization import opensim_static_optimization

    t_so, names, theirs = opensim_static_optimization(
        path, TIMES, MOTION, t_start=0.0, t_end=1.0, results_dir=out)
    assert names == list(muscles.names)
    assert len(t_so) == 101
    t_spline, v, a = _opensim_derivatives(out / "coordinates.sto")
    assert np.allclose(t_spline, TIMES, atol=1e-12)
    so = StaticOptimization(muscles, "activation2", passive=False)
    data = muscles.model.createData()
    worst, at_bound = 0.0, 0
    for k, t in enumerate(t_so):
        i = int(np.argmin(np.abs(TIMES - t)))
        assert abs(TIMES[i] - t) < 1e-9
        q = MOTION[i]
        tau = pin.rnea(muscles.model, data, q, v[i], a[i])
        ours = so.solve(q, v[i], tau).check().activations
        worst = max(worst, float(np.max(np.abs(ours - theirs[k]))))
        at_bound += int(np.sum(ours <= muscles.min_control + 1e-9))
    return worst, at_bound


def test_activations_match_opensims_static_optimization(straight_file, muscles, tmp_path):
    worst, at_bound = _against_opensim(straight_file, muscles, tmp_path)
    assert at_bound > 0  # OpenSim's lower bound 0.01 is active along the motion
    assert worst < ACTIVATION_TOL, worst


class _OpenSimPath:
    """One muscle's length and moment arms from OpenSim itself at q (nq,) rad:
    ``getLength`` and ``computeMomentArm`` (a path object for ``OsimMuscleSet``)."""

    def __init__(self, model, state, index: int):
        self.model, self.state = model, state
        self.muscle = model.getMuscles().get(index)
        self.coordinates = model.getCoordinateSet()

    def lengths_and_moment_arms(self, q):
        q = np.asarray(q, dtype=float)
        for j in range(len(q)):
            self.coordinates.get(j).setValue(self.state, float(q[j]), False)
        self.model.realizePosition(self.state)
        r = [self.muscle.computeMomentArm(self.state, self.coordinates.get(j))
             for j in range(len(q))]
        return self.muscle.getLength(self.state), np.array(r)


def test_wrapped_arm26_differs_from_opensim_by_its_moment_arms_alone(tmp_path):
    """arm26 with its wraps: our activations are within WRAPPED_ACTIVATION_TOL of
    OpenSim's StaticOptimization, and the whole difference is the moment arms: the
    same optimization on OpenSim's own lengths and moment arms gives its activations
    to ACTIVATION_TOL (measured 5.5e-8)."""
    osim_model = read_osim(ARM26)
    ours = OsimMuscleSet(osim_model)
    worst, _ = _against_opensim(ARM26, ours, tmp_path / "ours")
    assert worst < WRAPPED_ACTIVATION_TOL, worst
    model = osim.Model(str(ARM26))
    state = model.initSystem()
    theirs = OsimMuscleSet(osim_model, paths=[_OpenSimPath(model, state, i)
                                              for i in range(len(osim_model.muscles))])
    worst_theirs, _ = _against_opensim(ARM26, theirs, tmp_path / "theirs")
    assert worst_theirs < ACTIVATION_TOL, worst_theirs
    # lengths equal, moment arms not: the paths themselves, along the motion
    dL = dr = 0.0
    for q in MOTION[::10]:
        L1, r1 = ours.lengths_and_moment_arms(q)
        L2, r2 = theirs.lengths_and_moment_arms(q)
        dL, dr = max(dL, np.abs(L1 - L2).max()), max(dr, np.abs(r1 - r2).max())
    assert dL < PATH_TOL and 1e-5 < dr < 1e-3, (dL, dr)


def test_the_planar_set_keeps_its_fused_step(arm):
    """A MuscleSet (compiled geometry, no ``curves``, no bounds) still takes the fused
    compiled step, with the same answer as ``solve``."""
    import biarticular

    planar = biarticular.load_muscles(arm)
    so = StaticOptimization(planar, "activation2", passive=False)
    assert so.fused_problem is not None
    q, v = np.array([0.6, 0.9]), np.array([0.4, -0.7])
    tau = np.array([3.0, 1.5])
    forces, act, _ = so.solve_unchecked(q, v, tau)
    r = so.solve(q, v, tau)
    assert np.allclose(act, r.activations, atol=1e-9) and np.allclose(forces, r.forces)


def test_solve_unchecked_takes_the_checked_path(muscles):
    so = StaticOptimization(muscles, "activation2", passive=False)
    assert so.fused_problem is None
    q, v = np.array([0.3, 1.0]), np.array([0.5, -1.0])
    data = muscles.model.createData()
    tau = pin.rnea(muscles.model, data, q, v, np.zeros(2))
    r = so.solve(q, v, tau)
    forces, act, _ = so.solve_unchecked(q, v, tau)
    assert np.array_equal(forces, r.forces) and np.array_equal(act, r.activations)
    assert np.all(r.activations >= muscles.min_control - 1e-12)


@pytest.mark.parametrize("criterion", ["activation2", "force2", "volume2", "activation3",
                                       "minmax"])
def test_every_criterion_keeps_opensims_bounds(muscles, criterion):
    so = StaticOptimization(muscles, criterion, passive=False)
    for q, v in _random_states(muscles, 5, seed=4):
        # a torque the muscles make at activations in (0.01, 1): reachable, not at a bound
        L, R = muscles.lengths_and_moment_arms(q)
        g = hill_terms(muscles, L, -(R @ v), passive=False).gains
        tau = R.T @ (0.3 * g)
        r = so.solve(q, v, tau).check()
        assert np.all(r.activations >= muscles.min_control - 1e-9), r.activations
        assert np.all(r.activations <= muscles.max_control + 1e-9)


def test_a_path_object_can_be_dropped_in(muscles):
    class Scaled:
        """A path twice as long with twice the moment arms (any object with the method)."""

        def __init__(self, path):
            self.path = path

        def lengths_and_moment_arms(self, q):
            L, r = self.path.lengths_and_moment_arms(q)
            return 2.0 * L, 2.0 * r

    straight = [StraightPath(muscles.model, muscles.osim, m) for m in muscles.osim.muscles]
    same = OsimMuscleSet(muscles.osim, muscles.model, paths=straight)
    scaled = OsimMuscleSet(muscles.osim, muscles.model, paths=[Scaled(p) for p in straight])
    q = np.array([0.2, 0.9])
    L, R = muscles.lengths_and_moment_arms(q)
    assert np.array_equal(same.lengths(q), L)
    assert np.array_equal(scaled.lengths(q), 2.0 * L)
    assert np.array_equal(scaled.moment_arms(q), 2.0 * R)
    with pytest.raises(ValueError, match="one path per muscle"):
        OsimMuscleSet(muscles.osim, muscles.model, paths=straight[:-1])
    with pytest.raises(ValueError, match=r"BRA.*lengths_and_moment_arms"):
        OsimMuscleSet(muscles.osim, muscles.model, paths=[*straight[:-1], object()])


# --------------------------------------------------------------------------- mixed curves

#: Thelen2003Muscle properties a DeGrooteFregly2016Muscle does not have (OpenSim refuses
#: optimal_force on it)
_THELEN_ONLY = ("optimal_force", "FmaxTendonStrain", "FmaxMuscleStrain", "KshapeActive",
                "KshapePassive", "Af", "Flen", "activation_time_constant",
                "deactivation_time_constant")


def _with_degroote(text: str, names, pennated: bool) -> str:
    """The XML with the Thelen2003Muscles ``names`` turned into DeGrooteFregly2016Muscles
    (same Hill parameters and path; unpennated unless ``pennated``)."""
    for name in names:
        m = re.search(rf'<Thelen2003Muscle name="{name}">(.*?)</Thelen2003Muscle>', text, re.S)
        body = m.group(1)
        for tag in _THELEN_ONLY:
            body = re.sub(rf"<{tag}>[^<]*</{tag}>", "", body)
        if not pennated:
            body = re.sub(r"<pennation_angle_at_optimal>[^<]*</pennation_angle_at_optimal>",
                          "<pennation_angle_at_optimal>0</pennation_angle_at_optimal>", body)
        text = (text[:m.start()] + f'<DeGrooteFregly2016Muscle name="{name}">{body}'
                "</DeGrooteFregly2016Muscle>" + text[m.end():])
    return text


def _mixed_file(tmp_path, muscles, pennated: bool) -> Path:
    path = tmp_path / f"arm26_mixed_{'pennated' if pennated else 'unpennated'}.osim"
    path.write_text(_with_degroote(without_wraps(ARM26.read_text()), muscles.names[1::2],
                                   pennated))
    return path


@pytest.mark.parametrize("pennated", [False, True])
def test_mixed_curves_gains_match_opensim(muscles, tmp_path, pennated):
    """Every second muscle a DeGrooteFregly2016Muscle: each muscle takes its own family.
    OpenSim's De Groote calcInextensibleTendonActiveFiberForce is the force along the
    fibre, F_max f_L f_V, without the cos(alpha) of hill_terms (docs/osim.md)."""
    path = _mixed_file(tmp_path, muscles, pennated)
    mixed = OsimMuscleSet(read_osim(path))
    degroote = np.array([c == "degroote2016" for c in mixed.curves])
    assert degroote.sum() == mixed.n // 2 and not degroote[0]
    assert np.all(mixed.min_control[degroote] == 0.0)
    model = osim.Model(str(path))
    state = model.initSystem()
    ref = (model, state, model.getCoordinateSet(), model.getMuscles())
    worst, cos_seen = 0.0, 1.0
    for q, v in _random_states(mixed, 30, seed=3):
        _set_state(ref, q, v)
        L, R = mixed.lengths_and_moment_arms(q)
        terms = hill_terms(mixed, L, -(R @ v), passive=False)
        theirs = np.array([ref[3].get(i).calcInextensibleTendonActiveFiberForce(state, 1.0)
                           for i in range(mixed.n)])
        ours = np.where(degroote, terms.gains / terms.cos_pennation, terms.gains)
        cos_seen = min(cos_seen, float(np.min(terms.cos_pennation[degroote])))
        worst = max(worst, float(np.max(np.abs(ours / theirs - 1.0))))
    assert worst < GAIN_RTOL_MOVING, worst
    assert (cos_seen < 0.99) == pennated


def test_mixed_curves_activations_match_opensim(muscles, tmp_path):
    path = _mixed_file(tmp_path, muscles, pennated=False)
    worst, _ = _against_opensim(path, OsimMuscleSet(read_osim(path)), tmp_path / "so")
    assert worst < ACTIVATION_TOL, worst


def test_opensims_static_optimization_has_no_passive_force(muscles, tmp_path):
    """OpenSim replaces each muscle's tension by a_i g_i, so ``ignore_passive_fiber_force``
    changes nothing (here on De Groote muscles with up to 40 N of passive force along
    the motion): ``passive=False`` is its problem."""
    from biarticular.export.opensim_static_optimization import opensim_static_optimization

    path = _mixed_file(tmp_path, muscles, pennated=False)
    mixed = OsimMuscleSet(read_osim(path))
    passive = max(float(np.max(hill_terms(mixed, mixed.lengths(q), np.zeros(mixed.n)).passive))
                  for q in MOTION[50:151:10])
    assert passive > 10.0
    runs = [opensim_static_optimization(path, TIMES, MOTION, t_start=0.0, t_end=1.0,
                                        ignore_passive=flag)[2] for flag in (True, False)]
    assert np.array_equal(runs[0], runs[1])


# --------------------------------------------------------------------------- refusals


def test_a_wrapped_muscle_gets_its_wrapped_path():
    """The default paths follow the file: a muscle with a PathWrap is not silently
    straightened (its length differs from the straight one where the wrap engages)."""
    from biarticular.osim import StraightPath, WrappedPath

    osim = read_osim(ARM26)
    muscles = OsimMuscleSet(osim)
    i = muscles.names.index("TRIlong")
    assert isinstance(muscles.paths[i], WrappedPath)
    straight = StraightPath(muscles.model, osim, osim.muscles[i])
    q = np.array([0.0, 2.2])  # the elbow flexed: TRI wraps TRIlong (by 5 mm)
    assert abs(muscles.lengths(q)[i] - straight.lengths(q)) > 1e-3


def _edited(tmp_path, old: str, new: str) -> Path:
    text = without_wraps(ARM26.read_text())
    assert old in text
    path = tmp_path / "edited.osim"
    path.write_text(text.replace(old, new, 1))
    return path


def test_bad_properties_name_file_muscle_and_value(tmp_path):
    path = _edited(tmp_path, "<Af>0.29999999999999999</Af>", "<Af>-1</Af>")
    with pytest.raises(ModelError, match=r"edited.osim: <Thelen2003Muscle name='TRIlong'>: <Af>"):
        OsimMuscleSet(read_osim(path))
    path = _edited(tmp_path, '<Thelen2003Muscle name="TRIlat">',
                   '<Thelen2003Muscle name="TRIlat"><min_control>0.001</min_control>')
    with pytest.raises(ModelError, match=r"'TRIlat'>: <min_control> is 0.001"):
        OsimMuscleSet(read_osim(path))
    path = _edited(tmp_path, "<optimal_fiber_length>0.13400000000000001</optimal_fiber_length>",
                   "<optimal_fiber_length>0</optimal_fiber_length>")
    with pytest.raises(ModelError, match=r"'TRIlong'>: <optimal_fiber_length> is 0.0"):
        OsimMuscleSet(read_osim(path))


def test_unknown_curve_families_are_refused(muscles):
    class Renamed:
        def __init__(self, base, curves):
            self.__dict__.update({k: getattr(base, k) for k in (
                "names", "f_max", "optimal_fiber_length", "tendon_slack_length",
                "pennation_angle", "max_contraction_velocity", "arm", "passive_form",
                "lengths_and_moment_arms")})
            self.curves = curves
            self.thelen_parameters = base.thelen_parameters

    bad = Renamed(muscles, ("thelen2003",) * (muscles.n - 1) + ("hill1938",))
    with pytest.raises(ValueError, match="curves of BRA is 'hill1938'"):
        StaticOptimization(bad, "activation2")
    short = Renamed(muscles, ("thelen2003",))
    with pytest.raises(ValueError, match=f"1 entries for {muscles.n} muscles"):
        StaticOptimization(short, "activation2")
    three = Renamed(muscles, muscles.curves)
    three.arm = type(muscles.arm)(muscles.model, ("a", "b", "c"))
    with pytest.raises(ValueError, match=r"two joints; muscles\.arm has 3"):
        StaticOptimization(three, "activation2")
