"""Speed of ``numeric_regressor`` on one state against the closed forms of ``dynamics``.

Our planar arm (docs/dynamics.md, "Any Pinocchio arm"): ``reference_regressor``
against ``dynamics.slotine_li_regressor`` and ``base_regressor_numeric``
against ``dynamics.base_regressor``, float64 (2,) arrays, timed alternately
(``benchmarks.dynamics.paired``: medians of the runs and of the per-run
ratios); then the numeric regressors alone on OpenSim's arm26 and the time of
``numeric_base_parameters`` (once per model). Run from the repository root:
``python -m benchmarks.numeric_regressor [--number N] [--repeat R]``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from benchmarks.dynamics import median_time, paired
from biarticular import dynamics as dyn
from biarticular.model import load_arm
from biarticular.numeric_regressor import (
    base_regressor_numeric,
    numeric_base_parameters,
    reference_regressor,
)
from biarticular.osim import osim_pinocchio_model, read_osim

ARM26 = Path(__file__).resolve().parents[1] / "tests" / "data" / "arm26.osim"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=2000, help="calls per run")
    parser.add_argument("--repeat", type=int, default=7, help="runs")
    args = parser.parse_args(argv)
    n, r = args.number, args.repeat

    arm = load_arm()
    model, p = arm.model, arm.params
    base = numeric_base_parameters(model)
    q, v = np.array([0.3, 0.8]), np.array([0.5, -1.0])
    w, a = np.array([0.4, 0.2]), np.array([1.0, 2.0])
    dyn.slotine_li_regressor(p, q, v, w, a)  # compile the kernels before timing
    print("One state, float64 (2,) arrays, our planar arm")
    print(f"{'numeric | closed form':56} {'num us':>8} {'closed us':>9} {'ratio':>6}")
    rows = (
        (
            "reference_regressor | slotine_li_regressor",
            lambda: reference_regressor(model, base, q, v, w, a),
            lambda: dyn.slotine_li_regressor(p, q, v, w, a),
        ),
        (
            "base_regressor_numeric | base_regressor",
            lambda: base_regressor_numeric(model, base, q, v, a),
            lambda: dyn.base_regressor(p, q, v, a),
        ),
    )
    for label, ours, closed in rows:
        t_num, t_closed, ratio = paired(ours, closed, n, r)
        print(f"{label:56} {t_num * 1e6:8.2f} {t_closed * 1e6:9.2f} {ratio:6.2f}")

    arm26 = osim_pinocchio_model(read_osim(ARM26))
    base26 = numeric_base_parameters(arm26)
    print("\nOpenSim arm26 (no closed form)")
    t_ref = median_time(lambda: reference_regressor(arm26, base26, q, v, w, a), n, r)
    t_base = median_time(lambda: base_regressor_numeric(arm26, base26, q, v, a), n, r)
    print(f"reference_regressor {t_ref * 1e6:.2f} us, base_regressor_numeric {t_base * 1e6:.2f} us")
    for name, m in (("planar", model), ("arm26", arm26)):
        t = median_time(lambda m=m: numeric_base_parameters(m), 5, 3)
        print(f"numeric_base_parameters ({name}): {t * 1e3:.2f} ms")


if __name__ == "__main__":
    main()
