"""Plot the Thelen 2003 curves beside De Groote et al. 2016's into docs/figures/thelen_curves.png.

    python -m benchmarks.thelen_curves [--out docs/figures/thelen_curves.png]

Four panels: active force-length, passive force-length, force-velocity (Thelen
at three activations, since its v_max scales with activation) and Thelen's
tendon force-strain (the De Groote curves of ``biarticular.hill`` have a rigid
tendon). Thelen with OpenSim 4.6's defaults (``ThelenCurveParameters()``).
Prints the anchor values and the time of a vectorised call of each module.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from biarticular import hill, thelen

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path,
                        default=ROOT / "docs" / "figures" / "thelen_curves.png")
    args = parser.parse_args()
    p = thelen.ThelenCurveParameters()
    l = np.linspace(0.2, 1.8, 400)
    v = np.linspace(-1.0, 1.0, 801)

    fig, axes = plt.subplots(1, 4, figsize=(17, 3.9), constrained_layout=True)
    ax = axes[0]
    ax.plot(l, thelen.active_force_length(l, p), label="Thelen 2003 (OpenSim)")
    ax.plot(l, hill.active_force_length(l), "--", label="De Groote 2016")
    ax.set(xlabel=r"$\tilde l = l_M / l_{opt}$", ylabel=r"$f_L$", title="active force-length")
    ax.legend(frameon=False)

    ax = axes[1]
    ax.plot(l, thelen.passive_force_length(l, p), label="Thelen 2003 (OpenSim)")
    ax.plot(l, hill.passive_force_length(l), "--", label="De Groote 2016 (published)")
    ax.plot(l, hill.passive_force_length(l, form="opensim"), ":", label="De Groote (OpenSim)")
    ax.set(xlabel=r"$\tilde l$", ylabel=r"$f_{PE}$", title="passive force-length",
           ylim=(-0.05, 2.0))
    ax.legend(frameon=False)

    ax = axes[2]
    for a, style in ((1.0, "-"), (0.5, "-"), (0.1, "-")):
        ax.plot(v, thelen.force_velocity(v, a, p), style, label=f"Thelen, a = {a:g}")
    ax.plot(v, hill.force_velocity(v), "--", color="k", label="De Groote (any a)")
    t_flen = p.fv_linear_extrap_threshold * p.flen
    ax.axhline(t_flen, color="0.8", lw=0.8)
    ax.annotate("Thelen: linear above t Flen", (-0.98, t_flen + 0.03), fontsize=8, color="0.4")
    ax.set(xlabel=r"$\tilde v = v_M / (v_{max} l_{opt})$ (lengthening > 0)", ylabel=r"$f_V$",
           title="force-velocity", ylim=(-0.05, 2.0))
    ax.legend(frameon=False, loc="lower right")

    ax = axes[3]
    e = np.linspace(-0.005, 0.06, 400)
    for e0 in (p.fmax_tendon_strain, 0.033):
        q = thelen.ThelenCurveParameters(fmax_tendon_strain=e0)
        e_toe, _ = thelen.tendon_toe(e0)
        line, = ax.plot(e, thelen.tendon_force_length(e, q), label=f"FmaxTendonStrain = {e0:g}")
        ax.plot([e_toe], [thelen.TENDON_FTOE], "o", color=line.get_color(), ms=4)
    ax.set(xlabel=r"tendon strain $l_T / l_s - 1$", ylabel=r"$f_T$ = force / $F_{max}$",
           title="tendon force-strain (Thelen; dot: end of toe)")
    ax.legend(frameon=False)
    fig.suptitle("Thelen 2003 as OpenSim 4.6's Thelen2003Muscle (defaults) "
                 "and De Groote et al. 2016")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}")

    def one(fn, *xs):
        return float(fn(*xs))

    print("\nanchor values (Thelen, defaults)")
    print(f"  f_L(0.5)     = {one(thelen.active_force_length, 0.5):.6f} "
          f"(De Groote {one(hill.active_force_length, 0.5):.6f})")
    print(f"  f_PE(1.6)    = {one(thelen.passive_force_length, 1.6):.6f}, "
          f"f_PE(1.8) = {one(thelen.passive_force_length, 1.8):.4f}")
    print(f"  f_V(-0.5, a=1) = {one(thelen.force_velocity, -0.5, 1.0):.6f} "
          f"(De Groote {one(hill.force_velocity, -0.5):.6f}), "
          f"f_V(-0.5, a=0.5) = {one(thelen.force_velocity, -0.5, 0.5):.6f}")
    print(f"  f_V(0.5, a=1)  = {one(thelen.force_velocity, 0.5, 1.0):.6f} "
          f"(De Groote {one(hill.force_velocity, 0.5):.6f})")
    e_toe, klin = thelen.tendon_toe(p.fmax_tendon_strain)
    print(f"  eToe = {e_toe:.6f} ({e_toe / p.fmax_tendon_strain:.5f} e0T), klin = {klin:.4f} "
          f"({klin * p.fmax_tendon_strain:.5f} / e0T), strain at F_max = "
          f"{one(thelen.tendon_strain_at, 1.0):.6f}")

    rng = np.random.default_rng(0)
    for n in (6, 6000):
        x, a = rng.uniform(-1, 1, n), rng.uniform(0, 1, n)
        times_t, times_h = [], []
        for _ in range(200):
            t0 = time.perf_counter()
            thelen.force_velocity(x, a, p)
            t1 = time.perf_counter()
            hill.force_velocity(x)
            times_t.append(t1 - t0)
            times_h.append(time.perf_counter() - t1)
        print(f"  {n:5d} values: thelen.force_velocity {1e6 * np.median(times_t):7.1f} us, "
              f"hill.force_velocity {1e6 * np.median(times_h):7.1f} us (median of 200)")


if __name__ == "__main__":
    main()
