"""The experiments of docs/experiments.md: payload, muscle failure, measurement noise,
identification without acceleration.

    python -m benchmarks.experiments            # full runs, about 5 minutes
    python -m benchmarks.experiments --quick    # shorter runs, same comparisons

Each experiment loads its shipped scenario (``benchmarks/scenarios/*.toml``),
runs it and the comparison runs that make its point, prints a table and writes
a figure (``docs/figures/experiment_{payload,failure,noise,identification}.png``):

(a) payload.toml: 1 kg at the hand from t = 5 s, base law with bounded
    forgetting. Compared with the same law without forgetting, with fixed
    estimates (``"none"``, theta known before the pick-up), and with a
    controller that knows the loaded arm from the start (the floor).
(b) muscle_failure.toml: the biarticular flexor fails at t = 3 s, QP
    distribution (told about the failure). Compared with the pseudo-inverse
    (not told: the failed muscle's share of the torque is lost) and with both
    distributions without a failure.
(c) noise.toml: Gaussian noise on q, q' with sigma_v = 10 sigma_q; a sweep of
    sigma_q in {0, 1e-5, 1e-4, 1e-3} rad with the measured acceleration
    ``"exact"`` (from the plant) and ``"difference"`` (of measured velocities),
    and with no acceleration at all: the filtered prediction error
    (``"filtered"``: the recommended identifier, ``FILTERED``); the shipped
    level also on the multi-sine.
(d) identification: ``Scenario.recommended()`` (10 kHz, filtered) on the
    bend-stretch and the multi-sine, noise-free and with noise.toml's noise,
    and a 1 kg payload at 5 s absorbed without a forgetting factor
    (``restart_on_change``), against the same without the restart and the
    known-loaded-arm floor.

Tracking errors are max |q - q_d| over both joints in a time window (rad);
parameter errors are max_i |theta^_i - theta_i| / |theta_i| against the true
(loaded) arm's values, which ``simulate`` computes from the closed form of the
payload (tested against Pinocchio in tests/test_simulation.py). The thresholds
each experiment claims are in docs/experiments.md and asserted by
tests/test_experiments.py on the shipped files.
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from biarticular import Result, Scenario, dynamics, simulate
from biarticular.simulation import params_with_payload

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = Path(__file__).resolve().parent / "scenarios"
FIGURES = ROOT / "docs" / "figures"

#: Noise levels of the sweep (rad); velocity noise is VELOCITY_RATIO x this (rad/s).
NOISE_LEVELS = (0.0, 1e-5, 1e-4, 1e-3)
VELOCITY_RATIO = 10.0
#: Tracking error below which the payload run counts as recovered (rad).
RECOVERED = 1e-3
#: Relative parameter error below which theta counts as re-identified.
IDENTIFIED = 0.01
#: The recommended identifier (``Scenario.recommended()``'s prediction error) at
#: any rate: filtered regressor and torque, xi = 1e4, restart on a change.
FILTERED = {"prediction": "filtered", "xi": 1e4, "restart_on_change": True}
#: The acceleration modes of the noise sweep: (label, scenario changes).
MODES = (
    ("exact", {"measured_acceleration": "exact"}),
    ("difference", {"measured_acceleration": "difference"}),
    ("filtered", FILTERED),
)


@dataclass
class Run:
    """One simulated run of an experiment."""

    label: str
    result: Result
    seconds: float


def run(label: str, scenario: Scenario) -> Run:
    """Simulate ``scenario`` and time it (wall-clock s)."""
    t0 = time.perf_counter()
    result = simulate(scenario, progress=False)
    return Run(label, result, time.perf_counter() - t0)


# ------------------------------------------------------------------ metrics
def window_max(result: Result, start: float, stop: float = math.inf) -> float:
    """max |q - q_d| over both joints for start <= t < stop (rad)."""
    inside = (result.t >= start - 1e-12) & (result.t < stop - 1e-12)
    return float(np.abs(result.tracking_error[inside]).max())


def parameter_error(result: Result) -> np.ndarray:
    """(N,) max_i |estimate_i - true_i| / |true_i| along the run."""
    return np.max(np.abs(result.estimates / result.true_values - 1.0), axis=1)


def settle_time(values: np.ndarray, t: np.ndarray, since: float, level: float) -> float:
    """Time after ``since`` (s) from which ``values`` stay below ``level``.

    0 if they never exceed it after ``since``; inf if they end above it.
    """
    after = t >= since - 1e-12
    above = np.flatnonzero(after & (values >= level))
    if above.size == 0:
        return 0.0
    if above[-1] == len(t) - 1:
        return math.inf
    return float(t[above[-1] + 1] - since)


def tracking_norm(result: Result) -> np.ndarray:
    """(N,) max over the two joints of |q - q_d| (rad)."""
    return np.abs(result.tracking_error).max(axis=1)


def _fmt(x: float) -> str:
    if isinstance(x, str):
        return x
    if math.isinf(x):
        return "never"
    if x == 0.0:
        return "0"
    return f"{x:.2e}" if abs(x) < 1e-2 or abs(x) >= 1e3 else f"{x:.3g}"


def print_table(title: str, header: list[str], rows: list[list]) -> None:
    """A plain-text table (numbers formatted with 3 significant digits)."""
    cells = [header] + [[_fmt(c) if not isinstance(c, str) else c for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    print(f"\n{title}")
    for j, r in enumerate(cells):
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                        enumerate(zip(r, widths, strict=True))))
        if j == 0:
            print("  ".join("-" * w for w in widths))


# ------------------------------------------------------------- experiments
def payload_experiment(quick: bool, out: Path) -> list[Run]:
    """(a) 1 kg at the hand at t = 5 s: re-identification and recovery."""
    sc = Scenario.load(SCENARIOS / "payload.toml")
    if quick:
        sc = sc.replace(duration=8.0)
    t_event, mass = sc.payload[0]
    p = sc.load_arm().params
    theta_loaded = dynamics.base_parameters(params_with_payload(p, mass, p.d2))
    runs = [
        run("base, forgetting 0.995 (payload.toml)", sc),
        run("base, no forgetting", sc.replace(forgetting=1.0)),
        run("none, theta known before pick-up", sc.replace(adaptation="none",
                                                           initial_estimates=1.0)),
        run("none, loaded arm known from t = 0", sc.replace(
            adaptation="none", initial_estimates=theta_loaded.tolist(),
            payload=[(0.0, mass)])),
        run("filtered, restart on change, no forgetting", sc.replace(forgetting=1.0, **FILTERED)),
    ]
    T = sc.duration
    rows = []
    for r in runs:
        res = r.result
        perr = parameter_error(res)
        rows.append([
            r.label,
            window_max(res, 1.0, t_event),
            window_max(res, t_event, t_event + 1.0),
            window_max(res, T - 1.0),
            settle_time(tracking_norm(res), res.t, t_event, RECOVERED),
            float(perr[-1]),
            settle_time(perr, res.t, t_event, IDENTIFIED),
            int(res.infeasible.sum()),
            float(res.forces.max()),
            r.seconds,
        ])
    print_table(
        f"(a) payload: {mass:g} kg at the hand at t = {t_event:g} s "
        f"(QP, {sc.control_rate:g} Hz, {T:g} s)",
        ["run", "max|e| 1-5 s", "5-6 s", "last s", f"t to <{RECOVERED:g}", "theta err end",
         f"t to <{IDENTIFIED:.0%}", "infeas.", "max F (N)", "wall s"],
        rows,
    )
    _plot_payload(runs[:4], t_event, out / "experiment_payload.png")
    return runs


def failure_experiment(quick: bool, out: Path) -> list[Run]:
    """(b) the biarticular flexor fails at t = 3 s: QP vs pseudo-inverse."""
    sc = Scenario.load(SCENARIOS / "muscle_failure.toml")
    if quick:
        sc = sc.replace(duration=5.0)
    (name, t_fail), = sc.muscle_failures.items()
    runs = [
        run("QP, failure (muscle_failure.toml)", sc),
        run("pinv, failure", sc.replace(distribution="pinv")),
        run("QP, no failure", sc.replace(muscle_failures={})),
        run("pinv, no failure", sc.replace(distribution="pinv", muscle_failures={})),
    ]
    muscles = sc.load_muscles(sc.load_arm())
    f_max = np.asarray(muscles.f_max, dtype=float)
    rows = []
    for r in runs:
        res = r.result
        after = res.t >= t_fail - 1e-12
        i = res.muscle_names.index(name)
        rows.append([
            r.label,
            window_max(res, 1.0, t_fail),
            window_max(res, t_fail, t_fail + 1.0),
            window_max(res, sc.duration - 1.0),
            float(np.abs(res.forces[after, i]).max()),
            float(np.abs(res.tau - res.tau_cmd)[after].max()),
            float(res.forces.min()),
            float((res.forces[after] / f_max).max()),
            int(res.infeasible.sum()),
            r.seconds,
        ])
    print_table(
        f"(b) muscle failure: {name} at t = {t_fail:g} s ({sc.control_rate:g} Hz, "
        f"{sc.duration:g} s)",
        ["run", "max|e| 1-3 s", "3-4 s", "last s", f"|F {name}| after",
         "max|tau-tau_cmd| after", "min F (N)", "max F/Fmax after", "infeas.", "wall s"],
        rows,
    )
    _plot_failure(runs, name, t_fail, out / "experiment_failure.png")
    return runs


def noise_experiment(quick: bool, out: Path) -> dict[tuple[str, float], Run]:
    """(c) Gaussian noise on q, q': a sweep, exact vs finite-difference acceleration
    vs none (the filtered prediction error); the shipped level on the multi-sine."""
    sc = Scenario.load(SCENARIOS / "noise.toml")
    if quick:
        sc = sc.replace(duration=4.0)
    runs: dict[tuple[str, float], Run] = {}
    for mode, changes in MODES:
        for level in NOISE_LEVELS:
            shipped = (mode == sc.measured_acceleration and level == sc.noise["q"]
                       and VELOCITY_RATIO * level == sc.noise["v"])
            label = f"{mode}, sigma_q = {level:g}" + (" (noise.toml)" if shipped else "")
            runs[mode, level] = run(label, sc.replace(
                noise={"q": level, "v": VELOCITY_RATIO * level}, **changes))
    rows = []
    for (mode, level), r in runs.items():
        s = r.result.summary()
        eiv = (np.abs(errors_in_variables_bias(r.result.scenario, r.result)).max()
               if mode == "difference" else "-")
        rows.append([
            r.label, level, VELOCITY_RATIO * level, s["max_tracking_error"],
            s["rms_tracking_error"], max(s["parameter_error_per_estimate"]), eiv,
            s["infeasible_steps"], r.seconds,
        ])
    print_table(
        f"(c) measurement noise, sigma_v = {VELOCITY_RATIO:g} sigma_q "
        f"(QP, {sc.control_rate:g} Hz, {sc.duration:g} s, errors after 1 s)",
        ["run", "sigma_q rad", "sigma_v rad/s", "max|e|", "rms|e|", "theta err end",
         "EIV predicted", "infeas.", "wall s"],
        rows,
    )
    level = sc.noise["q"]
    res = runs["difference", level].result
    measured = res.estimates[-1] / res.true_values[-1] - 1.0
    predicted = errors_in_variables_bias(sc, res)
    filtered = runs["filtered", level].result
    print_table(
        f"(c) parameter bias at sigma_q = {level:g}: difference acceleration measured vs "
        "the errors-in-variables prediction (G + N)^-1 G theta, and the filtered law",
        ["", *res.labels],
        [["difference, measured", *measured], ["difference, predicted", *predicted],
         ["filtered", *(filtered.estimates[-1] / filtered.true_values[-1] - 1.0)]],
    )
    multi = {mode: run(f"{mode}, multisine", sc.replace(trajectory="multisine", **changes))
             for mode, changes in MODES}
    rows = []
    for r in multi.values():
        s = r.result.summary()
        rows.append([r.label, s["max_tracking_error"], s["rms_tracking_error"],
                     max(s["parameter_error_per_estimate"]), s["information_condition"],
                     s["infeasible_steps"], r.seconds])
    print_table(
        f"(c) the shipped noise on the multi-sine ({sc.duration:g} s, errors after 1 s)",
        ["run", "max|e|", "rms|e|", "theta err end", "condition", "infeas.", "wall s"], rows,
    )
    _plot_noise(runs, out / "experiment_noise.png")
    return runs


def identification_experiment(quick: bool, out: Path) -> dict[str, Run]:
    """(d) ``Scenario.recommended()`` (10 kHz, no acceleration measured): accuracy and
    identifiability on both motions, with and without noise, and a 1 kg payload
    absorbed by the restart on a detected change (no forgetting factor)."""
    T = 4.0 if quick else 10.0
    noise = Scenario.load(SCENARIOS / "noise.toml").noise
    rec = Scenario.recommended(duration=T)
    runs = {
        "bend-stretch": run("recommended, bend-stretch", rec),
        "multisine": run("recommended, multisine", rec.replace(trajectory="multisine")),
        "bend-stretch, noise": run("recommended, bend-stretch, noise.toml's noise",
                                   rec.replace(noise=noise)),
        "multisine, noise": run("recommended, multisine, noise.toml's noise",
                                rec.replace(noise=noise, trajectory="multisine")),
    }
    rows = []
    for r in runs.values():
        s = r.result.summary()
        perr = parameter_error(r.result)
        rows.append([r.label, s["max_tracking_error"], s["rms_tracking_error"],
                     max(s["parameter_error_per_estimate"]),
                     settle_time(perr, r.result.t, 0.0, 1e-3), s["information_condition"],
                     s["weakest_eigenvalue"], s["infeasible_steps"], r.seconds])
    print_table(
        f"(d) Scenario.recommended() (filtered, {rec.control_rate:g} Hz, {T:g} s, "
        "errors after 1 s)",
        ["run", "max|e|", "rms|e|", "theta err end", "t to theta < 1e-3", "condition",
         "weakest eig.", "infeas.", "wall s"],
        rows,
    )

    t_event, mass = 5.0, 1.0
    pay = rec.replace(payload=[(t_event, mass)], duration=8.0 if quick else 10.0)
    p = pay.load_arm().params
    theta_loaded = dynamics.base_parameters(params_with_payload(p, mass, p.d2))
    runs["payload"] = run("recommended, restart on change (the default)", pay)
    runs["payload, no restart"] = run("recommended without the restart",
                                      pay.replace(restart_on_change=False))
    runs["floor"] = run("none, loaded arm known from t = 0", pay.replace(
        adaptation="none", initial_estimates=theta_loaded.tolist(), payload=[(0.0, mass)],
        prediction="acceleration"))
    floor = window_max(runs["floor"].result, 1.0)
    rows = []
    for key in ("payload", "payload, no restart", "floor"):
        res = runs[key].result
        perr = parameter_error(res)
        rows.append([runs[key].label, window_max(res, 1.0, t_event),
                     window_max(res, t_event, t_event + 1.0),
                     window_max(res, t_event + 2.0) / floor,
                     settle_time(tracking_norm(res), res.t, t_event, 1.2 * floor),
                     float(perr[-1]), settle_time(perr, res.t, t_event, IDENTIFIED),
                     runs[key].seconds])
    print_table(
        f"(d) {mass:g} kg at the hand at t = {t_event:g} s, Scenario.recommended() "
        f"({pay.control_rate:g} Hz, forgetting {pay.forgetting:g}; floor {floor:.3g} rad)",
        ["run", "max|e| 1-5 s", "5-6 s", "after 7 s / floor", "t to < 1.2 floor",
         "theta err end", f"t to <{IDENTIFIED:.0%}", "wall s"],
        rows,
    )
    _plot_identification(runs, t_event, floor, out / "experiment_identification.png")
    return runs


def errors_in_variables_bias(sc: Scenario, result: Result) -> np.ndarray:
    """Relative bias of least-squares theta when the acceleration is noisy.

    Y(q, q', a + e) theta = tau with e white of variance 2 sigma_v^2 / dt^2 per
    joint (a finite difference of two noisy velocities): E[theta^] ~
    (G + N)^-1 G theta, G = sum_k Y_k^T Y_k over the noise-free samples,
    N = sigma_a^2 sum_k sum_j Y_aj,k^T Y_aj,k with Y_aj the regressor's
    acceleration part for a unit acceleration of joint j. Returns (5,).
    """
    p = sc.load_arm().params
    theta = dynamics.base_parameters(p)
    dt = 1.0 / sc.control_rate
    q, v = 0.5 * (result.q[1:] + result.q[:-1]), 0.5 * (result.v[1:] + result.v[:-1])
    Y = dynamics.base_regressor(p, q, v, np.diff(result.v, axis=0) / dt)
    G = np.einsum("nij,nik->jk", Y, Y)
    zero = np.zeros_like(q)
    Y0 = dynamics.base_regressor(p, q, zero, zero)
    N = np.zeros((5, 5))
    for j in range(2):
        Yj = dynamics.base_regressor(p, q, zero, np.eye(2)[j] + zero) - Y0
        N += np.einsum("nij,nik->jk", Yj, Yj)
    N *= 2.0 * sc.noise["v"] ** 2 / dt**2
    return np.linalg.solve(G + N, G @ theta) / theta - 1.0


# ------------------------------------------------------------------ figures
def _save(fig, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    print(f"wrote {path}")


def _tracking_panel(ax, runs: list[Run], t_event: float, title: str) -> None:
    """Tracking error of each run on a log axis, with the event marked."""
    for r in runs:
        ax.semilogy(r.result.t, tracking_norm(r.result), lw=0.8, label=r.label)
    ax.axvline(t_event, color="0.5", ls=":", lw=1)
    ax.set(ylabel="max$_j$ |q$_j$ - q$_{d,j}$| (rad)", ylim=(1e-6, 1), title=title)
    ax.legend(frameon=False, fontsize=8, loc="upper left", ncol=2)


def _plot_payload(runs: list[Run], t_event: float, path: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), constrained_layout=True)
    _tracking_panel(axes[0], runs, t_event,
                    "(a) 1 kg picked up at the hand at t = 5 s (controller not told)")

    res = runs[0].result
    theta0 = res.true_values[0]
    for ax, (kind, r) in zip(axes[1:], (("with forgetting 0.995", runs[0]),
                                        ("without forgetting", runs[1])), strict=True):
        for i, label in enumerate(r.result.labels):
            ax.plot(r.result.t, r.result.estimates[:, i] / theta0[i], color=f"C{i}", lw=1,
                    label=rf"$\hat\theta_{i + 1}$: {label}")
            ax.plot(r.result.t, r.result.true_values[:, i] / theta0[i], color=f"C{i}",
                    ls="--", lw=1)
        ax.axvline(t_event, color="0.5", ls=":", lw=1)
        ax.set(ylabel=r"$\hat\theta_i$ / $\theta_i$(unloaded)",
               title=f"base-law estimates {kind} (dashed: true values of the loaded arm)")
    axes[1].legend(frameon=False, fontsize=7, ncol=3, loc="upper left")
    axes[-1].set_xlabel("t (s)")
    _save(fig, path)


def _plot_failure(runs: list[Run], name: str, t_fail: float, path: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(9, 9.5), constrained_layout=True)
    _tracking_panel(axes[0], runs, t_fail, f"(b) {name} fails at t = {t_fail:g} s")
    window = (t_fail - 1.0, t_fail + 2.0)
    for ax, r in zip(axes[1:], runs[:2], strict=True):
        res = r.result
        inside = (res.t >= window[0]) & (res.t <= window[1])
        for i, m in enumerate(res.muscle_names):
            failed = m == name
            ax.plot(res.t[inside], res.forces[inside, i], lw=2.2 if failed else 1,
                    color="k" if failed else f"C{i}", label=m + (" (fails)" if failed else ""))
        ax.axvline(t_fail, color="0.5", ls=":", lw=1)
        ax.axhline(0.0, color="0.8", lw=0.8)
        ax.set(ylabel="muscle force F (N)", title=f"forces, {r.label}")
    axes[1].legend(frameon=False, fontsize=7, ncol=3, loc="upper left")
    axes[-1].set_xlabel("t (s)")
    _save(fig, path)


def _plot_noise(runs: dict[tuple[str, float], Run], path: Path) -> None:
    fig, axes = plt.subplots(1, 4, figsize=(18, 4.2), constrained_layout=True)
    x = np.arange(len(NOISE_LEVELS))
    ticks = ["0" if s == 0 else f"{s:g}" for s in NOISE_LEVELS]
    for (mode, _), marker in zip(MODES, ("o", "s", "^"), strict=True):
        summ = [runs[mode, s].result.summary() for s in NOISE_LEVELS]
        axes[0].semilogy(x, [d["max_tracking_error"] for d in summ], marker=marker,
                         label=f"max, {mode}")
        axes[0].semilogy(x, [d["rms_tracking_error"] for d in summ], marker=marker, ls="--",
                         label=f"rms, {mode}")
        axes[1].semilogy(x, [max(d["parameter_error_per_estimate"]) for d in summ],
                         marker=marker, label=f"{mode}" + (" acceleration" if mode != "filtered"
                                                           else " (no acceleration)"))
    predicted = [
        np.abs(errors_in_variables_bias(runs["difference", s].result.scenario,
                                        runs["difference", s].result)).max()
        for s in NOISE_LEVELS
    ]
    axes[1].semilogy(x[1:], predicted[1:], "k:", marker="x",
                     label="difference, errors-in-variables prediction")
    for ax in axes[:2]:
        ax.set_xticks(x, ticks)
        ax.set_xlabel(r"$\sigma_q$ (rad), $\sigma_v$ = 10 $\sigma_q$ (rad/s)")
        ax.legend(frameon=False, fontsize=7)
    axes[0].set(ylabel="tracking error after 1 s (rad)", title="(c) tracking vs noise")
    axes[1].set(ylabel=r"max$_i$ |$\hat\theta_i/\theta_i$ - 1| at the end",
                title="parameter error vs noise")
    level = NOISE_LEVELS[-2]
    for ax, mode in zip(axes[2:], ("difference", "filtered"), strict=True):
        res = runs[mode, level].result
        for i, label in enumerate(res.labels):
            ax.plot(res.t, res.estimates[:, i] / res.true_values[:, i], color=f"C{i}", lw=1,
                    label=label)
        ax.axhline(1.0, color="k", ls="--", lw=0.8)
        ax.set(xlabel="t (s)", ylabel=r"$\hat\theta_i / \theta_i$", ylim=(0.5, 1.6),
               title=rf"estimates, {mode}, $\sigma_q$ = {level:g}")
        ax.legend(frameon=False, fontsize=7)
    _save(fig, path)


def _plot_identification(runs: dict[str, Run], t_event: float, floor: float,
                         path: Path) -> None:
    fig, axes = plt.subplots(3, 1, figsize=(9, 10), constrained_layout=True)
    ax = axes[0]
    for key in ("bend-stretch", "multisine", "bend-stretch, noise", "multisine, noise"):
        res = runs[key].result
        ax.semilogy(res.t, parameter_error(res), lw=1, label=runs[key].label)
    ax.set(ylabel=r"max$_i$ |$\hat\theta_i/\theta_i$ - 1|", ylim=(1e-7, 1),
           title="(d) Scenario.recommended(): no acceleration measured (filtered, 10 kHz)")
    ax.legend(frameon=False, fontsize=8)
    ax = axes[1]
    for key in ("payload", "payload, no restart", "floor"):
        res = runs[key].result
        ax.semilogy(res.t, tracking_norm(res), lw=0.8, label=runs[key].label)
    ax.axhline(1.2 * floor, color="0.5", ls="--", lw=1, label="1.2 x the loaded floor")
    ax.axvline(t_event, color="0.5", ls=":", lw=1)
    ax.set(ylabel="max$_j$ |q$_j$ - q$_{d,j}$| (rad)", ylim=(1e-7, 1e-1),
           title="1 kg picked up at t = 5 s: restart on a detected change, no forgetting")
    ax.legend(frameon=False, fontsize=8, loc="upper left")
    ax = axes[2]
    res = runs["payload"].result
    theta0 = res.true_values[0]
    for i, label in enumerate(res.labels):
        ax.plot(res.t, res.estimates[:, i] / theta0[i], color=f"C{i}", lw=1, label=label)
        ax.plot(res.t, res.true_values[:, i] / theta0[i], color=f"C{i}", ls="--", lw=1)
    ax.axvline(t_event, color="0.5", ls=":", lw=1)
    ax.set(xlabel="t (s)", ylabel=r"$\hat\theta_i$ / $\theta_i$(unloaded)",
           title="estimates with the restart (dashed: true values)")
    ax.legend(frameon=False, fontsize=7, ncol=3, loc="upper left")
    _save(fig, path)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="shorter runs (payload 8 s, failure 5 s, noise 4 s, "
                             "identification 4 s / 8 s)")
    parser.add_argument("--out", type=Path, default=FIGURES, help="figure directory")
    parser.add_argument("--only", choices=("payload", "failure", "noise", "identification"),
                        default=None, help="run one experiment")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    if args.only in (None, "payload"):
        payload_experiment(args.quick, args.out)
    if args.only in (None, "failure"):
        failure_experiment(args.quick, args.out)
    if args.only in (None, "noise"):
        noise_experiment(args.quick, args.out)
    if args.only in (None, "identification"):
        identification_experiment(args.quick, args.out)
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
