"""3-D wrapping (wrap_pose, wrap_cylinder, wrap_ellipsoid) against OpenSim 4.6 itself.

Each OpenSim case is a small model built here: a body on a PinJoint whose
axis is oblique (the joint frames' orientation), a muscle from a ground
point to a body point, and a wrap object on the body with a non-trivial
``xyz_body_rotation`` and ``translation``, added to the path with
``addPathWrap``. The joint angle is swept densely; at each angle OpenSim's
``GeometryPath.getLength`` is compared with ours, computed from the path
points that OpenSim places in the wrap body's frame, mapped to the wrap
frame by ``WrapPose`` (so the pose convention is tested too). arm26's own
wrap objects (read from tests/data/arm26.osim by OpenSim) are one case, and
whole arm26 paths (TRIlong over three wrap objects) by
``biarticular.osim.WrappedPath``, which assembles these segments as
GeometryPath's wrap loop does.
Gradients are checked against central finite differences, and the chain
rule through the joint against OpenSim's ``computeMomentArm``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from biarticular.osim import WrappedPath, osim_pinocchio_model, read_osim
from biarticular.wrap_cylinder import (
    MANDATORY_WRAP,
    WRAPPED,
    cylinder_wrap,
    cylinder_wrap_cs,
    cylinder_wrap_gradient,
)
from biarticular.wrap_ellipsoid import ellipsoid_wrap, ellipsoid_wrap_cs, ellipsoid_wrap_gradient
from biarticular.wrap_pose import WrapPose, body_fixed_xyz, parse_quadrant

osim = pytest.importorskip("opensim")

ARM26 = str(Path(__file__).parent / "data" / "arm26.osim")
ROT = (0.3, -0.5, 0.7)
TRANS = (0.01, -0.02, 0.005)
AXIS_ORIENTATION = (0.4, 0.2, -0.3)
ORIGIN = (-0.05, 0.15, 0.02)  # on ground (m)
INSERTION = (0.02, -0.2, 0.03)  # on the body (m)
ANGLES = np.linspace(-np.pi, np.pi, 241)


def _vec(v):
    return np.array([v.get(i) for i in range(3)])


def _model(wraps):
    """A pendulum with one muscle; ``wraps`` is a list of configured WrapObjects."""
    m = osim.Model()
    m.setGravity(osim.Vec3(0.0))
    body = osim.Body("b", 1.0, osim.Vec3(0.0), osim.Inertia(0.1))
    m.addBody(body)
    o = osim.Vec3(*AXIS_ORIENTATION)
    m.addJoint(osim.PinJoint("j", m.getGround(), osim.Vec3(0.0), o, body, osim.Vec3(0.0), o))
    mus = osim.Millard2012EquilibriumMuscle("mus", 100.0, 0.1, 0.1, 0.0)
    mus.addNewPathPoint("o", m.getGround(), osim.Vec3(*ORIGIN))
    mus.addNewPathPoint("i", body, osim.Vec3(*INSERTION))
    m.addForce(mus)
    for w in wraps:
        body.addWrapObject(w)
        mus.updGeometryPath().addPathWrap(w)
    state = m.initSystem()
    return m, state, mus, body


def _cylinder(name="w", radius=0.03, length=0.2, quadrant="all", rot=ROT, trans=TRANS):
    w = osim.WrapCylinder()
    w.setName(name)
    w.set_radius(radius)
    w.set_length(length)
    w.set_xyz_body_rotation(osim.Vec3(*rot))
    w.set_translation(osim.Vec3(*trans))
    w.set_quadrant(quadrant)
    return w


def _sweep(m, state, mus, frame, angles=ANGLES):
    """OpenSim's lengths (n,), and each path point in ``frame`` (n, k, 3) m."""
    coord = m.getCoordinateSet().get(0)
    points = mus.getGeometryPath().getPathPointSet()
    lengths, where = [], []
    for q in angles:
        coord.setValue(state, q)
        m.realizePosition(state)
        lengths.append(mus.getGeometryPath().getLength(state))
        where.append([
            _vec(points.get(k).getParentFrame().findStationLocationInAnotherFrame(
                state, points.get(k).getLocation(state), frame))
            for k in range(points.getSize())
        ])
    return np.array(lengths), np.array(where)


def _away_from_switches(wrapped):
    """Samples whose neighbours wrap as they do (on/off switches excluded)."""
    keep = np.ones(wrapped.shape, dtype=bool)
    change = np.flatnonzero(wrapped[1:] != wrapped[:-1])
    keep[change] = keep[change + 1] = False
    return keep


# --- the pose ----------------------------------------------------------------


def test_pose_matches_opensims_wrap_transform():
    w = _cylinder()
    _model([w])
    x = w.getTransform()
    rot = np.array([[x.R().get(i, j) for j in range(3)] for i in range(3)])
    pose = WrapPose.from_opensim(TRANS, ROT)
    np.testing.assert_allclose(pose.rotation, rot, atol=1e-15)
    np.testing.assert_allclose(pose.translation, _vec(x.p()), atol=1e-15)
    p = np.array([[0.1, -0.2, 0.3], [0.0, 0.05, -0.01]])
    np.testing.assert_allclose(pose.to_body(pose.to_wrap(p)), p, atol=1e-15)
    np.testing.assert_allclose(body_fixed_xyz(np.zeros(3)), np.eye(3))


def test_quadrant_spellings_and_refusal():
    assert parse_quadrant("all") == (0, 0)
    assert parse_quadrant("+x") == parse_quadrant("X") == (0, 1)
    assert parse_quadrant("-Z") == (2, -1)
    with pytest.raises(ValueError, match=r"quadrant.*'xy'"):
        parse_quadrant("xy")


# --- the cylinder ------------------------------------------------------------


@pytest.mark.parametrize("quadrant", ["all", "+x", "-x", "y", "-y", "z", "-z"])
def test_cylinder_length_matches_opensim(quadrant):
    m, state, mus, body = _model([_cylinder(quadrant=quadrant)])
    lengths, pts = _sweep(m, state, mus, body)
    pw = WrapPose.from_opensim(TRANS, ROT).to_wrap(pts)
    ours = cylinder_wrap(pw[:, 0], pw[:, 1], 0.03, 0.2, quadrant)
    assert ours.wrapped.sum() > 20 and (~ours.wrapped).sum() > 20, "the sweep must wrap and not"
    keep = _away_from_switches(ours.wrapped)
    err = np.abs(ours.length - lengths)[keep]
    assert err.max() < 1e-9, f"{quadrant}: max |L - L_opensim| = {err.max():.2e} m"


@pytest.mark.parametrize("quadrant", ["all", "+x", "-y", "z"])
def test_cylinder_tangent_refinement_of_a_two_wrap_path_matches_opensim(quadrant):
    """A second (never touched) PathWrap turns OpenSim's singleWrap off: refinement on."""
    far = _cylinder(name="far", radius=0.01, length=0.01, trans=(3.0, 3.0, 3.0))
    m, state, mus, body = _model([_cylinder(quadrant=quadrant), far])
    lengths, pts = _sweep(m, state, mus, body)
    pw = WrapPose.from_opensim(TRANS, ROT).to_wrap(pts)
    ours = cylinder_wrap(pw[:, 0], pw[:, 1], 0.03, 0.2, quadrant, adjust_tangents=True)
    keep = _away_from_switches(ours.wrapped)
    rel = (np.abs(ours.length - lengths) / np.maximum(1.0, lengths))[keep]
    assert ours.wrapped.sum() > 20
    assert rel.max() < 1e-9, f"{quadrant}: max relative error {rel.max():.2e}"


def _opensim_single_wrap(points, wrap):
    """GeometryPath::applyWrapObjects for one cylinder: total length of a k-point path.

    Each segment is wrapped; the first mandatory wrap is taken, else the wrap
    that lengthens its segment least, else none.
    """
    seg = np.linalg.norm(points[1:] - points[:-1], axis=-1)
    best, best_change = None, np.inf
    for k in range(len(points) - 1):
        res = wrap(points[k], points[k + 1])
        if int(res.status) == MANDATORY_WRAP:
            best = (k, float(res.length))
            break
        if int(res.status) == WRAPPED and float(res.length) - seg[k] < best_change:
            best, best_change = (k, float(res.length)), float(res.length) - seg[k]
    total = seg.sum()
    if best is not None:
        total += best[1] - seg[best[0]]
    return total


@pytest.mark.parametrize("muscle", ["TRIlat", "TRImed", "BRA"])
def test_arm26_tri_cylinder_matches_opensim(muscle):
    """arm26's TRI cylinder (on r_humerus, its own pose and size) over the elbow's range."""
    m = osim.Model(ARM26)
    state = m.initSystem()
    w = m.getBodySet().get("r_humerus").getWrapObjectSet().get("TRI")
    cyl = osim.WrapCylinder.safeDownCast(w)
    pose = WrapPose.from_opensim(_vec(w.get_translation()), _vec(w.get_xyz_body_rotation()))
    radius, length, quadrant = cyl.get_radius(), cyl.get_length(), w.get_quadrant()
    mus = m.getMuscles().get(muscle)
    points = mus.getGeometryPath().getPathPointSet()
    elbow = m.getCoordinateSet().get("r_elbow_flex")
    frame = m.getBodySet().get("r_humerus")
    errors, wrapped = [], []
    for q in np.linspace(elbow.getRangeMin(), elbow.getRangeMax(), 200):
        elbow.setValue(state, q)
        m.realizePosition(state)
        pts = np.array([
            _vec(points.get(k).getParentFrame().findStationLocationInAnotherFrame(
                state, points.get(k).getLocation(state), frame))
            for k in range(points.getSize())
        ])
        ours = _opensim_single_wrap(
            pose.to_wrap(pts), lambda a, b: cylinder_wrap(a, b, radius, length, quadrant))
        errors.append(abs(ours - mus.getGeometryPath().getLength(state)))
        wrapped.append(mus.getGeometryPath().getCurrentPath(state).getSize() > points.getSize())
    assert any(wrapped), f"{muscle} never wraps over TRI in the sweep"
    assert max(errors) < 1e-9, f"{muscle}: max |L - L_opensim| = {max(errors):.2e} m"


def _random_segments(n, seed=0):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 3)) * 0.08, rng.normal(size=(n, 3)) * 0.08


@pytest.mark.parametrize("quadrant", ["all", "+x", "-y", "z"])
@pytest.mark.parametrize("adjust", [False, True])
def test_cylinder_gradient_matches_central_differences(quadrant, adjust):
    p1, p2 = _random_segments(300, seed=len(quadrant) + adjust)
    value, g1, g2 = cylinder_wrap_gradient(p1, p2, 0.03, 0.2, quadrant, adjust)
    base = cylinder_wrap(p1, p2, 0.03, 0.2, quadrant, adjust)
    np.testing.assert_array_equal(value, base.length)
    h = 1e-6
    fd = np.zeros((len(p1), 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        up = cylinder_wrap(p1 + d[:3], p2 + d[3:], 0.03, 0.2, quadrant, adjust).length
        down = cylinder_wrap(p1 - d[:3], p2 - d[3:], 0.03, 0.2, quadrant, adjust).length
        fd[:, k] = (up - down) / (2 * h)
    # Refinement that diverges (OpenSim's 1.5 overshoot, paths of metres) is chaotic.
    sane = (base.length < 1.0) & base.wrapped
    err = np.abs(fd - np.hstack([g1, g2])).max(axis=1)[sane]
    assert sane.sum() > 30
    # A few segments sit within h of a branch switch (the active side's choice of
    # tangent points, a change in the refinement's number of rounds).
    assert np.median(err) < 1e-9, f"median error {np.median(err):.2e}"
    assert (err < 1e-6).mean() > 0.9, f"only {(err < 1e-6).mean():.0%} within 1e-6"
    straight = ~base.wrapped
    u = (p2 - p1) / np.linalg.norm(p2 - p1, axis=-1, keepdims=True)
    np.testing.assert_allclose(g2[straight], u[straight], atol=1e-12)
    np.testing.assert_allclose(g1[straight], -u[straight], atol=1e-12)


def test_cylinder_moment_arm_by_the_chain_rule_matches_opensim():
    """-dL/dq = -(g1 . dp1/dq + g2 . dp2/dq) against OpenSim's computeMomentArm."""
    m, state, mus, body = _model([_cylinder()])
    coord = m.getCoordinateSet().get(0)
    pose = WrapPose.from_opensim(TRANS, ROT)
    # The PinJoint turns about z of its frames, oriented as AXIS_ORIENTATION on both sides.
    axis_f = body_fixed_xyz(AXIS_ORIENTATION)[:, 2]
    checked = 0
    for q in np.linspace(-0.3, 0.7, 21):
        coord.setValue(state, q)
        m.realizePosition(state)
        _, pts = _sweep(m, state, mus, body, angles=[q])
        pw = pose.to_wrap(pts[0])
        res = cylinder_wrap(pw[0], pw[1], 0.03, 0.2)
        _, g1, _ = cylinder_wrap_gradient(pw[0], pw[1], 0.03, 0.2)
        # The ground point turns by -q about the joint axis (through the body origin)
        # in the body frame; the body point is fixed there.
        dp1 = -np.cross(axis_f, pts[0][0])
        ours = -pose.gradient_to_body(g1) @ dp1
        # -dL/dq of OpenSim's own length by central differences (h = 1e-6 rad).
        up, _ = _sweep(m, state, mus, body, angles=[q + 1e-6])
        down, _ = _sweep(m, state, mus, body, angles=[q - 1e-6])
        fd = -(up[0] - down[0]) / 2e-6
        coord.setValue(state, q)
        m.realizePosition(state)
        # OpenSim's computeMomentArm (forces along the straight pieces) is not exactly
        # -dL/dq of its own, non-geodesic, cylinder path: a few 1e-6 m apart here.
        arm = mus.getGeometryPath().computeMomentArm(state, coord)
        checked += bool(res.wrapped)
        assert abs(ours - fd) < 1e-8, f"q={q}: ours {ours}, -dL/dq of OpenSim {fd}"
        assert abs(ours - arm) < 1e-5, f"q={q}: ours {ours}, computeMomentArm {arm}"
    assert checked > 5


def test_cylinder_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="radius"):
        cylinder_wrap(np.ones(3), -np.ones(3), 0.0, 0.1)
    with pytest.raises(ValueError, match="length"):
        cylinder_wrap(np.ones(3), -np.ones(3), 0.1, -1.0)
    with pytest.raises(ValueError, match="p2"):
        cylinder_wrap(np.ones(3), [1.0, np.nan, 0.0], 0.1, 0.1)
    with pytest.raises(ValueError, match="quadrant"):
        cylinder_wrap(np.ones(3), -np.ones(3), 0.1, 0.1, quadrant="up")


# --- the ellipsoid -----------------------------------------------------------

DIMS = (0.07, 0.05, 0.06)


def _ellipsoid(quadrant="all", dims=DIMS):
    w = osim.WrapEllipsoid()
    w.setName("e")
    w.set_dimensions(osim.Vec3(*dims))
    w.set_xyz_body_rotation(osim.Vec3(*ROT))
    w.set_translation(osim.Vec3(*TRANS))
    w.set_quadrant(quadrant)
    return w


def _ellipsoid_sweep(quadrant, method, dims=DIMS):
    m, state, mus, body = _model([_ellipsoid(quadrant, dims)])
    mus.updGeometryPath().updWrapSet().get(0).set_method(method)
    state = m.initSystem()
    lengths, pts = _sweep(m, state, mus, body, angles=np.linspace(-np.pi, np.pi, 121))
    return lengths, WrapPose.from_opensim(TRANS, ROT).to_wrap(pts)


@pytest.mark.parametrize("method", ["hybrid", "midpoint", "axial"])
@pytest.mark.parametrize("quadrant", ["all", "+x", "-y", "z", "-z"])
def test_ellipsoid_length_matches_opensim(quadrant, method):
    lengths, pw = _ellipsoid_sweep(quadrant, method)
    ours, refused = np.full(len(pw), np.nan), []
    for k in range(len(pw)):
        try:
            ours[k] = float(ellipsoid_wrap(pw[k, 0], pw[k, 1], DIMS, quadrant, method).length)
        except ValueError:
            refused.append(k)
    # Where we refuse, OpenSim's own length is NaN (its far-side polyline leaves the surface).
    assert np.all(np.isnan(lengths[refused])), f"refused where OpenSim is finite: {refused}"
    ok = ~np.isnan(ours)
    wrapped = ellipsoid_wrap(pw[ok, 0], pw[ok, 1], DIMS, quadrant, method).wrapped
    assert wrapped.sum() > 20
    err = np.abs(ours[ok] - lengths[ok])[_away_from_switches(wrapped)]
    # The same algorithm: equal to round-off but for the tangent points' damped
    # Gauss-Newton, a few 1e-8 m from OpenSim's at worst (4x4 inverse round-off).
    assert err.max() < 1e-7, f"{quadrant} {method}: max |L - L_opensim| = {err.max():.2e} m"
    assert np.median(err) < 1e-12


def test_arm26_biclong_ellipsoid_matches_opensim():
    """arm26's BIClonghh (on r_humerus, quadrant -y) on BIClong's points 2-3, over both joints."""
    m = osim.Model(ARM26)
    state = m.initSystem()
    w = m.getBodySet().get("r_humerus").getWrapObjectSet().get("BIClonghh")
    ell = osim.WrapEllipsoid.safeDownCast(w)
    pose = WrapPose.from_opensim(_vec(w.get_translation()), _vec(w.get_xyz_body_rotation()))
    dims, quadrant = _vec(ell.get_dimensions()), w.get_quadrant()
    mus = m.getMuscles().get("BIClong")
    path = mus.getGeometryPath()
    assert (path.getWrapSet().get(0).get_range(0), path.getWrapSet().get(0).get_range(1)) == (2, 3)
    points = path.getPathPointSet()
    frame = m.getBodySet().get("r_humerus")
    shoulder = m.getCoordinateSet().get("r_shoulder_elev")
    elbow = m.getCoordinateSet().get("r_elbow_flex")
    errors, wraps = [], 0
    for qs in np.linspace(shoulder.getRangeMin(), shoulder.getRangeMax(), 40):
        for qe in (0.0, 1.2):
            shoulder.setValue(state, qs)
            elbow.setValue(state, qe)
            m.realizePosition(state)
            pts = pose.to_wrap(np.array([
                _vec(points.get(k).getParentFrame().findStationLocationInAnotherFrame(
                    state, points.get(k).getLocation(state), frame))
                for k in range(points.getSize())
            ]))
            seg = np.linalg.norm(pts[1:] - pts[:-1], axis=-1)
            res = ellipsoid_wrap(pts[1], pts[2], dims, quadrant, "hybrid")
            wraps += bool(res.wrapped)
            ours = seg.sum() - seg[1] + float(res.length)
            errors.append(abs(ours - path.getLength(state)))
    assert wraps > 5
    assert max(errors) < 1e-9, f"BIClong: max |L - L_opensim| = {max(errors):.2e} m"


def test_ellipsoid_moment_arm_by_the_chain_rule_matches_opensim():
    """-dL/dq from ellipsoid_wrap_gradient against central differences of OpenSim's L."""
    m, state, mus, body = _model([_ellipsoid()])
    coord = m.getCoordinateSet().get(0)
    pose = WrapPose.from_opensim(TRANS, ROT)
    axis_f = body_fixed_xyz(AXIS_ORIENTATION)[:, 2]
    errors, gaps = [], []
    for q in np.linspace(-0.45, 1.15, 17):
        _, pts = _sweep(m, state, mus, body, angles=[q])
        pw = pose.to_wrap(pts[0])
        assert bool(ellipsoid_wrap(pw[0], pw[1], DIMS).wrapped), f"q={q} should wrap"
        _, g1, _ = ellipsoid_wrap_gradient(pw[0], pw[1], DIMS)
        ours = pose.gradient_to_body(g1) @ np.cross(axis_f, pts[0][0])
        up, _ = _sweep(m, state, mus, body, angles=[q + 1e-6])
        down, _ = _sweep(m, state, mus, body, angles=[q - 1e-6])
        errors.append(abs(ours + (up[0] - down[0]) / 2e-6))
        _sweep(m, state, mus, body, angles=[q])
        gaps.append(abs(ours - mus.getGeometryPath().computeMomentArm(state, coord)))
    assert max(errors) < 1e-8, f"max |R - (-dL/dq of OpenSim)| = {max(errors):.2e} m"
    # OpenSim's computeMomentArm is not -dL/dq of its own (non-geodesic) ellipsoid path.
    assert max(gaps) > 1e-3


def test_ellipsoid_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="dimensions"):
        ellipsoid_wrap(np.ones(3), -np.ones(3), (0.1, 0.0, 0.1))
    with pytest.raises(ValueError, match="method"):
        ellipsoid_wrap(np.ones(3), -np.ones(3), DIMS, method="geodesic")
    with pytest.raises(ValueError, match="p1"):
        ellipsoid_wrap([np.inf, 0, 0], -np.ones(3), DIMS)


def _wrapping_ellipsoid_segments(quadrant, method, n=30, seed=1):
    """n random segments that wrap DIMS (OpenSim's algorithm finite on each)."""
    rng = np.random.default_rng(seed)
    keep = []
    while len(keep) < n:
        p1 = rng.normal(size=3) * 0.1
        p2 = -p1 + rng.normal(size=3) * 0.05
        try:
            res = ellipsoid_wrap(p1, p2, DIMS, quadrant, method)
        except ValueError:
            continue
        if bool(res.wrapped) and float(res.length) < 1.0:
            keep.append((p1, p2))
    return np.array([k[0] for k in keep]), np.array([k[1] for k in keep])


@pytest.mark.parametrize("method", ["hybrid", "midpoint", "axial"])
@pytest.mark.parametrize("quadrant", ["all", "+x", "-y"])
def test_ellipsoid_gradient_matches_central_differences(quadrant, method):
    p1, p2 = _wrapping_ellipsoid_segments(quadrant, method)
    value, g1, g2 = ellipsoid_wrap_gradient(p1, p2, DIMS, quadrant, method)
    np.testing.assert_allclose(value, ellipsoid_wrap(p1, p2, DIMS, quadrant, method).length)
    # A small h: OpenSim's L steps (piece count, ~1e-8 m) every millimetre of chord.
    h = 1e-7
    fd = np.zeros((len(p1), 6))
    for k in range(6):
        d = np.zeros(6)
        d[k] = h
        up = ellipsoid_wrap(p1 + d[:3], p2 + d[3:], DIMS, quadrant, method).length
        down = ellipsoid_wrap(p1 - d[:3], p2 - d[3:], DIMS, quadrant, method).length
        fd[:, k] = (up - down) / (2 * h)
    err = np.abs(fd - np.hstack([g1, g2])).max(axis=1)
    # Within h of such a step a few segments differ.
    assert np.median(err) < 1e-8, f"median error {np.median(err):.2e}"
    assert (err < 1e-6).mean() > 0.9, f"only {(err < 1e-6).mean():.0%} within 1e-6"


# --- a whole path with several wrap objects (arm26's TRIlong) -----------------


@pytest.mark.parametrize("muscle", ["TRIlong", "BIClong", "TRIlat"])
def test_arm26_whole_paths_match_opensim(muscle):
    """TRIlong: TRI and TRIlongglen (cylinders, refinement on) and TRIlonghh together.

    The whole-path loop (GeometryPath::applyWrapObjects, with OpenSim's stale
    wrap-point cache) is ``biarticular.osim.WrappedPath``; tests/test_osim_paths.py
    checks every muscle on a 30 x 30 grid.
    """
    data = read_osim(ARM26)
    ours = WrappedPath(osim_pinocchio_model(data), data, muscle)
    m = osim.Model(ARM26)
    state = m.initSystem()
    path = m.getMuscles().get(muscle).getGeometryPath()
    shoulder = m.getCoordinateSet().get("r_shoulder_elev")
    elbow = m.getCoordinateSet().get("r_elbow_flex")
    errors, most_points = [], 0
    for qs in np.linspace(shoulder.getRangeMin(), shoulder.getRangeMax(), 12):
        for qe in np.linspace(elbow.getRangeMin(), elbow.getRangeMax(), 8):
            shoulder.setValue(state, qs)
            elbow.setValue(state, qe)
            m.realizePosition(state)
            errors.append(abs(float(ours.lengths([qs, qe])) - path.getLength(state)))
            most_points = max(most_points, path.getCurrentPath(state).getSize())
    if muscle == "TRIlong":
        assert most_points == 5 + 2 * 3, "some posture should wrap all three objects"
    assert max(errors) < 1e-9, f"{muscle}: max |L - L_opensim| = {max(errors):.2e} m"


# --- the complex-step entry points (a caller carrying its own step) -------------


def test_cs_entry_points_carry_a_complex_step_like_central_differences():
    """``*_wrap_cs`` on points moved by i h along a direction d: the real parts are the
    float kernels' (``*_wrap``; to round-off: a complex acos or division may round
    differently) and Im(total length) / h the directional derivative of the length,
    checked against central differences of the float length."""
    rng = np.random.default_rng(5)
    h, step = 1e-100, 1e-7
    for name, wrap, wrap_cs, args in (
        ("cylinder", cylinder_wrap, cylinder_wrap_cs, (0.03, 0.2, "+x", True)),
        ("ellipsoid", ellipsoid_wrap, ellipsoid_wrap_cs, (DIMS, "-y", "hybrid")),
    ):
        if name == "cylinder":
            p1, p2 = rng.normal(size=(40, 3)) * 0.08, None
            p2 = -p1 + rng.normal(size=(40, 3)) * 0.05
        else:
            p1, p2 = _wrapping_ellipsoid_segments("-y", "hybrid", n=12, seed=7)
        d1, d2 = rng.normal(size=p1.shape), rng.normal(size=p2.shape)
        status, t1, t2, surface = wrap_cs(p1 + 1j * h * d1, p2 + 1j * h * d2, *args)
        ref = wrap(p1, p2, *args)
        np.testing.assert_array_equal(status, ref.status)
        np.testing.assert_allclose(t1.real, ref.tangent1, rtol=0, atol=1e-15)
        np.testing.assert_allclose(surface.real, ref.surface_length, rtol=1e-13)
        a, b = p1 + 1j * h * d1, p2 + 1j * h * d2
        wraps = ref.wrapped
        total = np.where(wraps, np.sqrt(np.sum((t1 - a) ** 2, -1)) + surface
                         + np.sqrt(np.sum((b - t2) ** 2, -1)), np.sqrt(np.sum((b - a) ** 2, -1)))
        fd = (wrap(p1 + step * d1, p2 + step * d2, *args).length
              - wrap(p1 - step * d1, p2 - step * d2, *args).length) / (2 * step)
        err = np.abs(total.imag / h - fd)
        assert wraps.sum() >= 10, name
        assert np.median(err) < 1e-7, f"{name}: median {np.median(err):.2e}"
