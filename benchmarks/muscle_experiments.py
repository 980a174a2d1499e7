"""The experiments of docs/experiments.md in muscle mode, beside their force-mode twins.

    python -m benchmarks.muscle_experiments            # full runs, a few minutes
    python -m benchmarks.muscle_experiments --quick    # 1 kHz only, shorter runs

Each shipped ``benchmarks/scenarios/*_muscle.toml`` (payload, muscle failure,
noise, and the paper's motion in the recommended configuration) is run as it
is (``actuation = "muscle"``: excitations, activation dynamics, Hill forces at
the plant's fibre state) and with ``actuation = "force"`` (the same static
optimization's forces applied exactly), and with the plant's F_max x 0.9
(``plant_muscles``, the controller not told). The table goes to stdout
(markdown, for docs/experiments.md, "(e) Muscle mode") and the figure to
docs/figures/experiment_muscle_mode.png.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from benchmarks.experiments import _fmt, run, tracking_norm, window_max
from biarticular import Scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "benchmarks" / "scenarios"
FIGURE = ROOT / "docs" / "figures" / "experiment_muscle_mode.png"
#: name -> (file, the event's time or None, the window after it where the error is reported)
EXPERIMENTS = {
    "payload": ("payload_muscle.toml", 5.0),
    "muscle failure": ("muscle_failure_muscle.toml", 3.0),
    "noise": ("noise_muscle.toml", None),
    "reproduction": ("reproduction_muscle.toml", None),
}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 kHz, at most 6 s per run")
    args = ap.parse_args(argv)
    rows, panels = [], []
    for label, (file, event) in EXPERIMENTS.items():
        sc = Scenario.load(SCENARIOS / file)
        if args.quick:
            sc = sc.replace(control_rate=1000.0, duration=min(sc.duration, 6.0))
        runs = {
            "force": run("force", sc.replace(actuation="force")),
            "muscle": run("muscle", sc),
            "muscle, plant F_max x 0.9": run("muscle F_max x 0.9",
                                             sc.replace(plant_muscles={"f_max": 0.9})),
        }
        for mode, r in runs.items():
            s = r.result.summary(settle=1.0)
            after = window_max(r.result, event) if event is not None else None
            later = window_max(r.result, event + 2.0) if event is not None else None
            rows.append([label, f"{sc.control_rate / 1000:g} kHz", mode,
                         _fmt(s["max_tracking_error"]), _fmt(after) if after is not None else "",
                         _fmt(later) if later is not None else "",
                         str(s["infeasible_steps"]),
                         _fmt(s.get("peak_excitation", "")) if "peak_excitation" in s else "",
                         f"{s['saturated_excitation_share']:.2%}"
                         if "saturated_excitation_share" in s else "",
                         _fmt(s["max_torque_gap"]) if "max_torque_gap" in s else "",
                         f"{r.seconds:.1f}"])  # fmt: skip
        panels.append((label, event, runs))
    header = ["experiment", "rate", "actuation", "max error t >= 1 s (rad)",
              "max error after the event (rad)", "from 2 s after it (rad)",
              "infeasible steps", "peak excitation",
              "saturated excitations", "max torque gap (N m)", "wall s"]  # fmt: skip
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for row in rows:
        print("| " + " | ".join(row) + " |")
    fig, axes = plt.subplots(len(panels), 1, figsize=(8, 2.4 * len(panels)), sharex=False)
    for ax, (label, event, runs) in zip(axes, panels, strict=True):
        for mode, r in runs.items():
            ax.semilogy(r.result.t, tracking_norm(r.result) + 1e-12, lw=0.8, label=mode)
        if event is not None:
            ax.axvline(event, color="k", lw=0.6, ls="--")
        ax.set_title(label, fontsize=9)
        ax.set_ylabel("|q - q_d| (rad)")
        ax.set_ylim(1e-7, 1e-1)
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    print(f"\nfigure: {FIGURE.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
