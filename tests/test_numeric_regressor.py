"""numeric_regressor against Pinocchio itself, finite differences of crba and identities.

Three models: our planar arm (``load_arm``), OpenSim's arm26 (two revolute
joints 6.5 deg apart, read by ``biarticular.osim``) and a 3-joint chain built
here with tilted axes and off-axis centres of mass. The Christoffel matrix is
computed here independently, from fourth-order central differences of
``pinocchio.crba``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from biarticular import dynamics
from biarticular.model import load_arm
from biarticular.numeric_regressor import (
    BaseParameters,
    base_parameters_of,
    base_regressor_numeric,
    numeric_base_parameters,
    pivoted_qr_diagonal,
    reference_regressor,
    standard_parameter_names,
    standard_parameters,
)
from biarticular.osim import osim_pinocchio_model, read_osim

ARM26 = Path(__file__).resolve().parent / "data" / "arm26.osim"
MODELS = ("planar", "arm26", "chain3")
N_STATES = 60


def chain3() -> pin.Model:
    """A spatial 3R chain: tilted unit axes, rotated joint placements, off-axis COMs."""
    model = pin.Model()
    axes = np.array([[0.1, 1.0, 0.2], [1.0, 0.3, -0.2], [0.2, -0.4, 1.0]])
    rpys = ([0.0, 0.0, 0.0], [0.3, -0.2, 0.5], [-0.4, 0.6, 0.1])
    offsets = ([0.0, 0.0, 0.0], [0.3, 0.05, 0.02], [0.02, 0.25, -0.04])
    parent = 0
    for i in range(3):
        axis = axes[i] / np.linalg.norm(axes[i])
        placement = pin.SE3(pin.rpy.rpyToMatrix(np.array(rpys[i])), np.array(offsets[i]))
        jid = model.addJoint(
            parent,
            pin.JointModelRevoluteUnaligned(*axis),
            placement,
            f"j{i + 1}",
            np.array([50.0]),
            np.array([10.0]),
            np.array([-2.0]),
            np.array([2.5]),
        )
        com = np.array([0.12, 0.03 * (i + 1), -0.02])
        rot = pin.rpy.rpyToMatrix(np.array([0.2 * i, 0.1, -0.3]))
        inertia = rot @ np.diag([0.011, 0.004 + 0.001 * i, 0.009]) @ rot.T
        model.appendBodyToJoint(jid, pin.Inertia(1.5 - 0.3 * i, com, inertia), pin.SE3.Identity())
        parent = jid
    return model


def _model(name: str) -> pin.Model:
    if name == "planar":
        return load_arm().model
    if name == "arm26":
        return osim_pinocchio_model(read_osim(ARM26))
    return chain3()


@pytest.fixture(scope="module", params=MODELS)
def case(request):
    model = _model(request.param)
    return request.param, model, numeric_base_parameters(model)


def _states(model: pin.Model, n: int, seed: int):
    """n random (q, v, w, a) within the joint limits (nq == nv for these models)."""
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for _ in range(n):
        yield (
            rng.uniform(lo, hi),
            rng.uniform(-3.0, 3.0, model.nv),
            rng.uniform(-3.0, 3.0, model.nv),
            rng.uniform(-20.0, 20.0, model.nv),
        )


def _mass(model, data, q) -> np.ndarray:
    M = np.array(pin.crba(model, data, q))
    return np.triu(M) + np.triu(M, 1).T


def _mass_gradient(model, data, q, h: float = 1e-3) -> np.ndarray:
    """dH/dq_k (k, i, j) by fourth-order central differences of crba (error ~1e-13)."""
    out = np.empty((model.nv, model.nv, model.nv))
    for k in range(model.nv):
        e = np.zeros(model.nv)
        e[k] = h
        out[k] = (
            -_mass(model, data, q + 2 * e)
            + 8 * _mass(model, data, q + e)
            - 8 * _mass(model, data, q - e)
            + _mass(model, data, q - 2 * e)
        ) / (12 * h)
    return out


def _christoffel(dH: np.ndarray, v: np.ndarray) -> np.ndarray:
    """C_ij = sum_k Gamma_ijk v_k, Gamma_ijk = (dH_ij/dq_k + dH_ik/dq_j - dH_jk/dq_i) / 2."""
    d = np.transpose(dH, (1, 2, 0))  # d[i, j, k] = dH_ij / dq_k
    gamma = 0.5 * (d + np.transpose(d, (0, 2, 1)) - np.transpose(d, (2, 1, 0)))
    return gamma @ v


# ----------------------------------------------------------------- base parameters
def test_base_regressor_reproduces_rnea(case):
    _, model, base = case
    data = model.createData()
    theta = base_parameters_of(model, base)
    err = max(
        np.max(
            np.abs(
                base_regressor_numeric(model, base, q, v, a) @ theta
                - pin.rnea(model, data, q, v, a)
            )
        )
        for q, v, _, a in _states(model, N_STATES, 11)
    )
    assert err <= 1e-10


def test_reduction_holds_for_any_parameters(case):
    """Y pi = Y_b (P pi) for random pi, not only the model's: the regrouping is structural."""
    _, model, base = case
    data = model.createData()
    rng = np.random.default_rng(5)
    for q, v, _, a in _states(model, 20, 12):
        pi = rng.normal(size=base.n_standard)
        Y = pin.computeJointTorqueRegressor(model, data, q, v, a)
        Yb = base_regressor_numeric(model, base, q, v, a)
        assert np.max(np.abs(Y @ pi - Yb @ (base.P @ pi))) <= 1e-10 * max(1.0, np.abs(Y @ pi).max())


def test_rank_is_the_rank_of_the_stacked_regressor(case):
    """b against numpy's SVD rank of W at other states than the reduction drew."""
    name, model, base = case
    data = model.createData()
    W = np.vstack(
        [
            pin.computeJointTorqueRegressor(model, data, q, v, a)
            for q, v, _, a in _states(model, 100, 13)
        ]
    )
    s = np.linalg.svd(W, compute_uv=False)
    assert base.rank == int(np.sum(s > 1e-8 * s[0]))
    assert base.rank == {"planar": 6, "arm26": 10, "chain3": 17}[name]
    assert base.P.shape == (base.rank, base.n_standard) and len(base.names) == base.rank
    assert not base.P.flags.writeable


def test_other_samples_give_the_same_rank_span_and_torque(case):
    """Another seed and the fewest samples allowed: the chosen columns may differ (nearly
    tied norms), never the rank, span(Y_b) (least squares both ways) or Y_b theta_b."""
    _, model, base = case
    fewest = -(-base.n_standard // model.nv)
    for seed, samples in ((7, fewest), (3, 500)):
        other = numeric_base_parameters(model, samples=samples, seed=seed)
        assert other.rank == base.rank
        Y, Z = [], []
        for q, v, _, a in _states(model, 40, 21):
            Y.append(base_regressor_numeric(model, base, q, v, a))
            Z.append(base_regressor_numeric(model, other, q, v, a))
        Y, Z = np.vstack(Y), np.vstack(Z)
        for A, B in ((Y, Z), (Z, Y)):
            coef = np.linalg.lstsq(A, B, rcond=None)[0]
            assert np.max(np.abs(A @ coef - B)) <= 1e-10
        tau = Y @ base_parameters_of(model, base)
        sigma = Z @ base_parameters_of(model, other)
        assert np.max(np.abs(tau - sigma)) <= 1e-10


def test_base_structure_does_not_depend_on_the_inertias(case):
    """A payload (other inertias) keeps P, and the base of the original model serves it."""
    _, model, base = case
    heavier = model.copy()
    heavier.inertias[model.njoints - 1] = pin.Inertia(
        2.5, np.array([0.05, 0.1, -0.02]), np.diag([0.03, 0.02, 0.025])
    )
    other = numeric_base_parameters(heavier)
    np.testing.assert_array_equal(other.columns, base.columns)
    np.testing.assert_allclose(other.P, base.P, atol=1e-9)
    data = heavier.createData()
    theta = base_parameters_of(heavier, base)
    for q, v, _, a in _states(heavier, 10, 19):
        tau = base_regressor_numeric(heavier, base, q, v, a) @ theta
        assert np.max(np.abs(tau - pin.rnea(heavier, data, q, v, a))) <= 1e-10


def test_joints_with_nq_above_nv():
    """A continuous joint (cos, sin: nq 2, nv 1) then a spherical one (quaternion: nq 4,
    nv 3): rnea reproduced, Y_r symmetric in (v, v_r) and equal to Y_b at v_r = v."""
    model = pin.Model()
    j1 = model.addJoint(0, pin.JointModelRUBY(), pin.SE3.Identity(), "continuous")
    body = pin.Inertia(1.2, np.array([0.1, 0.02, -0.03]), np.diag([0.012, 0.008, 0.01]))
    model.appendBodyToJoint(j1, body, pin.SE3.Identity())
    place = pin.SE3(np.eye(3), np.array([0.3, 0.0, 0.1]))
    j2 = model.addJoint(j1, pin.JointModelSpherical(), place, "ball")
    body = pin.Inertia(0.9, np.array([0.04, -0.06, 0.15]), np.diag([0.006, 0.009, 0.004]))
    model.appendBodyToJoint(j2, body, pin.SE3.Identity())
    assert (model.nq, model.nv) == (6, 4)
    base = numeric_base_parameters(model)
    theta = base_parameters_of(model, base)
    data = model.createData()
    rng = np.random.default_rng(20)
    for _ in range(20):
        q = pin.normalize(model, rng.uniform(-1.0, 1.0, model.nq))
        v, w, a = rng.uniform(-3.0, 3.0, (3, model.nv))
        tau = base_regressor_numeric(model, base, q, v, a) @ theta
        assert np.max(np.abs(tau - pin.rnea(model, data, q, v, a))) <= 1e-10
        vw = reference_regressor(model, base, q, v, w, a) @ theta
        wv = reference_regressor(model, base, q, w, v, a) @ theta
        assert np.max(np.abs(vw - wv)) <= 1e-10
        np.testing.assert_allclose(
            reference_regressor(model, base, q, v, v, a),
            base_regressor_numeric(model, base, q, v, a),
            rtol=0,
            atol=1e-10,
        )


def test_standard_parameters_are_pinocchios():
    model = load_arm().model
    pi = standard_parameters(model)
    names = standard_parameter_names(model)
    assert len(pi) == len(names) == 20 and names[:2] == ("m1", "m1 c1x")
    assert pi[names.index("m2")] == pytest.approx(1.18)
    np.testing.assert_allclose(pi[10:], model.inertias[2].toDynamicParameters(), atol=0)


def test_pivoted_qr_matches_scipy():
    scipy_linalg = pytest.importorskip("scipy.linalg")
    rng = np.random.default_rng(3)
    W = rng.normal(size=(40, 12)) @ np.diag(np.logspace(0, -5, 12))
    W[:, 4] = W[:, 1] - 2 * W[:, 7]  # a dependent column
    _, diag = pivoted_qr_diagonal(W)
    _, R, _ = scipy_linalg.qr(W, pivoting=True, mode="economic")
    np.testing.assert_allclose(diag, np.abs(np.diag(R)), rtol=1e-9, atol=1e-14)


def test_planar_rank_and_span_against_the_closed_form():
    """Our arm has 6 base parameters, not the closed form's 5: the closed form
    assumes each centre of mass on the link line (no m c_z column) and splits
    m2 c2x into m2 d1 c2 and g m2 c2. What it spans for the real parameters does
    lie in span(Y_b): its columns 1, 3, 4 and d1 Y_2 + g Y_5 (the column of
    m2 c2), to 1e-10 by least squares; its column 2 alone does not."""
    arm = load_arm()
    model, p = arm.model, arm.params
    base = numeric_base_parameters(model)
    assert base.rank == 6
    Yb, Yc = [], []
    for q, v, _, a in _states(model, 80, 14):
        Yb.append(base_regressor_numeric(model, base, q, v, a))
        Yc.append(dynamics.base_regressor(p, q, v, a))
    Yb, Yc = np.vstack(Yb), np.vstack(Yc)
    inside = np.column_stack([Yc[:, 0], Yc[:, 2], Yc[:, 3], p.d1 * Yc[:, 1] + p.g * Yc[:, 4]])
    coef = np.linalg.lstsq(Yb, inside, rcond=None)[0]
    assert np.max(np.abs(Yb @ coef - inside)) <= 1e-10
    alone = np.linalg.lstsq(Yb, Yc[:, 1], rcond=None)[0]
    assert np.max(np.abs(Yb @ alone - Yc[:, 1])) > 1e-2
    # and the torques agree: Y_b theta_b == Y_closed theta_closed.
    theta_b, theta_c = base_parameters_of(model, base), dynamics.base_parameters(p)
    assert np.max(np.abs(Yb @ theta_b - Yc @ theta_c)) <= 1e-10


# ------------------------------------------------------------ reference regressor
def test_reference_regressor_is_christoffel_and_skew(case):
    _, model, base = case
    data = model.createData()
    theta = base_parameters_of(model, base)
    err = skew = 0.0
    for q, v, w, a in _states(model, 25, 15):
        dH = _mass_gradient(model, data, q)
        C = _christoffel(dH, v)
        want = _mass(model, data, q) @ a + C @ w + pin.computeGeneralizedGravity(model, data, q)
        got = reference_regressor(model, base, q, v, w, a) @ theta
        err = max(err, np.max(np.abs(got - want)))
        N = np.tensordot(v, dH, axes=1) - 2 * C  # H' - 2C
        skew = max(skew, np.max(np.abs(N + N.T)))
    assert err <= 1e-10
    assert skew <= 1e-7


def test_reference_regressor_with_v_r_equal_v_is_the_base_regressor(case):
    _, model, base = case
    for q, v, _, a in _states(model, 10, 16):
        np.testing.assert_allclose(
            reference_regressor(model, base, q, v, v, a),
            base_regressor_numeric(model, base, q, v, a),
            rtol=0,
            atol=1e-10,
        )


def test_pinocchio_coriolis_matrix_against_christoffel(case):
    """Pinocchio's computeCoriolisMatrix is the Christoffel C on these 1-DoF
    revolute chains (and H' - 2C skew for it too): measured, docs/dynamics.md."""
    _, model, _ = case
    data = model.createData()
    diff = skew = 0.0
    for q, v, _, _ in _states(model, 25, 17):
        dH = _mass_gradient(model, data, q)
        C = _christoffel(dH, v)
        C_pin = np.array(pin.computeCoriolisMatrix(model, data, q, v))
        diff = max(diff, np.max(np.abs(C_pin - C)))
        N = np.tensordot(v, dH, axes=1) - 2 * C_pin
        skew = max(skew, np.max(np.abs(N + N.T)))
    assert diff <= 1e-10
    assert skew <= 1e-7


def test_planar_reference_regressor_matches_the_closed_form():
    arm = load_arm()
    model, p = arm.model, arm.params
    base = numeric_base_parameters(model)
    theta_b, theta_c = base_parameters_of(model, base), dynamics.base_parameters(p)
    err = 0.0
    for q, v, w, a in _states(model, N_STATES, 18):
        ours = reference_regressor(model, base, q, v, w, a) @ theta_b
        closed = dynamics.slotine_li_regressor(p, q, v, w, a) @ theta_c
        err = max(err, np.max(np.abs(ours - closed)))
    assert err <= 1e-10


# ---------------------------------------------------------------------- bad input
@pytest.fixture(scope="module")
def planar():
    model = load_arm().model
    return model, numeric_base_parameters(model)


# float64 ndarrays of the right shape take the fast path (tested by a sum): NaN and inf in it.
BAD_STATES = [
    [0.1],
    [0.1, 0.2, 0.3],
    [[0.1, 0.2]],
    [np.nan, 0.0],
    [0.0, np.inf],
    "x",
    np.array([np.nan, 0.0]),
    np.array([np.inf, -np.inf]),
    np.array([0.0, -np.inf]),
]


@pytest.mark.parametrize("arg", ["q", "v", "v_r", "a_r"])
@pytest.mark.parametrize("bad", BAD_STATES)
def test_reference_regressor_refuses_bad_arrays(planar, arg, bad):
    model, base = planar
    state = {"q": np.zeros(2), "v": np.zeros(2), "v_r": np.zeros(2), "a_r": np.zeros(2)}
    state[arg] = bad
    with pytest.raises(ValueError, match=rf"^{arg} "):
        reference_regressor(model, base, **state)


@pytest.mark.parametrize("arg", ["q", "v", "a"])
@pytest.mark.parametrize("bad", [*BAD_STATES, np.zeros((2, 2)), [True, False]])
def test_base_regressor_refuses_bad_arrays(planar, arg, bad):
    model, base = planar
    state = {"q": np.zeros(2), "v": np.zeros(2), "a": np.zeros(2)}
    state[arg] = bad
    with pytest.raises(ValueError, match=rf"^{arg} "):
        base_regressor_numeric(model, base, **state)


def test_fast_and_checked_paths_agree(planar):
    """float64 (2,) arrays (the fast path) and every other form of the same numbers
    (lists, int arrays, strided views, a finite state whose sum overflows)."""
    model, base = planar
    q, v, w, a = np.array([0.3, 0.8]), np.array([0.5, -1.0]), np.array([0.4, 0.2]), np.ones(2)
    fast = reference_regressor(model, base, q, v, w, a)
    assert fast.shape == (2, base.rank)
    strided = np.array([0.3, 9.0, 0.8])[::2]
    for args in (
        ([0.3, 0.8], v.tolist(), w, a),
        (strided, v.reshape(1, 2)[0], w, np.ones(2, dtype=int)),
    ):
        np.testing.assert_array_equal(reference_regressor(model, base, *args), fast)
    huge = np.array([1e308, 1e308])
    np.testing.assert_array_equal(
        base_regressor_numeric(model, base, q, v, huge),
        base_regressor_numeric(model, base, q, v, huge.tolist()),
    )


def test_refuses_a_base_of_another_model(planar):
    _, base = planar
    other = chain3()
    with pytest.raises(ValueError, match=r"^base was computed"):
        base_regressor_numeric(other, base, np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(TypeError, match=r"^base must be"):
        reference_regressor(other, "base", np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(TypeError, match=r"^model must be"):
        base_parameters_of(load_arm(), base)


def test_refuses_a_base_of_other_kinematics_of_the_same_size(planar):
    """arm26 and our arm both have nv = 2 and 20 parameters; so has our arm without gravity."""
    _, base = planar
    for other in (_model("arm26"), load_arm(gravity=False).model):
        with pytest.raises(ValueError, match=r"^base was computed for a model of other kinematics"):
            base_regressor_numeric(other, base, np.zeros(2), np.zeros(2), np.zeros(2))


@pytest.mark.parametrize(
    "kwargs, exc, pattern",
    [
        ({"samples": 5}, ValueError, "^samples must be >= 10"),
        ({"samples": 20.0}, TypeError, "^samples must be an int"),
        ({"seed": None}, TypeError, "^seed must be an int"),
        ({"seed": -1}, ValueError, "^seed must be >= 0"),
        ({"tol": 0.0}, ValueError, r"^tol must be in \(0, 1\)"),
        ({"tol": float("nan")}, ValueError, "^tol must be in"),
        ({"tol": "1e-8"}, TypeError, "^tol must be a number"),
    ],
)
def test_numeric_base_parameters_refuses_bad_options(planar, kwargs, exc, pattern):
    model, _ = planar
    with pytest.raises(exc, match=pattern):
        numeric_base_parameters(model, **kwargs)


def test_base_parameters_is_frozen(planar):
    _, base = planar
    assert isinstance(base, BaseParameters)
    with pytest.raises(AttributeError):
        base.rank = 3


def test_refuses_a_model_whose_regressor_is_not_finite():
    model = pin.Model()
    place = pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0]))
    jid = model.addJoint(0, pin.JointModelRY(), place, "j")
    model.appendBodyToJoint(jid, pin.Inertia(1.0, np.zeros(3), np.eye(3)), pin.SE3.Identity())
    with pytest.raises(ValueError, match="regressor is not finite"):
        numeric_base_parameters(model)
    with pytest.raises(ValueError, match="no joint with a body"):
        numeric_base_parameters(pin.Model())
