"""Whole wrapped muscle paths (``WrappedPath``, ``muscle_path``) on arm26 against OpenSim 4.6.

OpenSim loads the same file (tests/data/arm26.osim); over a 30 x 30 grid of
the two coordinate ranges each muscle's ``getLength`` is compared with our
length, central differences of OpenSim's own lengths (h = 1e-6 rad) with our
moment arms r = -dL/dq, and the number of points of OpenSim's current path
(``getCurrentPath``) with ours. ``computeMomentArm`` is compared too, as a
documented gap: it is not -dL/dq of OpenSim's wrapped length
(docs/wrapping3d.md). A wrap switch is a grid sample whose neighbour has
another wrap state (segment taken per PathWrap, pass count); moment arms are
compared away from them. Our moment arms are also checked against central
differences of our own lengths, and a path whose wraps never engage against
``StraightPath`` exactly.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from biarticular.errors import ModelError
from biarticular.osim import (
    StraightPath,
    WrappedPath,
    muscle_path,
    osim_pinocchio_model,
    read_osim,
)

osim = pytest.importorskip("opensim")

ARM26 = Path(__file__).parent / "data" / "arm26.osim"
GRID = 30
H = 1e-6  # rad, central differences
#: |L - L_OpenSim| (m): the brief's 1e-6 (straight, cylinder) and 1e-3 (ellipsoid); the
#: measured worst is 1.1e-15 (docs/osim.md, "Wrapped paths"), so 1e-9 is asserted for all.
LENGTH_TOL = 1e-9
#: r vs -dL/dq of OpenSim's L by central differences, away from switches (m)
FD_TOL = 1e-6
#: r vs central differences of our own L (m)
OWN_FD_TOL = 1e-7


@pytest.fixture(scope="module")
def arm26():
    model = read_osim(ARM26)
    return model, osim_pinocchio_model(model)


@pytest.fixture(scope="module")
def grid(arm26) -> np.ndarray:
    """(GRID, GRID, 2) postures over the coordinate ranges, rad."""
    axes = [np.linspace(*c.range, GRID) for c in arm26[0].coordinates]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


@pytest.fixture(scope="module")
def opensim_values(arm26, grid) -> dict:
    """muscle -> (L (G, G), -dL/dq by central differences (G, G, 2), computeMomentArm
    (G, G, 2), current path point count (G, G)), all from OpenSim 4.6."""
    m = osim.Model(str(ARM26))
    for i in range(m.getMuscles().getSize()):
        m.getMuscles().get(i).set_appliesForce(False)
    state = m.initSystem()
    coords = [m.getCoordinateSet().get(i) for i in range(m.getCoordinateSet().getSize())]
    names = [mu.name for mu in arm26[0].muscles]
    muscles = [m.getMuscles().get(n) for n in names]

    def pose(q):
        for c, v in zip(coords, q, strict=True):
            c.setValue(state, float(v), False)
        m.realizePosition(state)

    shape = grid.shape[:-1]
    out = {n: (np.empty(shape), np.empty(shape + (2,)), np.empty(shape + (2,)),
               np.empty(shape, dtype=int)) for n in names}
    for idx in np.ndindex(shape):
        q = grid[idx]
        pose(q)
        for n, mu in zip(names, muscles, strict=True):
            out[n][0][idx] = mu.getLength(state)
            out[n][2][idx] = [mu.computeMomentArm(state, c) for c in coords]
            out[n][3][idx] = mu.getGeometryPath().getCurrentPath(state).getSize()
        for j in range(len(coords)):
            step = np.zeros(len(coords))
            step[j] = H
            pose(q + step)
            up = [mu.getLength(state) for mu in muscles]
            pose(q - step)
            down = [mu.getLength(state) for mu in muscles]
            for n, u, d in zip(names, up, down, strict=True):
                out[n][1][idx + (j,)] = -(u - d) / (2 * H)
    return out


@pytest.fixture(scope="module")
def ours(arm26, grid) -> dict:
    """muscle -> (path object, L (G, G), r (G, G, 2), wrap state (G, G, n_wraps + 1))."""
    model, data = arm26[1], arm26[0]
    out = {}
    for mu in data.muscles:
        path = muscle_path(model, data, mu)
        if isinstance(path, WrappedPath):
            res = path.evaluate(grid)
            state = np.concatenate([res.segments, res.passes[..., None]], axis=-1)
            out[mu.name] = (path, res.length, res.moment_arms, state)
        else:
            length, arms = path.lengths_and_moment_arms(grid)
            out[mu.name] = (path, length, arms, np.zeros(grid.shape[:-1] + (0,), dtype=int))
    return out


def _switches(state: np.ndarray) -> np.ndarray:
    """(G, G) bool: samples with a grid neighbour (4-neighbourhood) in another wrap state."""
    out = np.zeros(state.shape[:2], dtype=bool)
    for axis in (0, 1):
        differ = np.any(np.diff(state, axis=axis) != 0, axis=-1)
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        out[tuple(lo)] |= differ
        out[tuple(hi)] |= differ
    return out


def _muscles():
    return [m.name for m in read_osim(ARM26).muscles]


@pytest.mark.parametrize("name", _muscles())
def test_lengths_match_opensim(name, ours, opensim_values, grid):
    _, length, _, state = ours[name]
    err = np.abs(length - opensim_values[name][0])
    switches = _switches(state)
    at = [grid[i].round(4).tolist() for i in zip(*np.nonzero(switches), strict=True)]
    print(f"{name}: max |L - L_OpenSim| {err.max():.2e} m (away from switches "
          f"{err[~switches].max():.2e}); {switches.sum()} switch samples {at[:6]}")
    # The brief's bounds hold away from switches; the measured agreement holds at them too.
    assert err[~switches].max() < 1e-6, f"{name}: {err[~switches].max():.2e} m"
    assert err.max() < LENGTH_TOL, f"{name}: max |L - L_OpenSim| = {err.max():.2e} m"


@pytest.mark.parametrize("name", _muscles())
def test_path_points_match_opensim(name, ours, opensim_values, arm26):
    """Our wrap state gives OpenSim's current path: fixed points plus two per wrap in it."""
    _, _, _, state = ours[name]
    n_fixed = len(arm26[0].muscle(name).path_points)
    count = n_fixed + 2 * (state[..., :-1] >= 0).sum(axis=-1) if state.shape[-1] else n_fixed
    np.testing.assert_array_equal(count, opensim_values[name][3])


@pytest.mark.parametrize("name", _muscles())
def test_moment_arms_match_differences_of_opensim_lengths(name, ours, opensim_values):
    _, _, arms, state = ours[name]
    fd, computed = opensim_values[name][1], opensim_values[name][2]
    away = ~_switches(state)
    err = np.abs(arms - fd).max(axis=-1)
    gap = np.abs(arms - computed).max(axis=-1)
    print(f"{name}: max |r - (-dL/dq of OpenSim)| {err[away].max():.2e} m (all samples "
          f"{err.max():.2e}); max |r - computeMomentArm| {gap.max():.2e} m, "
          f"median {np.median(gap):.2e}")
    assert err[away].max() < FD_TOL, f"{name}: {err[away].max():.2e} m"


def test_compute_moment_arm_is_not_minus_dl_dq_where_paths_wrap(ours, opensim_values):
    """OpenSim's computeMomentArm equals -dL/dq on a straight path, not on a wrapped one."""
    gaps = {}
    for name, (_, _, arms, state) in ours.items():
        gap = np.abs(arms - opensim_values[name][2]).max(axis=-1)
        wrapped = (np.any(state[..., :-1] >= 0, axis=-1) if state.shape[-1]
                   else np.zeros_like(gap, dtype=bool))
        straight = ~wrapped & ~_switches(state)
        if straight.any():
            worst = gap[straight].max()
            assert worst < 1e-9, f"{name}: straight postures {worst:.2e}"
        gaps[name] = gap[wrapped].max() if wrapped.any() else 0.0
    print({k: f"{v:.2e}" for k, v in gaps.items()})
    # the ellipsoids' planar paths are far from shortest: mm apart (docs/wrapping3d.md)
    assert gaps["BIClong"] > 1e-4 and gaps["TRIlong"] > 1e-4


@pytest.mark.parametrize("name", _muscles())
def test_moment_arms_are_minus_dl_dq_of_our_length(name, ours, grid):
    """Central differences of our own L on every third posture of the grid."""
    path, _, arms, state = ours[name]
    sub = grid[::3, ::3]
    err, checked = [], 0
    for j in range(2):
        step = np.zeros(2)
        step[j] = H
        if isinstance(path, WrappedPath):
            up, down = path.evaluate(sub + step, False), path.evaluate(sub - step, False)
            st = state[::3, ::3]
            same = np.all((up.segments == st[..., :-1]) & (down.segments == st[..., :-1]), -1)
            same &= (up.passes == st[..., -1]) & (down.passes == st[..., -1])
            lu, ld = up.length, down.length
        else:
            lu, ld = path.lengths(sub + step), path.lengths(sub - step)
            same = np.ones(sub.shape[:-1], dtype=bool)
        e = np.abs(arms[::3, ::3, j] + (lu - ld) / (2 * H))
        err.append(e[same])
        checked += same.sum()
    err = np.concatenate(err)
    print(f"{name}: max |r + dL/dq (ours, central)| {err.max():.2e} m over {checked}")
    assert checked > 150
    assert err.max() < OWN_FD_TOL, f"{name}: {err.max():.2e} m"


def test_a_muscle_without_wraps_is_a_straight_path(arm26, grid):
    data, model = arm26
    bare = [m for m in data.muscles if not m.path_wraps]
    assert bare, "arm26 has a muscle without PathWraps"
    for mu in bare:
        assert isinstance(muscle_path(model, data, mu), StraightPath)
        ours = WrappedPath(model, data, mu).lengths_and_moment_arms(grid)
        ref = StraightPath(model, data, mu).lengths_and_moment_arms(grid)
        np.testing.assert_array_equal(ours[0], ref[0])
        np.testing.assert_array_equal(ours[1], ref[1])
    assert all(isinstance(muscle_path(model, data, m), WrappedPath)
               for m in data.muscles if m.path_wraps)


def test_wraps_that_never_engage_equal_the_straight_path(arm26, grid):
    """Every wrap object moved 1 m away: each muscle's wraps never engage."""
    data, model = arm26
    far = tuple(dataclasses.replace(w, translation=w.translation + 1.0)
                for w in data.wrap_objects)
    moved = dataclasses.replace(data, wrap_objects=far)
    for mu in moved.muscles:
        if not mu.path_wraps:
            continue
        path = WrappedPath(model, moved, mu)
        res = path.evaluate(grid)
        assert np.all(res.segments == -1)
        ref = StraightPath(model, moved, mu).lengths_and_moment_arms(grid)
        np.testing.assert_array_equal(res.length, ref[0])
        np.testing.assert_array_equal(res.moment_arms, ref[1])


def test_batches_and_the_one_posture_forms_agree(arm26, grid):
    data, model = arm26
    path = WrappedPath(model, data, "TRIlat")
    q = grid[10:12, 5:8]  # (2, 3, 2)
    length, arms = path.lengths_and_moment_arms(q)
    assert length.shape == (2, 3) and arms.shape == (2, 3, 2)
    np.testing.assert_array_equal(path.lengths(q), length)
    np.testing.assert_array_equal(path.moment_arms(q[1, 2]), arms[1, 2])
    segments, passes = path.wrap_state(q)
    assert segments.shape == (2, 3, 1) and passes.shape == (2, 3)
    with pytest.raises(ValueError, match="q"):
        path.lengths([0.1, np.nan])


def test_one_posture_calls_equal_the_batch_and_refuse_bad_input(arm26, grid):
    """A float64 posture (nq,) takes the compiled single-posture path; it gives the
    batch's numbers exactly, so does a list or an int array, and a NaN is refused."""
    data, model = arm26
    q = grid[7:9, 11]  # (2, 2)
    for mu in data.muscles:
        path = muscle_path(model, data, mu)
        length, arms = path.lengths_and_moment_arms(q)
        for k in range(len(q)):
            one = path.lengths_and_moment_arms(q[k])
            assert one[0].shape == () and one[1].shape == (2,)
            np.testing.assert_array_equal(one[0], length[k])
            np.testing.assert_array_equal(one[1], arms[k])
            np.testing.assert_array_equal(path.lengths(q[k].tolist()), length[k])
        np.testing.assert_array_equal(path.lengths(np.array([0, 1])), path.lengths([0.0, 1.0]))
        with pytest.raises(ValueError, match="q has a non-finite entry"):
            path.lengths(np.array([0.1, np.nan]))
        with pytest.raises(ValueError, match="q must have shape"):
            path.moment_arms(np.zeros(3))


def test_bad_path_wraps_are_refused_naming_the_element(arm26):
    data, model = arm26
    mu = data.muscle("BRA")
    pw = mu.path_wraps[0]
    missing = dataclasses.replace(mu, path_wraps=(dataclasses.replace(pw, wrap_object="nope"),))
    with pytest.raises(ModelError, match=r"arm26.osim: muscle 'BRA', PathWrap 'pathwrap'.*'nope'"):
        WrappedPath(model, data, missing)
    moved = dataclasses.replace(data, muscles=(missing,))
    with pytest.raises(ModelError, match="'nope' is no wrap object"):
        muscle_path(model, moved, "BRA")
    wide = dataclasses.replace(mu, path_wraps=(dataclasses.replace(pw, range=(1, 7)),))
    with pytest.raises(ModelError, match=r"PathWrap 'pathwrap': range \[1, 7\]"):
        WrappedPath(model, data, wide)


def test_an_inactive_wrap_object_matches_opensim(tmp_path, arm26):
    """TRIlonghh set inactive: it keeps its place among TRIlong's PathWraps but never wraps."""
    text = ARM26.read_text()
    head, tail = text.split('<WrapEllipsoid name="TRIlonghh">', 1)
    tail = tail.replace("<active>true</active>", "<active>false</active>", 1)
    edited = tmp_path / "arm26_inactive.osim"
    edited.write_text(head + '<WrapEllipsoid name="TRIlonghh">' + tail)
    data = read_osim(edited)
    assert not next(w for w in data.wrap_objects if w.name == "TRIlonghh").active
    path = WrappedPath(osim_pinocchio_model(data), data, "TRIlong")
    m = osim.Model(str(edited))
    state = m.initSystem()
    coords = [m.getCoordinateSet().get(i) for i in range(2)]
    mu = m.getMuscles().get("TRIlong")
    axes = [np.linspace(*c.range, 8) for c in data.coordinates]
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 2)
    res = path.evaluate(q, moment_arms=False)
    assert np.all(res.segments[:, 1] == -1) and np.any(res.segments[:, [0, 2]] >= 0)
    ref = []
    for row in q:
        for c, v in zip(coords, row, strict=True):
            c.setValue(state, float(v), False)
        m.realizePosition(state)
        ref.append(mu.getLength(state))
    err = np.abs(res.length - ref)
    assert err.max() < LENGTH_TOL, f"max |L - L_OpenSim| = {err.max():.2e} m"
