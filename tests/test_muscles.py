"""Muscle geometry against independent references.

References: central finite differences of the lengths, Pinocchio frame
Jacobians and forward kinematics of the attachment points, eq. 19 of the paper
typed out here, the convex hull of the 64 corners of the force box
(scipy.spatial.ConvexHull) for the torque capacity, virtual work for the
torque, and the physical identity "a wrapped one-joint muscle has moment arm
= cylinder radius".
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import ConvexHull

import biarticular
from biarticular.muscles import MUSCLE_NAMES, weakest_torque

DEG = math.pi / 180
EPS = 1e-6  # finite-difference step, rad


@pytest.fixture(scope="module")
def arm():
    return biarticular.load_arm()


@pytest.fixture(scope="module")
def default(arm):
    return biarticular.load_muscles(arm, "default")


@pytest.fixture(scope="module")
def paper(arm):
    return biarticular.load_muscles(arm, "paper")


def fd_moment_arms(ms, q, eps=EPS):
    """-dL/dq by central differences, (..., 6, 2)."""
    cols = []
    for e in np.eye(2):
        cols.append(-(ms.lengths(q + eps * e) - ms.lengths(q - eps * e)) / (2 * eps))
    return np.stack(cols, axis=-1)


def grid(arm, n):
    a = np.linspace(arm.q_min[0], arm.q_max[0], n)
    b = np.linspace(arm.q_min[1], arm.q_max[1], n)
    return np.stack(np.meshgrid(a, b, indexing="ij"), axis=-1)


# ---------------------------------------------------------------- derivatives
@pytest.mark.parametrize("preset", ["default", "paper"])
def test_moment_arms_match_finite_differences(arm, preset, rng):
    ms = biarticular.load_muscles(arm, preset)
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.random((400, 2))
    R = ms.moment_arms(q)
    assert R.shape == (400, 6, 2)
    np.testing.assert_allclose(R, fd_moment_arms(ms, q), atol=1e-8)


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_moment_arms_unchecked_match_finite_differences(arm, preset, rng):
    """The control loop's unchecked single-posture path is R = -dL/dq: central differences
    of ``lengths`` on a batch (the numpy path) at random postures of the joint range."""
    ms = biarticular.load_muscles(arm, preset)
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.random((200, 2))
    fd = fd_moment_arms(ms, q)
    for qk, fd_k in zip(q, fd, strict=True):
        R = ms.moment_arms_unchecked(np.ascontiguousarray(qk, dtype=np.float64))
        assert R.shape == (6, 2)
        np.testing.assert_allclose(R, fd_k, rtol=0, atol=1e-8)


@pytest.mark.parametrize("shape", [(2,), (1, 2), (5, 2), (3, 4, 2)])
def test_lengths_and_moment_arms_equal_the_separate_calls(default, arm, rng, shape):
    """One evaluation of both gives what ``lengths`` and ``moment_arms`` give separately
    (which the finite-difference tests tie to R = -dL/dq), for one posture and batches."""
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.random(shape)
    L, R = default.lengths_and_moment_arms(q)
    assert L.shape == (*shape[:-1], 6) and R.shape == (*shape[:-1], 6, 2)
    np.testing.assert_array_equal(L, default.lengths(q))
    np.testing.assert_array_equal(R, default.moment_arms(q))
    np.testing.assert_allclose(R, fd_moment_arms(default, q), rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match=r"^q "):
        default.lengths_and_moment_arms(np.full(shape, np.nan))


def test_wrap_transition_both_sides(default, arm):
    """The elbow extensor wraps beyond some elbow angle; R is right and continuous there."""
    q2 = np.linspace(0.0, arm.q_max[1], 3401)
    q = np.stack([np.full_like(q2, 40 * DEG), q2], axis=-1)
    R = default.moment_arms(q)[:, 3, 1]
    radius = 0.02  # the elbow extensor's cylinder in urdf/muscles_default.toml
    wrapped = np.abs(R + radius) < 1e-12
    assert wrapped.any() and (~wrapped).any(), "expected a straight and a wrapped range"
    k = int(np.argmax(wrapped))  # first wrapped sample
    assert not wrapped[k - 1]
    for side in (q[k - 20], q[k - 1], q[k], q[k + 20]):
        np.testing.assert_allclose(
            default.moment_arms(side), fd_moment_arms(default, side, eps=1e-7), atol=1e-7
        )
    # C^1 at the transition: the moment arm does not jump.
    assert abs(R[k] - R[k - 1]) < 1e-4
    # and across it the central difference over the kink agrees too.
    mid = 0.5 * (q[k] + q[k - 1])
    np.testing.assert_allclose(default.moment_arms(mid), fd_moment_arms(default, mid), atol=1e-8)


def test_wrapped_one_joint_muscles_have_the_cylinder_radius(default, arm):
    """Physical identity: a path wrapped around a joint-centred circle has lever arm r."""
    radii = {"shoulder_flexor": 0.025, "shoulder_extensor": 0.025, "elbow_flexor": 0.02,
             "elbow_extensor": 0.02}
    R = default.moment_arms(grid(arm, 41))
    for name, r in radii.items():
        i = MUSCLE_NAMES.index(name)
        j = 0 if name.startswith("shoulder") else 1
        hit = np.isclose(np.abs(R[..., i, j]), r, atol=1e-12)
        assert hit.any(), name
        assert np.all(np.abs(R[..., i, j]) >= r - 1e-12), f"{name} lever arm below its radius"


def _frames_model(arm, ms):
    """A copy of the Pinocchio model with one OP_FRAME per path point."""
    model = pin.Model(arm.model)
    ids = []
    for spec in ms.specs:
        row = []
        for k, p in enumerate(spec.points):
            body = model.frames[model.getFrameId(p.body)]
            placement = body.placement * pin.SE3(np.eye(3), np.asarray(p.position))
            frame = pin.Frame(
                f"{spec.name}_{k}", body.parentJoint, model.getFrameId(p.body), placement,
                pin.FrameType.OP_FRAME,
            )
            row.append(model.addFrame(frame))
        ids.append(row)
    return model, ids


def _straight_set(arm, tmp_path):
    """A muscle file with off-bone points and no wraps (straight paths only)."""
    text = biarticular.model.data_file("muscles_default.toml").read_text()
    text = "\n".join(line for line in text.splitlines() if "segment =" not in line)
    path = tmp_path / "straight.toml"
    path.write_text(text)
    ms = biarticular.load_muscles(arm, path)
    assert all(not s.wraps for s in ms.specs)
    return ms


@pytest.mark.parametrize("which", ["paper", "straight"])
def test_straight_paths_match_pinocchio_jacobians(arm, paper, tmp_path, which, rng):
    ms = paper if which == "paper" else _straight_set(arm, tmp_path)
    model, ids = _frames_model(arm, ms)
    data = model.createData()
    for q in arm.q_min + (arm.q_max - arm.q_min) * rng.random((25, 2)):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        L_ref = np.zeros(6)
        R_ref = np.zeros((6, 2))
        for i, row in enumerate(ids):
            for a, b in itertools.pairwise(row):
                pa, pb = data.oMf[a].translation, data.oMf[b].translation
                Ja = pin.getFrameJacobian(model, data, a, pin.LOCAL_WORLD_ALIGNED)[:3]
                Jb = pin.getFrameJacobian(model, data, b, pin.LOCAL_WORLD_ALIGNED)[:3]
                d = pb - pa
                n = np.linalg.norm(d)
                L_ref[i] += n
                if n > 1e-12:
                    R_ref[i] -= (d / n) @ (Jb - Ja)
        np.testing.assert_allclose(ms.lengths(q), L_ref, atol=1e-13)
        np.testing.assert_allclose(ms.moment_arms(q), R_ref, atol=1e-12)


# ---------------------------------------------------------------- paper preset
def eq19(q1, q2, d1, l6_sign):
    """The paper's eq. 19-20 typed from the paper, all a_ij = 0.1 m (l6_sign -1 as printed)."""
    a = 0.1
    a01 = d1 * np.sin(q2) / np.sin(q1 + q2)
    a02 = d1 * np.sin(q1) / np.sin(q1 + q2)
    c = np.cos(q1 + q2)
    return np.stack(
        [
            np.sqrt(a**2 + a**2 + 2 * a * a * np.cos(q1)),
            np.sqrt(a**2 + a**2 - 2 * a * a * np.cos(q1)),
            np.sqrt(a**2 + a**2 + 2 * a * a * np.cos(q2)),
            np.sqrt(a**2 + a**2 - 2 * a * a * np.cos(q2)),
            np.sqrt((a + a01) ** 2 + (a + a02) ** 2 + 2 * (a + a01) * (a + a02) * c),
            np.sqrt((a01 - a) ** 2 + (a02 - a) ** 2 + l6_sign * 2 * (a01 - a) * (a02 - a) * c),
        ],
        axis=-1,
    )


def test_paper_preset_reproduces_eq19(paper, arm):
    q = grid(arm, 61).reshape(-1, 2)
    s = np.sin(q.sum(-1))
    q = q[np.abs(s) > 0.05]  # eq. 20 divides by sin(q1 + q2)
    L = paper.lengths(q)
    ref = eq19(q[:, 0], q[:, 1], arm.params.d1, l6_sign=+1.0)
    np.testing.assert_allclose(L, ref, atol=1e-12)
    # l1..l4 hold everywhere, q = 0 included.
    q0 = grid(arm, 21).reshape(-1, 2)
    ref0 = eq19(q0[:, 0], q0[:, 1], 0.2817, 1.0)[:, :4]
    np.testing.assert_allclose(paper.lengths(q0)[:, :4], ref0, atol=1e-12)


def test_printed_l6_sign_is_wrong(paper, arm):
    q = grid(arm, 61).reshape(-1, 2)
    q = q[np.abs(np.sin(q.sum(-1))) > 0.05]
    with np.errstate(invalid="ignore"):
        printed = eq19(q[:, 0], q[:, 1], arm.params.d1, l6_sign=-1.0)[:, 5]
    err = np.abs(paper.lengths(q)[:, 5] - printed)
    assert np.nanmax(err) > 0.5  # docs/muscles.md: up to 0.89 m where |sin(q1 + q2)| > 0.5
    assert np.isnan(printed).any() or np.nanmax(err) > 0.9


def test_paper_preset_is_singular_at_q0(paper):
    R = paper.moment_arms(np.zeros(2))
    np.testing.assert_allclose(R, 0.0, atol=1e-15)
    report = paper.check(n=13)
    assert not report.ok
    assert report.singular[report.q1 == 0.0][:, report.q2 == 0.0].item()
    assert [0.0, 0.0] in report.postures(report.singular).tolist()
    assert "full column rank" in report.table() and "(0, 0)" in report.table()


# ---------------------------------------------------------------- default preset
def hull_weakest(R, f_max):
    """Distance from 0 to the boundary of conv{R^T F : F a corner of [0, F_max]^6}."""
    corners = np.array(np.meshgrid(*[[0.0, f] for f in f_max], indexing="ij")).reshape(6, -1).T
    taus = corners @ R
    if np.linalg.matrix_rank(taus - taus[0], tol=1e-9) < 2:
        return 0.0
    hull = ConvexHull(taus)
    # equations: n . x + c <= 0 inside, |n| = 1; distance of 0 to a facet is -c.
    return max(0.0, float(np.min(-hull.equations[:, -1])))


def test_default_preset_meets_its_requirements(default, arm):
    """On a 41 x 41 grid, from finite-difference moment arms and convex hulls."""
    q = grid(arm, 41)
    R = fd_moment_arms(default, q)
    crosses = {"shoulder_flexor": (1, 0), "shoulder_extensor": (-1, 0), "elbow_flexor": (0, 1),
               "elbow_extensor": (0, -1), "biarticular_flexor": (1, 1),
               "biarticular_extensor": (-1, -1)}
    for i, name in enumerate(MUSCLE_NAMES):
        for j in range(2):
            sign = crosses[name][j]
            if sign == 0:
                np.testing.assert_allclose(R[..., i, j], 0.0, atol=1e-9)
            else:
                assert np.all(sign * R[..., i, j] > 1e-3), f"{name} changes role on joint {j}"
    sv = np.linalg.svd(R, compute_uv=False)
    assert sv[..., -1].min() > 1e-3
    weakest = np.array([hull_weakest(r, default.f_max) for r in R.reshape(-1, 6, 2)])
    assert weakest.min() >= 20.0
    report = default.check(n=121)
    assert report.ok, report.table()
    assert report.weakest.min() >= 20.0


def bend_stretch_postures(k):
    """The paper's motion typed here: q_j(t) = (pi/4)(1 - cos(2 pi t)), t in [0, 1] s."""
    t = np.linspace(0.0, 1.0, k)
    q = math.pi / 4 * (1.0 - np.cos(2 * math.pi * t))
    return np.stack([q, q], axis=-1)


def published_f_pe(x):
    """eq. S3 of De Groote et al. 2016 typed here, kPE = 4, e0 = 0.6."""
    return (np.exp(4.0 * (x - 1.0) / 0.6) - 1.0) / (np.exp(4.0) - 1.0)


def test_default_preset_meets_the_fibre_targets(default, arm):
    """Fibre l~ = (L - l_s) / l_opt (rigid tendon, no pennation) along the bend-stretch
    motion (0.5..1.5, passive force <= 0.1 F_max with the published and with OpenSim's
    curve) and over the joint range (0.2..1.8); the isometric weakest torque along the
    motion (F_max f_L(l~)) >= 20 N m from convex hulls of the 64 corners; and the figures
    ``check`` reports are these."""
    from biarticular import hill

    q = bend_stretch_postures(201)
    l_motion = (default.lengths(q) - default.tendon_slack_length) / default.optimal_fiber_length
    assert l_motion.min() >= 0.5 and l_motion.max() <= 1.5
    assert published_f_pe(l_motion).max() <= 0.1
    c = math.exp(4.0 * (0.2 - 1.0) / 0.6)  # OpenSim's offset: its curve is 0 at l~ = 0.2
    assert ((np.exp(4.0 * (l_motion - 1.0) / 0.6) - c) / (math.exp(4.0) - c)).max() <= 0.1
    l_range = (default.lengths(grid(arm, 121)) - default.tendon_slack_length
               ) / default.optimal_fiber_length
    assert l_range.min() >= 0.2 and l_range.max() <= 1.8
    R = fd_moment_arms(default, q)
    capacity = default.f_max * hill.active_force_length(l_motion)
    weakest = np.array([hull_weakest(r, u) for r, u in zip(R, capacity, strict=True)])
    assert weakest.min() >= 20.0

    report = default.check(n=121)
    fib = report.fibers
    assert report.ok and fib.ok, report.table()
    assert not (fib.outside_motion_window.any() or fib.outside_range_window.any()
                or fib.too_passive.any() or fib.too_weak.any())
    # the check samples the same motion (1001 samples of one period) and the same grid
    np.testing.assert_allclose(fib.motion[::5], q, atol=1e-12)
    np.testing.assert_allclose(fib.motion_fiber_range, np.stack(
        [l_motion.min(0), l_motion.max(0)], -1), atol=2e-5)  # denser samples in the check
    np.testing.assert_allclose(fib.range_fiber_range, np.stack(
        [l_range.reshape(-1, 6).min(0), l_range.reshape(-1, 6).max(0)], -1), atol=1e-12)
    np.testing.assert_allclose(fib.peak_passive, published_f_pe(l_motion).max(0), atol=1e-4)
    np.testing.assert_allclose(fib.motion_weakest[::5], weakest, atol=1e-6)
    assert fib.weakest_isometric == pytest.approx(float(fib.motion_weakest.min()))
    table = report.table()
    for line in ("fibre within 0.5..1.5 l_opt along the motion", "passive force <= 0.1 F_max",
                 "fibre within 0.2..1.8 l_opt over the joint range",
                 "isometric weakest torque >= 20.0 N m", "fibre targets: met"):
        assert line in table
    assert f"min {fib.weakest_isometric:.2f} N m" in table


def test_old_default_preset_failed_the_fibre_targets(default):
    """The preset before the fibre calibration (same paths, arm26's l_opt, tendon slack at
    the fibre's optimal length at q = (40, 85) deg): the check sees what was wrong with it."""
    import dataclasses

    l_opt = (0.0976, 0.1367, 0.0858, 0.1138, 0.1225, 0.134)
    slack = (0.0292, 0.0318, 0.0775, 0.0382, 0.1929, 0.2151)
    specs = tuple(
        dataclasses.replace(s, optimal_fiber_length=lo, tendon_slack_length=ls,
                            max_contraction_velocity=10 * lo)
        for s, lo, ls in zip(default.specs, l_opt, slack, strict=True)
    )
    old = biarticular.muscles.MuscleSet(default.arm, specs, "old.toml")
    fib = old.check(n=31).fibers
    assert not fib.ok and "fibre targets: NOT met" in old.check(n=31).table()
    bi = old.names.index("biarticular_flexor")
    assert fib.outside_motion_window[bi] and fib.too_passive[bi] and fib.outside_range_window[bi]
    assert fib.weakest_isometric < 20.0


def test_pennation_from_the_file_reaches_fibres_and_capacity(arm, tmp_path):
    """A pennated muscle: the check's l~ is hypot(L - l_s, l_opt sin alpha0) / l_opt and its
    capacity F_max f_L(l~) cos(alpha), cos(alpha) = (L - l_s) / l_M (typed here)."""
    from biarticular import hill

    alpha0 = 0.35
    path = _edited(tmp_path, "pennation = 0.0", f"pennation = {alpha0}")
    ms = biarticular.load_muscles(arm, path)
    np.testing.assert_array_equal(ms.pennation_angle, [alpha0, 0, 0, 0, 0, 0])
    q = bend_stretch_postures(41)
    fib = ms.check(n=5, motion=q).fibers
    along = ms.lengths(q) - ms.tendon_slack_length
    width = ms.optimal_fiber_length * np.sin(ms.pennation_angle)
    l_m = np.hypot(along, width)
    np.testing.assert_allclose(fib.motion_fiber_length, l_m / ms.optimal_fiber_length,
                               rtol=1e-13)
    np.testing.assert_allclose(fib.motion_passive, published_f_pe(l_m / ms.optimal_fiber_length)
                               * along / l_m, rtol=1e-10, atol=1e-13)
    capacity = ms.f_max * hill.active_force_length(l_m / ms.optimal_fiber_length) * along / l_m
    R = ms.moment_arms(q)
    weakest = np.array([hull_weakest(r, u) for r, u in zip(R, capacity, strict=True)])
    np.testing.assert_allclose(fib.motion_weakest, weakest, atol=1e-6)
    # and the Hill model of the set sees the same fibre
    state = hill.fiber_state(ms.lengths(q), np.zeros((41, 6)), ms)
    np.testing.assert_allclose(state.cos_pennation, along / l_m, rtol=1e-13)


def test_fibre_check_of_any_number_of_muscles():
    """assess_fibers on three made-up muscles (nothing assumes six), one of them slack."""
    from biarticular import hill
    from biarticular.muscle_check import assess_fibers

    m = hill.MuscleProperties(f_max=np.array([500.0, 300.0, 400.0]),
                              optimal_fiber_length=np.array([0.1, 0.1, 0.2]),
                              tendon_slack_length=np.array([0.1, 0.3, 0.1]),
                              names=("a", "b", "c"))
    motion = np.zeros((4, 2))
    lengths = np.array([[0.2, 0.4, 0.3], [0.21, 0.39, 0.31], [0.19, 0.41, 0.29],
                        [0.2, 0.28, 0.3]])  # b is slack in the last posture
    R = np.tile(np.array([[0.03, 0.0], [0.0, 0.02], [-0.02, -0.03]]), (4, 1, 1))
    fib = assess_fibers(motion, lengths, R, lengths.reshape(2, 2, 3), m,
                        motion_window=(0.5, 1.5), range_window=(0.2, 1.8), max_passive=0.1,
                        min_torque=1.0)
    np.testing.assert_allclose(fib.motion_fiber_length[:3, 0], [1.0, 1.1, 0.9])
    assert np.isnan(fib.motion_fiber_length[3, 1])
    np.testing.assert_array_equal(fib.outside_motion_window, [False, True, False])
    np.testing.assert_array_equal(fib.outside_range_window, [False, True, False])
    # the three pull in directions that span the plane, except where b is slack (no capacity)
    np.testing.assert_array_equal(fib.too_weak, [False, False, False, True])
    assert not fib.ok
    assert "no fibre" in "\n".join(fib.lines()) and fib.names == ("a", "b", "c")
    with pytest.raises(ValueError, match="motion_window must be"):
        assess_fibers(motion, lengths, R, lengths, m, motion_window=(1.5, 0.5),
                      range_window=(0.2, 1.8), max_passive=0.1, min_torque=1.0)


def test_check_reports_the_tendon_stretch_the_rigid_tendon_neglects(default):
    """Per muscle, the strain at which OpenSim's DeGrooteFregly2016Muscle tendon curve
    reaches F_max (``calcTendonForceMultiplier(1 + e) = 1``), and l_s e in m and l_opt."""
    osim = pytest.importorskip("opensim")
    fib = default.check(n=5).fibers
    reference = osim.DeGrooteFregly2016Muscle()  # tendon_strain_at_one_norm_force 0.049
    for e in fib.tendon_strain:
        assert abs(reference.calcTendonForceMultiplier(1.0 + float(e)) - 1.0) < 1e-12
    np.testing.assert_allclose(fib.tendon_stretch, fib.tendon_strain
                               * default.tendon_slack_length, rtol=1e-15)
    np.testing.assert_allclose(fib.tendon_stretch_norm,
                               fib.tendon_stretch / default.optimal_fiber_length, rtol=1e-15)
    table = default.check(n=5).table()
    assert "tendon at F_max" in table and "0.049" in table


def test_check_motion_argument(default):
    from biarticular.trajectory import BendStretch

    slow = BendStretch(amplitude=[0.5, 1.0], w=1.0)
    fib = default.check(n=3, motion=slow, motion_samples=11).fibers
    np.testing.assert_allclose(fib.motion, slow.position(np.linspace(0, slow.period, 11)))
    with pytest.raises(ValueError, match="motion"):
        default.check(n=3, motion=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="motion_samples"):
        default.check(n=3, motion_samples=1)


def test_weakest_torque_closed_form_matches_convex_hull(default, paper, arm, rng):
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.random((60, 2))
    for ms in (default, paper, default.with_disabled("elbow_flexor", "biarticular_flexor")):
        R = ms.moment_arms(q)
        closed = weakest_torque(R, ms.f_max)
        ref = np.array([hull_weakest(r, ms.f_max) for r in R])
        np.testing.assert_allclose(closed, ref, atol=1e-9)
    # without any elbow flexor some torque direction needs a push: capacity 0.
    weak = default.with_disabled("elbow_flexor", "biarticular_flexor")
    assert np.all(weakest_torque(weak.moment_arms(q), weak.f_max) == 0.0)
    assert weak.check(n=9).not_spanning.all()


def test_check_flags_role_changes_of_the_paper_preset(paper):
    report = paper.check(n=25)
    changed = {name for name, _, _ in report.role_changes()}
    # At q1 < 0 the paper's shoulder extensor (torso +a21 to upper arm +a22) flexes.
    assert "shoulder_extensor" in changed
    R = paper.moment_arms(np.array([-10 * DEG, 30 * DEG]))
    assert R[1, 0] > 0


# ---------------------------------------------------------------- kinematics
def test_path_points_endpoints_match_pinocchio(default, arm, rng):
    model, ids = _frames_model(arm, default)
    data = model.createData()
    for q in arm.q_min + (arm.q_max - arm.q_min) * rng.random((10, 2)):
        pin.framesForwardKinematics(model, data, q)
        paths = default.path_points(q)
        assert len(paths) == 6
        for i, pts in enumerate(paths):
            assert pts.ndim == 2 and pts.shape[1] == 3
            np.testing.assert_allclose(pts[0], data.oMf[ids[i][0]].translation, atol=1e-13)
            np.testing.assert_allclose(pts[-1], data.oMf[ids[i][-1]].translation, atol=1e-13)
            # the drawn polyline is as long as the path (arcs sampled every 3 deg)
            poly = np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()
            assert abs(poly - default.lengths(q)[i]) < 2e-5
            # and never enters a wrap cylinder
            elbow = data.oMi[2].translation
            for spec_wrap in default.specs[i].wraps:
                centre = np.zeros(3) if spec_wrap.joint == "shoulder" else elbow
                dist = np.linalg.norm(pts - centre, axis=1)
                assert dist.min() >= spec_wrap.radius - 1e-12


def test_velocities_and_torque_from_independent_identities(default, arm, rng):
    q = arm.q_min + (arm.q_max - arm.q_min) * rng.random((50, 2))
    v = rng.normal(size=(50, 2))
    dt = 1e-6
    dLdt = (default.lengths(q + v * dt) - default.lengths(q - v * dt)) / (2 * dt)
    np.testing.assert_allclose(default.velocities(q, v), dLdt, atol=1e-8)
    # virtual work: tension F does work -F . dL, so tau = -d(F . L)/dq
    F = rng.uniform(0, 1, size=(50, 6)) * default.f_max
    work = np.stack(
        [-((F * (default.lengths(q + EPS * e) - default.lengths(q - EPS * e))).sum(-1)) / (2 * EPS)
         for e in np.eye(2)],
        axis=-1,
    )
    np.testing.assert_allclose(default.torque(q, F), work, atol=1e-5)


def test_batched_equals_single(default, rng):
    q = rng.uniform(0, 1.5, size=(3, 4, 2))
    R = default.moment_arms(q)
    L = default.lengths(q)
    assert R.shape == (3, 4, 6, 2) and L.shape == (3, 4, 6)
    for idx in np.ndindex(3, 4):
        # equal up to the summation order of a batched matrix product
        np.testing.assert_allclose(R[idx], default.moment_arms(q[idx]), rtol=0, atol=1e-15)
        np.testing.assert_allclose(L[idx], default.lengths(q[idx]), rtol=0, atol=1e-15)
    # broadcasting of F over postures
    F = np.full(6, 100.0)
    np.testing.assert_allclose(default.torque(q, F), np.einsum("...mj,m->...j", R, F))


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_single_posture_path_equals_vectorized_path(arm, preset, rng):
    """One posture (2,) takes a plain-float code path; a (1, 2) batch the numpy one."""
    ms = biarticular.load_muscles(arm, preset)
    qs = np.vstack([np.zeros((1, 2)), grid(arm, 7).reshape(-1, 2),
                    arm.q_min + (arm.q_max - arm.q_min) * rng.random((300, 2))])
    for q in qs:
        np.testing.assert_allclose(ms.lengths(q), ms.lengths(q[None])[0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(ms.moment_arms(q), ms.moment_arms(q[None])[0], rtol=0,
                                   atol=1e-15)


def _wrap_arcs(ms, q):
    """Arc angle theta (rad) of every wrap segment at postures q (n, 2), (n, W), via the
    batched numpy path's points and ``wrapping.wrap_geometry`` (to locate lift-off only)."""
    from biarticular import wrapping

    frames = ms._body_frames(q)
    arcs = []
    for m in ms._muscles:
        pts, _ = ms._points(m, frames)
        for seg in m.segs:
            if seg.wrap_joint is not None:
                C, _ = ms._centre(seg.wrap_joint, frames)
                g = wrapping.wrap_geometry(pts[seg.a], pts[seg.b], C, seg.radius, seg.sense)
                arcs.append(g["arc"])
    return np.stack(arcs, axis=-1) if arcs else np.zeros((len(q), 0))


def _lift_off_postures(ms, arm, rng, lines=6):
    """Postures where some wrap just engages (|theta| < 1e-12 rad) and 1e-8 rad either side.

    Along lines of constant shoulder (elbow) angle, bisect each sign change of
    every wrap's arc over the elbow (shoulder) range.
    """
    out = []
    for j in (0, 1):
        for _ in range(lines):
            q = np.empty((401, 2))
            q[:, 1 - j] = rng.uniform(arm.q_min[1 - j], arm.q_max[1 - j])
            q[:, j] = np.linspace(arm.q_min[j], arm.q_max[j], 401)
            arcs = _wrap_arcs(ms, q)
            for w in range(arcs.shape[1]):
                for k in np.flatnonzero(np.diff(np.sign(arcs[:, w])) != 0):
                    lo, hi = q[k].copy(), q[k + 1].copy()
                    f_lo = arcs[k, w]
                    for _ in range(80):
                        mid = 0.5 * (lo + hi)
                        f_mid = _wrap_arcs(ms, mid[None])[0, w]
                        if np.sign(f_mid) == np.sign(f_lo):
                            lo, f_lo = mid, f_mid
                        else:
                            hi = mid
                    if abs(_wrap_arcs(ms, lo[None])[0, w]) < 1e-12:
                        e = np.eye(2)[j] * 1e-8
                        out.extend([lo, lo - e, lo + e])
    return np.array(out).reshape(-1, 2)


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_compiled_single_posture_kernel_matches_batched_path_and_finite_differences(
    arm, preset, rng
):
    """The numba kernel behind one posture (2,) against the numpy batch path and against
    central differences of its own lengths, across the range and where wraps engage."""
    ms = biarticular.load_muscles(arm, preset)
    random = arm.q_min + (arm.q_max - arm.q_min) * rng.random((300, 2))
    lift_off = _lift_off_postures(ms, arm, rng)
    if preset == "default":
        # the default set's wraps lift off inside the joint range
        assert len(lift_off) >= 3 * 6, "expected lift-off postures of several wraps"
        assert np.abs(_wrap_arcs(ms, lift_off[::3])).min(axis=1).max() < 1e-12
    else:
        assert len(lift_off) == 0  # the paper's set has no wraps
    L_batch, R_batch = ms.lengths_and_moment_arms(np.vstack([random, lift_off]))
    for k, q in enumerate(np.vstack([random, lift_off])):
        near_kink = k >= len(random)
        L, g = ms._evaluate_one(q[0], q[1])
        assert L.shape == (6,) and g.shape == (6, 2)
        np.testing.assert_allclose(L, L_batch[k], rtol=0, atol=1e-14)
        np.testing.assert_allclose(-g, R_batch[k], rtol=0, atol=1e-14)
        R = ms.moment_arms_unchecked(q)
        np.testing.assert_array_equal(R, -g)
        # L is C^1 but not C^2 at lift-off: a smaller step there (error O(eps)).
        eps = 1e-7 if near_kink else 1e-6
        fd = np.stack(
            [
                -(ms._evaluate_one(*(q + eps * e))[0] - ms._evaluate_one(*(q - eps * e))[0])
                / (2 * eps)
                for e in np.eye(2)
            ],
            axis=-1,
        )
        np.testing.assert_allclose(R, fd, rtol=0, atol=1e-8)


def test_single_posture_results_are_fresh_arrays(default):
    """Callers keep R (the simulation stores it): a later call must not overwrite it."""
    R1 = default.moment_arms_unchecked(np.array([0.2, 0.4]))
    kept = R1.copy()
    R2 = default.moment_arms_unchecked(np.array([1.0, 2.0]))
    L1, g1 = default._evaluate_one(0.2, 0.4)
    L1_kept = L1.copy()
    default._evaluate_one(1.0, 2.0)
    np.testing.assert_array_equal(R1, kept)
    np.testing.assert_array_equal(g1, -kept)
    np.testing.assert_array_equal(L1, L1_kept)
    assert not np.array_equal(R1, R2)


def test_with_disabled(default):
    weak = default.with_disabled("elbow_flexor")
    assert weak.f_max[2] == 0.0
    np.testing.assert_array_equal(np.delete(weak.f_max, 2), np.delete(default.f_max, 2))
    assert default.f_max[2] > 0  # the original is untouched
    with pytest.raises(ValueError, match="valid names: shoulder_flexor"):
        default.with_disabled("biceps")


def test_attributes(default):
    assert default.names == MUSCLE_NAMES
    attrs = ("f_max", "optimal_fiber_length", "tendon_slack_length", "max_contraction_velocity")
    for attr in attrs:
        value = getattr(default, attr)
        assert value.shape == (6,) and np.all(value >= 0), attr
    assert np.all(default.f_max >= 700) and np.all(default.f_max <= 1500)
    np.testing.assert_array_equal(default.pennation_angle, np.zeros(6))
    assert default.passive_form == "degroote2016"
    # 10 optimal fibre lengths per second (Thelen 2003)
    np.testing.assert_allclose(default.max_contraction_velocity,
                               10 * default.optimal_fiber_length, rtol=1e-12)


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "call",
    [
        lambda ms: ms.lengths([0.1, 0.2, 0.3]),
        lambda ms: ms.moment_arms([0.1, float("nan")]),
        lambda ms: ms.velocities([0.1, 0.2], [0.0]),
        lambda ms: ms.torque([0.1, 0.2], np.ones(5)),
        lambda ms: ms.torque([0.1, 0.2], [1, 1, 1, 1, 1, float("inf")]),
        lambda ms: ms.path_points(np.zeros((2, 2))),
        lambda ms: ms.lengths("abc"),
    ],
)
def test_bad_arrays_raise_value_error(default, call):
    with pytest.raises(ValueError, match=r"^(q|v|F) "):
        call(default)


def test_unbroadcastable_batches(default):
    with pytest.raises(ValueError, match="batch shapes"):
        default.velocities(np.zeros((3, 2)), np.zeros((4, 2)))


def _edited(tmp_path, old, new, count=1):
    text = biarticular.model.data_file("muscles_default.toml").read_text()
    assert old in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace(old, new, count))
    return path


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("f_max = 1142.6", "f_max = -1.0", r"'shoulder_flexor': field 'f_max' must be >= 0"),
        ("f_max = 1142.6\n", "", r"'shoulder_flexor': field 'f_max' missing"),
        ("optimal_fiber_length = 0.0976", "optimal_fiber_length = \"x\"",
         r"'optimal_fiber_length' must be a finite number"),
        ('{ body = "torso", position = [-0.0400, 0.0, 0.0300] }',
         '{ body = "pelvis", position = [-0.0400, 0.0, 0.0300] }', r"body 'pelvis' is not a link"),
        ("[-0.0400, 0.0, 0.0300]", "[-0.0400, 0.01, 0.0300]",
         r"'shoulder_flexor'.*off the plane of motion"),
        ("[-0.0400, 0.0, 0.0300]", "[-0.0400, 0.0]", r"position must be 3 finite numbers"),
        ('radius = 0.025, side = "flexion"', 'radius = 0.2, side = "flexion"',
         r"'shoulder_flexor'.*inside the cylinder"),
        ('side = "flexion"', 'side = "inside"', r"side must be 'flexion' or 'extension'"),
        ('joint = "shoulder", radius = 0.025, side = "flexion"',
         'joint = "elbow", radius = 0.025, side = "flexion"',
         r"'shoulder_flexor'.*must join the two bodies of its joint"),
        ("segment = 0", "segment = 3", r"segment must be an integer in 0..0"),
        ('name = "shoulder_flexor"', 'name = "deltoid"', r"'deltoid': field 'name' is not one of"),
        ('name = "shoulder_extensor"', 'name = "shoulder_flexor"',
         r"'shoulder_flexor': defined twice"),
        ("[[muscle]]", "[[muscle]\n", r"not valid TOML"),
        ("pennation = 0.0", "pennation = -0.1",
         r"'shoulder_flexor': field 'pennation' must be in \[0, pi/2\) rad"),
        ("pennation = 0.0", "pennation = 1.5707963267948966",
         r"'shoulder_flexor': field 'pennation' must be in \[0, pi/2\) rad"),
        ("pennation = 0.0", 'pennation = "20 deg"',
         r"'shoulder_flexor': field 'pennation' must be a finite number"),
    ],
)
def test_bad_muscle_files_name_file_muscle_and_field(arm, tmp_path, old, new, message):
    path = _edited(tmp_path, old, new)
    with pytest.raises(biarticular.ModelError, match=message) as info:
        biarticular.load_muscles(arm, path)
    assert str(path) in str(info.value)


def test_missing_file_and_unknown_preset(arm, tmp_path):
    with pytest.raises(biarticular.ModelError, match="no such muscle file"):
        biarticular.load_muscles(arm, tmp_path / "none.toml")
    with pytest.raises(ValueError, match="'default', 'paper'"):
        biarticular.load_muscles(arm, "strong")
    text = biarticular.model.data_file("muscles_paper.toml").read_text()
    cut = text[: text.index('[[muscle]]\nname = "biarticular_flexor"')]
    path = tmp_path / "five.toml"
    path.write_text(cut)
    with pytest.raises(biarticular.ModelError, match=r"missing muscle.*biarticular_flexor"):
        biarticular.load_muscles(arm, Path(path))
