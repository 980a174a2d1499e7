"""Nothing lost, nothing silently wrong: one test per failure a hostile or careless
user found, each reproducing it and asserting the new behaviour.

The sections follow docs/architecture.md, "Error contract": results written
atomically and not over an earlier one; output paths checked before any work;
URDFs that are not rigid bodies refused; runs too large for memory refused up
front, long runs showing progress; damaged files refused by name; and the
small cases (broadcasting, scenario paths, partial runs, muscle paths, types).
Each assertion compares with an independent source: the bytes of the files
written before, ``hashlib``, Pinocchio (``rnea``, what it builds from a broken
file), a second run of the same deterministic scenario, the lengths of the
muscle paths. The SIGINT tests of a real ``biarticular simulate`` process are
in tests/test_fuzz.py.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import tomli_w

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib

import biarticular
from biarticular import _files, dynamics, simulation
from biarticular.cli import main
from biarticular.distribution import QPDistributor
from biarticular.errors import ModelError, SimulationDiverged, SimulationInterrupted
from biarticular.model import default_urdf, load_arm
from biarticular.muscle_file import muscle_file_path
from biarticular.result import RESULT_FORMAT_VERSION, Result
from biarticular.scenario import Scenario
from biarticular.simulation import simulate

SHORT = Scenario(duration=0.05)
ARM_URDF = default_urdf().read_text()
MUSCLES = muscle_file_path("default").read_text()


def _bytes(*paths: Path) -> list[bytes]:
    return [p.read_bytes() for p in paths]


def _one_error_line(err: str, *needles: str) -> str:
    """The stderr of a CLI call is one error line (no traceback) containing ``needles``."""
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def short_result() -> Result:
    return simulate(SHORT, progress=False)


@pytest.fixture()
def scenario_file(tmp_path) -> Path:
    return Scenario(duration=0.02, control_rate=500.0).save(tmp_path / "run.toml")


# ------------------------------------------------------------ 1. Ctrl-C and overwrites
def test_ctrl_c_while_writing_the_npz_keeps_the_earlier_result(short_result, tmp_path, monkeypatch):
    """Reproduction: a SIGINT inside np.savez left a corrupt zip beside the old JSON."""
    npz = short_result.save(tmp_path / "r.npz", with_json=True)
    before = _bytes(npz, npz.with_suffix(".json"))
    import numpy.lib.format as npy_format

    real = npy_format.write_array
    calls = {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 4:  # half-way through the archive
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(npy_format, "write_array", interrupted)
    other = simulate(Scenario(duration=0.03), progress=False)
    with pytest.raises(KeyboardInterrupt):
        other.save(npz, overwrite=True, with_json=True)
    assert _bytes(npz, npz.with_suffix(".json")) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.npz"]  # no temporaries


def test_ctrl_c_between_the_two_renames_is_held_back(short_result, tmp_path, monkeypatch):
    """The .npz and its .json are one unit: a SIGINT between their renames waits."""
    npz = short_result.save(tmp_path / "r.npz", with_json=True)
    real = os.replace
    renames = []

    def replace_then_interrupt(src, dst):
        real(src, dst)
        renames.append(Path(dst).name)
        if len(renames) == 1:
            os.kill(os.getpid(), __import__("signal").SIGINT)  # Ctrl-C after the first

    monkeypatch.setattr(_files.os, "replace", replace_then_interrupt)
    other = simulate(Scenario(duration=0.03), progress=False)
    with pytest.raises(KeyboardInterrupt):
        other.save(npz, overwrite=True, with_json=True)
    assert renames == ["r.npz", "r.json"]  # both renamed before the interrupt surfaced
    record = json.loads(npz.with_suffix(".json").read_text())
    assert record["npz_sha256"] == hashlib.sha256(npz.read_bytes()).hexdigest()
    assert len(Result.load(npz).t) == len(other.t) == 31


def test_ctrl_c_during_the_run_keeps_the_samples(monkeypatch):
    """Reproduction: Ctrl-C printed a KeyboardInterrupt traceback and kept nothing."""
    from biarticular import plant

    real = plant.Plant.step
    steps = {"n": 0}

    def step(self, *args, **kwargs):
        steps["n"] += 1
        if steps["n"] == 30:
            raise KeyboardInterrupt
        return real(self, *args, **kwargs)

    monkeypatch.setattr(plant.Plant, "step", step)
    with pytest.raises(SimulationInterrupted) as info:
        simulate(SHORT, progress=False)
    assert isinstance(info.value, KeyboardInterrupt)  # still stops code that stops on Ctrl-C
    partial = info.value.result
    assert partial.status == "interrupted" and "30 of 51 samples kept" in partial.message
    monkeypatch.setattr(plant.Plant, "step", real)
    # the samples kept are those of a run of the same scenario that is not interrupted
    full = simulate(SHORT, progress=False)
    assert len(partial.t) == 30
    for name in ("t", "q", "v", "tau", "forces", "estimates", "activations", "true_values"):
        np.testing.assert_array_equal(getattr(partial, name), getattr(full, name)[:30], name)


def test_cli_saves_an_interrupted_run_beside_it(scenario_file, tmp_path, monkeypatch, capsys):
    out = tmp_path / "out"
    assert main(["simulate", str(scenario_file), "--out", str(out), "--no-progress"]) == 0
    capsys.readouterr()
    earlier = _bytes(out / "run.npz", out / "run.json")
    partial = simulate(Scenario(duration=0.02, control_rate=500.0), progress=False)
    partial.status, partial.message = "interrupted", "interrupted (Ctrl-C) at t = 0.02 s"

    def interrupted(scenario, progress):
        raise SimulationInterrupted("simulate: interrupted", result=partial)

    monkeypatch.setattr("biarticular.cli.simulate.simulate", interrupted)
    argv = ["simulate", str(scenario_file), "--out", str(out), "--no-progress", "--force"]
    assert main(argv) == 130
    _one_error_line(capsys.readouterr().err, "interrupted (Ctrl-C)", "run.interrupted.npz")
    assert _bytes(out / "run.npz", out / "run.json") == earlier  # never over a complete result
    kept = Result.load(out / "run.interrupted.npz")
    assert kept.status == "interrupted" and len(kept.t) == len(partial.t)
    assert json.loads((out / "run.interrupted.json").read_text())["status"] == "interrupted"


def test_a_second_run_does_not_overwrite_the_first(scenario_file, tmp_path, capsys):
    out = tmp_path / "out"
    argv = ["simulate", str(scenario_file), "--out", str(out), "--no-progress"]
    assert main(argv) == 0
    capsys.readouterr()
    first = _bytes(out / "run.npz", out / "run.json")
    assert main(argv) == 1
    _one_error_line(capsys.readouterr().err, str(out / "run.npz"), "already exists", "--force")
    assert _bytes(out / "run.npz", out / "run.json") == first
    assert main([*argv, "--force"]) == 0
    assert Result.load(out / "run.npz").status == "ok"


def test_result_save_refuses_to_overwrite_by_default(short_result, tmp_path):
    path = short_result.save(tmp_path / "r.npz")
    before = path.read_bytes()
    with pytest.raises(FileExistsError, match=re.escape(str(path)) + ".*overwrite=True"):
        short_result.save(path)
    assert path.read_bytes() == before
    assert short_result.save(path, overwrite=True) == path


# ------------------------------------------------------------ 2. output checked first
@pytest.fixture()
def no_simulation(monkeypatch):
    def fail(*args, **kwargs):
        raise AssertionError("the simulation ran before the output was checked")

    monkeypatch.setattr("biarticular.cli.simulate.simulate", fail)


def test_simulate_out_is_a_file(scenario_file, tmp_path, no_simulation, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["simulate", str(scenario_file), "--out", str(afile)]) == 1
    _one_error_line(capsys.readouterr().err, str(afile), "not a directory")
    assert afile.read_text() == "x"


def test_simulate_target_is_a_directory(scenario_file, tmp_path, no_simulation, capsys):
    (tmp_path / "out" / "run.npz").mkdir(parents=True)
    assert main(["simulate", str(scenario_file), "--out", str(tmp_path / "out")]) == 1
    _one_error_line(capsys.readouterr().err, str(tmp_path / "out" / "run.npz"), "is a directory")


def test_simulate_out_unwritable(scenario_file, tmp_path, no_simulation, monkeypatch, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    real = _files.tempfile.mkstemp

    def mkstemp(*args, dir=None, **kwargs):  # what an unwritable directory does, even to root
        if Path(dir) == locked:
            raise PermissionError(13, "Permission denied")
        return real(*args, dir=dir, **kwargs)

    monkeypatch.setattr(_files.tempfile, "mkstemp", mkstemp)
    assert main(["simulate", str(scenario_file), "--out", str(locked / "sub")]) == 1
    _one_error_line(capsys.readouterr().err, str(locked), "Permission denied")


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes anywhere")
def test_simulate_out_unwritable_for_real(scenario_file, tmp_path, no_simulation, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        assert main(["simulate", str(scenario_file), "--out", str(locked)]) == 1
    finally:
        locked.chmod(0o700)
    _one_error_line(capsys.readouterr().err, str(locked), "Permission denied")


def test_reproduce_checks_its_output_first(tmp_path, monkeypatch, capsys):
    def fail(*args, **kwargs):
        raise AssertionError("reproduce ran before its output was checked")

    monkeypatch.setattr("biarticular.reproduce._run_all", fail)
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["reproduce", "--out", str(afile / "results")]) == 1
    _one_error_line(capsys.readouterr().err, str(afile), "not a directory")
    existing = tmp_path / "results" / "qp" / "result.npz"
    existing.parent.mkdir(parents=True)
    existing.write_bytes(b"earlier")
    assert main(["reproduce", "--out", str(tmp_path / "results")]) == 1
    _one_error_line(capsys.readouterr().err, "already exists", "--force")
    assert existing.read_bytes() == b"earlier"


def test_view_html_checked_before_any_server_or_run(tmp_path, monkeypatch, capsys):
    def fail(*args, **kwargs):
        raise AssertionError("a server started before --html was checked")

    monkeypatch.setattr("biarticular.cli.view.MeshcatServer", fail)
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert main(["view", "--html", str(afile / "page.html")]) == 1
    _one_error_line(capsys.readouterr().err, str(afile), "not a directory")
    page = tmp_path / "page.html"
    page.write_text("earlier")
    assert main(["view", "--html", str(page)]) == 1
    _one_error_line(capsys.readouterr().err, str(page), "already exists", "--force")
    assert page.read_text() == "earlier"


# ------------------------------------------------------------ 3. URDF numbers
BROKEN_URDFS = {
    "unparsable mass": (
        '<mass value="1.18"/>', '<mass value="heavy"/>', r"link 'forearm'.*mass value=\"heavy\""
    ),
    "NaN inertia": ('iyy="0.006"', 'iyy="nan"', r"link 'forearm'.*iyy=\"nan\".*finite"),
    "negative mass": (
        '<mass value="1.18"/>', '<mass value="-1.18"/>', r"link 'forearm': mass -1.18 kg"
    ),
    "negative inertia": (
        'iyy="0.006"', 'iyy="-0.006"', r"link 'forearm': inertia .*iyy=-0.006.* not positive"
    ),
    "triangle inequality": ('izz="0.007"', 'izz="0.07"', r"link 'forearm'.*triangle inequality"),
    "zero axis": (
        '<axis xyz="0 -1 0"/>\n    <limit lower="0"',
        '<axis xyz="0 0 0"/>\n    <limit lower="0"',
        r"joint 'elbow': <axis xyz=\"0 0 0\"> is zero",
    ),
    "reversed limits": (
        'lower="0" upper="2.9670597283903604"',
        'lower="2.9" upper="0.1"',
        r"joint 'elbow': <limit lower=2.9 upper=0.1> is reversed",
    ),
    "infinite limit": (
        'lower="0" upper="2.9670597283903604"',
        'lower="0" upper="inf"',
        r"joint 'elbow'.*upper=\"inf\".*finite",
    ),
}


@pytest.mark.parametrize("case", list(BROKEN_URDFS))
def test_broken_urdf_numbers_are_refused(case, tmp_path):
    old, new, match = BROKEN_URDFS[case]
    assert ARM_URDF.count(old) >= 1
    path = tmp_path / "broken.urdf"
    path.write_text(ARM_URDF.replace(old, new, 1))
    with pytest.raises(ModelError, match=re.escape(str(path)) + ": " + match):
        load_arm(path)


def test_pinocchio_alone_drops_the_unparsable_mass(tmp_path):
    """The premise: urdfdom under Pinocchio builds a massless forearm (m2 = 0)."""
    path = tmp_path / "heavy.urdf"
    path.write_text(ARM_URDF.replace('<mass value="1.18"/>', '<mass value="heavy"/>'))
    model = pin.buildModelFromUrdf(str(path))
    assert model.inertias[2].mass == 0.0


def test_verify_refuses_the_unparsable_mass(tmp_path, capfd):
    path = tmp_path / "heavy.urdf"
    path.write_text(ARM_URDF.replace('<mass value="1.18"/>', '<mass value="heavy"/>'))
    assert main(["verify", "--urdf", str(path)]) == 1
    _one_error_line(capfd.readouterr().err, str(path), "forearm", "heavy")


def test_massless_end_effector_frames_still_load(arm):
    """example-robot-data writes its end effector as mass 0, inertia 0: legal."""
    pendulum = biarticular.example_robot_urdf(
        "double_pendulum_description/urdf/double_pendulum_simple.urdf"
    )
    assert 'mass value="0.0"' in pendulum.read_text()
    assert load_arm(pendulum).params.m2 == pytest.approx(0.3)


# ------------------------------------------------------------ 4. sizes and progress
def test_a_huge_run_is_refused_at_once_with_its_size(monkeypatch):
    def fail(self):
        raise AssertionError("the arm was loaded before the size was checked")

    monkeypatch.setattr(Scenario, "load_arm", fail)
    sc = Scenario(duration=100.0, control_rate=1e6)
    with pytest.raises(ValueError, match=r"100000001 samples, a record of about 52\.\d GB") as info:
        simulate(sc)
    assert "memory limit" in str(info.value) and "Scenario.duration" in str(info.value)
    with pytest.raises(ValueError, match=r"10000000000000001 samples"):
        simulate(Scenario(control_rate=1e15))  # was a numpy MemoryError traceback
    # the estimate is the record's size: 52.2 GB / 1e8 samples
    assert simulation.record_bytes(100_000_001, 5) / 100_000_001 == 522.0


def test_memory_limit_can_be_raised_and_is_checked():
    sc = Scenario(duration=0.02, control_rate=500.0)
    size = simulation.record_bytes(11, 5)
    with pytest.raises(ValueError, match="over the memory limit"):
        simulate(sc, progress=False, memory_limit=size / 2)
    assert len(simulate(sc, progress=False, memory_limit=size).t) == 11
    for bad, kind in ((0, ValueError), (math.nan, ValueError), ("1 GB", TypeError)):
        with pytest.raises(kind, match="memory_limit"):
            simulate(sc, progress=False, memory_limit=bad)


def test_verify_streams_a_large_n_in_chunks(arm, monkeypatch):
    """A large n is drawn and checked CHUNK_STATES at a time (``verify --n 1e8`` runs in
    bounded memory): ten times the states, the same peak of traced memory."""
    import tracemalloc

    from biarticular import verification

    monkeypatch.setattr(verification, "CHUNK_STATES", 200)
    biarticular.verify(arm, n=200)  # one-time allocations (caches) out of the measure
    peaks = []
    for n in (200, 2000):
        tracemalloc.start()
        try:
            report = biarticular.verify(arm, n=n)
            peaks.append(tracemalloc.get_traced_memory()[1])
        finally:
            tracemalloc.stop()
        assert report.ok, report.table()
    assert peaks[1] < 1.5 * peaks[0], peaks


def test_progress_is_logged_when_stderr_is_not_a_terminal(monkeypatch, capsys):
    clock = itertools.count(0.0, 0.7)  # each look at the clock: 0.7 s later
    monkeypatch.setattr(simulation.time, "monotonic", lambda: next(clock))
    simulate(Scenario(duration=0.2, control_rate=500.0), progress=True)
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) >= 5, lines
    assert "101 samples (0.2 s at 500 Hz" in lines[0]
    percents = [float(re.search(r"([\d.]+) %", line).group(1)) for line in lines]
    assert percents == sorted(percents) and 0 < percents[0] and percents[-1] <= 100
    assert all("elapsed" in line for line in lines)
    assert all("left" in line for line in lines[1:])  # the first one's pace includes compiling
    simulate(Scenario(duration=0.2, control_rate=500.0), progress=False)
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------ 5. damaged files
def _damaged(tmp_path: Path, good: bytes) -> dict[str, Path]:
    files = {}

    def put(name, data):
        files[name] = tmp_path / f"{name}.npz"
        files[name].write_bytes(data)

    put("empty", b"")
    put("truncated", good[: len(good) // 2])
    middle = bytearray(good)
    middle[len(good) // 3] ^= 0xFF  # one byte of compressed data: a CRC / zlib error
    put("crc", bytes(middle))
    put("text", b"t,q1,q2\n0,0,0\n")
    with zipfile.ZipFile(tmp_path / "foreign.npz", "w") as z:
        z.writestr("readme.txt", "not numpy")
    files["foreign"] = tmp_path / "foreign.npz"
    np.save(tmp_path / "single.npy", np.zeros(3))
    files["npy"] = tmp_path / "single.npy"
    np.savez(tmp_path / "objects.npz", t=np.array([{"a": 1}], dtype=object))
    files["pickled"] = tmp_path / "objects.npz"
    return files


def test_damaged_result_files_are_model_errors_naming_the_file(short_result, tmp_path):
    """Reproduction: BadZipFile / EOFError / TypeError / zlib.error escaped."""
    good = short_result.save(tmp_path / "good.npz").read_bytes()
    for kind, path in _damaged(tmp_path, good).items():
        before = path.read_bytes()
        with pytest.raises(ModelError, match=re.escape(str(path))):
            Result.load(path)
        assert path.read_bytes() == before, kind  # reading changes nothing


def test_binary_scenario_file_is_a_model_error_naming_it(tmp_path):
    path = tmp_path / "s.toml"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(ModelError, match=re.escape(str(path)) + ": not a scenario TOML file"):
        Scenario.load(path)
    with pytest.raises(ModelError, match=re.escape(str(tmp_path)) + ": is a directory"):
        Scenario.load(tmp_path)


def test_format_version_1_files_still_load(short_result, tmp_path):
    path = short_result.save(tmp_path / "v2.npz")
    with np.load(path) as z:
        data = {k: z[k] for k in z.files if k not in ("status", "message", "sources_json")}
    data["format_version"] = np.array(1)
    np.savez_compressed(tmp_path / "v1.npz", **data)
    old = Result.load(tmp_path / "v1.npz")
    assert (old.status, old.message, old.sources) == ("ok", "", {})
    np.testing.assert_array_equal(old.q, short_result.q)
    assert RESULT_FORMAT_VERSION == 2


# ------------------------------------------------------------ 6. the small cases
BATCH_SHAPES = [(2,), (1, 2), (3, 2), (4, 1, 2), (1, 3, 2), (4, 3, 2)]


def test_inverse_dynamics_broadcasts_every_legal_combination(arm):
    """Reproduction: q (2,) with v, a (3, 2) failed (in-place ops on q's batch)."""
    p = arm.params
    model, data = arm.model, arm.model.createData()
    rng = np.random.default_rng(3)
    checked = 0
    for sq, sv, sa in itertools.product(BATCH_SHAPES, repeat=3):
        try:
            batch = np.broadcast_shapes(sq[:-1], sv[:-1], sa[:-1])
        except ValueError:
            continue
        q, v, a = (rng.uniform(-1, 1, size=s) for s in (sq, sv, sa))
        tau = dynamics.inverse_dynamics(p, q, v, a)
        assert tau.shape == batch + (2,), (sq, sv, sa)
        Q, V, A = (np.broadcast_to(x, batch + (2,)).reshape(-1, 2) for x in (q, v, a))
        want = np.array([pin.rnea(model, data, *x) for x in zip(Q, V, A, strict=True)])
        np.testing.assert_allclose(tau.reshape(-1, 2), want, atol=1e-10)
        checked += 1
    assert checked > 150


def test_scenario_paths_are_relative_to_the_file(tmp_path, monkeypatch):
    folder = tmp_path / "experiment"
    folder.mkdir()
    heavy = ARM_URDF.replace('<mass value="1.98"/>', '<mass value="2.5"/>')
    (folder / "heavy.urdf").write_text(heavy)
    (folder / "my_muscles.toml").write_text(MUSCLES)
    fields = {**Scenario(duration=0.02, control_rate=500.0).to_dict(), "arm": "heavy.urdf"}
    fields["muscle_preset"] = "my_muscles.toml"
    (folder / "s.toml").write_text(tomli_w.dumps(fields))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    sc = Scenario.load(Path("..") / "experiment" / "s.toml")
    assert sc.arm == str(folder / "heavy.urdf")
    assert sc.muscle_preset == str(folder / "my_muscles.toml")
    result = simulate(sc, progress=False)
    assert sc.load_arm().params.m1 == 2.5  # the file's arm, not the default one
    for key, name in (("arm", "heavy.urdf"), ("muscles", "my_muscles.toml")):
        source = result.sources[key]
        assert source["path"] == str(folder / name) and Path(source["path"]).is_absolute()
        assert source["sha256"] == hashlib.sha256((folder / name).read_bytes()).hexdigest()
    back = Result.load(result.save(tmp_path / "r.npz"))
    assert back.sources == result.sources


def test_a_diverged_run_keeps_every_sample_up_to_it():
    sc = Scenario.paper(distribution="none", duration=0.05)
    with pytest.raises(SimulationDiverged) as info:
        simulate(sc, progress=False)
    exc = info.value
    partial = exc.result
    assert partial.status == "diverged" and partial.message == str(exc)
    assert partial.t[-1] == pytest.approx(exc.time)
    np.testing.assert_array_equal(partial.q[-1], exc.state["q"])
    # the samples before the divergence are those of a run stopped just before it
    before = simulate(sc.replace(duration=exc.time - 1e-3), progress=False)
    np.testing.assert_array_equal(partial.q[:-1], before.q)
    np.testing.assert_array_equal(partial.estimates[:-1], before.estimates)


def test_cli_saves_a_diverged_run(tmp_path, capsys):
    path = Scenario.paper(distribution="none", duration=0.05).save(tmp_path / "paper.toml")
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 1
    line = _one_error_line(capsys.readouterr().err, "error: simulation diverged at t = 0.006 s")
    assert "paper.diverged.npz" in line
    kept = Result.load(tmp_path / "out" / "paper.diverged.npz")
    assert kept.status == "diverged" and len(kept.t) == 7
    assert not (tmp_path / "out" / "paper.npz").exists()


def _muscle_file(tmp_path: Path, name: str, **changes) -> Path:
    """The default muscle file with fields of muscle ``name`` changed."""
    doc = tomllib.loads(MUSCLES)
    (entry,) = [m for m in doc["muscle"] if m["name"] == name]
    entry.update(changes)
    path = tmp_path / "m.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


def test_a_zero_length_muscle_path_is_refused(arm, tmp_path):
    """Reproduction: the file loaded, then every activation of the muscle was NaN."""
    doc = tomllib.loads(MUSCLES)
    (flexor,) = [m for m in doc["muscle"] if m["name"] == "elbow_flexor"]
    twice = [flexor["points"][0], flexor["points"][0], *flexor["points"][1:]]
    path = _muscle_file(tmp_path, "elbow_flexor", points=twice, wraps=[])
    coincide = r"muscle 'elbow_flexor': field 'points' \[0\] and \[1\] coincide"
    with pytest.raises(ModelError, match=coincide):
        biarticular.load_muscles(arm, path)
    # origin and insertion both on the elbow axis: zero length at every posture
    d1 = arm.params.d1
    at_elbow = [
        {"body": "upper_arm", "position": [d1, 0.0, 0.0]},
        {"body": "forearm", "position": [0.0, 0.0, 0.0]},
    ]
    path = _muscle_file(tmp_path, "elbow_flexor", points=at_elbow, wraps=[])
    with pytest.raises(ModelError, match=r"'elbow_flexor': the path has zero length"):
        biarticular.load_muscles(arm, path)
    on_one_body = [flexor["points"][0], flexor["points"][1]]
    path = _muscle_file(tmp_path, "elbow_flexor", points=on_one_body, wraps=[])
    with pytest.raises(ModelError, match=r"'elbow_flexor': every point is on 'upper_arm'"):
        biarticular.load_muscles(arm, path)


def test_a_tendon_longer_than_the_path_is_refused(arm, tmp_path):
    # the premise, from the default preset's own lengths: 0.5 m exceeds the path everywhere
    q1 = np.linspace(arm.q_min[0], arm.q_max[0], 9)
    q2 = np.linspace(arm.q_min[1], arm.q_max[1], 9)
    lengths = biarticular.load_muscles(arm).lengths(np.stack(np.meshgrid(q1, q2), -1))
    assert lengths[..., 2].max() < 0.5
    path = _muscle_file(tmp_path, "elbow_flexor", tendon_slack_length=0.5)
    longer = r"muscle 'elbow_flexor': field 'tendon_slack_length' = 0\.5 m is longer than the path"
    with pytest.raises(ModelError, match=longer):
        biarticular.load_muscles(arm, path)
    # longer than the path only in part of the range: refused too, with the posture
    slack = float(lengths[..., 2].min() + 0.25 * np.ptp(lengths[..., 2]))
    path = _muscle_file(tmp_path, "elbow_flexor", tendon_slack_length=slack)
    with pytest.raises(ModelError, match=r"longer than the path at q = \(.* deg \(L = "):
        biarticular.load_muscles(arm, path)


def test_result_save_returns_the_path_it_wrote(short_result, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = short_result.save("r")
    assert path == Path("r.npz") and path.is_file() and not Path("r").exists()
    assert len(Result.load(path).t) == 51


def test_a_run_shorter_than_one_period_is_refused(monkeypatch):
    def fail(self):
        raise AssertionError("the arm was loaded before the run's length was checked")

    monkeypatch.setattr(Scenario, "load_arm", fail)
    with pytest.raises(ValueError, match=r"Scenario\.duration = 0\.5 s is shorter than one"):
        simulate(Scenario(control_rate=0.5, duration=0.5))
    monkeypatch.undo()
    one_period = Scenario(distribution="none", control_rate=20.0, duration=0.05)
    assert len(simulate(one_period, progress=False).t) == 2


def test_load_arm_gravity_must_be_a_bool():
    with pytest.raises(TypeError, match=r"gravity must be True or False \(a bool\), got 'no'"):
        load_arm(gravity="no")
    assert load_arm(gravity=np.False_).params.g == 0.0


@pytest.mark.parametrize(("tol", "kind"), [(-1.0, ValueError), (0.0, ValueError),
                                           (math.nan, ValueError), (math.inf, ValueError),
                                           ("1e-6", TypeError), (True, TypeError)])  # fmt: skip
def test_qp_tolerance_is_checked(tol, kind):
    with pytest.raises(kind, match=r"tol must be"):
        QPDistributor(np.full(6, 100.0), tol=tol)


def test_simulate_none_is_a_type_error_naming_it():
    with pytest.raises(TypeError, match=r"scenario must be a biarticular\.Scenario, got None"):
        simulate(None)
    with pytest.raises(TypeError, match=r"Scenario\.load\(path\)"):
        simulate("paper.toml")
