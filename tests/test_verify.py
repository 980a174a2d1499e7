"""biarticular.verify and the `biarticular verify` command."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import biarticular
from biarticular.cli import main
from biarticular.verification import Check, VerificationReport


def test_report_on_the_paper_arm(arm):
    report = biarticular.verify(arm, n=500, seed=1)
    assert report.ok, report.table()
    for row in report.checks:
        if row.must_hold:
            assert row.error <= row.tolerance, row.name
    # the paper's C breaks skew symmetry, and by a large amount (N m s)
    paper = report["H' - 2C skew (paper C)"]
    assert not paper.must_hold and paper.error > 0.5
    assert paper.status == "fails (expected)"
    assert report["H' - 2C skew (christoffel)"].error < 1e-12
    assert report["H positive definite (-min eig)"].error < 0


def test_report_with_a_failing_row_is_not_ok():
    bad = VerificationReport(
        urdf="x",
        n=1,
        seed=0,
        gravity=0.0,
        checks=[Check("H", 1e-3, 1e-10), Check("doc", 1.0, 0.0, must_hold=False)],
    )
    assert not bad.ok
    assert [c.name for c in bad.failures()] == ["H"]
    assert "FAIL" in bad.table()
    with pytest.raises(KeyError, match="no check named 'G'"):
        bad["G"]


def test_verify_rejects_bad_arguments(arm):
    with pytest.raises(ValueError, match="n must be a positive"):
        biarticular.verify(arm, n=0)
    with pytest.raises(ValueError, match="n must be a positive whole number of states, got '5'"):
        biarticular.verify(arm, n="5")
    with pytest.raises(TypeError, match="verify needs an Arm"):
        biarticular.verify(arm.params)


def test_cli_table(capsys):
    assert main(["verify", "--n", "50"]) == 0
    out = capsys.readouterr().out
    assert out.count("PASS") >= 14
    assert "fails (expected)" in out
    assert "result: PASS" in out


def test_cli_json(capsys):
    assert main(["verify", "--n", "20", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] is True and report["n"] == 20
    assert {c["name"] for c in report["checks"]} >= {"H (eq. 2)", "Slotine-Li Y_r theta"}


def test_cli_on_the_pendulum_and_on_a_broken_urdf(tmp_path, capsys):
    path = biarticular.example_robot_urdf(
        "double_pendulum_description/urdf/double_pendulum_simple.urdf"
    )
    assert main(["verify", "--urdf", str(path), "--n", "30"]) == 0
    capsys.readouterr()
    bad = tmp_path / "broken.urdf"
    bad.write_text("<robot")
    assert main(["verify", "--urdf", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "broken.urdf: not valid XML" in err


def test_module_entry_point_runs_in_a_subprocess():
    done = subprocess.run(
        [sys.executable, "-m", "biarticular", "verify", "--n", "10"], capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert "result: PASS" in done.stdout
