"""The two paths of MuscleSet's geometry: one posture (a float64 (2,) array, straight into the
compiled kernel) and everything else (checked by ``as_array``, batches in the compiled loop).

References: central differences of the lengths (moment arms R = -dL/dq), of the lengths along
the velocity (dL/dt) and virtual work (tau = -(dL/dq)^T F); single-posture results against the
same postures in a batch to 1e-14; bad input on the fast path's types gets the checked path's
error, word for word.
"""

from __future__ import annotations

import numpy as np
import pytest

import biarticular
from biarticular._validation import as_array

EPS = 1e-6
N = 48


@pytest.fixture(scope="module", params=["default", "paper"])
def muscles(request):
    return biarticular.load_muscles(biarticular.load_arm(), request.param)


def _postures(ms, seed=0):
    rng = np.random.default_rng(seed)
    arm = ms.arm
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.random((N, 2))
    v = rng.uniform(-5.0, 5.0, (N, 2))
    F = rng.uniform(0.0, 1.0, (N, len(ms.names))) * ms.f_max
    return q, v, F


def _fd_references(ms, q, v, F):
    """Finite-difference R, dL/dt and virtual-work torque, one posture at a time through
    ``lengths`` of a (1, 2) batch (the other path)."""
    def L(x):
        return ms.lengths(x[None])[0]

    R = np.empty((len(q), len(ms.names), 2))
    for k in range(len(q)):
        for j, e in enumerate(np.eye(2)):
            R[k, :, j] = -(L(q[k] + EPS * e) - L(q[k] - EPS * e)) / (2 * EPS)
    dL = np.array([(L(q[k] + EPS * v[k]) - L(q[k] - EPS * v[k])) / (2 * EPS)
                   for k in range(len(q))])
    tau = np.einsum("nmj,nm->nj", R, F)  # virtual work: tau . dq = -F . dL
    return R, dL, tau


def _read_only(x):
    x = x.copy()
    x.flags.writeable = False
    return x


CONVERT = {
    "fast": lambda x: x,
    "list": lambda x: x.tolist(),
    "strided": lambda x: np.stack([x, x], axis=-1)[:, 0],  # a view with stride 16
    "read-only": _read_only,
}


@pytest.mark.parametrize("path", [*CONVERT, "batch"])
def test_both_paths_equal_finite_differences(muscles, path):
    ms = muscles
    q, v, F = _postures(ms)
    R_fd, dL_fd, tau_fd = _fd_references(ms, q, v, F)
    if path == "batch":
        R, V, tau = ms.moment_arms(q), ms.velocities(q, v), ms.torque(q, F)
        L2, R2 = ms.lengths_and_moment_arms(q)
    else:
        conv = CONVERT[path]
        R = np.array([ms.moment_arms(conv(x)) for x in q])
        V = np.array([ms.velocities(conv(x), conv(y)) for x, y in zip(q, v, strict=True)])
        tau = np.array([ms.torque(conv(x), conv(f)) for x, f in zip(q, F, strict=True)])
        both = [ms.lengths_and_moment_arms(conv(x)) for x in q]
        L2, R2 = np.array([b[0] for b in both]), np.array([b[1] for b in both])
    np.testing.assert_allclose(R, R_fd, rtol=0, atol=1e-8)
    np.testing.assert_allclose(R2, R_fd, rtol=0, atol=1e-8)
    np.testing.assert_allclose(V, dL_fd, rtol=0, atol=1e-7)
    np.testing.assert_allclose(tau, tau_fd, rtol=0, atol=1e-5)  # F up to ~1e3 N
    # L: two ways of summing the same segments, the batch's and the posture's
    np.testing.assert_allclose(L2, ms.lengths(q), rtol=0, atol=1e-14)


def test_single_posture_equals_the_batch_to_1e_14(muscles):
    ms = muscles
    q, v, F = _postures(ms, seed=3)
    batch = {"L": ms.lengths(q), "R": ms.moment_arms(q), "V": ms.velocities(q, v),
             "tau": ms.torque(q, F), "LR": np.concatenate(
                 [ms.lengths_and_moment_arms(q)[0][..., None], ms.lengths_and_moment_arms(q)[1]],
                 axis=-1)}
    for k in range(N):
        one = {"L": ms.lengths(q[k]), "R": ms.moment_arms(q[k]),
               "V": ms.velocities(q[k], v[k]), "tau": ms.torque(q[k], F[k])}
        L, R = ms.lengths_and_moment_arms(q[k])
        one["LR"] = np.concatenate([L[:, None], R], axis=-1)
        for key, x in one.items():
            assert x.shape == batch[key].shape[1:], key
            np.testing.assert_allclose(x, batch[key][k], rtol=0, atol=1e-14, err_msg=key)


def test_a_batch_on_numba_threads_equals_one_posture_at_a_time_and_differences(muscles):
    """A batch from ``ROWS_PARALLEL_MIN`` postures on runs in blocks on numba's threads;
    every posture's values are those of its own single-posture call (to 1e-14) and
    its moment arms those of central differences of the lengths."""
    from biarticular import muscle_kernel

    ms = muscles
    n = muscle_kernel.ROWS_PARALLEL_MIN + 37  # blocks of unequal size
    rng = np.random.default_rng(11)
    q = ms.arm.q_min + (ms.arm.q_max - ms.arm.q_min) * rng.random((n, 2))
    v = rng.uniform(-5.0, 5.0, (n, 2))
    F = rng.uniform(0.0, 1.0, (n, len(ms.names))) * ms.f_max
    L, R, V, tau = ms.lengths(q), ms.moment_arms(q), ms.velocities(q, v), ms.torque(q, F)
    L2, R2 = ms.lengths_and_moment_arms(q)
    np.testing.assert_array_equal(L2, L)
    np.testing.assert_array_equal(R2, R)
    for k in rng.choice(n, 60, replace=False).tolist() + [0, n - 1]:
        np.testing.assert_allclose(L[k], ms.lengths(q[k]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(R[k], ms.moment_arms(q[k]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(V[k], ms.velocities(q[k], v[k]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(tau[k], ms.torque(q[k], F[k]), rtol=0, atol=1e-11)
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = EPS
        R_fd = -(ms.lengths(q + dq) - ms.lengths(q - dq)) / (2 * EPS)
        # away from a wrap switch (where L has a kink, differences mean nothing)
        smooth = np.abs(R_fd - R[..., j]) < 1e-6
        assert smooth.mean() > 0.99
        np.testing.assert_allclose(R[..., j][smooth], R_fd[smooth], rtol=0, atol=1e-8)


def test_batch_shapes_and_broadcasting(muscles):
    ms = muscles
    m = len(ms.names)
    q, v, F = _postures(ms)
    Q = q.reshape(6, 8, 2)
    assert ms.lengths(Q).shape == (6, 8, m)
    assert ms.moment_arms(Q).shape == (6, 8, m, 2)
    np.testing.assert_array_equal(ms.moment_arms(Q).reshape(N, m, 2), ms.moment_arms(q))
    # one posture against many velocities / tensions, and an empty batch
    np.testing.assert_allclose(ms.velocities(q[0], v), ms.velocities(np.repeat(q[:1], N, 0), v),
                               rtol=0, atol=0)
    np.testing.assert_allclose(ms.torque(q, F[0]), ms.torque(q, np.repeat(F[:1], N, 0)),
                               rtol=0, atol=0)
    assert ms.moment_arms(np.zeros((0, 2))).shape == (0, m, 2)
    assert ms.lengths(np.zeros((0, 2))).shape == (0, m)
    with pytest.raises(ValueError, match=r"batch shapes do not broadcast \(q: \(3, 2\), v"):
        ms.velocities(np.zeros((3, 2)), np.zeros((4, 2)))


def _message(call):
    with pytest.raises((ValueError, TypeError)) as info:
        call()
    return type(info.value), str(info.value)


BAD = {
    "nan": np.array([np.nan, 0.0]),
    "inf": np.array([0.0, np.inf]),
    "length 3": np.zeros(3),
    "length 1": np.zeros(1),
    "empty": np.zeros(0),
    "bool": np.array([True, False]),
    "strings": np.array(["a", "b"]),
}


@pytest.mark.parametrize("bad", list(BAD), ids=list(BAD))
def test_bad_input_gets_the_checked_paths_error(muscles, bad):
    ms = muscles
    good, F = np.array([0.3, 0.6]), np.ones(len(ms.names))
    x = BAD[bad]
    expected_q = _message(lambda: as_array("q", x, (2,)))
    expected_v = _message(lambda: as_array("v", x, (2,)))
    for call in (ms.lengths, ms.moment_arms, ms.lengths_and_moment_arms,
                 lambda q: ms.velocities(q, good), lambda q: ms.torque(q, F)):
        assert _message(lambda call=call: call(x)) == expected_q
    assert _message(lambda: ms.velocities(good, x)) == expected_v
    bad_F = F.copy()
    bad_F[2] = np.nan
    assert _message(lambda: ms.torque(good, bad_F)) == _message(
        lambda: as_array("F", bad_F, (len(ms.names),)))
    assert _message(lambda: ms.torque(good, F[:-1]))[1].startswith("F must have shape")


_FORK_AFTER_A_BATCH = """
import multiprocessing, sys
import numpy as np
import biarticular
from biarticular import muscle_kernel
ms = biarticular.load_muscles(biarticular.load_arm())
q = np.zeros((muscle_kernel.ROWS_PARALLEL_MIN, 2))
R = ms.moment_arms(q)  # a batch on numba's threads, in the parent

def child():
    ok = np.array_equal(ms.moment_arms(q), R)
    sys.exit(0 if ok else 3)

p = multiprocessing.get_context("fork").Process(target=child)
p.start()
p.join(60)
sys.exit(p.exitcode if p.exitcode is not None else 4)
"""


@pytest.mark.skipif(not hasattr(__import__("os"), "fork"), reason="no fork on this platform")
def test_a_child_forked_after_a_threaded_batch_runs_its_own(tmp_path):
    """A process that ran a batch on numba's threads can fork (a sweep's process pool)
    and the child can run batches: the threading layer is fork-safe (GNU OpenMP, which
    numba would otherwise pick, kills such a child)."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_THREADING_LAYER"}
    done = subprocess.run([sys.executable, "-c", _FORK_AFTER_A_BATCH], env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, (done.returncode, done.stderr[-2000:])
