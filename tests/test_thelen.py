"""``biarticular.thelen`` against OpenSim 4.6's ``Thelen2003Muscle`` itself.

OpenSim's python bindings expose none of the muscle's curve functions (calcfal,
calcfpe, calcdlceN, calcfvInv, calcfse are private), so each test builds a
one-muscle model (ground, a block on a slider along x, the muscle from the
ground's origin to the block's: musculotendon length = the slider coordinate),
sets the fibre length, activation and musculotendon length in a state and
reads what the muscle computes from them at Stage::Dynamics:
``getActiveForceLengthMultiplier`` (calcfal), ``getPassiveForceMultiplier``
(calcfpe), ``getForceVelocityMultiplier`` with ``getNormalizedFiberVelocity``
(calcdlceN: the fibre velocity from the equilibrium f_V), ``getTendonStrain``,
``getTendonForce`` (calcfse), ``getTendonStiffness`` (calcDfseDtlN F_max / l_s),
``getFiberStiffness`` ((a f_V calcDfalDlceN + calcDfpeDlceN) F_max / l_opt).
The one curve function exposed, ``calcActiveFiberForceAlongTendon(a, l_M, v_M)``
= F_max a f_L calcfvInv(v) cos(alpha), checks ``force_velocity`` against
OpenSim's Newton inverse directly. F_max = 1 N, no pennation.

Tolerance: |ours - OpenSim| <= 1e-12 max(1, |OpenSim|) (absolute for values
up to 1, relative above) on every grid (measured: 1.3e-15 at worst), except
against calcfvInv, whose Newton iteration stops at a velocity residual of 1e-6:
1e-10 there (measured 1.9e-11), with ours shown to be the exact root.
Two parameter sets: OpenSim's defaults, and one with every curve parameter changed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from biarticular import thelen
from biarticular.thelen import OPENSIM_PROPERTIES, ThelenCurveParameters

TOL = 1e-12
L_OPT, L_SLACK, F_MAX = 0.1, 0.2, 1.0

DEFAULT = ThelenCurveParameters()
CHANGED = ThelenCurveParameters(
    kshape_active=0.3, kshape_passive=4.0, fmax_muscle_strain=0.5, fmax_tendon_strain=0.033,
    af=0.3, flen=1.8, fv_linear_extrap_threshold=0.9, minimum_activation=0.02,
    max_contraction_velocity=8.0,
)
PARAMS = [pytest.param(DEFAULT, id="opensim-defaults"), pytest.param(CHANGED, id="changed")]


def close(ours, theirs, tol=TOL) -> float:
    """The largest error |ours - theirs| / max(1, |theirs|); asserts it is <= tol."""
    ours, theirs = np.asarray(ours, float), np.asarray(theirs, float)
    err = np.abs(ours - theirs) / np.maximum(1.0, np.abs(theirs))
    worst = float(np.max(err))
    i = int(np.argmax(err))
    assert worst <= tol, (f"error {worst:.3g} at entry {i}: ours {ours.flat[i]!r}, "
                          f"OpenSim {theirs.flat[i]!r}")
    return worst


class OneMuscle:
    """A Thelen2003Muscle on a slider, with ``params`` set as its OpenSim properties."""

    def __init__(self, osim, params: ThelenCurveParameters):
        self.osim = osim
        model = osim.Model()
        ground = model.getGround()
        body = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(1e-3))
        model.addBody(body)
        joint = osim.SliderJoint("slider", ground, osim.Vec3(0), osim.Vec3(0),
                                 body, osim.Vec3(0), osim.Vec3(0))
        model.addJoint(joint)
        muscle = osim.Thelen2003Muscle("muscle", F_MAX, L_OPT, L_SLACK, 0.0)
        for field, prop in OPENSIM_PROPERTIES.items():
            getattr(muscle, f"set_{prop}")(getattr(params, field))
        muscle.setMinControl(params.minimum_activation)
        muscle.addNewPathPoint("origin", ground, osim.Vec3(0))
        muscle.addNewPathPoint("insertion", body, osim.Vec3(0))
        model.addForce(muscle)
        self.model, self.state = model, model.initSystem()
        self.muscle = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get("muscle"))
        self.coordinate = joint.getCoordinate()

    def sample(self, l_norm, activation, length) -> dict[str, float]:
        """OpenSim's quantities at fibre length l_norm l_opt, activation, musculotendon length."""
        m, s = self.muscle, self.state
        self.coordinate.setValue(s, float(length), False)
        m.setActivation(s, float(activation))
        m.setFiberLength(s, float(l_norm) * L_OPT)
        self.model.realizeDynamics(s)
        return {
            "activation": m.getActivation(s), "l_norm": m.getNormalizedFiberLength(s),
            "f_l": m.getActiveForceLengthMultiplier(s), "f_pe": m.getPassiveForceMultiplier(s),
            "f_v": m.getForceVelocityMultiplier(s), "v_norm": m.getNormalizedFiberVelocity(s),
            "v": m.getFiberVelocity(s), "strain": m.getTendonStrain(s),
            "tendon_force": m.getTendonForce(s), "tendon_stiffness": m.getTendonStiffness(s),
            "fiber_stiffness": m.getFiberStiffness(s),
        }

    def samples(self, rows) -> dict[str, np.ndarray]:
        out = [self.sample(*row) for row in rows]
        return {k: np.array([o[k] for o in out]) for k in out[0]}


_MUSCLES: dict[ThelenCurveParameters, OneMuscle] = {}


def one_muscle(params: ThelenCurveParameters) -> OneMuscle:
    osim = pytest.importorskip("opensim")
    if params not in _MUSCLES:
        _MUSCLES[params] = OneMuscle(osim, params)
    return _MUSCLES[params]


# --------------------------------------------------------------------------- against OpenSim


@pytest.mark.parametrize("params", PARAMS)
def test_force_length_curves_and_their_derivatives_match_opensim(params):
    m = one_muscle(params)
    for field, prop in OPENSIM_PROPERTIES.items():  # the parameters reached the muscle
        assert getattr(m.muscle, f"get_{prop}")() == getattr(params, field), prop
    l_norm = np.concatenate([np.linspace(0.05, 2.2, 431), [1.0, 1.0 + 1e-9, 1.0 - 1e-9]])
    o = m.samples([(x, 0.5, x * L_OPT + L_SLACK) for x in l_norm])
    close(o["l_norm"], l_norm, 1e-15)
    close(thelen.active_force_length(o["l_norm"], params), o["f_l"])
    close(thelen.passive_force_length(o["l_norm"], params), o["f_pe"])
    assert np.all(o["f_pe"][o["l_norm"] <= 1.0] == 0.0) and np.all(o["f_pe"][o["l_norm"] > 1.0] > 0)
    # dFm/dlce = (a f_V f_L' + f_PE') F_max / l_opt, with OpenSim's own f_V of the state
    stiffness = (o["activation"] * o["f_v"]
                 * thelen.active_force_length_derivative(o["l_norm"], params)
                 + thelen.passive_force_length_derivative(o["l_norm"], params)) * F_MAX / L_OPT
    close(stiffness, o["fiber_stiffness"])


def _fv_rows(params):
    """(l_norm, a, l_MT) whose equilibrium f_V = (f_T - f_PE) / (a f_L) spans -3..1.2 t Flen."""
    rows = []
    top = 1.2 * params.fv_linear_extrap_threshold * params.flen
    for a in (params.minimum_activation, 0.1, 0.5, 1.0):
        for x in (0.7, 1.0, 1.5):
            f_l = float(thelen.active_force_length(x, params))
            f_pe = float(thelen.passive_force_length(x, params))
            for f_v in np.linspace(-3.0, top, 211):
                f_t = a * f_l * f_v + f_pe
                if f_t > 1e-3:  # a tendon in tension (f_T = 0 would leave f_V to the slack tendon)
                    strain = float(thelen.tendon_strain_at(f_t, params))
                    rows.append((x, a, x * L_OPT + L_SLACK * (1.0 + strain)))
    return rows


@pytest.mark.parametrize("params", PARAMS)
def test_force_velocity_matches_opensim_on_every_branch(params):
    o = one_muscle(params).samples(_fv_rows(params))
    f_v, v, a = o["f_v"], o["v_norm"], o["activation"]
    t_flen = params.fv_linear_extrap_threshold * params.flen
    # the grid reaches both extrapolations and both branches of eq. 6-7
    for region in (f_v < 0, (0 < f_v) & (f_v < 1), (1 < f_v) & (f_v < t_flen), f_v > t_flen):
        assert np.count_nonzero(region) >= 20
    # OpenSim's forward relation: calcdlceN at its equilibrium f_V
    close(thelen.force_velocity_inverse(f_v, a, params), v)
    # and the exact inverse of it, clamped at 0 as calcfvInv is
    close(thelen.force_velocity(v, a, params), np.maximum(f_v, 0.0))
    close(v * params.max_contraction_velocity * L_OPT, o["v"])


@pytest.mark.parametrize("params", PARAMS)
def test_force_velocity_matches_opensims_newton_inverse_calcfvInv(params):
    m = one_muscle(params)
    worst = 0.0
    for a in (params.minimum_activation, 0.3, 1.0):
        for x in (0.8, 1.2):
            f_l = float(thelen.active_force_length(x, params))
            v_norm = np.linspace(-1.3, 1.3, 261)
            theirs = np.array([
                m.muscle.calcActiveFiberForceAlongTendon(
                    a, x * L_OPT, v * params.max_contraction_velocity * L_OPT)
                for v in v_norm
            ]) / (F_MAX * a * f_l)
            ours = thelen.force_velocity(v_norm, a, params)
            worst = max(worst, float(np.max(np.abs(ours - theirs))))
            # ours is the root: its velocity residual is round-off, Newton's is not always
            live = ours > 0
            residual = thelen.force_velocity_inverse(ours[live], a, params) - v_norm[live]
            assert np.max(np.abs(residual)) <= 2e-15
    # calcfvInv stops Newton's iteration once its velocity residual is < 1e-6 (then
    # takes one more step), so it is not exact: measured max |f_V difference|
    # 7.2e-12 (defaults) and 1.9e-11 (changed), both at |v~| = 0.01, a = 1, next to the
    # kink at v~ = 0 where its iteration starts (f_V = 1).
    assert worst <= 1e-10, worst


@pytest.mark.parametrize("params", PARAMS)
def test_tendon_force_strain_and_stiffness_match_opensim(params):
    e0 = params.fmax_tendon_strain
    e_toe, _ = thelen.tendon_toe(e0)
    strains = np.concatenate([np.linspace(-0.2 * e0, 2.5 * e0, 401), [0.0, e_toe, e0]])
    o = one_muscle(params).samples([(1.0, 0.5, L_OPT + L_SLACK * (1 + e)) for e in strains])
    close(o["strain"], strains, 1e-13)
    close(thelen.tendon_force_length(o["strain"], params), o["tendon_force"] / F_MAX)
    close(thelen.tendon_force_length_derivative(o["strain"], params),
          o["tendon_stiffness"] * L_SLACK / F_MAX)
    taut = o["strain"] > 0
    assert np.count_nonzero(o["strain"] > e_toe) > 100 and np.count_nonzero(taut) > 200
    close(thelen.tendon_strain_at(o["tendon_force"][taut] / F_MAX, params), o["strain"][taut])
    assert np.all(thelen.tendon_strain_at(o["tendon_force"][~taut], params) == 0.0)


def test_parameter_defaults_are_opensims():
    osim = pytest.importorskip("opensim")
    muscle = osim.Thelen2003Muscle()
    for field, prop in OPENSIM_PROPERTIES.items():
        assert getattr(DEFAULT, field) == getattr(muscle, f"get_{prop}")(), field


@pytest.mark.parametrize("field, value", [
    ("kshape_active", 0.0), ("kshape_passive", -1.0), ("fmax_muscle_strain", 0.0),
    ("fmax_tendon_strain", 0.0), ("af", 0.0), ("flen", 1.0), ("minimum_activation", 0.005),
    ("minimum_activation", 1.0),
    ("fv_linear_extrap_threshold", 0.7),  # <= 1 / Flen = 0.714
])
def test_parameters_opensim_refuses_are_refused(field, value):
    osim = pytest.importorskip("opensim")
    with pytest.raises(ValueError, match=f"ThelenCurveParameters.{field}"):
        ThelenCurveParameters(**{field: value})
    muscle = osim.Thelen2003Muscle("muscle", F_MAX, L_OPT, L_SLACK, 0.0)
    getattr(muscle, f"set_{OPENSIM_PROPERTIES[field]}")(value)
    with pytest.raises(Exception):  # noqa: B017 (OpenSim raises its own RuntimeError types)
        muscle.finalizeFromProperties()


# --------------------------------------------------------------------------- identities and FD


@pytest.mark.parametrize("params", PARAMS)
def test_anchor_values(params):
    e0m, e0t = params.fmax_muscle_strain, params.fmax_tendon_strain
    assert float(thelen.active_force_length(1.0, params)) == 1.0
    close(thelen.passive_force_length(1.0 + e0m, params), 1.0, 1e-14)
    close(thelen.tendon_force_length(e0t, params), 1.0, 1e-14)
    close(thelen.tendon_strain_at(1.0, params), e0t, 1e-16)
    e_toe, klin = thelen.tendon_toe(e0t)
    close(thelen.tendon_force_length(e_toe, params), thelen.TENDON_FTOE, 1e-15)
    # the paper's rounded eToe = 0.609 e0T and klin = 1.712 / e0T
    assert abs(e_toe / e0t - 0.609) < 5e-4 and abs(klin * e0t - 1.712) < 5e-4
    for a in (0.0, 0.4, 1.0):
        c = 0.25 + 0.75 * a
        assert float(thelen.force_velocity(0.0, a, params)) == 1.0
        assert float(thelen.force_velocity_inverse(1.0, a, params)) == 0.0
        close(thelen.force_velocity_inverse(0.0, a, params), -c, 1e-15)
        assert float(thelen.force_velocity(-c, a, params)) == 0.0
        assert float(thelen.force_velocity(-c - 0.5, a, params)) == 0.0


@pytest.mark.parametrize("params", PARAMS)
def test_force_velocity_is_the_exact_inverse_and_continuous(params):
    t_flen = params.fv_linear_extrap_threshold * params.flen
    f = np.concatenate([np.linspace(1e-9, 1.3 * params.flen, 2001), [1.0, t_flen]])
    for a in (0.0, 0.37, 1.0):
        v = thelen.force_velocity_inverse(f, a, params)
        assert np.all(np.diff(v[:-2]) > 0)
        close(thelen.force_velocity(v, a, params), f, 1e-13)
        # value and slope continuous at the thresholds where the line takes over
        for end in (0.0, t_flen):
            for fn in (thelen.force_velocity_inverse, thelen.force_velocity_inverse_derivative):
                left, right = fn([end - 1e-9, end + 1e-9], a, params)
                close(left, right, 1e-7)


def _fd(fn, x, *args, h=1e-6):
    return (fn(x + h, *args) - fn(x - h, *args)) / (2 * h)


@pytest.mark.parametrize("params", PARAMS)
def test_derivatives_match_finite_differences(params):
    t_flen = params.fv_linear_extrap_threshold * params.flen
    e_toe, _ = thelen.tendon_toe(params.fmax_tendon_strain)
    away = lambda x, kinks: x[np.min(np.abs(x[:, None] - np.array(kinks)), axis=1) > 1e-4]  # noqa: E731
    x = np.linspace(0.05, 2.0, 397)
    close(thelen.active_force_length_derivative(x, params),
          _fd(thelen.active_force_length, x, params), 1e-8)
    xp = away(x, [1.0])
    close(thelen.passive_force_length_derivative(xp, params),
          _fd(thelen.passive_force_length, xp, params), 1e-8)
    e = away(np.linspace(-0.01, 3 * params.fmax_tendon_strain, 401), [0.0, e_toe])
    close(thelen.tendon_force_length_derivative(e, params),
          _fd(thelen.tendon_force_length, e, params, h=1e-8), 1e-6)
    for a in (0.0, 0.5, 1.0):
        f = away(np.linspace(-1.0, 1.3 * params.flen, 401), [0.0, 1.0, t_flen])
        close(thelen.force_velocity_inverse_derivative(f, a, params),
              _fd(thelen.force_velocity_inverse, f, a, params), 1e-7)
        c = 0.25 + 0.75 * a
        kinks = [-c, 0.0, float(thelen.force_velocity_inverse(t_flen, a, params))]
        v = away(np.linspace(-1.5, 1.5, 401), kinks)
        close(thelen.force_velocity_derivative(v, a, params),
              _fd(thelen.force_velocity, v, a, params), 1e-7)
    assert np.all(thelen.force_velocity_derivative([-2.0, -1.1], 1.0, params) == 0.0)


# --------------------------------------------------------------------------- arrays and errors


def test_broadcasting_shapes_and_the_kernels():
    v = np.linspace(-1.2, 1.2, 5)[:, None]
    a = np.array([0.0, 0.5, 1.0])
    out = thelen.force_velocity(v, a)
    assert out.shape == (5, 3)
    p = DEFAULT
    for i in range(5):
        for j in range(3):
            assert out[i, j] == thelen.force_velocity_kernel(v[i, 0], a[j], p.af, p.flen,
                                                             p.fv_linear_extrap_threshold, False)
    assert thelen.active_force_length(1.2).shape == ()
    assert thelen.passive_force_length(np.ones((2, 3, 4))).shape == (2, 3, 4)
    strided = np.linspace(0.5, 1.5, 20).reshape(4, 5).T  # not C-contiguous
    assert np.array_equal(thelen.active_force_length(strided),
                          thelen.active_force_length(np.ascontiguousarray(strided)))
    assert thelen.tendon_strain_at([]).shape == (0,)
    assert math.isclose(thelen.active_force_length_kernel(1.3, 0.45, False),
                        math.exp(-0.09 / 0.45), rel_tol=1e-15)


def test_bad_input_is_refused_with_its_name():
    with pytest.raises(ValueError, match="l_norm has a non-finite entry"):
        thelen.active_force_length([1.0, np.nan])
    with pytest.raises(ValueError, match="strain must be a numeric array"):
        thelen.tendon_force_length("x")
    with pytest.raises(ValueError, match=r"activation must be in \[0, 1\], got 1.5"):
        thelen.force_velocity(0.1, [0.5, 1.5])
    with pytest.raises(ValueError, match="do not broadcast"):
        thelen.force_velocity_inverse(np.ones(3), np.ones(2) * 0.5)
    with pytest.raises(TypeError, match="params must be a ThelenCurveParameters"):
        thelen.passive_force_length(1.0, {"kshape_passive": 5.0})


@pytest.mark.parametrize("kwargs, exc, message", [
    ({"af": True}, TypeError, "ThelenCurveParameters.af must be a number"),
    ({"flen": "1.4"}, TypeError, "ThelenCurveParameters.flen"),
    ({"kshape_active": float("nan")}, ValueError, "ThelenCurveParameters.kshape_active"),
    ({"minimum_activation": 1.0}, ValueError, "minimum_activation must be < 1"),
    ({"fv_linear_extrap_threshold": 1.0}, ValueError, r"in \(1 / flen, 1\)"),
    ({"max_contraction_velocity": 0.0}, ValueError, "max_contraction_velocity must be"),
])
def test_bad_parameters_are_refused(kwargs, exc, message):
    with pytest.raises(exc, match=message):
        ThelenCurveParameters(**kwargs)
