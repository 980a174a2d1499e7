"""The two paths of biarticular.dynamics: one state (a float64 (2,) array, straight into the
compiled kernel) and everything else (checked by ``as_array``, batches in the compiled loop).

Both paths against Pinocchio (crba, computeCoriolisMatrix, computeGeneralizedGravity, rnea,
computeJointTorqueRegressor with the standard parameters) and central differences of crba,
on the paper's arm and on an arm whose elbow axis is antiparallel with a tilted gravity (the
T = diag(1, -1) map); single-state results against the same states in a batch to 1e-14;
bad input on the fast path's types gets the checked path's error, word for word.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import biarticular
from biarticular import dynamics as dyn
from biarticular._validation import as_array
from biarticular.verification import pinocchio_mass_matrix

ATOL = 1e-10
ARM = biarticular.load_arm()
PENDULUM = biarticular.load_arm(
    biarticular.example_robot_urdf("double_pendulum_description/urdf/double_pendulum_simple.urdf")
)
N = 64


def _states(arm, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.q_min, arm.q_max, (N, 2))
    return (q, *rng.uniform(-10.0, 10.0, (4, N, 2)))


def _pinocchio(arm, q, v, a, vr, ar):
    """Pinocchio's H, C, G, tau, tau_r = H ar + C vr + G, Y_pin pi and FD H' per state."""
    model, data = arm.model, arm.data
    pi = np.concatenate([model.inertias[j].toDynamicParameters() for j in (1, 2)])
    out = {k: [] for k in ("H", "C", "G", "tau", "tau_r", "Ypi", "Hdot")}
    for k in range(len(q)):
        H = pinocchio_mass_matrix(arm, q[k])
        C = np.array(pin.computeCoriolisMatrix(model, data, q[k], v[k]))
        G = np.array(pin.computeGeneralizedGravity(model, data, q[k]))
        out["H"].append(H)
        out["C"].append(C)
        out["G"].append(G)
        out["tau"].append(np.array(pin.rnea(model, data, q[k], v[k], a[k])))
        out["tau_r"].append(H @ ar[k] + C @ vr[k] + G)
        out["Ypi"].append(pin.computeJointTorqueRegressor(model, data, q[k], v[k], a[k]) @ pi)
        eps = 1e-6
        out["Hdot"].append(
            (pinocchio_mass_matrix(arm, q[k] + eps * v[k])
             - pinocchio_mass_matrix(arm, q[k] - eps * v[k])) / (2 * eps)
        )
    return {k: np.array(x) for k, x in out.items()}


def _ours(p, q, v, a, vr, ar):
    """Our quantities on one state or a batch (whatever q, v, ... are)."""
    theta = dyn.base_parameters(p)
    S, P = dyn.paper_regressor(v, a), dyn.matrix_entries(p, q, v)
    P_ch = dyn.matrix_entries(p, q, v, "christoffel")
    mv = "...ij,...j->...i"
    return {
        "H": dyn.mass_matrix(p, q),
        "C": dyn.coriolis_matrix(p, q, v, "christoffel"),
        "Cv_paper": np.einsum(mv, dyn.coriolis_matrix(p, q, v, "paper"), v),
        "G": dyn.gravity_torque(p, q),
        "tau": dyn.inverse_dynamics(p, q, v, a),
        "SP": np.einsum(mv, S, P),
        "SP_ch": np.einsum(mv, S, P_ch),
        "Ytheta": np.einsum(mv, dyn.base_regressor(p, q, v, a), theta),
        "Yr_theta": np.einsum(mv, dyn.slotine_li_regressor(p, q, v, vr, ar), theta),
        "Hdot": dyn.mass_matrix_derivative(p, q, v),
    }


def _check_against_pinocchio(ours, ref):
    for key, ref_key in [("H", "H"), ("C", "C"), ("G", "G"), ("tau", "tau"), ("SP", "tau"),
                         ("SP_ch", "tau"), ("Ytheta", "tau"), ("Yr_theta", "tau_r")]:
        np.testing.assert_allclose(ours[key], ref[ref_key], rtol=0, atol=ATOL, err_msg=key)
    np.testing.assert_allclose(ours["Cv_paper"] + ref["G"], ref["tau"] - np.einsum(
        "...ij,...j->...i", ref["H"], ours["_a"]), rtol=0, atol=ATOL)
    np.testing.assert_allclose(ours["Hdot"], ref["Hdot"], rtol=0, atol=1e-7)


@pytest.mark.parametrize("arm", [ARM, PENDULUM], ids=["paper_arm", "double_pendulum_simple"])
@pytest.mark.parametrize(
    "path", ["fast", "list", "strided", "read-only", "batch", "batch broadcast"]
)
def test_both_paths_equal_pinocchio(arm, path):
    q, v, a, vr, ar = _states(arm)
    ref = _pinocchio(arm, q, v, a, vr, ar)
    p = arm.params
    if path.startswith("batch"):
        if path == "batch broadcast":  # v, a as (1, N, 2) and q as (N, 2): batch (1, N)
            ours = _ours(p, q, v[None], a[None], vr, ar)
            ours = {k: x[0] if x.shape[0] == 1 else x for k, x in ours.items()}
        else:
            ours = _ours(p, q, v, a, vr, ar)
    else:
        def convert(x):
            if path == "list":
                return x.tolist()
            if path == "strided":
                return np.stack([x, x], axis=-1)[:, 0]  # a (2,) view with stride 16
            if path == "read-only":
                x = x.copy()
                x.flags.writeable = False
            return x

        one = [_ours(p, *(convert(x[k]) for x in (q, v, a, vr, ar))) for k in range(N)]
        ours = {key: np.array([o[key] for o in one]) for key in one[0]}
    ours["_a"] = a
    _check_against_pinocchio(ours, ref)


ELBOW_FLIPPED = replace(ARM.params, elbow_sign=-1.0, gravity_angle=0.4)


@pytest.mark.parametrize("p", [ARM.params, PENDULUM.params, ELBOW_FLIPPED],
                         ids=["paper_arm", "pendulum", "elbow_antiparallel"])
def test_single_state_equals_the_batch_to_1e_14(p):
    q, v, a, vr, ar = _states(ARM, seed=5)
    batch = _ours(p, q, v, a, vr, ar)
    batch["S"] = dyn.paper_regressor(v, a)
    batch["P"] = dyn.matrix_entries(p, q, v)
    batch["Y"] = dyn.base_regressor(p, q, v, a)
    for k in range(N):
        one = _ours(p, q[k], v[k], a[k], vr[k], ar[k])
        one["S"] = dyn.paper_regressor(v[k], a[k])
        one["P"] = dyn.matrix_entries(p, q[k], v[k])
        one["Y"] = dyn.base_regressor(p, q[k], v[k], a[k])
        for key, x in one.items():
            assert x.shape == batch[key].shape[1:], key
            np.testing.assert_allclose(x, batch[key][k], rtol=0, atol=1e-14, err_msg=key)


def test_the_antiparallel_elbow_is_the_mirrored_arm():
    """With s = -1, H(q) = T H_c(T q) T, C = T C_c T, G = T G_c, tau = T tau_c(T q, T v, T a)
    for the canonical arm (s = +1, same numbers): an identity of the coordinate change."""
    p_c = replace(ELBOW_FLIPPED, elbow_sign=1.0)
    T = np.diag([1.0, -1.0])
    q, v, a, vr, ar = _states(ARM, seed=9)
    for k in range(8):
        t = [T @ x[k] for x in (q, v, a, vr, ar)]
        np.testing.assert_allclose(dyn.mass_matrix(ELBOW_FLIPPED, q[k]),
                                   T @ dyn.mass_matrix(p_c, t[0]) @ T, atol=1e-14)
        for form in ("paper", "christoffel"):
            np.testing.assert_allclose(dyn.coriolis_matrix(ELBOW_FLIPPED, q[k], v[k], form),
                                       T @ dyn.coriolis_matrix(p_c, t[0], t[1], form) @ T,
                                       atol=1e-14)
        np.testing.assert_allclose(dyn.mass_matrix_derivative(ELBOW_FLIPPED, q[k], v[k]),
                                   T @ dyn.mass_matrix_derivative(p_c, t[0], t[1]) @ T,
                                   atol=1e-14)
        np.testing.assert_allclose(dyn.gravity_torque(ELBOW_FLIPPED, q[k]),
                                   T @ dyn.gravity_torque(p_c, t[0]), atol=1e-14)
        np.testing.assert_allclose(dyn.inverse_dynamics(ELBOW_FLIPPED, q[k], v[k], a[k]),
                                   T @ dyn.inverse_dynamics(p_c, *t[:3]), atol=1e-13)
        np.testing.assert_allclose(dyn.slotine_li_regressor(ELBOW_FLIPPED, q[k], v[k], vr[k],
                                                            ar[k]),
                                   T @ dyn.slotine_li_regressor(p_c, t[0], t[1], t[3], t[4]),
                                   atol=1e-14)


def _message(call):
    with pytest.raises((ValueError, TypeError)) as info:
        call()
    return type(info.value), str(info.value)


BAD = {
    "nan": np.array([np.nan, 0.0]),
    "inf": np.array([0.0, -np.inf]),
    "length 3": np.array([0.0, 0.0, 0.0]),
    "length 1": np.array([0.0]),
    "empty": np.zeros(0),
    "bool": np.array([True, False]),
    "strings": np.array(["a", "b"]),
    "trailing 3": np.zeros((2, 2, 3)),
}


@pytest.mark.parametrize("bad", list(BAD), ids=list(BAD))
@pytest.mark.parametrize("where", [0, 1, 2])
def test_bad_input_gets_the_checked_paths_error(bad, where):
    """The error of the checked path (``_validation.as_array`` on that argument, the one
    every function used before the fast path existed), word for word, naming the argument."""
    p = ARM.params
    good = np.array([0.1, 0.2])
    calls = {
        "mass_matrix": (lambda x: dyn.mass_matrix(p, x), ["q"]),
        "gravity_torque": (lambda x: dyn.gravity_torque(p, x), ["q"]),
        "coriolis_matrix": (lambda *x: dyn.coriolis_matrix(p, *x, "christoffel"), ["q", "v"]),
        "mass_matrix_derivative": (lambda *x: dyn.mass_matrix_derivative(p, *x), ["q", "v"]),
        "matrix_entries": (lambda *x: dyn.matrix_entries(p, *x), ["q", "v"]),
        "paper_regressor": (lambda *x: dyn.paper_regressor(*x), ["v", "a"]),
        "inverse_dynamics": (lambda *x: dyn.inverse_dynamics(p, *x), ["q", "v", "a"]),
        "base_regressor": (lambda *x: dyn.base_regressor(p, *x), ["q", "v", "a"]),
        "slotine_li_regressor": (lambda *x: dyn.slotine_li_regressor(p, *x),
                                 ["q", "v", "v_r", "a_r"]),
    }
    x = BAD[bad]
    for name, (fn, args) in calls.items():
        if where >= len(args):
            continue
        inputs = [good] * len(args)
        inputs[where] = x
        expected = _message(lambda arg=args[where]: as_array(arg, x, (2,)))
        assert _message(lambda fn=fn, inputs=inputs: fn(*inputs)) == expected, name
        assert expected[1].startswith(f"{args[where]} "), expected


def test_wrong_params_and_form_on_the_fast_path():
    q = np.array([0.1, 0.2])
    with pytest.raises(TypeError, match=r"p must be an ArmParams \(use arm.params\), got Arm"):
        dyn.inverse_dynamics(ARM, q, q, q)
    with pytest.raises(TypeError, match="p must be an ArmParams, got dict"):
        dyn.mass_matrix({}, q)
    with pytest.raises(ValueError, match="form must be one of"):
        dyn.coriolis_matrix(ARM.params, q, q, form="christofel")


def test_other_dtypes_give_the_float64_values():
    p = ARM.params
    q = np.array([1, 2])
    for x in (q.astype(np.int64), q.astype(np.float32), q.astype(">f8"), q.tolist()):
        np.testing.assert_array_equal(dyn.mass_matrix(p, x), dyn.mass_matrix(p, q.astype(float)))
        np.testing.assert_array_equal(
            dyn.inverse_dynamics(p, x, x, x), dyn.inverse_dynamics(p, *[q.astype(float)] * 3)
        )


def test_results_are_fresh_arrays():
    p, q = ARM.params, np.array([0.3, 0.4])
    H1, H2 = dyn.mass_matrix(p, q), dyn.mass_matrix(p, q)
    H1[0, 0] = 99.0
    assert H2[0, 0] != 99.0
    theta = dyn.base_parameters(p)
    theta[0] = -1.0
    assert dyn.base_parameters(p)[0] > 0
