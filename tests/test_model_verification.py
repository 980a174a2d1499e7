"""``verify_model`` and ``biarticular verify --osim``: the numerical regressors of an imported
(non-planar) arm against Pinocchio's rnea, crba, Coriolis matrix and gravity, and H' = C + C^T
against central differences of crba; the same report from the .osim and from the files
``biarticular import`` wrote; the 3-coordinate arm with a tilted axis built in the tests.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from biarticular import import_osim
from biarticular.model_verification import verify_model

ARM26 = Path(__file__).parent / "data" / "arm26.osim"


def _run(*args) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "biarticular", *args], capture_output=True,
                          text=True, timeout=600)


def test_arm26_passes_and_the_imported_files_give_the_same_report(tmp_path):
    done = _run("import", str(ARM26), "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    toml = next(tmp_path.glob("*.toml"))
    reports = []
    for source in (ARM26, toml):
        done = _run("verify", "--osim", str(source), "--n", "60", "--json")
        assert done.returncode == 0, done.stdout + done.stderr
        reports.append(json.loads(done.stdout))
    a, b = reports
    assert a["ok"] and b["ok"]
    assert [c["name"] for c in a["checks"]] == [c["name"] for c in b["checks"]]
    for ca, cb in zip(a["checks"], b["checks"], strict=True):
        # the same model to round-off: round-off rows near 1e-14, the differenced row 1e-9
        assert abs(ca["error"] - cb["error"]) <= 1e-10, (ca, cb)
    assert a["checks"][0]["error"] < 1e-12  # rnea of arm26 (torques of O(1) N m)


def test_each_regressor_row_catches_its_regressor_being_wrong(monkeypatch):
    """A regressor off by a small term fails its row (and only its row): the rows compare
    with Pinocchio, not with themselves."""
    from biarticular import model_verification as mv

    arm, _ = import_osim(ARM26)
    good = verify_model(arm.model, n=10)
    assert good.ok
    real_base, real_reference = mv.nr.base_regressor_numeric, mv.nr.reference_regressor

    def base_without_gravity_column(model, base, q, v, a):  # a lost column
        Y = real_base(model, base, q, v, a).copy()
        Y[:, -1] = 0.0
        return Y

    def reference_polarized_by_two(model, base, q, v, v_r, a_r):  # (Y+ - Y-)/2, not /4
        zero = np.zeros(model.nv)
        extra = (real_reference(model, base, q, v, v_r, zero)
                 - real_reference(model, base, q, v, zero, zero))
        return real_reference(model, base, q, v, v_r, a_r) + extra

    monkeypatch.setattr(mv.nr, "base_regressor_numeric", base_without_gravity_column)
    bad = verify_model(arm.model, n=10)
    assert [c.holds for c in bad.checks] == [False, True, True, True], bad.table()
    monkeypatch.setattr(mv.nr, "base_regressor_numeric", real_base)
    monkeypatch.setattr(mv.nr, "reference_regressor", reference_polarized_by_two)
    bad = verify_model(arm.model, n=10)
    assert [c.holds for c in bad.checks] == [True, False, True, True], bad.table()


def test_three_coordinates_on_a_tilted_axis(tmp_path):
    pytest.importorskip("opensim")
    sys.path.insert(0, str(Path(__file__).parent))
    from osim_builders import nine_muscle_arm

    arm, _ = import_osim(nine_muscle_arm(tmp_path / "nine.osim"))
    assert arm.model.nq == 3
    report = verify_model(arm.model, n=40, seed=2, source="nine")
    assert report.ok, report.table()
    assert report.urdf == "nine" and report.n == 40


def test_bad_arguments_are_named(tmp_path):
    arm, _ = import_osim(ARM26)
    with pytest.raises(TypeError, match=r"pinocchio\.Model"):
        verify_model(arm)
    with pytest.raises(ValueError, match="n must be"):
        verify_model(arm.model, n=0)
    with pytest.raises(ValueError, match="seed must be"):
        verify_model(arm.model, seed=-1)
    done = _run("verify", "--osim", str(ARM26), "--urdf", "x.urdf")
    assert done.returncode == 2 and "not both" in done.stdout
    missing = tmp_path / "missing.osim"
    done = _run("verify", "--osim", str(missing))
    assert done.returncode == 1 and "missing.osim" in done.stderr + done.stdout
