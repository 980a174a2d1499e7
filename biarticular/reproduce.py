"""The paper's bend-stretch experiment end to end, and its Fig. 4.

``reproduce()`` runs the experiment of §6 of the paper (docs/equations.md#bend-stretch-experiment:
q_d1 = q_d2 = (pi/4)(1 - cos 2 pi t), q(0) = q'(0) = 0, 10 s) twice, with the
paper's pseudo-inverse distribution (eq. 25-26) and with the non-negative QP,
and writes the panels of the paper's Fig. 4 ((a) shoulder angle, (b) elbow
angle, (c), (d) tracking errors, (e) joint torques) plus the muscle forces and
the parameter estimates. It also runs the paper's law *as printed*
(``Scenario.paper()``), which diverges in a sampled loop, and reports when.

The runs that reproduce the figure use ``paper_experiment()``: the paper's
trajectory, gains K and duration with the controller that works in discrete
time (``Scenario.recommended()``: base parameters, Slotine-Li regressor, RLS
composite term, boundary layer 1.5 x the discrete bound, 10 kHz). Why, with
numbers: docs/control.md and docs/reproduction.md.

Figures are drawn with matplotlib's object API on an Agg canvas (no pyplot, so
no global backend state is touched).
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._files import check_output, staged, write_text
from .errors import SimulationDiverged
from .result import json_safe
from .scenario import Scenario
from .simulation import Result, simulate

#: What the paper reports (§6.3, Fig. 4): tracking errors within about
#: +-6e-6 rad on both joints, joint torques from about -2 to 18 N m.
PAPER_TRACKING_ERROR = 6e-6
PAPER_TORQUE_RANGE = (-2.0, 18.0)
DISTRIBUTIONS = ("pinv", "qp")


def paper_experiment(distribution: str = "qp", **changes) -> Scenario:
    """The paper's experiment with the discrete-time controller that works.

    ``Scenario.recommended()`` (the paper's trajectory, K = 20, 10 s, 10 kHz,
    base-parameter law with RLS, boundary layer) with the given distribution
    (``"pinv"`` = eq. 25-26, ``"qp"``) and any further field changes.
    """
    return Scenario.recommended(distribution=distribution, **changes)


@dataclass
class AsPrinted:
    """Outcome of the paper's law as printed (``Scenario.paper()``).

    Attributes:
        diverged: True when the run stopped with ``SimulationDiverged``.
        time: simulated time of the divergence (s), or the duration.
        message: the diagnostic (which state, which value).
        summary: ``Result.summary()`` when it did not diverge.
    """

    diverged: bool
    time: float
    message: str
    summary: dict | None = None


@dataclass
class Reproduction:
    """Everything ``reproduce`` produced.

    Attributes:
        results: ``{"pinv": Result, "qp": Result}``.
        as_printed: the paper's law as printed.
        figures: paths of the PNG files written (empty without ``out``).
        out: the output directory, or None.
    """

    results: dict[str, Result]
    as_printed: AsPrinted
    figures: list[Path] = field(default_factory=list)
    out: Path | None = None
    wall_time: dict[str, float] = field(default_factory=dict)

    def rows(self) -> list[tuple[str, str, list[str]]]:
        """(quantity, paper, [ours per distribution]) rows of the comparison."""
        summaries = {k: r.summary() for k, r in self.results.items()}
        keys = list(self.results)

        def each(fmt) -> list[str]:
            return [fmt(summaries[k], self.results[k]) for k in keys]

        return [
            (
                "max abs tracking error, shoulder, t >= 1 s (rad)",
                f"~{PAPER_TRACKING_ERROR:.0e}",
                each(lambda s, r: f"{s['max_tracking_error_per_joint'][0]:.2e}"),
            ),
            (
                "max abs tracking error, elbow, t >= 1 s (rad)",
                f"~{PAPER_TRACKING_ERROR:.0e}",
                each(lambda s, r: f"{s['max_tracking_error_per_joint'][1]:.2e}"),
            ),
            (
                "rms tracking error, t >= 1 s (rad)",
                "not reported",
                each(lambda s, r: f"{s['rms_tracking_error']:.2e}"),
            ),
            (
                "shoulder torque range (N m)",
                "about -2 .. 18",
                each(lambda s, r: "{:.1f} .. {:.1f}".format(*s["torque_range"][0])),
            ),
            (
                "shoulder torque range, t >= 1 s (N m)",
                "about -2 .. 18",
                each(lambda s, r: "{:.1f} .. {:.1f}".format(*_settled_range(r, 0))),
            ),
            (
                "elbow torque range (N m)",
                "within -2 .. 18",
                each(lambda s, r: "{:.1f} .. {:.1f}".format(*s["torque_range"][1])),
            ),
            (
                "smallest muscle force (N)",
                "not reported",
                each(lambda s, r: f"{s['min_force']:.1f}"),
            ),
            (
                "largest muscle force (N)",
                "not reported",
                each(lambda s, r: f"{float(r.forces.max()):.1f}"),
            ),
            (
                "share of (step, muscle) forces < 0",
                "not reported",
                each(lambda s, r: f"{100 * s['negative_force_share']:.1f} %"),
            ),
            (
                "steps where some muscle pushes",
                "not reported",
                each(
                    lambda s, r: f"{100 * float(np.mean(np.any(r.forces < -1e-9, axis=1))):.1f} %"
                ),
            ),
            (
                "infeasible torque steps",
                "not reported",
                each(lambda s, r: str(s["infeasible_steps"])),
            ),
            (
                "parameter error at the end (relative)",
                "not reported",
                each(lambda s, r: f"{s['parameter_error']:.1e}"),
            ),
        ]

    def table(self) -> str:
        """The paper's numbers beside ours, as a Markdown table."""
        keys = list(self.results)
        head = ["quantity", "paper", *(f"ours, {k}" for k in keys)]
        lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for name, paper, ours in self.rows():
            lines.append("| " + " | ".join([name, paper, *ours]) + " |")
        sc = next(iter(self.results.values())).scenario
        lines.append("")
        lines.append(
            f"ours: {sc.duration:g} s at {sc.control_rate:g} Hz, adaptation {sc.adaptation!r}, "
            f"switching {sc.switching!r}, Lambda {sc.Lambda}, K {sc.K}"
        )
        if self.wall_time:
            lines.append(
                "wall time: " + ", ".join(f"{k} {v:.1f} s" for k, v in self.wall_time.items())
            )
        ap = self.as_printed
        if ap.diverged:
            lines.append(
                f"the paper's law as printed (sgn, eq. 18, Gamma^-1 = 0.0015, Xi = 0.001): "
                f"diverged at t = {ap.time:.4f} s: {ap.message}"
            )
        else:
            lines.append(
                "the paper's law as printed: did not diverge; max tracking error "
                f"{ap.summary['max_tracking_error']:.2e} rad"
            )
        return "\n".join(lines)

    def as_dict(self) -> dict:
        return {
            "summaries": {k: r.summary() for k, r in self.results.items()},
            "as_printed": {
                "diverged": self.as_printed.diverged,
                "time": self.as_printed.time,
                "message": self.as_printed.message,
                "summary": self.as_printed.summary,
            },
            "paper": {
                "tracking_error": PAPER_TRACKING_ERROR,
                "torque_range": list(PAPER_TORQUE_RANGE),
            },
            "figures": [str(p) for p in self.figures],
            "wall_time": self.wall_time,
        }


def run_as_printed(duration: float = 10.0, control_rate: float = 1000.0) -> AsPrinted:
    """Run ``Scenario.paper()`` and report whether (and when) it diverges."""
    scenario = Scenario.paper(duration=duration, control_rate=control_rate)
    try:
        result = simulate(scenario, progress=False)
    except SimulationDiverged as exc:
        return AsPrinted(diverged=True, time=exc.time, message=str(exc))
    return AsPrinted(diverged=False, time=duration, message="completed", summary=result.summary())


def reproduce(
    out: str | Path | None = "results",
    *,
    duration: float = 10.0,
    control_rate: float = 10_000.0,
    progress: bool = True,
    workers: int | None = None,
    overwrite: bool = False,
) -> Reproduction:
    """Run the paper's experiment with pinv and QP distribution and draw Fig. 4.

    Args:
        out: directory for the figures, the results (``{pinv,qp}/result.npz``),
            ``comparison.md`` and ``summary.json``; None writes nothing. Every
            file is checked before the runs start and written atomically.
        duration: simulated time (s); the paper's is 10.
        control_rate: control frequency (Hz); 10 kHz reaches the paper's
            accuracy, 1 kHz is ~50 times less accurate (docs/control.md).
        progress: progress bars (only on a terminal; only when the runs are
            not spread over processes).
        workers: processes for the two runs; None = one per core, at most 2.
            The runs are independent and deterministic, so the results do not
            depend on it (tested).
        overwrite: replace files already in ``out``; False (the default)
            raises ``FileExistsError`` naming the first, before any run.

    Returns:
        a ``Reproduction`` with both results, the as-printed outcome, the figures.

    Raises:
        FileExistsError: an output file exists and ``overwrite`` is False.
        OSError: ``out`` cannot be written (checked before the runs).
    """
    if out is not None:
        for path in output_files(out):
            check_output(path, overwrite=overwrite)
    scenarios = {
        d: paper_experiment(d, duration=duration, control_rate=control_rate) for d in DISTRIBUTIONS
    }
    results, wall = _run_all(scenarios, workers=workers, progress=progress)
    rep = Reproduction(
        results=results,
        as_printed=run_as_printed(duration=min(duration, 1.0)),
        wall_time=wall,
    )
    if out is not None:
        out = Path(out)
        rep.out = out
        for name, result in results.items():
            run_dir = out / name
            result.save(run_dir / "result.npz", overwrite=overwrite)
            rep.figures += plot_fig4(result, run_dir)
            rep.figures.append(plot_muscle_forces(result, run_dir / "muscle_forces.png"))
            rep.figures.append(plot_estimates(result, run_dir / "parameter_estimates.png"))
        rep.figures.append(plot_comparison(results, out / "fig4_pinv_vs_qp.png"))
        write_text(out / "comparison.md", rep.table() + "\n", overwrite=overwrite)
        summary = json.dumps(json_safe(rep.as_dict()), indent=2, allow_nan=False, default=str)
        write_text(out / "summary.json", summary, overwrite=overwrite)
    return rep


#: The figures ``reproduce`` draws in each run's directory.
RUN_FIGURES = (
    "fig4a_shoulder_angle.png",
    "fig4b_elbow_angle.png",
    "fig4c_shoulder_error.png",
    "fig4d_elbow_error.png",
    "fig4e_torques.png",
    "fig4.png",
    "muscle_forces.png",
    "parameter_estimates.png",
)


def output_files(out) -> list[Path]:
    """Every file ``reproduce(out)`` writes."""
    out = Path(out)
    files = [out / d / name for d in DISTRIBUTIONS for name in ("result.npz", *RUN_FIGURES)]
    return [*files, out / "fig4_pinv_vs_qp.png", out / "comparison.md", out / "summary.json"]


def _timed_run(scenario: Scenario, progress: bool) -> tuple[Result, float]:
    start = time.perf_counter()
    result = simulate(scenario, progress=progress)
    return result, time.perf_counter() - start


def _run_all(
    scenarios: dict[str, Scenario], *, workers: int | None, progress: bool
) -> tuple[dict[str, Result], dict[str, float]]:
    """Simulate each scenario, in parallel processes when there are cores for it."""
    if workers is None:
        workers = min(len(scenarios), os.cpu_count() or 1)
    if workers <= 1:
        timed = {k: _timed_run(sc, progress) for k, sc in scenarios.items()}
    else:
        # spawn, not fork: a forked child would inherit Pinocchio's and OSQP's
        # state, and fork is deprecated in threaded processes
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {k: pool.submit(_timed_run, sc, False) for k, sc in scenarios.items()}
            timed = {k: f.result() for k, f in futures.items()}
    return {k: r for k, (r, _) in timed.items()}, {k: w for k, (_, w) in timed.items()}


#: The old name of ``result.json_safe``.
_json_safe = json_safe


def _settled_range(r: Result, joint: int, settle: float = 1.0) -> tuple[float, float]:
    """(min, max) applied torque of one joint after the adaptation transient (N m)."""
    tau = r.tau[r.t >= settle, joint]
    if tau.size == 0:
        return (math.nan, math.nan)
    return (float(tau.min()), float(tau.max()))


# ------------------------------------------------------------------ figures
def _figure(rows: int = 1, cols: int = 1, size=(6.4, 3.6)):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    return fig, axes


def _save(fig, path: Path) -> Path:
    """Draw ``fig`` into the PNG ``path`` atomically (a reader never sees half of one)."""
    with staged(path) as (tmp,):
        fig.savefig(tmp, format="png")
    return path


def _angle_panel(ax, r: Result, j: int, name: str) -> None:
    ax.plot(r.t, r.q_des[:, j], color="0.6", lw=3, label="desired")
    ax.plot(r.t, r.q[:, j], color="C0", lw=1, label="actual")
    ax.set(xlabel="time (s)", ylabel=f"{name} angle (rad)")
    ax.legend(loc="upper right", fontsize=8)


def _error_panel(ax, r: Result, j: int, name: str) -> None:
    err = r.tracking_error[:, j]
    after = r.t >= 1.0
    peak = float(np.abs(err[after]).max()) if np.any(after) else float(np.abs(err).max())
    lim = 1.3 * max(peak, PAPER_TRACKING_ERROR)
    ax.axhspan(-PAPER_TRACKING_ERROR, PAPER_TRACKING_ERROR, color="0.9", label="paper: +-6e-6 rad")
    ax.plot(r.t, err, color="C3", lw=0.8, label="ours")
    ax.set_ylim(-lim, lim)
    clipped = float(np.abs(err).max())
    ax.set(xlabel="time (s)", ylabel=f"{name} error (rad)")
    if clipped > lim:
        ax.set_title(f"first-second transient clipped (peak {clipped:.1e} rad)", fontsize=8)
    ax.legend(loc="upper right", fontsize=8)


def _torque_panel(ax, r: Result) -> None:
    ax.axhspan(*PAPER_TORQUE_RANGE, color="0.93", label="paper: about -2 .. 18 N m")
    ax.plot(r.t, r.tau[:, 0], lw=1, label="shoulder")
    ax.plot(r.t, r.tau[:, 1], lw=1, label="elbow")
    ax.set(xlabel="time (s)", ylabel="joint torque (N m)")
    ax.legend(loc="upper right", fontsize=8)


def plot_fig4(result: Result, directory: Path) -> list[Path]:
    """Write Fig. 4 (a)-(e) as separate PNGs and a five-panel ``fig4.png``."""
    directory = Path(directory)
    panels = [
        ("fig4a_shoulder_angle.png", lambda ax: _angle_panel(ax, result, 0, "shoulder")),
        ("fig4b_elbow_angle.png", lambda ax: _angle_panel(ax, result, 1, "elbow")),
        ("fig4c_shoulder_error.png", lambda ax: _error_panel(ax, result, 0, "shoulder")),
        ("fig4d_elbow_error.png", lambda ax: _error_panel(ax, result, 1, "elbow")),
        ("fig4e_torques.png", lambda ax: _torque_panel(ax, result)),
    ]
    paths = []
    for name, draw in panels:
        fig, axes = _figure()
        draw(axes[0, 0])
        paths.append(_save(fig, directory / name))
    fig, axes = _figure(3, 2, size=(11, 9))
    for ax, (name, draw) in zip(axes.flat, panels, strict=False):
        draw(ax)
        ax.set_title(f"({name[4]})", loc="left")
    axes[2, 1].set_visible(False)
    sc = result.scenario
    fig.suptitle(f"Fig. 4 reproduced: {sc.distribution} distribution, {sc.control_rate:g} Hz")
    paths.append(_save(fig, directory / "fig4.png"))
    return paths


def plot_muscle_forces(result: Result, path: Path) -> Path:
    """The six muscle forces against time (N); the paper never shows them."""
    fig, axes = _figure(size=(7.5, 4))
    ax = axes[0, 0]
    for i, name in enumerate(result.muscle_names):
        ax.plot(result.t, result.forces[:, i], lw=1, label=name)
    ax.axhline(0.0, color="k", lw=0.6)
    share = 100 * float(np.mean(result.forces < -1e-9))
    ax.set(
        xlabel="time (s)",
        ylabel="muscle force (N)",
        title=f"{result.scenario.distribution}: {share:.0f} % of the forces push (< 0)",
    )
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_estimates(result: Result, path: Path) -> Path:
    """Each estimate divided by its true value against time."""
    fig, axes = _figure(size=(7.5, 4))
    ax = axes[0, 0]
    true = np.where(np.abs(result.true_values) > 1e-12, result.true_values, math.nan)
    for i, label in enumerate(result.labels):
        ax.plot(result.t, result.estimates[:, i] / true[:, i], lw=1, label=label)
    ax.axhline(1.0, color="k", lw=0.6)
    ax.set(
        xlabel="time (s)",
        ylabel="estimate / true value",
        title=f"adaptation {result.scenario.adaptation!r}",
    )
    ax.legend(fontsize=7, ncol=2)
    return _save(fig, path)


def plot_comparison(results: dict[str, Result], path: Path) -> Path:
    """Tracking errors and muscle forces of the pinv and QP runs side by side."""
    fig, axes = _figure(2, len(results), size=(11, 6.5))
    for col, (name, r) in enumerate(results.items()):
        ax = axes[0, col]
        for j, joint in enumerate(("shoulder", "elbow")):
            ax.semilogy(r.t, np.abs(r.tracking_error[:, j]) + 1e-16, lw=0.8, label=joint)
        ax.axhline(PAPER_TRACKING_ERROR, color="k", ls="--", lw=0.8, label="paper 6e-6 rad")
        ax.set(title=f"{name}: |tracking error|", xlabel="time (s)", ylabel="rad")
        ax.legend(fontsize=7)
        ax = axes[1, col]
        for i, m in enumerate(r.muscle_names):
            ax.plot(r.t, r.forces[:, i], lw=0.8, label=m)
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set(title=f"{name}: muscle forces", xlabel="time (s)", ylabel="N")
        ax.legend(fontsize=6, ncol=2)
    return _save(fig, path)


def __getattr__(name: str):
    # Compatibility aliases: the handlers of `biarticular reproduce` and
    # `biarticular simulate` moved to the CLI package, which sits above this
    # module in the layering, so they are imported on first access instead of
    # at module level.
    if name == "cli_reproduce":
        from .cli.reproduce import cli_reproduce

        return cli_reproduce
    if name == "cli_simulate":
        from .cli.simulate import cli_simulate

        return cli_simulate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
