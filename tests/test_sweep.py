"""Sweep files, their runs and their table: checks before any run, rows, resume.

Independent sources: each row's metrics against ``simulate(...).summary()``
of the same scenario built by hand in this process; the axis values against
numbers written out; the metric names against a real ``Result.summary()``.
"""

from __future__ import annotations

import itertools
import json
import math
import textwrap

import numpy as np
import pytest

import biarticular
from biarticular import ModelError, Scenario, Sweep, run_sweep, simulate
from biarticular.sweep import SUMMARY_KEYS, read_table
from biarticular.sweep.executor import Executor
from biarticular.sweep.table import TABLE, RunTable
from biarticular.sweep.worker import run_one

BASE = """
[base]
preset = "recommended"
control_rate = 1000.0
duration = 0.2
"""


def write(tmp_path, text: str, name: str = "sweep.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


class NoRuns(Executor):
    """An executor that fails the test if anything reaches it."""

    description = "nothing"

    def rows(self, tasks):
        raise AssertionError(f"{len(tasks)} runs started")

    def close(self):
        pass


# ----------------------------------------------------------------- the file
def test_summary_keys_are_the_results():
    result = simulate(Scenario(duration=0.05), progress=False)
    assert tuple(result.summary()) == SUMMARY_KEYS


def test_grid_and_zip_order(tmp_path):
    axes = """
    [[axis]]
    field = "Lambda"
    values = [10.0, 20.0]
    [[axis]]
    field = "K"
    linspace = [10.0, 30.0, 3]
    """
    grid = Sweep.load(write(tmp_path, BASE + axes))
    assert grid.combinations() == list(itertools.product([10.0, 20.0], [10.0, 20.0, 30.0]))
    runs = grid.runs()
    assert [r.index for r in runs] == list(range(6))
    # a scalar on a pair field is broadcast to both joints
    assert runs[5].scenario.Lambda == [20.0, 20.0] and runs[5].scenario.K == [30.0, 30.0]
    assert runs[5].scenario.control_rate == 1000.0 and runs[5].scenario.xi == 1e4  # the preset
    zipped = Sweep.load(write(tmp_path, 'mode = "zip"\n' + BASE + axes.replace(
        "values = [10.0, 20.0]", "values = [10.0, 20.0, 40.0]")))  # fmt: skip
    assert zipped.combinations() == [(10.0, 10.0), (20.0, 20.0), (40.0, 30.0)]


def test_spaced_and_random_values(tmp_path):
    sweep = Sweep.load(write(tmp_path, BASE + """
    [[axis]]
    field = "xi"
    logspace = [1.0, 100.0, 3]
    [[axis]]
    field = "forgetting"
    random = {low = 0.99, high = 1.0, n = 4, seed = 7}
    """))  # fmt: skip
    xi, forgetting = sweep.axes
    assert xi.values == (1.0, 10.0, 100.0)
    assert len(forgetting.values) == 4 and all(0.99 <= f < 1.0 for f in forgetting.values)
    assert forgetting.random and len(set(forgetting.values)) == 4
    again = Sweep.load(write(tmp_path, BASE + """
    [[axis]]
    field = "forgetting"
    random = {low = 0.99, high = 1.0, n = 4, seed = 7}
    """, "again.toml"))  # fmt: skip
    assert again.axes[0].values == forgetting.values  # the seed fixes the samples


BAD = [
    # (the sweep's axes, what the error must say)
    ('[[axis]]\nfield = "K"\nvalues = [10.0]\n[[axis]]\nfield = "Lambdaa"\nvalues = [1.0]',
     ["axis 2 (field 'Lambdaa')", "unknown Scenario field", "did you mean 'Lambda'"]),
    ('[[axis]]\nfield = "K"\nvalues = [10.0, -1.0]',
     ["axis 1 (field 'K')", "value -1.0", "Scenario.K"]),
    ('[[axis]]\nfield = "switching"\nvalues = ["sat", "tanh"]',
     ["axis 1 (field 'switching')", "'tanh'", "Scenario.switching"]),
    ('[[axis]]\nfield = "K"\nvalues = []', ["axis 1 (field 'K')", "empty"]),
    ('[[axis]]\nfield = "K"\nlinspace = [1.0, 2.0, 0]', ["axis 1 (field 'K')", "count"]),
    ('[[axis]]\nfield = "K"\nvalues = [1.0]\nlinspace = [1.0, 2.0, 2]',
     ["axis 1 (field 'K')", "exactly one way"]),
    # fields the base scenario's law or set-up does not have
    ('[[axis]]\nfield = "criterion"\nvalues = ["force2"]',
     ["axis 1 (field 'criterion')", "distribution = 'so'"]),
    ('[[axis]]\nfield = "K"\nvalues = [5.0]\n[[axis]]\nfield = "forgetting"\nvalues = [0.99]',
     ["axis 2 (field 'forgetting')", "adaptation = 'base'"]),
]  # fmt: skip


@pytest.mark.parametrize(("axes", "says"), BAD)
def test_bad_sweep_fails_before_any_run_naming_the_axis(tmp_path, axes, says):
    base = BASE
    if "forgetting" in axes:  # the paper's law has no forgetting factor
        base = '[base]\npreset = "paper"\nduration = 0.2\n'
    path = write(tmp_path, base + axes)
    with pytest.raises(ModelError) as info:
        Sweep.load(path)
    for text in says:
        assert text in str(info.value)
    assert str(path) in str(info.value)
    out = tmp_path / "out"
    with pytest.raises(ModelError):
        run_sweep(path, out, executor=NoRuns())
    assert not out.exists()  # nothing written, nothing run


def test_bad_file_level_keys(tmp_path):
    for text, says in [
        ('metrics = ["max_traking_error"]' + BASE + '[[axis]]\nfield = "K"\nvalues = [1.0]',
         "did you mean 'max_tracking_error'"),
        ('mode = "grid"' + BASE, "at least one [[axis]]"),
        ('mode = "star"' + BASE + '[[axis]]\nfield = "K"\nvalues = [1.0]', "mode"),
        ('mode = "zip"' + BASE + '[[axis]]\nfield = "K"\nvalues = [1.0]\n[[axis]]\n'
         'field = "Lambda"\nvalues = [1.0, 2.0]', "one length"),
        (BASE + 'Lambda = 10.0\n[[axis]]\nfield = "K"\nvalues = [1.0]\n[[axis]]\nfield = "K"\n'
         'values = [2.0]', "already swept by axis 1"),
        (BASE.replace("1000.0", "-1.0") + '[[axis]]\nfield = "K"\nvalues = [1.0]',
         "Scenario.control_rate"),
    ]:  # fmt: skip
        with pytest.raises(ModelError, match=r"sweep\.toml") as info:
            Sweep.load(write(tmp_path, text))
        assert says in str(info.value), str(info.value)


# ------------------------------------------------------------------ the rows
def test_row_metrics_are_the_runs_summary():
    import numba

    scenario = Scenario.recommended(control_rate=1000.0, duration=0.2, K=15.0)
    threads = numba.get_num_threads()
    row = run_one(3, scenario, SUMMARY_KEYS)
    assert numba.get_num_threads() == threads  # a run holds numba to one thread, then gives back
    expected = simulate(Scenario.recommended(control_rate=1000.0, duration=0.2, K=[15.0, 15.0]),
                        progress=False).summary()  # fmt: skip
    assert row["run"] == 3 and row["status"] == "ok" and row["message"] == ""
    assert row["wall_s"] > 0
    for key, value in expected.items():
        np.testing.assert_allclose(np.asarray(row["metrics"][key], dtype=float),
                                   np.asarray(value, dtype=float), rtol=0, atol=1e-12)  # fmt: skip


def test_a_failed_run_is_a_row_not_a_crash(tmp_path):
    # shorter than one control period: valid as a Scenario, refused by simulate
    sweep = Sweep.load(write(tmp_path, BASE + """
    [[axis]]
    field = "duration"
    values = [0.0001, 0.05]
    """))  # fmt: skip
    report = run_sweep(sweep, tmp_path / "out", workers=1, progress=False, figures=False)
    rows = read_table(tmp_path / "out" / TABLE)
    assert [r["status"] for r in rows] == ["error", "ok"]
    assert "at least one" in rows[0]["message"] or "period" in rows[0]["message"]
    assert rows[0]["max_tracking_error"] is None and rows[1]["max_tracking_error"] > 0
    assert report.statuses == {"error": 1, "ok": 1} and report.complete


def test_diverged_run_is_a_row(tmp_path):
    # sgn switching with K = 5000 N m at 200 Hz: the joint speed blows up within 0.05 s
    sweep = Sweep.load(write(tmp_path, """
    [base]
    switching = "sgn"
    distribution = "none"
    control_rate = 200.0
    duration = 0.5
    [[axis]]
    field = "K"
    values = [20.0, 5000.0]
    """))  # fmt: skip
    with pytest.raises(biarticular.SimulationDiverged) as info:
        simulate(sweep.runs()[1].scenario, progress=False)
    report = run_sweep(sweep, tmp_path / "out", workers=2, progress=False, figures=False)
    rows = read_table(tmp_path / "out" / TABLE)
    assert [r["status"] for r in rows] == ["ok", "diverged"]
    assert rows[1]["message"] == str(info.value)
    assert report.statuses == {"ok": 1, "diverged": 1}


# ------------------------------------------------------------------ the table
def test_unfinished_last_line_is_cut_off_and_the_run_redone(tmp_path):
    sweep = Sweep.load(write(tmp_path, BASE + '[[axis]]\nfield = "K"\nvalues = [10.0, 20.0]'))
    out = tmp_path / "out"
    table = RunTable.open(sweep, out)
    runs = sweep.runs()
    table.append(runs[0], {"run": 0, "status": "ok", "message": "", "wall_s": 0.5,
                           "metrics": dict.fromkeys(sweep.metrics, 1.5)})  # fmt: skip
    whole = (out / TABLE).read_bytes()
    with open(out / TABLE, "ab") as f:  # a crash in the middle of the second append
        f.write(b"1,20.0,0.00012")
    again = RunTable.open(sweep, out)
    assert set(again.done) == {0}
    assert (out / TABLE).read_bytes() == whole


def test_changed_sweep_is_refused_unless_forced(tmp_path):
    first = write(tmp_path, BASE + '[[axis]]\nfield = "K"\nvalues = [10.0, 20.0]')
    out = tmp_path / "out"
    report = run_sweep(first, out, workers=1, progress=False, figures=False)
    assert (report.ran, report.reused) == (2, 0)
    again = run_sweep(first, out, workers=1, progress=False, figures=False, executor=NoRuns())
    assert (again.ran, again.reused, again.complete) == (0, 2, True)
    changed = write(tmp_path, BASE + '[[axis]]\nfield = "K"\nvalues = [10.0, 30.0]')
    with pytest.raises(FileExistsError, match=r"different sweep.*--force"):
        run_sweep(changed, out, workers=1, progress=False, executor=NoRuns())
    forced = run_sweep(changed, out, workers=1, progress=False, figures=False, force=True)
    assert (forced.ran, forced.reused) == (2, 0)
    assert [r["K"] for r in read_table(out / TABLE)] == [10.0, 30.0]


def test_table_columns_and_figures(tmp_path):
    sweep = Sweep.load(write(tmp_path, 'metrics = ["max_tracking_error", "peak_torque"]\n'
                             + BASE + '[[axis]]\nfield = "K"\nvalues = [10.0, 20.0]'))  # fmt: skip
    report = run_sweep(sweep, tmp_path / "out", workers=1, progress=False)
    header = (tmp_path / "out" / TABLE).read_text().splitlines()[0]
    assert header == "run,K,max_tracking_error,peak_torque,status,message,wall_s"
    rows = read_table(tmp_path / "out" / TABLE)
    assert isinstance(rows[0]["peak_torque"], list) and len(rows[0]["peak_torque"]) == 2
    assert all(math.isfinite(r["wall_s"]) for r in rows)
    assert sorted(p.name for p in report.figures) == ["max_tracking_error.png", "peak_torque.png"]
    assert all(p.stat().st_size > 1000 for p in report.figures)


def test_parquet_beside_the_csv_when_pyarrow_is_installed(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    sweep = Sweep.load(write(tmp_path, 'metrics = ["max_tracking_error", "peak_torque"]\n'
                             + BASE + '[[axis]]\nfield = "K"\nvalues = [10.0, 20.0]'))  # fmt: skip
    run_sweep(sweep, tmp_path / "out", workers=1, progress=False, figures=False)
    table = pq.read_table(tmp_path / "out" / "runs.parquet").to_pydict()
    rows = read_table(tmp_path / "out" / TABLE)
    assert table["run"] == [0, 1] and table["status"] == ["ok", "ok"]
    assert table["max_tracking_error"] == [r["max_tracking_error"] for r in rows]
    assert [json.loads(t) for t in table["peak_torque"]] == [r["peak_torque"] for r in rows]


def test_random_axis_draws_a_histogram_and_zip_runs_side_by_side(tmp_path):
    sweep = Sweep.load(write(tmp_path, 'mode = "zip"\nmetrics = ["max_tracking_error"]\n'
                             + BASE.replace("0.2", "0.05") + """
    [[axis]]
    field = "K"
    random = {low = 10.0, high = 30.0, n = 3, seed = 1}
    """))  # fmt: skip
    report = run_sweep(sweep, tmp_path / "out", workers=2, progress=False)
    rows = read_table(tmp_path / "out" / TABLE)
    assert [r["K"] for r in rows] == list(sweep.axes[0].values)
    assert [p.name for p in report.figures] == ["max_tracking_error.png"]
    assert report.figures[0].stat().st_size > 1000
