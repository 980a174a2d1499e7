"""Sweeps on real workers: a process pool of 1 and 2, a real Dask LocalCluster, and a
real ``biarticular sweep`` process killed with a real signal, then resumed.

Independent sources: the tables of different executors against each other
and against ``simulate`` in this process; the resumed table against the
lines the killed process had written (a run that ran again would have a new
wall time).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from biarticular import Scenario, Sweep, run_sweep, simulate
from biarticular.sweep import read_table
from biarticular.sweep.table import TABLE

ROOT = Path(__file__).resolve().parents[1]

SWEEP_2X3 = """
metrics = ["max_tracking_error", "rms_tracking_error", "peak_torque", "parameter_error"]
[base]
preset = "recommended"
control_rate = 1000.0
duration = 0.2
[[axis]]
field = "Lambda"
values = [10.0, 20.0]
[[axis]]
field = "K"
values = [10.0, 20.0, 40.0]
"""


def _metrics(rows, sweep):
    return np.array([[np.max(r[m]) if isinstance(r[m], list) else r[m] for m in sweep.metrics]
                     for r in rows], dtype=float)  # fmt: skip


def test_same_table_on_one_two_workers_and_a_dask_local_cluster(tmp_path):
    pytest.importorskip("distributed")
    path = tmp_path / "sweep.toml"
    path.write_text(SWEEP_2X3)
    sweep = Sweep.load(path)
    tables = {}
    for name, options in [
        ("1 worker", {"workers": 1}),
        ("2 workers", {"workers": 2}),
        ("LocalCluster", {"workers": 2, "scheduler": "local"}),
    ]:
        out = tmp_path / name.replace(" ", "_")
        report = run_sweep(sweep, out, progress=False, figures=False, **options)
        assert (report.ran, report.statuses) == (6, {"ok": 6}), name
        rows = read_table(out / TABLE)
        assert [r["run"] for r in rows] == list(range(6)), name  # sorted once whole
        assert [(r["Lambda"], r["K"]) for r in rows] == sweep.combinations()
        tables[name] = _metrics(rows, sweep)
    for name, table in tables.items():
        np.testing.assert_allclose(table, tables["1 worker"], rtol=0, atol=1e-12, err_msg=name)
    # and the table is the runs' own summary, computed here without any sweep code
    last = simulate(Scenario.recommended(control_rate=1000.0, duration=0.2, Lambda=[20.0, 20.0],
                                         K=[40.0, 40.0]), progress=False).summary()  # fmt: skip
    expected = [np.max(last[m]) for m in sweep.metrics]
    np.testing.assert_allclose(tables["2 workers"][5], expected, rtol=0, atol=1e-12)


def _lines(path: Path) -> list[str]:
    return path.read_text().splitlines()[1:] if path.exists() else []


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT])
def test_killed_sweep_resumes_with_only_the_missing_runs(tmp_path, sig):
    # 3 s runs (about 0.15 s each on an idle core, with the summary): long enough
    # that the sweep is still running when the third row appears
    n = 10
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(f"""
        metrics = ["max_tracking_error"]
        [base]
        control_rate = 1000.0
        duration = 3.0
        [[axis]]
        field = "K"
        linspace = [10.0, 40.0, {n}]
        """))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "biarticular", "sweep", str(path), "--out", str(out),
               "--workers", "2", "--no-progress", "--no-figures"]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # its own process group: the signal reaches the sweep and its workers, as a
    # Ctrl-C on a terminal or a kill of the job would
    process = subprocess.Popen(command, cwd=ROOT, env=env, start_new_session=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    deadline = time.monotonic() + 300
    while len(_lines(out / TABLE)) < 3 and process.poll() is None:
        assert time.monotonic() < deadline, "no runs finished in 300 s"
        time.sleep(0.02)
    os.killpg(process.pid, sig)
    _, err = process.communicate(timeout=60)
    assert process.returncode == (-signal.SIGKILL if sig == signal.SIGKILL else 130), err
    kept = _lines(out / TABLE)
    assert 3 <= len(kept) < n, "the sweep finished before it was killed: make the runs longer"
    done = {int(line.split(",")[0]) for line in kept}

    again = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"{n - len(kept)} ran, {len(kept)} reused" in again.stdout
    final = _lines(out / TABLE)
    assert [int(line.split(",")[0]) for line in final] == list(range(n))  # whole, sorted
    # the kept rows are the killed process's, byte for byte (their wall times too):
    # nothing that had finished ran again; every other run ran exactly once
    assert set(kept) <= set(final)
    assert len(set(final) - set(kept)) == n - len(done)
