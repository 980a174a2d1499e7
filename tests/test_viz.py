"""meshcat visual inspection, with real parts only.

A real meshcat server (started by the code under test), the real Pinocchio
visual model, a real simulation, and the offline pages rendered by a real
headless Chromium whose screenshots are checked pixel by pixel. Independent
references: Pinocchio's geometry placements, matplotlib's "plasma" colour map,
the muscle set's own path points, and the screenshots themselves.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import biarticular.viz as viz
from biarticular.muscles import load_muscles
from biarticular.scenario import Scenario
from biarticular.simulation import simulate
from biarticular.viz.muscles import _segment_transform

REPO = Path(__file__).resolve().parent.parent
WINDOW = (800, 600)
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--virtual-time-budget=8000",
]


# ------------------------------------------------------------------ helpers
def _chromium() -> str | None:
    for candidate in (
        "/usr/bin/chromium",
        shutil.which("chromium"),
        shutil.which("chromium-browser"),
    ):
        if candidate and os.access(candidate, os.X_OK):
            return candidate
    return None


@pytest.fixture(scope="session")
def chromium():
    exe = _chromium()
    if exe is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("chromium is missing under CI (.ci/run installs the Debian package)")
        pytest.skip("chromium not installed (apt-get install chromium)")
    return exe


def render(chromium: str, html: Path, tmp: Path, name: str) -> np.ndarray:
    """Screenshot (H, W, 3) uint8 of an HTML file by headless Chromium."""
    from PIL import Image

    png = tmp / f"{name}.png"
    profile = tmp / f"profile-{name}"
    cmd = [
        chromium,
        *CHROMIUM_FLAGS,
        f"--screenshot={png}",
        f"--window-size={WINDOW[0]},{WINDOW[1]}",
        f"--user-data-dir={profile}",
        html.resolve().as_uri(),
    ]
    done = subprocess.run(cmd, capture_output=True, timeout=120)
    assert png.is_file(), f"chromium wrote no screenshot: {done.stderr.decode()[-2000:]}"
    return np.asarray(Image.open(png).convert("RGB"))


def colour_pixels(img: np.ndarray, rgb, tol: float = 0.03) -> int:
    """Number of pixels within tol (per channel, in [0, 1]) of an RGB colour."""
    target = np.asarray(rgb, dtype=float) * 255.0
    return int(np.all(np.abs(img.astype(float) - target) <= tol * 255.0, axis=-1).sum())


def bone_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the URDF's "bone" material (0.90, 0.86, 0.76) under meshcat's lights.

    Lighting scales the colour; its warm hue (R > G > B, R well above B) sets
    it apart from the blue-grey background and the grey torso.
    """
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 120) & (r - b > 25) & (r >= g) & (g > b) & (r - g < 40)


def _server_processes(marker: str) -> list[int]:
    """pids of live meshcat server processes whose command line holds marker."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            state = (entry / "stat").read_text().split(")")[-1].split()[0]
        except OSError:
            continue
        if "ZMQWebSocketBridge" in cmdline and marker in cmdline and state != "Z":
            pids.append(int(entry.name))
    return pids


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _cli(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(
        [sys.executable, "-m", "biarticular", "view", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=REPO,
    )


# ----------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def muscles(arm):
    return load_muscles(arm)


@pytest.fixture(scope="module")
def result():
    """A short real closed-loop run (0.3 s of the default scenario)."""
    return simulate(Scenario(duration=0.3), progress=False)


@pytest.fixture(scope="module")
def result_file(result, tmp_path_factory):
    return result.save(tmp_path_factory.mktemp("result") / "run.npz")


@pytest.fixture(scope="module")
def viewer(arm):
    """A viewer without the legend, whose colour bar would hold every muscle colour."""
    v = viz.show_arm(arm, legend=None)
    yield v
    v.close()
    assert not v.server.running


# -------------------------------------------------------------- pure parts
def test_import_biarticular_does_not_import_meshcat():
    code = "import sys, biarticular; print('meshcat' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, check=True
    )
    assert out.stdout.strip() == "False"


def test_import_viz_raises_no_deprecation_warning():
    out = subprocess.run(
        [sys.executable, "-W", "error", "-c", "import biarticular.viz"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert out.returncode == 0, out.stderr


def test_muscle_colour_is_matplotlibs_plasma():
    import matplotlib

    x = np.linspace(0.0, 1.0, 257)
    reference = matplotlib.colormaps["plasma"](x)[:, :3]
    assert np.max(np.abs(viz.muscle_color(x) - reference)) < 0.02
    # Clipped outside [0, 1]: a pushing pinv force shows as 0.
    assert np.allclose(viz.muscle_color([-3.0, 7.0]), reference[[0, -1]], atol=1e-6)


def test_segment_transform_maps_the_unit_cylinder_onto_the_segment(rng):
    for _ in range(50):
        a, b = rng.normal(size=3), rng.normal(size=3)
        T, length = _segment_transform(a, b)
        R = T[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12) and np.isclose(np.linalg.det(R), 1.0)
        # The cylinder's axis ends (0, +-1/2, 0), scaled by the length.
        ends = [T[:3, 3] + R @ np.array([0.0, s * length / 2, 0.0]) for s in (-1, 1)]
        assert np.allclose(ends, [a, b], atol=1e-12)
        assert np.isclose(length, np.linalg.norm(b - a))


def test_hand_path_is_pinocchios_hand_frame(arm, rng):
    q = rng.uniform(arm.q_min, arm.q_max, size=(20, 2))
    p = arm.params
    # Closed form of the planar chain, independent of Pinocchio.
    xy = np.stack(
        [
            p.d1 * np.cos(q[:, 0]) + p.d2 * np.cos(q.sum(1)),
            p.d1 * np.sin(q[:, 0]) + p.d2 * np.sin(q.sum(1)),
        ],
        axis=-1,
    )
    assert np.allclose(viz.hand_path(arm, q), arm.from_plane(xy), atol=1e-12)


def test_bad_input_names_the_argument(viewer, muscles):
    with pytest.raises(ValueError, match="q must have shape"):
        viz.show_muscles(viewer, muscles, [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="forces"):
        viz.show_muscles(viewer, muscles, [0.1, 0.2], forces=np.ones(5))
    with pytest.raises(ValueError, match="not both"):
        viz.show_muscles(viewer, muscles, [0.1, 0.2], forces=np.ones(6), activations=np.ones(6))
    with pytest.raises(ValueError, match="strictly increasing"):
        viz.animate(viewer, muscles, [0.0, 0.1, 0.1], np.zeros((3, 2)))
    with pytest.raises(ValueError, match="activations has a non-finite"):
        viz.animate(
            viewer, muscles, [0.0, 0.1], np.zeros((2, 2)), activations=np.full((2, 6), np.nan)
        )
    with pytest.raises(ValueError, match="zmq URL"):
        viz.show_arm(viewer.arm, url="http://127.0.0.1:7000/static/")


# ------------------------------------------------------------------ server
def test_server_serves_the_viewer_page_and_stops(arm):
    port = _free_port()
    with viz.show_arm(arm, port=port) as v:
        assert v.web_url == f"http://127.0.0.1:{port}/static/"
        page = urllib.request.urlopen(v.web_url, timeout=10).read().decode()
        assert "MeshCat" in page or "meshcat" in page
        proc = v.server.proc
        assert _server_processes(str(port)) == [proc.pid]
    assert proc.poll() is not None
    assert _server_processes(str(port)) == []


def test_port_in_use_is_a_clear_error_and_leaves_no_process():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        with pytest.raises(viz.ViewerError, match=f"web port {port} is already in use"):
            viz.MeshcatServer(port)
        assert _server_processes(str(port)) == []


def test_server_that_does_not_answer_is_a_clear_error(arm):
    # A TCP socket that accepts connections but never speaks zmq.
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        url = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        with pytest.raises(viz.ViewerError, match="no meshcat server answers"):
            viz.show_arm(arm, url=url, timeout=1.0)


# --------------------------------------------------------------- animation
def test_replay_keys_pinocchios_placements_and_the_muscle_paths(viewer, muscles, result):
    replay = viz.show_result(viewer, result, muscles, play=False)
    assert replay.t[0] == 0.0 and np.allclose(np.diff(replay.t), 1 / 30)
    assert replay.q.shape == (len(replay.t), 2)
    # Bones: the keyed placements are Pinocchio's, recomputed here from scratch.
    vm = pin.buildGeomFromUrdf(viewer.arm.model, str(viewer.arm.urdf_path), pin.GeometryType.VISUAL)
    data, gdata = viewer.arm.model.createData(), vm.createData()
    for k in (0, len(replay.t) // 2, len(replay.t) - 1):
        q_k = np.array([np.interp(replay.t[k], result.t, result.q[:, j]) for j in range(2)])
        pin.updateGeometryPlacements(viewer.arm.model, data, vm, gdata, q_k)
        for gid, obj in enumerate(vm.geometryObjects):
            node = viewer[f"arm/visuals/{obj.name}"].path
            key = replay.keyed(node, k)
            assert np.allclose(key["position"], gdata.oMg[gid].translation, atol=1e-12)
            x, y, z, w = key["quaternion"]
            quat = pin.Quaternion(gdata.oMg[gid].rotation)
            assert (
                min(np.linalg.norm(np.array([x, y, z, w]) - s * quat.coeffs()) for s in (1, -1))
                < 1e-9
            )
    # Muscles: segment ends rebuilt from the keyed transform and scale are the
    # muscle set's path points.
    assert replay.endpoint_residual(viewer, muscles) < 1e-12
    # Colour keyed = colour map of F / F_max at the frame.
    k = len(replay.t) - 1
    level = np.array([np.interp(replay.t[k], result.t, result.forces[:, i]) for i in range(6)])
    level = level / muscles.f_max
    for i, name in enumerate(muscles.names):
        key = replay.keyed(viewer[f"muscles/{name}/0/<object>"].path, k)
        assert np.allclose(key["material.color"], viz.muscle_color(level[i]), atol=1e-12)


# ----------------------------------------------------------------- browser
# Thick (strong) mono-articular muscles under thin bi-articular ones, which
# share much of their path: the thin are drawn over the thick (see viz.muscles).
LEVELS = np.array([1.0, 0.8, 0.6, 0.4, 0.2, 0.0])


def test_page_shows_the_arm_and_each_muscle_colour(viewer, muscles, chromium, tmp_path):
    q = np.radians([40.0, 70.0])
    viz.show_muscles(viewer, muscles, q, forces=LEVELS * muscles.f_max)
    img = render(chromium, viewer.write_html(tmp_path / "muscles.html"), tmp_path, "muscles")
    assert bone_mask(img).sum() > 2000, "the arm's bones are not visible"
    counts = [colour_pixels(img, viz.muscle_color(x)) for x in LEVELS]
    assert min(counts) >= 15, f"pixels per muscle colour: {counts}"

    # The same scene without muscles: those colours were the muscles'.
    viewer["muscles"].set_property("visible", False)
    try:
        bare = render(chromium, viewer.write_html(tmp_path / "bare.html"), tmp_path, "bare")
    finally:
        viewer["muscles"].set_property("visible", True)
    assert bone_mask(bare).sum() > 2000
    assert max(colour_pixels(bare, viz.muscle_color(x)) for x in LEVELS) < 5


def test_pages_at_two_postures_show_different_poses(viewer, muscles, chromium, tmp_path):
    masks = []
    for name, q in (("straight", [0.0, 0.0]), ("raised", [1.5, 1.3])):
        viz.show_muscles(viewer, muscles, q)
        masks.append(
            bone_mask(
                render(chromium, viewer.write_html(tmp_path / f"{name}.html"), tmp_path, name)
            )
        )
    straight, raised = masks
    (ys0, xs0), (ys1, xs1) = (np.nonzero(m) for m in masks)
    # Straight and horizontal: wide and flat, reaching far right of the shoulder.
    assert np.ptp(xs0) > 3 * np.ptp(ys0)
    # Raised: reaching far above where the straight arm was.
    assert ys1.min() < ys0.min() - 100
    assert np.hypot(xs1.mean() - xs0.mean(), ys1.mean() - ys0.mean()) > 60
    overlap = (straight & raised).sum() / min(straight.sum(), raised.sum())
    assert overlap < 0.5


def test_replay_page_seeks_to_different_frames(viewer, muscles, result, chromium, tmp_path):
    replay = viz.show_result(viewer, result, muscles, play=False)
    t_end = float(replay.t[-1])
    start = bone_mask(
        render(chromium, viewer.write_html(tmp_path / "t0.html", time=0.0), tmp_path, "t0")
    )
    end = bone_mask(
        render(chromium, viewer.write_html(tmp_path / "t1.html", time=t_end), tmp_path, "t1")
    )
    # q(0) = 0 (horizontal), q(0.3 s) about 0.65 rad on both joints: the hand rises.
    assert np.nonzero(end)[0].min() < np.nonzero(start)[0].min() - 60
    # The page paused at t = 0 is the posture displayed statically at q(0).
    viz.show_muscles(viewer, muscles, result.q[0])
    static = bone_mask(render(chromium, viewer.write_html(tmp_path / "q0.html"), tmp_path, "q0"))
    assert (static ^ start).sum() < 0.05 * static.sum()


# --------------------------------------------------------------------- CLI
def test_cli_html_writes_a_page_of_the_result(result_file, chromium, tmp_path):
    port = _free_port()
    out = tmp_path / "page.html"
    done = _cli(str(result_file), "--html", str(out), "--port", str(port))
    assert done.returncode == 0, done.stderr
    assert f"wrote {out}" in done.stdout
    assert _server_processes(str(port)) == []
    img = render(chromium, out, tmp_path, "cli")
    assert bone_mask(img).sum() > 2000
    # The legend's colour bar (a filtered texture: inner colours, some tolerance).
    for x in (0.25, 0.5, 0.75):
        assert colour_pixels(img, viz.muscle_color(x), tol=0.05) > 50, x


@pytest.mark.parametrize("kind", ["missing", "text", "other_npz"])
def test_cli_rejects_a_file_that_is_not_a_result(kind, tmp_path):
    path = tmp_path / "bad.npz"
    if kind == "text":
        path.write_text("not a zip")
    elif kind == "other_npz":
        np.savez(path, a=np.arange(3))
    port = _free_port()
    done = _cli(str(path), "--html", str(tmp_path / "x.html"), "--port", str(port), timeout=60)
    assert done.returncode == 1
    assert str(path) in done.stderr
    assert (
        "no such result file" if kind == "missing" else "not a biarticular result"
    ) in done.stderr
    assert "Traceback" not in done.stderr
    assert _server_processes(str(port)) == []


def test_cli_port_in_use(result_file, tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        done = _cli(str(result_file), "--html", str(tmp_path / "x.html"), "--port", str(port))
    assert done.returncode == 1
    assert f"port {port} is already in use" in done.stderr
    assert "Traceback" not in done.stderr
    assert _server_processes(str(port)) == []


def test_cli_server_not_answering(result_file, tmp_path):
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        url = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        done = _cli(str(result_file), "--url", url)
    assert done.returncode == 1
    assert f"no meshcat server answers at {url}" in done.stderr
    assert "Traceback" not in done.stderr


def test_cli_scenario_file_is_simulated_then_written(tmp_path):
    scenario = Scenario(duration=0.2, control_rate=500.0)
    path = scenario.save(tmp_path / "short.toml")
    out = tmp_path / "scenario.html"
    port = _free_port()
    done = _cli("--scenario", str(path), "--html", str(out), "--port", str(port))
    assert done.returncode == 0, done.stderr
    assert out.is_file() and out.stat().st_size > 10_000
    assert _server_processes(str(port)) == []


def test_cli_unknown_scenario_is_a_clear_error(tmp_path):
    done = _cli("--scenario", str(tmp_path / "nope.toml"), "--html", str(tmp_path / "x.html"))
    assert done.returncode == 1
    assert "neither 'paper' nor an existing scenario TOML file" in done.stderr
    assert "Traceback" not in done.stderr
