"""`biarticular reproduce` and `biarticular simulate`: figures, tables, saved results."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.image import imread

import biarticular
from biarticular.cli import main
from biarticular.reproduce import PAPER_TRACKING_ERROR, paper_experiment, reproduce, run_as_printed

FIG4 = [
    "fig4a_shoulder_angle.png",
    "fig4b_elbow_angle.png",
    "fig4c_shoulder_error.png",
    "fig4d_elbow_error.png",
    "fig4e_torques.png",
    "fig4.png",
    "muscle_forces.png",
    "parameter_estimates.png",
]


@pytest.fixture(scope="module")
def short_reproduction(tmp_path_factory):
    # 1.3 s at 1 kHz: long enough to leave the first-second transient, short
    # enough for CI; the full 10 s / 10 kHz run is the README's main job.
    out = tmp_path_factory.mktemp("reproduce")
    return reproduce(out, duration=1.3, control_rate=1000.0, progress=False)


def test_reproduce_writes_every_figure_as_a_real_image(short_reproduction):
    rep = short_reproduction
    for dist in ("pinv", "qp"):
        for name in FIG4:
            path = rep.out / dist / name
            assert path in rep.figures
            img = imread(path)
            assert img.shape[0] > 200 and img.shape[1] > 300
            # a drawn figure, not a blank canvas: many distinct colours
            assert np.unique(img.reshape(-1, img.shape[-1])[:, :3], axis=0).shape[0] > 50
    assert imread(rep.out / "fig4_pinv_vs_qp.png").shape[1] > 600


def test_saved_results_and_summary_round_trip(short_reproduction):
    rep = short_reproduction
    summary = json.loads((rep.out / "summary.json").read_text())
    for dist, result in rep.results.items():
        loaded = biarticular.Result.load(rep.out / dist / "result.npz")
        np.testing.assert_array_equal(loaded.q, result.q)
        np.testing.assert_array_equal(loaded.forces, result.forces)
        assert loaded.scenario == result.scenario
        assert (
            summary["summaries"][dist]["infeasible_steps"] == result.summary()["infeasible_steps"]
        )
    assert (rep.out / "comparison.md").read_text().startswith("| quantity | paper |")


def test_the_two_distributions_differ_where_they_must(short_reproduction):
    pinv, qp = short_reproduction.results["pinv"], short_reproduction.results["qp"]
    # both produce the commanded torque exactly (no infeasible step) ...
    for r in (pinv, qp):
        np.testing.assert_allclose(r.tau, r.tau_cmd, atol=1e-6 * np.abs(r.tau_cmd).max())
        assert r.summary()["infeasible_steps"] == 0
    # ... but only the QP keeps every muscle pulling
    assert qp.forces.min() >= -1e-9
    assert pinv.forces.min() < -50.0
    # the table reports those numbers
    table = short_reproduction.table()
    assert f"{pinv.forces.min():.1f}" in table
    assert "diverged at t =" in table


def test_tracking_at_1khz_is_within_the_discrete_floor(short_reproduction):
    # docs/control.md: at 1 kHz the sampled loop's floor is 1e-4 .. 2.4e-4 rad (Lambda 50 .. 20);
    # 10 kHz reaches the paper's 6e-6 (checked with a 1.3 s run of Scenario.recommended() in
    # tests/test_closed_loop_claims.py)
    for r in short_reproduction.results.values():
        err = r.summary()["max_tracking_error"]
        assert PAPER_TRACKING_ERROR < err < 1e-3


def test_the_paper_law_as_printed_diverges_within_milliseconds():
    outcome = run_as_printed(duration=0.1)
    assert outcome.diverged
    assert 0.0 < outcome.time < 0.05
    assert "rad/s" in outcome.message


def test_paper_experiment_is_the_papers_trajectory():
    sc = paper_experiment("pinv")
    assert sc.distribution == "pinv" and sc.duration == 10.0
    assert sc.amplitude == [pytest.approx(np.pi / 2)] * 2 and sc.w == pytest.approx(2 * np.pi)
    assert sc.K == [20.0, 20.0]


def test_cli_reproduce(tmp_path, capsys):
    out = tmp_path / "results"
    assert (
        main(
            [
                "reproduce",
                "--out",
                str(out),
                "--duration",
                "0.2",
                "--control-rate",
                "500",
                "--no-progress",
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    assert "| quantity | paper | ours, pinv | ours, qp |" in printed
    assert (out / "qp" / "fig4e_torques.png").is_file()


def test_cli_simulate_saves_a_result_that_loads(tmp_path, capsys):
    scenario = biarticular.Scenario(duration=0.2, control_rate=500.0, distribution="qp")
    path = scenario.save(tmp_path / "short.toml")
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-progress"]) == 0
    assert "max_tracking_error" in capsys.readouterr().out
    result = biarticular.Result.load(tmp_path / "out" / "short.npz")
    assert result.scenario == scenario
    direct = biarticular.simulate(scenario, progress=False)
    np.testing.assert_array_equal(result.q, direct.q)  # deterministic, and what was saved


def test_cli_simulate_missing_file(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "nope.toml")]) == 1
    assert "nope.toml" in capsys.readouterr().err


def test_parallel_and_serial_runs_give_the_same_results():
    serial = reproduce(None, duration=0.3, control_rate=500.0, progress=False, workers=1)
    parallel = reproduce(None, duration=0.3, control_rate=500.0, progress=False, workers=2)
    for dist in ("pinv", "qp"):
        a, b = serial.results[dist], parallel.results[dist]
        for name in ("q", "v", "tau", "forces", "estimates"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert set(parallel.wall_time) == {"pinv", "qp"}


def _strict_json(text: str):
    def reject(constant):
        raise ValueError(f"non-standard JSON constant {constant}")

    return json.loads(text, parse_constant=reject)


def test_written_json_is_strict_json(short_reproduction, tmp_path, capsys):
    _strict_json((short_reproduction.out / "summary.json").read_text())
    # a 0.2 s run has no settled window: whatever the summary cannot compute
    # must come out as null, not NaN
    path = biarticular.Scenario(duration=0.2, control_rate=500.0).save(tmp_path / "s.toml")
    assert main(["simulate", str(path), "--out", str(tmp_path), "--no-progress"]) == 0
    capsys.readouterr()
    _strict_json((tmp_path / "s.json").read_text())
